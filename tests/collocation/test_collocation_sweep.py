"""``planar-biped sweep --method collocation``: its options, its folder and its reuse rules.

A collocation sweep's folder is a sweep folder of its own method: a Bézier sweep is refused
there and a collocation sweep in a Bézier folder (one line, exit 2), as is another first mesh.
The solves themselves are the collocation's (tests/collocation/test_collocation_walking.py
runs a sweep over its 2 m/s optimum); here, what decides which files are reused.
"""

from __future__ import annotations

import json

import pytest

from planar_biped.cli import main
from planar_biped.study.collocation_sweep import CollocationTask, run_collocation_task

BAD = {
    "cold starts": (["--method", "collocation", "--cold-starts"], "--cold-starts"),
    "zero starts": (["--method", "collocation", "--starts", "0"], "--starts"),
    "intervals for bezier": (["--intervals", "30"], "--intervals"),
    "unknown method": (["--method", "shooting"], "--method"),
    "too few intervals": (["--method", "collocation", "--intervals", "2"], "--intervals"),
    "free phase": (["--method", "collocation", "--free-phase"], "--free-phase"),
}


def _one_error_line(capsys, named: str) -> None:
    lines = capsys.readouterr().err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("planar-biped: error: "), lines
    assert named in lines[0]


@pytest.mark.parametrize("case", list(BAD))
def test_an_option_without_meaning_exits_2_in_one_line(tmp_path, capsys, case):
    arguments, named = BAD[case]
    out = tmp_path / "sweep"
    assert main(["sweep", *arguments, "--speeds", "2.0", "--out", str(out)]) == 2
    _one_error_line(capsys, "unrecognized" if case == "free phase" else named)
    assert not out.exists()


def _folder(tmp_path, settings: dict):
    """A folder whose sweep.json records ``settings`` (nothing else matters to the check)."""
    out = tmp_path / "sweep"
    (out / "gaits").mkdir(parents=True)
    (out / "sweep.json").write_text(json.dumps({"settings": settings}))
    return out


def test_a_bezier_sweep_is_refused_in_a_collocation_folder(tmp_path, capsys):
    out = _folder(tmp_path, {"method": "collocation", "intervals": 40})
    assert main(["sweep", "--speeds", "2.0", "--out", str(out)]) == 2
    _one_error_line(capsys, "--method collocation")


def test_a_collocation_sweep_is_refused_in_a_bezier_folder(tmp_path, capsys):
    out = _folder(tmp_path, {"degree": 6})
    assert main(["sweep", "--method", "collocation", "--speeds", "2.0", "--out", str(out)]) == 2
    _one_error_line(capsys, "--method bezier")


def test_a_collocation_sweep_of_another_first_mesh_is_refused(tmp_path, capsys):
    out = _folder(tmp_path, {"method": "collocation", "intervals": 40})
    arguments = ["--method", "collocation", "--intervals", "30", "--speeds", "2.0"]
    assert main(["sweep", *arguments, "--out", str(out)]) == 2
    _one_error_line(capsys, "--intervals 40")


def test_a_point_that_fails_is_reported_at_its_point(monkeypatch):
    """A failure is the point's result (converged False, its reason), never raised."""
    from planar_biped.collocation import optimize as collocation
    from planar_biped.errors import OptimizationFailed

    def fail(*args, **kwargs):
        raise OptimizationFailed("no converged walking collocation at 2.0 m/s: test", best=None)

    monkeypatch.setattr(collocation, "optimize_collocation", fail)
    task = CollocationTask("walking", 2.0, "human_five_link", 2.081e-3, 0.8)
    result = run_collocation_task(task)
    assert result["converged"] is False and result["gait"] is None
    assert "no converged walking collocation" in result["reason"]


def test_a_point_that_fails_from_the_bezier_start_is_solved_again_from_its_neighbour(
    tmp_path, monkeypatch
):
    """The collocation (stood in for by the Bézier optimum, relabelled) fails at 1.9 m/s
    from the Bézier start and converges at 2.0 m/s: 1.9 is solved again from the 2.0 gait,
    converges, and leaves no unconverged file behind."""
    import dataclasses

    from support.gaits import optimal_gait

    from planar_biped.collocation import optimize as collocation
    from planar_biped.errors import OptimizationFailed
    from planar_biped.study.collocation_sweep import run_collocation_sweep

    bezier = optimal_gait("walking")
    calls = []

    def fake(robot, gait, speed, *, warm_start=None, **options):
        calls.append((speed, None if warm_start is None else warm_start.speed))
        found = dataclasses.replace(bezier, speed=speed)
        if speed == 1.9 and warm_start is None:
            raise OptimizationFailed(
                "no converged walking collocation at 1.9 m/s: test",
                best=dataclasses.replace(found, converged=False),
            )
        return found

    monkeypatch.setattr(collocation, "optimize_collocation", fake)
    lines = []
    result = run_collocation_sweep(tmp_path, speeds=[1.9, 2.0], gaits=["walking"],
                                   figures=False, progress=lines.append)  # fmt: skip
    assert sorted(calls, key=str) == sorted([(1.9, None), (2.0, None), (1.9, 2.0)], key=str)
    assert all(p.converged for p in result.points["walking"]) and result.computed == 2
    assert sorted(f.name for f in (tmp_path / "gaits").iterdir()) == [
        "walking_1.900.json", "walking_2.000.json"]  # fmt: skip
    assert any("again from the walking gait at 2.000 m/s" in line for line in lines)


def test_an_earlier_runs_failure_is_kept_not_solved_again(tmp_path, monkeypatch):
    """A point whose unconverged best point is in the folder is not solved again (the same
    start fails the same way): its reason says so and names the file to remove."""
    import dataclasses

    from support.gaits import optimal_gait

    from planar_biped.collocation import optimize as collocation
    from planar_biped.gait import save_gait
    from planar_biped.study.collocation_sweep import run_collocation_sweep

    bezier = optimal_gait("walking")
    failed = dataclasses.replace(bezier, converged=False,
                                 parameters={**bezier.parameters, "method": "collocation",
                                             "clearance": 0.02, "max_torque_rate": None,
                                             "braking_cost": 0.0})  # fmt: skip
    (tmp_path / "gaits").mkdir()
    save_gait(failed, tmp_path / "gaits" / "walking_2.000.unconverged.json")
    monkeypatch.setattr(collocation, "optimize_collocation", lambda *a, **k: 1 / 0)
    result = run_collocation_sweep(tmp_path, speeds=[2.0], gaits=["walking"], figures=False,
                                   progress=lambda _line: None)  # fmt: skip
    (point,) = result.points["walking"]
    assert not point.converged and result.computed == 0
    assert "earlier run" in point.reason and "walking_2.000.unconverged.json" in point.reason


def test_more_starts_solve_only_the_starts_a_finished_point_lacks(tmp_path, monkeypatch):
    """A point finished from one start, swept again with --starts 3: its gait goes to the
    solve as ``earlier`` (only the two missing starts are solved), sweep.json records the
    starts, and a third run (3 starts on file) solves nothing."""
    import dataclasses

    from support.gaits import optimal_gait

    from planar_biped.collocation import optimize as collocation
    from planar_biped.gait import load_gait, save_gait
    from planar_biped.study.collocation_sweep import run_collocation_sweep

    bezier = optimal_gait("walking")
    one = dataclasses.replace(bezier, parameters={**bezier.parameters, "method": "collocation",
                                                  "clearance": 0.02, "max_torque_rate": None,
                                                  "braking_cost": 0.0})  # fmt: skip
    (tmp_path / "gaits").mkdir()
    save_gait(one, tmp_path / "gaits" / "walking_2.000.json")
    calls = []

    def fake(robot, gait, speed, *, starts=1, earlier=None, **options):
        calls.append((starts, None if earlier is None else earlier.speed))
        records = [{"start": f"start {k}", "converged": True, "cot": 0.1} for k in range(starts)]
        return dataclasses.replace(earlier, parameters={**earlier.parameters, "starts": records})

    monkeypatch.setattr(collocation, "optimize_collocation", fake)
    run = dict(speeds=[2.0], gaits=["walking"], figures=False)
    run_collocation_sweep(tmp_path, starts=3, **run)
    assert calls == [(3, 2.0)]
    assert len(load_gait(tmp_path / "gaits" / "walking_2.000.json").parameters["starts"]) == 3
    assert json.loads((tmp_path / "sweep.json").read_text())["settings"]["starts"] == 3
    result = run_collocation_sweep(tmp_path, starts=3, **run)
    assert calls == [(3, 2.0)] and result.reused == 1
