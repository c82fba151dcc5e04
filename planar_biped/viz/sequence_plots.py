"""The transition figure: centre-of-mass height and trunk pitch through gait A -> transition ->
gait B, from the planned motion of a sequence file, the phases shaded.

    python -m planar_biped.viz.sequence_plots SEQ.json OUT.png [--before N] [--after M]

writes the figure (``docs/transition_maneuver.png`` is ``--before 3 --after 3`` of the 2 m/s
walk -> run sequence). Times in [s], heights in [m], the pitch in [deg].
"""

from __future__ import annotations

import argparse
import io
import sys
from collections.abc import Sequence as Args

import numpy as np

from planar_biped.files import atomic_write_bytes
from planar_biped.gait import robot_of
from planar_biped.model.robot import Robot
from planar_biped.sequence import Sequence, load_sequence

COLORS = {"walking": "#dfe9f5", "running": "#f7e3cf", "transition": "#d9f0d3"}


def timeline(sequence: Sequence, robot: Robot, before: int, after: int) -> list[tuple]:
    """(label, t [s] from the start, COM height [m], pitch [rad], stance mask) per step."""
    plan = [(sequence.source.gait, sequence.source)] * before
    plan += [("transition", step.as_gait(sequence)) for step in sequence.steps]
    plan += [(sequence.target.gait, sequence.target)] * after
    out, t0 = [], 0.0
    for label, gait in plan:
        traj = gait.trajectory
        com = np.array([robot.com(q)[1] for q in traj.q])
        out.append((label, t0 + traj.t, com, traj.q[:, 2], traj.stance))
        t0 += float(traj.t[-1])
    return out


def transition_figure(sequence: Sequence, robot: Robot, *, before: int = 3, after: int = 3):
    """The matplotlib figure of :func:`timeline`; flight phases hatched."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (top, bottom) = plt.subplots(2, 1, figsize=(9, 4.8), sharex=True)
    seen = set()
    for label, t, com, pitch, stance in timeline(sequence, robot, before, after):
        for ax in (top, bottom):
            ax.axvspan(
                t[0],
                t[-1],
                color=COLORS[label],
                lw=0,
                label=None if label in seen or ax is bottom else label,
            )
            if not stance.all():
                ax.axvspan(
                    t[~stance][0],
                    t[-1],
                    fill=False,
                    hatch="//",
                    lw=0,
                    color="0.6",
                    label=None if "flight" in seen or ax is bottom else "flight",
                )
        seen |= {label} | ({"flight"} if not stance.all() else set())
        top.plot(t, com, color="k", lw=1.2)
        bottom.plot(t, np.degrees(pitch), color="k", lw=1.2)
    m = sequence.metrics
    top.set_title(
        f"{sequence.direction.replace('_', ' ')}: {sequence.source.gait} "
        f"{sequence.source.speed} m/s (cot {sequence.source.metrics['cot']:.3f}) -> "
        f"transition (cot {m['cot']:.3f}) -> {sequence.target.gait} {sequence.target.speed} "
        f"m/s (cot {sequence.target.metrics['cot']:.3f})",
        fontsize=9,
    )
    top.set_ylabel("COM height [m]")
    bottom.set_ylabel("trunk pitch [deg]")
    bottom.set_xlabel("time [s]")
    top.legend(loc="upper left", fontsize=8, ncol=4)
    fig.tight_layout()
    return fig


def main(argv: Args[str] | None = None) -> int:
    """Write the figure of a sequence file; exit status 0."""
    parser = argparse.ArgumentParser(prog="python -m planar_biped.viz.sequence_plots")
    parser.add_argument("sequence", help="sequence file (planar_biped.sequence)")
    parser.add_argument("out", help="PNG to write")
    parser.add_argument("--before", type=int, default=3, help="steps of the first gait")
    parser.add_argument("--after", type=int, default=3, help="steps of the second gait")
    args = parser.parse_args(argv)
    sequence = load_sequence(args.sequence)
    robot = robot_of(sequence.source)
    buffer = io.BytesIO()
    fig = transition_figure(sequence, robot, before=args.before, after=args.after)
    fig.savefig(buffer, format="png", dpi=120)
    atomic_write_bytes(args.out, buffer.getvalue())
    print(f"wrote {args.out}")
    return 0


__all__ = ["timeline", "transition_figure"]

if __name__ == "__main__":
    sys.exit(main())
