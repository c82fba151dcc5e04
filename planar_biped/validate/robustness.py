"""Robustness of a gait in MuJoCo: survival over torque delay, pushes, trunk-mass error and
the controller's epsilon, each varied alone from the nominal run.

Each case is one :func:`~planar_biped.validate.api.validate_gait` run of ``steps`` steps.
Pushes are horizontal impulses [N s] on the trunk at mid-stance of ``push_step``; their
*recovery* is the number of steps after the push until every later step's duration is
within ``RECOVERED`` of the unperturbed run's. For epsilon the table sets beside MuJoCo's
survival the Pinocchio closed loop's dominant Poincaré |eigenvalue| and how many steps
:func:`planar_biped.sim.closed_loop.simulate` survives when it starts exactly on the orbit:
an unstable orbit (|lambda| > 1) can pass that test, since nothing pushes it off.
"""

from __future__ import annotations

import math
from concurrent.futures import ProcessPoolExecutor
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np

from planar_biped.files import atomic_write_text, json_text
from planar_biped.gait import Gait
from planar_biped.sim.closed_loop import simulate
from planar_biped.sim.controller import PDGains
from planar_biped.validate.api import DEFAULT_EPSILON, validate_gait
from planar_biped.validate.model import ContactSettings
from planar_biped.validate.report import ValidationReport
from planar_biped.validate.run import Push

DELAYS = (1e-3, 2e-3, 3e-3, 5e-3, 10e-3, 20e-3)  # [s]
PUSHES = (-20.0, -10.0, -5.0, 5.0, 10.0, 20.0)  # [N s], + forward
MASS_SCALES = (0.9, 0.95, 1.05, 1.1)  # trunk mass and inertia factors
EPSILONS = (0.03, 0.1)  # [s] besides the default 0.05
RECOVERED = 0.005  # [relative] step duration back within this of the unperturbed run's
UNITS = {"nominal": "", "delay": "s", "push": "N s", "mass": "x trunk", "epsilon": "s"}


@dataclass(frozen=True)
class Row:
    """One case: what was varied (``kind``, ``value`` in ``UNITS[kind]``), MuJoCo's steps
    survived of ``requested``, the verdict, mean speed and period deviations from the file
    (relative), recovery [steps] after a push (None: not recovered or not a push), and for
    epsilon the Pinocchio closed loop's dominant |eigenvalue| and on-orbit survival."""

    kind: str
    value: float
    survived: int
    requested: int
    verdict: str
    failure: str
    speed_deviation: float
    period_deviation: float
    recovery: int | None = None
    eigenvalue: float | None = None
    pinocchio_on_orbit: int | None = None


def _options(kind: str, value: float, push_step: int) -> dict[str, Any]:
    if kind == "delay":
        return {"delay": value}
    if kind == "push":
        return {"push": Push(impulse=value, step=push_step)}
    if kind == "mass":
        return {"mass_scale": value}
    if kind == "epsilon":
        return {"epsilon": value}
    return {}


def _case(gait: Gait, kind: str, value: float, steps: int, contact, push_step: int):
    """One MuJoCo run (a module-level function: worker processes call it)."""
    return validate_gait(gait, steps=steps, contact=contact, **_options(kind, value, push_step))


def _pinocchio(gait: Gait, epsilon: float, steps: int) -> tuple[float | None, int]:
    """(dominant |eigenvalue| of the Pinocchio closed loop at epsilon, steps survived
    from exactly on the orbit)."""
    result = simulate(gait, steps=steps, gains=PDGains.critically_damped(epsilon))
    lam = None if result.eigenvalues is None else float(np.abs(result.eigenvalues).max())
    return lam, len(result.steps)


def _recovery(report: ValidationReport, nominal: ValidationReport, push_step: int) -> int | None:
    if report.survived < report.requested:
        return None
    d = np.array([s.duration for s in report.steps])
    b = np.array([s.duration for s in nominal.steps])
    off = np.abs(d / b - 1.0) > RECOVERED
    off[: push_step - 1] = False
    if not off.any():
        return 0
    last = int(np.flatnonzero(off).max()) + 1  # 1-based step still off
    return None if last >= len(d) else last - (push_step - 1)


def _row(kind: str, value: float, report: ValidationReport) -> Row:
    dev = report.deviations() if report.steps else {"speed": math.nan, "period": math.nan}
    return Row(
        kind=kind,
        value=value,
        survived=report.survived,
        requested=report.requested,
        verdict=report.verdict,
        failure=report.failure,
        speed_deviation=dev["speed"],
        period_deviation=dev["period"],
    )


def _percent(x: float) -> str:
    return "" if not math.isfinite(x) else f"{100 * x:+.2f} %"


@dataclass(frozen=True)
class RobustnessReport:
    """The table of one gait's robustness in MuJoCo, and the settings it was run at."""

    gait: str
    speed: float
    rows: list[Row]
    settings: dict[str, Any]

    def table(self) -> str:
        """A Markdown table, one row per case."""
        head = (
            "| case | value | survived | verdict | speed | period | recovery | "
            "Poincaré abs(lambda) | Pinocchio on orbit |\n|---|---|---|---|---|---|---|---|---|"
        )
        lines = [head]
        for r in self.rows:
            orbit = "" if r.pinocchio_on_orbit is None else f"{r.pinocchio_on_orbit}/{r.requested}"
            cells = [
                r.kind,
                f"{r.value:g} {UNITS[r.kind]}",
                f"{r.survived}/{r.requested}",
                r.verdict,
                _percent(r.speed_deviation),
                _percent(r.period_deviation),
                "" if r.recovery is None else str(r.recovery),
                "" if r.eigenvalue is None else f"{r.eigenvalue:.3f}",
                orbit,
            ]
            lines.append("| " + " | ".join(cells) + " |")
        return "\n".join(lines)

    def to_dict(self) -> dict[str, Any]:
        rows = [
            {
                k: (None if isinstance(v, float) and not math.isfinite(v) else v)
                for k, v in asdict(r).items()
            }
            for r in self.rows
        ]
        return {
            "format": "planar_biped.robustness",
            "version": 1,
            "engine": "mujoco",
            "gait": self.gait,
            "speed": self.speed,
            "settings": self.settings,
            "rows": rows,
        }

    def plot(self):
        """Survival against torque delay and against push size (matplotlib figure)."""
        import matplotlib.pyplot as plt

        fig, axes = plt.subplots(1, 2, figsize=(10, 3.8), constrained_layout=True)
        for ax, kind, label in (
            (axes[0], "delay", "torque delay [ms]"),
            (axes[1], "push", "push [N s]"),
        ):
            rows = [r for r in self.rows if r.kind in (kind, "nominal")]
            rows.sort(key=lambda r: 0.0 if r.kind == "nominal" else r.value)
            x = [
                0.0 if r.kind == "nominal" else r.value * (1e3 if kind == "delay" else 1.0)
                for r in rows
            ]
            ax.plot(x, [r.survived for r in rows], "o-")
            ax.axhline(self.rows[0].requested, color="k", ls="--", lw=0.8)
            ax.set(xlabel=label, ylabel="steps survived", title=f"{self.gait} {self.speed:g} m/s")
        return fig

    def write(self, folder: str | Path) -> list[Path]:
        """``robustness.json``, ``robustness.md`` and (with matplotlib) ``robustness.png``
        in ``folder``, each written atomically."""
        folder = Path(folder)
        folder.mkdir(parents=True, exist_ok=True)
        out = [
            atomic_write_text(folder / "robustness.json", json_text(self.to_dict())),
            atomic_write_text(folder / "robustness.md", self.table() + "\n"),
        ]
        try:
            fig = self.plot()
        except ImportError:
            return out
        path = folder / "robustness.png"
        fig.savefig(path, dpi=120)
        return [*out, path]


def robustness(
    gait: Gait,
    *,
    steps: int = 20,
    delays: tuple[float, ...] = DELAYS,
    pushes: tuple[float, ...] = PUSHES,
    mass_scales: tuple[float, ...] = MASS_SCALES,
    epsilons: tuple[float, ...] = EPSILONS,
    push_step: int = 5,
    contact: ContactSettings | None = None,
    poincare: bool = True,
    jobs: int = 1,
    progress=None,
) -> RobustnessReport:
    """Survival of ``gait`` in MuJoCo under each perturbation alone (``jobs`` worker
    processes); ``poincare``: the Pinocchio eigenvalue and on-orbit survival per epsilon.
    ``progress(done, total, row)`` is called after each case."""
    cases = [("nominal", 0.0)]
    cases += [("delay", d) for d in delays] + [("push", p) for p in pushes]
    cases += [("mass", m) for m in mass_scales] + [("epsilon", e) for e in epsilons]
    args = [(gait, k, v, steps, contact, push_step) for k, v in cases]
    if jobs > 1:
        with ProcessPoolExecutor(jobs) as pool:
            reports = list(pool.map(_case, *zip(*args, strict=True)))
    else:
        reports = []
        for k, a in enumerate(args):
            reports.append(_case(*a))
            if progress:
                progress(k + 1, len(args), _row(a[1], a[2], reports[-1]))
    nominal = reports[0]
    rows = []
    for (kind, value), report in zip(cases, reports, strict=True):
        row = _row(kind, value, report)
        extra: dict[str, Any] = {}
        if kind == "push":
            extra["recovery"] = _recovery(report, nominal, push_step)
        if poincare and kind in ("nominal", "epsilon"):
            eps = DEFAULT_EPSILON if kind == "nominal" else value
            extra["eigenvalue"], extra["pinocchio_on_orbit"] = _pinocchio(gait, eps, steps)
        rows.append(Row(**{**asdict(row), **extra}))
    settings = {
        "steps": steps,
        "push_step": push_step,
        "contact": nominal.settings["contact"],
        "epsilon": DEFAULT_EPSILON,
    }
    return RobustnessReport(gait=gait.gait, speed=gait.speed, rows=rows, settings=settings)
