"""The walk-to-run transition study: optimal gaits over a speed range, and where they cross.

The unit of work is one (robot, gait, speed, c_P) optimization (:func:`run_task`), run
through an executor: in this process (``jobs=1``), in local worker processes (``jobs > 1``)
or on an existing Dask cluster (``scheduler``). Each gait is continued in speed from a seed
near the middle of the range outward, every point warm-started from its converged
neighbour. Every finished point is written at once (atomically) to ``DIR/gaits/`` and the
summary ``DIR/sweep.json`` / ``DIR/sweep.csv`` rewritten, so an interrupted sweep keeps all
finished work and a sweep started again over the same DIR reuses every converged gait of the
same robot, gait, speed and c_P without recomputing it.

Output (DESIGN.md): ``sweep.json`` (``planar_biped.sweep`` v1), ``sweep.csv``,
``gaits/*.json``, the figures (PNG) and ``table1.md``.
"""

from __future__ import annotations

import concurrent.futures as cf
import csv
import io
import json
import math
import os
import signal
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from planar_biped.errors import BadInput, GaitFileError, OptimizationFailed, PlanarBipedError
from planar_biped.files import atomic_write_text
from planar_biped.gait import GAITS, METRICS, Gait, load_gait, save_gait
from planar_biped.optimize import DEFAULT_C_P, DEFAULT_MU, check_inputs, optimize_gait
from planar_biped.robot import Robot

FORMAT = "planar_biped.sweep"
VERSION = 1
DEFAULT_SPEEDS = "1.5:2.5:0.1"
MAX_SPEEDS = 1000  # a range giving more speeds is a typo (e.g. step 1e-12), not a study


def parse_speeds(text: str) -> list[float]:
    """'start:stop:step' (inclusive) or a comma list '1.5,2.0' -> speeds [m/s]."""
    try:
        if ":" in text:
            parts = [float(p) for p in text.split(":")]
            if len(parts) != 3:
                raise ValueError
            start, stop, step = parts
            if not all(map(math.isfinite, parts)) or step <= 0 or stop < start:
                raise ValueError
            n = math.floor((stop - start) / step + 1e-9) + 1
            if n > MAX_SPEEDS:
                raise BadInput(
                    f"--speeds {text!r} gives {n} speeds; at most {MAX_SPEEDS} (use a larger step)"
                )
            speeds = [round(start + k * step, 10) for k in range(n)]
        else:
            speeds = sorted({float(p) for p in text.split(",") if p.strip()})
    except ValueError:
        raise BadInput(
            f"--speeds {text!r} is malformed: give start:stop:step (e.g. 1.5:2.5:0.1) with "
            "step > 0 and stop >= start, or a list like 1.5,2.0,2.5"
        ) from None
    if not speeds or any(not math.isfinite(v) or v <= 0 for v in speeds):
        raise BadInput(f"--speeds {text!r}: every speed must be a positive number [m/s]")
    return speeds


def parse_gaits(text: str) -> list[str]:
    gaits = [g.strip() for g in text.split(",") if g.strip()]
    bad = [g for g in gaits if g not in GAITS]
    if bad or not gaits:
        raise BadInput(f"--gaits {text!r}: choose from {', '.join(GAITS)} (comma separated)")
    return gaits


@dataclass(frozen=True)
class Task:
    """One optimization: picklable, so it can run in another process or on a cluster."""

    gait: str
    speed: float
    robot: str
    c_P: float
    mu: float
    warm: dict | None = None  # a neighbour's gait file contents (continuation)
    also_cold: bool = False  # also start from the default guess, keep the cheaper gait


def run_task(task: Task) -> dict[str, Any]:
    """Optimize one point; returns {converged, gait (file dict or None), reason, wall_time}."""
    start = time.perf_counter()
    warm = Gait.from_dict(task.warm) if task.warm else None
    try:
        gait = optimize_gait(
            task.gait,
            task.speed,
            robot=task.robot,
            c_P=task.c_P,
            mu=task.mu,
            warm_start=warm,
            also_cold=task.also_cold,
        )
        result = {"converged": True, "gait": gait.to_dict(), "reason": ""}
    except OptimizationFailed as exc:
        best = exc.best.to_dict() if isinstance(exc.best, Gait) else None
        result = {"converged": False, "gait": best, "reason": str(exc)}
    except PlanarBipedError as exc:
        result = {"converged": False, "gait": None, "reason": str(exc)}
    result["wall_time"] = time.perf_counter() - start
    return result


class _Deferred:
    """An inline 'future' that runs when it is waited for (jobs = 1)."""

    def __init__(self, fn: Callable, arg: Any) -> None:
        self._fn, self._arg, self._value = fn, arg, None

    def run(self) -> None:
        self._value = self._fn(self._arg)

    def result(self) -> Any:
        return self._value


class _Executor:
    """submit / wait-for-any over inline execution, a process pool, or a Dask client."""

    def __init__(self, jobs: int, scheduler: str | None) -> None:
        self._client = self._pool = None
        if scheduler:
            try:
                from distributed import Client
            except ImportError:
                raise BadInput("--scheduler needs dask: pip install 'dask[distributed]'") from None
            try:
                self._client = Client(scheduler, timeout="10s")
            except OSError as exc:
                raise BadInput(f"cannot reach the Dask scheduler {scheduler}: {exc}") from None
        elif jobs > 1:
            import multiprocessing

            self._pool = cf.ProcessPoolExecutor(
                max_workers=jobs, mp_context=multiprocessing.get_context("forkserver")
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

    def close(self) -> None:
        if self._pool is not None:
            self._pool.shutdown(wait=False, cancel_futures=True)
        if self._client is not None:
            self._client.close()


@dataclass
class Point:
    gait: str
    speed: float
    converged: bool = False
    metrics: dict[str, float] = field(default_factory=dict)
    gait_file: str | None = None
    reason: str = "not computed"
    reused: bool = False

    def to_dict(self) -> dict:
        return {
            "speed": self.speed,
            "converged": self.converged,
            "metrics": self.metrics,
            "gait_file": self.gait_file,
            "reason": self.reason,
        }


def gait_file_name(gait: str, speed: float, converged: bool = True) -> str:
    return f"{gait}_{speed:.3f}{'' if converged else '.unconverged'}.json"


def transition(points: dict[str, list[Point]]) -> tuple[dict | None, str]:
    """Where running becomes cheaper than walking: linear interpolation of the cot
    difference between neighbouring speeds at which both gaits converged."""
    walk = {p.speed: p.metrics["cot"] for p in points.get("walking", []) if p.converged}
    run = {p.speed: p.metrics["cot"] for p in points.get("running", []) if p.converged}
    both = sorted(set(walk) & set(run))
    if len(both) < 2:
        return None, "fewer than two speeds at which both gaits converged"
    diff = [walk[v] - run[v] for v in both]  # > 0: running is cheaper
    for k in range(len(both) - 1):
        (v0, d0), (v1, d1) = (both[k], diff[k]), (both[k + 1], diff[k + 1])
        if d0 <= 0.0 < d1 or d0 < 0.0 <= d1:
            v = v0 + (v1 - v0) * (-d0) / (d1 - d0)
            w = (v - v0) / (v1 - v0)
            cot = (1 - w) * walk[v0] + w * walk[v1]
            return {"speed": v, "cot": cot, "between": [v0, v1]}, ""
    if all(d > 0 for d in diff):
        return None, f"running is cheaper than walking at every speed {both[0]}-{both[-1]} m/s"
    if all(d < 0 for d in diff):
        return None, f"walking is cheaper than running at every speed {both[0]}-{both[-1]} m/s"
    return None, "the cost curves cross more than once or only touch"


@dataclass
class SweepResult:
    directory: Path
    points: dict[str, list[Point]]
    transition: dict | None
    transition_reason: str
    computed: int
    reused: int
    interrupted: bool = False

    def summary(self) -> str:
        lines = []
        for gait, pts in self.points.items():
            ok = sum(p.converged for p in pts)
            lines.append(f"{gait}: {ok}/{len(pts)} speeds converged")
        if self.transition:
            t = self.transition
            lines.append(f"walk-to-run transition at {t['speed']:.3f} m/s (cot {t['cot']:.4f})")
        else:
            lines.append(f"no transition in the range: {self.transition_reason}")
        lines.append(f"{self.computed} optimized, {self.reused} reused from {self.directory}")
        return "\n".join(lines)


def _reusable(path: Path, task: Task, robot: Robot) -> Gait | None:
    if not path.is_file():
        return None
    try:
        gait = load_gait(path)
    except GaitFileError:
        return None
    same = (
        gait.converged
        and gait.gait == task.gait
        and gait.robot["urdf_sha256"] == robot.urdf_sha256
        and math.isclose(gait.speed, task.speed, rel_tol=1e-9)
        and math.isclose(gait.c_P, task.c_P, rel_tol=1e-12, abs_tol=0.0)
        and math.isclose(gait.mu, task.mu)
    )
    return gait if same else None


def _continuation_order(speeds: list[float]) -> tuple[float, list[list[float]]]:
    """The seed speed (middle of the range) and the chains outward from it."""
    middle = 0.5 * (speeds[0] + speeds[-1])
    seed = min(speeds, key=lambda v: (abs(v - middle), v))
    up = [v for v in speeds if v > seed]
    down = sorted((v for v in speeds if v < seed), reverse=True)
    return seed, [c for c in (up, down) if c]


def run_sweep(
    directory: str | os.PathLike,
    *,
    speeds: list[float],
    gaits: list[str],
    robot: str = "human_five_link",
    c_P: float = DEFAULT_C_P,
    mu: float = DEFAULT_MU,
    jobs: int = 1,
    scheduler: str | None = None,
    figures: bool = True,
    cold_starts: bool = False,
    progress: Callable[[str], None] | None = None,
) -> SweepResult:
    """Run (or resume) the sweep into ``directory``; see the module docstring.

    ``cold_starts``: every point is also solved from the default initial guess and the
    cheaper converged gait kept (continuation can settle in a slightly worse local optimum;
    about twice the work).
    """
    if jobs < 1:
        raise BadInput(f"--jobs must be at least 1, got {jobs}")
    for v in speeds:
        check_inputs(v, c_P, mu)
    model = Robot(robot)
    out = Path(directory)
    try:
        (out / "gaits").mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise BadInput(f"cannot create the output folder {out}: {exc}") from None
    say = progress or (lambda line: print(line, file=sys.stderr, flush=True))
    points = {g: [Point(g, v) for v in speeds] for g in gaits}
    by_key = {(g, v): p for g in gaits for p, v in zip(points[g], speeds, strict=True)}
    total = len(by_key)
    done_gaits: dict[tuple[str, float], Gait] = {}
    reused = computed = 0
    for (g, v), point in by_key.items():
        name = gait_file_name(g, v)
        task = Task(g, v, robot, c_P, mu)
        gait = _reusable(out / "gaits" / name, task, model)
        if gait is not None:
            done_gaits[(g, v)] = gait
            point.converged, point.metrics, point.gait_file = True, gait.metrics, f"gaits/{name}"
            point.reason, point.reused = "", True
            reused += 1
    if reused:
        say(f"reusing {reused}/{total} finished gaits in {out / 'gaits'}")

    def record(task: Task, result: dict) -> None:
        point = by_key[(task.gait, task.speed)]
        if result["gait"] is not None:
            gait = Gait.from_dict(result["gait"])
            name = gait_file_name(task.gait, task.speed, gait.converged and result["converged"])
            save_gait(gait, out / "gaits" / name)
            point.metrics, point.gait_file = gait.metrics, f"gaits/{name}"
            if result["converged"]:
                done_gaits[(task.gait, task.speed)] = gait
        # marked converged only once its file is on disk: a signal in save_gait leaves the
        # point unconverged, never "converged" without metrics or file
        point.converged, point.reason = result["converged"], result["reason"]
        _write_summary(out, points, robot, model, c_P, mu, speeds)

    executor = _Executor(jobs, scheduler)
    seed, chains = _continuation_order(speeds)
    order = {g: [list(c) for c in chains] for g in gaits}
    pending: dict[Any, tuple[Task, int | None]] = {}  # future -> (task, chain index)
    busy: set[tuple[str, int]] = set()

    def submit(g: str, v: float, chain: int | None) -> None:
        done = [u for u in speeds if (g, u) in done_gaits]
        warm = done_gaits[(g, min(done, key=lambda u: abs(u - v)))] if done else None
        task = Task(g, v, robot, c_P, mu, warm.to_dict() if warm else None, cold_starts)
        pending[executor.submit(run_task, task)] = (task, chain)
        if chain is not None:
            busy.add((g, chain))

    def advance(g: str) -> None:
        """Each idle chain of a gait takes its next speed, warm from the nearest done one."""
        for i, chain in enumerate(order[g]):
            while chain and (g, chain[0]) in done_gaits:
                chain.pop(0)
            if chain and (g, i) not in busy:
                submit(g, chain.pop(0), i)

    interrupted, signum = False, signal.SIGINT
    previous = signal.getsignal(signal.SIGTERM)
    if _in_main_thread():
        signal.signal(signal.SIGTERM, _raise_interrupt)
    try:
        for g in gaits:
            if (g, seed) in done_gaits:
                advance(g)
            else:
                submit(g, seed, None)
        started, finished = time.perf_counter(), reused
        while pending:
            for future in executor.wait_any(list(pending)):
                task, chain = pending.pop(future)
                result = future.result()
                record(task, result)
                finished += 1
                computed += 1
                say(_progress_line(finished, total, task, result, by_key, started))
                if chain is not None:
                    busy.discard((task.gait, chain))
                advance(task.gait)
    except KeyboardInterrupt as stop:
        interrupted = True
        signum = getattr(stop, "signum", signal.SIGINT)
    finally:
        executor.close()
        if _in_main_thread():
            signal.signal(signal.SIGTERM, previous)
    transition_point, reason = transition(points)
    _write_summary(out, points, robot, model, c_P, mu, speeds)
    if not interrupted:
        _write_table(out, points, done_gaits, c_P)
        if figures:
            from planar_biped.plots import sweep_figures

            sweep_figures(out, points, done_gaits, transition_point, model)
    result = SweepResult(out, points, transition_point, reason, computed, reused, interrupted)
    if interrupted:
        raise SweepInterrupted(result, signum)
    return result


def _in_main_thread() -> bool:
    import threading

    return threading.current_thread() is threading.main_thread()


class _Terminated(KeyboardInterrupt):
    """SIGTERM, handled like Ctrl-C but remembered, so the exit status can say which."""

    def __init__(self, signum: int) -> None:
        super().__init__(f"signal {signum}")
        self.signum = signum


def _raise_interrupt(signum, _frame) -> None:
    raise _Terminated(signum)


def _progress_line(finished: int, total: int, task: Task, result: dict, by_key, started) -> str:
    state = "converged" if result["converged"] else "FAILED"
    cot = by_key[(task.gait, task.speed)].metrics.get("cot")
    cot_text = f"cot {cot:.4f}" if cot is not None else "no point"
    line = (
        f"[{finished}/{total}] {task.gait} {task.speed:.3f} m/s: {cot_text} ({state}, "
        f"{result['wall_time']:.1f} s; elapsed {time.perf_counter() - started:.0f} s)"
    )
    return line + (f": {result['reason']}" if not result["converged"] else "")


class SweepInterrupted(KeyboardInterrupt):
    """Ctrl-C or SIGTERM: the finished points are on disk; ``result`` says which.

    ``signum`` is the signal that stopped the sweep (SIGINT for Ctrl-C, or SIGTERM).
    """

    def __init__(self, result: SweepResult, signum: int = signal.SIGINT) -> None:
        super().__init__("sweep interrupted")
        self.result = result
        self.signum = int(signum)


def _write_summary(out: Path, points, robot: str, model: Robot, c_P, mu, speeds) -> None:
    point, reason = transition(points)
    doc = {
        "format": FORMAT,
        "version": VERSION,
        "robot": {
            "name": model.name,
            "urdf": robot,
            "urdf_sha256": model.urdf_sha256,
            "mass": model.mass,
        },
        "c_P": c_P,
        "mu": mu,
        "speeds": speeds,
        "gaits": {g: [p.to_dict() for p in pts] for g, pts in points.items()},
        "transition": point,
        "transition_reason": reason,
    }
    atomic_write_text(out / "sweep.json", json.dumps(doc, indent=1) + "\n")
    buffer = io.StringIO()
    writer = csv.writer(buffer)
    writer.writerow(["gait", "speed", "converged", *METRICS, "gait_file", "reason"])
    for g, pts in points.items():
        for p in pts:
            writer.writerow(
                [
                    g,
                    p.speed,
                    p.converged,
                    *[p.metrics.get(m, "") for m in METRICS],
                    p.gait_file or "",
                    p.reason,
                ]
            )
    atomic_write_text(out / "sweep.csv", buffer.getvalue())


PAPER_TABLE1 = {  # Römer, Bauer, Fidlin, Table 1 (2 m/s)
    "walking": {
        "cot": 0.1421,
        "w_stat": 0.0577,
        "w_imp": 0.0129,
        "delta": 0.9443,
        "u_max": 666.0,
        "step_length": 0.55,
        "step_frequency": 3.7,
    },
    "running": {
        "cot": 0.1421,
        "w_stat": 0.0279,
        "w_imp": 0.0282,
        "delta": 0.9836,
        "u_max": 248.0,
        "step_length": 0.47,
        "step_frequency": 4.3,
    },
}
TABLE_COLUMNS = [
    ("cot", "cot", "{:.4f}"),
    ("w_stat", "w_stat", "{:.4f}"),
    ("w_imp", "w_imp", "{:.4f}"),
    ("delta", "δ", "{:.4f}"),
    ("u_max", "u_max [N m]", "{:.0f}"),
    ("step_length", "ℓ_step [m]", "{:.2f}"),
    ("step_frequency", "f_step [Hz]", "{:.1f}"),
]


def table1(gaits: dict[str, Gait], c_P: float, speed: float = 2.0) -> str:
    """Table 1 (the paper's columns) for this package's gaits beside the paper's values."""
    header = "| gait | source | " + " | ".join(label for _, label, _ in TABLE_COLUMNS) + " |"
    lines = [
        f"# Table 1: walking and running at {speed:g} m/s",
        "",
        f"c_P = {c_P:g} W/(N m)^2; paper: Römer, Bauer, Fidlin, Table 1.",
        "",
        header,
        "|" + " --- |" * (len(TABLE_COLUMNS) + 2),
    ]
    for name in ("walking", "running"):
        gait = gaits.get(name)
        if gait is not None:
            cells = [fmt.format(gait.metrics[key]) for key, _, fmt in TABLE_COLUMNS]
            lines.append(f"| {name} | planar_biped | " + " | ".join(cells) + " |")
        else:
            lines.append(
                f"| {name} | planar_biped | " + " | ".join("n/a" for _ in TABLE_COLUMNS) + " |"
            )
        cells = [fmt.format(PAPER_TABLE1[name][key]) for key, _, fmt in TABLE_COLUMNS]
        lines.append(f"| {name} | paper | " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def _write_table(out: Path, points, done_gaits: dict, c_P: float) -> None:
    speeds = sorted({v for (_, v) in done_gaits})
    if not speeds:
        return
    speed = min(speeds, key=lambda v: abs(v - 2.0))
    gaits = {g: done_gaits[(g, speed)] for g in GAITS if (g, speed) in done_gaits}
    atomic_write_text(out / "table1.md", table1(gaits, c_P, speed))
