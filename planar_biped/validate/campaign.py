"""A robustness study of one gait in MuJoCo: resumable, on local workers or a Dask cluster.

:func:`run_robustness` runs every :func:`~planar_biped.validate.robustness.cases` case not
yet in ``FOLDER/cases/`` (one JSON file a case, written atomically as each finishes, with
the key it was run under: the gait's digest, steps, contact, push step), so a study
started again over the same folder reuses what finished. Cases run through
:class:`planar_biped.study.executor.Executor` (``jobs`` worker processes, or a Dask
scheduler). The :class:`RobustnessReport` writes ``robustness.json``, ``robustness.md`` (the
table) and ``robustness.png``: survival against torque delay and push size, and steps to
recover from a push and its measured decay a step against the dominant Poincaré
|eigenvalue| (over epsilon).
"""

from __future__ import annotations

import hashlib
import json
import math
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from planar_biped.files import atomic_write_text, json_text
from planar_biped.gait import Gait
from planar_biped.study.executor import Executor
from planar_biped.validate.api import DEFAULT_EPSILON
from planar_biped.validate.model import ContactSettings
from planar_biped.validate.robustness import (
    RECOVERY_PUSH,
    UNITS,
    Case,
    cases,
    decay,
    extrapolated_recovery,
    recovery,
    run_case,
)

SHOWN = ("nominal", "delay", "compensated delay", "push", "mass", "noise", "epsilon")


def gait_digest(gait: dict) -> str:
    """sha256 of what defines a gait file's motion (its contract fields: gait, speed, mu,
    c_P, the URDF's sha256, parameters, trajectory), not of how a version writes the rest."""
    fields = {k: gait.get(k) for k in ("gait", "speed", "mu", "c_P", "parameters", "trajectory")}
    fields["urdf_sha256"] = gait.get("robot", {}).get("urdf_sha256")
    return hashlib.sha256(json.dumps(fields, sort_keys=True).encode()).hexdigest()


def _key(case: Case) -> dict[str, Any]:
    digest = gait_digest(case.gait)
    return {
        "version": 1,
        "gait_sha256": digest,
        "steps": case.steps,
        "contact": case.contact.to_dict(),
        "push_step": case.push_step,
    }


def _finished(path: Path, case: Case) -> dict[str, Any] | None:
    """The record of ``case`` in ``path`` if it was run under the same key."""
    try:
        doc = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None
    return doc.get("record") if doc.get("key") == json.loads(json.dumps(_key(case))) else None


def run_robustness(
    gait: Gait,
    folder: str | Path,
    *,
    steps: int = 20,
    contact: ContactSettings | None = None,
    push_step: int = 5,
    jobs: int = 1,
    scheduler: str | None = None,
    progress: Callable[[str], None] | None = None,
) -> RobustnessReport:
    """Run (or reuse) every case of ``gait``'s study in ``folder``; the report, written."""
    contact = contact or ContactSettings(mu=gait.mu)
    folder = Path(folder)
    (folder / "cases").mkdir(parents=True, exist_ok=True)
    todo = cases(gait, steps=steps, contact=contact, push_step=push_step)
    records: dict[str, dict] = {}
    for case in todo:
        found = _finished(folder / "cases" / f"{case.name}.json", case)
        if found is not None:
            records[case.name] = found
    missing = [c for c in todo if c.name not in records]
    if progress:
        progress(f"robustness: {len(records)} cases reused, {len(missing)} to run")
    executor = Executor(jobs, scheduler)
    stop = True
    try:
        pending = {executor.submit(run_case, c): c for c in missing}
        while pending:
            for future in executor.wait_any(list(pending)):
                case = pending.pop(future)
                record = executor.result(future)
                doc = {"key": _key(case), "record": record}
                atomic_write_text(folder / "cases" / f"{case.name}.json", json_text(doc))
                records[case.name] = record
                if progress:
                    progress(f"  {case.name}: {_said(record)} ({len(records)}/{len(todo)})")
        stop = False
    finally:
        executor.close(stop=stop)
    report = RobustnessReport(
        gait=gait.gait,
        speed=gait.speed,
        records=[records[c.name] for c in todo],
        settings={"steps": steps, "push_step": push_step, "contact": contact.to_dict()},
    )
    report.write(folder)
    return report


def _said(record: dict) -> str:
    if record["kind"] == "poincare":
        lam = record["eigenvalue"]
        return f"|lambda| {lam:.3f}" if lam is not None else record["failure"]
    return f"{record['survived']}/{record['requested']} steps, {record['verdict']}"


def _recovery_cell(measured: int | str | None, extrapolated: float | None) -> str:
    if measured is not None:
        return str(measured)
    return "never" if extrapolated is None else f"never (~{extrapolated:.0f} extrapolated)"


def _percent(x: float | None) -> str:
    return "" if x is None or not math.isfinite(x) else f"{100 * x:+.2f} %"


@dataclass(frozen=True)
class RobustnessReport:
    """The records of one gait's study (see :func:`~planar_biped.validate.robustness.
    run_case`), the settings it ran at, and the table and figures made of them."""

    gait: str
    speed: float
    records: list[dict[str, Any]]
    settings: dict[str, Any]

    def _find(self, kind: str, value: float) -> dict | None:
        for r in self.records:
            if r["kind"] == kind and math.isclose(r["value"], value):
                return r
        return None

    def rows(self) -> list[dict[str, Any]]:
        """The table's rows: each shown record with its recovery [steps] and measured decay a
        step (pushes, :func:`~planar_biped.validate.robustness.decay`) and, for
        epsilon and the nominal run, the Pinocchio |eigenvalue| and on-orbit survival."""
        nominal = self._find("nominal", 0.0)
        out = []
        for r in self.records:
            if r["kind"] not in SHOWN:
                continue
            row = dict(r)
            eps = r["value"] if r["kind"] == "epsilon" else DEFAULT_EPSILON
            if r["kind"] in ("push", "epsilon"):
                default = math.isclose(eps, DEFAULT_EPSILON)
                base = nominal if default else self._find("baseline", eps)
                step = self.settings["push_step"]
                args = (r["durations"], base["durations"], step, r["requested"]) if base else None
                row["recovery"] = recovery(*args) if args else None
                row["decay"] = decay(*args) if args else None
                row["extrapolated_recovery"] = extrapolated_recovery(*args) if args else None
            if r["kind"] in ("nominal", "epsilon"):
                pin = self._find("poincare", eps) or {}
                row["eigenvalue"], row["on_orbit"] = pin.get("eigenvalue"), pin.get("on_orbit")
            out.append(row)
        return out

    def table(self) -> str:
        """A Markdown table, one row per case."""
        lines = [
            "| case | value | survived | verdict | speed | period | recovery [steps] | "
            "decay a step | Poincaré abs(lambda) | Pinocchio on orbit |",
            "|---|---|---|---|---|---|---|---|---|---|",
        ]
        for r in self.rows():
            lam, orbit, rec = r.get("eigenvalue"), r.get("on_orbit"), r.get("recovery", "")
            value = f"{r['value']:g} {UNITS[r['kind']]}"
            if r["kind"] == "epsilon":
                value += f" (push {RECOVERY_PUSH:g} N s)"
            cells = [
                r["kind"],
                value,
                f"{r['survived']}/{r['requested']}",
                r["verdict"] + (f" ({r['problems'][0]})" if r.get("problems") else ""),
                _percent(r["speed_deviation"]),
                _percent(r["period_deviation"]),
                _recovery_cell(rec, r.get("extrapolated_recovery")),
                "" if r.get("decay") is None else f"{r['decay']:.3f}",
                "" if lam is None else f"{lam:.3f}",
                "" if orbit is None else f"{orbit}/{r['requested']}",
            ]
            lines.append("| " + " | ".join(cells) + " |")
        return "\n".join(lines)

    def to_dict(self) -> dict[str, Any]:
        return {
            "format": "planar_biped.robustness",
            "version": 1,
            "engine": "mujoco",
            "gait": self.gait,
            "speed": self.speed,
            "settings": self.settings,
            "rows": self.rows(),
            "records": self.records,
        }

    def plot(self):
        """Survival against torque delay and push size; recovery against |eigenvalue|."""
        import matplotlib.pyplot as plt

        fig, axes = plt.subplots(1, 4, figsize=(17, 3.8), constrained_layout=True)
        rows = self.rows()
        steps = self.settings["steps"]
        title = f"{self.gait} {self.speed:g} m/s"
        for ax, kind, label, scale in (
            (axes[0], "delay", "torque delay [ms]", 1e3),
            (axes[0], "compensated delay", "torque delay [ms]", 1e3),
            (axes[1], "push", "push at mid-stance [N s]", 1.0),
        ):
            pts = sorted(
                (0.0 if r["kind"] == "nominal" else r["value"] * scale, r["survived"])
                for r in rows
                if r["kind"] in (kind, "nominal")
            )
            ax.plot(*zip(*pts, strict=True), "o-", label="paper's controller" if kind == "delay"
                    else "delay compensated" if kind != "push" else None)  # fmt: skip
            ax.axhline(steps, color="k", ls="--", lw=0.8)
            ax.set(xlabel=label, ylabel="steps survived", title=title, ylim=(0, steps + 1))
        axes[0].legend()
        ax = axes[2]
        for r in rows:
            if r["kind"] != "epsilon" or r.get("eigenvalue") is None:
                continue
            lam, rec, ext = r["eigenvalue"], r.get("recovery"), r.get("extrapolated_recovery")
            if rec is None and ext is None:
                ax.plot(lam, 0, "x", color="C3")  # fell, or never decays
                label = f"eps {r['value']:g}: fell"
                y = 0
            else:
                y = rec if rec is not None else ext
                ax.plot(lam, y, "o", color="C0", mfc="C0" if rec is not None else "none")
                label = f"eps {r['value']:g}"
            ax.annotate(label, (lam, y), textcoords="offset points", xytext=(4, 4), fontsize=8)
        ax.axvline(1.0, color="k", ls="--", lw=0.8)
        ax.set(
            xlabel="dominant Poincaré |eigenvalue| (Pinocchio)",
            ylabel=f"steps to recover, {RECOVERY_PUSH:g} N s push",
            title=f"{title} (open: extrapolated; x: fell)",
        )
        ax = axes[3]
        pts = [
            (r["eigenvalue"], r["decay"])
            for r in rows
            if r["kind"] == "epsilon" and r.get("eigenvalue") is not None and r.get("decay")
        ]
        if pts:
            ax.plot(*zip(*pts, strict=True), "o")
            top = max(max(p) for p in pts) * 1.05
            ax.plot([0, top], [0, top], "k--", lw=0.8, label="decay = |eigenvalue|")
            ax.legend()
        ax.set(
            xlabel="dominant Poincaré |eigenvalue| (Pinocchio)",
            ylabel="push's decay a step (MuJoCo)",
            title=title,
        )
        return fig

    def write(self, folder: str | Path) -> list[Path]:
        """``robustness.json``, ``robustness.md`` and ``robustness.png`` in ``folder``."""
        folder = Path(folder)
        out = [
            atomic_write_text(folder / "robustness.json", json_text(self.to_dict())),
            atomic_write_text(folder / "robustness.md", self.table() + "\n"),
        ]
        import matplotlib

        matplotlib.use("Agg")
        fig = self.plot()
        path = folder / "robustness.png"
        fig.savefig(path, dpi=110)
        return [*out, path]
