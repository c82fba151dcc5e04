"""What a sweep leaves in its folder, and what it means: points, the transition, Table 1.

``DIR/sweep.json`` (``planar_biped.sweep`` version 1, ``docs/file-formats.md``), ``sweep.csv``,
``table1.md``; :func:`load_sweep` reads a finished sweep back.
"""

from __future__ import annotations

import csv
import dataclasses
import io
import json
import os
import signal
from dataclasses import dataclass, field
from pathlib import Path

from planar_biped.defaults import ProblemSettings
from planar_biped.errors import GaitFileError
from planar_biped.files import atomic_write_text, provenance
from planar_biped.gait import GAITS, METRICS, Gait
from planar_biped.model.robot import Robot, RobotSpec
from planar_biped.paper import PAPER, PAPER_SPEED, PAPER_TABLE1

FORMAT = "planar_biped.sweep"
VERSION = 1
# the unit of each sweep.csv column, in its header ("speed [m/s]"; "[-]" for ratios)
CSV_UNITS = {
    "speed": "m/s",
    "cot": "-",
    "w_stat": "-",
    "w_imp": "-",
    "w_mech_neg": "-",
    "delta": "-",
    "u_max": "N m",
    "u_max_hip": "N m",
    "u_max_knee": "N m",
    "step_length": "m",
    "step_frequency": "Hz",
    "step_duration": "s",
    "stance_duration": "s",
    "flight_duration": "s",
}


@dataclass
class Point:
    """One (gait, speed) of a sweep: its state, metrics, gait file and multi-start record."""

    gait: str
    speed: float
    converged: bool = False
    metrics: dict[str, float] = field(default_factory=dict)
    gait_file: str | None = None
    reason: str = "not computed"
    reused: bool = False
    starts: dict | None = None  # the gait's multi-start record (local optima found)

    def use(self, gait: Gait, gait_file: str) -> None:
        """Take the metrics and multi-start record of a gait written to ``gait_file``."""
        self.metrics, self.gait_file = gait.metrics, gait_file
        self.starts = gait.solver.get("multi_start")

    def to_dict(self) -> dict:
        out = {
            "speed": self.speed,
            "converged": self.converged,
            "metrics": self.metrics,
            "gait_file": self.gait_file,
            "reason": self.reason,
        }
        if self.starts:
            cots = self.starts.get("start_cots") or []
            out["starts"] = {
                "starts": self.starts["starts"],
                "converged": self.starts["starts_converged"],
                "at_best": self.starts["starts_at_best"],
                "cot_spread": (max(cots) - min(cots)) if cots else None,
            }
        return out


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


class SweepInterrupted(KeyboardInterrupt):
    """Ctrl-C or SIGTERM: the finished points are on disk; ``result`` says which.

    ``signum`` is the signal that stopped the sweep (SIGINT for Ctrl-C, or SIGTERM).
    """

    def __init__(self, result: SweepResult, signum: int = signal.SIGINT) -> None:
        super().__init__("sweep interrupted")
        self.result = result
        self.signum = int(signum)


def write_summary(
    out: Path,
    points,
    spec: RobotSpec,
    model: Robot,
    c_P,
    mu,
    speeds,
    settings: ProblemSettings,
    recorded: dict | None = None,
) -> None:
    """sweep.json (``planar_biped.sweep`` v1, with its NLP settings and provenance) and
    sweep.csv (units in the header), atomically; ``recorded``: the settings as sweep.json
    records them, when they are more than ``settings`` (a collocation sweep's method and
    mesh)."""
    point, reason = transition(points)
    doc = {
        "format": FORMAT,
        "version": VERSION,
        "robot": {
            "name": model.name,
            "urdf": spec.urdf,
            "urdf_sha256": model.urdf_sha256,
            "mass": model.mass,
        },
        "c_P": c_P,
        "mu": mu,
        "settings": recorded or dataclasses.asdict(settings),
        "speeds": speeds,
        "gaits": {g: [p.to_dict() for p in pts] for g, pts in points.items()},
        "transition": point,
        "transition_reason": reason,
        "provenance": provenance(),
    }
    atomic_write_text(out / "sweep.json", json.dumps(doc, indent=1) + "\n")
    buffer = io.StringIO()
    writer = csv.writer(buffer)
    writer.writerow(csv_header())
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


def csv_header() -> list[str]:
    """The sweep.csv column names, each numeric one with its unit: ``speed [m/s]``."""
    names = ["speed", *METRICS]
    with_units = [f"{n} [{CSV_UNITS[n]}]" for n in names]
    return ["gait", with_units[0], "converged", *with_units[1:], "gait_file", "reason"]


TABLE_COLUMNS = [
    ("cot", "cot", "{:.4f}"),
    ("w_stat", "w_stat", "{:.4f}"),
    ("w_imp", "w_imp", "{:.4f}"),
    ("delta", "δ", "{:.4f}"),
    ("u_max_hip", "u_max hip [N m]", "{:.0f}"),
    ("u_max", "u_max all joints [N m]", "{:.0f}"),
    ("step_length", "ℓ_step [m]", "{:.2f}"),
    ("step_frequency", "f_step [Hz]", "{:.1f}"),
]


def table1(gaits: dict[str, Gait], c_P: float, speed: float = PAPER_SPEED) -> str:
    """Table 1 (the paper's columns) for this package's gaits beside the paper's values.

    The paper's u_max is the peak hip torque (u_max hip); the peak over all four joints
    (u_max all joints: here the knee's, in walking) is this package's extra column, n/a for
    the paper."""
    header = "| gait | source | " + " | ".join(label for _, label, _ in TABLE_COLUMNS) + " |"
    lines = [
        f"# Table 1: walking and running at {speed:g} m/s",
        "",
        f"c_P = {c_P:g} W/(N m)^2; paper: {PAPER}, Table 1.",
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
        paper = PAPER_TABLE1[name]
        cells = [fmt.format(paper[key]) if key in paper else "n/a" for key, _, fmt in TABLE_COLUMNS]
        lines.append(f"| {name} | paper | " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def write_table(out: Path, done_gaits: dict, c_P: float) -> None:
    """table1.md at the computed speed nearest the paper's 2 m/s."""
    speeds = sorted({v for (_, v) in done_gaits})
    if not speeds:
        return
    speed = min(speeds, key=lambda v: abs(v - PAPER_SPEED))
    gaits = {g: done_gaits[(g, speed)] for g in GAITS if (g, speed) in done_gaits}
    atomic_write_text(out / "table1.md", table1(gaits, c_P, speed))


def load_sweep(directory: str | os.PathLike) -> dict:
    """The ``sweep.json`` of a sweep folder, checked for its format and version."""
    path = Path(directory) / "sweep.json"
    try:
        doc = json.loads(path.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise GaitFileError(f"no sweep here: {path} not found") from None
    except (OSError, UnicodeDecodeError, ValueError) as exc:
        raise GaitFileError(f"{path} is not a readable sweep file: {exc}") from None
    if not isinstance(doc, dict) or doc.get("format") != FORMAT:
        raise GaitFileError(f"{path} is not a {FORMAT} file")
    if doc.get("version") != VERSION:
        raise GaitFileError(f"{path}: version {doc.get('version')!r}, this package reads {VERSION}")
    return doc
