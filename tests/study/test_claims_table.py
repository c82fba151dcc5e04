"""The claims table of the convergence study: one row per claim with a verdict per column,
the failing claims' values per degree, and the optima's active constraints rebuilt from the
gait file's own multipliers (issue 33)."""

from __future__ import annotations

from support.gaits import optimal_gait

from planar_biped.study.claims import Claim
from planar_biped.study.claims_table import active_constraints, claims_markdown


def test_the_table_has_a_verdict_per_column_and_the_failing_claims_per_degree() -> None:
    holds, fails = Claim("a", "1", "1.0", True), Claim("b", "2", "3.0", False)
    columns = {"6/3": [holds, fails], "12/3": [holds, Claim("b", "2", "2.1", True)]}
    per_degree = {6: columns["6/3"], 12: columns["12/3"]}
    text = claims_markdown(columns, per_degree, {"6/3": {"walking": [("x", 1.0)]}}, "cmd")
    assert "| a | 1 | 1.0 | 1.0 | yes / yes |" in text
    assert "| b | 2 | 3.0 | 2.1 | no / yes |" in text
    changes = text.split("## What changes with the degree")[1].split("##")[0]
    assert "| b | 3.0 | 2.1 |" in changes and "| a |" not in changes
    assert "- 6/3, walking: x 1" in text and "`cmd`" in text


def test_the_walking_optimum_holds_its_touchdown_and_clearance_active() -> None:
    """The 2 m/s walking optimum's multipliers (from its file, mapped onto the rebuilt NLP's
    rows): the touchdown and the average speed are equalities, so they carry multipliers;
    no lifted variable's tie is shown."""
    ranked = dict(active_constraints(optimal_gait("walking", 2.0)))
    assert "swing foot touches down at theta-" in ranked and "average speed" in ranked
    assert not any(name.startswith("lifted") for name in ranked)
    assert all(v > 0 for v in ranked.values())
