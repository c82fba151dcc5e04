"""The robustness study is resumable: finished cases are reused under the same key only."""

from __future__ import annotations

import json

import pytest
from support.gaits import optimal_gait

from planar_biped.validate import robustness as cases_module
from planar_biped.validate import run_robustness
from planar_biped.validate.robustness import recovery


@pytest.fixture
def two_cases(monkeypatch):
    """The study cut to the nominal run and one 5 N s push (at step 2); needs mujoco."""
    pytest.importorskip("mujoco")
    for name, value in (
        ("DELAYS", ()), ("COMPENSATED_DELAYS", ()), ("PUSHES", (5.0,)),
        ("MASS_SCALES", ()), ("NOISES", ()), ("EPSILONS", ()),
    ):  # fmt: skip
        monkeypatch.setattr(cases_module, name, value)


@pytest.mark.slow
def test_a_study_started_again_reuses_its_cases_and_reruns_on_other_settings(two_cases, tmp_path):
    """Second run over the same folder: nothing runs, the case files are not rewritten;
    with another number of steps every case runs again."""
    gait = optimal_gait("running", 2.0)
    said: list[str] = []
    first = run_robustness(gait, tmp_path, steps=2, push_step=2, progress=said.append)
    assert said[0] == "robustness: 0 cases reused, 2 to run"
    files = sorted((tmp_path / "cases").glob("*.json"))
    assert [f.name for f in files] == ["nominal_0.json", "push_5.json"]
    stamps = [f.stat().st_mtime_ns for f in files]
    said.clear()
    again = run_robustness(gait, tmp_path, steps=2, push_step=2, progress=said.append)
    assert said == ["robustness: 2 cases reused, 0 to run"]
    assert [f.stat().st_mtime_ns for f in files] == stamps
    assert again.records == first.records
    table = (tmp_path / "robustness.md").read_text()
    assert "| nominal |" in table and "| push | 5 N s |" in table
    assert json.loads((tmp_path / "robustness.json").read_text())["gait"] == "running"
    assert (tmp_path / "robustness.png").stat().st_size > 0
    said.clear()
    run_robustness(gait, tmp_path, steps=3, push_step=2, progress=said.append)
    assert said[0] == "robustness: 0 cases reused, 2 to run"


def test_recovery_counts_the_steps_until_the_durations_are_back():
    """Push at step 2; steps 2-3 off by 2 %, then back within 0.5 %: recovered in 2 steps;
    still off at the last step: never; a run that fell: never."""
    base = [0.3] * 6
    assert recovery([0.3, 0.306, 0.303, 0.3, 0.3, 0.3], base, 2, 6) == 2
    assert recovery([0.3, 0.306, 0.306, 0.306, 0.306, 0.306], base, 2, 6) is None
    assert recovery([0.3, 0.306], base, 2, 6) is None
    assert recovery(base, base, 2, 6) == 0


def test_a_geometric_return_has_its_ratio_as_decay_and_its_extrapolated_recovery():
    """Deviation 2 % x 0.9^k after a push at step 2 of 8: decay 0.9 a step, and within
    0.5 % after 1 + ln(4) / ln(1 / 0.9) = 14.2 steps (more than the run shows)."""
    import math

    from planar_biped.validate.robustness import decay, extrapolated_recovery

    base = [0.3] * 8
    durations = [0.3, 0.3] + [0.3 * (1 + 0.02 * 0.9**k) for k in range(6)]
    assert decay(durations, base, 2, 8) == pytest.approx(0.9, rel=1e-9)
    expected = 1 + math.log(4) / math.log(1 / 0.9)
    assert extrapolated_recovery(durations, base, 2, 8) == pytest.approx(expected, rel=1e-9)
    assert recovery(durations, base, 2, 8) is None
