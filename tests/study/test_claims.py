"""The paper's claims as measurements: trends, relations and impulse directions."""

from __future__ import annotations

import math

import numpy as np
import pytest

from planar_biped.study.claims import Touchdown, impact_claims, relative_change, table1_claims


def test_relative_change_of_a_line_is_its_rise_over_its_mean() -> None:
    """y = 1 + 0.5 v on 1.5-2.5 m/s rises 0.5 over a mean of 2: +25 %."""
    v = np.linspace(1.5, 2.5, 11)
    assert relative_change(v, 1.0 + 0.5 * v) == pytest.approx(0.25)
    assert relative_change(v, 3.0 - 0.0 * v) == pytest.approx(0.0, abs=1e-12)


def test_an_impulse_along_the_shank_is_aligned_and_one_across_is_not() -> None:
    """Fig. 3b's criterion compares angles from the vertical; Fig. 3c's the parts and sizes."""
    tilt = math.radians(-8.0)
    along = Touchdown(7.0 * np.array([math.sin(tilt), math.cos(tilt)]), shank_deg=-8.0)
    across = Touchdown(np.array([-4.63, 5.79]), shank_deg=-8.4)
    run = Touchdown(np.array([-2.0, 2.5]), shank_deg=-3.0)
    aligned, similar, smaller = impact_claims(along, run)
    assert aligned.holds and similar.holds and smaller.holds
    assert not impact_claims(across, run)[0].holds
    assert not impact_claims(along, Touchdown(np.array([-0.5, 6.9]), -3.0))[1].holds


def test_table1_relations_read_each_quantity_the_right_way_round() -> None:
    """The paper's Table 1 itself satisfies every relation it states."""
    paper = {
        "walking": {"w_stat": 0.0577, "w_imp": 0.0129, "delta": 0.9443, "u_max_hip": 666,
                    "step_length": 0.55, "step_frequency": 3.7, "w_mech_neg": -0.1},
        "running": {"w_stat": 0.0279, "w_imp": 0.0282, "delta": 0.9836, "u_max_hip": 248,
                    "step_length": 0.47, "step_frequency": 4.3, "w_mech_neg": -0.05},
    }  # fmt: skip
    assert all(c.holds for c in table1_claims(paper))
    swapped = {"walking": paper["running"], "running": paper["walking"]}
    assert not any(c.holds for c in table1_claims(swapped))
