"""From an optimized orbit to a :class:`~planar_biped.gait.Gait`: dense samples and metrics.

Stance: the zero dynamics theta_dot = kappa1 L, L_dot = kappa2 (eq. 4) are integrated in time
(adaptive Runge-Kutta, tight tolerances) from the post-impact state to theta-, and the step
is sampled on the zero-dynamics manifold with the optimizer's own formulas. Flight (running):
the pitch is integrated from the conserved angular momentum, the centre of mass is
ballistic. The metrics (eqs. 6, 7) are recomputed from dense samples and the touchdown
impact from Pinocchio; feasibility is re-checked on the dense samples, so a gait is
reported converged only when the solver converged *and* the dense check passes.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
from scipy.integrate import solve_ivp

from planar_biped.cost import energy_metrics, torque_metrics
from planar_biped.gait import Gait, Trajectory
from planar_biped.impact import running_touchdown, walking_impact

if TYPE_CHECKING:
    from planar_biped.nlp import Solution
    from planar_biped.robot import Robot
    from planar_biped.running import RunningOrbit, RunningProblem
    from planar_biped.walking import WalkingOrbit, WalkingProblem
    from planar_biped.zero_dynamics import FlightZeroDynamics, StanceZeroDynamics

FILE_SAMPLES = 301
MIN_FLIGHT_SAMPLES = 50
DENSE_SAMPLES = 4001
FORCE_TOLERANCE = 1e-4  # [m g] ground force and friction cone
HEIGHT_TOLERANCE = 1e-4  # [m] a foot below the ground
SPEED_TOLERANCE = 1e-3  # relative error of the average speed


# ---- stance ---------------------------------------------------------------------------
def stance_in_time(zd: StanceZeroDynamics, alpha, th_p: float, th_m: float, L_plus: float):
    """Integrate (theta, L) from (theta+, L+) until theta = theta-: (duration or None, ode)."""
    span = th_m - th_p

    def kappas(theta: float) -> tuple[float, float]:
        out = zd.unit((theta - th_p) / span, alpha, th_p, th_m)
        return float(out[8]), float(out[9])

    def rhs(_t: float, y: np.ndarray) -> list[float]:
        k1, k2 = kappas(y[0])
        return [k1 * y[1], k2]

    def reached(_t: float, y: np.ndarray) -> float:
        return y[0] - th_m

    reached.terminal, reached.direction = True, 1
    t_max = 20.0 * abs(span) / max(kappas(th_p)[0] * L_plus, 1e-6)
    sol = solve_ivp(
        rhs,
        (0.0, t_max),
        [th_p, L_plus],
        method="DOP853",
        rtol=1e-11,
        atol=1e-11,
        events=reached,
        dense_output=True,
    )
    if sol.status != 1:
        return None, sol
    return float(sol.t_events[0][0]), sol


def stance_samples(zd: StanceZeroDynamics, alpha, th_p: float, th_m: float, ode, times):
    """q, v, a, u, F, swing foot on the stance manifold at the given times [s]."""
    theta, L = ode.sol(times)
    s = np.clip((theta - th_p) / (th_m - th_p), 0.0, 1.0)
    if np.isclose(times[-1], ode.t[-1]):
        s[-1] = 1.0
    n = len(times)
    unit = zd.unit.map(n)(s[None, :], np.tile(alpha, (1, n)), th_p, th_m)
    q, v_dir, a_g, a_v, u_g, u_v, F_g, F_v, k1, _, foot1 = (np.asarray(o) for o in unit)
    th_dot = k1.ravel() * L
    td2 = th_dot**2
    return {
        "s": s,
        "q": q.T,
        "v": (v_dir * th_dot).T,
        "a": (a_g + a_v * td2).T,
        "u": (u_g + u_v * td2).T,
        "F": (F_g + F_v * td2).T,
        "swing": foot1.T,
    }


# ---- flight ---------------------------------------------------------------------------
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
    q, v, a, u, foot0, foot1 = (np.asarray(o).T for o in out)
    return {"q": q, "v": v, "a": a, "u": u, "F": np.zeros((n, 2)), "foot0": foot0, "swing": foot1}


# ---- shared assembly --------------------------------------------------------------------
def _stance_checks(dense: dict, robot: Robot, mu: float, clearance: float, lift_off: bool):
    reasons = []
    weight = robot.mass * robot.gravity_acceleration
    F = dense["F"] / weight
    if -F[:, 1].min() > FORCE_TOLERANCE:
        reasons.append(f"dense check: ground force F_z < 0 by {-F[:, 1].min():.3g} m g")
    cone = mu * F[:, 1] - np.abs(F[:, 0])
    if lift_off:  # the cone closes at lift-off (F = 0): judge it relative to the load
        cone = cone[:-1]
    if -cone.min() > FORCE_TOLERANCE:
        reasons.append(f"dense check: friction cone by {-cone.min():.3g} m g")
    interior = (dense["s"] > 1e-3) & (dense["s"] < 1 - 1e-3)
    if not interior.any():  # a degenerate orbit: check every sample
        interior[:] = True
    if -(dense["swing"][interior, 1]).min() > HEIGHT_TOLERANCE:
        reasons.append("dense check: swing foot below the ground in stance")
    return reasons


def _knee_checks(robot: Robot, q: np.ndarray) -> list[str]:
    reasons = []
    for leg in robot.legs:
        worst = float((leg.knee_sign * q[:, leg.knee_index]).min())
        if worst < -1e-6:
            reasons.append(f"dense check: knee {leg.knee} hyperextended by {-worst:.3g} rad")
    return reasons


def _trajectory(robot: Robot, t, phase, parts: list[dict]) -> Trajectory:
    legs = robot.legs
    stack = {k: np.vstack([p[k] for p in parts]) for k in ("q", "v", "a", "u", "F")}
    return Trajectory(
        coordinates=robot.coordinates,
        legs=((legs[0].hip, legs[0].knee), (legs[1].hip, legs[1].knee)),
        feet=(legs[0].foot, legs[1].foot),
        t=t,
        phase=tuple(phase),
        q=stack["q"],
        v=stack["v"],
        a=stack["a"],
        u=stack["u"],
        grf=stack["F"],
    )


def _assemble(
    kind: str,
    problem,
    orbit,
    solution: Solution,
    *,
    speed,
    c_P,
    mu,
    urdf_given,
    reasons,
    metrics,
    trajectory,
    cot_quadrature,
) -> Gait:
    robot = problem.robot
    if not solution.converged:
        reasons.insert(
            0,
            f"IPOPT: {solution.status} (worst: {solution.worst_constraint}, "
            f"{solution.max_violation:.2e})",
        )
    speed_found = metrics["step_length"] / metrics["step_duration"]
    if abs(speed_found - speed) > SPEED_TOLERANCE * speed:
        reasons.append(f"average speed {speed_found:.4f} m/s differs from {speed}")
    if not 0.0 < metrics["delta"] < 1.0:
        reasons.append(f"delta = {metrics['delta']:.4f} is not in (0, 1)")
    reasons += _knee_checks(robot, trajectory.q)
    parameters = {**orbit.to_dict(), "degree": problem.degree, "nodes": problem.quadrature.size}
    if kind == "running":
        parameters.update(
            flight_degree=problem.flight_degree, flight_nodes=problem.flight_quadrature.size
        )
    return Gait(
        gait=kind,
        speed=float(speed),
        c_P=float(c_P),
        mu=float(mu),
        converged=not reasons,
        robot={
            "name": robot.name,
            "urdf": urdf_given or robot.name,
            "urdf_sha256": robot.urdf_sha256,
            "mass": robot.mass,
        },
        metrics=metrics,
        parameters=parameters,
        trajectory=trajectory,
        solver={
            "status": solution.status,
            "success": solution.converged,
            "iterations": solution.iterations,
            "wall_time": solution.wall_time,
            "max_violation": solution.max_violation,
            "worst_constraint": solution.worst_constraint,
            "cot_quadrature": cot_quadrature,
            "cot_quadrature_error": cot_quadrature - metrics["cot"],
            "reasons": reasons,
            "warm_start": solution.warm_start(),
        },
    )


def _impact_metrics(robot: Robot, q, v, hits, weight_length: float, L_minus: float) -> dict:
    e_minus = robot.kinetic_energy(q, v)
    e_plus = robot.kinetic_energy(q, hits.v_plus)
    L_plus = robot.angular_momentum(q, hits.v_plus, robot.foot_position(q, 1))
    return {"w_imp": (e_minus - e_plus) / weight_length, "delta": L_plus / L_minus}


def _torques(robot: Robot, u: np.ndarray) -> dict:
    hips = [leg.hip_index - 3 for leg in robot.legs]
    knees = [leg.knee_index - 3 for leg in robot.legs]
    return torque_metrics(u, hips, knees)


# ---- walking ----------------------------------------------------------------------------
def walking_gait(
    problem: WalkingProblem,
    orbit: WalkingOrbit,
    solution: Solution,
    *,
    speed: float,
    c_P: float,
    mu: float,
    urdf_given: str | None = None,
) -> Gait:
    """The sampled walking gait with its Table 1 metrics and an honest ``converged`` flag."""
    robot, zd = problem.robot, problem.zd
    args = (zd, orbit.alpha, orbit.theta_plus, orbit.theta_minus)
    reasons: list[str] = []
    duration, ode = stance_in_time(*args, orbit.delta * orbit.L_minus)
    if duration is None:
        reasons.append("the zero dynamics do not reach theta- (theta_dot vanishes)")
        duration = float(ode.t[-1])
    t_dense = np.linspace(0.0, duration, DENSE_SAMPLES)
    dense = stance_samples(*args, ode, t_dense)
    q_end, v_end = dense["q"][-1], dense["v"][-1]
    step_length = float(robot.foot_position(q_end, 1)[0] - robot.foot_position(q_end, 0)[0])
    weight_length = robot.mass * robot.gravity_acceleration * step_length
    hits = walking_impact(robot, q_end, v_end)
    if not hits.admissible:
        reasons.append("impact not admissible (Lambda_z <= 0 or the released foot stays down)")
    L_minus = robot.angular_momentum(q_end, v_end, robot.foot_position(q_end, 0))
    metrics = energy_metrics(
        t_dense, dense["u"], dense["v"][:, 3:], c_P=c_P, weight_times_length=weight_length
    )
    metrics.update(_torques(robot, dense["u"]))
    metrics.update(_impact_metrics(robot, q_end, v_end, hits, weight_length, L_minus))
    metrics.update(
        step_length=step_length,
        step_duration=duration,
        step_frequency=1.0 / duration,
        stance_duration=duration,
        flight_duration=0.0,
    )
    reasons += _stance_checks(dense, robot, mu, problem.swing_clearance, lift_off=False)
    t = np.linspace(0.0, duration, FILE_SAMPLES)
    file = stance_samples(*args, ode, t)
    trajectory = _trajectory(robot, t, ["stance"] * FILE_SAMPLES, [file])
    cot_quadrature = problem.output_values(solution.x, speed, c_P, mu)["cot"]
    return _assemble(
        "walking",
        problem,
        orbit,
        solution,
        speed=speed,
        c_P=c_P,
        mu=mu,
        urdf_given=urdf_given,
        reasons=reasons,
        metrics=metrics,
        trajectory=trajectory,
        cot_quadrature=cot_quadrature,
    )


# ---- running ----------------------------------------------------------------------------
def running_gait(
    problem: RunningProblem,
    orbit: RunningOrbit,
    solution: Solution,
    *,
    speed: float,
    c_P: float,
    mu: float,
    urdf_given: str | None = None,
) -> Gait:
    """The sampled running gait (stance then flight) with metrics and an honest flag."""
    robot, zd, fz = problem.robot, problem.zd, problem.fz
    args = (zd, orbit.alpha, orbit.theta_plus, orbit.theta_minus)
    reasons: list[str] = []
    T_s, ode = stance_in_time(*args, orbit.L_plus)
    if T_s is None:
        reasons.append("the stance zero dynamics do not reach theta- (theta_dot vanishes)")
        T_s = float(ode.t[-1])
    T_f = orbit.flight_duration
    t_stance = np.linspace(0.0, T_s, DENSE_SAMPLES)
    stance = stance_samples(*args, ode, t_stance)
    q_lo, v_lo = stance["q"][-1], stance["v"][-1]
    com0, vcom0 = robot.com(q_lo), robot.com_velocity(q_lo, v_lo)
    s_flight = np.linspace(0.0, 1.0, DENSE_SAMPLES // 2)
    flight = flight_samples(fz, orbit, q_lo, com0, vcom0, s_flight)
    q_td, v_td = flight["q"][-1], flight["v"][-1]
    step_length = float(robot.foot_position(q_td, 1)[0])  # the old stance foot is at x = 0
    weight_length = robot.mass * robot.gravity_acceleration * step_length
    hits = running_touchdown(robot, q_td, v_td)
    if not hits.admissible:
        reasons.append("touchdown impulse not admissible (Lambda_z <= 0)")
    L_minus = robot.angular_momentum(q_lo, v_lo, robot.foot_position(q_lo, 0))
    energy = [
        energy_metrics(t, p["u"], p["v"][:, 3:], c_P=c_P, weight_times_length=weight_length)
        for t, p in ((t_stance, stance), (s_flight * T_f, flight))
    ]
    metrics = {k: energy[0][k] + energy[1][k] for k in energy[0]}
    metrics.update(_torques(robot, np.vstack([stance["u"], flight["u"]])))
    metrics.update(_impact_metrics(robot, q_td, v_td, hits, weight_length, L_minus))
    duration = T_s + T_f
    metrics.update(
        step_length=step_length,
        step_duration=duration,
        step_frequency=1.0 / duration,
        stance_duration=T_s,
        flight_duration=T_f,
    )
    reasons += _stance_checks(stance, robot, mu, problem.swing_clearance, lift_off=True)
    weight = robot.mass * robot.gravity_acceleration
    if abs(stance["F"][-1, 1]) > FORCE_TOLERANCE * weight:
        reasons.append(f"dense check: F_z = {stance['F'][-1, 1]:.3g} N at lift-off, not 0")
    lowest = min(flight["foot0"][1:, 1].min(), flight["swing"][:-1, 1].min())
    if -lowest > HEIGHT_TOLERANCE:
        reasons.append(f"dense check: a foot {-lowest:.3g} m below the ground in flight")
    if abs(flight["swing"][-1, 1]) > HEIGHT_TOLERANCE:
        reasons.append("dense check: foot 1 is not on the ground at touchdown")
    # each phase sampled uniformly, stance up to lift-off, flight with at least
    # MIN_FLIGHT_SAMPLES samples after it (a short flight still resolves its derivatives)
    n_flight = max(MIN_FLIGHT_SAMPLES, round(FILE_SAMPLES * T_f / duration))
    t_stance_file = np.linspace(0.0, T_s, FILE_SAMPLES - n_flight)
    s_flight_file = np.linspace(0.0, 1.0, n_flight + 1)[1:]
    parts = [
        stance_samples(*args, ode, t_stance_file),
        flight_samples(fz, orbit, q_lo, com0, vcom0, s_flight_file),
    ]
    t = np.concatenate([t_stance_file, T_s + T_f * s_flight_file])
    phase = ["stance"] * len(t_stance_file) + ["flight"] * n_flight
    trajectory = _trajectory(robot, t, phase, parts)
    cot_quadrature = problem.output_values(solution.x, speed, c_P, mu)["cot"]
    gait = _assemble(
        "running",
        problem,
        orbit,
        solution,
        speed=speed,
        c_P=c_P,
        mu=mu,
        urdf_given=urdf_given,
        reasons=reasons,
        metrics=metrics,
        trajectory=trajectory,
        cot_quadrature=cot_quadrature,
    )
    if T_f <= 1.01 * problem.min_flight:  # honest: a run that would rather not fly
        gait.solver["notes"] = [
            f"the flight phase is at its lower bound ({problem.min_flight} s): the optimal "
            "run at this speed would rather not leave the ground"
        ]
    return gait
