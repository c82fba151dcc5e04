"""The walk-to-run transition study: optimal gaits over a speed range, and where they cross.

Each gait is continued in speed along chains that reach every speed from both sides (outward
from a seed near the middle of the range, and inward from each end; every solve warm-started
from its chain's previous one), the cheaper of a speed's solves kept, the optimizations run by
an :class:`~planar_biped.study.executor.Executor`. Every finished point is written at once
(atomically) to ``DIR/gaits/`` and the summary ``DIR/sweep.json`` / ``DIR/sweep.csv``
rewritten, so an interrupted sweep keeps all finished work and a sweep started again over the
same DIR reuses every converged gait of the same robot, gait, speed and c_P without
recomputing it. Output: :mod:`planar_biped.study.results`, the figures (PNG).

A folder belongs to one robot, c_P, mu and set of NLP settings (degree, nodes, clearance,
shortest flight; ``sweep.json`` records them): a sweep over a folder holding another's gaits is
refused (BadInput naming the folder; give each setting its own folder), and so is a second
sweep into a folder another sweep is writing (a ``sweep.lock`` held with ``fcntl``). A gait
file is reused only after its metrics are recomputed from its own samples and agree
(:func:`verify_gait`): an edited or corrupted file is recomputed. Speeds that the file names'
three decimals would merge get names with as many digits as tell them apart.
"""

from __future__ import annotations

import contextlib
import dataclasses
import fcntl
import json
import math
import os
import signal
import sys
import time
from collections.abc import Callable, Iterator, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from planar_biped.defaults import (
    DEFAULT_C_P,
    DEFAULT_MU,
    DEFAULT_ROBOT,
    DEFAULT_SETTINGS,
    SWEEP_STARTS,
    ProblemSettings,
)
from planar_biped.errors import BadInput, GaitFileError
from planar_biped.gait import GAITS, Gait, load_gait, save_gait
from planar_biped.gaits.optimize import check_inputs
from planar_biped.metrics import energy_metrics
from planar_biped.model.robot import Robot, RobotSpec
from planar_biped.study.executor import (
    Executor,
    Interrupts,
    Task,
    merge_starts,
    run_task,
)
from planar_biped.study.results import (
    Point,
    SweepInterrupted,
    SweepResult,
    gait_file_name,
    transition,
    write_summary,
    write_table,
)

DEFAULT_SPEEDS = "1.5:2.5:0.1"
MAX_SPEEDS = 1000  # a range giving more speeds is a typo (e.g. step 1e-12), not a study
LOCK_FILE = "sweep.lock"
RECHECK_TOLERANCE = 5e-3  # relative: a file's metrics against its own samples (301 vs 4001)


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


def _settings_of(gait: Gait) -> ProblemSettings:
    """The NLP settings a gait file records (older files: the defaults of their day)."""
    p = gait.parameters
    return ProblemSettings(
        int(p.get("degree", DEFAULT_SETTINGS.degree)),
        int(p.get("nodes", DEFAULT_SETTINGS.nodes)),
        float(p.get("clearance", -1.0)),  # files before the zero-slope clearance: recompute
        float(p.get("min_flight", DEFAULT_SETTINGS.min_flight)),
    )


def _nlp_fields(gait: str | None) -> list[str]:
    """The :class:`ProblemSettings` fields that make a gait's NLP: walking has no flight, so
    its files record no shortest flight and every ``min_flight`` gives the same walking gait."""
    names = [f.name for f in dataclasses.fields(ProblemSettings)]
    return [k for k in names if not (gait == "walking" and k == "min_flight")]


def peak_torque(t: np.ndarray, u: np.ndarray, phase: Sequence[str]) -> float:
    """The largest |u| [N m] of sampled torques, a phase's start included.

    A file samples a phase that follows another from its second instant on (running's flight
    after lift-off: the lift-off instant is the stance's last sample). The torque jumps
    there, and the flight's torque at that instant is often the step's peak (the legs
    accelerate hardest), so it is extrapolated linearly from the phase's first two samples
    (running at 1.5 m/s: 534.76 N m, as the optimizer's dense samples; the file's alone: 524.56).
    """
    peak = float(abs(u).max())
    for i in range(1, len(t) - 1):
        if phase[i] != phase[i - 1]:
            back = (t[i] - t[i - 1]) / (t[i + 1] - t[i])
            peak = max(peak, float(abs(u[i] + back * (u[i] - u[i + 1])).max()))
    return peak


def verify_gait(gait: Gait, robot: Robot) -> str:
    """Why a gait file's metrics disagree with its own samples ("" when they agree).

    Recomputed from the trajectory: the step duration [s] and length [m] (the swing foot at
    the end from the stance foot at the start), the cost of transport and w_stat (eq. 6, 7)
    by :func:`~planar_biped.metrics.energy_metrics`, and the largest torque [N m]. The file's
    301 samples against the optimizer's 4001 agree to about 1e-4; an edited number does not.
    """
    traj = gait.trajectory
    t, q, v, u = traj.t, traj.q, traj.v, traj.u
    m = gait.metrics
    try:
        length = float(robot.foot_position(q[-1], 1)[0] - robot.foot_position(q[0], 0)[0])
        weight = robot.mass * robot.gravity_acceleration
        energy = energy_metrics(t, u, v[:, 3:], c_P=gait.c_P, weight_times_length=weight * length)
        found = {
            "step_duration": float(t[-1] - t[0]),
            "step_length": length,
            "cot": energy["cot"],
            "w_stat": energy["w_stat"],
            "u_max": peak_torque(t, u, traj.phase),
        }
    except (ValueError, IndexError, FloatingPointError) as exc:
        return f"its samples cannot be evaluated ({exc})"
    for key, value in found.items():
        stated = float(m[key])
        scale = max(abs(value), abs(m["cot"]) if key == "w_stat" else 0.0, 1e-12)
        if not abs(stated - value) <= RECHECK_TOLERANCE * scale:
            return f"its {key} {stated:.6g} does not match its samples ({value:.6g})"
    return ""


def _reusable(path: Path, task: Task, robot: Robot) -> tuple[Gait | None, str]:
    """The finished gait of a task in the folder, if it is one of this robot and options and
    its metrics agree with its samples; else None and why a file there is not reused."""
    if not path.is_file():
        return None, ""
    try:
        gait = load_gait(path)
    except GaitFileError as exc:
        return None, f"unreadable ({exc})"
    same = (
        gait.converged
        and gait.gait == task.gait
        and gait.robot["urdf_sha256"] == robot.urdf_sha256
        and math.isclose(gait.speed, task.speed, rel_tol=1e-9)
        and math.isclose(gait.c_P, task.c_P, rel_tol=1e-12, abs_tol=0.0)
        and math.isclose(gait.mu, task.mu)
        and all(
            getattr(_settings_of(gait), k) == getattr(task.settings, k)
            for k in _nlp_fields(gait.gait)
        )
    )
    if not same:
        return None, ""
    mismatch = verify_gait(gait, robot)
    return (None, mismatch) if mismatch else (gait, "")


def file_names(gait: str, speeds: list[float]) -> dict[float, str]:
    """The gait file name of each speed: ``gait_file_name``'s three decimals unless two
    speeds would share a name, then as many decimals as tell every speed apart."""
    for digits in range(3, 18):
        names = {v: f"{gait}_{v:.{digits}f}.json" for v in speeds}
        if len(set(names.values())) == len(speeds):
            break
    if digits == 3:
        return {v: gait_file_name(gait, v) for v in speeds}
    return names


def _unconverged_name(name: str) -> str:
    return name.removesuffix(".json") + ".unconverged.json"


def _setting_of(path: Path) -> tuple[str, float, float, dict] | None:
    """(URDF sha256, c_P, mu, the NLP settings it records) of a sweep.json or gait file, None
    if it is unreadable. A gait file's settings are those of its gait's NLP (walking: no
    ``min_flight``); files older than a setting do not record it."""
    try:
        doc = json.loads(path.read_text(encoding="utf-8"))
        recorded = doc.get("settings") or doc.get("parameters") or {}
        settings = {k: float(recorded[k]) for k in _nlp_fields(doc.get("gait")) if k in recorded}
        return (str(doc["robot"]["urdf_sha256"]), float(doc["c_P"]), float(doc["mu"]), settings)
    except (OSError, ValueError, KeyError, TypeError, AttributeError):
        return None


def _check_folder(
    out: Path, robot: Robot, c_P: float, mu: float, settings: ProblemSettings
) -> None:
    """BadInput when the folder holds a sweep or gaits of another robot, c_P, mu or NLP
    settings."""
    ours = dataclasses.asdict(settings)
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


@contextlib.contextmanager
def _locked(out: Path) -> Iterator[None]:
    """Hold ``DIR/sweep.lock`` (fcntl) for the sweep; BadInput when another sweep holds it."""
    path = out / LOCK_FILE
    try:
        handle = open(path, "a+", encoding="utf-8")
    except OSError as exc:
        raise BadInput(f"cannot create the lock file {path}: {exc}") from None
    with handle:
        try:
            fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            handle.seek(0)
            holder = handle.read().strip() or "another process"
            raise BadInput(
                f"another sweep (pid {holder}) is writing into {out}: wait for it or choose "
                "another --out"
            ) from None
        handle.seek(0)
        handle.truncate()
        handle.write(f"{os.getpid()}\n")
        handle.flush()
        try:
            yield
        finally:
            fcntl.flock(handle, fcntl.LOCK_UN)


@dataclasses.dataclass
class _Chain:
    """A continuation in speed: each speed warm-started from the chain's previous solve.

    ``speeds`` are those left, in order; ``warm`` its last converged gait (file contents;
    None: the first speed is solved from the default guess, or, with ``after`` set, from
    the first solve of chain ``after``: the seed's)."""

    speeds: list[float]
    warm: dict | None = None
    after: int | None = None


def _continuation_chains(speeds: list[float]) -> list[_Chain]:
    """Two continuations through every speed, one from each side (the seed: three).

    Outward from the seed (the speed nearest the middle of the range, solved from the default
    guess) up to the fastest and down to the slowest; inward from each end of the range
    (solved there from the default guess) to the seed. A chain can settle in a local optimum
    that a chain coming from the other side does not (running at 2.3 m/s reached from below
    is 0.10 % dearer than from above, walking at 2.5 m/s 0.23 %), and the cheaper of the two
    is kept. The outward chain down (chain 1) starts from the seed's solve of chain 0."""
    middle = 0.5 * (speeds[0] + speeds[-1])
    seed = speeds.index(min(speeds, key=lambda v: (abs(v - middle), v)))
    below, above = speeds[:seed], speeds[seed + 1 :]
    chains = [_Chain(speeds[seed : seed + 1] + above)]
    if below:
        chains += [_Chain(below[::-1], after=0), _Chain([*below, speeds[seed]])]
    if above:
        chains.append(_Chain([*above[::-1], speeds[seed]]))
    return chains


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

    ``cold_starts``: every point is also solved from the default initial guess and the
    cheapest converged gait kept. ``starts``: initial guesses per point besides the chains
    through it (:func:`_continuation_chains`): ``starts - 1`` seeded random ones; the
    cheapest converged gait is kept. ``settings``:
    the NLP's discretization and design bounds (a fidelity-study variant). ``maneuvers``:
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
    with _locked(out):
        _check_folder(out, model, c_P, mu, settings)
        return _sweep(
            out, spec, model, speeds=speeds, gaits=gaits, c_P=c_P, mu=mu, jobs=jobs,
            scheduler=scheduler, figures=figures, cold_starts=cold_starts, starts=starts,
            settings=settings, maneuvers=maneuvers, progress=progress,
        )  # fmt: skip


def _sweep(
    out: Path,
    spec: RobotSpec,
    model: Robot,
    *,
    speeds: list[float],
    gaits: list[str],
    c_P: float,
    mu: float,
    jobs: int,
    scheduler: str | None,
    figures: bool,
    cold_starts: bool,
    starts: int,
    settings: ProblemSettings,
    maneuvers: bool,
    progress: Callable[[str], None] | None,
) -> SweepResult:
    """The sweep itself, in a locked folder of this robot, c_P and mu (see run_sweep)."""
    say = progress or (lambda line: print(line, file=sys.stderr, flush=True))
    names = {g: file_names(g, speeds) for g in gaits}
    points = {g: [Point(g, v) for v in speeds] for g in gaits}
    by_key = {(g, v): p for g in gaits for p, v in zip(points[g], speeds, strict=True)}
    total = len(by_key)
    done_gaits: dict[tuple[str, float], Gait] = {}
    reused = computed = 0
    for (g, v), point in by_key.items():
        name = names[g][v]
        task = Task(g, v, spec, c_P, mu, settings=settings)
        gait, why = _reusable(out / "gaits" / name, task, model)
        if why:
            say(f"recomputing gaits/{name}: {why}")
        if gait is not None:
            done_gaits[(g, v)] = gait
            point.converged = True
            point.use(gait, f"gaits/{name}")
            point.reason, point.reused = "", True
            reused += 1
    if reused:
        say(f"reusing {reused}/{total} finished gaits in {out / 'gaits'}")

    def record(task: Task, result: dict) -> None:
        point = by_key[(task.gait, task.speed)]
        if result["gait"] is not None:
            gait = Gait.from_dict(result["gait"])
            name = names[task.gait][task.speed]
            if not (gait.converged and result["converged"]):
                name = _unconverged_name(name)
            save_gait(gait, out / "gaits" / name)
            point.use(gait, f"gaits/{name}")
            if result["converged"]:
                done_gaits[(task.gait, task.speed)] = gait
        # marked converged only once its file is on disk: a signal in save_gait leaves the
        # point unconverged, never "converged" without metrics or file
        point.converged, point.reason = result["converged"], result["reason"]
        write_summary(out, points, spec, model, c_P, mu, speeds, settings)

    executor = Executor(jobs, scheduler)
    chains = {g: _continuation_chains(speeds) for g in gaits}
    # every solve of a point (one per chain through it, and its random starts) is a task of
    # its own; the point is merged and written when the last one is in
    pending: dict[Any, tuple[str, float, int | None, int]] = {}  # future -> (gait, v, chain, slot)
    parts: dict[tuple[str, float], dict[int, dict]] = {}  # a point's results by slot
    # a point's slots: its chains' solves in chain order, then its random starts (the order
    # of the merge, whichever finishes first)
    through = {g: {v: [i for i, c in enumerate(chains[g]) if v in c.speeds] for v in speeds}
               for g in gaits}  # fmt: skip

    def task_of(g: str, v: float, warm: dict | None = None) -> Task:
        return Task(g, v, spec, c_P, mu, warm, cold_starts, starts, settings)

    def advance(g: str, i: int) -> None:
        """Chain i of gait g submits its next speed, passing over the finished points (their
        gait warms the next speed); a point's random starts go with its first solve."""
        chain = chains[g][i]
        while chain.speeds:
            v = chain.speeds.pop(0)
            slot = through[g][v].index(i)
            if (g, v) in done_gaits and (g, v) not in parts:  # reused: no solve
                chain.warm = done_gaits[(g, v)].to_dict()
                start_followers(g, i)
                continue
            task = task_of(g, v, chain.warm)
            # the default guess gives the same solve at every slot: with --cold-starts once
            part = dataclasses.replace(task.part(0), also_cold=cold_starts and slot == 0)
            pending[executor.submit(run_task, part)] = (g, v, i, slot)
            if (g, v) not in parts:
                parts[(g, v)] = {}
                for k in range(1, starts):
                    future = executor.submit(run_task, task.part(k))
                    pending[future] = (g, v, None, len(through[g][v]) + k - 1)
            return

    def start_followers(g: str, i: int) -> None:
        """The chains that start from chain i's first solve, once it is in."""
        for j, follower in enumerate(chains[g]):
            if follower.after == i:
                follower.after, follower.warm = None, chains[g][i].warm
                advance(g, j)

    interrupted, signum = False, signal.SIGINT
    interrupts = Interrupts()
    try:
        for g in gaits:
            for i, chain in enumerate(chains[g]):
                if chain.after is None:
                    advance(g, i)
        started, finished = time.perf_counter(), reused
        while pending:
            for future in executor.wait_any(list(pending)):
                g, v, i, slot = pending.pop(future)
                parts[(g, v)][slot] = future.result()
                if i is not None:
                    start = parts[(g, v)][slot].get("start") or {}
                    gait = start.get("gait")
                    if gait is not None and gait.get("converged"):
                        chains[g][i].warm = gait
                    start_followers(g, i)
                    advance(g, i)
                solves = len(through[g][v]) + starts - 1
                if len(parts[(g, v)]) == solves:
                    solved = parts.pop((g, v))
                    task = task_of(g, v)
                    result = merge_starts(task, [solved[k] for k in range(solves)])
                    record(task, result)
                    finished += 1
                    computed += 1
                    say(_progress_line(finished, total, task, result, by_key, started))
                interrupts.check()  # one that C code swallowed during the task
    except KeyboardInterrupt as stop:
        interrupted = True
        signum = getattr(stop, "signum", signal.SIGINT)
    except BaseException:
        executor.close(stop=True)
        raise
    transition_point, reason = None, "the sweep was interrupted"
    try:  # SIGTERM stays an interrupt while the table, figures and maneuvers are written
        transition_point, reason = transition(points)
        write_summary(out, points, spec, model, c_P, mu, speeds, settings)
        if not interrupted:
            write_table(out, done_gaits, c_P)

            def draw() -> None:
                if figures:
                    from planar_biped.viz.plots import sweep_figures

                    sweep_figures(out, points, done_gaits, transition_point, model)

            if maneuvers:  # in the sweep's workers, both at once, the figures drawn meanwhile
                from planar_biped.study.maneuvers import write_maneuvers

                write_maneuvers(out, done_gaits, transition_point, say, executor, draw)
            else:
                draw()
            interrupts.check()
    except KeyboardInterrupt as stop:
        interrupted = True
        signum = getattr(stop, "signum", signal.SIGINT)
    finally:
        executor.close(stop=interrupted)
        interrupts.restore()
    result = SweepResult(out, points, transition_point, reason, computed, reused, interrupted)
    if interrupted:
        raise SweepInterrupted(result, signum)
    return result


def _progress_line(finished: int, total: int, task: Task, result: dict, by_key, started) -> str:
    state = "converged" if result["converged"] else "FAILED"
    cot = by_key[(task.gait, task.speed)].metrics.get("cot")
    cot_text = f"cot {cot:.4f}" if cot is not None else "no point"
    line = (
        f"[{finished}/{total}] {task.gait} {task.speed:.3f} m/s: {cot_text} ({state}, "
        f"{result['wall_time']:.1f} s; elapsed {time.perf_counter() - started:.0f} s)"
    )
    return line + (f": {result['reason']}" if not result["converged"] else "")
