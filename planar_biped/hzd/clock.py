"""Time along the zero dynamics by quadrature in the phase, not by a time integrator.

On the stance zero dynamics theta_dot = kappa1(theta) L and L_dot = kappa2(theta), so
d(L^2 / 2)/d theta = kappa2 / kappa1 (the integral of eq. 5) and t = int d theta / theta_dot:
the momentum and the time are integrals over the phase of functions of the configuration
alone. :func:`cumulative_simpson` evaluates them on a grid of phases (composite Simpson,
error O(h^4)); :class:`PhaseClock` inverts t(s) at any times by cubic Hermite interpolation
with the exact derivatives ds/dt = theta_dot / span and dL/dt = kappa2 (error O(dt^4)).
With 2001 phases the stance duration and the state agree with an adaptive 8th-order time
integration (DOP853 at 1e-12) to 1e-10 (tests/hzd/test_clock.py), in a fixed amount of work
whatever the orbit. Where theta_dot vanishes (a failed orbit) 1 / theta_dot ~ 1 / sqrt(s* - s)
and the last phases before the stall are rough (1e-2); the stall itself is located to 1e-6.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


def cumulative_simpson(f: np.ndarray, h: float) -> np.ndarray:
    """int_0^{x_i} f for n >= 4 samples ``f`` spaced ``h`` apart: composite Simpson at the
    even points; at the odd ones the cubic through four neighbours,
    (9 f0 + 19 f1 - 5 f2 + f3) h / 24 from the point before (from the end for the last
    points). Exact for cubics, error O(h^4)."""
    n = len(f)
    if n < 4:
        raise ValueError(f"cumulative_simpson needs at least 4 samples, got {n}")
    if n % 2 == 0:  # an odd grid, then its last interval
        out = np.empty(n)
        out[:-1] = cumulative_simpson(f[:-1], h) if n > 4 else _first_three(f, h)
        out[-1] = out[-2] + h / 24.0 * (f[-4] - 5 * f[-3] + 19 * f[-2] + 9 * f[-1])
        return out
    f0, f1, f2 = f[0:-1:2], f[1::2], f[2::2]
    out = np.empty(n)
    out[0] = 0.0
    out[2::2] = np.cumsum(h / 3.0 * (f0 + 4.0 * f1 + f2))
    f3 = f[3::2]  # one fewer: the last odd point is taken from the end
    out[1:-2:2] = out[0:-3:2] + h / 24.0 * (9 * f0[:-1] + 19 * f1[:-1] - 5 * f2[:-1] + f3)
    out[-2] = out[-1] - h / 24.0 * (f[-4] - 5 * f[-3] + 19 * f[-2] + 9 * f[-1])
    return out


def _first_three(f: np.ndarray, h: float) -> np.ndarray:
    """The integral at the first three of four samples (the cubic through all four)."""
    one = h / 24.0 * (9 * f[0] + 19 * f[1] - 5 * f[2] + f[3])
    return np.array([0.0, one, h / 3.0 * (f[0] + 4.0 * f[1] + f[2])])


def hermite(x: np.ndarray, y: np.ndarray, dy: np.ndarray, at: np.ndarray) -> np.ndarray:
    """The cubic Hermite interpolant of (x, y, dy/dx) at ``at`` (x increasing; ``at`` is
    clipped to [x_0, x_-1])."""
    at = np.clip(at, x[0], x[-1])
    k = np.clip(np.searchsorted(x, at, side="right") - 1, 0, len(x) - 2)
    dx = x[k + 1] - x[k]
    u = (at - x[k]) / dx
    h00 = (1 + 2 * u) * (1 - u) ** 2
    h10 = u * (1 - u) ** 2
    h01 = u**2 * (3 - 2 * u)
    h11 = u**2 * (u - 1)
    return h00 * y[k] + h10 * dx * dy[k] + h01 * y[k + 1] + h11 * dx * dy[k + 1]


@dataclass(frozen=True)
class PhaseClock:
    """The stance in time on a grid of phases s = (theta - theta+) / span: times ``t`` [s]
    (increasing from 0), ``s``, the angular momentum ``L`` [kg m^2/s] about the stance foot,
    ``s_rate`` = ds/dt [1/s] and ``L_rate`` = dL/dt = kappa2 [N m]. ``reached``: the grid
    ends at s = 1 (theta-); otherwise it ends where theta_dot vanished or the time limit."""

    t: np.ndarray
    s: np.ndarray
    L: np.ndarray
    s_rate: np.ndarray
    L_rate: np.ndarray
    reached: bool

    @property
    def end(self) -> float:
        """The last time of the grid [s]: the duration when ``reached``."""
        return float(self.t[-1])

    def at(self, times: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(s, L) at ``times`` [s] in [0, end]."""
        times = np.asarray(times, dtype=float)
        s = hermite(self.t, self.s, self.s_rate, times)
        L = hermite(self.t, self.L, self.L_rate, times)
        return s, L


def phase_clock(
    kappa1: np.ndarray, kappa2: np.ndarray, span: float, L_plus: float, t_limit: float
) -> PhaseClock:
    """The clock of a stance from kappa1 [1/(kg m^2)] and kappa2 [N m] sampled at 2 M + 1
    equally spaced phases s in [0, 1], its sweep ``span`` = theta- - theta+ [rad] and L+.

    The grid is cut at the first phase where theta_dot no longer advances s (L^2 reaches
    0 between two phases: located by linear interpolation of L^2, the last interval's time
    from L ~ sqrt(s* - s); kappa1 not finite or of the wrong sign) or where t exceeds
    ``t_limit`` [s]; such a clock is not ``reached``.
    """
    n = len(kappa1)
    h = 1.0 / (n - 1)
    s = np.linspace(0.0, 1.0, n)
    with np.errstate(all="ignore"):
        L2 = L_plus**2 + 2.0 * span * cumulative_simpson(kappa2 / kappa1, h)
        L = np.sign(L_plus) * np.sqrt(np.maximum(L2, 0.0))
        s_rate = kappa1 * L / span
        good = np.isfinite(s_rate) & (s_rate > 0) & (L2 > 0)
        bad = np.flatnonzero(~good)
        b = int(bad[0]) if bad.size else n  # the first phase not reached
        last = b - 1 if b > 3 else 0  # too few phases for the quadrature: only the stall below
        t = cumulative_simpson(1.0 / s_rate[: last + 1], h) if last else np.zeros(1)
    s, L, s_rate, k2 = s[: last + 1], L[: last + 1], s_rate[: last + 1], kappa2[: last + 1]
    reached = b == n
    if not reached and b >= 1 and L2[b] <= 0 < L2[b - 1]:
        # L^2 falls through 0 at s* (linear between two phases): theta_dot vanishes there,
        # reached from the last phase kept in 2 (s* - s) / s_rate as L ~ sqrt(s* - s)
        s_star = (b - 1 + L2[b - 1] / (L2[b - 1] - L2[b])) * h
        t = np.append(t, t[-1] + 2.0 * (s_star - s[-1]) / s_rate[-1])
        s = np.append(s, s_star)
        L = np.append(L, 0.0)
        s_rate = np.append(s_rate, 0.0)
        k2 = np.append(k2, kappa2[b])
    over = np.flatnonzero(t > t_limit)
    if over.size:
        cut = max(int(over[0]), 1)
        t, s, L, s_rate, k2 = t[:cut], s[:cut], L[:cut], s_rate[:cut], k2[:cut]
        reached = False
    return PhaseClock(t=t, s=s, L=L, s_rate=s_rate, L_rate=k2, reached=reached)


__all__ = ["PhaseClock", "cumulative_simpson", "hermite", "phase_clock"]
