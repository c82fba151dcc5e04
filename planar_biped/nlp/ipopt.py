"""IPOPT as the NLPs run it: its options per kind of start, the signals a solve must not
swallow, and what a solve returns (:class:`Solution`).

Solver failure is data (:class:`Solution` with ``converged``, ``status``, ``iterations``,
``max_violation`` and the worst constraint's name), never a pretend optimum.
"""

from __future__ import annotations

import signal
import threading
import time
from contextlib import contextmanager
from dataclasses import dataclass, field

import casadi as ca
import numpy as np
from threadpoolctl import threadpool_limits

from planar_biped.nlp.stall_watch import STALLED, StallWatch

# CasADi stops IPOPT on Ctrl-C (its KeyboardInterruptException) and reports the first status;
# the second when a signal handler's exception interrupts the call of the iteration callback
INTERRUPTED = ("NonIpopt_Exception_Thrown", "User_Requested_Stop")
# a start from a constructed guess (the default or a random one): the adaptive barrier without
# its switch to monotone mode (the line search's filter still globalizes the steps). From the
# default guesses at 1.5-2.5 m/s (Froude-scaled) the switch cost convergence at 2 of 11 speeds
# in running for the human and RABBIT (1000 iterations each) and at 1 for Talos; without it
# all 66 solves of the three shipped robots converge, in 4157 instead of 7034 iterations (the
# switch's failures counted at 400), to the same optima; 33 random starts: even. From a
# solution's point without its multipliers (COLD) the switch stays: there it keeps IPOPT at
# that optimum (without it running at 1.5 m/s left it for one 1.6 % dearer).
GUESS = {"ipopt.mu_strategy": "adaptive", "ipopt.adaptive_mu_globalization": "never-monotone-mode"}
COLD = {"ipopt.mu_strategy": "adaptive"}
# IPOPT's largest Hessian regularization before it turns to its restoration phase (default
# 1e20). Of 55 running starts at 1.5-2.5 m/s (the default and 4 random guesses per speed), one
# needed 1e5.5-1e6 in most iterations, failing at the 250-iteration cap at 28 ms each; capped at
# 1e4 it converges in 218, and the other 54 (and 55 walking starts) take the same path
MAX_PERTURBATION = 1e4
WARM = {  # IPOPT's warm start: start near the barrier's end with the given multipliers
    "ipopt.mu_strategy": "adaptive",
    "ipopt.mu_init": 1e-4,
    "ipopt.warm_start_init_point": "yes",
    # the point kept within 1e-9 of its bounds, the bound multipliers pushed to 1e-6: the
    # default sweep's warm chains take 132 instead of 302 iterations (walking) and 251
    # instead of 408 (running); which of two local optima 0.02-0.03 % apart a chain reaches
    # moves (running 1.6 m/s cheaper, 2.1 m/s dearer). The point pushed to 1e-6 as well:
    # 3 running points dearer, and from 2.1 m/s the warm solve at 2 takes 28, not 15
    "ipopt.warm_start_bound_push": 1e-9,
    "ipopt.warm_start_mult_bound_push": 1e-6,
    "ipopt.warm_start_slack_bound_push": 1e-9,
    # MUMPS without its permuting scaling (MC64): near an optimum the same iterations, 10-20 %
    # cheaper each (running's warm chains of the default sweep: 1.66 instead of 2.0 s). From
    # guesses it stays: there 4 of 55 running starts failed without it, 0 with
    "ipopt.mumps_permuting_scaling": 0,
}


@contextmanager
def signals_noted():
    """The (signal, Python handler) pairs of SIGTERM whose handler raised meanwhile: CasADi
    swallows the exception a handler raises inside IPOPT (e.g. a sweep's SIGTERM -> exit status
    143): it reports a stopped solve, a converged one (the handler ran in a function evaluation
    IPOPT recovered from) or raises an error of its own (it ran in the callback's wrapper)."""
    received: list = []
    handler = signal.getsignal(signal.SIGTERM)
    if not callable(handler) or threading.current_thread() is not threading.main_thread():
        yield received
        return

    def note(signum, frame):
        try:
            handler(signum, frame)
        except BaseException:
            received.append((signum, handler))
            raise

    signal.signal(signal.SIGTERM, note)
    try:
        yield received
    finally:
        signal.signal(signal.SIGTERM, handler)


@dataclass(frozen=True)
class Solution:
    """What IPOPT returned: named variable values, status and feasibility.

    ``iterations`` and ``wall_time`` [s] are this IPOPT run's; a re-solve from the previous
    solve's point at the same parameters (the URDF's limits imposed, the effort bound
    tightened) continues it: ``solves`` counts the runs, ``total_iterations`` and
    ``total_wall_time`` sum them (:func:`planar_biped.nlp.program.NLP.solve`)."""

    values: dict[str, np.ndarray]
    objective: float
    converged: bool
    status: str
    iterations: int
    max_violation: float
    worst_constraint: str
    wall_time: float
    x: np.ndarray = field(repr=False)
    lam_x: np.ndarray = field(repr=False, default_factory=lambda: np.zeros(0))
    lam_g: np.ndarray = field(repr=False, default_factory=lambda: np.zeros(0))
    solves: int = 1
    total_iterations: int = 0
    total_wall_time: float = 0.0

    def warm_start(self) -> dict[str, list[float]]:
        """Primal point and multipliers, JSON-ready, to warm-start a neighbouring solve."""
        return {"x": self.x.tolist(), "lam_x": self.lam_x.tolist(), "lam_g": self.lam_g.tolist()}


def options(watch: StallWatch, mode: dict, extra: dict) -> dict:
    """IPOPT's options: the defaults below, the stall watch's callback, the kind of start
    (:data:`GUESS`, :data:`COLD` or :data:`WARM`) and the caller's ``extra``, in that order."""
    return {
        "ipopt.print_level": 0,
        "print_time": False,
        "ipopt.sb": "yes",
        "ipopt.max_iter": 1000,
        "ipopt.tol": 1e-8,
        "ipopt.constr_viol_tol": 1e-8,
        "ipopt.acceptable_tol": 1e-6,
        "ipopt.acceptable_iter": 10,
        "ipopt.max_hessian_perturbation": MAX_PERTURBATION,
        "show_eval_warnings": False,  # a NaN at a trial point: IPOPT's status says it
        **watch.options,
        **mode,
        **extra,
    }


def run(solver: ca.Function, args: dict, watch: StallWatch, bounds, row_names, unpack) -> Solution:
    """One IPOPT solve of ``solver`` at ``args`` (x0, p, the bounds and any multipliers).

    One BLAS/OpenMP thread inside it (its linear systems are small: more threads only
    oversubscribe the cores; the user's process keeps its own thread settings); a SIGTERM
    handler's exception that CasADi swallowed is raised again after it, Ctrl-C as
    KeyboardInterrupt. ``bounds`` = (g lower, g upper) name the worst violated row."""
    g_lo, g_hi = bounds
    start = time.perf_counter()
    watch.reset()
    with signals_noted() as received, threadpool_limits(limits=1):
        try:
            result = solver(**args)
        finally:  # a handler's exception CasADi swallowed, or wrapped in its own: again
            for signum, handler in received:
                handler(signum, None)
    wall = time.perf_counter() - start
    watch.rethrow()  # Ctrl-C in the callback
    stats = solver.stats()
    if stats.get("return_status") in INTERRUPTED and not watch.stalled:
        raise KeyboardInterrupt  # Ctrl-C, which CasADi turns into a status
    x = np.asarray(result["x"]).ravel()
    g = np.asarray(result["g"]).ravel()
    violation = np.maximum(g_lo - g, 0.0) + np.maximum(g - g_hi, 0.0)
    violation = np.where(np.isfinite(violation), violation, np.inf)
    worst = int(np.argmax(violation)) if violation.size else 0
    status = STALLED if watch.stalled else str(stats.get("return_status", "unknown"))
    iterations = int(stats.get("iter_count", -1))
    return Solution(
        values=unpack(x),
        objective=float(result["f"]),
        converged=bool(stats.get("success", False)),
        status=status,
        iterations=iterations,
        max_violation=float(violation.max()) if violation.size else 0.0,
        worst_constraint=row_names[worst] if violation.size else "",
        wall_time=wall,
        x=x,
        lam_x=np.asarray(result["lam_x"]).ravel(),
        lam_g=np.asarray(result["lam_g"]).ravel(),
        total_iterations=max(iterations, 0),
        total_wall_time=wall,
    )
