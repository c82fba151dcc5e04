"""``optimize_collocation(starts=K)``: solves from the Bézier optima of stance degrees D, D + 3,
... and keeps the cheapest converged gait, every start's outcome in its parameters.

The collocation NLP is not convex: from the Bézier optima of stance degrees 6, 9 and 12 it
reaches local optima a few per cent apart, so which start was kept must be on record.
"""

from __future__ import annotations

import dataclasses

import pytest

from planar_biped.collocation import optimize as collocation
from planar_biped.defaults import DEFAULT_SETTINGS
from planar_biped.errors import BadInput, OptimizationFailed


@dataclasses.dataclass(frozen=True)
class _Gait:
    """What the multi-start reads of a gait: its cot, parameters, solver record, convergence."""

    metrics: dict
    parameters: dict = dataclasses.field(default_factory=dict)
    solver: dict = dataclasses.field(default_factory=dict)
    converged: bool = True


def _fake_solves(monkeypatch, outcomes: dict[int, tuple[float, bool]]) -> list[int]:
    """Bézier starts and collocation solves replaced: the start of stance degree D has cot
    D / 100, its collocation the (cot, converged) of ``outcomes[D]``; returns the degrees
    the Bézier starts were asked for."""
    asked: list[int] = []

    def bezier_start(_spec, _gait, _speed, settings, _c_P, _mu):
        asked.append(settings.degree)
        return _Gait({"cot": settings.degree / 100}, {"degree": settings.degree})

    def from_start(_search, start, *_mesh):
        cot, converged = outcomes[start.parameters["degree"]]
        solver = {"total_time": 1.0, "status": "fake", "reasons": ["fake reason"]}
        return _Gait({"cot": cot}, {"mesh_change": 1e-4}, solver, converged)

    monkeypatch.setattr(collocation, "_bezier_start", bezier_start)
    monkeypatch.setattr(collocation, "_from_start", from_start)
    return asked


def test_the_cheapest_converged_start_is_kept_and_every_start_recorded(monkeypatch):
    """Degree 9's solve is cheapest but did not converge: degree 12's (0.115) is kept, not it,
    nor degree 6's dearer one."""
    asked = _fake_solves(monkeypatch, {6: (0.120, True), 9: (0.110, False), 12: (0.115, True)})
    gait = collocation.optimize_collocation(gait="walking", speed=2.0, starts=3)
    assert asked == [DEFAULT_SETTINGS.degree + 3 * k for k in range(3)] == [6, 9, 12]
    assert gait.metrics["cot"] == 0.115
    assert gait.parameters["start"] == "Bézier optimum, stance degree 12"
    records = gait.parameters["starts"]
    assert [r["cot"] for r in records] == [0.120, 0.110, 0.115]
    assert [r["converged"] for r in records] == [True, False, True]
    assert [r["start_cot"] for r in records] == [0.06, 0.09, 0.12]
    assert gait.solver["warm_start_cot"] == 0.12


def test_a_given_warm_start_is_the_first_start(monkeypatch):
    asked = _fake_solves(monkeypatch, {5: (0.100, True), 9: (0.105, True)})
    warm = _Gait({"cot": 0.05}, {"degree": 5})
    gait = collocation.optimize_collocation(gait="walking", speed=2.0, starts=2, warm_start=warm)
    assert asked == [9]  # start 0 is the given gait, start 1 the degree D + 3 optimum
    assert gait.parameters["start"] == "the given warm start"
    assert gait.metrics["cot"] == 0.100


def test_no_converged_start_raises_with_the_first_starts_best_point(monkeypatch):
    _fake_solves(monkeypatch, {6: (0.09, False), 9: (0.08, False)})
    with pytest.raises(OptimizationFailed, match="no converged walking collocation") as failed:
        collocation.optimize_collocation(gait="walking", speed=2.0, starts=2)
    assert failed.value.best.metrics["cot"] == 0.09
    assert len(failed.value.best.parameters["starts"]) == 2


@pytest.mark.parametrize("starts", [0, -1, 1.5, True, "2"])
def test_a_bad_number_of_starts_is_one_line(starts):
    with pytest.raises(BadInput, match="starts must be a positive integer"):
        collocation.optimize_collocation(gait="walking", speed=2.0, starts=starts)


@pytest.mark.slow
def test_two_real_starts_on_a_coarse_mesh_keep_the_cheaper():
    """From the Bézier optima of degrees 6 and 9 (16 intervals, two local refinements, no 2 N
    check): both converge, and the kept gait is the cheaper of the two, as its record says."""
    gait = collocation.optimize_collocation(
        gait="walking", speed=2.0, intervals=16, refinements=2, max_intervals=30,
        check_mesh=False, starts=2,
    )  # fmt: skip
    records = gait.parameters["starts"]
    assert [r["start"] for r in records] == [
        "Bézier optimum, stance degree 6", "Bézier optimum, stance degree 9"]  # fmt: skip
    assert all(r["converged"] for r in records)
    assert gait.metrics["cot"] == min(r["cot"] for r in records)
    assert records[1]["start_cot"] < records[0]["start_cot"]  # degree 9's Bézier is cheaper


def test_a_start_without_a_bezier_optimum_is_recorded_and_the_others_stand(monkeypatch):
    """The degree-9 Bézier start fails outright (no best point): recorded as not converged,
    with its reason, and the degree-6 and degree-12 starts decide."""
    _fake_solves(monkeypatch, {6: (0.120, True), 12: (0.115, True)})
    real = collocation._bezier_start

    def no_degree_9(spec, gait, speed, settings, c_P, mu):
        if settings.degree == 9:
            raise OptimizationFailed("no converged walking gait at 2.0 m/s: test", best=None)
        return real(spec, gait, speed, settings, c_P, mu)

    monkeypatch.setattr(collocation, "_bezier_start", no_degree_9)
    gait = collocation.optimize_collocation(gait="walking", speed=2.0, starts=3)
    assert gait.metrics["cot"] == 0.115
    failed = gait.parameters["starts"][1]
    assert failed["converged"] is False and "no converged walking gait" in failed["reason"]
