"""The results shown in docs/ come from the code as it is: a fresh optimization at 2 m/s
reproduces the rows of docs/sweep.json to 0.5 % (regenerate docs/ with the README's commands
when this fails). The sweep reaches each speed by continuation from both sides; on its own a
point needs random starts to find the same optimum (running at 2 m/s from the default guess
alone settles 0.01 % dearer, its w_imp 1.6 % apart), so it is solved from 3 starts."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from planar_biped.gaits.optimize import optimize_gait

DOCS = Path(__file__).resolve().parents[2] / "docs"
STARTS = 3  # the default guess and 2 seeded random ones
COMPARED = ("cot", "w_stat", "w_imp", "delta", "u_max", "step_length", "step_frequency")


@pytest.mark.slow
@pytest.mark.parametrize("gait", ["walking", "running"])
def test_docs_sweep_rows_at_2_m_s_are_reproduced(gait: str) -> None:
    doc = json.loads((DOCS / "sweep.json").read_text())
    row = next(p for p in doc["gaits"][gait] if abs(p["speed"] - 2.0) < 1e-9)
    assert row["converged"]
    fresh = optimize_gait(gait, 2.0, c_P=doc["c_P"], mu=doc["mu"], starts=STARTS)
    for key in COMPARED:
        assert fresh.metrics[key] == pytest.approx(row["metrics"][key], rel=5e-3), key
