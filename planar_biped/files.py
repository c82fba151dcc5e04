"""What the package's files share: atomic writes, bounded reads and a provenance record.

Atomic: a temporary file is written beside the target, then renamed over it, so a reader never
sees a partial file and an interrupted run leaves either the old file or the new one; an
overwritten file keeps its permission bits. Provenance: every gait, sweep and sequence file
says which package version (and git commit, when known) wrote it, by which command, and when.
Bounded: every input file (gait, sequence, mapping, URDF) is read by :func:`read_input`, which
refuses what is not a regular file (a FIFO, ``/dev/zero``, a folder) and a file over the limit
of :data:`INPUT_LIMITS`.
"""

from __future__ import annotations

import contextlib
import datetime
import errno
import json
import os
import secrets
import stat
import subprocess
from functools import cache
from pathlib import Path
from typing import Any

from planar_biped.errors import BadInput

MIB = 2**20  # [bytes]
INPUT_LIMITS = {  # [bytes]: the largest file of each kind read (100x the largest seen)
    "gait file": 64 * MIB,
    "sequence file": 64 * MIB,
    "URDF": 16 * MIB,
    "mapping": 1 * MIB,
}
PYTHON_API = "python API"  # the provenance command of a file written from Python, not the CLI
_command: str | None = None  # the command line being run, set by the CLI


def atomic_write_bytes(path: str | os.PathLike, data: bytes) -> Path:
    """Write ``data`` to ``path`` atomically (temp file + ``os.replace``); returns the path.

    A file that exists keeps its mode; a new one gets the mode the umask gives (0644 usually).
    What the path names decides how (:func:`output_target`): a symlink is written through
    (its target replaced atomically, the link kept), a character device (``/dev/null``) or a
    FIFO with a reader is written into, anything else that is not a regular file is refused.
    """
    path = Path(path)
    target, kind = output_target(path)
    if kind == "stream":
        _write_stream(path, data)
        return path
    target.parent.mkdir(parents=True, exist_ok=True)
    mode = _mode_for(target)
    tmp = fd = None
    try:  # tmp is named before its file exists: an interrupt, wherever it lands, cannot orphan it
        while fd is None:
            tmp = target.parent / f".{target.name}.{secrets.token_hex(8)}.tmp"
            try:
                fd = os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_EXCL | os.O_CLOEXEC, 0o600)
            except FileExistsError:  # another writer's name (1 in 2**64): not ours to remove
                tmp = None
        assert tmp is not None  # the loop ends once it has made the file
        with os.fdopen(fd, "wb") as handle:
            handle.write(data)
            handle.flush()
            os.fsync(handle.fileno())
        os.chmod(tmp, mode)
        os.replace(tmp, target)
    except BaseException:
        if tmp is not None:
            with contextlib.suppress(FileNotFoundError):
                os.unlink(tmp)
        raise
    return path


def output_target(path: str | os.PathLike) -> tuple[Path, str]:
    """Where writing ``path`` goes, and how: ``(file, "file")`` for a regular file or a new
    name (a symlink's final target: the link is written through, not replaced), ``(path,
    "stream")`` for a character device or a FIFO (written into, never renamed over).

    BadInput (one line naming the path) for a folder, a block device, a socket, or a path
    below a regular file. The CLI's output check and the writer use it alike.
    """
    path = Path(path)
    target = Path(os.path.realpath(path))
    try:
        mode = os.stat(target).st_mode
    except FileNotFoundError:
        return target, "file"
    except NotADirectoryError:
        raise BadInput(f"{path}: cannot write there (a part of the path is a file)") from None
    if stat.S_ISREG(mode):
        return target, "file"
    if stat.S_ISCHR(mode) or stat.S_ISFIFO(mode):
        return path, "stream"
    raise BadInput(f"{path} is {_kind(mode)}; give the name of a regular file")


def _kind(mode: int) -> str:
    """What a file of this ``st_mode`` is, for messages ("a folder", "a FIFO", ...)."""
    kinds = (
        (stat.S_ISREG, "a regular file"),
        (stat.S_ISDIR, "a folder"),
        (stat.S_ISFIFO, "a FIFO"),
        (stat.S_ISCHR, "a character device"),
        (stat.S_ISBLK, "a block device"),
        (stat.S_ISSOCK, "a socket"),
    )
    return next((name for test, name in kinds if test(mode)), "not a regular file")


def read_input(path: str | os.PathLike, what: str, *, error: type[BadInput] = BadInput) -> bytes:
    """The bytes of the input file ``path``, a ``what`` (a key of :data:`INPUT_LIMITS`).

    ``error`` (one line naming ``what`` and the path) when the file is missing, is not a
    regular file (a FIFO would block, ``/dev/zero`` never ends: neither is opened for
    reading), is larger than its limit, or cannot be read. Symlinks are followed.
    """
    path, limit = Path(path), INPUT_LIMITS[what]
    too_large = f"{what} {path} is larger than {limit // MIB} MiB, the limit for a {what}"
    check_input(path, what, error=error)  # before opening: opening a device can have effects
    try:
        fd = os.open(path, os.O_RDONLY | os.O_NONBLOCK | os.O_CLOEXEC)
    except FileNotFoundError:
        raise error(f"{what} not found: {path}") from None
    except OSError as exc:
        raise error(f"cannot read {what} {path}: {exc.strerror or exc}") from None
    try:
        info = os.fstat(fd)  # what was opened (the path may have changed since the stat)
        if not stat.S_ISREG(info.st_mode):
            raise error(f"{what} {path} is {_kind(info.st_mode)}, not a regular file")
        if info.st_size > limit:
            raise error(too_large)
        chunks, total = [], 0
        while chunk := os.read(fd, min(MIB, limit + 1 - total)):
            chunks.append(chunk)
            total += len(chunk)
            if total > limit:  # the file grew while read
                raise error(too_large)
        return b"".join(chunks)
    except OSError as exc:
        raise error(f"cannot read {what} {path}: {exc.strerror or exc}") from None
    finally:
        os.close(fd)


def check_input(path: str | os.PathLike, what: str, *, error: type[BadInput] = BadInput) -> None:
    """``error`` unless ``path`` (symlinks followed) names an existing regular file."""
    try:
        mode = os.stat(path).st_mode
    except FileNotFoundError:
        raise error(f"{what} not found: {path}") from None
    except OSError as exc:
        raise error(f"cannot read {what} {path}: {exc.strerror or exc}") from None
    if not stat.S_ISREG(mode):
        raise error(f"{what} {path} is {_kind(mode)}, not a regular file")


def read_input_text(path: str | os.PathLike, what: str, *, error: type[BadInput] = BadInput) -> str:
    """:func:`read_input` decoded as UTF-8 (``error`` if it is not UTF-8 text)."""
    data = read_input(path, what, error=error)
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise error(
            f"cannot read {what} {path}: not UTF-8 text ({exc.reason} at byte {exc.start})"
        ) from None


def _write_stream(path: Path, data: bytes) -> None:
    """``data`` written into a character device or a FIFO (which needs a reader)."""
    try:
        fd = os.open(path, os.O_WRONLY | os.O_NONBLOCK | os.O_CLOEXEC)
    except OSError as exc:  # ENXIO: a FIFO nobody reads
        reason = "a FIFO with no reader" if exc.errno == errno.ENXIO else exc.strerror
        raise BadInput(f"{path}: cannot write there ({reason})") from None
    try:
        os.set_blocking(fd, True)
        view = memoryview(data)
        while view:
            view = view[os.write(fd, view) :]
    finally:
        os.close(fd)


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
