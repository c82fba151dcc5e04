"""Input-output linearizing control of the virtual constraints (paper section 2.2, eqs. 1, 3).

Outputs y = q_b - h_d(s) (4 joints) with s = (theta - theta+) / (theta- - theta+) and
theta = c . q (the stance phase variable of :mod:`planar_biped.zero_dynamics`) in stance, or
s = t / T_f in flight. The constrained (stance) or free (flight) dynamics are affine in the
torques, a = a0 + A u, so y_ddot = H a + b is too, and

    u = (H A)^-1 (v - H a0 - b),      v = -K_p y - K_d y_dot     (eq. 3 plus the PD of Fig. 2)

is the computed-torque form of the controller on the mixed partial feedback linearized normal
form (eq. 1): y_ddot = v exactly. The PD gains default to K_p = 1/eps^2, K_d = 2/eps (a
critically damped error with time constant eps [s]).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from planar_biped.hzd.bezier import bezier
from planar_biped.model.dynamics import flight_affine, stance_affine
from planar_biped.model.robot import Robot


@dataclass(frozen=True)
class PDGains:
    """y_ddot = -kp y - kd y_dot, in [1/s^2] and [1/s]."""

    kp: float
    kd: float

    @classmethod
    def critically_damped(cls, eps: float = 0.05) -> PDGains:
        return cls(kp=1.0 / eps**2, kd=2.0 / eps)


@dataclass(frozen=True)
class StanceConstraints:
    """h_d(alpha, s) on the stance phase variable theta = c . q; alpha is 4 x (M + 1)."""

    alpha: np.ndarray
    theta_plus: float
    theta_minus: float
    c: np.ndarray  # (7,) theta = c . q

    def phase(self, q: np.ndarray) -> float:
        """s of a configuration (0 after touchdown, 1 at theta-)."""
        return float((self.c @ q - self.theta_plus) / (self.theta_minus - self.theta_plus))

    def output_terms(self, q: np.ndarray, v: np.ndarray):
        """y, y_dot, H (4x7) and b with y_ddot = H a + b."""
        span = self.theta_minus - self.theta_plus
        h, dh, ddh = bezier(self.alpha, self.phase(q))
        theta_dot = float(self.c @ v)
        H = np.zeros((4, 7))
        H[:, 3:] = np.eye(4)
        H -= np.outer(dh / span, self.c)
        y = q[3:] - h
        y_dot = H @ v
        b = -ddh / span**2 * theta_dot**2
        return y, y_dot, H, b


@dataclass(frozen=True)
class FlightConstraints:
    """h_f(alpha_f, t / T_f) in flight time t [s]; alpha_f is 4 x (M_f + 1)."""

    alpha: np.ndarray
    duration: float

    def output_terms(self, q: np.ndarray, v: np.ndarray, t: float):
        h, dh, ddh = bezier(self.alpha, t / self.duration)
        H = np.zeros((4, 7))
        H[:, 3:] = np.eye(4)
        return q[3:] - h, v[3:] - dh / self.duration, H, -ddh / self.duration**2


def _linearizing_torque(H, b, y, y_dot, a0, A, gains: PDGains) -> np.ndarray:
    v_cmd = -gains.kp * y - gains.kd * y_dot
    return np.linalg.solve(H @ A, v_cmd - H @ a0 - b)


def stance_control(
    robot: Robot, constraints: StanceConstraints, q: np.ndarray, v: np.ndarray, gains: PDGains
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Torques u (4,) [N m], accelerations a (7,) and ground force F (2,) [N] in stance."""
    y, y_dot, H, b = constraints.output_terms(q, v)
    a0, A, F0, B = stance_affine(robot, q, v)
    u = _linearizing_torque(H, b, y, y_dot, a0, A, gains)
    return u, a0 + A @ u, F0 + B @ u


def flight_control(
    robot: Robot,
    constraints: FlightConstraints,
    q: np.ndarray,
    v: np.ndarray,
    t: float,
    gains: PDGains,
) -> tuple[np.ndarray, np.ndarray]:
    """Torques u (4,) [N m] and accelerations a (7,) in flight, t [s] since lift-off."""
    y, y_dot, H, b = constraints.output_terms(q, v, t)
    a0, A = flight_affine(robot, q, v)
    u = _linearizing_torque(H, b, y, y_dot, a0, A, gains)
    return u, a0 + A @ u
