"""Figures of the study (matplotlib, no pyplot state): the paper's Figs. 3 and 4.

Every function returns a ``matplotlib.figure.Figure`` (shown inline in Jupyter) and
:func:`sweep_figures` writes them as PNG into a sweep's folder. Axes carry units.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pinocchio as pin
from matplotlib.figure import Figure

from planar_biped.defaults import MIN_FLIGHT
from planar_biped.gait import Gait
from planar_biped.model.impact import running_touchdown, walking_impact
from planar_biped.model.robot import Robot
from planar_biped.paper import PAPER_SPEED, PAPER_TABLE1, PAPER_TRANSITION_SPEED

COLORS = {"walking": "tab:blue", "running": "tab:red"}
DPI = 120  # of the PNG files
BARELY_FLYING = 1.01 * MIN_FLIGHT  # [s] flight at the optimizer's lower bound


def _series(points, key: str):
    ok = [(p.speed, p.metrics[key]) for p in points if p.converged and key in p.metrics]
    bad = [p.speed for p in points if not p.converged]
    return ok, bad


def cot_figure(points: dict, transition: dict | None) -> Figure:
    """Fig. 3a: cost of transport against speed for both gaits, the transition marked."""
    fig = Figure(figsize=(6.0, 4.0), constrained_layout=True)
    ax = fig.add_subplot()
    for gait, pts in points.items():
        ok, bad = _series(pts, "cot")
        if ok:
            v, c = zip(*ok, strict=True)
            ax.plot(v, c, "o-", color=COLORS.get(gait), label=gait)
        grounded = [
            (p.speed, p.metrics["cot"])
            for p in pts
            if p.converged
            and gait == "running"
            and p.metrics.get("flight_duration", 1) <= MIN_FLIGHT
        ]
        if grounded:
            v, c = zip(*grounded, strict=True)
            ax.plot(
                v,
                c,
                "o",
                mfc="white",
                color=COLORS.get(gait),
                label="running, flight at its 5 ms lower bound",
            )
        for speed in bad:
            ax.axvline(speed, color=COLORS.get(gait), alpha=0.15, lw=4)
    if transition:
        ax.axvline(transition["speed"], color="k", ls="--", lw=1)
        ax.text(
            transition["speed"],
            0.62,
            f" transition {transition['speed']:.2f} m/s",
            transform=ax.get_xaxis_transform(),
            va="center",
        )
    ax.axvline(PAPER_TRANSITION_SPEED, color="tab:purple", ls=":", lw=1)
    ax.text(
        PAPER_TRANSITION_SPEED,
        0.08,
        f" paper {PAPER_TRANSITION_SPEED} m/s",
        transform=ax.get_xaxis_transform(),
        color="tab:purple",
    )
    for gait, marker in (("walking", "s"), ("running", "D")):
        ax.plot(
            PAPER_SPEED,
            PAPER_TABLE1[gait]["cot"],
            marker,
            mfc="none",
            color=COLORS[gait],
            label=f"paper, {gait} (Table 1)",
        )
    failed = any(not p.converged for pts in points.values() for p in pts)
    ax.set_xlabel("average speed [m/s]")
    ax.set_ylabel("cost of transport cot [-]")
    ax.set_title("Optimal gaits" + (" (failed speeds shaded)" if failed else ""))
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    return fig


PART_LABELS = {  # human-readable names of the parts of the cost (eq. 7), per weight and distance
    "cot": "cost of transport cot = w_stat + w_mech⁺",
    "w_stat": "static work w_stat (motor losses beyond the positive work)",
    "w_mech_pos": "positive joint work w_mech⁺",
    "w_mech_neg": "negative joint work w_mech⁻ (braking)",
    "w_imp": "touchdown impact loss w_imp = w_mech⁺ + w_mech⁻",
}


def parts_figure(points: list, gait: str, ylim: tuple[float, float] | None = None) -> Figure:
    """Fig. 4a/4b: the cost of transport of one gait and its parts against speed.

    Top panel, stacked above zero: the static work w_stat and the positive joint work
    w_mech⁺ = cot − w_stat, which add up to cot (the line on top); below zero the negative
    joint work w_mech⁻. Over a periodic step the joints' net work is what the touchdown
    impact destroys, w_mech⁺ + w_mech⁻ = w_imp. Bottom panel: w_stat and w_imp again on their
    own scale (a tenth of the cot's), where the paper reads their trends. All are energies
    per weight and distance, J / (m g ℓ_step), dimensionless.
    """
    fig = Figure(figsize=(6.4, 6.0), constrained_layout=True)
    ax, small = fig.subplots(2, 1, sharex=True, height_ratios=[2.2, 1.0])
    ok = [p for p in points if p.converged and "w_mech_neg" in p.metrics]
    if ok:
        v = np.array([p.speed for p in ok])
        m = {k: np.array([p.metrics[k] for p in ok]) for k in ("cot", "w_stat", "w_mech_neg")}
        w_imp = np.array([p.metrics["w_imp"] for p in ok])
        bands = [
            (0.0, m["w_stat"], "tab:orange", 0.55, None, "w_stat"),
            (m["w_stat"], m["cot"], "tab:blue", 0.45, None, "w_mech_pos"),
            (m["w_mech_neg"], 0.0, "tab:cyan", 0.35, "//", "w_mech_neg"),
        ]
        for low, high, color, alpha, hatch, key in bands:
            ax.fill_between(
                v, low, high, color=color, alpha=alpha, lw=0, hatch=hatch, label=PART_LABELS[key]
            )
        ax.plot(v, m["cot"], "o-", color="k", ms=4, label=PART_LABELS["cot"])
        ax.plot(v, w_imp, "^:", color="tab:green", ms=5, label=PART_LABELS["w_imp"])
        small.plot(v, m["w_stat"], "s-", color="tab:orange", ms=4, label="w_stat")
        small.plot(v, w_imp, "^:", color="tab:green", ms=5, label="w_imp")
        small.set_ylim(0.0, 1.15 * max(m["w_stat"].max(), w_imp.max()))
    ax.axhline(0.0, color="k", lw=0.8)
    small.set_xlabel("average speed [m/s]")
    ax.set_ylabel("energy per weight and distance [-]")
    small.set_ylabel("w_stat, w_imp [-]")
    figure = {"walking": "Fig. 4a", "running": "Fig. 4b"}.get(gait, "Fig. 4")
    ax.set_title(f"{gait}: the parts of the cost of transport ({figure})")
    if ylim is not None:
        ax.set_ylim(*ylim)
    for a in (ax, small):
        a.grid(alpha=0.3)
    ax.legend(fontsize=7.5, loc="lower left")
    small.legend(fontsize=7.5, loc="upper left", ncols=2)
    return fig


def parts_limits(points: dict) -> tuple[float, float] | None:
    """Common y limits of the Fig. 4 panels (walking and running on one scale), or None."""
    values = [
        p.metrics[k]
        for pts in points.values()
        for p in pts
        if p.converged and "w_mech_neg" in p.metrics
        for k in ("cot", "w_mech_neg")
    ]
    if not values:
        return None
    lo, hi = min(values), max(values)
    return 1.9 * lo, 1.08 * hi  # room for the legend below the negative work


def _skeleton(robot: Robot, q: np.ndarray) -> list[np.ndarray]:
    """Polylines (x, z) of trunk and legs at configuration q."""
    model, data = robot.model, robot.data
    pin.forwardKinematics(model, data, q)
    pin.updateFramePlacements(model, data)
    pitch = model.getJointId("base_pitch")
    hip = data.oMi[pitch]
    lever = model.inertias[pitch].lever
    top = hip.act(2.0 * lever)
    lines = [np.array([hip.translation[[0, 2]], top[[0, 2]]])]
    for leg in robot.legs:
        pts = [
            data.oMi[model.getJointId(leg.hip)].translation,
            data.oMi[model.getJointId(leg.knee)].translation,
            data.oMf[leg.foot_frame_id].translation,
        ]
        lines.append(np.array([p[[0, 2]] for p in pts]))
    return lines


LEG_LABELS = ("trunk", "leg 0: the step's stance leg", "leg 1: the swing leg, touching down")


def impact_figure(gaits: dict[str, Gait], robot: Robot) -> Figure:
    """Fig. 3b/3c: the configurations at touchdown with the touchdown impulse [N s].

    The last sample of each gait's step, just before the swing foot (leg 1) touches down;
    the arrow is the ground's impulse on that foot, drawn 0.3 m long.
    """
    fig = Figure(figsize=(6.4, 4.6), constrained_layout=True)
    axes = fig.subplots(1, 2, sharey=True)
    for ax, name in zip(axes, ("walking", "running"), strict=True):
        gait = gaits.get(name)
        if gait is None:
            ax.set_title(f"{name}: no converged gait")
            ax.set_axis_off()
            continue
        _touchdown_panel(ax, gait, robot)
    if any(g is not None for g in gaits.values()):
        handles, labels = next(a for a in axes if a.lines).get_legend_handles_labels()
        fig.legend(handles, labels, loc="outside lower center", ncol=3, fontsize=8)
    axes[0].set_ylabel("z [m]")
    return fig


def _touchdown_panel(ax, gait: Gait, robot: Robot) -> None:
    """One panel of Fig. 3b/3c: skeleton, ground, impulse arrow with its label beside it."""
    q, v = gait.trajectory.q[-1], gait.trajectory.v[-1]
    hit = (walking_impact if gait.gait == "walking" else running_touchdown)(robot, q, v)
    lines = _skeleton(robot, q)
    for line, color, label in zip(lines, ("0.4", "tab:red", "tab:blue"), LEG_LABELS, strict=True):
        ax.plot(line[:, 0], line[:, 1], "o-", color=color, lw=3, ms=5, label=label)
    foot = robot.foot_position(q, 1)
    magnitude = float(np.linalg.norm(hit.impulse))
    tip = foot + 0.3 * hit.impulse / max(magnitude, 1e-9)
    ax.annotate(
        "", xy=tip, xytext=foot, arrowprops={"arrowstyle": "-|>", "color": "green", "lw": 2}
    )
    ax.annotate(
        f"impulse\n{magnitude:.1f} N s",
        xy=(0.5 * (foot + tip)),
        xytext=(max(foot[0], tip[0]) + 0.06, 0.5 * (foot[1] + tip[1])),
        color="green",
        fontsize=9,
        va="center",
    )
    ax.axhline(0.0, color="k", lw=1)
    xs = np.concatenate([ln[:, 0] for ln in lines])
    ax.set_xlim(xs.min() - 0.08, max(xs.max(), foot[0]) + 0.38)
    ax.set_aspect("equal")
    ax.set_xlabel("x [m]")
    ax.set_title(f"{gait.gait} at {gait.speed:.2f} m/s, at touchdown", fontsize=10)
    ax.grid(alpha=0.2)


def transition_cp_figure(rows: list[dict], default_c_P: float) -> Figure:
    """The transition speed against c_P (log axis); speeds without a crossing are marked."""
    fig = Figure(figsize=(6.0, 4.0), constrained_layout=True)
    ax = fig.add_subplot()
    found = [(r["c_P"], r["transition"]["speed"]) for r in rows if r["transition"]]
    if found:
        c, v = zip(*found, strict=True)
        ax.semilogx(c, v, "o-", color="k", label="transition speed")
    for r in rows:
        if not r["transition"]:
            ax.axvline(r["c_P"], color="0.7", ls=":", label=None)
            ax.annotate(
                "no crossing",
                (r["c_P"], 0.02),
                xycoords=("data", "axes fraction"),
                rotation=90,
                fontsize=8,
            )
    ax.axvline(default_c_P, color="tab:green", ls="--", label="default c_P (calibrated)")
    ax.axhline(
        PAPER_TRANSITION_SPEED,
        color="tab:purple",
        ls=":",
        label=f"paper ({PAPER_TRANSITION_SPEED} m/s)",
    )
    ax.set_ylim(1.0, 2.5)
    ax.set_xlabel("motor loss coefficient c_P [W/(N m)^2]")
    ax.set_ylabel("walk-to-run transition speed [m/s]")
    ax.grid(alpha=0.3, which="both")
    ax.legend()
    return fig


def sweep_figures(out: Path, points: dict, gaits: dict, transition, robot: Robot) -> list[Path]:
    """Write the figures of a sweep as PNG files; returns their paths."""
    figures = {"fig3a_cot_vs_speed.png": cot_figure(points, transition)}
    ylim = parts_limits(points)
    for gait, label in (("walking", "fig4a"), ("running", "fig4b")):
        if gait in points:
            figures[f"{label}_{gait}_parts.png"] = parts_figure(points[gait], gait, ylim)
    speeds = sorted({v for (_, v) in gaits})
    if speeds:
        speed = min(speeds, key=lambda v: abs(v - 2.0))
        at = {g: gaits[(g, speed)] for g in ("walking", "running") if (g, speed) in gaits}
        figures["fig3bc_impact.png"] = impact_figure(at, robot)
    return [save_png(fig, out / name) for name, fig in figures.items()]


def save_png(fig: Figure, path: Path) -> Path:
    """Write a figure as a PNG file atomically (:data:`DPI`).

    Its constrained layout is computed once and then kept: ``savefig`` would lay the figure
    out twice (in a draw without rendering, then in the rendering one), and the layout is
    about a third of a figure's time (the sweep's four: 0.95-1.06 instead of 1.13-1.20 s,
    the same PNG bytes)."""
    import io

    from planar_biped.files import atomic_write_bytes

    fig.set_dpi(DPI)
    engine = fig.get_layout_engine()
    if engine is not None:
        engine.execute(fig)
        fig.set_layout_engine(None)
    buffer = io.BytesIO()
    fig.savefig(buffer, format="png", dpi=DPI)
    return atomic_write_bytes(path, buffer.getvalue())


def fidelity_figure(rows: list[dict], paper_speed: float) -> Figure:
    """The transition speed [m/s] of each fidelity-study variant, grouped by the unknown."""
    fig = Figure(figsize=(7.0, 4.2), constrained_layout=True)
    ax = fig.add_subplot()
    labels = [f"{r['group']}: {r['label']}" for r in rows]
    y = np.arange(len(rows))[::-1]
    for yk, r in zip(y, rows, strict=True):
        t = r["transition"]
        if t:
            ax.plot(t["speed"], yk, "o", color="k")
        else:
            ax.annotate("no crossing", (0.02, yk), xycoords=("axes fraction", "data"),
                        va="center", fontsize=8, color="0.4")  # fmt: skip
    baseline = next((r["transition"] for r in rows if r["group"] == "baseline"), None)
    if baseline:
        ax.axvline(baseline["speed"], color="tab:green", ls="--", label="package defaults")
    ax.axvline(paper_speed, color="tab:purple", ls=":", label=f"paper ({paper_speed} m/s)")
    ax.set_yticks(y, labels, fontsize=8)
    found = [r["transition"]["speed"] for r in rows if r["transition"]]
    ax.set_xlim(min([1.5, *found]) - 0.05, max([paper_speed, *found]) + 0.1)
    ax.set_xlabel("walk-to-run transition speed [m/s]")
    ax.grid(alpha=0.3, axis="x")
    ax.legend(loc="lower right", fontsize=8)
    return fig
