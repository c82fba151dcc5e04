"""The collocation limit of the convergence study: the same gaits with free torques in time.

A direct collocation with free torques (:func:`planar_biped.collocation.optimize.
optimize_collocation`) contains every Bézier degree, so its optimum bounds them all from below.
Each (gait, speed) is solved once into ``DIR/<gait>_<speed>.json`` (a converged gait file,
reused when the study is run again); a point that does not solve is recorded with its one-line
reason, never as a limit. Walking and running at 2 m/s first; the transition only when both
gaits solve at :data:`LIMIT_SPEEDS`.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

from planar_biped.defaults import DEFAULT_SETTINGS, ProblemSettings
from planar_biped.errors import PlanarBipedError
from planar_biped.gait import load_gait, save_gait
from planar_biped.paper import PAPER_SPEED
from planar_biped.study.braking import braking_of
from planar_biped.study.results import Point, transition

LIMIT_SPEEDS = (1.2, 1.4, 1.6, 1.8, 2.0, 2.2, 2.4)  # [m/s] for the collocation's crossing


def _solve(folder: Path, gait: str, speed: float, robot: str, c_P: float,
           settings: ProblemSettings) -> tuple:  # fmt: skip
    """(gait or None, reason) of one collocation point, from its file when already solved."""
    path = folder / f"{gait}_{speed:.3f}.json"
    if path.is_file():
        try:
            return load_gait(path), ""
        except PlanarBipedError:
            pass
    try:
        from planar_biped.collocation.optimize import optimize_collocation
    except ImportError as exc:
        return None, f"collocation unavailable ({exc})"
    try:
        found = optimize_collocation(robot, gait, speed, c_P=c_P, settings=settings)
    except (PlanarBipedError, NotImplementedError, ValueError) as exc:
        return None, str(exc).splitlines()[0] if str(exc) else type(exc).__name__
    if not found.converged:
        return None, "not converged"
    save_gait(found, path)
    return found, ""


def collocation_limit(
    folder: Path,
    robot: str,
    c_P: float,
    say: Callable[[str], None],
    settings: ProblemSettings = DEFAULT_SETTINGS,
    crossing: bool = True,
) -> dict:
    """{at_2: {gait: {cot, ... braking}}, reasons, transition, transition_reason} of the
    collocation at ``settings`` (its torque rate bound and braking cost); with ``crossing``
    the transition too, when both gaits solve at 2 m/s."""
    folder.mkdir(parents=True, exist_ok=True)
    doc: dict = {"at_2": {}, "reasons": {}, "transition": None, "transition_reason": ""}
    points: dict[str, list[Point]] = {"walking": [], "running": []}
    for gait in points:
        say(f"collocation limit: {gait} at {PAPER_SPEED} m/s")
        found, why = _solve(folder, gait, PAPER_SPEED, robot, c_P, settings)
        if found is None:
            doc["reasons"][gait] = why
            continue
        doc["at_2"][gait] = {"cot": found.metrics["cot"], "u_max": found.metrics["u_max"],
                             **braking_of(found)}  # fmt: skip
    if len(doc["at_2"]) < 2 or not crossing:
        doc["transition_reason"] = (
            "collocation did not solve both gaits at 2 m/s" if crossing else "not computed"
        )
        return doc
    for gait, pts in points.items():
        for v in LIMIT_SPEEDS:
            say(f"collocation limit: {gait} at {v} m/s")
            found, why = _solve(folder, gait, v, robot, c_P, settings)
            point = Point(gait, v, converged=found is not None, reason=why)
            if found is not None:
                point.metrics = dict(found.metrics)
            pts.append(point)
    doc["transition"], doc["transition_reason"] = transition(points)
    doc["curves"] = {
        g: [[p.speed, p.metrics["cot"]] for p in pts if p.converged] for g, pts in points.items()
    }
    return doc


__all__ = ["LIMIT_SPEEDS", "collocation_limit"]
