"""The gait sequence: two periodic gaits and the transition steps between them.

File format ``planar_biped.sequence`` version 1 (JSON, documented in docs/sequence-file.md):
the source and target gaits as complete gait files (``from``, ``to``), and the transition
``steps``, each sampled exactly like the one step of a gait file (t = 0 just after the
touchdown impact that starts it, the last sample just before the touchdown that ends it,
stance leg 0, stance foot at x = 0; q, v, a (7), u (4) [N m], grf (2) [N]) with its own
Table 1 metrics, so the equations of motion of the URDF can be checked step by step. The step
after the last transition step is the target gait's step (legs relabelled), and the first
transition step starts where a step of the source gait would start.
"""

from __future__ import annotations

import datetime
import json
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from planar_biped.errors import BadInput, GaitFileError
from planar_biped.files import atomic_write_text, json_text, read_input_text
from planar_biped.gait import GAITS, METRICS, Gait, Trajectory, checked_parameters

FORMAT = "planar_biped.sequence"
VERSION = 1
DIRECTIONS = {"walk_to_run": ("walking", "running"), "run_to_walk": ("running", "walking")}
SEQUENCE_METRICS = ("cot", "energy", "distance", "duration", "speed")


@dataclass(frozen=True)
class TransitionStep:
    """One transition step: a ``kind`` ("walking" or "running") of step, its average
    ``speed`` [m/s], metrics (the gait file's names, per this step's length), the
    parameters of its virtual constraints and its samples."""

    kind: str
    speed: float
    metrics: dict[str, float]
    parameters: dict[str, Any]
    trajectory: Trajectory

    def to_dict(self) -> dict[str, Any]:
        return {
            "kind": self.kind,
            "speed": self.speed,
            "metrics": {k: float(v) for k, v in self.metrics.items()},
            "parameters": self.parameters,
            "trajectory": self.trajectory.to_dict(),
        }

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> TransitionStep:
        if d.get("kind") not in GAITS:
            raise GaitFileError(f"a transition step's kind must be one of {GAITS}")
        missing = [m for m in METRICS if m not in d["metrics"]]
        if missing:
            raise GaitFileError(f"a transition step's metrics lack {', '.join(missing)}")
        return cls(
            kind=d["kind"],
            speed=float(d["speed"]),
            metrics={k: float(v) for k, v in d["metrics"].items()},
            parameters=dict(d["parameters"]),
            trajectory=Trajectory.from_dict(d["trajectory"]),
        )

    def as_gait(self, sequence: Sequence) -> Gait:
        """This step as an (aperiodic) :class:`Gait` of the sequence's robot: what the
        closed-loop simulator and the plots take."""
        return Gait(
            gait=self.kind,
            speed=self.speed,
            c_P=sequence.c_P,
            mu=sequence.mu,
            converged=sequence.converged,
            robot=dict(sequence.robot),
            metrics=self.metrics,
            parameters=self.parameters,
            trajectory=self.trajectory,
        )


@dataclass(frozen=True)
class Sequence:
    """Source gait, transition steps, target gait; ``converged`` honest as for a gait.

    ``metrics``: cot of the transition steps together (electric energy / (m g distance)),
    energy [J], distance [m], duration [s], speed [m/s]. ``mismatch``: how far the sampled
    transition is from the two orbits (max-abs errors in [m, rad] and [m/s, rad/s]).
    """

    direction: str
    source: Gait
    target: Gait
    steps: tuple[TransitionStep, ...]
    converged: bool
    metrics: dict[str, float]
    mismatch: dict[str, float]
    solver: dict[str, Any] = field(default_factory=dict)
    provenance: dict[str, Any] = field(default_factory=dict)

    @property
    def c_P(self) -> float:
        return self.source.c_P

    @property
    def mu(self) -> float:
        return self.source.mu

    @property
    def robot(self) -> dict[str, Any]:
        return self.source.robot

    def summary(self) -> str:
        """Two lines: the transition's cost against the two periodic gaits', the mismatch."""
        m, names = self.metrics, DIRECTIONS[self.direction]
        worst = max(self.mismatch.values()) if self.mismatch else float("nan")
        return (
            f"{self.direction} ({len(self.steps)} step{'s' * (len(self.steps) > 1)}): "
            f"cot {m['cot']:.4f} over {m['distance']:.3f} m in {m['duration']:.3f} s "
            f"({m['speed']:.3f} m/s); periodic {names[0]} {self.source.metrics['cot']:.4f} at "
            f"{self.source.speed} m/s, {names[1]} {self.target.metrics['cot']:.4f} at "
            f"{self.target.speed} m/s\nlargest mismatch with the two orbits {worst:.2e}"
        )

    def to_dict(self) -> dict[str, Any]:
        return {
            "format": FORMAT,
            "version": VERSION,
            "direction": self.direction,
            "converged": self.converged,
            "c_P": self.c_P,
            "mu": self.mu,
            "robot": dict(self.robot),
            "provenance": self.provenance,
            "metrics": {k: float(v) for k, v in self.metrics.items()},
            "mismatch": {k: float(v) for k, v in self.mismatch.items()},
            "solver": self.solver,
            "from": self.source.to_dict(),
            "to": self.target.to_dict(),
            "steps": [s.to_dict() for s in self.steps],
        }

    @classmethod
    def from_dict(cls, d: Any, source: str = "sequence") -> Sequence:
        if not isinstance(d, dict) or d.get("format") != FORMAT:
            raise GaitFileError(f"{source} is not a planar_biped sequence file ({FORMAT!r})")
        if d.get("version") != VERSION:
            raise GaitFileError(
                f"{source} is sequence format version {d.get('version')!r}; this planar_biped "
                f"reads version {VERSION}"
            )
        try:
            direction = d["direction"]
            if direction not in DIRECTIONS:
                raise GaitFileError(f"direction must be one of {tuple(DIRECTIONS)}")
            gaits = tuple(
                checked_parameters(Gait.from_dict(d[key], key), key) for key in ("from", "to")
            )
            if tuple(g.gait for g in gaits) != DIRECTIONS[direction]:
                raise GaitFileError(f"from/to gaits do not match the direction {direction}")
            steps = tuple(TransitionStep.from_dict(s) for s in d["steps"])
            if not steps or not isinstance(d["converged"], bool):
                raise GaitFileError("needs one or more steps and a true/false converged")
            return cls(
                direction=direction,
                source=gaits[0],
                target=gaits[1],
                steps=steps,
                converged=d["converged"],
                metrics={k: float(d["metrics"][k]) for k in SEQUENCE_METRICS},
                mismatch={k: float(v) for k, v in d["mismatch"].items()},
                solver=dict(d.get("solver", {})),
                provenance=dict(d.get("provenance", {})),
            )
        except GaitFileError as exc:
            raise GaitFileError(f"{source}: {exc}") from None
        except (KeyError, TypeError, ValueError, AttributeError, OverflowError) as exc:
            raise GaitFileError(f"{source} is malformed ({type(exc).__name__}: {exc})") from None


def provenance(command: str | None = None) -> dict[str, Any]:
    """Package version, the command (if any) and the ISO time of creation."""
    from planar_biped import __version__

    out = {"package_version": __version__, "created": datetime.datetime.now().isoformat()}
    if command:
        out["command"] = command
    return out


def save_sequence(sequence: Sequence, path: str | os.PathLike) -> Path:
    """Write a sequence file atomically."""
    return atomic_write_text(path, json_text(sequence.to_dict()))


def read_json(path: str | os.PathLike, what: str = "sequence file") -> Any:
    """The JSON document of a file (``what``: a kind of files.INPUT_LIMITS), or a one-line
    :class:`GaitFileError`."""
    path = Path(path)
    text = read_input_text(path, what, error=GaitFileError)
    try:
        return json.loads(text)
    except (ValueError, RecursionError) as exc:
        raise GaitFileError(f"{path} is not a readable JSON {what}: {exc}") from None


def is_sequence_file(path: str | os.PathLike) -> bool:
    """Whether the JSON file at ``path`` says it is a sequence file (False if unreadable)."""
    try:
        doc = json.loads(read_input_text(path, "sequence file"))
    except (BadInput, ValueError, RecursionError):
        return False
    return isinstance(doc, dict) and doc.get("format") == FORMAT


def load_sequence(path: str | os.PathLike) -> Sequence:
    """Read and validate a sequence file; any problem is a one-line :class:`GaitFileError`."""
    return Sequence.from_dict(read_json(path, "sequence file"), source=str(path))
