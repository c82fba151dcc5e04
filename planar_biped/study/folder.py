"""A sweep's folder: its lock, the one setting it belongs to, and the names of its gait files.

A folder belongs to one robot, c_P, mu and set of NLP settings (degree, nodes, clearance,
shortest flight; ``sweep.json`` records them): a sweep over a folder holding another's gaits is
refused (:func:`check_folder`: BadInput naming the folder; give each setting its own folder).

While a sweep writes into a folder it holds ``DIR/sweep.lock`` (an exclusive ``fcntl.flock``;
the file names the holder's pid), and a second sweep into the folder is refused. The lock file
is removed when the sweep ends, whichever way it ends (finished, failed, interrupted); a sweep
killed outright (SIGKILL) leaves it behind, unlocked, and the next sweep takes it. The removal
cannot race another sweep: the holder unlinks the file while it still holds the lock, and a
sweep that locked a file that was unlinked meanwhile (it opened it just before the holder
removed it) sees that the path names another file or none, and opens the path again.
"""

from __future__ import annotations

import contextlib
import dataclasses
import fcntl
import json
import math
import os
from collections.abc import Iterator
from pathlib import Path
from typing import IO

from planar_biped.defaults import ProblemSettings
from planar_biped.errors import BadInput
from planar_biped.model.robot import Robot
from planar_biped.study.results import gait_file_name
from planar_biped.study.reuse import nlp_fields

LOCK_FILE = "sweep.lock"
LOCK_ATTEMPTS = 100  # opens of a lock file that other sweeps keep removing before giving up


def _names_the_open_file(handle: IO[str], path: Path) -> bool:
    """Whether ``path`` still names the file ``handle`` has open (not removed or replaced)."""
    try:
        on_disk = os.stat(path)
    except FileNotFoundError:
        return False
    opened = os.fstat(handle.fileno())
    return (on_disk.st_dev, on_disk.st_ino) == (opened.st_dev, opened.st_ino)


def _take_lock(out: Path) -> IO[str]:
    """The open ``DIR/sweep.lock``, locked and holding our pid; BadInput when another sweep
    holds it."""
    path = out / LOCK_FILE
    for _ in range(LOCK_ATTEMPTS):
        try:
            handle = open(path, "a+", encoding="utf-8")
        except OSError as exc:
            raise BadInput(f"cannot create the lock file {path}: {exc}") from None
        try:
            fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            handle.seek(0)
            holder = handle.read().strip() or "another process"
            handle.close()
            raise BadInput(
                f"another sweep (pid {holder}) is writing into {out}: wait for it or choose "
                "another --out"
            ) from None
        if _names_the_open_file(handle, path):
            handle.seek(0)
            handle.truncate()
            handle.write(f"{os.getpid()}\n")
            handle.flush()
            return handle
        handle.close()  # a sweep that just ended removed it: lock the path's new file
    raise BadInput(f"cannot take the lock {path}: other sweeps keep removing it")


def _release_lock(out: Path, handle: IO[str]) -> None:
    """Remove ``DIR/sweep.lock`` while it is still locked (so no sweep can hold it), then
    unlock and close it."""
    with handle:
        with contextlib.suppress(OSError):  # a read-only or vanished folder keeps the file
            if _names_the_open_file(handle, out / LOCK_FILE):
                (out / LOCK_FILE).unlink()
        fcntl.flock(handle, fcntl.LOCK_UN)


@contextlib.contextmanager
def locked(out: Path) -> Iterator[None]:
    """Hold ``DIR/sweep.lock`` for the sweep and remove it after (see the module docstring);
    BadInput when another sweep holds it."""
    handle = _take_lock(out)
    try:
        yield
    finally:
        _release_lock(out, handle)


def file_names(gait: str, speeds: list[float]) -> dict[float, str]:
    """The gait file name of each speed [m/s]: ``gait_file_name``'s three decimals unless two
    speeds would share a name, then as many decimals as tell every speed apart."""
    for digits in range(3, 18):
        names = {v: f"{gait}_{v:.{digits}f}.json" for v in speeds}
        if len(set(names.values())) == len(speeds):
            break
    if digits == 3:
        return {v: gait_file_name(gait, v) for v in speeds}
    return names


def unconverged_name(name: str) -> str:
    """The file name of a point's best gait that did not converge."""
    return name.removesuffix(".json") + ".unconverged.json"


# settings whose absence from a file means their default (the paper's problem), not "unknown"
UNSET = {"max_torque_rate": None, "braking_cost": 0.0, "max_eigenvalue": None}


def _number(value) -> float:
    """A recorded setting as a number: None (no torque rate bound) is infinite."""
    return math.inf if value is None else float(value)


def _setting_of(path: Path) -> tuple[str, float, float, dict] | None:
    """(URDF sha256, c_P, mu, the NLP settings it records) of a sweep.json or gait file, None
    if it is unreadable. A gait file's settings are those of its gait's NLP (walking: no
    ``min_flight``); files older than a setting do not record it (the torque rate bound,
    the braking cost and the bound on delta^2: a file without them has none)."""
    try:
        doc = json.loads(path.read_text(encoding="utf-8"))
        recorded = doc.get("settings") or doc.get("parameters") or {}
        fields = nlp_fields(doc.get("gait"))
        settings = {
            k: _number(recorded.get(k, UNSET.get(k))) for k in fields if k in recorded or k in UNSET
        }
        return (str(doc["robot"]["urdf_sha256"]), float(doc["c_P"]), float(doc["mu"]), settings)
    except (OSError, ValueError, KeyError, TypeError, AttributeError):
        return None


def check_folder(out: Path, robot: Robot, c_P: float, mu: float, settings: ProblemSettings) -> None:
    """BadInput when the folder holds a sweep or gaits of another robot, c_P, mu or NLP
    settings."""
    ours = {k: _number(v) for k, v in dataclasses.asdict(settings).items()}
    for path in [out / "sweep.json", *sorted((out / "gaits").glob("*.json"))]:
        theirs = _setting_of(path) if path.is_file() else None
        if theirs is None:
            continue
        differs = [
            what
            for what, same in (
                ("robot (URDF)", theirs[0] == robot.urdf_sha256),
                (f"c_P ({theirs[1]:g}, here {c_P:g})", math.isclose(theirs[1], c_P, rel_tol=1e-12)),
                (f"mu ({theirs[2]:g}, here {mu:g})", math.isclose(theirs[2], mu, rel_tol=1e-12)),
                *(
                    (f"{k} ({v:g}, here {ours[k]:g})", math.isclose(v, ours[k], rel_tol=1e-12))
                    for k, v in theirs[3].items()
                ),
            )
            if not same
        ]
        if differs:
            raise BadInput(
                f"{out} holds a sweep of another {', '.join(differs)} ({path.name}): give each "
                "setting its own folder (--out)"
            )


def check_method(out: Path, method: str, intervals: int | None = None) -> None:
    """BadInput when ``out`` holds a sweep of the other method (``sweep.json`` or a gait
    file says so), or a collocation sweep whose first mesh had other ``intervals``."""
    for path in [out / "sweep.json", *sorted((out / "gaits").glob("*.json"))]:
        try:
            doc = json.loads(path.read_text(encoding="utf-8"))
            recorded = doc.get("settings") or doc.get("parameters") or {}
            theirs = recorded.get("method", "bezier")
        except (OSError, ValueError, AttributeError):
            continue
        if theirs != method:
            raise BadInput(
                f"{out} holds a sweep of --method {theirs} ({path.name}), not {method}: give "
                "each method its own folder (--out)"
            )
        n = recorded.get("intervals") if path.name == "sweep.json" else None
        if intervals is not None and n is not None and n != intervals:
            raise BadInput(
                f"{out} holds a collocation sweep of --intervals {n}, not {intervals}: give "
                "each setting its own folder (--out)"
            )
