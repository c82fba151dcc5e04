"""Hardening II (issue 15): what adversarial testing broke, each case with its property.

Crashes and lost work (every loop and integration bounded, a failed point is a failed point,
workers die with the study), wrong answers accepted (URDF limits are constraints, non-physical
inertia refused, resumed gaits verified, one folder one setting), simulate's verdicts, and
URDFs as other tools write them. The URDFs are the shipped human edited as named.
"""

from __future__ import annotations

import dataclasses
import fcntl
import http.server
import json
import math
import os
import re
import signal
import socketserver
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest
from support.gaits import optimal_gait
from support.states import HUMAN_URDF

from planar_biped.cli import main
from planar_biped.defaults import DEFAULT_C_P
from planar_biped.errors import BadInput, OptimizationFailed, RobotModelError
from planar_biped.gait import save_gait
from planar_biped.gaits.optimize import optimize_gait, problem_for
from planar_biped.gaits.stance import limit_checks, stance_in_time
from planar_biped.model.robot import Robot
from planar_biped.nlp.program import NLP
from planar_biped.nlp.stall_watch import STALLED
from planar_biped.sim.closed_loop import GaitSimulator, simulate
from planar_biped.study.executor import Task, run_task
from planar_biped.study.sweep import (
    LOCK_FILE,
    file_names,
    peak_torque,
    run_sweep,
    verify_gait,
)

REPO = Path(__file__).resolve().parents[1]
HUMAN = HUMAN_URDF.read_text(encoding="utf-8")
ERROR = "planar-biped: error: "
# the default gaits at 2 m/s on main before the limits became constraints (shipped human:
# hips +-2.6 rad, knees [0, 2.6] rad, efforts 1000 N m, none of them binding)


@pytest.fixture(autouse=True)
def _no_debug(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.delenv("PLANAR_BIPED_DEBUG", raising=False)


def _env() -> dict[str, str]:
    env = {**os.environ, "PYTHONPATH": str(REPO)}
    env.pop("PLANAR_BIPED_DEBUG", None)
    return env


def _urdf(tmp_path: Path, name: str, text: str) -> Path:
    path = tmp_path / f"{name}.urdf"
    path.write_text(text, encoding="utf-8")
    return path


def _limit(joint: str, lower: float, upper: float, effort: float = 1000) -> str:
    """The human URDF with one joint's <limit> replaced (both legs when joint is 'hip'/'knee')."""
    pattern = rf'(<joint name="\w*{joint}" type="revolute">.*?)<limit [^>]*/>'
    new = f'<limit lower="{lower}" upper="{upper}" effort="{effort}" velocity="30" />'
    return re.sub(pattern, rf"\g<1>{new}", HUMAN, flags=re.S)


def _continuous() -> str:
    """The human URDF with every hip and knee a ``continuous`` joint (no <limit>)."""
    text = HUMAN.replace('type="revolute"', 'type="continuous"')
    return re.sub(r"\s*<limit [^>]*/>", "", text)


# ---- crashes and lost work --------------------------------------------------------------------


def test_stance_integration_ends_in_seconds_when_theta_dot_vanishes(robot: Robot) -> None:
    """A post-impact momentum far too small to carry the robot over the foot: the zero dynamics
    fall back (L reaches 0) and the integration stops there, in seconds, with no duration."""
    problem = problem_for("human_five_link", "walking")
    gait = optimal_gait("walking", 2.0)
    p = gait.parameters
    alpha = np.asarray(p["alpha"])
    start = time.perf_counter()
    duration, clock = stance_in_time(problem.zd, alpha, p["theta_plus"], p["theta_minus"], 1.0)
    assert time.perf_counter() - start < 10.0
    assert duration is None
    assert clock.L[-1] == pytest.approx(0.0, abs=1e-6)  # stopped where L = 0


@pytest.mark.parametrize("L_plus", [0.0, -5.0])
def test_stance_integration_that_cannot_start_is_a_failed_point(L_plus: float) -> None:
    """No motion from theta+ (L+ <= 0): OptimizationFailed with its reason, at once."""
    problem = problem_for("human_five_link", "walking")
    p = optimal_gait("walking", 2.0).parameters
    with pytest.raises(OptimizationFailed, match="do not move from theta"):
        stance_in_time(
            problem.zd, np.asarray(p["alpha"]), p["theta_plus"], p["theta_minus"], L_plus
        )


def test_stance_integration_with_a_vanishing_theta_dot_ends_in_seconds() -> None:
    """L+ = 1e-300 (theta_dot vanishing, the t_max of main then ~1e7 s): bounded, no duration."""
    problem = problem_for("human_five_link", "walking")
    p = optimal_gait("walking", 2.0).parameters
    start = time.perf_counter()
    try:
        duration, _ = stance_in_time(
            problem.zd, np.asarray(p["alpha"]), p["theta_plus"], p["theta_minus"], 1e-300
        )
        assert duration is None
    except OptimizationFailed as exc:
        assert "theta" in str(exc)
    assert time.perf_counter() - start < 10.0


def test_a_running_point_whose_stance_stalls_is_sampled_as_a_failed_gait() -> None:
    """The 2 m/s run with 30 % of its post-touchdown momentum: the stance stops before theta-
    with no momentum left. On main the touchdown's delta = L+ / L- divided by that zero
    (a random start of transition-vs-cp at c_P 3.7e-3 ended there, and the sweep lost the
    point to an internal ZeroDivisionError although its other starts converged); now a gait
    that is not converged, with its reason and delta NaN."""
    problem = problem_for("human_five_link", "running")
    solution, orbit = problem.solve(2.0, c_P=DEFAULT_C_P)
    stalled = dataclasses.replace(orbit, L_plus=0.3 * orbit.L_plus)
    gait = problem.sample(stalled, solution, speed=2.0, c_P=DEFAULT_C_P, mu=0.8)
    assert not gait.converged
    assert "theta_dot vanishes" in gait.solver["reasons"][0]
    assert math.isnan(gait.metrics["delta"])


def test_an_internal_error_at_one_sweep_point_is_that_point_failing(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    """A bug at one point ends that point with its reason, not the whole sweep."""
    import planar_biped.study.executor as executor

    def broken(*_args, **_kwargs):
        raise ValueError("need at least one array to concatenate")

    monkeypatch.setattr(executor, "optimize_gait", broken)
    result = run_task(Task("running", 3.5, executor.RobotSpec.of("human_five_link"), 0.002, 0.8))
    assert result["converged"] is False and result["gait"] is None
    assert "internal error" in result["reason"] and "concatenate" in result["reason"]


@pytest.mark.slow
def test_running_at_8_m_s_fails_with_its_reason(tmp_path: Path) -> None:
    """On main: exit 1 'internal error: need at least one array to concatenate' after 90 s.
    Now: exit 1 with the reason; the best point beside --out when the solver's point has a
    motion to sample. Which reason depends on IPOPT's path, which rounding changes: before
    the kernels' subexpressions were merged its restoration phase sat at one point for 750
    iterations (200 s) until the stall watch ended it (tests/gaits/test_stall_watch.py);
    now it ends in 5 s at a point whose flight dips a foot below the ground."""
    out = tmp_path / "r.json"
    cmd = [sys.executable, "-m", "planar_biped.cli", "optimize", "running", "--speed", "8",
           "--out", str(out)]  # fmt: skip
    proc = subprocess.run(cmd, capture_output=True, text=True, env=_env(), timeout=900)
    assert proc.returncode == 1, proc.stderr
    assert "internal error" not in proc.stderr and "Traceback" not in proc.stderr
    reason = proc.stderr.split("no converged running gait at 8.0 m/s: ")[-1]
    assert reason != proc.stderr and reason.strip(), proc.stderr
    assert any(known in reason for known in (STALLED, "dense check", "Infeasible")), reason
    assert len(proc.stderr.strip().splitlines()[-1]) < 600  # the first reasons, not all 18
    assert not out.exists()
    best = (tmp_path / "r.unconverged.json").is_file()
    assert best or "no gait to sample" in proc.stderr, proc.stderr


@pytest.mark.parametrize("perturb", [10.0, 1000.0])
def test_a_fall_ends_the_simulation_within_seconds(
    perturb: float, tmp_path: Path, capfd: pytest.CaptureFixture[str]
) -> None:
    """--perturb 10 took 246 s on main, 1000 ran > 600 s: now exit 1 within seconds, with why."""
    path = save_gait(optimal_gait("walking", 2.0), tmp_path / "w.json")
    start = time.perf_counter()
    code = main(["simulate", str(path), "--steps", "5", "--perturb", str(perturb)])
    assert time.perf_counter() - start < 30.0
    out, _ = capfd.readouterr()
    assert code == 1
    assert "simulation stopped: step 1:" in out and "verdict: FAILED" in out
    assert re.search(r"fell|diverged|singular", out), out


def test_unperturbed_walk_has_no_pulling_force_warning() -> None:
    """min F_z of -1.4e-6 N (rounding at an active F_z >= 0) is no pull: no warning, no failure."""
    result = simulate(optimal_gait("walking", 2.0), steps=2, eigenvalues=False)
    assert not result.failure
    assert "pulling" not in result.report()


def test_a_pulling_ground_force_fails_the_walk_with_a_verdict() -> None:
    """A stance needing a pull beyond the tolerance ends the step: a unilateral contact lifts
    off (shown by demanding F_z >= 500 N, above the orbit's smallest 433 N)."""
    gait = optimal_gait("walking", 2.0)
    robot = Robot(HUMAN_URDF)
    sim = GaitSimulator(robot, gait)
    sim.pull = -500.0  # [N]: anything below 500 N counts as a pull
    q, v = gait.trajectory.q[0], gait.trajectory.v[0]
    out, failure = sim.step(q, v)
    assert out is None
    assert "pulling ground force" in failure and "lifts off" in failure


def _http_server() -> tuple[socketserver.TCPServer, int]:
    server = socketserver.TCPServer(("127.0.0.1", 0), http.server.BaseHTTPRequestHandler)
    threading.Thread(target=server.serve_forever, daemon=True).start()
    return server, server.server_address[1]


def test_a_scheduler_that_is_an_http_server_is_refused_within_seconds(
    tmp_path: Path,
) -> None:
    """On main the sweep hung with no output; now exit 2, one line, within the timeout."""
    pytest.importorskip("distributed")
    server, port = _http_server()
    try:
        cmd = [sys.executable, "-m", "planar_biped.cli", "sweep", "--speeds", "2.0",
               "--gaits", "walking", "--scheduler", f"tcp://127.0.0.1:{port}",
               "--out", str(tmp_path / "s")]  # fmt: skip
        start = time.perf_counter()
        proc = subprocess.run(cmd, capture_output=True, text=True, env=_env(), timeout=120)
    finally:
        server.shutdown()
    assert time.perf_counter() - start < 60.0
    assert proc.returncode == 2, proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert lines[-1].startswith(ERROR) and "Dask scheduler" in lines[-1], proc.stderr


def _descendants(pid: int) -> set[int]:
    out = subprocess.run(["ps", "-e", "-o", "pid=,ppid=,stat="], capture_output=True, text=True)
    children: dict[int, list[int]] = {}
    for line in out.stdout.splitlines():
        p, pp, stat = line.split()[:3]
        if not stat.startswith("Z"):
            children.setdefault(int(pp), []).append(int(p))
    found, todo = set(), [pid]
    while todo:
        for c in children.get(todo.pop(), []):
            found.add(c)
            todo.append(c)
    return found


def _alive(pid: int) -> bool:
    try:
        with open(f"/proc/{pid}/stat", encoding="utf-8") as handle:
            return handle.read().split(") ")[1][0] != "Z"
    except FileNotFoundError:
        return False


def _sweep_with_workers(out: Path) -> tuple[subprocess.Popen, set[int]]:
    """A two-job sweep caught in its gait loop: workers started and a first gait written.
    33 walking speeds (66 solves of 0.1-0.3 s): seconds of loop left after the first gait
    even on a fast machine (a fixed 2 s wait once left a 17-speed sweep nearly done)."""
    cmd = [sys.executable, "-m", "planar_biped.cli", "sweep", "--speeds", "1.0:2.6:0.05",
           "--gaits", "walking", "--jobs", "2", "--out", str(out)]  # fmt: skip
    # the kernels built before the solves (not beside them in the background): the signal
    # lands in the workers' solves, the case this measures, not in another test's build
    env = {**_env(), "PLANAR_BIPED_COMPILE": "wait"}
    proc = subprocess.Popen(
        cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, env=env, text=True
    )
    deadline = time.time() + 300
    kids: set[int] = set()
    while (
        time.time() < deadline
        and proc.poll() is None
        and (len(kids) < 4 or not list((out / "gaits").glob("walking_*.json")))
    ):  # forkserver, tracker, two workers
        time.sleep(0.05)
        kids = _descendants(proc.pid)
    assert len(kids) >= 4, f"the workers did not start: {kids}"
    assert list((out / "gaits").glob("walking_*.json")), "no gait finished in 300 s"
    return proc, _descendants(proc.pid)


@pytest.mark.slow
@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="Linux process tree")
def test_sigkill_of_a_sweep_leaves_no_worker_alive(tmp_path: Path) -> None:
    """On main, forkserver, resource tracker and two workers (1.7 GB) outlived a SIGKILL."""
    proc, kids = _sweep_with_workers(tmp_path / "s")
    proc.kill()
    proc.wait()
    deadline = time.time() + 10
    while time.time() < deadline and any(_alive(p) for p in kids):
        time.sleep(0.2)
    assert not [p for p in kids if _alive(p)]


@pytest.mark.slow
@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="Linux process tree")
def test_sigterm_of_a_sweep_with_workers_exits_promptly(tmp_path: Path) -> None:
    """On main SIGTERM took 25 s (the running optimizations finished first): now seconds."""
    proc, kids = _sweep_with_workers(tmp_path / "s")
    assert proc.poll() is None, "the sweep ended before it could be interrupted"
    start = time.perf_counter()
    proc.send_signal(signal.SIGTERM)
    proc.wait(timeout=60)
    assert time.perf_counter() - start < 8.0
    assert proc.returncode == 128 + signal.SIGTERM
    time.sleep(1.0)
    assert not [p for p in kids if _alive(p)]


# ---- wrong answers accepted: URDF limits --------------------------------------------------------


@pytest.mark.parametrize(
    ("name", "text", "check"),
    [
        ("knee03", _limit("knee", 0.0, 0.3), "knee"),
        ("hip02", _limit("hip", -0.2, 0.2), "hip"),
        ("effort50", HUMAN.replace('effort="1000"', 'effort="50"'), "effort"),
    ],
    ids=["knee_0.3", "hip_0.2", "effort_50"],
)
@pytest.mark.slow
def test_urdf_limits_are_respected_or_the_optimizer_fails_honestly(
    name: str, text: str, check: str, tmp_path: Path
) -> None:
    """On main: 'converged' with the knee at 0.765 rad above its 0.3 limit (same for hips
    +-0.2, effort 50 N m). Now either a gait within the limits or OptimizationFailed."""
    path = _urdf(tmp_path, name, text)
    robot = Robot(path)
    try:
        gait = optimize_gait("walking", 2.0, robot=str(path))
    except OptimizationFailed as exc:
        assert "no converged walking gait at 2.0 m/s" in str(exc)  # honest, with its reason
        return
    q, u = np.asarray(gait.trajectory.q), np.asarray(gait.trajectory.u)
    assert limit_checks(robot, q, u) == []
    if check == "knee":
        assert q[:, [4, 6]].max() <= 0.3 + 1e-6
    elif check == "hip":
        assert np.abs(q[:, [3, 5]]).max() <= 0.2 + 1e-6
    else:
        assert np.abs(u).max() <= 50 * (1 + 1e-6)


@pytest.mark.slow
def test_an_effort_limit_that_binds_gives_a_walk_within_it() -> None:
    """Effort 50 N m at 1.2 m/s (the human's optimum there needs more): a converged walk whose
    dense torques stay within 50 N m, the nodes' bound tightened by the overshoot between
    them, and that costs more than the unlimited one."""
    import tempfile

    with tempfile.TemporaryDirectory() as folder:
        path = _urdf(Path(folder), "effort50", HUMAN.replace('effort="1000"', 'effort="50"'))
        gait = optimize_gait("walking", 1.2, robot=str(path))
        free = optimize_gait("walking", 1.2)
    assert gait.converged
    assert free.metrics["u_max"] > 50.0
    assert gait.metrics["u_max"] <= 50.0 * (1 + 1e-6)
    assert gait.metrics["cot"] > free.metrics["cot"]


def test_an_unconverged_solve_is_not_corrected_for_its_efforts(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """Effort 50 N m at 1.2 m/s, stopped after 10 iterations: the point's torques are far
    beyond 50 N m but it is no optimum to correct. On main the effort correction solved the
    limited NLP again from it 3 times, each with the same iteration budget (a random start
    of a sweep: 1000 instead of 250 iterations); now the one solve is the answer."""
    path = _urdf(tmp_path, "effort50", HUMAN.replace('effort="1000"', 'effort="50"'))
    problem = problem_for(str(path), "walking")
    budgets: list[int | None] = []
    solve = NLP.solve

    def recording(self, guess, params, multipliers=None, max_iterations=None, guessed=False):
        budgets.append(max_iterations)
        return solve(self, guess, params, multipliers, max_iterations, guessed)

    monkeypatch.setattr(NLP, "solve", recording)
    gait = problem.optimize(1.2, c_P=DEFAULT_C_P, max_iterations=10)
    assert not gait.converged
    assert gait.metrics["u_max"] > 50.0  # beyond the limit: a correction would have run
    assert budgets == [10]


def test_the_dense_check_finds_a_joint_beyond_its_limits(tmp_path: Path) -> None:
    """The default walk checked against a knee limit of 0.3 rad and efforts of 50 N m."""
    gait = optimal_gait("walking", 2.0)
    text = _limit("knee", 0.0, 0.3).replace('effort="1000"', 'effort="50"')
    robot = Robot(_urdf(tmp_path, "tight", text))
    reasons = limit_checks(robot, np.asarray(gait.trajectory.q), np.asarray(gait.trajectory.u))
    assert any("left_knee beyond its position limit" in r for r in reasons)
    assert any("beyond its effort limit 50 N m" in r for r in reasons)
    assert limit_checks(Robot(HUMAN_URDF), gait.trajectory.q, gait.trajectory.u) == []


@pytest.mark.parametrize("gait", ["walking", "running"])
def test_default_gaits_are_unchanged_by_the_shipped_limits(gait: str, tmp_path: Path) -> None:
    """The human's limits never bind: its gaits at 2 m/s are those of the same robot without
    any limit (continuous joints), to the optimizer's tolerance."""
    found = optimal_gait(gait, 2.0)
    free = optimize_gait(gait, 2.0, robot=str(_urdf(tmp_path, "free", _continuous())))
    for key in ("cot", "delta", "step_length", "step_duration"):
        assert found.metrics[key] == pytest.approx(free.metrics[key], rel=1e-6), key
    assert found.metrics["u_max"] == pytest.approx(free.metrics["u_max"], rel=1e-5)


def test_check_robot_reports_the_limits(tmp_path: Path, capfd: pytest.CaptureFixture[str]) -> None:
    """check-robot lists each joint's position and effort limits (none for continuous)."""
    assert main(["check-robot", str(HUMAN_URDF)]) == 0
    out, _ = capfd.readouterr()
    assert "left_knee: position [0, 2.6] rad, effort 1000 N m" in out
    assert main(["check-robot", str(_urdf(tmp_path, "cont", _continuous()))]) == 0
    out, _ = capfd.readouterr()
    assert "left_hip: position unlimited (continuous joint), effort unlimited" in out


def test_continuous_joints_are_revolute_joints_without_limits(tmp_path: Path) -> None:
    """ROS/MATLAB toolchains write continuous hips and knees: same robot, no limits."""
    robot, human = Robot(_urdf(tmp_path, "cont", _continuous())), Robot(HUMAN_URDF)
    assert robot.coordinates == human.coordinates
    assert np.all(np.isinf(robot.position_limits)) and np.all(np.isinf(robot.effort_limits))
    q = np.array([0.1, 0.9, 0.2, 0.3, 0.4, -0.2, 0.7])
    assert np.allclose(robot.mass_matrix(q), human.mass_matrix(q), atol=1e-12)


def _mimic() -> str:
    return HUMAN.replace(
        '<limit lower="0" upper="2.6" effort="1000" velocity="30" />\n  </joint>\n'
        '  <link name="right_shank">',
        '<limit lower="0" upper="2.6" effort="1000" velocity="30" />\n'
        '    <mimic joint="left_knee" multiplier="1" offset="0"/>\n  </joint>\n'
        '  <link name="right_shank">',
    )


def _inertia(link: str, **values: str) -> str:
    """The human URDF with attributes of one link's <inertial> replaced."""
    start = HUMAN.index(f'<link name="{link}">')
    end = HUMAN.index("</inertial>", start)
    block = HUMAN[start:end]
    for key, value in values.items():
        tag = "mass" if key == "mass" else "inertia"
        attr = "value" if key == "mass" else key
        block = re.sub(rf'(<{tag} [^>]*\b{attr}=")[^"]*"', rf'\g<1>{value}"', block)
    return HUMAN[:start] + block + HUMAN[end:]


@pytest.mark.parametrize(
    ("name", "text", "words"),
    [
        ("mimic", _mimic(), ("right_knee", "mimics", "left_knee")),
        ("thigh_negative", _inertia("left_thigh", mass="-8"), ("left_thigh", "mass -8")),
        ("shank_iyy", _inertia("left_shank", iyy="-0.5"), ("left_shank", "iyy is -0.5")),
        ("trunk_massless", _inertia("trunk", mass="0"), ("trunk", "positive mass")),
    ],
    ids=["mimic", "thigh_mass_-8", "shank_iyy_-0.5", "trunk_mass_0"],
)
def test_mimic_joints_and_non_physical_inertia_are_refused_at_load(
    name: str, text: str, words: tuple[str, ...], tmp_path: Path, capfd
) -> None:
    """check-robot said ok and optimize ran for minutes; now exit 2 with one line naming it."""
    path = _urdf(tmp_path, name, text)
    with pytest.raises(RobotModelError):
        Robot(path)
    assert main(["check-robot", str(path)]) == 2
    _, err = capfd.readouterr()
    line = err.strip()
    assert "\n" not in line and line.startswith(ERROR), err
    for word in words:
        assert word in line, line


# ---- resume, names, settings, lock ---------------------------------------------------------------


def test_a_reused_gait_is_verified_against_its_samples() -> None:
    """An edited cot (or step, torque) disagrees with the file's own samples; the true one
    agrees (walking and running)."""
    robot = Robot(HUMAN_URDF)
    for kind in ("walking", "running"):
        gait = optimal_gait(kind, 2.0)
        assert verify_gait(gait, robot) == ""
        for key, factor in (("cot", 0.9), ("u_max", 1.2), ("step_length", 1.01)):
            edited = type(gait).from_dict(
                {**gait.to_dict(), "metrics": {**gait.metrics, key: gait.metrics[key] * factor}}
            )
            assert key in verify_gait(edited, robot)


def test_the_peak_torque_of_a_file_includes_the_flights_first_instant() -> None:
    """A file samples running's flight from its second instant on (the lift-off instant is
    the stance's last sample), and the torque jumps there: the flight's torque at lift-off,
    often the peak, is extrapolated from its first samples. Without it, running at 1.5 and
    1.6 m/s disagreed with their files (u_max 534.76 against 524.56 N m) and a resumed sweep
    recomputed them."""
    t = np.linspace(0.0, 1.0, 11)
    lift_off = 0.6
    stance = np.column_stack([10.0 * t, -t, 0 * t, t])
    flight = np.column_stack([-500.0 + 40.0 * (t - lift_off), 0 * t, 0 * t, 0 * t])
    in_flight = t > lift_off + 1e-12
    u = np.where(in_flight[:, None], flight, stance)
    phase = tuple("flight" if f else "stance" for f in in_flight)
    assert peak_torque(t, u, phase) == pytest.approx(500.0, rel=1e-12)
    assert peak_torque(t, u, ("stance",) * len(t)) == pytest.approx(496.0, rel=1e-12)


def test_an_edited_gait_file_is_recomputed_by_the_sweep(tmp_path: Path) -> None:
    """On main: 'reusing 1/1' and the edited cot in sweep.json. Now it is recomputed."""
    lines: list[str] = []
    first = run_sweep(tmp_path, speeds=[2.0], gaits=["walking"], starts=1, figures=False,
                      progress=lines.append)  # fmt: skip
    cot = first.points["walking"][0].metrics["cot"]
    path = tmp_path / "gaits" / "walking_2.000.json"
    doc = json.loads(path.read_text(encoding="utf-8"))
    doc["metrics"]["cot"] = 0.05
    path.write_text(json.dumps(doc), encoding="utf-8")
    again = run_sweep(tmp_path, speeds=[2.0], gaits=["walking"], starts=1, figures=False,
                      progress=lines.append)  # fmt: skip
    assert again.reused == 0 and again.computed == 1
    assert again.points["walking"][0].metrics["cot"] == pytest.approx(cot, rel=1e-6)
    assert any("recomputing gaits/walking_2.000.json: its cot" in line for line in lines)


def test_file_names_of_distinct_speeds_never_collide() -> None:
    """2.0001 and 2.0004 both gave walking_2.000.json; usual speeds keep their names."""
    names = file_names("walking", [2.0001, 2.0004, 2.1])
    assert len(set(names.values())) == 3
    assert names[2.0001] == "walking_2.0001.json"
    assert file_names("walking", [1.5, 2.0]) == {
        1.5: "walking_1.500.json",
        2.0: "walking_2.000.json",
    }


@pytest.mark.parametrize("change", [{"c_P": 0.005}, {"mu": 0.5}, {"robot": "other"}])
def test_a_folder_of_another_setting_is_refused(change: dict, tmp_path: Path) -> None:
    """A folder holding a sweep of another c_P, mu or robot: BadInput naming the folder."""
    robot = Robot(HUMAN_URDF)
    doc = {"robot": {"urdf_sha256": robot.urdf_sha256}, "c_P": 0.002081, "mu": 0.8}
    if "robot" in change:
        doc["robot"]["urdf_sha256"] = "0" * 64
    else:
        doc.update(change)
    (tmp_path / "sweep.json").write_text(json.dumps(doc), encoding="utf-8")
    with pytest.raises(BadInput, match=re.escape(str(tmp_path))):
        run_sweep(tmp_path, speeds=[2.0], gaits=["walking"], c_P=0.002081, mu=0.8,
                  figures=False, progress=lambda _: None)  # fmt: skip


def test_a_folder_with_gaits_of_another_c_p_is_refused(tmp_path: Path) -> None:
    """No sweep.json, but gaits/ holds a gait of another c_P: BadInput naming the folder."""
    import dataclasses

    gait = dataclasses.replace(optimal_gait("walking", 2.0), c_P=0.005)
    save_gait(gait, tmp_path / "gaits" / "walking_2.000.json")
    with pytest.raises(BadInput, match=r"another c_P \(0.005, here 0.002081\)"):
        run_sweep(tmp_path, speeds=[2.0], gaits=["walking"], c_P=0.002081, figures=False,
                  progress=lambda _: None)  # fmt: skip


def test_a_second_sweep_into_a_locked_folder_is_refused(
    tmp_path: Path, capfd: pytest.CaptureFixture[str]
) -> None:
    """Two sweeps into one folder: the second exits 2 naming the folder (fcntl lock)."""
    (tmp_path / "gaits").mkdir()
    with open(tmp_path / LOCK_FILE, "a+", encoding="utf-8") as held:
        fcntl.flock(held, fcntl.LOCK_EX | fcntl.LOCK_NB)
        held.write("12345\n")
        held.flush()
        code = main(["sweep", "--speeds", "2.0", "--gaits", "walking", "--out", str(tmp_path)])
    _, err = capfd.readouterr()
    assert code == 2
    assert "another sweep (pid 12345) is writing into" in err and str(tmp_path) in err


def test_file_names_of_a_fine_range_keep_three_decimals() -> None:
    """Speeds 1 mm/s apart keep gait_file_name's names (resume of older folders works)."""
    speeds = [round(1.5 + 0.001 * k, 10) for k in range(50)]
    names = file_names("running", speeds)
    assert all(names[v] == f"running_{v:.3f}.json" for v in speeds)


# ---- URDFs as other tools write them ------------------------------------------------------------


def _rotated_zero_pose() -> str:
    """The human with its torso along the root frame's -x, thighs sideways (hip origins keep
    the root's rotation) and shanks pointing up at q = 0 (knee origins turned by pi), every
    hip and knee ``continuous``: physically the same robot, with q = 0 far from standing."""
    text = _continuous()
    text = text.replace(
        '<origin xyz="0 0 0.3245184" rpy="0 0 0" />\n      <mass value="54.24" />\n'
        '      <inertia ixx="3.58602257769" ixy="0" ixz="0" iyy="3.58602257769" iyz="0" '
        'izz="0.717204515539" />',
        '<origin xyz="-0.3245184 0 0" rpy="0 0 0" />\n      <mass value="54.24" />\n'
        '      <inertia ixx="0.717204515539" ixy="0" ixz="0" iyy="3.58602257769" iyz="0" '
        'izz="3.58602257769" />',
    )
    return text.replace(
        '<origin xyz="0 0 -0.441" rpy="0 0 0" />',
        f'<origin xyz="0 0 -0.441" rpy="0 {math.pi!r} 0" />',
    )


# q of the rotated robot = q of the human + this (7,): pitch + pi/2, hips - pi/2, knees - pi
ROTATED_OFFSET = np.array([0, 0, math.pi / 2, -math.pi / 2, -math.pi, -math.pi / 2, -math.pi])


def test_standing_pose_is_found_from_the_geometry(tmp_path: Path) -> None:
    """The rotated robot stands at the offsets and has the human's physics there (M, COM)."""
    robot, human = Robot(_urdf(tmp_path, "rotated", _rotated_zero_pose())), Robot(HUMAN_URDF)
    assert np.allclose(robot.standing, ROTATED_OFFSET, atol=1e-12)
    assert np.allclose(human.standing, 0.0)
    assert "q = 0 is not standing; standing (from the geometry) at pitch +1.571" in robot.summary()
    assert "not standing" not in human.summary()
    rng = np.random.default_rng(3)
    for _ in range(5):
        q = np.concatenate([[0.0, 1.0], rng.uniform(-0.5, 0.5, 5)])
        assert np.allclose(robot.mass_matrix(q + ROTATED_OFFSET), human.mass_matrix(q), atol=1e-9)
        assert np.allclose(robot.com(q + ROTATED_OFFSET), human.com(q), atol=1e-12)
        for leg in (0, 1):
            assert np.allclose(
                robot.foot_position(q + ROTATED_OFFSET, leg), human.foot_position(q, leg)
            )


@pytest.mark.slow
def test_walking_of_a_robot_not_standing_at_zero_is_the_humans_up_to_the_offset(
    tmp_path: Path,
) -> None:
    """On main the guesses assumed legs hanging down at q = 0. Now the rotated robot's optimal
    walk at 2 m/s is the human's: same cot and step, joints shifted by the offsets."""
    path = _urdf(tmp_path, "rotated", _rotated_zero_pose())
    gait, human = optimize_gait("walking", 2.0, robot=str(path)), optimal_gait("walking", 2.0)
    for key in ("cot", "step_length", "delta", "u_max"):
        assert gait.metrics[key] == pytest.approx(human.metrics[key], rel=1e-6), key
    q, qh = np.asarray(gait.trajectory.q), np.asarray(human.trajectory.q)
    assert np.allclose(q[:, 2:] - qh[:, 2:], ROTATED_OFFSET[2:], atol=1e-5)


def _without_feet() -> str:
    """The human without its massless foot links: the sole is only the shank's end."""
    return re.sub(
        r'\s*<joint name="\w+_ankle".*?</joint>\s*<link name="\w+_foot">.*?</link>',
        "",
        HUMAN,
        flags=re.S,
    )


def test_check_robot_suggests_a_foot_point_when_there_is_no_foot(
    tmp_path: Path, capfd: pytest.CaptureFixture[str]
) -> None:
    """No sole frame: exit 2, and the mapping entry of the far end of the shank's cylinder."""
    path = _urdf(tmp_path, "nofoot", _without_feet())
    assert main(["check-robot", str(path)]) == 2
    _, err = capfd.readouterr()
    assert '"foot": {"link": "left_shank", "xyz": [0.0, 0.0, -0.513]}' in err, err


def test_a_foot_point_on_the_shank_is_the_humans_foot(tmp_path: Path) -> None:
    """ "foot": {"link": ..., "xyz": ...} in the mapping adds the frame: the human's feet, and
    the gait file's foot name rebuilds the same robot."""
    from planar_biped.model.mapping import legs_mapping

    path = _urdf(tmp_path, "nofoot", _without_feet())
    mapping = {"legs": [{"foot": {"link": f"{side}_shank", "xyz": [0, 0, -0.513]}}
                        for side in ("left", "right")]}  # fmt: skip
    robot, human = Robot(path, mapping=mapping), Robot(HUMAN_URDF)
    q = np.array([0.1, 0.95, 0.1, 0.3, 0.5, -0.4, 0.2])
    for leg in (0, 1):
        assert np.allclose(robot.foot_position(q, leg), human.foot_position(q, leg), atol=1e-12)
    feet = [leg.foot for leg in robot.legs]
    assert feet == ["left_shank@0.0,0.0,-0.513", "right_shank@0.0,0.0,-0.513"]
    legs = [(leg.hip, leg.knee) for leg in robot.legs]
    again = Robot(path, mapping=legs_mapping(legs, feet))
    assert np.allclose(again.foot_position(q, 1), human.foot_position(q, 1), atol=1e-12)


def test_check_robot_says_where_contact_is_for_a_collision_sphere_foot(
    tmp_path: Path, capfd: pytest.CaptureFixture[str]
) -> None:
    """A foot carrying a collision sphere is not ignored silently: contact is at the frame."""
    text = HUMAN.replace(
        '<link name="left_foot">',
        '<link name="left_foot">\n    <collision><geometry>'
        '<sphere radius="0.03"/></geometry></collision>',
    )
    assert main(["check-robot", str(_urdf(tmp_path, "sphere", text))]) == 0
    out, _ = capfd.readouterr()
    assert "note: foot 'left_foot' carries a collision sphere (radius 0.03 m)" in out
    assert "contact is at the foot frame" in out


def test_a_sweep_with_a_crashing_point_still_writes_its_table_and_figures(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """On main one crashing point (3.5 m/s) aborted the sweep: no table, no figures. Now it
    fails with its reason and the sweep ends with sweep.json, table1.md and the figures."""
    import planar_biped.study.executor as executor

    real = executor.optimize_start  # the sweep runs a point's starts as tasks of their own

    def crashing(gait: str, speed: float, start: int, **options):
        if speed == 3.5:
            raise ValueError("need at least one array to concatenate")
        return real(gait, speed, start, **options)

    monkeypatch.setattr(executor, "optimize_start", crashing)
    result = run_sweep(tmp_path, speeds=[2.0, 3.5], gaits=["walking"], starts=1,
                       progress=lambda _: None)  # fmt: skip
    assert [p.converged for p in result.points["walking"]] == [True, False]
    doc = json.loads((tmp_path / "sweep.json").read_text(encoding="utf-8"))
    assert "internal error" in doc["gaits"]["walking"][1]["reason"]
    assert (tmp_path / "table1.md").is_file()
    assert list(tmp_path.glob("*.png"))
