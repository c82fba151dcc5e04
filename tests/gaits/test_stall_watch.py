"""IPOPT's iteration callback: a solve that stops moving ends; a signal's exception survives."""

from __future__ import annotations

import os
import signal
import threading

import casadi as ca
import numpy as np
import pytest

from planar_biped.defaults import DEFAULT_C_P
from planar_biped.gaits.optimize import problem_for
from planar_biped.nlp.stall_watch import STALL_CHECKS, StallWatch


def _iterate(watch: StallWatch, x: np.ndarray, lam_g: np.ndarray) -> int:
    """One call as IPOPT makes it: (x f g lam_x lam_g lam_p) -> stop flag."""
    n_x, n_g = len(x), len(lam_g)
    args = [ca.DM(x), ca.DM(0.0), ca.DM(np.zeros(n_g)), ca.DM(np.zeros(n_x)), ca.DM(lam_g),
            ca.DM(np.zeros(1))]  # fmt: skip
    return int(watch.eval(args)[0])


def test_only_an_unmoved_point_and_multipliers_stop_the_solve() -> None:
    watch = StallWatch(4, 2, 1)
    x, lam = np.arange(4.0), np.ones(2)
    assert _iterate(watch, x, lam) == 0
    for k in range(1, STALL_CHECKS):  # unmoved, not yet long enough
        assert _iterate(watch, x, lam) == 0, k
    assert _iterate(watch, x, lam) == 1 and watch.stalled
    watch.reset()
    steps = [(x, lam), (x + 1e-15, lam), (x, lam), (x, lam + 1e-12)]  # tiny moves are moves
    for point, multipliers in steps * 3:
        assert _iterate(watch, point, multipliers) == 0
    assert not watch.stalled


def test_an_exception_inside_the_callback_stops_the_solve_and_is_kept() -> None:
    watch = StallWatch(2, 1, 1)

    assert int(watch.eval([None] * 6)[0]) == 1  # None has no nonzeros: an AttributeError
    with pytest.raises(AttributeError):
        watch.rethrow()
    watch.rethrow()  # raised once only


class Stop(Exception):
    """What a SIGTERM handler raises (a sweep's: ``executor.raise_interrupt``)."""


def test_an_exception_raised_in_the_callback_leaves_the_solve(monkeypatch) -> None:
    """A signal handler can run inside IPOPT's callback (the only Python in an iteration):
    its exception stops the solve and is raised by it, never swallowed as a stopped solve."""
    problem = problem_for("human_five_link", "walking")
    problem.solve(2.0, c_P=DEFAULT_C_P)
    calls = []

    def raising(self, x, lam_g):
        calls.append(1)
        if len(calls) == 5:
            raise Stop
        return False

    monkeypatch.setattr(StallWatch, "_stalled", raising)
    with pytest.raises(Stop):
        problem.solve(2.0, c_P=DEFAULT_C_P)
    assert len(calls) == 5  # stopped at the check that raised


@pytest.mark.parametrize("delay", [0.02, 0.1, 0.25])
def test_a_sigterm_during_a_solve_raises_its_handlers_exception(delay: float) -> None:
    """Wherever the signal lands (IPOPT's callback or CasADi's own check), the handler's
    exception leaves the solve: it is never swallowed as a stopped or failed solve."""
    problem = problem_for("human_five_link", "running")  # a solve of 76 iterations, ~1 s
    problem.solve(2.0, c_P=DEFAULT_C_P)  # built, so the signal lands in IPOPT's iterations

    def handler(signum, frame):
        raise Stop

    fired = threading.Event()

    def kill() -> None:  # the flag after the signal: seen only once the handler has run
        os.kill(os.getpid(), signal.SIGTERM)
        fired.set()

    previous = signal.signal(signal.SIGTERM, handler)
    timer = threading.Timer(delay, kill)
    try:
        timer.start()
        with pytest.raises(Stop):  # solves again until the signal has come (a loaded machine
            for _ in range(100):  # can finish a solve before the delay): a solve that
                problem.solve(2.0, c_P=DEFAULT_C_P)  # swallowed it would end the loop here
                if fired.is_set():
                    break
    finally:
        timer.cancel()
        signal.signal(signal.SIGTERM, previous)


def test_a_handlers_exception_swallowed_in_the_solve_is_raised_after_it(monkeypatch) -> None:
    """CasADi can swallow a signal handler's exception where IPOPT recovers from a failed
    evaluation, and the solve then converges: the exception is raised after it all the same
    (a CI run's sweep went on to its end and exit 0 after a SIGTERM)."""
    problem = problem_for("human_five_link", "walking")
    problem.solve(2.0, c_P=DEFAULT_C_P)
    swallowed = []

    def swallowing(self, x, lam_g):
        if not swallowed:
            try:
                os.kill(os.getpid(), signal.SIGTERM)  # the handler runs here, and raises
            except Stop:
                swallowed.append(1)
        return False

    def handler(signum, frame):
        raise Stop

    monkeypatch.setattr(StallWatch, "_stalled", swallowing)
    previous = signal.signal(signal.SIGTERM, handler)
    try:
        with pytest.raises(Stop):
            problem.solve(2.0, c_P=DEFAULT_C_P)
    finally:
        signal.signal(signal.SIGTERM, previous)
    assert swallowed  # the exception was swallowed inside the solve, and raised after it
