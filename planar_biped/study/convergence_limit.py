"""The collocation limit of the convergence study: the same gaits with free torques in time.

A direct collocation with free torques (:func:`planar_biped.collocation.optimize.
optimize_collocation`) contains every Bézier degree, so its optimum bounds them all from below.
The limit is a collocation sweep (:func:`~planar_biped.study.collocation_sweep.
run_collocation_sweep`) into ``DIR/collocation/``: its converged gait files are reused when the
study is run again, a point that does not solve is recorded with its one-line reason, never as
a limit. With ``crossing`` it runs at the given speeds (default :data:`LIMIT_SPEEDS`: the
parametrization-free transition), else at 2 m/s only (the variants' cot).
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

from planar_biped.defaults import DEFAULT_SETTINGS, ProblemSettings
from planar_biped.gait import load_gait
from planar_biped.paper import PAPER_SPEED
from planar_biped.study.braking import braking_of
from planar_biped.study.collocation_sweep import run_collocation_sweep

LIMIT_SPEEDS = (1.0, 1.2, 1.4, 1.6, 1.8, 2.0, 2.2, 2.4)  # [m/s] default of the crossing


def collocation_limit(
    folder: Path,
    robot: str,
    c_P: float,
    say: Callable[[str], None],
    settings: ProblemSettings = DEFAULT_SETTINGS,
    crossing: bool = True,
    jobs: int = 1,
    scheduler: str | None = None,
    speeds: tuple[float, ...] = LIMIT_SPEEDS,
    starts: int = 1,
) -> dict:
    """{at_2: {gait: {cot, u_max, braking ...}}, reasons, transition, transition_reason,
    curves} of the collocation at ``settings`` (its torque rate bound and braking cost), on
    ``jobs`` workers or a Dask ``scheduler``; the transition only with ``crossing``, over
    ``speeds`` [m/s] (2 m/s is always among them), each point from ``starts`` Bézier optima
    (stance degrees D, D + 3, ...; the cheapest converged kept, every start's cot in
    ``starts``)."""
    speeds = sorted({*speeds, PAPER_SPEED}) if crossing else [PAPER_SPEED]
    result = run_collocation_sweep(folder, speeds=speeds, gaits=["walking", "running"],
                                   robot=robot, c_P=c_P, jobs=jobs, scheduler=scheduler,
                                   settings=settings, figures=crossing, starts=starts,
                                   progress=say)  # fmt: skip
    doc: dict = {"at_2": {}, "reasons": {}, "transition": None, "transition_reason": "",
                 "speeds": speeds, "starts": starts,
                 "local_optima": _local_optima(folder, result.points)}  # fmt: skip
    for gait, points in result.points.items():
        at_2 = next(p for p in points if p.speed == PAPER_SPEED)
        if not at_2.converged:
            doc["reasons"][gait] = at_2.reason
            continue
        found = load_gait(folder / str(at_2.gait_file))
        doc["at_2"][gait] = {"cot": found.metrics["cot"], "u_max": found.metrics["u_max"],
                             "mesh_change": found.parameters.get("mesh_change"),
                             **braking_of(found)}  # fmt: skip
    if not crossing:
        doc["transition_reason"] = "not computed"
        return doc
    doc["transition"], doc["transition_reason"] = result.transition, result.transition_reason
    doc["curves"] = {g: [[p.speed, p.metrics["cot"]] for p in pts if p.converged]
                     for g, pts in result.points.items()}  # fmt: skip
    doc["mesh_changes"] = {
        g: [[p.speed, _mesh_change(folder, p)] for p in pts if p.converged]
        for g, pts in result.points.items()
    }
    return doc


def _mesh_change(folder: Path, point) -> float | None:
    """|cot(2 N) - cot(N)| / cot(N) of a converged point's gait file (the mesh rule)."""
    return load_gait(folder / str(point.gait_file)).parameters.get("mesh_change")


__all__ = ["LIMIT_SPEEDS", "collocation_limit"]


def _local_optima(folder: Path, points: dict) -> dict:
    """{gait: [[speed, [the cot of each converged start]]]}: how far apart the starts'
    local optima lie at each converged point."""
    out: dict = {}
    for gait, pts in points.items():
        rows = []
        for p in pts:
            if p.converged:
                starts = load_gait(folder / str(p.gait_file)).parameters.get("starts") or []
                rows.append([p.speed, [s["cot"] for s in starts if s["converged"]]])
        out[gait] = rows
    return out
