"""A robot's size relative to the 80 kg / 1.8 m human: the units the gait NLPs are scaled by.

Dynamically similar robots (every length times lambda, every mass times m) walk alike at the
Froude-similar speed v sqrt(lambda): their optimal gaits have the same angles, the same cost
of transport and the same dimensionless timing. The gait NLPs write every variable and
constraint row in *reference units*, the human's: a quantity of dimension
length^a mass^b time^c is divided by lambda^a m^b tau^c, with tau = sqrt(lambda) the ratio of
the time scales sqrt(leg / g) (equal gravity). So a similar robot poses IPOPT the human's
numbers and takes the human's iterations, and the human's NLP is unchanged (every ratio 1).
The NLP's guard constants (the shortest step, the smallest impulse, the slowest phase rate,
...) are given for the human and Froude-scaled the same way; the user's physical settings
(clearance [m], shortest flight [s], friction, c_P) are not.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from planar_biped.defaults import HUMAN_LEG_LENGTH, HUMAN_MASS
from planar_biped.model.robot import Robot

HUMAN_GRAVITY = 9.81  # [m/s^2]


def _ratio(value: float) -> float:
    """1 exactly for the human (its leg sums to 0.954 m only up to rounding)."""
    return 1.0 if math.isclose(value, 1.0, rel_tol=1e-12) else value


@dataclass(frozen=True)
class Scales:
    """Ratios of a robot's length (thigh + shank), mass and time scale sqrt(leg / g) to the
    human's; the derived units of the quantities the gait NLPs hold."""

    length: float
    mass: float
    time: float

    @classmethod
    def of(cls, robot: Robot) -> Scales:
        thigh, shank = robot.segment_lengths()[0]
        length = _ratio((thigh + shank) / HUMAN_LEG_LENGTH)
        gravity = _ratio(robot.gravity_acceleration / HUMAN_GRAVITY)
        return cls(length, _ratio(robot.mass / HUMAN_MASS), math.sqrt(length / gravity))

    def unit(self, length: float = 0, mass: float = 0, time: float = 0) -> float:
        """The ratio of length^length mass^mass time^time (exponents, e.g. speed: 1, 0, -1)."""
        return self.length**length * self.mass**mass * self.time**time

    @property
    def speed(self) -> float:  # [m/s]
        return self.length / self.time

    @property
    def rate(self) -> float:  # [rad/s]
        return 1.0 / self.time

    @property
    def energy(self) -> float:  # [J], [N m], [J/rad]: m g l
        return self.unit(2, 1, -2)

    @property
    def momentum(self) -> float:  # [kg m^2/s]: angular momentum
        return self.unit(2, 1, -1)

    @property
    def impulse(self) -> float:  # [N s]
        return self.unit(1, 1, -1)

    @property
    def inertia(self) -> float:  # [kg m^2]
        return self.unit(2, 1, 0)


def characteristic_momentum(robot: Robot) -> float:
    """m l sqrt(g l) [kg m^2/s]: the size of the angular momenta of a gait (l = thigh + shank),
    the scale of the NLPs' lifted momentum variables."""
    thigh, shank = robot.segment_lengths()[0]
    leg = thigh + shank
    return robot.mass * leg * math.sqrt(robot.gravity_acceleration * leg)
