"""What a gait file's ``parameters`` must hold before anything evaluates them.

The fields are those of the orbit (:mod:`planar_biped.hzd.orbits`): Bézier points ``alpha``
(4 x (degree + 1), [rad]), ``theta_plus`` < ``theta_minus`` (the phase variable at the step's
start and the stance's end, [rad]), momenta [kg m^2/s], ``delta``, and for running
``alpha_flight`` and ``flight_duration`` [s]. :func:`check_parameters` refuses, in one line
naming the field, what no optimization writes and what would make the orbit's evaluation fail
or run away: a missing field (for a Bézier gait), a non-number, a NaN or an infinity, nested
or ragged Bézier points, a degree beyond :data:`MAX_DEGREE`, an angle beyond its stated bound,
and a flight that does not last or lasts beyond :data:`MAX_FLIGHT_DURATION`. Whether the
parameters rebuild the file's samples is the orbit check's question, not this one's.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any

from planar_biped.errors import GaitFileError
from planar_biped.hzd.orbits import ORBITS

MAX_PHASE_ANGLE = math.pi  # [rad] |theta+-|: the stance leg's angle from the vertical
MAX_JOINT_ANGLE = 2 * math.pi  # [rad] |a Bézier point|: a joint angle
MAX_DEGREE = 20  # Bézier degree, stance or flight (the --degree / --flight-degree maximum)
MAX_FLIGHT_DURATION = 10.0  # [s]
DEGREE_KEYS = {"alpha": "degree", "alpha_flight": "flight_degree"}


def check_parameters(gait: str, parameters: dict[str, Any]) -> None:
    """GaitFileError (one line naming the field) unless ``parameters`` can rebuild an orbit.

    Only a Bézier optimum (``method`` "bezier", the default) must hold every orbit field; a
    gait made otherwise (a collocation's fitted virtual constraints, a test's synthetic
    step: ``method`` names it) records only some, and those it records are checked.
    """
    bezier = parameters.get("method", "bezier") == "bezier"
    for f in dataclasses.fields(ORBITS[gait]):
        if f.name not in parameters:
            if bezier:
                raise GaitFileError(f"parameters lack {f.name!r}")
            continue
        raw = parameters[f.name]
        if f.name in DEGREE_KEYS:
            _check_points(f.name, raw, parameters.get(DEGREE_KEYS[f.name]) if bezier else None)
        else:
            _finite(f"parameters.{f.name}", raw)
    theta = [parameters.get(k) for k in ("theta_plus", "theta_minus")]
    for name, value in zip(("theta_plus", "theta_minus"), theta, strict=True):
        if value is not None and abs(value) > MAX_PHASE_ANGLE:
            raise GaitFileError(
                f"parameters.{name} is {value:g} rad, beyond ±{MAX_PHASE_ANGLE:.4g} rad (the "
                "stance leg's angle from the vertical)"
            )
    plus, minus = theta
    if plus is not None and minus is not None and not plus < minus:
        raise GaitFileError(
            f"parameters.theta_plus {plus:g} rad is not below theta_minus {minus:g} rad "
            "(the phase variable increases through the stance)"
        )
    flight = parameters.get("flight_duration")
    if gait == "running" and flight is not None and not 0 < flight <= MAX_FLIGHT_DURATION:
        raise GaitFileError(
            f"parameters.flight_duration is {flight:g} s; a flight lasts more than 0 and at "
            f"most {MAX_FLIGHT_DURATION:g} s"
        )


def _finite(where: str, value: Any) -> float:
    """``value`` if it is a finite number (not a bool, a list or a string), else GaitFileError."""
    if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value):
        raise GaitFileError(f"{where} must be a finite number, got {_short(value)}")
    return float(value)


def _short(value: Any) -> str:
    """``repr(value)``, cut to 40 characters (a file's value in a one-line message)."""
    if isinstance(value, int) and abs(value) >= 10**30:
        return "a huge integer"
    try:
        text = repr(value)
    except ValueError:  # an integer beyond Python's 4300 digits inside a list or a dict
        return f"a {type(value).__name__} too large to show"
    return text if len(text) <= 40 else text[:37] + "..."


def _check_points(name: str, raw: Any, degree: Any) -> None:
    """Bézier points: 4 rows of the same 2 .. MAX_DEGREE + 1 finite angles [rad] (as many as
    the recorded ``degree`` says, when it is given)."""
    rows_ok = isinstance(raw, list) and len(raw) == 4 and all(isinstance(r, list) for r in raw)
    columns = len(raw[0]) if rows_ok else 0
    if not rows_ok or not all(len(r) == columns for r in raw) or not 2 <= columns <= MAX_DEGREE + 1:
        raise GaitFileError(
            f"parameters.{name} must be 4 rows of 2 to {MAX_DEGREE + 1} Bézier points "
            f"(degree 1 to {MAX_DEGREE}) [rad]"
        )
    for k, row in enumerate(raw):
        for j, value in enumerate(row):
            angle = _finite(f"parameters.{name}[{k}][{j}]", value)
            if abs(angle) > MAX_JOINT_ANGLE:
                raise GaitFileError(
                    f"parameters.{name}[{k}][{j}] is {angle:g} rad, beyond ±2π (a joint angle)"
                )
    if degree is None:
        return
    if isinstance(degree, bool) or not isinstance(degree, int):
        raise GaitFileError(
            f"parameters.{DEGREE_KEYS[name]} must be an integer, got {_short(degree)}"
        )
    if degree != columns - 1:
        raise GaitFileError(
            f"parameters.{name} holds {columns} points per joint, not the "
            f"{DEGREE_KEYS[name]} {_short(degree)} + 1 the file records"
        )
