"""The transition maneuvers of a sweep: walk -> run and run -> walk where the costs cross.

At the computed speed nearest the walk-to-run transition, the sweep optimizes the transition
steps between its two periodic gaits (:func:`~planar_biped.gaits.transition.optimize_transition`
in one step, else two: run -> walk needs two for the human model) and writes them as sequence
files to ``DIR/transitions/`` with a summary ``DIR/transitions/transitions.json``. A sequence
that does not converge is written as ``*.unconverged.json`` with its reason; a finished one is
reused when the sweep is run again.
"""

from __future__ import annotations

import json
from collections.abc import Callable
from pathlib import Path

from planar_biped.errors import GaitFileError, OptimizationFailed
from planar_biped.files import atomic_write_text
from planar_biped.gait import Gait
from planar_biped.gaits.optimize import EQUAL_COST
from planar_biped.gaits.transition import optimize_transition
from planar_biped.sequence import Sequence, load_sequence, save_sequence
from planar_biped.study.executor import Executor

MANEUVERS = (("walk_to_run", "walking", "running"), ("run_to_walk", "running", "walking"))
SAME_OPTIMUM = 1e-8  # relative: two starts' cots this close reached the same optimum


def endpoint_optima(gait: Gait) -> dict:
    """How unique a maneuver's endpoint is: of its point's multi-start, the starts, those
    within EQUAL_COST (relative) of the chosen cot, and whether they reached one optimum
    (their cots within SAME_OPTIMUM: the maneuver cost then has no spread over equal-cost
    optima) or distinct ones (``distinct``: a spread the sweep does not compute, since it
    keeps one gait per point)."""
    record = gait.solver.get("multi_start") or {}
    best = gait.metrics["cot"]
    cots = [c for c in record.get("start_cots", [best]) if c <= best * (1 + EQUAL_COST)]
    spread = (max(cots) - min(cots)) / best if cots else 0.0
    return {"starts": record.get("starts", 1), "equal_cost": len(cots),
            "cot_spread": spread, "distinct": bool(spread > SAME_OPTIMUM)}  # fmt: skip


def _finished(path: Path, source: Gait, target: Gait) -> Sequence | None:
    """A converged sequence file of the same two gaits, if there is one."""
    if not path.is_file():
        return None
    try:
        sequence = load_sequence(path)
    except GaitFileError:
        return None
    same = sequence.converged and all(
        abs(a.speed - b.speed) < 1e-9 and a.c_P == b.c_P and a.metrics == b.metrics
        for a, b in ((sequence.source, source), (sequence.target, target))
    )
    return sequence if same else None


def optimize_maneuver(job: tuple[dict, dict]) -> dict:
    """One maneuver from (source, target) gait file contents, in a sweep worker: {"sequence":
    its file contents or None, "best": the unconverged best sequence or None, "reason"}."""
    source, target = (Gait.from_dict(d) for d in job)
    try:
        sequence = optimize_transition(source, target, command="sweep")
    except OptimizationFailed as exc:
        best = exc.best.to_dict() if isinstance(exc.best, Sequence) else None
        return {"sequence": None, "best": best, "reason": str(exc)}
    return {"sequence": sequence.to_dict(), "best": None, "reason": ""}


def write_maneuvers(
    out: Path,
    gaits: dict[tuple[str, float], Gait],
    transition: dict | None,
    say: Callable[[str], None],
    executor: Executor | None = None,
    meanwhile: Callable[[], None] = lambda: None,
    files: dict[tuple[str, float], str] | None = None,
) -> list[dict]:
    """Optimize and write both maneuvers at the speed nearest ``transition``; their summary.

    With the sweep's ``executor`` both maneuvers run at once in its workers, and
    ``meanwhile`` (the sweep's figures) runs here while they do. ``files``: the gait files
    (relative to ``out``) of the ``gaits``, named in each row as its endpoints (``source``,
    ``target``)."""
    speeds = [v for (g, v) in gaits if g == "walking" and ("running", v) in gaits]
    if transition is None or not speeds:
        meanwhile()
        return []
    speed = min(speeds, key=lambda v: abs(v - transition["speed"]))
    folder = out / "transitions"
    folder.mkdir(exist_ok=True)
    executor = executor or Executor(1, None)
    pending = {}  # direction -> future
    for direction, first, second in MANEUVERS:
        source, target = gaits[(first, speed)], gaits[(second, speed)]
        if _finished(folder / f"{direction}_{speed:.3f}.json", source, target) is None:
            say(f"optimizing the {direction} transition at {speed:.3f} m/s ...")
            job = (source.to_dict(), target.to_dict())
            pending[direction] = executor.submit(optimize_maneuver, job)
    meanwhile()
    rows = []
    for direction, first, second in MANEUVERS:
        name = f"{direction}_{speed:.3f}.json"
        ends = {"source": (files or {}).get((first, speed)),
                "target": (files or {}).get((second, speed)),
                "endpoint_optima": {"source": endpoint_optima(gaits[(first, speed)]),
                                    "target": endpoint_optima(gaits[(second, speed)])}}  # fmt: skip
        sequence = _finished(folder / name, gaits[(first, speed)], gaits[(second, speed)])
        if direction in pending:
            result = executor.result(pending[direction])
            if result["sequence"] is None:
                if result["best"] is not None:
                    best = Sequence.from_dict(result["best"])
                    save_sequence(best, folder / name.replace(".json", ".unconverged.json"))
                reason = result["reason"]
                rows.append({"direction": direction, "speed": speed, **ends, "converged": False,
                             "reason": reason})  # fmt: skip
                say(f"{direction} at {speed:.3f} m/s: not converged: {reason}")
                continue
            sequence = Sequence.from_dict(result["sequence"])
            save_sequence(sequence, folder / name)
        rows.append(
            {
                "direction": direction,
                "speed": speed,
                **ends,
                "steps": len(sequence.steps),
                "converged": True,
                "metrics": sequence.metrics,
                "file": f"transitions/{name}",
            }
        )
        say(f"{direction} at {speed:.3f} m/s: cot {sequence.metrics['cot']:.4f}")
    atomic_write_text(folder / "transitions.json", json.dumps(rows, indent=1) + "\n")
    return rows
