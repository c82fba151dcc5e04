"""Performance of the gait optimizer: the first run against the next (empty kernel cache against a
filled one), and the solves, each figure beside its target and, when asked, a previous revision,
all timed in the same run.

One line per figure: ``name: value | previous | target``. The figures:

- ``optimize_cold`` / ``_warm``: ``planar-biped optimize walking --speed 2 --out FILE`` as a
  fresh process with an empty kernel cache, and with the cache it filled (median of 3 pairs,
  run in turn; 1 with --quick); ``optimize_cold_over_warm``: the median of the pairs' ratios.
  The builds a cold run leaves to finish in the background are waited for before the warm run.
- ``new_robot_cold_over_warm`` (RABBIT, whose kernels are not the human's) and
  ``new_degree_cold_over_warm`` (stance degree 9): the same pairs, with the human model's
  default kernels already in the cache, as a user meets them after the first run;
- ``sweep_cold`` / ``_warm``, ``sweep_cold_over_warm``: the default sweep (11 speeds x 2 gaits,
  each speed continued from both sides, the two maneuvers and the figures) with 2 jobs, a fresh
  process with an empty cache against one with the cache filled (one pair; skipped with
  --quick);
- ``walking_solve_cold`` / ``_warm``, ``running_solve_cold`` / ``_warm``: IPOPT at 2 m/s from
  the default guess, and from the 2.1 m/s solution with its multipliers, compiled kernels (the
  NLP and its IPOPT instance built beforehand; the median of 4 rounds of 5 solves, 3 with
  --quick), with ``--previous REV`` also for that git revision's code, the two in turn (the
  hot path must not get slower);
- ``peak_memory``: the peak resident memory of one optimize process.

Timings on a shared machine are noisy: only ratios of figures measured side by side in one run
say something, and only this script (never a test) judges performance.

    python benchmarks/run.py [--quick] [--previous REV]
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

REPOSITORY = Path(__file__).resolve().parents[1]
TARGETS = {  # issue 35 (ratios) and issue 14 (on a 2-core machine: [s], [MiB])
    "optimize_cold_over_warm": 2.0,
    "new_robot_cold_over_warm": 2.0,
    "new_degree_cold_over_warm": 2.0,
    "sweep_cold_over_warm": 1.3,
    "optimize_warm": 1.0,
    "walking_solve_cold": 0.3,
    "walking_solve_warm": 0.1,
    "running_solve_cold": 0.8,
    "running_solve_warm": 0.3,
    "sweep_warm": 10.0,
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
# the solve figures of one gait, in a process of their own (so that a previous revision's
# code can run them too): JSON of the cold and warm times [s], iterations and objective
SOLVES = """
import json, statistics, sys, time
from planar_biped.defaults import DEFAULT_C_P
from planar_biped.gaits.optimize import problem_for
gait, repeats = sys.argv[1], int(sys.argv[2])
problem = problem_for("human_five_link", gait)
neighbour, _ = problem.solve(2.1, c_P=DEFAULT_C_P)
warm = {"guess": neighbour.x, "multipliers": neighbour.warm_start()}
problem.solve(2.0, c_P=DEFAULT_C_P, **warm)
times = {"cold": [], "warm": []}
for _ in range(repeats):
    for kind, options in (("cold", {}), ("warm", warm)):
        start = time.perf_counter()
        solution, _ = problem.solve(2.0, c_P=DEFAULT_C_P, **options)
        times[kind].append(time.perf_counter() - start)
        times[kind + "_iterations"] = solution.iterations
        times[kind + "_cot"] = solution.objective
print(json.dumps({k: statistics.median(v) if isinstance(v, list) else v
                  for k, v in times.items()}))
"""


def report(name: str, value: float, previous: float | None = None, unit: str = "s") -> None:
    """``name: value | previous | target`` and whether the target is met."""
    target = TARGETS.get(name)
    old = "" if previous is None else f" | previous {previous:.3g} {unit}"
    goal = "" if target is None else f" | target <= {target:g} {unit}"
    verdict = "" if target is None else ("  met" if value <= target else "  MISSED")
    print(f"{name}: {value:.3g} {unit}{old}{goal}{verdict}", flush=True)


def environment(cache: str, source: Path = REPOSITORY) -> dict:
    """A user's environment with its own kernel cache, the package from ``source``. Python's
    own bytecode cache on, as on a user's machine (a workplace that sets
    PYTHONDONTWRITEBYTECODE recompiles every module of the package in every process)."""
    env = {k: v for k, v in os.environ.items() if k != "PYTHONDONTWRITEBYTECODE"}
    env.pop("PLANAR_BIPED_COMPILE", None)
    return dict(env, PLANAR_BIPED_CACHE_DIR=cache, PYTHONPATH=str(source))


def process(args: list[str], env: dict) -> tuple[float, float]:
    """(wall time [s], peak memory [MiB]) of one fresh CLI process; then the builds it left
    to finish in the background are waited for (they are not part of its time)."""
    start = time.perf_counter()
    cwd = Path(env["PLANAR_BIPED_CACHE_DIR"]).parent  # not the repository: PYTHONPATH rules
    out = subprocess.run([sys.executable, "-c", PROCESS, *args], env=env, capture_output=True,
                         text=True, check=True, cwd=cwd)  # fmt: skip
    wall = time.perf_counter() - start
    cache = Path(env["PLANAR_BIPED_CACHE_DIR"])
    while any(cache.glob(".build-*")):
        time.sleep(0.2)
    return wall, int(out.stderr.strip().splitlines()[-1]) / 1024


def pairs(args: list[str], repeats: int, folder: str, seed: list[str] | None = None) -> dict:
    """Cold and warm times of one command, ``repeats`` pairs in turn: each cold run on an empty
    cache (holding only what ``seed``, a command run first, put there), its warm run after it."""
    colds, warms, ratios, peaks = [], [], [], []
    for k in range(repeats):
        env = environment(os.path.join(folder, f"cache-{len(os.listdir(folder))}-{k}"))
        if seed:
            process(seed, env)
        cold, peak = process(args, env)
        warm, peak_warm = process(args, env)
        colds.append(cold)
        warms.append(warm)
        ratios.append(cold / warm)
        peaks += [peak, peak_warm]
    return {"cold": statistics.median(colds), "warm": statistics.median(warms),
            "ratio": statistics.median(ratios), "peak": max(peaks)}  # fmt: skip


def process_figures(results: dict, repeats: int) -> None:
    folder = tempfile.mkdtemp(prefix="planar_biped_bench_")
    out = ["--out", os.path.join(folder, "gait.json")]
    optimize = ["optimize", "walking", "--speed", "2", *out]
    try:
        first = pairs(optimize, repeats, folder)
        results.update(optimize_cold=first["cold"], optimize_warm=first["warm"],
                       optimize_cold_over_warm=first["ratio"],
                       peak_memory=first["peak"])  # fmt: skip
        for name in ("optimize_cold", "optimize_warm"):
            report(name, results[name])
        report("optimize_cold_over_warm", first["ratio"], unit="x")
        report("peak_memory", first["peak"], unit="MiB")
        for name, extra in (
            ("new_robot", ["--robot", "rabbit"]),
            ("new_degree", ["--degree", "9"]),
        ):
            figures = pairs([*optimize, *extra], repeats, folder, seed=optimize)
            results[f"{name}_cold_over_warm"] = figures["ratio"]
            print(f"{name}_cold: {figures['cold']:.3g} s, warm {figures['warm']:.3g} s")
            report(f"{name}_cold_over_warm", figures["ratio"], unit="x")
    finally:
        shutil.rmtree(folder, ignore_errors=True)


def sweep_figures(results: dict) -> None:
    """The default sweep with 2 jobs, cold then warm, and whether the two found the same
    gaits (the compiled and the uncompiled kernels give the same numbers bit for bit)."""
    folder = tempfile.mkdtemp(prefix="planar_biped_bench_")
    env = environment(os.path.join(folder, "cache"))
    points, times = [], []
    try:
        for kind in ("cold", "warm"):
            out = os.path.join(folder, kind)
            command = [sys.executable, "-m", "planar_biped.cli", "sweep", "--out", out, "--jobs",
                       "2"]  # fmt: skip
            start = time.perf_counter()
            done = subprocess.run(command, capture_output=True, text=True, env=env)
            times.append(time.perf_counter() - start)
            if done.returncode != 0:
                last = (done.stderr.strip().splitlines() or ["?"])[-1]
                print(f"sweep_{kind}: exit status {done.returncode}: {last}")
            points.append(_sweep_points(out))
            while any(Path(env["PLANAR_BIPED_CACHE_DIR"]).glob(".build-*")):
                time.sleep(0.2)
    finally:
        shutil.rmtree(folder, ignore_errors=True)
    results.update(sweep_cold=times[0], sweep_warm=times[1],
                   sweep_cold_over_warm=times[0] / times[1])  # fmt: skip
    report("sweep_cold", times[0])
    report("sweep_warm", times[1])
    report("sweep_cold_over_warm", times[0] / times[1], unit="x")
    same = points[0] == points[1]
    print(f"sweep_same_gaits_cold_and_warm: {same} ({len(points[1])} converged points)")


def _sweep_points(folder: str) -> dict:
    """(gait, speed) -> metrics of the converged points of a sweep folder."""
    try:
        doc = json.loads((Path(folder) / "sweep.json").read_text())
    except OSError:
        return {}
    return {(gait, point["speed"]): point["metrics"] for gait, rows in doc["gaits"].items()
            for point in rows if point["converged"]}  # fmt: skip


def solve_figures(results: dict, repeats: int, previous: Path | None) -> None:
    """Cold and warm IPOPT times at 2 m/s, this code and (when given) the previous one's,
    each in a process of its own with its own filled cache: :data:`ROUNDS` rounds, the two in
    turn, the order swapped each round (a machine's speed drifts: timed one after the other,
    running's solves came out 1.6x apart one way, interleaved 0.9x), medians of all."""
    folder = tempfile.mkdtemp(prefix="planar_biped_bench_")
    sources = {"new": REPOSITORY, **({"previous": previous} if previous else {})}
    try:
        for gait in ("walking", "running"):
            runs: dict[str, list[dict]] = {kind: [] for kind in sources}
            for k in range(ROUNDS):
                for kind in sorted(sources, reverse=bool(k % 2)):
                    env = environment(os.path.join(folder, kind), sources[kind])
                    env["PLANAR_BIPED_COMPILE"] = "wait"  # compiled before the timing
                    command = [sys.executable, "-c", SOLVES, gait, str(repeats)]
                    done = subprocess.run(command, env=env, capture_output=True, text=True,
                                          check=True, cwd=folder)  # fmt: skip
                    runs[kind].append(json.loads(done.stdout.strip().splitlines()[-1]))
            figures = {kind: {key: statistics.median(r[key] for r in rs) for key in rs[0]}
                       for kind, rs in runs.items()}  # fmt: skip
            new, old = figures["new"], figures.get("previous")
            for label in ("cold", "warm"):
                results[f"{gait}_solve_{label}"] = new[label]
                report(f"{gait}_solve_{label}", new[label], old and old[label])
                iterations = f" | previous {old[label + '_iterations']:g}" if old else ""
                print(f"{gait}_{label}_iterations: {new[label + '_iterations']:g}{iterations}")
            if old:
                print(f"{gait}_new_over_previous: cold {new['cold'] / old['cold']:.3g}x, warm "
                      f"{new['warm'] / old['warm']:.3g}x; cot {new['cold_cot']:.10f} | "
                      f"previous {old['cold_cot']:.10f}")  # fmt: skip
    finally:
        shutil.rmtree(folder, ignore_errors=True)


ROUNDS = 4  # of the solve figures, the new and the previous code in turn


def checkout(revision: str, folder: str) -> Path:
    """The package of a git revision and its shipped models, extracted into ``folder`` (the
    working tree untouched)."""
    command = ["git", "-C", str(REPOSITORY), "archive", revision, "planar_biped", "models"]
    archive = subprocess.run(command, capture_output=True, check=True).stdout
    subprocess.run(["tar", "-x", "-C", folder], input=archive, check=True)
    return Path(folder)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true",
                        help="one pair of runs each, no sweep")  # fmt: skip
    parser.add_argument("--previous", metavar="REV",
                        help="also time the solves with this git revision's code")  # fmt: skip
    args = parser.parse_args(argv)
    results: dict = {}
    start = time.perf_counter()
    with tempfile.TemporaryDirectory(prefix="planar_biped_previous_") as old:
        previous = checkout(args.previous, old) if args.previous else None
        solve_figures(results, repeats=3 if args.quick else 5, previous=previous)
    process_figures(results, repeats=1 if args.quick else 3)
    if not args.quick:
        sweep_figures(results)
    print(f"benchmark_wall: {time.perf_counter() - start:.3g} s")
    met = [k for k in TARGETS if k in results and results[k] <= TARGETS[k]]
    missed = [k for k in TARGETS if k in results and k not in met]
    print(f"summary: {len(met)}/{len(met) + len(missed)} targets met"
          + (f"; missed: {', '.join(missed)}" if missed else ""))  # fmt: skip
    return 0


if __name__ == "__main__":
    sys.exit(main())
