"""Where a study's optimizations run: this process, local worker processes or a Dask cluster.

The unit of work is one (robot, gait, speed, c_P) optimization, or one start of its
multi-start (:func:`run_task`, a picklable :class:`Task`; :func:`merge_starts` joins a point's
starts); :class:`Executor` submits tasks and waits for any to finish. SIGTERM is turned
into a KeyboardInterrupt (:class:`Interrupts`) so a study stops as on Ctrl-C, keeping
every finished result; :meth:`Executor.close` then ends the running workers at once, with
the compilers a worker started (each worker leads a process group of its own). Worker
processes die with the study: each watches its parent (:func:`_watch_parent`), so a SIGKILL
of the study leaves no worker behind.
"""

from __future__ import annotations

import concurrent.futures as cf
import contextlib
import ctypes
import dataclasses
import functools
import os
import signal
import sys
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from planar_biped.defaults import DEFAULT_SETTINGS, ProblemSettings
from planar_biped.errors import BadInput, OptimizationFailed, PlanarBipedError
from planar_biped.gait import Gait
from planar_biped.gaits.optimize import best_of_starts, optimize_gait, optimize_start
from planar_biped.model.robot import RobotSpec
from planar_biped.nlp import cache

CONNECT_TIMEOUT = 10.0  # [s] for a Dask scheduler to answer
PARENT_POLL = 0.5  # [s] how often a worker checks that the study is still alive
STOP_WAIT = 5.0  # [s] the stopped workers are given to end (with their builds) together
PR_SET_PDEATHSIG = 1  # Linux prctl option: a signal sent to this process when its parent dies


@dataclass(frozen=True)
class Task:
    """One optimization: picklable, so it can run in another process or on a cluster."""

    gait: str
    speed: float
    robot: RobotSpec
    c_P: float
    mu: float
    warm: dict | None = None  # a neighbour's gait file contents (continuation)
    also_cold: bool = False  # also start from the default guess, keep the cheaper gait
    starts: int = 1  # multi-start: random initial guesses besides the warm start
    settings: ProblemSettings = DEFAULT_SETTINGS  # discretization and design bounds
    start: int | None = None  # only this start of the multi-start (see run_task)

    def part(self, start: int) -> Task:
        """The task of one start of this point (0: the warm start, k: random start k)."""
        return dataclasses.replace(self, start=start)


def run_task(task: Task) -> dict[str, Any]:
    """Optimize one point; returns {converged, gait (file dict or None), reason, wall_time}.

    A task with ``start`` set runs that start alone (:func:`~planar_biped.gaits.optimize.
    optimize_start`) and returns {start: {gait, unsampled}, wall_time}, or a failure as
    above; :func:`merge_starts` of a point's parts in order is the whole point's result."""
    start = time.perf_counter()
    warm = Gait.from_dict(task.warm) if task.warm else None
    options = dataclasses.asdict(task.settings)
    if task.start is None:
        result = _outcome(lambda: optimize_gait(
            task.gait, task.speed, robot=task.robot, c_P=task.c_P, mu=task.mu, warm_start=warm,
            also_cold=task.also_cold, starts=task.starts, **options))  # fmt: skip
    else:
        result = _outcome(lambda: optimize_start(
            task.gait, task.speed, task.start, robot=task.robot, c_P=task.c_P, mu=task.mu,
            warm_start=warm, also_cold=task.also_cold, **options))  # fmt: skip
    result["wall_time"] = time.perf_counter() - start
    return result


def merge_starts(task: Task, parts: list[dict[str, Any]]) -> dict[str, Any]:
    """The result of the whole point from its parts' results (start 0, 1, ... in order), as
    :func:`run_task` of the point gives it: the first part that failed ends the point there,
    as in :func:`~planar_biped.gaits.optimize.optimize_gait`."""
    tried, unsampled = [], []
    for part in parts:
        if "start" not in part:
            result = dict(part)
            break
        gait = part["start"]["gait"]
        tried.append(Gait.from_dict(gait) if gait is not None else None)
        unsampled += part["start"]["unsampled"]
    else:
        result = _outcome(
            functools.partial(best_of_starts, task.gait, task.speed, tried, unsampled)
        )
    result["wall_time"] = sum(part["wall_time"] for part in parts)  # the point's work
    return result


def _outcome(call: Callable[[], Any]) -> dict[str, Any]:
    """{converged, gait, reason} of a call returning a Gait, or {start: {gait, unsampled}}
    of one returning a start; a failure is reported at its point, never raised."""
    try:
        out = call()
        if isinstance(out, Gait):
            return {"converged": True, "gait": out.to_dict(), "reason": ""}
        gait, unsampled = out
        return {"start": {"gait": gait.to_dict() if gait else None, "unsampled": unsampled}}
    except OptimizationFailed as exc:
        best = exc.best.to_dict() if isinstance(exc.best, Gait) else None
        return {"converged": False, "gait": best, "reason": str(exc)}
    except PlanarBipedError as exc:
        return {"converged": False, "gait": None, "reason": str(exc)}
    except Exception as exc:  # a bug at one point must not end the study: report it there
        interrupt = interrupt_in(exc)
        if interrupt is not None:
            raise interrupt from None
        reason = f"internal error ({type(exc).__name__}: {exc})"
        return {"converged": False, "gait": None, "reason": reason}


def interrupt_in(exc: BaseException) -> KeyboardInterrupt | None:
    """The Ctrl-C or SIGTERM behind an exception, if any: one raised while a C extension ran
    (CasADi's SWIG wrappers) surfaces as the cause of a SystemError ("returned a result with
    an exception set"), and is an interrupt of the study, not an error at one point."""
    seen = set()
    while exc is not None and id(exc) not in seen:
        if isinstance(exc, KeyboardInterrupt):
            return exc
        seen.add(id(exc))
        exc = exc.__cause__ or exc.__context__
    return None


class _Deferred:
    """An inline 'future' that runs when it is waited for (jobs = 1)."""

    def __init__(self, fn: Callable, arg: Any) -> None:
        self._fn, self._arg, self._value = fn, arg, None
        self.done = False

    def run(self) -> None:
        self._value = self._fn(self._arg)
        self.done = True

    def result(self) -> Any:
        return self._value


def _watch_parent(study_pid: int) -> None:
    """Worker initializer: lead a process group (:func:`_stop` ends it whole: the worker and
    the C compilers building its kernels on a first run, which outlived a SIGTERM otherwise);
    end this worker when the study process is gone.

    On Linux the kernel sends SIGKILL when the parent (the forkserver) dies; and a daemon
    thread polls every :data:`PARENT_POLL` s that the study (``study_pid``) still exists, which
    also covers the forkserver outliving the study.
    """
    if hasattr(os, "setpgid"):
        os.setpgid(0, 0)
    if sys.platform.startswith("linux"):
        try:
            libc = ctypes.CDLL(None, use_errno=True)
            libc.prctl(PR_SET_PDEATHSIG, signal.SIGKILL, 0, 0, 0)
        except (OSError, AttributeError):
            pass

    def watch() -> None:
        while True:
            time.sleep(PARENT_POLL)
            try:
                os.kill(study_pid, 0)
            except ProcessLookupError:
                os._exit(1)
            except PermissionError:  # the pid was reused by another user's process
                os._exit(1)

    threading.Thread(target=watch, name="watch-study", daemon=True).start()


def _connect(scheduler: str):
    """A Dask client of ``scheduler``, or BadInput within :data:`CONNECT_TIMEOUT` seconds.

    ``Client(address, timeout=...)`` waits forever for a server that accepts the connection
    but does not speak Dask's protocol (an HTTP server, say), so it is made in a daemon thread
    given a deadline.
    """
    try:
        from distributed import Client
    except ImportError:
        raise BadInput("--scheduler needs dask: pip install 'dask[distributed]'") from None
    box: dict[str, Any] = {}

    def connect() -> None:
        try:
            box["client"] = Client(scheduler, timeout=f"{CONNECT_TIMEOUT:g}s")
        except Exception as exc:  # OSError, TimeoutError, ValueError for a bad address
            box["error"] = exc

    thread = threading.Thread(target=connect, name="dask-connect", daemon=True)
    thread.start()
    thread.join(CONNECT_TIMEOUT + 2.0)
    if "client" in box:
        return box["client"]
    if "error" in box:
        first = (str(box["error"]).strip().splitlines() or [type(box["error"]).__name__])[0]
        raise BadInput(f"--scheduler {scheduler}: cannot reach a Dask scheduler: {first}")
    raise BadInput(
        f"--scheduler {scheduler}: no Dask scheduler answered within {CONNECT_TIMEOUT:g} s "
        "(is it the address of a Dask scheduler, e.g. tcp://host:8786?)"
    )


class Executor:
    """submit / wait-for-any over inline execution, a process pool, or a Dask client."""

    def __init__(self, jobs: int, scheduler: str | None) -> None:
        self._client = self._pool = None
        if scheduler:
            self._client = _connect(scheduler)
        elif jobs > 1:
            import multiprocessing

            self._pool = cf.ProcessPoolExecutor(
                max_workers=jobs,
                mp_context=multiprocessing.get_context("forkserver"),
                initializer=_watch_parent,
                initargs=(os.getpid(),),
            )

    def submit(self, fn: Callable, arg: Any):
        if self._client is not None:
            return self._client.submit(fn, arg, pure=False)
        if self._pool is not None:
            return self._pool.submit(fn, arg)
        return _Deferred(fn, arg)

    def wait_any(self, futures: list) -> list:
        if isinstance(futures[0], _Deferred):  # inline: run the oldest now
            futures[0].run()
            return [futures[0]]
        if self._client is not None:
            from distributed import wait

            return list(wait(futures, return_when="FIRST_COMPLETED").done)
        return list(cf.wait(futures, return_when=cf.FIRST_COMPLETED).done)

    def result(self, future) -> Any:
        """The value of one submitted call, waiting for it (inline: running it now)."""
        if isinstance(future, _Deferred) and not future.done:
            future.run()
        return future.result()

    def close(self, *, stop: bool = False) -> None:
        """Release the workers; ``stop``: end running tasks at once (Ctrl-C, SIGTERM)."""
        if self._pool is not None:
            workers = list((getattr(self._pool, "_processes", None) or {}).values())
            results = getattr(self._pool, "_result_queue", None)
            self._pool.shutdown(wait=False, cancel_futures=True)
            if stop:
                for process in workers:  # the study's own worker processes
                    _stop(process)
                deadline = time.monotonic() + STOP_WAIT
                for process in workers:
                    process.join(max(0.0, deadline - time.monotonic()))
                _close_writer(results)
        if self._client is not None:
            self._client.close()


def _close_writer(results) -> None:
    """This process's writing end of the pool's result pipe closed, once its workers are
    stopped. A worker stopped while it sent a result (a gait is 200 kB, the pipe holds 64)
    leaves half a message, and the pool's thread waits for the rest for ever (and the
    interpreter's exit with it: a sweep given SIGTERM as its first results came did not
    end); with no writer left it reads the pipe's end instead, and ends."""
    writer = getattr(results, "_writer", None)
    if writer is not None:
        with contextlib.suppress(OSError):
            writer.close()


def _stop(process) -> None:
    """SIGTERM to a worker's process group (the worker and its compilers), else to it."""
    try:
        if os.getpgid(process.pid) == process.pid:
            os.killpg(process.pid, signal.SIGTERM)
            return
    except (AttributeError, OSError):  # no process groups (Windows), or already gone
        pass
    process.terminate()


class Terminated(KeyboardInterrupt):
    """SIGTERM, handled like Ctrl-C but remembered, so the exit status can say which."""

    def __init__(self, signum: int) -> None:
        super().__init__(f"signal {signum}")
        self.signum = signum


class Interrupts:
    """SIGTERM (and Ctrl-C, unless ignored) while a study runs: raised as :class:`Terminated`,
    and remembered, so :meth:`check` raises it again when C code swallowed it (CasADi does
    when a handler runs inside IPOPT's function evaluations: the solve goes on and converges,
    and a sweep ran to its end and exit 0 after a SIGTERM). Main thread only; :meth:`restore`
    puts the previous handlers back."""

    def __init__(self) -> None:
        self.signum: int | None = None
        self._previous: dict[int, Any] = {}
        if threading.current_thread() is not threading.main_thread():
            return
        for signum in (signal.SIGINT, signal.SIGTERM):
            handler = signal.getsignal(signum)
            if signum == signal.SIGTERM or handler is signal.default_int_handler:
                self._previous[signum] = signal.signal(signum, self._raise)

    def _raise(self, signum: int, _frame) -> None:
        self.signum = signum
        cache.INTERRUPTED.append(signum)  # this process's kernel builds end with it, too
        self.check()

    def check(self) -> None:
        """Raise the interrupt received, if any (Ctrl-C as KeyboardInterrupt)."""
        if self.signum == signal.SIGINT:
            raise KeyboardInterrupt
        if self.signum is not None:
            raise Terminated(self.signum)

    def restore(self) -> None:
        for signum, handler in self._previous.items():
            signal.signal(signum, handler)
        self._previous.clear()
