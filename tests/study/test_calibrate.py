"""The c_P protocol's search, on a synthetic monotone cost (the optimizer is stubbed out)."""

from __future__ import annotations

import pytest

import planar_biped.study.calibrate as calibrate_module
from planar_biped.errors import BadInput
from planar_biped.study.calibrate import calibrate
from planar_biped.viz.plots import transition_cp_figure


class _FakeGait:
    def __init__(self, c_P: float, offset: float) -> None:
        self.metrics = {"cot": offset + 20.0 * c_P, "w_stat": 20.0 * c_P}


def _stub(monkeypatch, offset: float) -> list[float]:
    calls: list[float] = []

    def fake(gait, speed, *, robot, c_P, warm_start=None):
        calls.append(c_P)
        return _FakeGait(c_P, offset)

    monkeypatch.setattr(calibrate_module, "optimize_gait", fake)
    return calls


def test_calibrate_finds_the_c_p_of_a_target_w_stat(monkeypatch) -> None:
    """w_stat = 20 c_P reaches 0.0577 at c_P = 0.002885: the bisection finds it to 1e-4."""
    _stub(monkeypatch, offset=0.1)
    result = calibrate(quantity="w_stat")
    assert result.c_P == pytest.approx(0.0577 / 20.0, rel=5e-3)
    assert abs(result.achieved - 0.0577) <= 1e-4


def test_calibrate_reports_an_unreachable_target(monkeypatch) -> None:
    """If even c_P = 0 costs more than the target, no c_P is invented: c_P is None."""
    calls = _stub(monkeypatch, offset=0.1428)
    result = calibrate(quantity="cot")
    assert result.c_P is None and "unreachable" in result.message
    assert 0.0 in calls


def test_calibrate_rejects_bad_options() -> None:
    """An unknown quantity or a non-positive target is a one-line BadInput."""
    with pytest.raises(BadInput):
        calibrate(quantity="delta")
    with pytest.raises(BadInput):
        calibrate(target=-1.0)


def test_transition_cp_figure_marks_missing_crossings() -> None:
    """The figure has the transition curve and a marker where no crossing was found."""
    rows = [
        {"c_P": 1e-3, "transition": {"speed": 1.7, "cot": 0.1}, "reason": ""},
        {"c_P": 3e-3, "transition": {"speed": 1.6, "cot": 0.1}, "reason": ""},
        {"c_P": 1e-2, "transition": None, "reason": "running is cheaper everywhere"},
    ]
    fig = transition_cp_figure(rows, 3e-3)
    ax = fig.axes[0]
    assert ax.get_xscale() == "log"
    assert any("no crossing" in t.get_text() for t in ax.texts)
