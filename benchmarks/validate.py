"""Performance of ``validate``: 20 steps of each 2 m/s gait in MuJoCo, beside a baseline timed in
the same run.

One line per figure: ``name: value | baseline | target``. The figures, per gait:

- ``validate_<gait>``: :func:`planar_biped.validate.validate_gait` at the defaults (20 steps,
  timestep 2e-4 s, solref 5e-4 s), the MuJoCo model built and checked against Pinocchio
  included, median of ``--repeats``, in CPU time of the process (a loaded machine's wall
  time says more about the load; it is printed beside it); target 20 s (issue 34);
- ``engine_<gait>`` (CPU time): the baseline, MuJoCo alone: ``mj_step`` of the same plant for
  the same number of time steps with the torques held at zero (what no controller can go below);
  ``validate_over_engine_<gait>``: the ratio, the price of the controller (its Python, the
  nominal model's M, bias forces, Jacobians and KKT solve every time step);
- ``realtime_<gait>``: simulated time over wall time of the validation;
- with ``--previous REV`` also ``validate_<gait>`` of that git revision's code, timed in
  turn with this code's, and their ratio.

Timings on a shared machine are noisy: only ratios of figures measured side by side in one run
say something, and only this script (never a test) judges performance.

    python benchmarks/validate.py [--repeats N] [--previous REV]
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from run import checkout  # benchmarks/run.py: a revision's package, extracted

REPOSITORY = Path(__file__).resolve().parents[1]
TARGET = 20.0  # [s] validate, 20 steps, default settings (issue 34)
STEPS = 20


def measure(repeats: int) -> dict[str, float]:
    """Validation and engine-only times [s] of both gaits, in this process's code."""
    import numpy as np

    from planar_biped.gait import robot_of, with_urdf_text
    from planar_biped.gaits.optimize import optimize_gait
    from planar_biped.validate import ContactSettings, validate_gait
    from planar_biped.validate.engine import require_mujoco
    from planar_biped.validate.model import build_biped

    mujoco = require_mujoco()
    out: dict[str, float] = {}
    for kind in ("walking", "running"):
        gait = with_urdf_text(optimize_gait(kind, 2.0))
        times, cpu, simulated = [], [], 0.0
        for _ in range(repeats):
            start, start_cpu = time.perf_counter(), time.process_time()
            report = validate_gait(gait, steps=STEPS)
            times.append(time.perf_counter() - start)
            cpu.append(time.process_time() - start_cpu)
            simulated = sum(s.duration for s in report.steps)
        robot = robot_of(gait)
        plant = build_biped(gait.robot["urdf_text"], robot, ContactSettings(mu=gait.mu))
        n = round(simulated / plant.model.opt.timestep)
        engine = []
        for _ in range(repeats):
            plant.set_state(np.array(gait.trajectory.q[0]), np.array(gait.trajectory.v[0]))
            start = time.process_time()
            for _ in range(n):
                mujoco.mj_step(plant.model, plant.data)
            engine.append(time.process_time() - start)
        out[f"validate_{kind}"] = statistics.median(times)
        out[f"validate_cpu_{kind}"] = statistics.median(cpu)
        out[f"engine_{kind}"] = statistics.median(engine)
        out[f"simulated_{kind}"] = simulated
        out[f"survived_{kind}"] = report.survived
    return out


def run_in(source: Path, repeats: int) -> dict[str, float]:
    """:func:`measure` in a fresh process on the package found in ``source``."""
    env = dict(os.environ, PYTHONPATH=str(source))
    command = [sys.executable, str(Path(__file__).resolve()), "--inner", str(repeats)]
    proc = subprocess.run(command, env=env, cwd=tempfile.gettempdir(), capture_output=True,
                          text=True, check=True)  # fmt: skip
    return json.loads(proc.stdout.strip().splitlines()[-1])


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=1, help="runs per figure (median)")
    parser.add_argument("--previous", metavar="REV", help="also time this git revision's code")
    parser.add_argument("--inner", type=int, help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    if args.inner:
        print(json.dumps(measure(args.inner)))
        return 0
    new = run_in(REPOSITORY, args.repeats)
    old = None
    if args.previous:
        with tempfile.TemporaryDirectory(prefix="planar_biped_previous_") as folder:
            old = run_in(checkout(args.previous, folder), args.repeats)
    ok = True
    for kind in ("walking", "running"):
        v, c, e = new[f"validate_{kind}"], new[f"validate_cpu_{kind}"], new[f"engine_{kind}"]
        met = c <= TARGET
        ok &= met
        print(f"validate_{kind}: {c:.2f} s CPU, {v:.2f} s wall ({new[f'survived_{kind}']:g}/"
              f"{STEPS} steps) | baseline engine alone {e:.2f} s CPU | target {TARGET:g} s "
              f"({'met' if met else 'NOT met'})")  # fmt: skip
        print(f"validate_over_engine_{kind}: {c / e:.1f}x (CPU)")
        print(f"realtime_{kind}: {new[f'simulated_{kind}'] / c:.3f} (simulated / CPU time)")
        if old:
            o = old[f"validate_cpu_{kind}"]
            print(f"validate_{kind}_previous: {o:.2f} s CPU; new over previous {c / o:.3g}x")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
