"""The paper's unknowns, each varied: how far does each move the walk-to-run transition?

The paper states neither its swing clearance, its segment table, its discretization, its
shortest flight nor its friction coefficient. Each variant changes one of them from the
package's defaults (c_P stays the calibrated default), runs the sweep machinery (so ``jobs``
and ``scheduler`` work and an interrupted study resumes), and reports the transition speed
and Table 1 at 2 m/s. Output: ``DIR/<variant>/`` (one sweep each), ``DIR/fidelity.json``,
``DIR/fidelity.md`` and ``DIR/fidelity.png``.
"""

from __future__ import annotations

import dataclasses
import json
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

from planar_biped.defaults import DEFAULT_C_P, DEFAULT_MU, DEFAULT_SETTINGS, SWEEP_STARTS
from planar_biped.files import atomic_write_text
from planar_biped.model.anthropometry import DE_LEVA_SEGMENTS, five_link_urdf
from planar_biped.paper import PAPER_TRANSITION_SPEED
from planar_biped.study.sweep import parse_speeds, run_sweep

DEFAULT_FIDELITY_SPEEDS = "1.5:2.3:0.1"  # [m/s] around the transition
TABLE_KEYS = ("cot", "w_imp", "delta", "u_max", "step_length", "step_frequency")


@dataclass(frozen=True)
class Variant:
    """One change from the defaults: a group (the unknown), a label and what it changes."""

    group: str
    label: str
    settings: dict = field(default_factory=dict)  # ProblemSettings fields
    mu: float = DEFAULT_MU
    segments: str = "winter"  # or "de_leva"

    @property
    def name(self) -> str:
        return f"{self.group}_{self.label}".replace(" ", "_").replace(".", "p")


VARIANTS = (
    Variant("baseline", "defaults"),
    *(Variant("clearance", f"{h * 100:g} cm", {"clearance": h}) for h in (0.0, 0.01, 0.05)),
    Variant("segments", "de Leva 1996", segments="de_leva"),
    *(Variant("degree", str(d), {"degree": d}) for d in (5, 7)),
    Variant("flight degree", "4", {"flight_degree": 4}),
    *(Variant("nodes", str(n), {"nodes": n}) for n in (20, 40)),
    *(Variant("min_flight", f"{t * 1000:g} ms", {"min_flight": t}) for t in (0.02, 0.05)),
    *(Variant("mu", f"{m:g}", mu=m) for m in (0.6, 1.0)),
)


def _robot_for(variant: Variant, out: Path, robot: str) -> str:
    if variant.segments == "winter":
        return robot
    path = out / "robots" / "human_de_leva.urdf"
    path.parent.mkdir(parents=True, exist_ok=True)
    atomic_write_text(path, five_link_urdf(DE_LEVA_SEGMENTS, "human_de_leva"))
    return str(path)


def run_fidelity(
    directory,
    *,
    speeds: list[float] | None = None,
    robot: str = "human_five_link",
    c_P: float = DEFAULT_C_P,
    jobs: int = 1,
    scheduler: str | None = None,
    starts: int = SWEEP_STARTS,
    variants: tuple[Variant, ...] = VARIANTS,
    progress: Callable[[str], None] | None = None,
) -> list[dict]:
    """Run every variant's sweep (resumable) and write the study's summary; returns its rows."""
    out = Path(directory)
    speeds = speeds or parse_speeds(DEFAULT_FIDELITY_SPEEDS)
    say = progress or (lambda _line: None)
    rows = []
    for k, variant in enumerate(variants, 1):
        say(f"fidelity variant {k}/{len(variants)}: {variant.group} = {variant.label}")
        settings = dataclasses.replace(DEFAULT_SETTINGS, **variant.settings)
        result = run_sweep(
            out / variant.name,
            speeds=speeds,
            gaits=["walking", "running"],
            robot=_robot_for(variant, out, robot),
            c_P=c_P,
            mu=variant.mu,
            jobs=jobs,
            scheduler=scheduler,
            starts=starts,
            settings=settings,
            figures=False,
            maneuvers=False,
            progress=progress,
        )
        at_2 = {
            g: next((p.metrics for p in pts if p.converged and abs(p.speed - 2.0) < 1e-9), None)
            for g, pts in result.points.items()
        }
        converged = {g: sum(p.converged for p in pts) for g, pts in result.points.items()}
        rows.append(
            {
                "group": variant.group,
                "label": variant.label,
                "settings": dataclasses.asdict(settings),
                "mu": variant.mu,
                "segments": variant.segments,
                "transition": result.transition,
                "transition_reason": result.transition_reason,
                "converged": converged,
                "table1": {g: m and {k: m[k] for k in TABLE_KEYS} for g, m in at_2.items()},
            }
        )
    _write(out, rows, c_P, speeds)
    return rows


def _write(out: Path, rows: list[dict], c_P: float, speeds: list[float]) -> None:
    doc = {"c_P": c_P, "speeds": speeds, "variants": rows}
    atomic_write_text(out / "fidelity.json", json.dumps(doc, indent=1) + "\n")
    atomic_write_text(out / "fidelity.md", fidelity_table(rows, c_P))
    from planar_biped.viz.plots import fidelity_figure, save_png

    save_png(fidelity_figure(rows, PAPER_TRANSITION_SPEED), out / "fidelity.png")


def fidelity_table(rows: list[dict], c_P: float) -> str:
    """Markdown: per variant the transition speed and walking/running cot, w_imp at 2 m/s."""
    lines = [
        f"c_P = {c_P:g} W/(N m)^2 (calibrated to the paper's walking cot at 2 m/s); paper: "
        f"transition at {PAPER_TRANSITION_SPEED} m/s.",
        "",
        "| unknown | variant | transition [m/s] | walking cot | running cot | walking w_imp "
        "| running w_imp | walking step [m] | running step [m] |",
        "| --- | --- | --- | --- | --- | --- | --- | --- | --- |",
    ]
    for r in rows:
        t = r["transition"]
        speed = f"{t['speed']:.3f}" if t else f"none ({r['transition_reason']})"
        w, ru = r["table1"].get("walking") or {}, r["table1"].get("running") or {}

        def cell(m: dict, key: str, fmt: str) -> str:
            return fmt.format(m[key]) if key in m else "n/a"

        lines.append(
            f"| {r['group']} | {r['label']} | {speed} | {cell(w, 'cot', '{:.4f}')} | "
            f"{cell(ru, 'cot', '{:.4f}')} | {cell(w, 'w_imp', '{:.4f}')} | "
            f"{cell(ru, 'w_imp', '{:.4f}')} | {cell(w, 'step_length', '{:.3f}')} | "
            f"{cell(ru, 'step_length', '{:.3f}')} |"
        )
    return "\n".join(lines) + "\n"


__all__ = ["VARIANTS", "Variant", "fidelity_table", "run_fidelity"]
