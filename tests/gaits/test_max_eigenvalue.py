"""The bound on the restricted Poincaré map's eigenvalue, ``max_eigenvalue`` (issue 34, 4a).

Walking's restricted (zero-dynamics) Poincaré map is linear in (L-)^2 with slope delta^2
(Westervelt et al. 2007, Thm. 5.5): the bound is delta^2 <= Lambda. Checked against physics:
the full-order closed loop (:mod:`planar_biped.sim.closed_loop`, no zero-dynamics reduction)
at the default epsilon has the bounded gait's Lambda as its dominant Poincaré eigenvalue.
Running has no such bound (its restricted map is not delta^2): refused with a reason.
"""

from __future__ import annotations

import dataclasses
import json
import math
from functools import cache
from pathlib import Path

import numpy as np
import pytest
from support.gaits import optimal_gait

from planar_biped.defaults import DEFAULT_C_P, DEFAULT_MU, DEFAULT_SETTINGS
from planar_biped.errors import BadInput
from planar_biped.gait import Gait
from planar_biped.gaits.optimize import optimize_gait, problem_for
from planar_biped.model.robot import RobotSpec

ROW = "delta^2 <= max_eigenvalue"


@cache
def bounded(bound: float) -> Gait:
    return optimize_gait("walking", 2.0, max_eigenvalue=bound)


@pytest.mark.parametrize("bound", [0.9, 0.7, 0.5])
def test_an_active_bound_holds_delta_squared_at_it_and_costs(bound: float) -> None:
    """The free optimum's delta^2 (0.917) is above each bound: the bounded gait has delta^2 =
    Lambda (the orbit's and the sampled impact's delta) and a higher cot."""
    free, gait = optimal_gait("walking", 2.0), bounded(bound)
    assert free.parameters["delta"] ** 2 > bound + 1e-3
    assert gait.converged and gait.parameters["max_eigenvalue"] == bound
    assert gait.parameters["delta"] ** 2 == pytest.approx(bound, abs=1e-6)
    assert gait.metrics["delta"] ** 2 == pytest.approx(bound, abs=1e-6)
    assert gait.metrics["cot"] > free.metrics["cot"] * (1 + 1e-4)


def test_an_inactive_bound_gives_the_free_optimum() -> None:
    """Lambda = 0.99 above the free optimum's delta^2: the same gait (to IPOPT's tolerance)."""
    free, gait = optimal_gait("walking", 2.0), bounded(0.99)
    assert gait.converged and gait.metrics["cot"] == pytest.approx(free.metrics["cot"], rel=1e-6)
    assert gait.parameters["delta"] == pytest.approx(free.parameters["delta"], rel=1e-6)


def test_none_is_the_papers_problem_unchanged() -> None:
    """None adds no row and records nothing: the same NLP (one cache key) and the same point
    as the paper's problem (to 1e-9: a cold kernel cache solves the first uncompiled), the
    calibrated cot 0.1421 at 2 m/s."""
    problem = problem_for("human_five_link", "walking", max_eigenvalue=None)
    assert problem is problem_for("human_five_link", "walking")  # one cache key
    assert ROW not in problem.nlp._g_names
    assert ROW in problem_for("human_five_link", "walking", max_eigenvalue=0.7).nlp._g_names
    gait = optimize_gait("walking", 2.0, max_eigenvalue=None)
    paper = optimal_gait("walking", 2.0)
    assert "max_eigenvalue" not in gait.parameters
    x, x_paper = gait.solver["warm_start"]["x"], paper.solver["warm_start"]["x"]
    assert np.allclose(x, x_paper, rtol=1e-9, atol=1e-12)
    assert gait.metrics == pytest.approx(paper.metrics, rel=1e-9)
    assert gait.metrics["cot"] == pytest.approx(0.1421, abs=1e-4)


def test_the_closed_loop_has_the_bound_as_its_dominant_eigenvalue() -> None:
    """The full-order closed loop at the default epsilon (0.05 s) of the gait bounded at 0.7:
    its dominant Poincaré eigenvalue is 0.7 (the free optimum's is its own delta^2, 0.917)."""
    from planar_biped.sim.closed_loop import simulate

    for gait, expected in ((bounded(0.7), 0.7), (optimal_gait("walking", 2.0), None)):
        result = simulate(gait, steps=1)
        assert not result.failure
        dominant = float(np.abs(result.eigenvalues).max())
        assert dominant == pytest.approx(expected or gait.metrics["delta"] ** 2, abs=1e-3)
        assert abs(result.eigenvalues[0].imag) < 1e-6  # real: the speed's slow recovery


@pytest.mark.parametrize("bound", [0.0, 1.0, -0.5, 1.5, math.nan, math.inf, True, "0.5"])
def test_bad_bounds_are_refused(bound) -> None:
    with pytest.raises(BadInput, match="max_eigenvalue"):
        optimize_gait("walking", 2.0, max_eigenvalue=bound)


def test_running_is_refused_with_the_reason() -> None:
    with pytest.raises(BadInput, match="max_eigenvalue bounds walking's delta"):
        optimize_gait("running", 2.0, max_eigenvalue=0.7)


@pytest.mark.slow  # the running optimum and its Poincaré map: about 20 s
def test_running_s_dominant_eigenvalue_is_not_delta_squared() -> None:
    """Why running refuses the bound: its closed loop's dominant eigenvalue at the default
    epsilon (0.973 at 2 m/s) is not its delta^2 (0.940), as walking's is."""
    from planar_biped.sim.closed_loop import simulate

    gait = optimal_gait("running", 2.0)
    result = simulate(gait, steps=1)
    assert not result.failure
    dominant = float(np.abs(result.eigenvalues).max())
    assert abs(dominant - gait.metrics["delta"] ** 2) > 0.02


def _exit_2(argv: list[str], capfd, *words: str) -> None:
    from planar_biped.cli import main

    status = main(argv)
    err = capfd.readouterr().err.strip()
    assert status == 2, err
    assert "Traceback" not in err and len(err.splitlines()) == 1, err
    for word in words:
        assert word in err, err


@pytest.mark.parametrize("value", ["0", "1", "1.5", "-0.2", "nan", "inf"])
def test_the_command_line_refuses_bad_values(value: str, capfd) -> None:
    argv = ["optimize", "walking", "--speed", "2", f"--max-eigenvalue={value}"]
    _exit_2(argv, capfd, "--max-eigenvalue", "(0, 1)")


@pytest.mark.parametrize(
    ("argv", "word"),
    [
        (["optimize", "running", "--speed", "2"], "walking only"),
        (["optimize", "walking", "--speed", "2", "--method", "collocation"], "collocation"),
        (["sweep", "--speeds", "2.0"], "walking only"),  # the default --gaits walking,running
    ],
)
def test_the_command_line_refuses_what_it_does_not_bound(argv, word, capfd, tmp_path) -> None:
    out = ["--out", str(tmp_path / "s")] if argv[0] == "sweep" else []
    _exit_2([*argv, *out, "--max-eigenvalue", "0.7"], capfd, "--max-eigenvalue", word)
    assert not (tmp_path / "s").exists()


def test_a_sweep_folder_before_the_bound_reads_as_none(tmp_path: Path) -> None:
    """An old sweep.json without ``max_eigenvalue``: the same settings as None, another than
    0.7 (BadInput naming it); a bounded gait file's settings record its bound."""
    from planar_biped.study.folder import check_folder
    from planar_biped.study.reuse import settings_of

    robot = RobotSpec.of("human_five_link").load()
    old = dataclasses.asdict(DEFAULT_SETTINGS)
    del old["max_eigenvalue"]
    doc = {"robot": {"urdf_sha256": robot.urdf_sha256}, "c_P": DEFAULT_C_P, "mu": DEFAULT_MU,
           "settings": old}  # fmt: skip
    (tmp_path / "sweep.json").write_text(json.dumps(doc))
    check_folder(tmp_path, robot, DEFAULT_C_P, DEFAULT_MU, DEFAULT_SETTINGS)
    with pytest.raises(BadInput, match=r"max_eigenvalue \(inf, here 0.7\)"):
        check_folder(tmp_path, robot, DEFAULT_C_P, DEFAULT_MU,
                     dataclasses.replace(DEFAULT_SETTINGS, max_eigenvalue=0.7))  # fmt: skip
    assert settings_of(bounded(0.7)).max_eigenvalue == 0.7
    assert settings_of(optimal_gait("walking", 2.0)).max_eigenvalue is None
