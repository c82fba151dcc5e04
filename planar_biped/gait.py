"""The gait: one periodic step, its metrics and parameters, and its file (``planar_biped.gait`` v1).

The file (DESIGN.md, contract) holds exactly one step: t = 0 just after the touchdown impact,
the last sample just before the next touchdown; ``q, v, a`` (7 each, ``coordinates`` order),
``u`` (4, joint order) and ``grf`` (F_x, F_z on the stance foot, zero in flight) satisfy the
equations of motion of the URDF it names, so anyone can check it with plain Pinocchio. The
next step is the same motion with the legs' roles swapped, shifted by ``step_length`` in x.

The file carries the URDF itself (``robot.urdf_text``) and its ``provenance`` (package version,
git commit, command, time): when the URDF path it names is gone, the embedded text is used.
The file format is described in ``docs/file-formats.md``.
"""

from __future__ import annotations

import hashlib
import json
import math
import os
import reprlib
import sys
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np

from planar_biped.errors import GaitFileError
from planar_biped.files import (
    atomic_write_text,
    cache_dir,
    json_text,
    provenance,
    read_input,
    read_input_text,
)

FORMAT = "planar_biped.gait"
VERSION = 1
GAITS = ("walking", "running")
METRICS = (
    "cot",
    "w_stat",
    "w_imp",
    "w_mech_neg",
    "delta",
    "u_max",
    "u_max_hip",
    "u_max_knee",
    "step_length",
    "step_frequency",
    "step_duration",
    "stance_duration",
    "flight_duration",
)
MIN_SAMPLES = 200


def _short(value: Any) -> str:
    """A short one-line repr of a value read from a file, for messages."""
    return reprlib.repr(value)


def _check_names(names: Any, count: int, what: str) -> None:
    if (
        not isinstance(names, list | tuple)
        or len(names) != count
        or not all(isinstance(n, str) for n in names)
    ):
        raise GaitFileError(f"{what} must be a list of {count} names, got {_short(names)}")


def _frozen(x: Any, shape_tail: tuple[int, ...], name: str) -> np.ndarray:
    arr = np.array(x, dtype=float)
    if arr.ndim != 1 + len(shape_tail) or arr.shape[1:] != shape_tail:
        expected = ", ".join(["samples", *map(str, shape_tail)])
        raise GaitFileError(f"trajectory.{name} has shape {arr.shape}, expected ({expected})")
    if not np.all(np.isfinite(arr)):
        raise GaitFileError(f"trajectory.{name} holds NaN or infinite values")
    arr.setflags(write=False)
    return arr


@dataclass(frozen=True)
class Trajectory:
    """One step sampled in time: t [s], q, v, a (n x 7), u (n x 4) [N m], grf (n x 2) [N]."""

    coordinates: tuple[str, ...]
    legs: tuple[tuple[str, str], tuple[str, str]]
    feet: tuple[str, str]
    t: np.ndarray
    phase: tuple[str, ...]
    q: np.ndarray
    v: np.ndarray
    a: np.ndarray
    u: np.ndarray
    grf: np.ndarray
    stance_leg: int = 0

    def __post_init__(self) -> None:
        object.__setattr__(self, "t", _frozen(self.t, (), "t"))
        n = len(self.t)
        for name, width in (("q", 7), ("v", 7), ("a", 7), ("u", 4), ("grf", 2)):
            arr = _frozen(getattr(self, name), (width,), name)
            if len(arr) != n:
                raise GaitFileError(f"trajectory.{name} has {len(arr)} samples, t has {n}")
            object.__setattr__(self, name, arr)
        if n < 2 or np.any(np.diff(self.t) <= 0.0):
            raise GaitFileError("trajectory.t must be strictly increasing with 2 or more samples")
        if len(self.phase) != n or any(p not in ("stance", "flight") for p in self.phase):
            raise GaitFileError("trajectory.phase must be 'stance' or 'flight' for every sample")
        if len(self.coordinates) != 7:
            raise GaitFileError("trajectory.coordinates must name 7 coordinates")

    @property
    def stance(self) -> np.ndarray:
        """Boolean mask of the stance samples."""
        return np.array([p == "stance" for p in self.phase])

    def to_dict(self) -> dict[str, Any]:
        return {
            "coordinates": list(self.coordinates),
            "legs": [list(leg) for leg in self.legs],
            "stance_leg": self.stance_leg,
            "feet": list(self.feet),
            "t": self.t.tolist(),
            "phase": list(self.phase),
            "q": self.q.tolist(),
            "v": self.v.tolist(),
            "a": self.a.tolist(),
            "u": self.u.tolist(),
            "grf": self.grf.tolist(),
        }

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> Trajectory:
        try:
            _check_names(d["coordinates"], 7, "trajectory.coordinates")
            _check_names(d["feet"], 2, "trajectory.feet")
            if not isinstance(d["legs"], list | tuple) or len(d["legs"]) != 2:
                raise GaitFileError("trajectory.legs must list 2 legs of [hip, knee]")
            for leg in d["legs"]:
                _check_names(leg, 2, "trajectory.legs")
            stance_leg = d.get("stance_leg", 0)
            if stance_leg not in (0, 1) or isinstance(stance_leg, bool | float):
                raise GaitFileError(
                    f"trajectory.stance_leg must be 0 or 1, got {_short(stance_leg)}"
                )
            return cls(
                coordinates=tuple(d["coordinates"]),
                legs=(tuple(d["legs"][0]), tuple(d["legs"][1])),
                feet=(d["feet"][0], d["feet"][1]),
                t=d["t"],
                phase=tuple(d["phase"]),
                q=d["q"],
                v=d["v"],
                a=d["a"],
                u=d["u"],
                grf=d["grf"],
                stance_leg=int(stance_leg),
            )
        except (KeyError, IndexError, TypeError, ValueError, OverflowError) as exc:
            raise GaitFileError(f"trajectory is malformed ({type(exc).__name__}: {exc})") from None


@dataclass(frozen=True)
class Gait:
    """A periodic gait of a robot at an average speed [m/s], with its cost and its step.

    ``converged`` is True only for a solver-converged point that also passed the dense
    feasibility check; ``solver`` carries status, iterations and the worst violation;
    ``provenance`` who wrote the file (empty until saved: :func:`save_gait` fills it).
    """

    gait: str
    speed: float
    c_P: float
    mu: float
    converged: bool
    robot: dict[str, Any]
    metrics: dict[str, float]
    parameters: dict[str, Any]
    trajectory: Trajectory
    solver: dict[str, Any] = field(default_factory=dict)
    provenance: dict[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        if self.gait not in GAITS:
            raise GaitFileError(f"gait must be one of {GAITS}, got {_short(self.gait)}")
        for key in ("speed", "c_P", "mu"):
            value = getattr(self, key)
            if (
                isinstance(value, bool)
                or not isinstance(value, int | float)
                or not math.isfinite(value)
            ):
                raise GaitFileError(f"{key} must be a finite number, got {_short(value)}")
        missing = [m for m in METRICS if m not in self.metrics]
        if missing:
            raise GaitFileError(f"metrics lack {', '.join(missing)}")

    def to_dict(self) -> dict[str, Any]:
        return {
            "format": FORMAT,
            "version": VERSION,
            "gait": self.gait,
            "speed": self.speed,
            "c_P": self.c_P,
            "mu": self.mu,
            "converged": self.converged,
            "robot": dict(self.robot),
            "metrics": {k: float(v) for k, v in self.metrics.items()},
            "parameters": self.parameters,
            "solver": self.solver,
            **({"provenance": self.provenance} if self.provenance else {}),
            "trajectory": self.trajectory.to_dict(),
        }

    @classmethod
    def from_dict(cls, d: Any, source: str = "gait") -> Gait:
        if not isinstance(d, dict) or d.get("format") != FORMAT:
            raise GaitFileError(f"{source} is not a planar_biped gait file (format != {FORMAT!r})")
        version = d.get("version")
        if version != VERSION:
            raise GaitFileError(
                f"{source} is gait format version {_short(version)}; this planar_biped reads "
                f"version {VERSION} (upgrade planar_biped or re-run the optimization)"
            )
        try:
            robot = d["robot"]
            if not isinstance(robot, dict) or not all(
                k in robot for k in ("name", "urdf", "urdf_sha256", "mass")
            ):
                raise GaitFileError("robot needs name, urdf, urdf_sha256 and mass")
            if not isinstance(d["converged"], bool):
                raise GaitFileError(
                    f"converged must be true or false, got {_short(d['converged'])}"
                )
            for key in ("metrics", "parameters"):
                if not isinstance(d[key], dict):
                    raise GaitFileError(f"{key} must be a JSON object")
            for key in ("solver", "provenance"):
                if not isinstance(d.get(key, {}), dict):
                    raise GaitFileError(f"{key} must be a JSON object")
            if not isinstance(robot.get("urdf_text", ""), str):
                raise GaitFileError("robot.urdf_text must be the URDF as a string")
            return cls(
                gait=d["gait"],
                speed=d["speed"],
                c_P=d["c_P"],
                mu=d["mu"],
                converged=d["converged"],
                robot=robot,
                metrics={k: float(v) for k, v in d["metrics"].items()},
                parameters=d["parameters"],
                trajectory=Trajectory.from_dict(d["trajectory"]),
                solver=d.get("solver", {}),
                provenance=d.get("provenance", {}),
            )
        except GaitFileError as exc:
            raise GaitFileError(f"{source}: {exc}") from None
        except (KeyError, TypeError, ValueError, AttributeError, OverflowError) as exc:
            raise GaitFileError(f"{source} is malformed ({type(exc).__name__}: {exc})") from None

    def resolve_urdf(self, relative_to: Path | None = None) -> Path:
        """The robot's URDF: a shipped name, a path, a path beside the gait file, or else the
        URDF text the file carries (written to a cache file, with a note on stderr).

        Raises GaitFileError when none is found or its sha256 differs from the file's record.
        """
        given = str(self.robot["urdf"])
        path = _find_urdf(given, relative_to)
        if path is None:
            text = self.robot.get("urdf_text")
            if not text:
                raise GaitFileError(
                    f"the gait's URDF {given!r} was not found and the file does not carry "
                    "its text; give it with --robot URDF"
                )
            path = _cached_urdf(text, str(self.robot["name"]), self.robot["urdf_sha256"])
            print(
                f"planar-biped: note: URDF {given!r} not found; using the copy in the gait "
                f"file ({path})",
                file=sys.stderr,
            )
        if not urdf_matches(path, self.robot["urdf_sha256"]):
            raise GaitFileError(
                f"URDF {path} has changed since the gait was computed (sha256 differs); "
                "re-run the optimization for this robot"
            )
        return path


def _find_urdf(given: str, relative_to: Path | None) -> Path | None:
    """A URDF named in a file: a shipped name, a path, or a path relative to ``relative_to``."""
    from planar_biped.model.shipped import resolve_urdf

    candidates = [given]
    if relative_to is not None and not Path(given).is_absolute():
        candidates.append(str(relative_to / given))
    for c in candidates:
        try:
            return resolve_urdf(c)
        except Exception:
            continue
    return None


def urdf_matches(path: Path, sha256: str) -> bool:
    """Whether the URDF file at ``path`` has the recorded ``sha256``."""
    return hashlib.sha256(read_input(path, "URDF", error=GaitFileError)).hexdigest() == sha256


def _cached_urdf(text: str, name: str, sha256: str) -> Path:
    """The embedded URDF ``text`` as a file ``<cache>/urdf/<sha256>/<name>.urdf``.

    The folder is named by the digest, so the file is written once and never goes stale; a
    text that does not match ``sha256`` is refused.
    """
    if hashlib.sha256(text.encode("utf-8")).hexdigest() != sha256:
        raise GaitFileError("robot.urdf_text does not match robot.urdf_sha256 (file edited?)")
    safe = "".join(c if c.isalnum() or c in "-_." else "_" for c in name) or "robot"
    path = cache_dir() / "urdf" / sha256 / f"{safe}.urdf"
    if not path.is_file():
        try:
            atomic_write_text(path, text)
        except OSError as exc:
            raise GaitFileError(f"cannot write the gait's URDF to {path}: {exc}") from None
    return path


def robot_of(gait: Gait, relative_to: Path | None = None, urdf: str | None = None):
    """The gait's robot, its legs and feet named exactly as when it was computed.

    ``urdf`` (``--robot``) overrides the URDF the file names; it must be the same URDF
    (sha256), found as a path or shipped name.
    """
    from planar_biped.model.mapping import legs_mapping
    from planar_biped.model.robot import Robot
    from planar_biped.model.shipped import resolve_urdf

    if urdf is None:
        path = gait.resolve_urdf(relative_to)
    else:
        path = resolve_urdf(urdf)
        if not urdf_matches(path, gait.robot["urdf_sha256"]):
            raise GaitFileError(
                f"--robot {urdf}: not the URDF the gait was computed with (sha256 differs)"
            )
    traj = gait.trajectory
    return Robot(path, name=gait.robot["name"], mapping=legs_mapping(traj.legs, traj.feet))


def with_urdf_text(gait: Gait) -> Gait:
    """The gait with the URDF's text in ``robot.urdf_text`` (unchanged if it has it already,
    or if its URDF cannot be found from here: the text is optional in the file)."""
    if gait.robot.get("urdf_text"):
        return gait
    try:
        path = gait.resolve_urdf()
    except GaitFileError:
        return gait
    text = read_input_text(path, "URDF", error=GaitFileError)  # the sha256 is of its bytes
    return replace(gait, robot={**gait.robot, "urdf_text": text})


def save_gait(gait: Gait, path: str | os.PathLike) -> Path:
    """Write a gait file atomically, with the URDF's text and (if it has none) a provenance."""
    gait = with_urdf_text(gait)
    if not gait.provenance:
        gait = replace(gait, provenance=provenance())
    return atomic_write_text(path, json_text(gait.to_dict()))


def load_gait(path: str | os.PathLike) -> Gait:
    """Read and validate a gait file; any problem is a one-line :class:`GaitFileError`
    (its parameters included: :func:`planar_biped.hzd.gait_parameters.check_parameters`)."""
    path = Path(path)
    text = read_input_text(path, "gait file", error=GaitFileError)
    try:
        data = json.loads(text)
    except (ValueError, RecursionError) as exc:  # JSONDecodeError, int digit limit, nesting
        raise GaitFileError(f"{path} is not valid JSON (truncated or corrupted?): {exc}") from None
    return checked_parameters(Gait.from_dict(data, source=str(path)), str(path))


def checked_parameters(gait: Gait, source: str) -> Gait:
    """``gait`` once its parameters can rebuild an orbit (GaitFileError naming ``source``)."""
    from planar_biped.hzd.gait_parameters import check_parameters

    try:
        check_parameters(gait.gait, gait.parameters)
    except GaitFileError as exc:
        raise GaitFileError(f"{source}: {exc}") from None
    return gait
