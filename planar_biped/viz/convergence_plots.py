"""The convergence study's figures (:mod:`planar_biped.study.convergence`).

- :func:`transition_figure`: the walk-to-run transition speed [m/s] against the stance and
  the flight Bézier degree, the variants (torque rate bound, braking cost) as their own
  markers, the collocation limit and the paper's 2.05 m/s as lines; beside them the 2 m/s
  cot against the stance degree with the collocation's cot as lines;
- :func:`curves_figure`: the paper's Fig. 3a (cot against speed, walking and running), one
  pair of curves per stance degree at flight degree 3.

Both take the study's document (``convergence.json``) as it stands, so a study still running
draws what it has.
"""

from __future__ import annotations

import numpy as np
from matplotlib import colormaps
from matplotlib.figure import Figure

VARIANT_STYLE = {"torque rate": ("s", "tab:orange", "torque rate <= 3e4 N m/s"),
                 "braking cost": ("^", "tab:red", "braking charged, k = 1")}  # fmt: skip


def _speed(row: dict) -> float:
    return row["transition"]["speed"] if row["transition"] else np.nan


def transition_figure(doc: dict) -> Figure:
    """Transition speed against degree: stance degree (flight 3) and flight degree (stance
    6) in two panels; the variants at their stance degree; the collocation limit dashed."""
    fig = Figure(figsize=(11.0, 3.6), constrained_layout=True)
    stance_ax, flight_ax, cot_ax = fig.subplots(1, 3)
    flight_ax.sharey(stance_ax)
    rows = doc["settings"]
    stance = sorted((r for r in rows if r["family"] == "stance degree"), key=lambda r: r["degree"])
    families = ("stance degree", "flight degree")
    flight = [r for r in rows if r["family"] in families and r["degree"] == 6]
    flight.sort(key=lambda r: r["flight_degree"])
    stance_ax.plot([r["degree"] for r in stance], [_speed(r) for r in stance], "o-", color="k",
                   label="URDF limits only (eq. 6)")  # fmt: skip
    flight_ax.plot([r["flight_degree"] for r in flight], [_speed(r) for r in flight], "o-",
                   color="k")  # fmt: skip
    for family, (marker, color, label) in VARIANT_STYLE.items():
        pts = [r for r in rows if r["family"] == family]
        stance_ax.plot([r["degree"] for r in pts], [_speed(r) for r in pts], marker, color=color,
                       ls="none", label=label)  # fmt: skip
    limit = (doc.get("collocation") or {}).get("transition")
    for ax in (stance_ax, flight_ax):
        ax.axhline(doc["paper_transition"], color="tab:purple", ls=":", label="paper (2.05 m/s)")
        if limit:
            ax.axhline(limit["speed"], color="tab:blue", ls="--", label="collocation limit")
        ax.grid(alpha=0.3)
    stance_ax.set_xlabel("stance Bézier degree (flight degree 3)")
    flight_ax.set_xlabel("flight Bézier degree (stance degree 6)")
    stance_ax.set_ylabel("walk-to-run transition [m/s]")
    stance_ax.legend(fontsize=7, loc="best")
    if not limit:
        reason = (doc.get("collocation") or {}).get("transition_reason") or "not computed"
        fig.suptitle(f"collocation limit of the transition: {reason}", fontsize=8)
    _cot_panel(cot_ax, stance, doc.get("collocation") or {})
    return fig


def _cot_panel(ax, stance: list[dict], limit: dict) -> None:
    """The 2 m/s cot against the stance degree, the collocation's cot as dashed lines."""
    for gait, color in (("walking", "tab:blue"), ("running", "tab:orange")):
        pts = [(r["degree"], r["at_2"][gait]["cot"]) for r in stance if gait in r["at_2"]]
        if pts:
            ax.plot(*zip(*pts, strict=True), "o-", color=color, label=gait)
        m = (limit.get("at_2") or {}).get(gait)
        if m:
            ax.axhline(m["cot"], color=color, ls="--", label=f"{gait}, collocation")
    ax.set_xlabel("stance Bézier degree (flight degree 3)")
    ax.set_ylabel("cot at 2 m/s (eq. 6)")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7)


def curves_figure(doc: dict) -> Figure:
    """Fig. 3a per stance degree: cot against speed, walking solid, running dashed, one
    colour per degree (flight degree 3, URDF limits only)."""
    fig = Figure(figsize=(6.4, 4.4), constrained_layout=True)
    ax = fig.add_subplot()
    rows = sorted((r for r in doc["settings"] if r["family"] == "stance degree"),
                  key=lambda r: r["degree"])  # fmt: skip
    cmap = colormaps["viridis"]
    for k, r in enumerate(rows):
        color = cmap(k / max(1, len(rows) - 1))
        for gait, ls in (("walking", "-"), ("running", "--")):
            curve = np.asarray(r["curves"].get(gait) or np.zeros((0, 2)))
            if len(curve):
                label = f"degree {r['degree']}" if gait == "walking" else None
                ax.plot(curve[:, 0], curve[:, 1], ls, color=color, label=label, lw=1.2)
        if r["transition"]:
            t = r["transition"]
            ax.plot(t["speed"], t["cot"], "o", color=color, ms=4)
    ax.set_xlabel("speed [m/s]")
    ax.set_ylabel("cost of transport (eq. 6)")
    ax.set_title("walking (solid) and running (dashed) per stance degree; dots: crossings",
                 fontsize=9)  # fmt: skip
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7, ncol=2)
    return fig


__all__ = ["curves_figure", "transition_figure"]
