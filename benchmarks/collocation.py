"""Performance of the direct collocation against the Bézier method, both timed in this run.

One line per figure: ``name: value | target``. For walking and running at 2 m/s:

- ``{gait}_{method}``: ``planar-biped optimize GAIT --speed 2 --method METHOD --out FILE`` as
  a fresh process [s], its kernel cache filled by one run before (median of ``--repeats``);
- ``{gait}_collocation_over_bezier``: the ratio of the two (the figure a shared machine keeps);
- ``{gait}_peak_memory``: the larger peak resident memory of the two processes [MiB];
- ``{gait}_cot``: the cost of transport of both gait files, the collocation's below the
  Bézier degree's (the collocation's mesh rule beside it: cot at N and 2 N).

A method that does not converge prints its one-line reason instead of its figures. Targets of
issue 32 on a 2-core machine: walking <= 3 s, running <= 6 s, memory <= 1 GiB.

    python benchmarks/collocation.py [--repeats N] [--gaits walking,running]
"""

from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from run import environment, process  # the same fresh-process timing

TARGETS = {"walking_collocation": 3.0, "running_collocation": 6.0,
           "walking_peak_memory": 1024.0, "running_peak_memory": 1024.0}  # fmt: skip


def report(name: str, value: float, unit: str) -> None:
    """``name: value | target`` and whether the target is met."""
    target = TARGETS.get(name)
    goal = "" if target is None else f" | target <= {target:g} {unit}"
    verdict = "" if target is None else ("  met" if value <= target else "  MISSED")
    print(f"{name}: {value:.3g} {unit}{goal}{verdict}", flush=True)


def run_method(gait: str, method: str, folder: Path, repeats: int) -> dict | None:
    """Median wall time [s], peak memory [MiB] and the gait file's record of one method;
    None (its reason printed) when it does not converge."""
    out = folder / f"{gait}-{method}.json"
    args = ["optimize", gait, "--speed", "2.0", "--method", method, "--out", str(out)]
    env = environment(str(folder / "cache"))
    try:
        process(args, env)  # fills the kernel cache
        runs = [process(args, env) for _ in range(repeats)]
    except subprocess.CalledProcessError as failed:
        reason = (failed.stderr or "").strip().splitlines()
        print(f"{gait}_{method}: failed: {reason[-2] if len(reason) > 1 else reason}")
        return None
    doc = json.loads(out.read_text())
    return {"time": statistics.median(r[0] for r in runs), "peak": max(r[1] for r in runs),
            "cot": doc["metrics"]["cot"], "parameters": doc["parameters"]}  # fmt: skip


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=1)
    parser.add_argument("--gaits", default="walking,running")
    args = parser.parse_args(argv)
    with tempfile.TemporaryDirectory() as folder:
        for gait in args.gaits.split(","):
            results = {m: run_method(gait, m, Path(folder), args.repeats)
                       for m in ("bezier", "collocation")}  # fmt: skip
            for method, r in results.items():
                if r is not None:
                    report(f"{gait}_{method}", r["time"], "s")
            bezier, colloc = results["bezier"], results["collocation"]
            if bezier is None or colloc is None:
                continue
            report(f"{gait}_collocation_over_bezier", colloc["time"] / bezier["time"], "x")
            report(f"{gait}_peak_memory", max(colloc["peak"], bezier["peak"]), "MiB")
            p = colloc["parameters"]
            print(f"{gait}_cot: collocation {colloc['cot']:.6f} (N = {p['N']}: "
                  f"{p['cot_N']:.6f}, 2N: {p['cot_2N']:.6f}) | Bézier degree "
                  f"{bezier['parameters']['degree']} {bezier['cot']:.6f}")  # fmt: skip
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
