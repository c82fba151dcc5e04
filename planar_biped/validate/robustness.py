"""Robustness of a gait in MuJoCo: the cases of a robustness study, one at a time.

Each case varies one thing from the nominal run (:func:`~planar_biped.validate.api.
validate_gait` at the default contact and epsilon): a torque delay [s], a horizontal push
[N s] on the trunk at mid-stance of step ``push_step``, a trunk-mass error (factor on its
mass and inertia), sensor noise (standard deviation on q [m, rad]; ten times it on v
[m/s, rad/s]), the controller's epsilon [s] with the push of ``RECOVERY_PUSH`` N s, or a
torque delay [s] that the controller compensates (it computes each torque at the state its
nominal model predicts one delay ahead: a variant, not the paper's controller). A
push's *recovery* is the number of steps after it until every later step's duration is
within ``RECOVERED`` of the unperturbed run's at the same epsilon. Each epsilon also gets
the Pinocchio closed loop's dominant Poincaré |eigenvalue| and how many steps
:func:`planar_biped.sim.closed_loop.simulate` survives started exactly on the orbit: an
unstable orbit (|lambda| > 1) passes that test, since nothing pushes it off.

:func:`run_case` is picklable (a worker process or a Dask worker runs it) and returns a
JSON-able record; :mod:`.campaign` runs them and turns records into the table and figures.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from planar_biped.gait import Gait
from planar_biped.validate.api import DEFAULT_EPSILON, validate_gait
from planar_biped.validate.model import ContactSettings
from planar_biped.validate.run import Push

DELAYS = (1e-3, 2e-3, 3e-3, 5e-3, 10e-3, 20e-3)  # [s]
COMPENSATED_DELAYS = (10e-3, 20e-3, 30e-3)  # [s] with the controller's delay compensation
PUSHES = (-20.0, -10.0, -5.0, 5.0, 10.0, 20.0)  # [N s], + forward
MASS_SCALES = (0.9, 0.95, 1.05, 1.1)  # trunk mass and inertia factors
NOISES = (1e-4, 1e-3)  # [m, rad] on q; ten times it [m/s, rad/s] on v
EPSILONS = (0.02, 0.03, 0.05, 0.07, 0.1)  # [s], each with the recovery push
RECOVERY_PUSH = 10.0  # [N s] the push of the epsilon cases
RECOVERED = 0.005  # [relative] step duration back within this of the unperturbed run's
UNITS = {
    "nominal": "",
    "delay": "s",
    "push": "N s",
    "mass": "x trunk",
    "noise": "rad",
    "epsilon": "s",
    "compensated delay": "s",
}


@dataclass(frozen=True)
class Case:
    """One case of a study (picklable): ``kind`` and ``value`` (see ``UNITS``), the gait as
    its file dict, ``steps`` asked, the contact, the push step; ``kind`` "poincare" is the
    Pinocchio closed loop at epsilon ``value``, "baseline" MuJoCo at epsilon ``value``
    without a push (the reference of that epsilon's recovery)."""

    kind: str
    value: float
    gait: dict
    steps: int
    contact: ContactSettings
    push_step: int = 5

    @property
    def name(self) -> str:
        """A file name stem: ``delay_0.005``."""
        return f"{self.kind.replace(' ', '_')}_{self.value:g}"


def cases(gait: Gait, *, steps: int, contact: ContactSettings, push_step: int) -> list[Case]:
    """Every case of the study of ``gait``, the nominal run first."""
    d = gait.to_dict()
    spec = [("nominal", 0.0)]
    spec += [("delay", x) for x in DELAYS] + [("push", x) for x in PUSHES]
    spec += [("mass", x) for x in MASS_SCALES] + [("noise", x) for x in NOISES]
    spec += [("epsilon", x) for x in EPSILONS]
    spec += [("baseline", x) for x in EPSILONS if x != DEFAULT_EPSILON]
    spec += [("poincare", x) for x in EPSILONS]
    spec += [("compensated delay", x) for x in COMPENSATED_DELAYS]
    return [Case(k, float(v), d, steps, contact, push_step) for k, v in spec]


def _options(case: Case) -> dict[str, Any]:
    kind, value = case.kind, case.value
    if kind == "delay":
        return {"delay": value}
    if kind == "compensated delay":
        return {"delay": value, "compensate": True}
    if kind == "push":
        return {"push": Push(impulse=value, step=case.push_step)}
    if kind == "mass":
        return {"mass_scale": value}
    if kind == "noise":
        return {"noise": (value, 10.0 * value)}
    if kind == "epsilon":
        return {"epsilon": value, "push": Push(impulse=RECOVERY_PUSH, step=case.push_step)}
    if kind == "baseline":
        return {"epsilon": value}
    return {}


def run_case(case: Case) -> dict[str, Any]:
    """Run one case; a JSON-able record: kind, value, survived, requested, verdict,
    failure, problems, speed and period deviations (relative), the step durations [s]; for
    "poincare" the dominant |eigenvalue| and the steps survived on the orbit."""
    gait = Gait.from_dict(case.gait)
    record: dict[str, Any] = {"kind": case.kind, "value": case.value, "requested": case.steps}
    if case.kind == "poincare":
        return {**record, **_pinocchio(gait, case.value, case.steps)}
    report = validate_gait(gait, steps=case.steps, contact=case.contact, **_options(case))
    dev = report.deviations() if report.steps else {"speed": None, "period": None}
    return {
        **record,
        "survived": report.survived,
        "verdict": report.verdict,
        "failure": report.failure,
        "problems": report.problems(),
        "speed_deviation": dev["speed"],
        "period_deviation": dev["period"],
        "durations": [s.duration for s in report.steps],
    }


def _pinocchio(gait: Gait, epsilon: float, steps: int) -> dict[str, Any]:
    """The dominant |eigenvalue| of the Pinocchio closed loop's Poincaré map at epsilon [s]
    and the steps it survives from exactly on the orbit."""
    from planar_biped.sim.closed_loop import simulate
    from planar_biped.sim.controller import PDGains

    result = simulate(gait, steps=steps, gains=PDGains.critically_damped(epsilon))
    lam = None if result.eigenvalues is None else float(np.abs(result.eigenvalues).max())
    return {"eigenvalue": lam, "on_orbit": len(result.steps), "failure": result.failure}


def recovery(
    durations: list[float], reference: list[float], push_step: int, requested: int
) -> int | None:
    """Steps after the push (at step ``push_step``, 1-based) until every later step's
    duration is within ``RECOVERED`` of ``reference``'s; None if never, or if either run
    fell before its ``requested`` steps."""
    n = requested
    if len(durations) < n or len(reference) < n:
        return None
    d, b = np.array(durations[:n]), np.array(reference[:n])
    off = np.abs(d / b - 1.0) > RECOVERED
    off[: push_step - 1] = False
    if not off.any():
        return 0
    last = int(np.flatnonzero(off).max()) + 1  # 1-based step still off
    return None if last >= n else last - (push_step - 1)


def decay(
    durations: list[float], reference: list[float], push_step: int, requested: int
) -> float | None:
    """The measured contraction of a push's effect a step: the geometric mean of
    |d_(k+1)| / |d_k| over the steps after the pushed one, d_k = duration_k / reference_k - 1
    (to set beside the dominant Poincaré |eigenvalue|); None if either run fell or the push
    left no measurable trace (|d| below 1e-6 right after it)."""
    if len(durations) < requested or len(reference) < requested or push_step >= requested:
        return None
    d = np.abs(np.array(durations[:requested]) / np.array(reference[:requested]) - 1.0)
    d = d[push_step:]  # from the step after the pushed one
    if len(d) < 2 or d[0] < 1e-6 or d[-1] <= 0.0:
        return None
    return float((d[-1] / d[0]) ** (1.0 / (len(d) - 1)))


def extrapolated_recovery(
    durations: list[float], reference: list[float], push_step: int, requested: int
) -> float | None:
    """Steps after the push until the step-duration deviation is within ``RECOVERED``,
    extrapolated from the first step after it at the measured :func:`decay` (for a run too
    short to see it); None if there is no decay below 1."""
    rate = decay(durations, reference, push_step, requested)
    if rate is None or not rate < 1.0:
        return None
    d0 = abs(durations[push_step] / reference[push_step] - 1.0)
    return 1.0 + max(0.0, math.log(d0 / RECOVERED) / math.log(1.0 / rate))
