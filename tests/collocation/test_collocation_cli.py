"""``planar-biped optimize --method collocation``: options, exit statuses and files.

An option that has no meaning for the method, an unknown method or a gait the collocation does
not transcribe exits 2 with one line and writes nothing; a collocation that does not converge
exits 1 and leaves its best point only as ``*.unconverged.json`` (as the Bézier path does).
"""

from __future__ import annotations

import pytest

from planar_biped.cli import main
from planar_biped.collocation import optimize as collocation
from planar_biped.gait import load_gait

BAD = {
    "intervals for bezier": (["walking", "--intervals", "30"], "--intervals"),
    "free phase for bezier": (["walking", "--free-phase"], "--free-phase"),
    "unknown method": (["walking", "--method", "shooting"], "--method"),
    "too few intervals": (["walking", "--method", "collocation", "--intervals", "2"], "intervals"),
}


@pytest.mark.parametrize("case", list(BAD))
def test_an_option_without_meaning_exits_2_in_one_line(tmp_path, capsys, case):
    """Exit 2, exactly one line naming the option, no traceback, no file."""
    arguments, named = BAD[case]
    status = main(["optimize", *arguments, "--speed", "2.0", "--out", str(tmp_path / "g.json")])
    err = capsys.readouterr().err
    assert status == 2
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("planar-biped: error: ") and named in lines[0]
    assert list(tmp_path.iterdir()) == []


@pytest.mark.slow
def test_an_unconverged_collocation_exits_1_and_writes_only_its_best_point(
    tmp_path, capsys, monkeypatch
):
    """Five IPOPT iterations on a coarse mesh do not converge: exit 1, one reason, the best
    point as walking.unconverged.json (marked unconverged), no walking.json."""
    real = collocation.optimize_collocation

    def starved(*args, **kwargs):
        kwargs.update(intervals=10, refinements=0, check_mesh=False, max_iterations=5)
        return real(*args, **kwargs)

    monkeypatch.setattr(collocation, "optimize_collocation", starved)
    path = tmp_path / "walking.json"
    status = main(["optimize", "walking", "--method", "collocation", "--speed", "2.0",
                   "--out", str(path)])  # fmt: skip
    captured = capsys.readouterr()
    assert status == 1
    assert "Traceback" not in captured.err and "wrote" not in captured.out
    assert captured.err.strip().splitlines()[-1].startswith("planar-biped: error: no converged")
    assert not path.exists()
    assert [p.name for p in tmp_path.iterdir()] == ["walking.unconverged.json"]
    best = load_gait(tmp_path / "walking.unconverged.json")
    assert not best.converged and best.parameters["method"] == "collocation"
