"""Every claim of the paper's results section, measured on a sweep and its 2 m/s gaits.

The paper (section 4) makes claims of three kinds: the transition speed (2.05 m/s), Table 1's
walk/run relations at 2 m/s, and trends of Figs. 3 and 4. Each is turned into a measurement
with a stated criterion, so "holds" is a number compared with a threshold, never a reading
of a figure:

- a trend over the speed range is the least-squares slope of the quantity against speed,
  times the width of the range, relative to its mean (``relative change``): "increases" is a
  change above +10 %, "rises only very slightly" 0 to +10 %, "almost constant" within ±10 %,
  "increases significantly" above +25 %;
- the impact force "aligned to the impacting shank": the touchdown impulse and the impacting
  shank (foot to knee) within 10° of each other, both measured from the vertical, positive
  toward +x;
- "horizontal and vertical components of similar magnitude": |Λ_x| / |Λ_z| within 0.5-2;
  "considerably smaller": the running impulse below 0.8 times the walking one.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from planar_biped.gait import Gait
from planar_biped.model.impact import running_touchdown, walking_impact
from planar_biped.model.robot import Robot
from planar_biped.paper import PAPER_TRANSITION_SPEED

RISES = 0.10  # relative change over the range above which a quantity "increases"
SLIGHTLY = 0.10  # "rises only very slightly": between 0 and this
CONSTANT = 0.10  # "almost constant": within plus or minus this
SIGNIFICANTLY = 0.25  # "increases significantly": above this
ALIGNED_DEG = 10.0  # [deg] impulse and shank "aligned" within this
SIMILAR = (0.5, 2.0)  # |F_x| / |F_z| of "similar magnitude"
SMALLER = 0.8  # "considerably smaller": below this fraction
TRANSITION_TOLERANCE = 0.05  # [m/s] the transition "at 2.05 m/s" within this


@dataclass(frozen=True)
class Claim:
    """One claim: what the paper says, what was measured, and whether the criterion holds."""

    name: str
    paper: str
    measured: str
    holds: bool

    def to_dict(self) -> dict:
        return {
            "claim": self.name,
            "paper": self.paper,
            "measured": self.measured,
            "holds": self.holds,
        }


@dataclass(frozen=True)
class Touchdown:
    """The touchdown impulse Λ = (Λ_x, Λ_z) [N s] on the landing foot and the impacting
    shank's angle from the vertical [deg] (foot to knee, positive toward +x)."""

    impulse: np.ndarray
    shank_deg: float

    @property
    def impulse_deg(self) -> float:
        """The impulse's angle from the vertical [deg], positive toward +x."""
        return math.degrees(math.atan2(self.impulse[0], self.impulse[1]))


def touchdown(gait: Gait, robot: Robot) -> Touchdown:
    """The touchdown at the end of the gait's step (leg 1 lands): impulse and shank angle."""
    q, v = gait.trajectory.q[-1], gait.trajectory.v[-1]
    hit = (walking_impact if gait.gait == "walking" else running_touchdown)(robot, q, v)
    model, data = robot.model, robot.data
    pin.forwardKinematics(model, data, q)
    pin.updateFramePlacements(model, data)
    leg = robot.legs[1]
    knee = data.oMi[model.getJointId(leg.knee)].translation[[0, 2]]
    foot = data.oMf[leg.foot_frame_id].translation[[0, 2]]
    shank = knee - foot
    return Touchdown(np.asarray(hit.impulse, float), math.degrees(math.atan2(shank[0], shank[1])))


def relative_change(speeds: Sequence[float], values: Sequence[float]) -> float:
    """Least-squares slope of ``values`` against ``speeds`` times the range, over the mean."""
    v, y = np.asarray(speeds, float), np.asarray(values, float)
    slope = np.polyfit(v, y, 1)[0]
    return float(slope * (v.max() - v.min()) / np.mean(y))


def _trend(points: Sequence, key: str) -> float:
    ok = [p for p in points if p.converged]
    return relative_change([p.speed for p in ok], [p.metrics[key] for p in ok])


def _relation(name: str, paper: str, walk: float, run: float, walk_larger: bool) -> Claim:
    holds = walk > run if walk_larger else walk < run
    sign = ">" if walk > run else "<"
    return Claim(name, paper, f"walking {walk:.4g} {sign} running {run:.4g}", holds)


def table1_claims(metrics: Mapping[str, Mapping[str, float]]) -> list[Claim]:
    """Table 1's relations at 2 m/s (paper: walking | running)."""
    w, r = metrics["walking"], metrics["running"]
    return [
        _relation(
            "walking has more static work", "0.0577 > 0.0279", w["w_stat"], r["w_stat"], True
        ),
        _relation("walking loses less at impact", "0.0129 < 0.0282", w["w_imp"], r["w_imp"], False),
        _relation("running has the higher δ", "0.9443 < 0.9836", w["delta"], r["delta"], False),
        _relation(
            "walking has the larger peak hip torque",
            "666 > 248 N m",
            w["u_max_hip"],
            r["u_max_hip"],
            True,
        ),
        _relation(
            "walking takes longer steps", "0.55 > 0.47 m", w["step_length"], r["step_length"], True
        ),
        _relation(
            "walking steps at a lower frequency",
            "3.7 < 4.3 Hz",
            w["step_frequency"],
            r["step_frequency"],
            False,
        ),
        _relation(
            "running brakes less (w_mech⁻ nearer zero)",
            "stated in the text",
            abs(w["w_mech_neg"]),
            abs(r["w_mech_neg"]),
            True,
        ),
    ]


def trend_claims(points: Mapping[str, Sequence]) -> list[Claim]:
    """Fig. 4a/4b: the trends of w_stat and w_imp over the speed range."""
    ws, wi = _trend(points["walking"], "w_stat"), _trend(points["walking"], "w_imp")
    rs, ri = _trend(points["running"], "w_stat"), _trend(points["running"], "w_imp")
    pct = "{:+.0%} over the range".format
    return [
        Claim("Fig. 4a: walking w_stat increases", "increases", pct(ws), ws > RISES),
        Claim(
            "Fig. 4a: walking w_imp rises only very slightly",
            "very slightly",
            pct(wi),
            0 < wi < SLIGHTLY,
        ),
        Claim(
            "Fig. 4b: running w_stat is almost constant",
            "almost constant",
            pct(rs),
            abs(rs) < CONSTANT,
        ),
        Claim(
            "Fig. 4b: running w_imp increases significantly",
            "significantly",
            pct(ri),
            ri > SIGNIFICANTLY,
        ),
    ]


def impact_claims(walk: Touchdown, run: Touchdown) -> list[Claim]:
    """Fig. 3b/3c: the directions and sizes of the touchdown impulses."""
    gap = abs(walk.impulse_deg - walk.shank_deg)
    ratio = abs(run.impulse[0]) / max(abs(run.impulse[1]), 1e-12)
    size = float(np.linalg.norm(run.impulse) / np.linalg.norm(walk.impulse))
    return [
        Claim(
            "Fig. 3b: the walking impact force lies along the impacting shank",
            "aligned",
            f"impulse {walk.impulse_deg:.1f}°, shank {walk.shank_deg:.1f}° from vertical",
            gap < ALIGNED_DEG,
        ),
        Claim(
            "Fig. 3c: running's force has similar horizontal and vertical parts",
            "similar",
            f"|Λx|/|Λz| = {ratio:.2f} ({run.impulse[0]:.2f}, {run.impulse[1]:.2f} N s)",
            SIMILAR[0] <= ratio <= SIMILAR[1],
        ),
        Claim(
            "Fig. 3c: running's impact force is considerably smaller",
            "smaller",
            f"{np.linalg.norm(run.impulse):.2f} vs {np.linalg.norm(walk.impulse):.2f} N s "
            f"({size:.2f}×)",
            size < SMALLER,
        ),
    ]


def check_claims(
    points: Mapping[str, Sequence],
    transition: Mapping | None,
    gaits_at_2: Mapping[str, Gait],
    robot: Robot,
) -> list[Claim]:
    """Every claim, measured: ``points`` per gait (speed, converged, metrics), the sweep's
    ``transition`` ({speed, cot} or None) and the converged walking and running gaits at 2 m/s."""
    speed = transition["speed"] if transition else None
    claims = [
        Claim(
            "the walk-to-run transition",
            f"{PAPER_TRANSITION_SPEED} m/s",
            f"{speed:.3f} m/s" if speed is not None else "no crossing in the range",
            speed is not None and abs(speed - PAPER_TRANSITION_SPEED) < TRANSITION_TOLERANCE,
        )
    ]
    claims += table1_claims({g: gaits_at_2[g].metrics for g in ("walking", "running")})
    claims += trend_claims(points)
    claims += impact_claims(
        touchdown(gaits_at_2["walking"], robot), touchdown(gaits_at_2["running"], robot)
    )
    return claims


__all__ = ["Claim", "Touchdown", "check_claims", "relative_change", "touchdown"]
