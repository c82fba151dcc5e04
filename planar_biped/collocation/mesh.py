"""Hermite–Simpson transcription on a mesh in time (Betts, *Practical Methods for Optimal
Control*, 2010, sections 4.6 and 4.7; Kelly, SIAM Review 59(4), 2017, section 4).

A phase of duration T [s] is cut into N intervals of h_k = w_k T, the mesh's fractions w
(:func:`uniform`, or refined where the local error is large: :func:`bisected`); it has
2 N + 1 points, the knots and the intervals' midpoints. With the state x = (q, v) and
its rate f = (v, a), the *separated* form holds x, f at every point as variables and imposes
per interval (i = 2k, m = 2k + 1, j = 2k + 2)

    Simpson:  x_j - x_i - h / 6 (f_i + 4 f_m + f_j) = 0,                      (HS-1)
    Hermite:  x_m - (x_i + x_j) / 2 - h / 8 (f_i - f_j) = 0,                  (HS-2)

so q and v are the cubic Hermite interpolants of their knots and rates, and the controls
(torques, ground force) the quadratics through their three points. An integral of a
pointwise integrand y is Simpson's rule sum_k h_k / 6 (y_i + 4 y_m + y_j) (eq. 6's cost).
The same interpolants reconstruct the trajectory between the points (:func:`cubic`,
:func:`quadratic`), as Drake's ``ReconstructStateTrajectory`` does.
"""

from __future__ import annotations

import casadi as ca
import numpy as np


def points(intervals: int) -> int:
    """2 N + 1 points of N intervals."""
    return 2 * intervals + 1


def uniform(intervals: int) -> np.ndarray:
    """The fractions of the phase's duration of N equal intervals, (N,)."""
    return np.full(intervals, 1.0 / intervals)


def bisected(fractions: np.ndarray, which=None) -> np.ndarray:
    """The mesh with the intervals ``which`` (default: all) cut in two halves."""
    which = np.arange(len(fractions)) if which is None else np.asarray(which, dtype=int)
    pieces = []
    for k, w in enumerate(fractions):
        pieces += [w / 2, w / 2] if k in set(which.tolist()) else [w]
    return np.asarray(pieces)


def phase_of_points(fractions: np.ndarray) -> np.ndarray:
    """The points' times as fractions of the phase's duration, (2 N + 1,) in [0, 1]: the
    knots at even indices, the midpoints at odd ones."""
    knots = np.concatenate([[0.0], np.cumsum(fractions)])
    knots /= knots[-1]
    out = np.empty(2 * len(fractions) + 1)
    out[0::2] = knots
    out[1::2] = (knots[:-1] + knots[1:]) / 2
    return out


def _split(x):
    """(each interval's first point, midpoint, last point) of (rows, 2 N + 1) values, each
    (rows, N). (Explicit indices: CasADi reads x[:, 0:-1:2] of a one-row matrix as x[0].)"""
    n = x.shape[1]
    return x[:, list(range(0, n - 1, 2))], x[:, list(range(1, n, 2))], x[:, list(range(2, n, 2))]


def defects(x: ca.SX, f: ca.SX, h: ca.SX) -> tuple[ca.SX, ca.SX]:
    """(HS-1, HS-2) of states x and rates f ((n, 2 N + 1) each) with interval lengths h [s]
    ((1, N) or a scalar): two (n, N) arrays of defects, in the state's unit."""
    i, m, j = _split(x)
    fi, fm, fj = _split(f)
    H = ca.repmat(h, x.shape[0], 1) if h.shape[0] == 1 and h.shape[1] > 1 else h
    integral = j - i - H / 6 * (fi + 4 * fm + fj)
    hermite = m - (i + j) / 2 - H / 8 * (fi - fj)
    return integral, hermite


def simpson(y: ca.SX, h: ca.SX) -> ca.SX:
    """int y dt over the phase by Simpson's rule per interval, y (rows, 2 N + 1), h the
    interval lengths (1, N) [s]: (rows, 1)."""
    i, m, j = _split(y)
    return (i + 4 * m + j) @ (h.T / 6)


def rate_at_knots(u: ca.SX) -> tuple[ca.SX, ca.SX]:
    """(h du/dt at each interval's start, at its end) of the quadratic control (rows, N)."""
    i, m, j = _split(u)
    return -3 * i + 4 * m - j, i - 4 * m + 3 * j


def _locate(tau, fractions: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(interval index, local fraction in [0, 1]) of phase fractions tau in [0, 1]."""
    knots = np.concatenate([[0.0], np.cumsum(fractions)])
    knots /= knots[-1]
    tau = np.clip(np.asarray(tau, dtype=float), 0.0, 1.0)
    k = np.clip(np.searchsorted(knots, tau, side="right") - 1, 0, len(fractions) - 1)
    return k, (tau - knots[k]) / (knots[k + 1] - knots[k])


def cubic(x: np.ndarray, f: np.ndarray, duration: float, tau, fractions=None):
    """The cubic Hermite interpolant of knots x and rates f ((n, 2 N + 1) arrays, the knots
    at even columns) at phase fractions tau: (value, time derivative), each (len(tau), n).
    ``fractions``: the mesh (default uniform)."""
    fractions = uniform((x.shape[1] - 1) // 2) if fractions is None else fractions
    k, s = _locate(tau, fractions)
    h = (duration * np.asarray(fractions) / np.sum(fractions))[k][:, None]
    xi, xj = x[:, 2 * k].T, x[:, 2 * k + 2].T
    fi, fj = f[:, 2 * k].T * h, f[:, 2 * k + 2].T * h
    s = s[:, None]
    value = (
        (2 * s**3 - 3 * s**2 + 1) * xi
        + (s**3 - 2 * s**2 + s) * fi
        + (-2 * s**3 + 3 * s**2) * xj
        + (s**3 - s**2) * fj
    )
    slope = (
        (6 * s**2 - 6 * s) * xi
        + (3 * s**2 - 4 * s + 1) * fi
        + (-6 * s**2 + 6 * s) * xj
        + (3 * s**2 - 2 * s) * fj
    ) / h
    return value, slope


def quadratic(y: np.ndarray, duration: float, tau, fractions=None):
    """The piecewise quadratic through each interval's three points of y (n, 2 N + 1) at
    phase fractions tau: (value, time derivative), each (len(tau), n)."""
    fractions = uniform((y.shape[1] - 1) // 2) if fractions is None else fractions
    k, s = _locate(tau, fractions)
    h = (duration * np.asarray(fractions) / np.sum(fractions))[k][:, None]
    i, m, j = y[:, 2 * k].T, y[:, 2 * k + 1].T, y[:, 2 * k + 2].T
    s = s[:, None]
    value = 2 * (s - 0.5) * (s - 1) * i - 4 * s * (s - 1) * m + 2 * s * (s - 0.5) * j
    slope = ((4 * s - 3) * i - (8 * s - 4) * m + (4 * s - 1) * j) / h
    return value, slope
