"""Virtual constraints for the paper's controller from a collocation gait: a Bézier in theta.

Any stance whose phase variable theta (:mod:`planar_biped.hzd.phase`) is monotone is the
virtual constraint q_b = h_d(s) of some function of s = (theta - theta+) / (theta- - theta+).
:func:`fit_virtual_constraints` fits a Bézier polynomial of a high degree M (paper eq. 2)
through the samples by least squares, its ends fixed so the HZD invariance conditions of the
samples are kept (Westervelt et al. 2007, section 6.3.1): alpha_0 and alpha_M the first and
last joint angles [rad], alpha_1 and alpha_{M-1} from the slopes dq_b/dtheta = qdot_b /
theta_dot there. The parameters it returns have the layout of a Bézier walking gait's
(``alpha``, ``theta_plus``, ``theta_minus``), so :func:`planar_biped.sim.closed_loop.simulate`
runs it; the fit's largest error [rad] is reported beside them.
"""

from __future__ import annotations

import numpy as np

from planar_biped.hzd.bezier import bernstein, bezier

FIT_DEGREES = (20, 16, 12, 10, 8, 6)  # tried in turn: the highest whose points stay in range
LARGEST_POINT = np.pi  # [rad] a control point beyond it is the least squares oscillating


def fit_virtual_constraints(
    theta: np.ndarray, theta_dot: np.ndarray, joints: np.ndarray, rates: np.ndarray,
    degrees: tuple[int, ...] = FIT_DEGREES,
) -> dict | None:  # fmt: skip
    """alpha (4 x (degree + 1)), theta_plus, theta_minus [rad], the degree and the fit's
    largest errors in q_b [rad] and in dq_b/ds of samples theta (n,), theta_dot (n,)
    [rad/s], joints and their rates (n, 4): the highest of ``degrees`` whose control points
    stay within LARGEST_POINT (a high degree fits the post-impact transients better, until
    its least squares oscillates); None when theta is not strictly increasing (no phase
    variable) or no degree stays in range."""
    if not np.all(np.diff(theta) > 0) or np.any(theta_dot <= 0):
        return None
    for degree in degrees:
        fit = _fit(theta, theta_dot, joints, rates, degree)
        if np.abs(fit["alpha"]).max() <= LARGEST_POINT:
            return fit
    return None


def _fit(theta, theta_dot, joints, rates, degree: int) -> dict:
    """The fit of one degree (module docstring)."""
    th_p, th_m = float(theta[0]), float(theta[-1])
    span = th_m - th_p
    s = (theta - th_p) / span
    slope = rates / theta_dot[:, None] * span  # dq_b/ds
    alpha = np.zeros((4, degree + 1))
    alpha[:, 0], alpha[:, -1] = joints[0], joints[-1]
    alpha[:, 1] = alpha[:, 0] + slope[0] / degree
    alpha[:, -2] = alpha[:, -1] - slope[-1] / degree
    B = bernstein(s, degree)  # (degree + 1, n)
    fixed = [0, 1, degree - 1, degree]
    free = list(range(2, degree - 1))
    rest = joints.T - alpha[:, fixed] @ B[fixed]
    solution, *_ = np.linalg.lstsq(B[free].T, rest.T, rcond=None)
    alpha[:, free] = solution.T
    h, dh, _ = bezier(alpha, s)
    return {
        "alpha": alpha,
        "theta_plus": th_p,
        "theta_minus": th_m,
        "fit_degree": degree,
        "fit_error": float(np.abs(h - joints.T).max()),
        "fit_slope_error": float(np.abs(dh - slope.T).max()),
    }


FLIGHT_FIT_DEGREES = (8, 6, 5, 4, 3)  # tried in turn, as FIT_DEGREES


def fit_flight_constraints(
    t: np.ndarray, joints: np.ndarray, rates: np.ndarray,
    degrees: tuple[int, ...] = FLIGHT_FIT_DEGREES,
) -> dict | None:  # fmt: skip
    """The flight's virtual constraints for the paper's controller from a collocation
    running gait: ``alpha_flight`` (4 x (degree + 1)), a Bézier in s = t / T_f of the joints
    q_b [rad] over the flight's samples at times t (n,) [s] from lift-off (t[0] = 0, t[-1] =
    T_f), its ends fixed to the samples' positions and rates (so the controller starts the
    flight with no tracking error and lands in the file's touchdown state; the layout of a
    Bézier running gait's ``alpha_flight``, :class:`planar_biped.sim.controller.
    FlightConstraints`), the ``flight_duration`` T_f [s] and the fit's largest error
    (``flight_fit_error`` [rad]); the highest of ``degrees`` whose points stay within
    LARGEST_POINT, None when none does or the flight has too few samples."""
    duration = float(t[-1] - t[0])
    if duration <= 0 or len(t) < 2 * max(degrees):
        return None
    s = (t - t[0]) / duration
    for degree in degrees:
        alpha = np.zeros((4, degree + 1))
        alpha[:, 0], alpha[:, -1] = joints[0], joints[-1]
        alpha[:, 1] = alpha[:, 0] + rates[0] * duration / degree
        alpha[:, -2] = alpha[:, -1] - rates[-1] * duration / degree
        B = bernstein(s, degree)
        fixed, free = [0, 1, degree - 1, degree], list(range(2, degree - 1))
        if free:
            rest = joints.T - alpha[:, fixed] @ B[fixed]
            solution, *_ = np.linalg.lstsq(B[free].T, rest.T, rcond=None)
            alpha[:, free] = solution.T
        if np.abs(alpha).max() <= LARGEST_POINT:
            h = bezier(alpha, s)[0]
            return {"alpha_flight": alpha, "flight_duration": duration,
                    "flight_fit_degree": degree,
                    "flight_fit_error": float(np.abs(h - joints.T).max())}  # fmt: skip
    return None
