"""Replay a gait sequence in meshcat: N steps of one gait, the transition, M steps of the other.

One offline HTML page (:mod:`planar_biped.viz.meshcat_html`), as for a gait. The steps follow each
other as in the closed loop: the legs' roles swap every step, each step starts where the last
one ended (x shifted by the step lengths, time by the step durations); the page's status line
says which part (walking, transition k, running), the phase and the speed.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

import numpy as np

from planar_biped.errors import BadInput
from planar_biped.gait import Gait
from planar_biped.model.robot import Robot
from planar_biped.sequence import Sequence
from planar_biped.viz.frames import Frames, steps_of
from planar_biped.viz.meshcat_viewer import GRF_SCALE, Replay, record


def _plan(sequence: Sequence, before: int, after: int) -> list[tuple[str, Gait]]:
    plan = [(sequence.source.gait, sequence.source)] * before
    plan += [(f"transition {k}", s.as_gait(sequence)) for k, s in enumerate(sequence.steps, 1)]
    return plan + [(sequence.target.gait, sequence.target)] * after


def sequence_frames(
    sequence: Sequence, robot: Robot, *, before: int, after: int, fps: float = 30.0
) -> tuple[Frames, list[str]]:
    """The frames of ``before`` source steps, the transition and ``after`` target steps, and
    the label of the part and step each frame belongs to ("walking (step 1)", ...).
    Positions [m], times [s], forces [N]."""
    parts, labels = [], []
    x0 = t0 = 0.0
    for k, (label, gait) in enumerate(_plan(sequence, before, after)):
        f = steps_of(gait, 1, fps=fps, robot=robot)
        q = f.q.copy()
        if k % 2 == 1:  # the legs swap roles every step; the feet stay where they are
            q = (robot.swap_matrix @ q.T).T
        q[:, 0] += x0
        foot = f.stance_foot + np.array([x0, 0.0])
        keep = slice(1, None) if k else slice(None)  # a step's first frame is the last's end
        parts.append(Frames(f.t[keep] + t0, q[keep], foot[keep], f.grf[keep]))
        labels += [f"{label} (step {k + 1})"] * len(parts[-1].t)
        x0 += float(gait.metrics["step_length"])
        t0 += float(gait.metrics["step_duration"])
    frames = Frames(*(np.concatenate([getattr(p, n) for p in parts]) for n in Frames._fields))
    return frames, labels


def replay_sequence(
    sequence: Sequence,
    *,
    html: str | os.PathLike | None = None,
    before: int = 2,
    after: int = 3,
    robot: Robot | None = None,
    fps: float = 30.0,
    grf: bool = True,
) -> Replay | Path:
    """The sequence as one offline replay: a :class:`~planar_biped.viz.Replay`, or the
    written HTML file's path with ``html``."""
    for name, value in (("before", before), ("after", after)):
        if isinstance(value, bool) or not isinstance(value, int) or value < 0:
            raise BadInput(f"replay: steps {name} the transition must be >= 0, got {value!r}")
    if robot is None:
        from planar_biped.gait import robot_of

        robot = robot_of(sequence.source)
    frames, labels = sequence_frames(sequence, robot, before=before, after=after, fps=fps)
    title = (
        f"{sequence.source.robot.get('name', 'robot')}: {sequence.source.gait} "
        f"{sequence.source.speed:.2f} m/s -> {len(sequence.steps)} transition step(s) "
        f"(cot {sequence.metrics['cot']:.4f}) -> {sequence.target.gait} "
        f"{sequence.target.speed:.2f} m/s"
    )
    options = {"fps": fps, "grf": grf, "grf_scale": GRF_SCALE, "follow": True}
    recorded = record(
        robot, frames, sequence.target, title, _status(frames, labels, fps), **options
    )
    return recorded if html is None else recorded.save(html)


def _status(frames: Frames, labels: list[str], fps: float) -> dict[str, Any]:
    """The page's per-frame status: time, part (as the step), phase, forward speed."""
    flying = ~np.all(np.isfinite(frames.stance_foot), axis=1)
    vx = np.gradient(frames.q[:, 0], frames.t) if len(frames.t) > 1 else np.zeros(1)
    changes = [0] + [i for i in range(1, len(labels)) if labels[i] != labels[i - 1]]
    step = np.searchsorted(changes, np.arange(len(labels)), side="right")
    return {
        "fps": fps,
        "t": np.round(frames.t, 4).tolist(),
        "step": step.tolist(),
        "steps": len(changes),
        "phase": [
            f"{lab}, {'flight' if f else 'stance'}" for lab, f in zip(labels, flying, strict=True)
        ],
        "vx": np.round(vx, 3).tolist(),
        "speed": float(np.mean(vx)),
        "slowdown": 1.0,
    }
