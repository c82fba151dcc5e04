"""The walk-run transition (issue 17): its boundary states, its physics and its closed loop.

The transitions are optimized by the package; what is checked here is physics computed apart
from it: each sampled step against the URDF's equations of motion with plain Pinocchio (the
gait-file recipe of ``tests/support/independent.py``), the touchdown at the end of the
transition by ``pin.impulseDynamics`` against the running orbit's post-impact state, and the
full-order 7-DOF closed loop (no zero dynamics) against the target orbit's duration and speed.
"""

from __future__ import annotations

import json
from functools import cache
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
from support.gaits import optimal_gait
from support.independent import (
    check_gait_file,
    find_urdf,
    foot_jacobian,
    foot_xz,
    free_model,
    leg_swap,
)

from planar_biped.cli import main
from planar_biped.gaits.transition import optimize_transition
from planar_biped.sequence import load_sequence, save_sequence
from planar_biped.sim.sequence_loop import simulate_sequence

pytestmark = pytest.mark.slow


@cache
def transition(source: tuple, target: tuple, steps: int | None = 1):
    """The optimized transition between two optimal gaits given as (gait, speed)."""
    return optimize_transition(optimal_gait(*source), optimal_gait(*target), steps=steps)


@pytest.fixture(scope="module")
def walk_to_run_file(tmp_path_factory) -> Path:
    path = tmp_path_factory.mktemp("sequence") / "walk_to_run.json"
    save_sequence(transition(("walking", 2.0), ("running", 2.0)), path)
    return path


def step_documents(path: Path) -> list[dict]:
    """Each transition step of a sequence file as a gait-file document (JSON only)."""
    doc = json.loads(path.read_text())
    return [
        {
            "format": "planar_biped.gait",
            "version": 1,
            "gait": step["kind"],
            "speed": step["speed"],
            "c_P": doc["c_P"],
            "mu": doc["mu"],
            "converged": True,
            "robot": doc["robot"],
            "metrics": step["metrics"],
            "parameters": step["parameters"],
            "trajectory": step["trajectory"],
        }
        for step in doc["steps"]
    ]


def test_transition_step_satisfies_the_urdf_physics(walk_to_run_file, tmp_path):
    """Every sample of the transition step obeys the URDF's equations of motion, contact,
    friction, derivatives and its reported metrics (plain Pinocchio); only periodicity,
    which a transition step does not have, is not asked."""
    for k, doc in enumerate(step_documents(walk_to_run_file)):
        path = tmp_path / f"step{k}.json"
        path.write_text(json.dumps(doc))
        problems = [p for p in check_gait_file(path) if "not periodic" not in p]
        assert problems == [], problems


def test_first_stance_starts_at_the_walking_post_impact_state():
    """Sample 0 of the transition is the walking orbit's post-impact state to 1e-9."""
    walking = optimal_gait("walking", 2.0).trajectory
    first = transition(("walking", 2.0), ("running", 2.0)).steps[0].trajectory
    assert np.abs(first.q[0] - walking.q[0]).max() < 1e-9
    assert np.abs(first.v[0] - walking.v[0]).max() < 1e-9


def _post_impact(path: Path, q: np.ndarray, v: np.ndarray, doc: dict):
    """Touchdown of the swing foot by pin.impulseDynamics, legs relabelled, stance foot at x 0."""
    model = free_model(find_urdf(doc["robot"]["urdf"], path))
    data = model.createData()
    tr = doc["trajectory"]
    swing = model.getFrameId(tr["feet"][1])
    J = foot_jacobian(model, data, q, swing)
    pin.crba(model, data, q)
    v_plus = pin.impulseDynamics(model, data, q, v, J, 0.0, 0.0).copy()
    P = leg_swap(model, tr["coordinates"], tr["legs"])
    q_next = P @ q
    q_next[0] -= foot_xz(model, data, q_next, model.getFrameId(tr["feet"][0]))[0]
    return q_next, P @ v_plus


def test_walk_to_run_lands_on_the_running_orbit(walk_to_run_file):
    """The last transition sample, through a Pinocchio impact and the leg swap, is the
    running orbit's post-touchdown state (and its touchdown state before that)."""
    running = optimal_gait("running", 2.0).trajectory
    doc = step_documents(walk_to_run_file)[-1]
    q, v = (np.asarray(doc["trajectory"][k][-1]) for k in ("q", "v"))
    assert np.abs(q[1:] - running.q[-1][1:]).max() < 1e-6
    assert np.abs(v - running.v[-1]).max() < 1e-6
    q_next, v_next = _post_impact(walk_to_run_file, q, v, doc)
    assert np.abs(q_next - running.q[0]).max() < 1e-6
    assert np.abs(v_next - running.v[0]).max() < 1e-6


def test_sequence_file_round_trip_and_reported_mismatch(walk_to_run_file):
    """The file reads back; the mismatch it reports is the one measured on its samples."""
    sequence = load_sequence(walk_to_run_file)
    assert sequence.converged and sequence.direction == "walk_to_run"
    running = sequence.target.trajectory
    last = sequence.steps[-1].trajectory
    measured = np.abs(last.v[-1] - running.v[-1]).max()
    assert sequence.mismatch["touchdown_v"] == pytest.approx(measured, abs=1e-15)


def _closed_loop_reaches(sequence) -> None:
    result = simulate_sequence(sequence, steps_before=2, steps_after=3)
    assert not result.failure, result.failure
    for d, v in result.target_errors()[1:]:  # from the second step of the target gait on
        assert abs(d) < 5e-3 and abs(v) < 5e-3, result.report()
    assert result.friction_held(), result.report()
    assert len(result.steps) == 2 + len(sequence.steps) + 3


def test_full_order_walk_to_run_reaches_the_running_orbit():
    """7-DOF closed loop, walking 2 steps -> transition -> running: the running steps have
    the running orbit's duration and speed to 0.5 %, F_z >= 0 and |F_x| <= mu F_z."""
    _closed_loop_reaches(transition(("walking", 2.0), ("running", 2.0)))


def test_full_order_run_to_walk_reaches_the_walking_orbit():
    """The same for running -> walking at 2 m/s (the fewest steps that work: one here)."""
    sequence = transition(("running", 2.0), ("walking", 2.0), steps=None)
    assert sequence.steps[0].trajectory.q[0] == pytest.approx(
        optimal_gait("running", 2.0).trajectory.q[0], abs=1e-9
    )
    _closed_loop_reaches(sequence)


def _gait_file(tmp_path: Path, gait: str, speed: float) -> Path:
    from planar_biped.gait import save_gait

    path = tmp_path / f"{gait}_{speed}.json"
    save_gait(optimal_gait(gait, speed), path)
    return path


def test_cli_walking_1_8_to_running_2_2_works_or_says_why(tmp_path, capsys):
    """Different speeds: exit 0 with a converged file, or exit 1 with a reason and the
    best point beside --out."""
    out = tmp_path / "t.json"
    walk, run = _gait_file(tmp_path, "walking", 1.8), _gait_file(tmp_path, "running", 2.2)
    status = main(["transition", str(walk), str(run), "--out", str(out)])
    if status == 0:
        assert load_sequence(out).converged
    else:
        assert status == 1 and "transition" in capsys.readouterr().err
        assert out.with_suffix(".unconverged.json").exists() and not out.exists()


def test_cli_bad_pairs_exit_2(tmp_path, capsys):
    """Two walking gaits, gaits of different robots, a corrupt file: one line, exit 2."""
    walk = _gait_file(tmp_path, "walking", 2.0)
    run = _gait_file(tmp_path, "running", 2.0)
    other = tmp_path / "other_robot.json"
    doc = json.loads(run.read_text())
    doc["robot"]["urdf_sha256"] = "0" * 64
    other.write_text(json.dumps(doc))
    corrupt = tmp_path / "corrupt.json"
    corrupt.write_text(run.read_text()[:1000])
    out = str(tmp_path / "t.json")
    for pair, expected in (
        ((walk, walk), "two walking gaits"),
        ((walk, other), "different robots"),
        ((walk, corrupt), "not valid JSON"),
    ):
        assert main(["transition", str(pair[0]), str(pair[1]), "--out", out]) == 2
        err = capsys.readouterr().err
        assert expected in err and err.count("\n") == 1, err


def test_cli_simulate_sequence_writes_a_report(walk_to_run_file, tmp_path, capsys):
    """``simulate SEQ --steps-before 1 --steps-after 2 --report``: exit 0, a JSON report."""
    report = tmp_path / "report.json"
    args = ["simulate", str(walk_to_run_file), "--steps-before", "1", "--steps-after", "2"]
    assert main([*args, "--report", str(report)]) == 0
    data = json.loads(report.read_text())
    assert [s["gait"] for s in data["steps"]] == [
        "walking",
        "transition 1 (running)",
        "running",
        "running",
    ]
    assert data["matches_target"] and data["friction_held"]


def test_the_orbit_guess_is_solved_as_a_constructed_start(monkeypatch: pytest.MonkeyPatch) -> None:
    """The transition is solved from the guess built from the two orbits with IPOPT's options
    for a constructed start (GUESS), on the fine quadrature at once (the coarse quadrature is
    the fallback of a failed solve)."""
    from planar_biped.nlp.program import NLP

    runs: list[bool] = []
    solve = NLP.solve

    def recording(self, guess, params, multipliers=None, max_iterations=None, guessed=False):
        runs.append(guessed)
        return solve(self, guess, params, multipliers, max_iterations, guessed)

    monkeypatch.setattr(NLP, "solve", recording)
    source, target = optimal_gait("running", 2.0), optimal_gait("walking", 2.0)
    runs.clear()  # the gaits' own solves, when they were not cached yet
    sequence = optimize_transition(source, target, steps=1)
    assert sequence.converged and runs == [True]
