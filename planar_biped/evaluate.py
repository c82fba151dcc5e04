"""From an optimized orbit to a :class:`~planar_biped.gait.Gait`: dense samples and metrics.

The zero dynamics theta_dot = kappa1 L, L_dot = kappa2 (eq. 4) are integrated in time
(adaptive Runge-Kutta, tight tolerances) from the post-impact state to theta-, then the step
is sampled uniformly in time on the zero-dynamics manifold: q, v, a, u and F come from the
same formulas as the optimizer. The metrics (eqs. 6, 7) are recomputed from a dense sampling,
and the impact from Pinocchio; feasibility is re-checked on the dense samples, so a gait is
reported converged only when the solver converged *and* the dense check passes.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
from scipy.integrate import solve_ivp

from planar_biped.cost import energy_metrics, torque_metrics
from planar_biped.gait import Gait, Trajectory
from planar_biped.impact import walking_impact

if TYPE_CHECKING:
    from planar_biped.nlp import Solution
    from planar_biped.walking import WalkingOrbit, WalkingProblem

FILE_SAMPLES = 301
DENSE_SAMPLES = 4001
TOLERANCE = {
    "force": 1e-4,  # [m g] ground force and friction cone
    "height": 1e-4,  # [m] swing foot below the ground
    "speed": 1e-3,  # relative error of the average speed
}


def _zero_dynamics_in_time(problem: WalkingProblem, orbit: WalkingOrbit):
    """Integrate (theta, L) from (theta+, delta L-) until theta = theta-; dense output."""
    zd, alpha = problem.zd, orbit.alpha
    th_p, th_m = orbit.theta_plus, orbit.theta_minus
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
    t_max = 20.0 * abs(span) / max(kappas(th_p)[0] * orbit.delta * orbit.L_minus, 1e-6)
    sol = solve_ivp(
        rhs, (0.0, t_max), [th_p, orbit.delta * orbit.L_minus], method="DOP853",
        rtol=1e-11, atol=1e-11, events=reached, dense_output=True,
    )  # fmt: skip
    if sol.status != 1:
        return None, sol
    return float(sol.t_events[0][0]), sol


def _samples(problem: WalkingProblem, orbit: WalkingOrbit, ode, times: np.ndarray):
    """q, v, a, u, F, swing foot on the manifold at the given times."""
    zd = problem.zd
    y = ode.sol(times)
    theta, L = y[0], y[1]
    span = orbit.theta_minus - orbit.theta_plus
    s = np.clip((theta - orbit.theta_plus) / span, 0.0, 1.0)
    s[-1] = 1.0 if np.isclose(times[-1], ode.t[-1]) else s[-1]
    n = len(times)
    unit = zd.unit.map(n)(s[None, :], np.tile(orbit.alpha, (1, n)), orbit.theta_plus,
                          orbit.theta_minus)  # fmt: skip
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
        "theta_dot": th_dot,
    }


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
    robot = problem.robot
    m, g = robot.mass, robot.gravity_acceleration
    reasons: list[str] = []
    if not solution.converged:
        reasons.append(f"IPOPT: {solution.status} (worst: {solution.worst_constraint}, "
                       f"{solution.max_violation:.2e})")  # fmt: skip
    duration, ode = _zero_dynamics_in_time(problem, orbit)
    if duration is None:
        raise_reason = "the zero dynamics do not reach theta- (theta_dot vanishes)"
        reasons.append(raise_reason)
        duration = float(ode.t[-1])
    dense = _samples(problem, orbit, ode, np.linspace(0.0, duration, DENSE_SAMPLES))
    file = _samples(problem, orbit, ode, np.linspace(0.0, duration, FILE_SAMPLES))
    q_end, v_end = dense["q"][-1], dense["v"][-1]
    step_length = float(robot.foot_position(q_end, 1)[0] - robot.foot_position(q_end, 0)[0])
    weight_length = m * g * step_length
    hits = walking_impact(robot, q_end, v_end)
    e_minus = robot.kinetic_energy(q_end, v_end)
    e_plus = robot.kinetic_energy(q_end, hits.v_plus)
    L_minus = robot.angular_momentum(q_end, v_end, robot.foot_position(q_end, 0))
    L_plus = robot.angular_momentum(q_end, hits.v_plus, robot.foot_position(q_end, 1))
    joint_rates = dense["v"][:, 3:]
    metrics = energy_metrics(np.linspace(0.0, duration, DENSE_SAMPLES), dense["u"],
                             joint_rates, c_P=c_P, weight_times_length=weight_length)  # fmt: skip
    hips = [leg.hip_index - 3 for leg in robot.legs]
    knees = [leg.knee_index - 3 for leg in robot.legs]
    metrics.update(torque_metrics(dense["u"], hips, knees))
    metrics.update(
        w_imp=(e_minus - e_plus) / weight_length,
        delta=L_plus / L_minus,
        step_length=step_length,
        step_duration=duration,
        step_frequency=1.0 / duration,
        stance_duration=duration,
        flight_duration=0.0,
    )
    # dense feasibility (the optimizer only saw quadrature nodes)
    F = dense["F"] / (m * g)
    interior = (dense["s"] > 1e-3) & (dense["s"] < 1 - 1e-3)
    if not interior.any():  # a degenerate orbit: check every sample
        interior[:] = True
    clearance = problem.swing_clearance * 4 * dense["s"] * (1 - dense["s"])
    checks = {
        "ground force F_z < 0": -F[:, 1].min(),
        "friction cone": -(mu * F[:, 1] - np.abs(F[:, 0])).min(),
        "swing foot below the ground": -(dense["swing"][interior, 1]).min(),
    }
    for name, value in checks.items():
        limit = TOLERANCE["height"] if "foot" in name else TOLERANCE["force"]
        if value > limit:
            reasons.append(f"dense check: {name} by {value:.3g}")
    min_clearance = float((dense["swing"][interior, 1] - clearance[interior]).min())
    for leg in robot.legs:
        worst_knee = float((leg.knee_sign * dense["q"][:, leg.knee_index]).min())
        if worst_knee < -1e-6:
            reasons.append(f"dense check: knee {leg.knee} hyperextended by {-worst_knee:.3g} rad")
    if not hits.admissible:
        reasons.append("impact not admissible (Lambda_z <= 0 or the released foot stays down)")
    speed_error = abs(step_length / duration - speed) / speed
    if speed_error > TOLERANCE["speed"]:
        reasons.append(f"average speed {step_length / duration:.4f} m/s differs from {speed}")
    if not 0.0 < metrics["delta"] < 1.0:
        reasons.append(f"delta = {metrics['delta']:.4f} is not in (0, 1)")

    out = problem.outputs(solution.x, [speed, c_P, mu])
    cot_quadrature = float(out[8])
    t = np.linspace(0.0, duration, FILE_SAMPLES)
    legs = robot.legs
    trajectory = Trajectory(
        coordinates=robot.coordinates,
        legs=((legs[0].hip, legs[0].knee), (legs[1].hip, legs[1].knee)),
        feet=(legs[0].foot, legs[1].foot),
        t=t,
        phase=("stance",) * FILE_SAMPLES,
        q=file["q"],
        v=file["v"],
        a=file["a"],
        u=file["u"],
        grf=file["F"],
    )
    converged = not reasons
    return Gait(
        gait="walking",
        speed=float(speed),
        c_P=float(c_P),
        mu=float(mu),
        converged=converged,
        robot={
            "name": robot.name,
            "urdf": urdf_given or robot.name,
            "urdf_sha256": robot.urdf_sha256,
            "mass": m,
        },
        metrics=metrics,
        parameters={
            **orbit.to_dict(),
            "degree": problem.degree,
            "nodes": problem.quadrature.size,
        },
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
            "min_swing_clearance_margin": min_clearance,
            "reasons": reasons,
        },
    )
