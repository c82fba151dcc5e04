"""Performance of the gait optimizer: every figure of issue 14 beside its target and the previous
implementation, timed in the same run.

One line per figure: ``name: new | previous | target`` where *new* is the default NLP (the
kernel form: per-node kernels compiled and cached, ``form="kernel"``) and *previous* the
condensed NLP differentiated whole and evaluated by CasADi's SX virtual machine
(``form="condensed"``, ``PLANAR_BIPED_NLP=condensed`` for a whole process). The figures:

- ``process_second_run``: ``planar-biped optimize walking --speed 2 --out FILE`` as a fresh
  process with the kernel cache filled (median of 3; 1 with --quick), Python's bytecode cache
  on (``PYTHONDONTWRITEBYTECODE`` removed from the environment, as a user's Python has it);
- ``process_first_run``: the same with an empty cache (the kernels are built into it);
- ``walking_solve_cold`` / ``_warm``, ``running_solve_cold`` / ``_warm``: IPOPT at 2 m/s from
  the default guess, and from the 2.1 m/s solution with its multipliers (the NLP and its IPOPT
  instance built beforehand; median of 3, 1 with --quick);
- ``sweep_2_jobs``: the default sweep (11 speeds x 2 gaits, each speed continued from both
  sides, the two maneuvers and the figures) with 2 jobs, a fresh process (median of 3, the
  three printed as ``sweep_2_jobs_runs``; skipped with --quick);
- ``transition_*``: ``planar-biped transition`` at 2 m/s between the default walking and
  running gaits, each direction in 1 and 2 steps, a fresh process each, and its cot (skipped
  with --quick);
- ``peak_memory``: the peak resident memory of one optimize process;
- the baseline: the condensed walking NLP solved by SciPy's SLSQP with finite differences (as
  the paper's fmincon SQP would), time-limited.

Timings on a shared machine are noisy: old and new are measured interleaved, and only this
script (never a test) judges performance.

    python benchmarks/run.py [--quick]
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import casadi as ca
import numpy as np

from planar_biped.defaults import DEFAULT_C_P
from planar_biped.gaits.optimize import problem_for

TARGETS = {  # issue 14, on a 2-core machine: [s], or [MiB] for memory
    "process_second_run": 1.0,
    "process_first_run": 6.0,
    "walking_solve_cold": 0.3,
    "walking_solve_warm": 0.1,
    "running_solve_cold": 0.8,
    "running_solve_warm": 0.3,
    "sweep_2_jobs": 10.0,
    "peak_memory": 512.0,
}
# runs one CLI command as the ``planar-biped`` script does (cli.run) and prints its peak
# resident memory [KiB] as the last line of stderr (an atexit handler: run() calls them)
PROCESS = (
    "import atexit, resource, sys\n"
    "atexit.register(lambda: print(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss,\n"
    "                              file=sys.stderr))\n"
    "from planar_biped.cli import run\n"
    "run()\n"
)


def report(name: str, new: float, previous: float | None, unit: str = "s") -> None:
    """``name: new | previous | target`` and whether the target is met."""
    target = TARGETS.get(name)
    old = "-" if previous is None else f"{previous:.3g} {unit}"
    goal = "" if target is None else f" | target <= {target:g} {unit}"
    verdict = "" if target is None else ("  met" if new <= target else "  MISSED")
    print(f"{name}: {new:.3g} {unit} | previous {old}{goal}{verdict}", flush=True)


def process(args: list[str], env: dict) -> tuple[float, float]:
    """(wall time [s], peak memory [MiB]) of one fresh CLI process."""
    start = time.perf_counter()
    out = subprocess.run([sys.executable, "-c", PROCESS, *args], env=env, capture_output=True,
                         text=True, check=True)  # fmt: skip
    return time.perf_counter() - start, int(out.stderr.strip().splitlines()[-1]) / 1024


def process_figures(results: dict, repeats: int) -> None:
    folder = tempfile.mkdtemp(prefix="planar_biped_bench_")
    args = ["optimize", "walking", "--speed", "2", "--out", os.path.join(folder, "w.json")]
    cache = os.path.join(folder, "cache")
    # Python's own bytecode cache, as on a user's machine (pip writes it at install, Python at
    # the first import): a workplace that sets PYTHONDONTWRITEBYTECODE recompiles every module
    # of the package in every process (0.05 s)
    env = {k: v for k, v in os.environ.items() if k != "PYTHONDONTWRITEBYTECODE"}
    new = dict(env, PLANAR_BIPED_CACHE_DIR=cache, PLANAR_BIPED_NLP="kernel")
    old = dict(env, PLANAR_BIPED_NLP="condensed", PLANAR_BIPED_COMPILE="0")  # nothing compiled
    try:
        first, memory = process(args, new)  # an empty cache: the kernels are built
        walls = {"new": [], "old": []}
        peaks = {"new": [memory], "old": []}
        for _ in range(repeats):  # interleaved
            for kind, env in (("new", new), ("old", old)):
                wall, peak = process(args, env)
                walls[kind].append(wall)
                peaks[kind].append(peak)
    finally:
        shutil.rmtree(folder, ignore_errors=True)
    previous = statistics.median(walls["old"])
    results["process_second_run"] = statistics.median(walls["new"])
    results["process_first_run"] = first
    results["peak_memory"] = max(peaks["new"])
    report("process_second_run", results["process_second_run"], previous)
    report("process_first_run", first, previous)
    report("peak_memory", results["peak_memory"], max(peaks["old"]), "MiB")


def solve_figures(results: dict, gaits: tuple[str, ...], previous: bool, repeats: int) -> None:
    """Cold and warm IPOPT times at 2 m/s (median of ``repeats``), new and (when asked)
    previous, interleaved."""
    for gait in gaits:
        forms = ("kernel", "condensed") if previous else ("kernel",)
        setups = {}
        for form in forms:
            problem = problem_for("human_five_link", gait, form=form)
            neighbour, _ = problem.solve(2.1, c_P=DEFAULT_C_P)  # builds the cold IPOPT too
            if not neighbour.converged:  # then no neighbour to warm-start from: say so
                print(f"{gait}_warm_start: 2.1 m/s {neighbour.status}: no warm figure")
            warm = {"guess": neighbour.x, "multipliers": neighbour.warm_start()}
            problem.solve(2.0, c_P=DEFAULT_C_P, **warm)  # builds the warm IPOPT
            setups[form] = (problem, warm)
        walls: dict = {form: ([], []) for form in forms}
        solutions: dict = {}  # form -> (cold, warm) solution of the last repeat
        for _ in range(repeats):
            for form, (problem, warm) in setups.items():
                cold_run, t_cold = _timed(lambda p=problem: p.solve(2.0, c_P=DEFAULT_C_P))
                warm_run, t_warm = _timed(
                    lambda p=problem, w=warm: p.solve(2.0, c_P=DEFAULT_C_P, **w)
                )
                walls[form][0].append(t_cold)
                walls[form][1].append(t_warm)
                solutions[form] = (cold_run[0], warm_run[0])
        times = {
            form: (statistics.median(cold), statistics.median(warm), *solutions[form])
            for form, (cold, warm) in walls.items()
        }
        new = times["kernel"]
        old = times.get("condensed")
        results[f"{gait}_solve_cold"], results[f"{gait}_solve_warm"] = new[0], new[1]
        report(f"{gait}_solve_cold", new[0], old and old[0])
        report(f"{gait}_solve_warm", new[1], old and old[1])
        for label, k in (("cold", 2), ("warm", 3)):
            print(f"{gait}_{label}_iterations: {new[k].iterations} | previous "
                  f"{old[k].iterations if old else '-'}")  # fmt: skip
        per_iteration = new[0] / max(new[2].iterations, 1)
        old_per_iteration = old[0] / max(old[2].iterations, 1) if old else None
        report(f"{gait}_time_per_iteration", 1e3 * per_iteration,
               old_per_iteration and 1e3 * old_per_iteration, "ms")  # fmt: skip
        cots = f"{new[2].objective:.10f}" + (f" | previous {old[2].objective:.10f}" if old else "")
        print(f"{gait}_nlp_cot: {cots}")
        if old:
            relative = abs(new[2].objective - old[2].objective) / abs(old[2].objective)
            print(f"{gait}_cot_relative_difference: {relative:.2g} | target <= 1e-06")


def _timed(fn):
    start = time.perf_counter()
    out = fn()
    return out, time.perf_counter() - start


def baseline(budget: float) -> None:
    """SLSQP with finite differences on the condensed walking NLP (objective, constraints)."""
    from scipy.optimize import minimize

    problem = problem_for("human_five_link", "walking", form="condensed")
    nlp = problem.nlp
    f = ca.Function("f", [nlp.x, nlp.p], [nlp.objective])
    g = ca.Function("g", [nlp.x, nlp.p], [nlp.g])
    params = np.array([2.0, DEFAULT_C_P, 0.8])
    x_lo, x_hi, lo, hi = nlp.bounds
    eq = np.isclose(lo, hi)

    def g_all(x):
        return np.asarray(g(x, params)).ravel()

    constraints = [
        {"type": "eq", "fun": lambda x: (g_all(x) - lo)[eq]},
        {"type": "ineq", "fun": lambda x: np.concatenate(
            [(g_all(x) - lo)[~eq & np.isfinite(lo)], (hi - g_all(x))[~eq & np.isfinite(hi)]])},
    ]  # fmt: skip
    bounds = list(zip(np.where(np.isfinite(x_lo), x_lo, None),
                      np.where(np.isfinite(x_hi), x_hi, None), strict=True))  # fmt: skip
    start = time.perf_counter()
    iterations = [0]

    def callback(_x):
        iterations[0] += 1
        if time.perf_counter() - start > budget:
            raise StopIteration

    x0 = np.clip(problem.guess(2.0), x_lo, x_hi)
    try:
        out = minimize(lambda x: float(f(x, params)), x0, method="SLSQP", bounds=bounds,
                       constraints=constraints, callback=callback,
                       options={"maxiter": 500, "ftol": 1e-8})  # fmt: skip
        converged = bool(out.success)
    except StopIteration:
        converged = False
    wall = time.perf_counter() - start
    state = "converged" if converged else f"stopped unconverged at the {budget:g} s budget"
    print(f"baseline_fd_slsqp_walking: {wall:.3g} s, {iterations[0]} iterations, {state}")


SWEEP_RUNS = ("new", "old", "new", "new")  # the new form's time: the median of its 3 runs


def sweep_figures(results: dict) -> None:
    """The default sweep with 2 jobs as a user runs it (fresh processes), new (the median of
    3 runs, interleaved with the previous form's one: a sweep is the noisiest figure, 9-13 s
    on this machine within an hour) and previous, and how far the two sweeps' metrics are
    apart (the same optimum: <= 1e-6; where they are not, the cot of the new form's gait
    over the previous form's)."""
    name = "sweep_2_jobs"
    times: dict[str, list[float]] = {"new": [], "old": []}
    points, folders = {}, {}
    try:
        for run, kind in enumerate(SWEEP_RUNS):
            folders[run] = tempfile.mkdtemp(prefix="planar_biped_bench_")
            form = "kernel" if kind == "new" else "condensed"
            env = dict(os.environ, PLANAR_BIPED_NLP=form)
            command = [sys.executable, "-m", "planar_biped.cli", "sweep", "--out",
                       folders[run], "--jobs", "2"]  # fmt: skip
            done, wall = _timed(
                lambda c=command, e=env: subprocess.run(c, capture_output=True, text=True, env=e)
            )
            times[kind].append(wall)
            found = _sweep_points(folders[run])
            if kind in points and found != points[kind]:
                print(f"{name} ({kind}): run {run + 1} found other gaits than the first run")
            points.setdefault(kind, found)
            if done.returncode != 0:  # a sweep with a failed point: its time is still reported
                last = (done.stderr.strip().splitlines() or ["?"])[-1]
                print(f"{name} ({kind}): exit status {done.returncode}: {last}")
        results[name] = statistics.median(times["new"])
        report(name, results[name], times["old"][0])
        print(f"{name}_runs: " + ", ".join(f"{t:.3g}" for t in times["new"]) + " s")
        common = sorted(set(points["new"]) & set(points["old"]))
        differences = {key: _difference(points["new"][key], points["old"][key]) for key in common}
        worst = sorted(differences.items(), key=lambda kv: -kv[1])[:3]
        within = sum(d <= 1e-6 for d in differences.values())
        largest = ", ".join(f"{g} {v:g} m/s {d:.2g}" for (g, v), d in worst)
        print(f"{name}_metrics_vs_previous: {within}/{len(common)} points within 1e-6 (cot, "
              f"step, u_max); largest: {largest}")  # fmt: skip
        ratio = {key: points["new"][key]["cot"] / points["old"][key]["cot"] - 1 for key in common}
        apart = [f"{g} {v:g} m/s {ratio[(g, v)]:+.2g}" for (g, v), d in differences.items()
                 if d > 1e-6]  # fmt: skip
        if apart:  # local optima: which one a continuation settles in depends on rounding
            print(f"{name}_cot_new_over_previous_where_apart: " + ", ".join(apart))
    finally:
        for folder in folders.values():
            shutil.rmtree(folder, ignore_errors=True)


def transition_figures() -> None:
    """``planar-biped transition`` at 2 m/s (walk -> run and run -> walk, in 1 and 2 steps) as
    fresh processes, new and previous, between the default walking and running gaits."""
    from planar_biped.gait import save_gait
    from planar_biped.gaits.optimize import optimize_gait

    folder = tempfile.mkdtemp(prefix="planar_biped_bench_")
    try:
        files = {}
        for gait in ("walking", "running"):
            files[gait] = os.path.join(folder, f"{gait}.json")
            save_gait(optimize_gait(gait, 2.0), files[gait])
        for name, pair in (("walk_to_run", ("walking", "running")),
                           ("run_to_walk", ("running", "walking"))):  # fmt: skip
            for steps in (1, 2):
                figures = {}
                for kind, form in (("new", "kernel"), ("old", "condensed")):
                    out = os.path.join(folder, f"{name}_{steps}_{kind}.json")
                    command = [sys.executable, "-m", "planar_biped.cli", "transition",
                               files[pair[0]], files[pair[1]], "--out", out, "--steps",
                               str(steps)]  # fmt: skip
                    env = dict(os.environ, PLANAR_BIPED_NLP=form)
                    done, wall = _timed(
                        lambda c=command, e=env: subprocess.run(c, capture_output=True, env=e)
                    )
                    cot = json.loads(Path(out).read_text())["metrics"]["cot"] if (
                        done.returncode == 0) else float("nan")  # fmt: skip
                    figures[kind] = (wall, cot)
                (new, cot), (old, old_cot) = figures["new"], figures["old"]
                report(f"transition_{name}_{steps}_step", new, old)
                print(f"transition_{name}_{steps}_step_cot: {cot:.9f} | previous {old_cot:.9f}")
    finally:
        shutil.rmtree(folder, ignore_errors=True)


def _difference(new: dict, old: dict) -> float:
    """The largest relative difference of cot, step length and peak torque."""
    keys = ("cot", "step_length", "u_max")
    return max(abs(new[k] - old[k]) / max(abs(old[k]), 1e-12) for k in keys)


def _sweep_points(folder: str) -> dict:
    """(gait, speed) -> metrics of the converged points of a sweep folder."""
    from planar_biped.study.results import load_sweep

    doc = load_sweep(folder)
    return {
        (gait, point["speed"]): point["metrics"]
        for gait, rows in doc["gaits"].items()
        for point in rows
        if point["converged"]
    }


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true",
                        help="one process run each, previous solves of walking only, no sweep "
                        "(< 40 s)")  # fmt: skip
    args = parser.parse_args(argv)
    results: dict = {}
    start = time.perf_counter()
    process_figures(results, repeats=1 if args.quick else 3)
    repeats = 1 if args.quick else 3
    solve_figures(results, ("walking",), previous=True, repeats=repeats)
    solve_figures(results, ("running",), previous=not args.quick, repeats=repeats)
    baseline(budget=3.0 if args.quick else 60.0)
    if not args.quick:
        sweep_figures(results)
        transition_figures()
    print(f"benchmark_wall: {time.perf_counter() - start:.3g} s")
    met = [k for k in TARGETS if k in results and results[k] <= TARGETS[k]]
    missed = [k for k in TARGETS if k in results and k not in met]
    print(f"summary: {len(met)}/{len(met) + len(missed)} targets met"
          + (f"; missed: {', '.join(missed)}" if missed else ""))  # fmt: skip
    return 0


if __name__ == "__main__":
    sys.exit(main())
