"""The process that builds compiled kernels: C written and compiled from a build folder.

:mod:`planar_biped.nlp.cache` saves the functions (CasADi's serialization) and a
``build.json`` into a private folder ``CACHE/.build-PID-*`` and starts this file as a script in
a session of its own, so that neither writing the C (:func:`planar_biped.nlp.c_source.generated`:
1-2 s of Python for a gait's kernels) nor compiling it holds up the solves. It

- lowers its priority by ``nice`` (a background build: the solves keep their CPUs), with
  ``group`` its session's scheduling group's too (Linux's autogroups);
- writes each function's C, the largest first, and compiles it to an object while it writes
  the next, at most ``cpus`` compilers at a time, the largest first,
  each in a process group of its own, killed whole (the compiler and its cc1 and as) when it
  runs past ``timeout`` seconds;
- links each library's objects and moves the library into the cache under a name that ends
  in the first 32 hex digits of its content's sha256 (:func:`planar_biped.nlp.cache.find`
  loads only a file whose content has the hash its name states);
- on SIGTERM, SIGINT or SIGHUP, and when the process that started it is gone without having
  left a file ``detached`` in the folder (it does as it ends normally: the build is then
  finished for later runs), kills its compilers, removes the build folder and exits;
- prints one JSON line on stdout: ``{"error": null}`` or ``{"error": "<one line>"}``.
"""

from __future__ import annotations

import hashlib
import json
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

POLL = 0.02  # [s] between two looks at the running compilers
DIGITS = 32  # hex digits of the content's sha256 in a library's file name
SIGNALS = (signal.SIGTERM, signal.SIGINT, signal.SIGHUP)  # those that stop a build


class Failed(Exception):
    """A compiler failed, hung or wrote nothing; the message is the user's one line."""


class Stopped(BaseException):
    """A signal asked this build to stop."""


STARTING: list[bool] = []  # a compiler is being started (a signal waits for its record)
DEFERRED: list[int] = []  # the signal that came meanwhile


def _stop(signum, _frame) -> None:
    """The first signal stops the build; the cleanup after it is not interrupted again."""
    for other in SIGNALS:
        signal.signal(other, signal.SIG_IGN)
    if STARTING:
        DEFERRED.append(signum)
        return
    raise Stopped(signum)


def _check_parent(parent: int, folder: Path) -> None:
    """:class:`Stopped` when ``parent`` is gone and did not leave the build to finish."""
    if os.getppid() != parent and not (folder / "detached").exists():
        raise Stopped(signal.SIGTERM)


def digest(path: Path) -> str:
    """The first :data:`DIGITS` hex digits of the sha256 of a file's content."""
    return hashlib.sha256(path.read_bytes()).hexdigest()[:DIGITS]


class Compilers:
    """The running compiler processes, each the leader of its own process group."""

    def __init__(self, command: list[str], timeout: float) -> None:
        self.command, self.timeout = command, timeout
        self.running: dict[subprocess.Popen, tuple[float, Path, Path]] = {}

    def start(self, args: list[str], target: Path) -> None:
        log = target.with_suffix(".log")
        # a signal between the fork and the bookkeeping would leave a compiler nobody kills:
        # it is raised once the compiler is recorded
        STARTING.append(True)
        try:
            self._start(args, target, log)
        finally:
            STARTING.clear()
            if DEFERRED:
                raise Stopped(DEFERRED[0])

    def _start(self, args: list[str], target: Path, log: Path) -> None:
        with open(log, "wb") as err:
            try:
                process = subprocess.Popen([*self.command, *args], stdin=subprocess.DEVNULL,
                                           stdout=subprocess.DEVNULL, stderr=err,
                                           process_group=0)  # fmt: skip
            except OSError as exc:
                message = f"cannot run the C compiler {self.command[0]} ({exc.strerror})"
                raise Failed(message) from None
        self.running[process] = (time.monotonic(), target, log)

    def finished(self) -> list[Path]:
        """The targets whose compiler ended since the last call; :class:`Failed` when one
        failed, ran past the timeout or exited 0 without writing its target."""
        done = []
        for process, (started, target, log) in list(self.running.items()):
            code = process.poll()
            if code is None:
                if time.monotonic() - started > self.timeout:
                    self.kill()
                    raise Failed(f"the C compiler ({self.command[0]}) ran over {self.timeout:g} "
                                 "s (PLANAR_BIPED_COMPILE_TIMEOUT): killed")  # fmt: skip
                continue
            del self.running[process]
            if code != 0:
                lines = log.read_text(errors="replace").strip().splitlines()
                raise Failed(f"the C compiler ({self.command[0]}) failed: "
                             f"{lines[-1] if lines else f'exit status {code}'}")  # fmt: skip
            if not target.is_file():
                raise Failed(f"the C compiler ({self.command[0]}) exited 0 without writing "
                             f"{target.name}")  # fmt: skip
            done.append(target)
        return done

    def kill(self) -> None:
        """SIGKILL to every running compiler's process group, and wait for them."""
        for process in self.running:
            try:
                os.killpg(process.pid, signal.SIGKILL)
            except OSError:  # already gone
                pass
        for process in self.running:
            process.wait()
        self.running.clear()


def build(plan: dict, folder: Path, parent: int) -> None:
    """Every library of ``plan`` (``build.json``) built and moved into the cache."""
    if plan.get("nice"):  # in the background: the solves first (the compilers inherit it)
        os.nice(int(plan["nice"]))
        if plan.get("group"):
            _lower_autogroup(int(plan["nice"]))
    compilers = Compilers(plan["compiler"], float(plan["timeout"]))
    cache = Path(plan["cache"])
    queue = sorted(((lib, obj) for lib, spec in enumerate(plan["libraries"])
                    for obj in spec["objects"]), key=lambda lo: -lo[1]["weight"])  # fmt: skip
    left = [len(spec["objects"]) for spec in plan["libraries"]]
    try:
        while queue or compilers.running:
            while queue and len(compilers.running) < max(1, int(plan["cpus"])):
                lib, obj = queue.pop(0)
                c_file = folder / obj["c"]
                _write_c(folder / obj["function"], obj["part"], c_file)
                compilers.start(["-c", str(c_file), "-o", str(c_file.with_suffix(".o"))],
                                c_file.with_suffix(".o"))  # fmt: skip
            for target in compilers.finished():  # FOLDER/<library index>/<function>.o
                lib = int(target.parent.name)
                left[lib] -= 1
                if left[lib] == 0:
                    _link(compilers, plan["libraries"][lib], folder, cache)
            time.sleep(POLL)
            _check_parent(parent, folder)
    finally:
        compilers.kill()


def _lower_autogroup(nice: int) -> None:
    """The builder's session's scheduling group given the same lower priority (Linux with
    autogroups, where each session is a group that shares the CPUs equally with the others,
    whatever its processes' nice: a session of its own had the builder's compilers take
    their full share from the solves they were to leave the CPUs to, and the first run's
    uncompiled solve took twice as long). Only a session the builder leads; the kernel
    allows one change per 0.1 s over the system (two builders started together retry)."""
    if os.getsid(0) != os.getpid():
        return
    for _ in range(5):
        try:
            with open("/proc/self/autogroup", "w") as handle:
                handle.write(str(nice))
            return
        except BlockingIOError:  # EAGAIN: another's change within 0.1 s
            time.sleep(0.11)
        except OSError:  # no autogroups (another system, a kernel without them)
            return


def _write_c(saved: Path, part: int, c_file: Path) -> None:
    """The C of part ``part`` of a serialized function: the function itself (0), or its
    kernel's Jacobian (1) or Hessian (2), built as :class:`NodeKernel` builds them (the package
    and CasADi imported on first use)."""
    import casadi as ca

    from planar_biped.nlp import c_source
    from planar_biped.nlp.kernel_form import NodeKernel

    if saved not in _KERNELS:
        value = ca.Function.deserialize(saved.read_text())
        _KERNELS[saved] = NodeKernel(value.name(), value, (), (), ())
    kernel = _KERNELS[saved]
    function = kernel.value if part == 0 else kernel.functions[part]
    c_file.write_text(c_source.generated(function))


_KERNELS: dict = {}  # serialized file -> its NodeKernel (derivatives built once)


def _link(compilers: Compilers, spec: dict, folder: Path, cache: Path) -> None:
    """One library linked from its objects (a compiler of its own, waited for) and moved
    into the cache."""
    so_file = folder / spec["objects"][0]["c"].split("/")[0] / "library.so"
    objects = [str((folder / o["c"]).with_suffix(".o")) for o in spec["objects"]]
    linker = Compilers(compilers.command, compilers.timeout)
    linker.start([*objects, "-o", str(so_file)], so_file)
    try:
        while not linker.finished():
            time.sleep(POLL)
    finally:
        linker.kill()
    try:
        os.replace(so_file, cache / f"{spec['stem']}-{digest(so_file)}.so")
    except OSError as exc:
        raise Failed(f"cannot write the compiled kernel into {cache}: {exc.strerror}") from None


def main(argv: list[str]) -> int:
    """``builder.py FOLDER PARENT_PID PACKAGE_ROOT``: build FOLDER's ``build.json``, then
    remove FOLDER."""
    folder, parent = Path(argv[0]), int(argv[1])
    sys.path.insert(0, argv[2])  # the package, for its C generator
    for signum in SIGNALS:
        signal.signal(signum, _stop)
    error: str | None = None
    try:
        _check_parent(parent, folder)
        build(json.loads((folder / "build.json").read_text()), folder, parent)
    except Failed as exc:
        error = str(exc)
    except OSError as exc:  # a full disk, the folder removed
        error = f"cannot build the compiled kernels in {folder.parent}: {exc.strerror or exc}"
    except Stopped as exc:
        shutil.rmtree(folder, ignore_errors=True)
        return 128 + int(exc.args[0])
    finally:
        shutil.rmtree(folder, ignore_errors=True)
    try:
        os.write(1, (json.dumps({"error": error}) + "\n").encode())
    except OSError:  # the parent is gone (a detached build)
        pass
    return 0 if error is None else 1


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
