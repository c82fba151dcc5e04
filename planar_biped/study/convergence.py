"""How the result converges as the parametrization grows (``planar-biped convergence``).

The Bézier degrees are a modelling choice of the paper (6 in stance, 3 in flight), not a
property of the robot: every degree is a subset of the next, so the optimal cost of transport
can only fall as they grow, and with it the walk-to-run transition speed may move. This study
runs one sweep (:func:`~planar_biped.study.sweep.run_sweep`, resumable, Dask or local workers,
progress) per setting into its own subfolder:

- stance degrees 4 ... 12 at flight degree 3 and flight degrees 3 ... 6 at stance degree 6,
  the URDF's limits only (answer: where does the transition converge, with the paper's cost);
- at the paper's degree and the highest stance degree, (b) a torque rate bound of a real
  actuator (3e4 N m/s) and (c) a cost that charges braking, k = 1 (k max(-P, 0) added to
  eq. 6's max(P, 0)): how much of the gain beyond degree 6 is bought with braking spikes.

Per setting it records the transition speed [m/s] (with the braking cost: where the charged
cost crosses), the walking and running cot (eq. 6) at 2 m/s, and on those two gaits' file
samples the braking they do: w_brake = sum_i int max(-P_i, 0) dt / (m g l_step), P_i = c_P
u_i^2 + u_i qdot_i, the share of the step spent braking hard (some joint at P_i < 0 with
|u_i| >= half the gait's peak torque) and the largest torque rate within a phase [N m/s].
Beside them, the collocation limit (free torques in time,
:func:`planar_biped.collocation.optimize.optimize_collocation`) where it solves. Writes
``DIR/convergence.json``, its tables ``DIR/convergence.md`` and the figures after every
setting, and ``DIR/claims.md`` (:mod:`planar_biped.study.claims_table`) after the sweeps.
"""

from __future__ import annotations

import dataclasses
import json
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from planar_biped.defaults import (
    DEFAULT_C_P,
    DEFAULT_DEGREE,
    DEFAULT_ROBOT,
    DEFAULT_SETTINGS,
    FLIGHT_DEGREE,
    SWEEP_STARTS,
    ProblemSettings,
)
from planar_biped.files import atomic_write_text
from planar_biped.gait import load_gait
from planar_biped.paper import PAPER_SPEED, PAPER_TRANSITION_SPEED
from planar_biped.study.braking import braking_of
from planar_biped.study.results import Point, transition
from planar_biped.study.sweep import parse_speeds, run_sweep

DEFAULT_CONVERGENCE_SPEEDS = "1.2:2.4:0.1"  # [m/s]: at degree 9-10 the crossing is near 1.35
STANCE_DEGREES = tuple(range(4, 13))
FLIGHT_DEGREES = (3, 4, 5, 6)
ACTUATOR_RATE = 3e4  # [N m/s] variant (b): a real actuator's torque rate bound
BRAKING_COST = 1.0  # variant (c): braking charged as driving, |P|


@dataclass(frozen=True)
class Setting:
    """One sweep of the study: its family and the NLP settings it changes."""

    family: str  # "stance degree", "flight degree", "torque rate", "braking cost"
    degree: int = DEFAULT_DEGREE
    flight_degree: int = FLIGHT_DEGREE
    max_torque_rate: float | None = None
    braking_cost: float = 0.0

    @property
    def name(self) -> str:
        """The subfolder: stance6_flight3, stance12_flight3_rate30000, ..._brake1."""
        rate = f"_rate{self.max_torque_rate:g}" if self.max_torque_rate else ""
        brake = f"_brake{self.braking_cost:g}" if self.braking_cost else ""
        return f"stance{self.degree}_flight{self.flight_degree}{rate}{brake}".replace(".", "p")

    def settings(self) -> ProblemSettings:
        return dataclasses.replace(
            DEFAULT_SETTINGS,
            degree=self.degree,
            flight_degree=self.flight_degree,
            max_torque_rate=self.max_torque_rate,
            braking_cost=self.braking_cost,
        )


def study_settings(
    stance: tuple[int, ...] = STANCE_DEGREES,
    flight: tuple[int, ...] = FLIGHT_DEGREES,
    variants: bool = True,
) -> list[Setting]:
    """The study's sweeps, each once, the most telling first: the paper's 6/3, the highest
    stance degree and the one between, then (with ``variants``) the torque rate and braking
    variants at the paper's degree and the highest, then the other degrees."""
    top = max(stance)
    middle = min(stance, key=lambda d: abs(d - (DEFAULT_DEGREE + top) / 2))
    first = [Setting("stance degree", d) for d in dict.fromkeys((DEFAULT_DEGREE, top, middle))]
    rest = [Setting("stance degree", d) for d in sorted(stance)]
    rest += [Setting("flight degree", flight_degree=f) for f in flight if f != FLIGHT_DEGREE]
    extra = []
    if variants:
        for d in dict.fromkeys((DEFAULT_DEGREE, top)):
            extra.append(Setting("torque rate", d, max_torque_rate=ACTUATOR_RATE))
            extra.append(Setting("braking cost", d, braking_cost=BRAKING_COST))
    return list(dict.fromkeys(first + extra + rest))


def _charged(points: dict[str, list[Point]], folder: Path, k: float) -> dict[str, list[Point]]:
    """The points with the charged cost cot + k w_brake (from each gait file) as their cot."""
    out = {}
    for gait, pts in points.items():
        out[gait] = []
        for p in pts:
            q = dataclasses.replace(p, metrics=dict(p.metrics))
            if p.converged and p.gait_file:
                brake = braking_of(load_gait(folder / p.gait_file))["w_brake"]
                q.metrics["cot"] = p.metrics["cot"] + k * brake
            out[gait].append(q)
    return out


def _row(setting: Setting, result, folder: Path) -> dict:
    """The study's record of one finished sweep."""
    points = result.points
    crossing, reason = result.transition, result.transition_reason
    if setting.braking_cost:
        crossing, reason = transition(_charged(points, folder, setting.braking_cost))
    at_2 = {}
    for gait, pts in points.items():
        p = next((p for p in pts if p.converged and abs(p.speed - PAPER_SPEED) < 1e-9), None)
        if p is not None:
            at_2[gait] = {"cot": p.metrics["cot"], "u_max": p.metrics["u_max"],
                          **braking_of(load_gait(folder / p.gait_file))}  # fmt: skip
    curves = {g: [[p.speed, p.metrics["cot"]] for p in pts if p.converged]
              for g, pts in points.items()}  # fmt: skip
    return {
        "name": setting.name,
        **dataclasses.asdict(setting),
        "transition": crossing,
        "transition_reason": reason,
        "converged": {g: sum(p.converged for p in pts) for g, pts in points.items()},
        "at_2": at_2,
        "curves": curves,
    }


def run_convergence(
    directory,
    *,
    speeds: list[float] | None = None,
    robot: str = DEFAULT_ROBOT,
    c_P: float = DEFAULT_C_P,
    jobs: int = 1,
    scheduler: str | None = None,
    starts: int = SWEEP_STARTS,
    settings: list[Setting] | None = None,
    collocation: bool = True,
    collocation_speeds: tuple[float, ...] | None = None,
    collocation_starts: int = 1,
    progress: Callable[[str], None] | None = None,
) -> dict:
    """Run (or resume) every setting's sweep into ``directory``/<setting>/, the collocation
    limit beside them (its crossing at ``collocation_speeds`` [m/s], default
    :data:`~planar_biped.study.convergence_limit.LIMIT_SPEEDS`, each point from
    ``collocation_starts`` Bézier optima: stance degrees 6, 9, ...), and write
    convergence.json and the figures; returns the document."""
    out = Path(directory)
    speeds = speeds or parse_speeds(DEFAULT_CONVERGENCE_SPEEDS)
    say = progress or (lambda _line: None)
    todo = study_settings() if settings is None else settings
    doc = {"c_P": c_P, "robot": robot, "speeds": speeds, "paper_transition":
           PAPER_TRANSITION_SPEED, "settings": [], "collocation": None}  # fmt: skip
    for k, setting in enumerate(todo, 1):
        say(f"convergence setting {k}/{len(todo)}: {setting.name}")
        result = run_sweep(out / setting.name, speeds=speeds, gaits=["walking", "running"],
                           robot=robot, c_P=c_P, jobs=jobs, scheduler=scheduler, starts=starts,
                           settings=setting.settings(), figures=False, maneuvers=False,
                           progress=progress)  # fmt: skip
        doc["settings"].append(_row(setting, result, out / setting.name))
        write_convergence(out, doc)
    from planar_biped.study.claims_table import write_claims

    write_claims(out, doc, robot, "planar-biped convergence")
    if collocation:
        from planar_biped.study.convergence_limit import LIMIT_SPEEDS, collocation_limit

        doc["collocation"] = collocation_limit(
            out / "collocation", robot, c_P, say, jobs=jobs, scheduler=scheduler,
            speeds=tuple(collocation_speeds or LIMIT_SPEEDS),
            starts=collocation_starts)  # fmt: skip
        write_convergence(out, doc)
        doc["collocation_variants"] = {}
        for family, change in (("torque rate", {"max_torque_rate": ACTUATOR_RATE}),
                               ("braking cost", {"braking_cost": BRAKING_COST})):  # fmt: skip
            variant = dataclasses.replace(DEFAULT_SETTINGS, **change)
            where = out / f"collocation_{family.replace(' ', '_')}"
            doc["collocation_variants"][family] = collocation_limit(
                where, robot, c_P, say, variant, crossing=False, jobs=jobs, scheduler=scheduler
            )
            write_convergence(out, doc)
    return doc


def write_convergence(out: Path, doc: dict) -> None:
    """convergence.json, its tables (convergence.md) and the two figures (transition against
    degree with the collocation limit; the Fig. 3a curves per stance degree)."""
    from planar_biped.study.convergence_report import convergence_markdown

    atomic_write_text(out / "convergence.json", json.dumps(doc, indent=1) + "\n")
    atomic_write_text(out / "convergence.md", convergence_markdown(doc, "planar-biped convergence"))
    from planar_biped.viz.convergence_plots import curves_figure, transition_figure
    from planar_biped.viz.plots import save_png

    save_png(transition_figure(doc), out / "convergence_transition.png")
    save_png(curves_figure(doc), out / "convergence_curves.png")


__all__ = ["Setting", "run_convergence", "study_settings", "write_convergence"]
