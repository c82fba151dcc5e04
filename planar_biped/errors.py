"""The package's exceptions: every message says what was wrong and how to fix it.

The command line turns :class:`BadInput` (and its children) into exit status 2 and
:class:`ComputationFailed` into exit status 1, each as one line on stderr.
"""

from __future__ import annotations


class PlanarBipedError(Exception):
    """Base class of every error this package raises on purpose."""


class BadInput(PlanarBipedError):
    """The user gave something unusable (a file, an option, a number): exit status 2."""


class RobotModelError(BadInput):
    """The URDF is missing, malformed or not a planar five-link biped."""


class GaitFileError(BadInput):
    """A gait file is missing, corrupted, of a foreign format or of another version."""


class ComputationFailed(PlanarBipedError):
    """A well-posed computation found no feasible or converged answer: exit status 1."""


class OptimizationFailed(ComputationFailed):
    """The gait optimizer did not converge to a feasible point.

    ``best`` holds the best point found (or ``None``), so nothing computed is lost.
    """

    def __init__(self, message: str, best: object | None = None) -> None:
        super().__init__(message)
        self.best = best
