"""The flight phase of running: its NLP rows and its sampling.

In flight the joints follow Bézier curves of the flight degree (the paper's 3) in
s_f = t / T_f in [0, 1], the centre of mass is ballistic (world frame, x forward, z up, m)
and the angular momentum about it L_c [kg m^2/s] constant, which gives the pitch
(:class:`~planar_biped.hzd.zero_dynamics.FlightZeroDynamics`). NLP rows
(:func:`flight_terms`): one call of the compiled :func:`flight_kernel` per Gauss node, the
pitch by quadrature of its rate, the feet above the ground, the electric energy (eq. 6)
through slacks, and the touchdown state. Sampling side (:func:`flight_samples`,
:func:`flight_checks`): the pitch by quadrature of its rate and the phase sampled with the
same formulas, then re-checked densely.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass
from typing import TYPE_CHECKING

import casadi as ca
import numpy as np

from planar_biped.gaits.limits import (
    Limits,
    constrain_efforts,
    constrain_torque_rates,
    limit_checks,
)
from planar_biped.gaits.stance import HEIGHT_TOLERANCE
from planar_biped.hzd.bezier import bezier
from planar_biped.hzd.clock import cumulative_simpson, hermite
from planar_biped.hzd.quadrature import Quadrature
from planar_biped.hzd.zero_dynamics import FlightZeroDynamics
from planar_biped.model.functions import at_samples, named
from planar_biped.model.robot import Robot
from planar_biped.model.scales import Scales
from planar_biped.nlp.compiled import compiled_function
from planar_biped.nlp.kernel_form import NodeKernel
from planar_biped.nlp.program import NLP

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


# ---- NLP side: the kernel (nlp.kernel_form) -------------------------------------------
FLIGHT_ROWS = ["flight slack >= electric power"] * 4
# the kernel's terms: pitch rate, u (4), electric energy per unit s_f (4), the feet from the
# centre of mass at zero pitch (2 + 2)
FLIGHT_RATE, FLIGHT_TORQUE, FLIGHT_ENERGY = 0, slice(1, 5), slice(5, 9)
FLIGHT_FOOT = (slice(9, 11), slice(11, 13))


def flight_kernel(fz: FlightZeroDynamics, braking: float = 0.0) -> NodeKernel:
    """The flight at one quadrature node as a kernel K(u, p) (nlp.kernel_form).

    u = (qb (4), dqb/ds (4), d2qb/ds2 (4), T_f, L_c, sigma_f (4)), p = (s_f, c_P). In flight
    the torques, the pitch rate and the feet relative to the centre of mass do not depend on
    the pitch or on where the centre of mass is (a free body in a uniform field), so the
    kernel evaluates them at zero pitch with the centre of mass at rest at the origin.
    Rows: sigma_f >= the electric energy per unit s_f (eq. 6), in the robot's units (with a
    ``braking`` cost k > 0 also sigma_f >= -k x that energy, as in the stance). Terms:
    the pitch rate [rad/s], u (4) [N m], the energy per unit s_f (4) [J], both feet from the
    centre of mass at zero pitch (x, z) [m].
    """
    units = Scales.of(fz.robot)
    u_in, p = ca.SX.sym("u", 18), ca.SX.sym("p", 2)
    qb, dh, ddh, T, L_c, sigma = u_in[0:4], u_in[4:8], u_in[8:12], u_in[12], u_in[13], u_in[14:]
    zero = ca.DM.zeros(2)
    o = named(fz.core, p[0], qb, dh, ddh, T, 0.0, zero, zero, L_c)
    energy = (p[1] * o["u"] ** 2 + o["u"] * o["v"][3:]) * T  # [J] per unit s_f
    feet = named(fz.functions.kinematics, ca.vertcat(0, 0, 0, qb))
    relative = [feet[f] - feet["com"] for f in ("foot0", "foot1")]
    rows = (sigma - energy) / units.energy
    names = list(FLIGHT_ROWS)
    if braking > 0:
        rows = ca.vertcat(rows, (sigma + braking * energy) / units.energy)
        names += ["flight slack >= braking_cost x braking power"] * 4
    terms = ca.vertcat(o["pitch_rate"], o["u"], energy, *relative)
    n = len(names)
    return NodeKernel.of(
        "flight_node", u_in, p, rows, terms, names, np.zeros(n), np.full(n, np.inf)
    )


def _rotated(pitch, offset):
    """A body-fixed (x, z) offset [m] at zero pitch, rotated to ``pitch`` [rad] (about +y)."""
    c, s = ca.cos(pitch), ca.sin(pitch)
    return ca.vertcat(c * offset[0] + s * offset[1], -s * offset[0] + c * offset[1])


def flight_terms(
    nlp: NLP,
    fz: FlightZeroDynamics,
    kernel: NodeKernel,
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
    limits: Limits | None = None,
    max_torque_rate: float | None = None,
) -> FlightTerms:
    """Adds the flight's rows to ``nlp``: one kernel call per node (``alpha_f``, ``T_f`` [s]
    and ``L_com`` [kg m^2/s] linear in the variables: lifted), both feet above the ground at
    the nodes and at touchdown (the pitch, the integral of the kernels' pitch rates, and the
    ballistic centre of mass from ``com_lo``, ``vcom_lo`` at lift-off place them), foot 1 on
    the ground at T_f, the URDF's effort limits at the nodes (into ``limits``; None: not
    imposed, only checked densely; with ``max_torque_rate`` [N m/s] the torque rate between
    neighbouring nodes too), slacks >= electric power (eq. 6)."""
    units = Scales.of(fz.robot)
    g_vec = ca.DM([0.0, -fz.robot.gravity_acceleration])
    terms = []
    for s, sigma in zip(Qf.nodes, ca.horzsplit(sigma_f), strict=True):
        u = ca.vertcat(*bezier(alpha_f, float(s)), T_f, L_com, sigma)
        terms.append(nlp.node(kernel, u, ca.vertcat(float(s), c_P)))
    rates = ca.vertcat(*[t[FLIGHT_RATE] for t in terms])
    pitch = q_lo[2] + T_f * (ca.DM(Qf.cumulative) @ rates)
    for k, (s, t) in enumerate(zip(Qf.nodes, terms, strict=True)):
        time = float(s) * T_f
        com = com_lo + vcom_lo * time + 0.5 * g_vec * time**2
        for foot in FLIGHT_FOOT:
            height = com[1] + _rotated(pitch[k], t[foot])[1]
            nlp.constrain("feet above ground in flight", height, scale=units.length)
        if limits is not None:
            constrain_efforts(limits, fz.robot, t[FLIGHT_TORQUE])
    if limits is not None and max_torque_rate is not None:
        s_f = [float(x) for x in Qf.nodes]
        steps = [T_f * (b - a) for a, b in itertools.pairwise(s_f)]
        constrain_torque_rates(limits, [t[FLIGHT_TORQUE] for t in terms], steps, max_torque_rate)
    pitch_td = q_lo[2] + T_f * ca.dot(ca.DM(Qf.weights), rates)
    td = named(fz.node, 1.0, alpha_f, T_f, pitch_td, com_lo, vcom_lo, L_com)
    nlp.constrain("foot 1 touches down at T_f", td["foot1"][1], 0.0, 0.0, scale=units.length)
    nlp.constrain("feet above ground in flight", td["foot0"][1], scale=units.length)
    work = ca.sum1(sigma_f) @ ca.DM(Qf.weights)
    energy_rate = ca.horzcat(*[t[FLIGHT_ENERGY] for t in terms])
    return FlightTerms(td["q"], td["v"], td["foot1"], energy_rate, work)


# ---- sampling side ----------------------------------------------------------------
PITCH_PHASES = 1001  # phases of the pitch's quadrature in flight (2 M + 1)


def flight_samples(fz: FlightZeroDynamics, orbit: RunningOrbit, q_lo, com0, vcom0, s):
    """q, v, a, u and both feet at flight phases s_f = t / T_f in [0, 1]; the pitch is the
    integral of its rate (L_c constant), by Simpson on :data:`PITCH_PHASES` phases."""
    T, L_c, alpha_f = orbit.flight_duration, orbit.L_com, orbit.alpha_flight

    grid = np.linspace(0.0, 1.0, PITCH_PHASES)
    m = len(grid)
    rates = at_samples(compiled_function(fz.pitch_rate), m, grid[None, :], alpha_f, T, L_c)
    rate = T * next(iter(rates.values())).ravel()  # d pitch / d s_f [rad]
    pitch_grid = q_lo[2] + cumulative_simpson(rate, 1.0 / (m - 1))
    pitch = hermite(grid, pitch_grid, rate, np.asarray(s, dtype=float))
    n = len(s)
    out = at_samples(
        compiled_function(fz.node), n, s[None, :], alpha_f, T, pitch[None, :], com0, vcom0, L_c
    )
    o = {k: v.T for k, v in out.items()}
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
