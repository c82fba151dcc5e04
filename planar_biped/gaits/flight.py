"""The flight phase of running: its NLP side and its sampling side.

In flight the joints follow degree-3 Bézier curves in s_f = t / T_f, the centre of mass is
ballistic and the angular momentum about it constant, which gives the pitch
(:class:`~planar_biped.hzd.zero_dynamics.FlightZeroDynamics`). NLP side
(:func:`flight_terms`): the pitch by quadrature of its rate, the feet above the ground, the
electric energy through slacks, and the touchdown state. Sampling side
(:func:`flight_samples`, :func:`flight_checks`): the pitch integrated in time and the phase
sampled with the same formulas, then re-checked densely.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import casadi as ca
import numpy as np
from scipy.integrate import solve_ivp

from planar_biped.gaits.nlp import NLP
from planar_biped.gaits.stance import (
    HEIGHT_TOLERANCE,
    ImposedLimits,
    LimitRows,
    constrain_efforts,
    limit_checks,
)
from planar_biped.hzd.quadrature import Quadrature
from planar_biped.hzd.zero_dynamics import FlightZeroDynamics
from planar_biped.model.functions import named
from planar_biped.model.robot import Robot
from planar_biped.model.scales import Scales

if TYPE_CHECKING:
    from planar_biped.hzd.orbits import RunningOrbit


@dataclass
class FlightTerms:
    """What the rest of the running NLP needs from the flight phase."""

    q_touchdown: ca.SX  # (7,) configuration at touchdown
    v_touchdown: ca.SX  # (7,) velocity just before touchdown
    foot1_touchdown: ca.SX  # (2,) [m] the landing foot
    energy_rate: ca.SX  # 4 x N_f [J] electric energy per unit s_f at the nodes
    work: ca.SX  # [J] electric energy of the flight (through the slacks)


def flight_terms(
    nlp: NLP,
    fz: FlightZeroDynamics,
    Qf: Quadrature,
    sigma_f: ca.SX,
    *,
    alpha_f: ca.SX,
    T_f: ca.SX,
    q_lo: ca.SX,
    com_lo: ca.SX,
    vcom_lo: ca.SX,
    L_com: ca.SX,
    c_P: ca.SX,
    limits: ImposedLimits | LimitRows | None = None,
) -> FlightTerms:
    """Adds the flight constraints to ``nlp``: both feet above the ground at the nodes and at
    touchdown, foot 1 on the ground at T_f, the URDF's effort limits at the nodes (into
    ``limits``; None: not imposed, only checked densely), slacks >= electric power (eq. 6)."""
    rates = ca.vertcat(*[fz.pitch_rate(float(s), alpha_f, T_f, L_com) for s in Qf.nodes])
    pitch_nodes = q_lo[2] + T_f * (ca.DM(Qf.cumulative) @ rates)
    pitch_td = q_lo[2] + T_f * ca.dot(ca.DM(Qf.weights), rates)
    units = Scales.of(fz.robot)  # every row in the robot's units (model.scales)
    energy_rate = []
    for k, s in enumerate(Qf.nodes):
        o = named(fz.node, float(s), alpha_f, T_f, pitch_nodes[k], com_lo, vcom_lo, L_com)
        power = o["u"] * o["v"][3:]
        energy_rate.append((c_P * o["u"] ** 2 + power) * T_f)  # [J] per unit s_f
        nlp.constrain("feet above ground in flight", o["foot0"][1], scale=units.length)
        nlp.constrain("feet above ground in flight", o["foot1"][1], scale=units.length)
        if limits is not None:
            constrain_efforts(limits, fz.robot, o["u"])
    energy_rate = ca.horzcat(*energy_rate)
    nlp.constrain("flight slack >= electric power", sigma_f - energy_rate, scale=units.energy)
    td = named(fz.node, 1.0, alpha_f, T_f, pitch_td, com_lo, vcom_lo, L_com)
    nlp.constrain("foot 1 touches down at T_f", td["foot1"][1], 0.0, 0.0, scale=units.length)
    nlp.constrain("feet above ground in flight", td["foot0"][1], scale=units.length)
    work = ca.sum1(sigma_f) @ ca.DM(Qf.weights)
    return FlightTerms(td["q"], td["v"], td["foot1"], energy_rate, work)


# ---- sampling side ----------------------------------------------------------------
def flight_samples(fz: FlightZeroDynamics, orbit: RunningOrbit, q_lo, com0, vcom0, s):
    """q, v, a, u and both feet at flight phases s_f = t / T_f in [0, 1]."""
    T, L_c, alpha_f = orbit.flight_duration, orbit.L_com, orbit.alpha_flight

    def rate(_t: float, _y: np.ndarray) -> list[float]:
        return [T * float(fz.pitch_rate(_t, alpha_f, T, L_c))]

    pitch = solve_ivp(
        rate, (0.0, 1.0), [q_lo[2]], method="DOP853", rtol=1e-12, atol=1e-12, dense_output=True
    ).sol(s)[0]
    n = len(s)
    out = fz.node.map(n)(
        s[None, :],
        np.tile(alpha_f, (1, n)),
        T,
        pitch[None, :],
        np.asarray(com0)[:, None],
        np.asarray(vcom0)[:, None],
        L_c,
    )
    o = {k: np.asarray(v).T for k, v in zip(fz.node.name_out(), out, strict=True)}
    return {
        "q": o["q"],
        "v": o["v"],
        "a": o["a"],
        "u": o["u"],
        "F": np.zeros((n, 2)),
        "foot0": o["foot0"],
        "swing": o["foot1"],
    }


def flight_checks(flight: dict, robot: Robot | None = None) -> list[str]:
    """The dense check of a sampled flight: both feet above the ground, foot 1 down at the end,
    and (given the ``robot``) the URDF's joint position and effort limits."""
    reasons = [] if robot is None else limit_checks(robot, flight["q"], flight["u"])
    lowest = min(flight["foot0"][1:, 1].min(), flight["swing"][:-1, 1].min())
    if -lowest > HEIGHT_TOLERANCE:
        reasons.append(f"dense check: a foot {-lowest:.3g} m below the ground in flight")
    if abs(flight["swing"][-1, 1]) > HEIGHT_TOLERANCE:
        reasons.append("dense check: foot 1 is not on the ground at touchdown")
    return reasons
