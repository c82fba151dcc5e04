"""Hybrid zero dynamics of the stance phase and the touchdown impact, as CasADi functions.

Stance (paper section 2.3, eq. 4): leg 0 is the stance leg, its foot pinned at the world
origin. The phase variable is the virtual stance-leg angle

    theta = pitch + hip_0 + knee_0 / 2          (rotations about +y, [rad]),

the angle from the vertical of the line foot -> hip for equal thigh and shank (and close to
it otherwise). It is linear in q, increases as the hip passes over the foot, and is absolute:
rotating the whole robot about the foot changes theta and nothing else, so the kinetic energy
does not depend on it and its conjugate momentum is the angular momentum L about the stance
foot. On the zero dynamics the joints follow the virtual constraints q_b = h_d(alpha, s),
s = (theta - theta+) / (theta- - theta+), and

    theta_dot = kappa1(theta) L,   L_dot = kappa2(theta) = m g (x_com - x_foot),

with 1/kappa1 the angular momentum about the foot per unit theta_dot. Everything here is
evaluated on the 7-DOF free model with the foot's 2-row constraint (the symbolic mirror of
Pinocchio, :mod:`planar_biped.model.functions`), so the same formulas serve the optimizer (exact
derivatives) and the dense evaluation of a gait.
"""

from __future__ import annotations

import casadi as ca
import numpy as np

from planar_biped.hzd.bezier import bezier
from planar_biped.hzd.phase import phase_weights
from planar_biped.model.functions import RobotFunctions, merged

UNIT_OUTPUTS = ["q", "v_dir", "a_g", "a_v", "u_g", "u_v", "F_g", "F_v", "kappa1", "kappa2",
                "swing_foot"]  # fmt: skip


class StanceZeroDynamics:
    """The stance-phase zero dynamics of Bézier virtual constraints of a given degree.

    On the zero-dynamics manifold everything is affine in theta_dot^2: with
    v = v_dir theta_dot, the acceleration, torques and ground force are
    ``x = x_g + x_v theta_dot^2`` (gravity part and velocity part). ``unit(s, alpha,
    theta_plus, theta_minus)`` returns q (7), v_dir (7), (a_g, a_v) (7), (u_g, u_v) (4) [N m],
    (F_g, F_v) (2) [N] on the stance foot, kappa1 [1/(kg m^2)], kappa2 [N m] and the swing
    foot (x, z) [m]. ``node(s, alpha, theta_plus, theta_minus, theta_dot)`` combines them:
    q, v, a, u, F, kappa1, kappa2, swing foot, L [kg m^2/s] about the stance foot;
    ``kappas(s, alpha, theta_plus, theta_minus)`` kappa1 and kappa2 alone (the stance clock).
    ``alpha`` is the 4 x (degree + 1) array of Bézier control points of q_b (joints in q
    order); s = (theta - theta+) / (theta- - theta+).
    """

    def __init__(self, functions: RobotFunctions, degree: int = 6) -> None:
        if degree < 4:
            raise ValueError(f"stance Bézier degree must be at least 4, got {degree}")
        self.functions = functions
        self.robot = functions.robot
        self.degree = degree
        self.c_b = phase_weights(self.robot)
        s = ca.SX.sym("s")
        alpha = ca.SX.sym("alpha", 4, degree + 1)
        th_p, th_m, th_dot = ca.SX.sym("theta_plus"), ca.SX.sym("theta_minus"), ca.SX.sym("td")
        args = [s, alpha, th_p, th_m]
        names = ["s", "alpha", "theta_plus", "theta_minus"]
        unit = self._unit(*args)
        theta, span = ca.SX.sym("theta"), ca.SX.sym("span")
        qb, dh, ddh = ca.SX.sym("qb", 4), ca.SX.sym("dqb_ds", 4), ca.SX.sym("ddqb_ds2", 4)
        self.core = ca.Function(
            "stance_core",
            [theta, span, qb, dh, ddh],
            merged(self._core(theta, span, qb, dh, ddh)),
            ["theta", "span", "qb", "dqb_ds", "ddqb_ds2"],
            UNIT_OUTPUTS,
        )
        self.unit = ca.Function(
            "stance_unit",
            args,
            merged(unit),
            names,
            UNIT_OUTPUTS,
        )
        q, v_dir, a_g, a_v, u_g, u_v, F_g, F_v, k1, k2, foot1 = unit
        self.kappas = ca.Function("stance_kappas", args, merged([k1, k2]), names,
                                  ["kappa1", "kappa2"])  # fmt: skip
        td2 = th_dot**2
        self.node = ca.Function(
            "stance_node",
            [*args, th_dot],
            merged(
                [
                    q,
                    v_dir * th_dot,
                    a_g + td2 * a_v,
                    u_g + td2 * u_v,
                    F_g + td2 * F_v,
                    k1,
                    k2,
                    foot1,
                    th_dot / k1,
                ]
            ),
            [*names, "theta_dot"],
            ["q", "v", "a", "u", "F", "kappa1", "kappa2", "swing_foot", "L"],
        )

    def _unit(self, s, alpha, th_p, th_m):
        span = th_m - th_p
        return self._core(th_p + s * span, span, *bezier(alpha, s))

    def _core(self, theta, span, qb, dh, ddh):
        """The unit outputs at phase ``theta`` [rad] of a stance sweeping ``span`` [rad], the
        joints at qb [rad] with Bézier derivatives dqb/ds and d2qb/ds2 there (the per-node
        kernel of the NLP: everything configuration-dependent, affine in theta_dot^2)."""
        fn, c_b = self.functions, ca.DM(self.c_b)
        m, g = self.robot.mass, self.robot.gravity_acceleration
        pitch = theta - ca.dot(c_b, qb)
        foot0, _, _ = fn.kinematics(ca.vertcat(0, 0, pitch, qb))
        q = ca.vertcat(-foot0, pitch, qb)  # stance foot at the origin
        # velocity per unit theta_dot: joints h'/span, pitch keeps theta, base keeps the foot
        M, h_vel, J0, _, drift, _ = fn.dynamics(q, ca.SX.zeros(7))
        qb_dot = dh / span
        rest = ca.vertcat(1 - ca.dot(c_b, qb_dot), qb_dot)
        v_dir = ca.vertcat(-J0[:, 2:] @ rest, rest)
        _, h_unit, _, _, drift, _ = fn.dynamics(q, v_dir)
        gravity = h_vel  # h(q, 0)
        h_unit = h_unit - gravity  # Coriolis/centrifugal part per theta_dot^2
        # acceleration per theta_dot^2 with theta_ddot = 0 (joint h''/span^2, foot pinned)
        qb_acc = ddh / span**2
        rest_acc = ca.vertcat(-ca.dot(c_b, qb_acc), qb_acc)
        e = ca.vertcat(-J0[:, 2:] @ rest_acc - drift, rest_acc)
        # theta_ddot from the unactuated row: the rigid rotation about the stance foot
        w_rot = ca.vertcat(q[1], -q[0], 1, ca.SX.zeros(4))
        inertia = ca.dot(w_rot, M @ v_dir)  # angular momentum about the foot per theta_dot
        a_g = v_dir * (-ca.dot(w_rot, gravity) / inertia)
        a_v = v_dir * (-ca.dot(w_rot, M @ e + h_unit) / inertia) + e
        outputs = [q, v_dir, a_g, a_v]
        for accel, bias in ((a_g, gravity), (a_v, h_unit)):
            generalized = M @ accel + bias
            F = generalized[:2]  # the foot's Jacobian is I in the base translation columns
            outputs += [generalized[3:] - J0[:, 3:].T @ F, F]
        _, foot1, com = fn.kinematics(q)
        u_g, F_g, u_v, F_v = outputs[4], outputs[5], outputs[6], outputs[7]
        return (q, v_dir, a_g, a_v, u_g, u_v, F_g, F_v, 1 / inertia, m * g * com[0], foot1)

    def swap_joints(self) -> np.ndarray:
        """The 4x4 leg relabelling of the joint block q_b (with axis signs)."""
        return self.robot.swap_matrix[3:, 3:]


class FlightZeroDynamics:
    """The flight phase reduced to the ballistic centre of mass and the pitch.

    In flight the joints follow Bézier curves h_f(alpha_f, s_f) in s_f = t / T_f; the centre
    of mass is ballistic and the angular momentum L_c about it is constant, so the pitch rate
    follows from L_c = A_p(q_b) pitch_dot + A_b(q_b) . qb_dot (A does not depend on the pitch:
    a planar body's inertia about its centre of mass is invariant under rotation), and the
    pitch is its time integral. ``pitch_rate(s_f, alpha_f, T_f, L_c)`` gives pitch_dot
    [rad/s]; ``node(s_f, alpha_f, T_f, pitch, com0, vcom0, L_c)`` gives q, v, a (7 each), u (4)
    [N m], foot 0 and foot 1 (x, z) [m], with com0, vcom0 the (x, z) centre of mass position
    [m] and velocity [m/s] at lift-off (t = 0).
    """

    def __init__(self, functions: RobotFunctions, degree: int = 3) -> None:
        if degree < 3:
            raise ValueError(f"flight Bézier degree must be at least 3, got {degree}")
        self.functions = functions
        self.robot = functions.robot
        self.degree = degree
        s = ca.SX.sym("s_f")
        alpha = ca.SX.sym("alpha_f", 4, degree + 1)
        T, L_c, pitch = ca.SX.sym("T_f"), ca.SX.sym("L_c"), ca.SX.sym("pitch")
        com0, vcom0 = ca.SX.sym("com0", 2), ca.SX.sym("vcom0", 2)
        qb, dh, ddh = ca.SX.sym("qb", 4), ca.SX.sym("dqb_ds", 4), ca.SX.sym("ddqb_ds2", 4)
        core_in = [s, qb, dh, ddh, T, pitch, com0, vcom0, L_c]
        self.core = ca.Function(
            "flight_core",
            core_in,
            merged(self._core(*core_in)),
            ["s_f", "qb", "dqb_ds", "ddqb_ds2", "T_f", "pitch", "com0", "vcom0", "L_c"],
            ["q", "v", "a", "u", "foot0", "foot1", "pitch_rate"],
        )
        curves = bezier(alpha, s)
        rate = self._pitch_rate(curves[0], curves[1] / T, L_c)
        self.pitch_rate = ca.Function("pitch_rate", [s, alpha, T, L_c], merged([rate]))
        out = self.core(s, *curves, T, pitch, com0, vcom0, L_c)[:6]
        self.node = ca.Function(
            "flight_node",
            [s, alpha, T, pitch, com0, vcom0, L_c],
            merged(out),
            ["s_f", "alpha_f", "T_f", "pitch", "com0", "vcom0", "L_c"],
            ["q", "v", "a", "u", "foot0", "foot1"],
        )

    def _core(self, s, qb, dh, ddh, T, pitch, com0, vcom0, L_c):
        """The flight at s_f = t / T_f with the joints at qb [rad] and their Bézier derivatives
        in s_f: q, v, a (7), u (4) [N m], the feet (x, z) [m] and the pitch rate [rad/s]."""
        qb_dot, qb_acc = dh / T, ddh / T**2
        rate = self._pitch_rate(qb, qb_dot, L_c)
        fn = self.functions
        g_vec = ca.DM([0.0, -self.robot.gravity_acceleration])
        t = s * T
        com = com0 + vcom0 * t + 0.5 * g_vec * t**2
        vcom = vcom0 + g_vec * t
        _, _, c_rel = fn.kinematics(ca.vertcat(0, 0, pitch, qb))
        q = ca.vertcat(com - c_rel, pitch, qb)
        rest = ca.vertcat(rate, qb_dot)
        v_rest = ca.vertcat(0, 0, rest)
        vcom_rest, _ = fn.centroidal(q, v_rest)
        v = ca.vertcat(vcom - vcom_rest, rest)
        M, h, _, _, _, _ = fn.dynamics(q, v)
        a_base = ca.solve(M[:3, :3], -(M[:3, 3:] @ qb_acc + h[:3]))
        a = ca.vertcat(a_base, qb_acc)
        u = M[3:, :] @ a + h[3:]
        foot0, foot1, _ = fn.kinematics(q)
        return q, v, a, u, foot0, foot1, rate

    def _pitch_rate(self, qb, qb_dot, L_c):
        q = ca.vertcat(0, 0, 0, qb)
        v = ca.SX.sym("v", 7)
        _, L = self.functions.centroidal(q, v)
        A = ca.jacobian(L, v)  # L is linear in v
        A = ca.substitute(A, v, ca.DM.zeros(7))
        return (L_c - A[0, 3:] @ qb_dot) / A[0, 2]
