"""IPOPT's iteration callback: stop a solve that no longer moves.

At a degenerate point IPOPT's restoration phase can loop in its "emergency mode": every
iteration's step is zero (the Hessian regularization at its 1e20 ceiling) until the iteration
limit. Running at 8 m/s, a hopeless speed, spent 750 of its 1000 iterations there, 0.3 s each
(234 s of IPOPT); stopped once the point has not moved in :data:`STALL_CHECKS` checks, one every
:data:`CHECK_EVERY` iterations, it fails in 15 s. A solve that moves, however slowly, is never
stopped: the test is equality of the point and its multipliers. (Checked every iteration, the
callback cost 2-4 % of a walking solve: 0.2-0.5 ms per iteration, most of it CasADi's call.)

The callback runs Python inside IPOPT, so a signal handler's exception (Ctrl-C, a sweep's
SIGTERM) can be raised there; it is kept, the solve stopped, and :meth:`StallWatch.rethrow`
raises it after the solve.
"""

from __future__ import annotations

import casadi as ca

CHECK_EVERY = 5  # IPOPT iterations between two calls of the callback
STALL_CHECKS = 3  # calls in a row that find the point and multipliers unmoved: the solve ends
STALLED = f"Stalled: no step in {CHECK_EVERY * STALL_CHECKS} iterations"


class StallWatch(ca.Callback):
    """IPOPT's ``iteration_callback`` (called every :data:`CHECK_EVERY` iterations:
    :attr:`options`) for an NLP of ``n_x`` variables, ``n_g`` constraints and ``n_p``
    parameters; :meth:`reset` before each solve."""

    @property
    def options(self) -> dict:
        """nlpsol's options that install it."""
        return {"iteration_callback": self, "iteration_callback_step": CHECK_EVERY}

    def __init__(self, n_x: int, n_g: int, n_p: int) -> None:
        ca.Callback.__init__(self)
        self._sizes = [n_x, 1, n_g, n_x, n_g, n_p]  # nlpsol's outputs: x f g lam_x lam_g lam_p
        self.reset()
        self.construct("stall_watch", {})

    def reset(self) -> None:
        """Forget the previous solve."""
        self._last: tuple[list[float], list[float]] | None = None
        self._unmoved = 0
        self.stalled = False
        self.raised: BaseException | None = None

    def get_n_in(self) -> int:
        return ca.nlpsol_n_out()

    def get_n_out(self) -> int:
        return 1

    def get_name_in(self, i: int) -> str:
        return ca.nlpsol_out(i)

    def get_name_out(self, i: int) -> str:
        return "stop"

    def get_sparsity_in(self, i: int) -> ca.Sparsity:
        return ca.Sparsity.dense(self._sizes[i], 1)

    def eval(self, arg: list) -> list[int]:
        """1 (stop) after :data:`STALL_CHECKS` unmoved checks or an exception."""
        try:
            return [int(self._stalled(arg[0], arg[4]))]
        except BaseException as exc:  # a signal handler's: raised again after the solve
            self.raised = exc
            return [1]

    def _stalled(self, x: ca.DM, lam_g: ca.DM) -> bool:
        current = (x.nonzeros(), lam_g.nonzeros())  # lists: 4x faster to compare than arrays
        last, self._last = self._last, current
        self._unmoved = 0 if last != current else self._unmoved + 1
        self.stalled = self._unmoved >= STALL_CHECKS
        return self.stalled

    def rethrow(self) -> None:
        """Raise the exception caught during the solve, if any."""
        if self.raised is not None:
            raised, self.raised = self.raised, None
            raise raised
