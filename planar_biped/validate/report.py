"""What a validation in MuJoCo found: per step against the file, a verdict, JSON and a figure.

Deviations are relative, (MuJoCo - file) / file, of the mean over the steps after the first
(the first starts exactly on the file's post-impact state, before MuJoCo's contact has
settled). The gait *holds* when it survives every step asked for and stays within the
tolerances below; otherwise it falls or leaves them (exit status 1 on the command line).
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field
from typing import Any

import numpy as np

from planar_biped.validate.run import StepResult, Trace

SPEED_TOLERANCE = 0.03  # [relative] mean speed against the file
PERIOD_TOLERANCE = 0.03  # [relative] mean step duration against the file
COT_TOLERANCE = 0.05  # [relative] mean cot against the file
SLIP_TOLERANCE = 5e-3  # [m] the stance foot's travel in one step


@dataclass(frozen=True)
class ValidationReport:
    """A gait run in MuJoCo. ``file``: speed [m/s], period [s], cot, mu, u_max [N m] and the
    URDF's effort limit [N m]; ``settings``: contact, delay [s], push, mass errors, epsilon
    [s]; ``model_check``: MuJoCo vs Pinocchio (relative); ``eigenvalue``: the dominant
    |eigenvalue| of the Pinocchio closed loop's Poincaré map at the same epsilon, if asked."""

    gait: str
    requested: int
    steps: list[StepResult]
    failure: str
    file: dict[str, float]
    settings: dict[str, Any]
    model_check: dict[str, float]
    eigenvalue: float | None = None
    trace: Trace | None = field(default=None, compare=False, repr=False)

    # ---- figures of merit ---------------------------------------------------------------
    @property
    def survived(self) -> int:
        """Steps completed (touchdowns reached) before a fall, at most ``requested``."""
        return len(self.steps)

    def _mean(self, name: str) -> float:
        values = [getattr(s, name) for s in self.steps[1:] or self.steps]
        return float(np.mean(values)) if values else math.nan

    def _peak(self, name: str, fn=np.nanmax) -> float:
        values = [getattr(s, name) for s in self.steps]
        return float(fn(values)) if values else math.nan

    def deviations(self) -> dict[str, float]:
        """Relative deviations of mean speed, period and cot from the file's."""
        f = self.file
        return {
            "speed": self._mean("speed") / f["speed"] - 1.0,
            "period": self._mean("duration") / f["period"] - 1.0,
            "cot": self._mean("cot") / f["cot"] - 1.0,
        }

    def problems(self) -> list[str]:
        """Each way the run left the gait (empty when it holds)."""
        out = []
        if self.survived < self.requested:
            out.append(f"fell after {self.survived} of {self.requested} steps ({self.failure})")
        if not self.steps:
            return out
        dev = self.deviations()
        for key, tol in (
            ("speed", SPEED_TOLERANCE),
            ("period", PERIOD_TOLERANCE),
            ("cot", COT_TOLERANCE),
        ):
            if not abs(dev[key]) <= tol:
                out.append(f"{key} {100 * dev[key]:+.2f} % (tolerance {100 * tol:g} %)")
        ratio = self._peak("friction_ratio")
        if not ratio < self.file["mu"]:
            out.append(f"stance friction ratio {ratio:.3f} reaches mu {self.file['mu']:g}")
        fz = self._peak("min_normal_force", np.nanmin)
        if not fz > 0.0:
            out.append(f"normal force reaches {fz:.1f} N (the stance foot lifts)")
        slip = self._peak("slip")
        if not slip <= SLIP_TOLERANCE:
            out.append(f"stance foot slips {1e3 * slip:.1f} mm in a step")
        u_max = self._peak("u_max")
        if not u_max <= self.file["effort_limit"]:
            out.append(f"max |u| {u_max:.0f} N m exceeds the URDF's {self.file['effort_limit']:g}")
        return out

    @property
    def holds(self) -> bool:
        """Survived every step and stayed within every tolerance."""
        return not self.problems()

    @property
    def verdict(self) -> str:
        if self.holds:
            return "holds"
        return "falls" if self.survived < self.requested else "leaves tolerance"

    # ---- output --------------------------------------------------------------------------
    def summary(self) -> str:
        """One line: survival, deviations of mean speed, period and cot, the peak stance
        friction ratio, the smallest stance normal force (1 ms averages), running's mean
        flight time against the file's, the largest |u|, the verdict."""
        head = f"{self.gait} in MuJoCo: {self.survived}/{self.requested} steps"
        if not self.steps:
            return f"{head}; {self.failure}; verdict: {self.verdict}"
        dev = self.deviations()
        eig = "" if self.eigenvalue is None else f", Poincaré |lambda| {self.eigenvalue:.3f}"
        flight = ""
        if self.file["flight_duration"] > 0:
            flight = (
                f", flight {1e3 * self._mean('flight_duration'):.1f} ms "
                f"(file {1e3 * self.file['flight_duration']:.1f})"
            )
        return (
            f"{head}, speed {100 * dev['speed']:+.2f} %, period {100 * dev['period']:+.2f} %, "
            f"cot {100 * dev['cot']:+.2f} %, friction {self._peak('friction_ratio'):.3f} "
            f"(mu {self.file['mu']:g}), min F_z {self._peak('min_normal_force', np.nanmin):.0f} N"
            f"{flight}, max |u| {self._peak('u_max'):.0f} N m{eig}; verdict: {self.verdict}"
        )

    def to_dict(self) -> dict[str, Any]:
        """A JSON-able dict (NaN as null)."""

        def clean(x: Any) -> Any:
            if isinstance(x, float):
                return x if math.isfinite(x) else None
            if isinstance(x, dict):
                return {k: clean(v) for k, v in x.items()}
            if isinstance(x, list | tuple):
                return [clean(v) for v in x]
            return x

        return clean(
            {
                "format": "planar_biped.validation",
                "version": 1,
                "engine": "mujoco",
                "gait": self.gait,
                "verdict": self.verdict,
                "holds": self.holds,
                "problems": self.problems(),
                "survived": self.survived,
                "requested": self.requested,
                "failure": self.failure,
                "file": dict(self.file),
                "deviations": self.deviations() if self.steps else {},
                "peak_friction_ratio": self._peak("friction_ratio"),
                "min_normal_force": self._peak("min_normal_force", np.nanmin),
                "max_slip": self._peak("slip"),
                "peak_impact_friction_ratio": self._peak("impact_friction_ratio"),
                "max_impact_slip": self._peak("impact_slip"),
                "u_max": self._peak("u_max"),
                "mean_flight_duration": self._mean("flight_duration"),
                "eigenvalue": self.eigenvalue,
                "settings": self.settings,
                "model_check": self.model_check,
                "steps": [asdict(s) for s in self.steps],
            }
        )

    def plot(self):
        """A matplotlib figure: speed and period per step against the file, cot per step,
        and (with a trace) the normal forces and friction ratio in time."""
        import matplotlib.pyplot as plt

        fig, axes = plt.subplots(2, 2, figsize=(10, 6.5), constrained_layout=True)
        k = np.arange(1, self.survived + 1)
        f = self.file
        ax = axes[0, 0]
        ax.plot(k, [100 * (s.speed / f["speed"] - 1) for s in self.steps], "o-", label="speed")
        ax.plot(k, [100 * (s.duration / f["period"] - 1) for s in self.steps], "s-", label="period")
        ax.set(xlabel="step", ylabel="deviation from the file [%]", title=self.gait)
        ax.axhline(0, color="k", lw=0.5)
        ax.legend()
        ax = axes[0, 1]
        ax.plot(k, [s.cot for s in self.steps], "o-", label="MuJoCo")
        ax.axhline(f["cot"], color="k", ls="--", label="file")
        ax.set(xlabel="step", ylabel="cot", title="cost of transport")
        ax.legend()
        if self.trace is not None and self.trace.t:
            t = np.array(self.trace.t)
            force = np.array(self.trace.force)
            for leg in range(2):
                axes[1, 0].plot(t, force[:, leg, 1], label=f"foot {leg}")
                with np.errstate(divide="ignore", invalid="ignore"):
                    ratio = np.where(
                        force[:, leg, 1] > 10.0, np.abs(force[:, leg, 0]) / force[:, leg, 1], np.nan
                    )
                axes[1, 1].plot(t, ratio, label=f"foot {leg}")
            axes[1, 1].axhline(f["mu"], color="k", ls="--", label="mu")
            axes[1, 0].set(xlabel="t [s]", ylabel="F_z (1 ms average) [N]")
            axes[1, 1].set(xlabel="t [s]", ylabel="|F_x| / F_z")
            axes[1, 0].legend()
            axes[1, 1].legend()
        return fig
