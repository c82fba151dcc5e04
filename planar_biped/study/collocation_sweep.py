"""The transition study by direct collocation: ``planar-biped sweep --method collocation``.

The parametrization-free model's walk-to-run transition. Every (gait, speed) is one
:func:`~planar_biped.collocation.optimize.optimize_collocation` from the Bézier optimum at
that speed (its own warm start: a collocation solve is long, a continuation chain would run
the speeds one after another), run by the same :class:`~planar_biped.study.executor.
Executor` as the Bézier sweep (this process, ``--jobs`` local workers or a Dask cluster).
A point that does not converge from the Bézier optimum is solved once more from the
nearest converged collocation gait of its kind (a continuation in speed). With ``starts`` K
each point is solved from the Bézier optima of stance degrees D, D + 3, ... and keeps the
cheapest converged gait; a folder swept again with more starts gets only the missing ones.
The folder is a sweep folder (``gaits/``, ``sweep.json``, ``sweep.csv``, ``table1.md``, the
figures; :mod:`planar_biped.study.results`) whose ``sweep.json`` settings say
``"method": "collocation"`` and the first mesh's interval count; a Bézier sweep and a
collocation sweep never share a folder. A finished point is written at once (atomically) and
reused when the sweep is run again over the folder, if it is a converged collocation gait
of the same robot, gait, speed, c_P, mu and settings whose metrics agree with its own
samples (:func:`~planar_biped.study.reuse.verify_gait`); a point whose best point an earlier
run wrote as ``*.unconverged.json`` is kept as failed (a long solve from the same start
would fail again; remove the file to solve it again). The transition maneuvers are the
Bézier sweep's (they start and end on Bézier orbits): this sweep writes none.
"""

from __future__ import annotations

import dataclasses
import math
import signal
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from planar_biped.defaults import (
    DEFAULT_C_P,
    DEFAULT_MU,
    DEFAULT_ROBOT,
    DEFAULT_SETTINGS,
    ProblemSettings,
)
from planar_biped.errors import BadInput, GaitFileError
from planar_biped.gait import Gait, load_gait
from planar_biped.gaits.optimize import check_inputs
from planar_biped.model.robot import Robot, RobotSpec
from planar_biped.study.executor import Executor, Interrupts, _outcome
from planar_biped.study.folder import (
    check_folder,
    check_method,
    locked,
    unconverged_name,
)
from planar_biped.study.results import (
    Point,
    SweepInterrupted,
    SweepResult,
    transition,
    write_summary,
    write_table,
)
from planar_biped.study.reuse import verify_gait
from planar_biped.study.sweep import SweepRun

METHOD = "collocation"
# the settings of a collocation gait's NLP (the others make only its Bézier warm start)
COLLOCATION_FIELDS = ("clearance", "min_flight", "max_torque_rate", "braking_cost")


@dataclass(frozen=True)
class CollocationTask:
    """One collocation optimization: picklable, to run in another process or on a cluster."""

    gait: str
    speed: float
    robot: RobotSpec
    c_P: float
    mu: float
    settings: ProblemSettings = DEFAULT_SETTINGS
    intervals: int | None = None  # the first mesh (None: the collocation's default)
    warm: dict | None = None  # a converged neighbour's gait file contents (None: Bézier start)
    starts: int = 1  # the Bézier optima of stance degrees D, D + 3, ... (optimize_collocation)
    earlier: dict | None = None  # this point's converged gait from a run with fewer starts


def run_collocation_task(task: CollocationTask) -> dict[str, Any]:
    """{converged, gait (file dict or None), reason, wall_time} of one collocation point; a
    failure is reported at its point (an unconverged best point as its gait), never raised."""
    from planar_biped.collocation.optimize import DEFAULT_INTERVALS, optimize_collocation

    start = time.perf_counter()
    intervals = DEFAULT_INTERVALS if task.intervals is None else task.intervals
    warm = Gait.from_dict(task.warm) if task.warm else None
    earlier = Gait.from_dict(task.earlier) if task.earlier else None
    result = _outcome(lambda: optimize_collocation(
        task.robot, task.gait, task.speed, settings=task.settings, c_P=task.c_P, mu=task.mu,
        intervals=intervals, warm_start=warm, starts=task.starts, earlier=earlier))  # fmt: skip
    result["wall_time"] = time.perf_counter() - start
    return result


def settings_record(settings: ProblemSettings, intervals: int | None, starts: int = 1) -> dict:
    """What ``sweep.json`` records of a collocation sweep's settings."""
    from planar_biped.collocation.optimize import DEFAULT_INTERVALS

    n = DEFAULT_INTERVALS if intervals is None else intervals
    return {**dataclasses.asdict(settings), "method": METHOD, "intervals": n, "starts": starts}


def starts_tried(gait: Gait) -> int:
    """How many starts a collocation gait file's point was solved from (1 before multi-starts)."""
    return max(len(gait.parameters.get("starts") or []), 1)


def _same_task(gait: Gait, task: CollocationTask, robot: Robot) -> bool:
    """The file is a collocation gait of this task's robot, gait, speed, c_P, mu and
    settings (converged or not)."""
    p = gait.parameters
    same = (
        p.get("method") == METHOD
        and gait.gait == task.gait
        and gait.robot.get("urdf_sha256") == robot.urdf_sha256
        and math.isclose(gait.speed, task.speed, rel_tol=1e-9)
        and math.isclose(gait.c_P, task.c_P, rel_tol=1e-12, abs_tol=0.0)
        and math.isclose(gait.mu, task.mu)
    )
    for key in COLLOCATION_FIELDS:
        if key == "min_flight" and task.gait == "walking":
            continue
        ours = getattr(task.settings, key)
        same = same and p.get(key, ours if key == "min_flight" else None) == ours
    return same


def _mismatch(gait: Gait, task: CollocationTask, robot: Robot) -> str | None:
    """None when the file is another task's or another method's gait, or not converged
    (recomputed silently), "" when it is this task's and consistent with itself, else why it
    is not reused."""
    if not (gait.converged and _same_task(gait, task, robot)):
        return None
    return verify_gait(gait, robot)


def _failed_before(path: Path, task: CollocationTask, robot: Robot) -> Gait | None:
    """The best point of this task that an earlier run wrote as ``*.unconverged.json`` (a
    collocation from the same start fails the same way: it is kept, not solved again)."""
    if not path.is_file():
        return None
    try:
        gait = load_gait(path)
    except GaitFileError:
        return None
    return gait if not gait.converged and _same_task(gait, task, robot) else None


def _reusable(path: Path, task: CollocationTask, robot: Robot) -> tuple[Gait | None, str]:
    """The finished gait of a task in the folder, or None and why a file there is not
    reused ("" for none, or another task's)."""
    if not path.is_file():
        return None, ""
    try:
        gait = load_gait(path)
    except GaitFileError as exc:
        return None, f"unreadable ({exc})"
    why = _mismatch(gait, task, robot)
    if why is None:
        return None, ""
    return (gait, "") if not why else (None, why)


def run_collocation_sweep(
    directory: str | Path,
    *,
    speeds: list[float],
    gaits: list[str],
    robot: str | RobotSpec = DEFAULT_ROBOT,
    c_P: float = DEFAULT_C_P,
    mu: float = DEFAULT_MU,
    jobs: int = 1,
    scheduler: str | None = None,
    settings: ProblemSettings = DEFAULT_SETTINGS,
    intervals: int | None = None,
    starts: int = 1,
    figures: bool = True,
    progress: Callable[[str], None] | None = None,
) -> SweepResult:
    """Run (or resume) the collocation sweep into ``directory`` (module docstring).

    ``speeds`` [m/s]; ``c_P`` [W/(N m)^2]; ``mu``; ``settings`` the problem's (clearance [m],
    shortest flight [s], torque rate bound [N m/s], braking cost; its degree and nodes make
    the Bézier warm start); ``intervals``: N of the first mesh; ``starts``: each point from
    the Bézier optima of stance degrees D, D + 3, ..., the cheapest converged kept (a point
    an earlier run solved from fewer starts gets only the starts it lacks). SweepInterrupted
    on Ctrl-C or SIGTERM, with every finished point on disk."""
    if jobs < 1:
        raise BadInput(f"--jobs must be at least 1, got {jobs}")
    if isinstance(starts, bool) or not isinstance(starts, int) or starts < 1:
        raise BadInput(f"starts must be a positive integer, got {starts!r}")
    for v in speeds:
        check_inputs(v, c_P, mu)
    from planar_biped.collocation.optimize import check_collocation

    for gait in gaits:
        check_collocation(gait, 40 if intervals is None else intervals)
    spec = RobotSpec.of(robot)
    model = spec.load()
    out = Path(directory)
    try:
        (out / "gaits").mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise BadInput(f"cannot create the output folder {out}: {exc}") from None
    with locked(out):
        check_method(out, METHOD, settings_record(settings, intervals)["intervals"])
        check_folder(out, model, c_P, mu, settings)
        template = CollocationTask(gaits[0], speeds[0], spec, c_P, mu, settings, intervals,
                                   starts=starts)  # fmt: skip
        return _CollocationSweep(out, model, template, speeds, gaits, progress).run(
            jobs, scheduler, figures
        )


class _CollocationSweep(SweepRun):
    """The sweep in its locked folder: the Bézier sweep's points, files and records
    (:class:`~planar_biped.study.sweep.SweepRun`), its own tasks, reuse rules and solves."""

    def task(self, gait: str, speed: float) -> CollocationTask:
        return dataclasses.replace(self.template, gait=gait, speed=speed)

    def summary(self) -> None:
        t = self.template
        write_summary(self.out, self.points, t.robot, self.model, t.c_P, t.mu, self.speeds,
                      t.settings, settings_record(t.settings, t.intervals, t.starts))  # fmt: skip

    def reuse(self) -> list[CollocationTask]:
        """Take every reusable finished gait; the tasks left, slowest speeds first, the two
        gaits of a speed together (so that a partial sweep already brackets a crossing)."""
        todo = []
        for v in self.speeds:
            for g in self.gaits:
                name, point = self.names[g][v], self.by_key[(g, v)]
                gait, why = _reusable(self.out / "gaits" / name, self.task(g, v), self.model)
                if why:
                    self.say(f"recomputing gaits/{name}: {why}")
                if gait is not None and starts_tried(gait) < self.template.starts:
                    todo.append(dataclasses.replace(self.task(g, v), earlier=gait.to_dict()))
                    gait = None  # its missing starts are solved; it stays a candidate
                elif gait is None and not self._keep_failed(g, v):
                    todo.append(self.task(g, v))
                if gait is None:
                    continue
                self.done[(g, v)] = gait
                point.converged, point.reason, point.reused = True, "", True
                point.use(gait, f"gaits/{name}")
                self.reused += 1
        if self.reused:
            self.say(f"reusing {self.reused}/{len(self.by_key)} finished gaits in "
                     f"{self.out / 'gaits'}")  # fmt: skip
        return todo

    def _keep_failed(self, g: str, v: float) -> bool:
        """Whether an earlier run's unconverged best point of (g, v) is in the folder: it is
        kept as the point's failure, with its reason (remove the file to solve it again)."""
        name = unconverged_name(self.names[g][v])
        failed = _failed_before(self.out / "gaits" / name, self.task(g, v), self.model)
        if failed is None or starts_tried(failed) < self.template.starts:
            return False
        reasons = failed.solver.get("reasons") or [failed.solver.get("status", "unknown")]
        point = self.by_key[(g, v)]
        point.use(failed, f"gaits/{name}")
        point.reason = (f"did not converge in an earlier run ({reasons[0]}); remove "
                        f"gaits/{name} to solve it again")  # fmt: skip
        self.say(f"{g} {v:.3f} m/s: {point.reason}")
        return True

    def record(self, task: CollocationTask, result: dict) -> None:
        """The Bézier sweep's record; a point converged at last leaves no unconverged file."""
        super().record(task, result)
        if result["converged"]:
            name = unconverged_name(self.names[task.gait][task.speed])
            (self.out / "gaits" / name).unlink(missing_ok=True)

    def solve(self, todo: list[CollocationTask], executor: Executor, interrupts: Interrupts):
        """Every task from the Bézier optimum; a point that fails so is solved once more from
        the nearest converged collocation gait of its kind (a continuation in speed), as soon
        as there is one."""
        started, total = time.perf_counter(), len(self.by_key)
        running = {executor.submit(run_collocation_task, task): task for task in todo}
        failed: list[CollocationTask] = []
        while running:
            for future in executor.wait_any(list(running)):
                task = running.pop(future)
                result = executor.result(future)
                interrupts.check()
                self.record(task, result)
                if task.warm is None and task.earlier is None and not result["converged"]:
                    failed.append(task)
                else:
                    self.computed += 1
                    self.say(_line(self.reused + self.computed, total, task, result,
                                   self.by_key[(task.gait, task.speed)], started))  # fmt: skip
                for retry in self._retries(failed):
                    self.say(f"{retry.gait} {retry.speed:.3f} m/s by collocation: not converged "
                             f"from the Bézier optimum; again from the {retry.gait} gait at "
                             f"{retry.warm['speed']:.3f} m/s")  # fmt: skip
                    running[executor.submit(run_collocation_task, retry)] = retry
            if not running:  # no converged neighbour came: they stay failed
                for task in failed:
                    self.computed += 1
                    point = self.by_key[(task.gait, task.speed)]
                    self.say(_line(self.reused + self.computed, total, task,
                                   {"converged": False, "reason": point.reason,
                                    "wall_time": 0.0}, point, started))  # fmt: skip
                failed.clear()

    def _retries(self, failed: list[CollocationTask]) -> list[CollocationTask]:
        """The failed tasks (taken out of ``failed``) that now have a converged neighbour of
        their gait, each warm-started from the nearest one."""
        out = []
        for task in list(failed):
            near = [v for (g, v) in self.done if g == task.gait]
            if near:
                speed = min(near, key=lambda v: (abs(v - task.speed), v))
                warm = self.done[(task.gait, speed)].to_dict()
                out.append(dataclasses.replace(task, warm=warm, starts=1))  # its starts failed
                failed.remove(task)
        return out

    def run(self, jobs: int, scheduler: str | None, figures: bool) -> SweepResult:
        todo = self.reuse()
        executor = Executor(jobs, scheduler)
        interrupts = Interrupts()
        interrupted, signum = False, signal.SIGINT
        try:
            self.solve(todo, executor, interrupts)
            point, reason = transition(self.points)
            self.summary()
            write_table(self.out, self.done, self.template.c_P)
            if figures:
                from planar_biped.viz.plots import sweep_figures

                sweep_figures(self.out, self.points, self.done, point, self.model)
            interrupts.check()
        except KeyboardInterrupt as stop:
            interrupted, signum = True, getattr(stop, "signum", signal.SIGINT)
            point, reason = transition(self.points)
            self.summary()
        finally:
            executor.close(stop=interrupted)
            interrupts.restore()
        result = SweepResult(self.out, self.points, point, reason, self.computed, self.reused,
                             interrupted)  # fmt: skip
        if interrupted:
            raise SweepInterrupted(result, signum)
        return result


def _line(finished: int, total: int, task: CollocationTask, result: dict, point: Point,
          started: float) -> str:  # fmt: skip
    """``[k/n] gait speed m/s: cot, the mesh change N -> 2N (state, time; elapsed)``."""
    state = "converged" if result["converged"] else "FAILED"
    cot = point.metrics.get("cot")
    text = f"cot {cot:.4f}" if cot is not None else "no point"
    change = ((result.get("gait") or {}).get("parameters") or {}).get("mesh_change")
    mesh = f", mesh N -> 2N {100 * change:.3f} %" if change is not None else ""
    line = (f"[{finished}/{total}] {task.gait} {task.speed:.3f} m/s by collocation: {text}{mesh} "
            f"({state}, {result['wall_time']:.0f} s; elapsed "
            f"{time.perf_counter() - started:.0f} s)")  # fmt: skip
    return line + (f": {result['reason']}" if not result["converged"] else "")


__all__ = ["CollocationTask", "run_collocation_sweep", "run_collocation_task"]
