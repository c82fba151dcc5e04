"""The compiled-kernel cache on disk: which libraries may be loaded, and the builds that add them.

The folder is the user's cache (:func:`planar_biped.files.cache_dir`). A library is
``STEM-DIGEST.so``: STEM names what it computes (the kernel's name and the hash of everything
its code depends on, :func:`planar_biped.nlp.compiled.library_stem`), DIGEST is the first 32
hex digits of the sha256 of the file's own content. :func:`find` hashes a file before anything
loads it, so a truncated, altered or half-written library is never opened (a truncated one
crashed the process with SIGBUS when it was; one with a constructor ran its code).

A :class:`Build` writes the C sources into a private folder ``.build-PID-*`` of the cache and
starts :mod:`planar_biped.nlp.builder` in a session of its own, which compiles, links and moves
the libraries into place; the solves go on meanwhile. Each library being built is locked
(``.lock-STEM``, held by the builder), so a sweep's workers never build the same one twice.
SIGTERM while a build runs (and the process's death) ends the builder and its compilers and
removes the folder; at a normal end the build is left to finish (:meth:`Build.detach`). A
folder left by a process that died is removed by the next build.

Every failure of the folder or the compiler raises :class:`Unusable`, whose message is the one
line :mod:`~planar_biped.nlp.compiled` prints before it uses the uncompiled kernels.
"""

from __future__ import annotations

import contextlib
import fcntl
import glob
import json
import os
import shlex
import shutil
import signal
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

import casadi as ca

from planar_biped.files import cache_dir
from planar_biped.nlp import builder

# -O1 would evaluate CasADi's generated Hessians 3.5x faster than -O0, but takes 16 s instead of
# 2 s to build them; c_source's code at -O0 is 2-2.5x faster than CasADi's and builds in 1-3 s
# (at -O1 the stance node's Hessian builds in 22 s instead of 1.7 s and runs 17 % faster)
CFLAGS = ("-shared", "-fPIC", "-O0")
TIMEOUT = 300.0  # [s] a compiler process may run (PLANAR_BIPED_COMPILE_TIMEOUT)
STALE = 86400.0  # [s] after which a build folder is removed whoever made it
BUILD_PREFIX = ".build-"
STOP_WAIT = 5.0  # [s] stopped builders are given to end before they are killed


class Unusable(Exception):
    """The cache folder or the C compiler cannot be used; the message says why, in one line."""


def compiler() -> list[str]:
    """The C compiler command (``$CC``, default gcc) and the flags of a shared library."""
    text = os.environ.get("CC") or "gcc"
    try:
        words = shlex.split(text)
    except ValueError as exc:
        raise Unusable(f"CC={text!r} is not a command line ({exc})") from None
    if not words:
        raise Unusable(f"CC={text!r} names no compiler")
    return [*words, *CFLAGS]


def timeout() -> float:
    """[s] a compiler process may run before it is killed (``$PLANAR_BIPED_COMPILE_TIMEOUT``)."""
    text = os.environ.get("PLANAR_BIPED_COMPILE_TIMEOUT", "").strip()
    try:
        value = float(text) if text else TIMEOUT
    except ValueError:
        value = float("nan")
    if not value > 0:
        raise Unusable(f"PLANAR_BIPED_COMPILE_TIMEOUT={text!r} is not a positive number of seconds")
    return value


def find(stem: str) -> Path | None:
    """The cached library ``STEM-DIGEST.so`` whose content has the hash its name states."""
    try:
        candidates = sorted(cache_dir().glob(f"{glob.escape(stem)}-*.so"))
    except OSError:
        return None
    return next((path for path in candidates if verified(path)), None)


def verified(path: Path) -> bool:
    """The file's content hashes to the digest in its name (read before any load)."""
    stated = path.stem.rsplit("-", 1)[-1]
    try:
        sized = path.stat().st_size > 0
        return sized and len(stated) == builder.DIGITS and builder.digest(path) == stated
    except OSError:
        return False


def _writable() -> Path:
    """The cache folder, created; :class:`Unusable` when it cannot be made or written."""
    folder = cache_dir()
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise Unusable(f"cannot create the cache folder {folder} ({exc.strerror})") from None
    if not folder.is_dir() or not os.access(folder, os.W_OK | os.X_OK):
        raise Unusable(f"the cache folder {folder} is not writable")
    return folder


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:  # another user's process
        return True
    return True


def remove_stale(folder: Path) -> None:
    """Remove the build folders of processes that are gone (or older than :data:`STALE`)."""
    for path in folder.glob(f"{BUILD_PREFIX}*"):
        try:
            pid = int(path.name[len(BUILD_PREFIX) :].split("-")[0])
            age = time.time() - path.stat().st_mtime
        except (ValueError, OSError):
            continue
        if not _alive(pid) or age > STALE:
            shutil.rmtree(path, ignore_errors=True)


def _lock(folder: Path, stem: str) -> int | None:
    """A file descriptor holding ``STEM``'s build lock, or None when another build holds it."""
    fd = os.open(folder / f".lock-{stem}", os.O_RDWR | os.O_CREAT | os.O_CLOEXEC, 0o644)
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except OSError:
        os.close(fd)
        return None
    return fd


def building(stem: str) -> bool:
    """Another process holds ``STEM``'s build lock."""
    try:
        fd = _lock(cache_dir(), stem)
    except OSError:  # no folder, or not writable: nobody builds there
        return False
    if fd is None:
        return True
    os.close(fd)
    return False


class Build:
    """One builder process building libraries (``jobs``: (functions, stem) each: one
    function, or a :class:`~planar_biped.nlp.kernel_form.NodeKernel`'s value, Jacobian and
    Hessian); the stems another process is building are left out (:attr:`stems`).
    ``nice``: the builder's and its compilers' priority lowered by that much (a build in
    the background), with ``group`` their session's scheduling group's as well (Linux's
    autogroups, :func:`planar_biped.nlp.builder.build`)."""

    def __init__(
        self, jobs: list[tuple[list[ca.Function], str]], *, nice: int = 0, group: bool = False
    ) -> None:
        command, limit = compiler(), timeout()
        if shutil.which(command[0]) is None:
            raise Unusable(f"no C compiler {command[0]!r} found (CC names it, default gcc)")
        folder = _writable()
        remove_stale(folder)
        self.process: subprocess.Popen | None = None
        self.folder = folder / f"{BUILD_PREFIX}{os.getpid()}-"  # until it is made
        locks: list[int] = []
        try:
            self.folder = Path(tempfile.mkdtemp(dir=folder, prefix=self.folder.name))
            libraries = []
            for functions, stem in jobs:
                fd = _lock(folder, stem)
                if fd is None:
                    continue
                locks.append(fd)
                sub = self.folder / str(len(libraries))
                sub.mkdir()
                # a kernel's derivatives are built again from its value by the builder (the
                # same C; serializing them took 0.3 s per kernel of a first run)
                saved = f"{sub.name}/{functions[0].name()}.casadi"
                (self.folder / saved).write_text(functions[0].serialize())
                objects = [{"c": f"{sub.name}/{f.name()}.c", "weight": f.n_instructions(),
                            "function": saved, "part": part}
                           for part, f in enumerate(functions)]  # fmt: skip
                libraries.append({"stem": stem, "objects": objects})
            self.stems = [lib["stem"] for lib in libraries]
            self.weights = {o["c"]: o["weight"] for lib in libraries for o in lib["objects"]}
            plan = {"cache": str(folder), "compiler": command, "timeout": limit,
                    "cpus": _cpus(), "libraries": libraries, "nice": nice,
                    "group": group}  # fmt: skip
            (self.folder / "build.json").write_text(json.dumps(plan))
            if libraries:  # it holds no pipe of the caller's (a reader would wait for it)
                self.process = subprocess.Popen(
                    [sys.executable, "-I", builder.__file__, str(self.folder), str(os.getpid()),
                     str(Path(builder.__file__).parents[2])],
                    stdin=subprocess.DEVNULL, stdout=subprocess.PIPE, start_new_session=True,
                    stderr=subprocess.DEVNULL, pass_fds=locks)  # fmt: skip
        except OSError as exc:
            shutil.rmtree(self.folder, ignore_errors=True)
            raise Unusable(
                f"cannot write into the cache folder {folder} ({exc.strerror})"
            ) from None
        finally:
            for fd in locks:  # the builder holds them now
                os.close(fd)
        if self.process is None:
            shutil.rmtree(self.folder, ignore_errors=True)
        else:
            _LIVE.add(self)
            _guard()
        self.started = time.monotonic()

    def done(self) -> bool:
        finished = self.process is None or self.process.poll() is not None
        if finished:
            _release(self)
        return finished

    def fraction(self) -> float:
        """The share of the build's C (by instructions) compiled so far."""
        total = sum(self.weights.values()) or 1
        done = sum(w for c, w in self.weights.items()
                   if (self.folder / c).with_suffix(".o").exists())  # fmt: skip
        return done / total

    def error(self) -> str | None:
        """After :meth:`done`: None, or the one line saying why the build failed."""
        if self.process is None:
            return None
        _release(self)
        out = self.process.stdout.read().decode(errors="replace") if self.process.stdout else ""
        shutil.rmtree(self.folder, ignore_errors=True)
        try:
            return json.loads(out.strip().splitlines()[-1])["error"]
        except (ValueError, IndexError, KeyError, TypeError):
            return f"the kernel builder ended with status {self.process.returncode}"

    def detach(self) -> None:
        """Let the builder finish after this process ends (for later runs)."""
        _release(self)
        with contextlib.suppress(OSError):
            (self.folder / "detached").touch()

    def stop(self) -> None:
        """End the builder (it ends its compilers) and remove the folder."""
        _stop([self])


def _stop(builds: list[Build]) -> None:
    """SIGTERM to every builder at once (each kills its compilers, removes its folder and
    exits, in a fraction of a second), waited for together at most :data:`STOP_WAIT`; a
    builder still there then is killed with its whole session (its compilers: no orphan).
    Each stopped build's folder is removed. (One by one, 20 s each before the kill, the
    stops of a worker's three builds could take a minute.)"""
    running = []
    for build in builds:
        _release(build)
        if build.process is not None and build.process.poll() is None:
            with contextlib.suppress(OSError):
                os.killpg(build.process.pid, signal.SIGTERM)
            running.append(build)
    deadline = time.monotonic() + STOP_WAIT
    for build in running:
        if not _ended(build.process, deadline):
            _kill_session(build.process.pid)
            _ended(build.process, time.monotonic() + 1.0)
    for build in builds:
        shutil.rmtree(build.folder, ignore_errors=True)


def _ended(process: subprocess.Popen, deadline: float) -> bool:
    """``process`` has ended, waited for until ``deadline`` (polled: a stop run by a signal
    handler that interrupted a ``poll`` of the same process must not wait for its lock)."""
    while process.poll() is None:
        if time.monotonic() > deadline:
            return False
        time.sleep(0.01)
    return True


def _kill_session(sid: int) -> None:
    """SIGKILL to every process of session ``sid``: a builder and its compilers (each leads a
    process group of its own); found in /proc on Linux, elsewhere the builder's group only."""
    with contextlib.suppress(OSError):
        os.killpg(sid, signal.SIGKILL)
    try:
        pids = [int(name) for name in os.listdir("/proc") if name.isdigit()]
    except OSError:
        return
    for pid in pids:
        with contextlib.suppress(OSError):
            if os.getsid(pid) == sid:
                os.kill(pid, signal.SIGKILL)


_LIVE: set[Build] = set()


def _cpus() -> int:
    """The CPUs this process may run on."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # not on Linux
        return os.cpu_count() or 1


def stop_all() -> None:
    """End every running build of this process."""
    _stop(list(_LIVE))


def _terminate(signum: int, _frame) -> None:
    """SIGTERM with the default action: the builds ended and their folders removed first."""
    stop_all()
    signal.signal(signum, signal.SIG_DFL)
    os.kill(os.getpid(), signum)


def _interrupt(signum: int, frame) -> None:
    """Ctrl-C as ever (KeyboardInterrupt), remembered: the builds are not finished after it."""
    INTERRUPTED.append(signum)
    signal.default_int_handler(signum, frame)


INTERRUPTED: list[int] = []  # the Ctrl-C seen while builds ran


def _guard() -> None:
    """While builds run, a SIGTERM that would end the process at once ends them first, and
    a Ctrl-C is remembered (main thread, default handlers only; a handler of the caller's
    raises, and the caller's exit ends them: :func:`stop_all`)."""
    if threading.current_thread() is not threading.main_thread():
        return
    if signal.getsignal(signal.SIGTERM) == signal.SIG_DFL:
        signal.signal(signal.SIGTERM, _terminate)
    if signal.getsignal(signal.SIGINT) is signal.default_int_handler:
        signal.signal(signal.SIGINT, _interrupt)


def _release(build: Build) -> None:
    """``build`` no longer live; with the last one, the default handlers put back where
    :func:`_guard` replaced them (a caller's own handlers set meanwhile are kept)."""
    _LIVE.discard(build)
    if _LIVE or threading.current_thread() is not threading.main_thread():
        return
    if signal.getsignal(signal.SIGTERM) is _terminate:
        signal.signal(signal.SIGTERM, signal.SIG_DFL)
    if signal.getsignal(signal.SIGINT) is _interrupt:
        signal.signal(signal.SIGINT, signal.default_int_handler)
