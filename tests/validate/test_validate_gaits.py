"""The 2 m/s gaits in MuJoCo, an engine nobody here wrote: what survives and what does not.

The gait files are the optimizer's; MuJoCo's soft contact, its integrator and its own
M(q), bias forces and Jacobians replace every dynamics computation of the package. The
figures are compared with the file (speed, period, friction against mu, the stance pushing
on the ground) and with physics (a push's impulse changes the momentum, a long torque delay
destabilizes the loop).
"""

from __future__ import annotations

import json

import pytest
from support.gaits import optimal_gait

mujoco = pytest.importorskip("mujoco")

from planar_biped.cli import main  # noqa: E402
from planar_biped.gait import save_gait  # noqa: E402
from planar_biped.validate import Push, validate_gait  # noqa: E402


@pytest.mark.slow
@pytest.mark.parametrize("kind", ["walking", "running"])
def test_both_2_m_s_gaits_go_20_steps_within_1_percent_of_the_file(kind):
    """20 of 20 steps at the default contact (2e-4 s, solref 5e-4 s); mean speed and period
    within 1 % of the file's; friction below mu; the stance foot always pressed on the
    ground (1 ms averages); running's flight within 10 % of the file's (walking: none)."""
    gait = optimal_gait(kind, 2.0)
    report = validate_gait(gait, steps=20)
    assert report.survived == 20, report.failure
    dev = report.deviations()
    assert abs(dev["speed"]) < 0.01 and abs(dev["period"]) < 0.01, dev
    assert all(s.friction_ratio < gait.mu for s in report.steps)
    assert all(s.min_normal_force > 0.05 * 80 * 9.81 for s in report.steps)
    flight = gait.metrics["flight_duration"]
    for step in report.steps:
        if kind == "walking":
            assert step.flight_duration == 0.0
        else:
            assert step.flight_duration == pytest.approx(flight, rel=0.1)
    assert report.holds, report.problems()


def test_a_20_ms_torque_delay_is_reported_as_a_fall():
    """Torques applied 20 ms late (the PD's time constant is 50 ms): the walking loop
    falls within 2 steps, and the report says so (verdict falls, fewer steps than asked)."""
    report = validate_gait(optimal_gait("walking", 2.0), steps=4, delay=0.02)
    assert report.survived <= 2
    assert report.verdict == "falls" and not report.holds
    assert report.failure


def test_a_forward_push_speeds_the_pushed_step_up():
    """+15 N s on the 80 kg robot at mid-stance of step 2: the centre of mass gains about
    0.19 m/s, so step 2 is faster than step 1 (unpushed) by a good part of that, and a
    backward push of the same size slows it."""
    gait = optimal_gait("running", 2.0)
    speeds = {}
    for impulse in (15.0, -15.0):
        report = validate_gait(gait, steps=2, push=Push(impulse=impulse, step=2))
        assert report.survived == 2, report.failure
        speeds[impulse] = report.steps[1].speed - report.steps[0].speed
    assert speeds[15.0] > 0.03 and speeds[-15.0] < -0.03, speeds


def test_cli_validate_exit_0_with_json_and_exit_2_on_bad_contact(tmp_path, capsys):
    """validate --steps 2 --json: exit 0 ("holds"), the JSON states its contact settings;
    a solref below twice the timestep is bad input (exit 2, one line)."""
    path = save_gait(optimal_gait("running", 2.0), tmp_path / "r.json")
    out_json = tmp_path / "v.json"
    assert main(["validate", str(path), "--steps", "2", "--json", str(out_json)]) == 0
    doc = json.loads(out_json.read_text())
    assert doc["holds"] and doc["survived"] == 2
    assert doc["settings"]["contact"]["timestep"] == 2e-4
    assert doc["settings"]["contact"]["solref"] == [5e-4, 1.0]
    capsys.readouterr()
    assert main(["validate", str(path), "--timestep", "1e-3", "--solref", "1e-3"]) == 2
    err = capsys.readouterr().err.strip()
    assert "solref" in err and len(err.splitlines()) == 1


def test_cli_validate_a_20_ms_delay_exits_1(tmp_path, capsys):
    """The command line's verdict of a fall: exit status 1, "falls" in the summary."""
    path = save_gait(optimal_gait("walking", 2.0), tmp_path / "w.json")
    assert main(["validate", str(path), "--steps", "3", "--delay", "0.02"]) == 1
    assert "verdict: falls" in capsys.readouterr().out


@pytest.mark.slow
def test_delay_compensation_keeps_walking_under_a_20_ms_delay():
    """The same 20 ms delay that makes the paper's controller fall within 2 steps: with the
    torque computed at the state the nominal model predicts 20 ms ahead, walking goes 4 of
    4 steps within 3 % of the file's speed and period (a variant, not the paper's)."""
    report = validate_gait(optimal_gait("walking", 2.0), steps=4, delay=0.02, compensate=True)
    assert report.survived == 4, report.failure
    dev = report.deviations()
    assert abs(dev["speed"]) < 0.03 and abs(dev["period"]) < 0.03, dev
