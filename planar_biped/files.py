"""What the package's output files share: atomic writes and a provenance record.

Atomic: a temporary file is written beside the target, then renamed over it, so a reader never
sees a partial file and an interrupted run leaves either the old file or the new one; an
overwritten file keeps its permission bits. Provenance: every gait, sweep and sequence file
says which package version (and git commit, when known) wrote it, by which command, and when.
"""

from __future__ import annotations

import contextlib
import datetime
import json
import os
import signal
import stat
import subprocess
import tempfile
import threading
from functools import cache
from pathlib import Path
from typing import Any

PYTHON_API = "python API"  # the provenance command of a file written from Python, not the CLI
_command: str | None = None  # the command line being run, set by the CLI


def atomic_write_bytes(path: str | os.PathLike, data: bytes) -> Path:
    """Write ``data`` to ``path`` atomically (temp file + ``os.replace``); returns the path.

    A file that exists keeps its mode; a new one gets the mode the umask gives (0644 usually).
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    mode = _mode_for(path)
    tmp = None
    try:
        with _signals_held():  # Ctrl-C inside mkstemp would leave its file behind unnamed
            fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
        with os.fdopen(fd, "wb") as handle:
            handle.write(data)
            handle.flush()
            os.fsync(handle.fileno())
        os.chmod(tmp, mode)
        os.replace(tmp, path)
    except BaseException:  # a held signal is raised on leaving _signals_held: tmp is named
        if tmp is not None:
            with contextlib.suppress(FileNotFoundError):
                os.unlink(tmp)
        raise
    return path


@contextlib.contextmanager
def _signals_held():
    """SIGINT and SIGTERM held back meanwhile (POSIX, main thread), delivered on leaving."""
    held = {signal.SIGINT, signal.SIGTERM}
    if not hasattr(signal, "pthread_sigmask") or threading.current_thread() is not (
        threading.main_thread()
    ):
        yield
        return
    previous = signal.pthread_sigmask(signal.SIG_BLOCK, held)
    try:
        yield
    finally:
        signal.pthread_sigmask(signal.SIG_SETMASK, previous)


def cache_dir() -> Path:
    """The package's cache folder (compiled kernels, the URDFs embedded in gait files):
    ``$PLANAR_BIPED_CACHE_DIR``, else ``$XDG_CACHE_HOME/planar_biped``, else
    ``~/.cache/planar_biped``."""
    if os.environ.get("PLANAR_BIPED_CACHE_DIR"):
        return Path(os.environ["PLANAR_BIPED_CACHE_DIR"])
    return Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache") / "planar_biped"


def json_text(doc: dict) -> str:
    """``doc`` as JSON text, one top-level key per line, each value compact: written by the
    C encoder (an ``indent`` would use Python's own, 10x slower on a gait's samples)."""
    items = [f" {json.dumps(key)}: {json.dumps(value)}" for key, value in doc.items()]
    return "{\n" + ",\n".join(items) + "\n}\n"


def atomic_write_text(path: str | os.PathLike, text: str) -> Path:
    """Write UTF-8 text to ``path`` atomically; returns the path."""
    return atomic_write_bytes(path, text.encode("utf-8"))


def _mode_for(path: Path) -> int:
    """The permission bits ``path`` has (it is overwritten), or those of a new file."""
    try:
        return stat.S_IMODE(path.stat().st_mode)
    except FileNotFoundError:
        umask = os.umask(0o022)
        os.umask(umask)
        return 0o666 & ~umask


def set_command(command: str | None) -> None:
    """Record the command line being run (the CLI does; None: files say "python API")."""
    global _command
    _command = command


def package_version() -> str:
    """The package's version, ``planar_biped.__version__`` (pyproject.toml's version: the
    tests check the installed metadata against it). Not read from the metadata: importing
    ``importlib.metadata`` and finding the distribution take 35 ms of every command."""
    from planar_biped import __version__

    return __version__


@cache
@cache
def git_commit() -> str | None:
    """The commit of the package's own git checkout ("-dirty" if it has changes), or None
    (asked of git once per process).

    None when the package is not the checkout's ``planar_biped`` folder (an installed copy,
    even inside someone else's repository) or git is missing; it never fails.
    """
    source = Path(__file__).resolve().parent
    try:
        top, head = _git(source, "rev-parse", "--show-toplevel", "HEAD").split()
        if Path(top).resolve() / "planar_biped" != source:
            return None
        changes = _git(source, "status", "--porcelain", "--untracked-files=no")
    except (OSError, ValueError, subprocess.SubprocessError):
        return None
    return head + ("-dirty" if changes else "")


def _git(folder: Path, *args: str) -> str:
    """The stripped standard output of ``git -C folder args`` (raises on failure, 5 s bound)."""
    return subprocess.run(
        ["git", "-C", str(folder), *args], capture_output=True, text=True, timeout=5, check=True
    ).stdout.strip()


def provenance() -> dict[str, Any]:
    """Who wrote a file: package_version, git_commit (or None), command, created (ISO, UTC)."""
    return {
        "package_version": package_version(),
        "git_commit": git_commit(),
        "command": _command or PYTHON_API,
        "created": datetime.datetime.now(datetime.UTC).isoformat(timespec="seconds"),
    }
