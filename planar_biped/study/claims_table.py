"""The paper's claims at the paper's parametrization and at the converged one, side by side,
with the measurements that explain a failing claim (``DIR/claims.md`` of the convergence
study).

Each column is one sweep of the convergence study (:mod:`planar_biped.study.convergence`):
the paper's 6/3 and the highest stance degree (flight 3, the URDF's limits only), measured by
:func:`~planar_biped.study.claims.check_claims` on the speeds of the paper's range
(:data:`PAPER_RANGE`). A claim's reasons are measured, never guessed:

- the claim's value at every stance degree of the study (what changes with degree);
- the constraints the 2 m/s optima hold active, as IPOPT's multipliers: per constraint name
  the sum of |lambda| over its rows (the cot's sensitivity to the rows' bounds, in the NLP's
  units; bound multipliers of the variables too), the largest first.
"""

from __future__ import annotations

from collections import defaultdict
from pathlib import Path

import numpy as np

from planar_biped.gait import Gait, load_gait
from planar_biped.gaits.optimize import problem_for
from planar_biped.model.robot import Robot
from planar_biped.paper import PAPER_SPEED
from planar_biped.study.claims import Claim, check_claims
from planar_biped.study.results import Point, load_sweep

PAPER_RANGE = (1.5, 2.5)  # [m/s] Fig. 3 and 4's speed range: the trends are measured on it
ACTIVE_SHOWN = 5  # constraints named per gait
ACTIVE_FLOOR = 1e-6  # |lambda| below this: not active


def sweep_claims(folder: Path, robot: Robot) -> list[Claim]:
    """The claims measured on one sweep folder (its points within :data:`PAPER_RANGE`, its
    transition over all its speeds, its 2 m/s gaits)."""
    doc = load_sweep(folder)
    points = {
        g: [Point(g, p["speed"], p["converged"], p["metrics"]) for p in rows
            if PAPER_RANGE[0] - 1e-9 <= p["speed"] <= PAPER_RANGE[1] + 1e-9]
        for g, rows in doc["gaits"].items()
    }  # fmt: skip
    return check_claims(points, doc.get("transition"), gaits_at_2(folder), robot)


def gaits_at_2(folder: Path) -> dict[str, Gait]:
    """The converged walking and running gait files of a sweep at 2 m/s."""
    doc = load_sweep(folder)
    out = {}
    for gait, rows in doc["gaits"].items():
        row = next(p for p in rows if abs(p["speed"] - PAPER_SPEED) < 1e-9 and p["converged"])
        out[gait] = load_gait(folder / row["gait_file"])
    return out


def active_constraints(gait: Gait) -> list[tuple[str, float]]:
    """(constraint or variable name, sum of |multiplier|) of the gait's optimum, largest
    first, at most :data:`ACTIVE_SHOWN` (its NLP rebuilt from the settings it records)."""
    p = gait.parameters
    problem = problem_for(gait.robot["urdf"], gait.gait, int(p["degree"]), int(p["nodes"]),
                          clearance=float(p["clearance"]),
                          **({"flight_degree": int(p["flight_degree"]),
                              "min_flight": float(p["min_flight"])} if gait.gait == "running"
                             else {}))  # fmt: skip
    warm = gait.solver.get("warm_start") or {}
    lam_g, lam_x = np.asarray(warm.get("lam_g", [])), np.asarray(warm.get("lam_x", []))
    totals: dict[str, float] = defaultdict(float)
    for nlp in (problem.nlp, problem.limited_nlp()):
        if len(lam_g) == len(nlp._row_names) and len(lam_x) == nlp.size[0]:
            for name, lam in zip(nlp._row_names, lam_g, strict=True):
                totals[name] += abs(float(lam))
            for name, lam in nlp.unpack(lam_x).items():
                totals[f"bound of {name}"] += float(np.abs(lam).sum())
            break
    # the lifted variables' ties are definitions, not design constraints
    shown = ((n, v) for n, v in totals.items() if v > ACTIVE_FLOOR and not n.startswith("lifted"))
    ranked = sorted(shown, key=lambda nv: -nv[1])
    return ranked[:ACTIVE_SHOWN]


def _cell(text: str) -> str:
    """A table cell: its own bars escaped (|Λx|/|Λz| would split the row)."""
    return text.replace("|", "\\|")


def claims_markdown(columns: dict[str, list[Claim]], per_degree: dict, active: dict,
                    command: str) -> str:  # fmt: skip
    """The table (claim, paper, one column per setting, holds?) and, per claim that fails in
    any column, its value per stance degree; then the 2 m/s optima's active constraints."""
    labels = list(columns)
    lines = [f"Written by `{command}` (its claims.md).", "",
             "| claim | paper | " + " | ".join(labels) + " | holds? |",
             "| --- | --- | " + " --- |" * len(labels) + " --- |"]  # fmt: skip
    first = columns[labels[0]]
    for k, claim in enumerate(first):
        cells = [columns[label][k] for label in labels]
        verdict = " / ".join("yes" if c.holds else "no" for c in cells)
        measured = " | ".join(_cell(c.measured) for c in cells)
        lines.append(f"| {claim.name} | {claim.paper} | {measured} | {verdict} |")
    failing = [c.name for k, c in enumerate(first) if not all(columns[x][k].holds for x in labels)]
    if failing:
        lines += ["", "## What changes with the degree (the failing claims)", "",
                  "| claim | " + " | ".join(f"degree {d}" for d in per_degree) + " |",
                  "| --- |" + " --- |" * len(per_degree)]  # fmt: skip
        for name in failing:
            values = [_cell(next((c.measured for c in cl if c.name == name), "n/a"))
                      for cl in per_degree.values()]  # fmt: skip
            lines.append(f"| {name} | " + " | ".join(values) + " |")
    lines += ["", "## Active constraints of the 2 m/s optima (sum of |multiplier| per name)", ""]
    for label, gaits in active.items():
        for gait, ranked in gaits.items():
            shown = "; ".join(f"{n} {v:.3g}" for n, v in ranked) or "none recorded"
            lines.append(f"- {label}, {gait}: {shown}")
    return "\n".join(lines) + "\n"


def write_claims(out: Path, doc: dict, robot: str, command: str) -> Path | None:
    """``out``/claims.md from the convergence study's sweeps: the paper's 6/3 beside the
    highest stance degree (flight 3, URDF limits only), every stance degree's values of the
    failing claims, and the active constraints at 2 m/s of both columns. None when either
    sweep has no converged 2 m/s gaits yet."""
    from planar_biped.files import atomic_write_text
    from planar_biped.model.robot import RobotSpec

    model = RobotSpec.of(robot).load()
    plain = {r["degree"]: r["name"] for r in doc["settings"] if r["family"] == "stance degree"}
    if 6 not in plain or len(doc["settings"]) < 1:
        return None
    top = max(plain)
    try:
        per_degree = {d: sweep_claims(out / plain[d], model) for d in sorted(plain)}
        picked = {"this model at 6/3": 6, f"converged (degree {top}/3)": top}
        columns = {label: per_degree[d] for label, d in picked.items()}
        active = {}
        for label, d in picked.items():
            active[label] = {
                g: active_constraints(x) for g, x in gaits_at_2(out / plain[d]).items()
            }
    except (StopIteration, KeyError):
        return None
    path = out / "claims.md"
    atomic_write_text(path, claims_markdown(columns, per_degree, active, command))
    return path


__all__ = ["active_constraints", "claims_markdown", "gaits_at_2", "sweep_claims", "write_claims"]
