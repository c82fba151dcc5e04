"""The walk-to-run transition study: optimal gaits over a speed range, and where they cross.

Each gait is continued in speed along chains that reach every speed from both sides
(:mod:`planar_biped.study.continuation`: outward from a seed near the middle of the range, and
inward from each end; every solve warm-started from its chain's previous one), the cheaper of
a speed's solves kept, the optimizations run by an
:class:`~planar_biped.study.executor.Executor`. Every finished point is written at once
(atomically) to ``DIR/gaits/`` and the summary ``DIR/sweep.json`` / ``DIR/sweep.csv``
rewritten, so an interrupted sweep keeps all finished work and a sweep started again over the
same DIR reuses every converged gait of the same robot, gait, speed and c_P without
recomputing it (:mod:`planar_biped.study.reuse`: only a file whose metrics and parameters
agree with its own samples; an edited or corrupted file is recomputed, with a one-line note).
Output: :mod:`planar_biped.study.results`, the figures (PNG), the transition maneuvers
(:mod:`planar_biped.study.maneuvers`).

The folder (:mod:`planar_biped.study.folder`) belongs to one robot, c_P, mu and set of NLP
settings, and to one sweep at a time (``sweep.lock``, removed when the sweep ends). Speeds
that the file names' three decimals would merge get names with as many digits as tell them
apart.
"""

from __future__ import annotations

import math
import os
import signal
import sys
import time
from collections.abc import Callable
from pathlib import Path

from planar_biped.defaults import (
    DEFAULT_C_P,
    DEFAULT_MU,
    DEFAULT_ROBOT,
    DEFAULT_SETTINGS,
    SWEEP_STARTS,
    ProblemSettings,
)
from planar_biped.errors import BadInput
from planar_biped.gait import GAITS, Gait, save_gait
from planar_biped.gaits.optimize import check_inputs
from planar_biped.model.robot import Robot, RobotSpec
from planar_biped.study.continuation import Continuations
from planar_biped.study.executor import Executor, Interrupts, Task
from planar_biped.study.folder import (
    LOCK_FILE,
    check_folder,
    check_method,
    file_names,
    locked,
    unconverged_name,
)
from planar_biped.study.orbit_check import OrbitCheck
from planar_biped.study.results import (
    Point,
    SweepInterrupted,
    SweepResult,
    transition,
    write_summary,
    write_table,
)
from planar_biped.study.reuse import peak_torque, reusable, verify_gait

__all__ = [
    "DEFAULT_SPEEDS",
    "LOCK_FILE",
    "file_names",
    "parse_gaits",
    "parse_speeds",
    "peak_torque",
    "run_sweep",
    "verify_gait",
]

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


def run_sweep(
    directory: str | os.PathLike,
    *,
    speeds: list[float],
    gaits: list[str],
    robot: str | RobotSpec = DEFAULT_ROBOT,
    c_P: float = DEFAULT_C_P,
    mu: float = DEFAULT_MU,
    jobs: int = 1,
    scheduler: str | None = None,
    figures: bool = True,
    cold_starts: bool = False,
    starts: int = SWEEP_STARTS,
    settings: ProblemSettings = DEFAULT_SETTINGS,
    maneuvers: bool = True,
    progress: Callable[[str], None] | None = None,
) -> SweepResult:
    """Run (or resume) the sweep into ``directory``; see the module docstring.

    ``speeds`` [m/s]; ``c_P`` [W/(N m)^2]; ``mu`` the friction coefficient. ``cold_starts``:
    every point is also solved from the default initial guess and the cheapest converged gait
    kept. ``starts``: initial guesses per point besides the chains through it
    (:func:`~planar_biped.study.continuation.continuation_chains`): ``starts - 1`` seeded
    random ones; the cheapest converged gait is kept. ``settings``: the NLP's
    discretization and design bounds (a fidelity-study variant). ``maneuvers``:
    also optimize the walk -> run and run -> walk transition steps at the speed nearest the
    crossing (:mod:`planar_biped.study.maneuvers`).
    """
    if jobs < 1:
        raise BadInput(f"--jobs must be at least 1, got {jobs}")
    for v in speeds:
        check_inputs(v, c_P, mu)
    if not isinstance(starts, int) or starts < 1:
        raise BadInput(f"starts must be a positive integer, got {starts!r}")
    spec = RobotSpec.of(robot)
    model = spec.load()
    out = Path(directory)
    try:
        (out / "gaits").mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise BadInput(f"cannot create the output folder {out}: {exc}") from None
    with locked(out):
        check_method(out, "bezier")
        check_folder(out, model, c_P, mu, settings)
        template = Task(gaits[0], speeds[0], spec, c_P, mu, None, cold_starts, starts, settings)
        sweep = SweepRun(out, model, template, speeds, gaits, progress)
        return sweep.run(jobs, scheduler, figures=figures, maneuvers=maneuvers)


class SweepRun:
    """The sweep itself, in a locked folder of this robot, c_P and mu (see run_sweep).

    ``template`` is the task of every point but its gait and speed; ``points`` the state of
    each (gait, speed), ``done`` its converged gait (reused or solved)."""

    def __init__(
        self,
        out: Path,
        model: Robot,
        template: Task,
        speeds: list[float],
        gaits: list[str],
        progress: Callable[[str], None] | None,
    ) -> None:
        self.out, self.model, self.template = out, model, template
        self.speeds, self.gaits = speeds, gaits
        self.say = progress or (lambda line: print(line, file=sys.stderr, flush=True))
        self.names = {g: file_names(g, speeds) for g in gaits}
        self.points = {g: [Point(g, v) for v in speeds] for g in gaits}
        self.by_key = {(g, p.speed): p for g in gaits for p in self.points[g]}
        self.done: dict[tuple[str, float], Gait] = {}
        self.reused = self.computed = 0

    def reuse(self) -> None:
        """Take every finished gait of the folder that may be reused (study.reuse); say why
        a file at a point's name is recomputed."""
        orbits = OrbitCheck(self.model)
        for (g, v), point in self.by_key.items():
            name = self.names[g][v]
            task = Task(g, v, self.template.robot, self.template.c_P, self.template.mu,
                        settings=self.template.settings)  # fmt: skip
            gait, why = reusable(self.out / "gaits" / name, task, self.model, orbits)
            if why:
                self.say(f"recomputing gaits/{name}: {why}")
            if gait is not None:
                self.done[(g, v)] = gait
                point.converged = True
                point.use(gait, f"gaits/{name}")
                point.reason, point.reused = "", True
                self.reused += 1
        if self.reused:
            self.say(f"reusing {self.reused}/{len(self.by_key)} finished gaits in "
                     f"{self.out / 'gaits'}")  # fmt: skip

    def summary(self) -> None:
        """Rewrite sweep.json and sweep.csv with the points as they are."""
        t = self.template
        write_summary(self.out, self.points, t.robot, self.model, t.c_P, t.mu, self.speeds,
                      t.settings)  # fmt: skip

    def record(self, task: Task, result: dict) -> None:
        """Write a solved point's gait file (converged or not) and the summary."""
        point = self.by_key[(task.gait, task.speed)]
        if result["gait"] is not None:
            gait = Gait.from_dict(result["gait"])
            name = self.names[task.gait][task.speed]
            if not (gait.converged and result["converged"]):
                name = unconverged_name(name)
            save_gait(gait, self.out / "gaits" / name)
            point.use(gait, f"gaits/{name}")
            if result["converged"]:
                self.done[(task.gait, task.speed)] = gait
        # marked converged only once its file is on disk: a signal in save_gait leaves the
        # point unconverged, never "converged" without metrics or file
        point.converged, point.reason = result["converged"], result["reason"]
        self.summary()

    def solve(self, executor: Executor, interrupts: Interrupts) -> None:
        """Solve every point not reused, recording each as it is finished."""
        continuations = Continuations(executor, self.template, self.gaits, self.speeds,
                                      self.done)  # fmt: skip
        started, total = time.perf_counter(), len(self.by_key)
        for task, result in continuations.solved(interrupts.check):
            self.record(task, result)
            self.computed += 1
            point = self.by_key[(task.gait, task.speed)]
            finished = self.reused + self.computed
            self.say(_progress_line(finished, total, task, result, point, started))

    def finish(
        self,
        executor: Executor,
        interrupts: Interrupts,
        transition_point: dict | None,
        *,
        figures: bool,
        maneuvers: bool,
    ) -> None:
        """Table 1, the figures and the maneuvers of a sweep that was not interrupted."""
        write_table(self.out, self.done, self.template.c_P)

        def draw() -> None:
            if figures:
                from planar_biped.viz.plots import sweep_figures

                sweep_figures(self.out, self.points, self.done, transition_point, self.model)

        if maneuvers:  # in the sweep's workers, both at once, the figures drawn meanwhile
            from planar_biped.study.maneuvers import write_maneuvers

            files = {(g, p.speed): p.gait_file for g, pts in self.points.items() for p in pts
                     if p.converged and p.gait_file}  # fmt: skip
            write_maneuvers(self.out, self.done, transition_point, self.say, executor, draw, files)
        else:
            draw()
        interrupts.check()

    def run(
        self, jobs: int, scheduler: str | None, *, figures: bool, maneuvers: bool
    ) -> SweepResult:
        """Reuse, solve (on ``jobs`` workers or a Dask ``scheduler``) and finish;
        SweepInterrupted (with the result so far) on Ctrl-C or SIGTERM, which stops the
        solves after the task it landed in."""
        self.reuse()
        executor = Executor(jobs, scheduler)
        interrupted, signum = False, signal.SIGINT
        interrupts = Interrupts()
        try:
            self.solve(executor, interrupts)
        except KeyboardInterrupt as stop:
            interrupted = True
            signum = getattr(stop, "signum", signal.SIGINT)
        except BaseException:
            executor.close(stop=True)
            interrupts.restore()
            raise
        transition_point, reason = None, "the sweep was interrupted"
        try:  # SIGTERM stays an interrupt while the table, figures and maneuvers are written
            transition_point, reason = transition(self.points)
            self.summary()
            if not interrupted:
                self.finish(executor, interrupts, transition_point, figures=figures,
                            maneuvers=maneuvers)  # fmt: skip
        except KeyboardInterrupt as stop:
            interrupted = True
            signum = getattr(stop, "signum", signal.SIGINT)
        finally:
            executor.close(stop=interrupted)
            interrupts.restore()
        result = SweepResult(self.out, self.points, transition_point, reason, self.computed,
                             self.reused, interrupted)  # fmt: skip
        if interrupted:
            raise SweepInterrupted(result, signum)
        return result


def _progress_line(finished: int, total: int, task: Task, result: dict, point: Point,
                   started: float) -> str:  # fmt: skip
    """``[k/n] gait speed m/s: cot (state, time; elapsed)`` and the reason of a failure."""
    state = "converged" if result["converged"] else "FAILED"
    cot = point.metrics.get("cot")
    cot_text = f"cot {cot:.4f}" if cot is not None else "no point"
    line = (
        f"[{finished}/{total}] {task.gait} {task.speed:.3f} m/s: {cot_text} ({state}, "
        f"{result['wall_time']:.1f} s; elapsed {time.perf_counter() - started:.0f} s)"
    )
    return line + (f": {result['reason']}" if not result["converged"] else "")
