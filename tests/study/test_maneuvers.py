"""A sweep writes the walk -> run and run -> walk maneuvers where the costs cross (both at once
in its workers), and reuses them when it is run again."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from planar_biped.sequence import load_sequence
from planar_biped.study.sweep import run_sweep


@pytest.mark.slow
def test_sweep_writes_both_maneuvers_at_the_crossing_and_reuses_them(tmp_path: Path) -> None:
    lines: list[str] = []
    options = {"speeds": [1.8, 1.9], "gaits": ["walking", "running"], "starts": 1}
    result = run_sweep(tmp_path, **options, jobs=2, figures=False, progress=lines.append)
    assert result.transition is not None and 1.8 < result.transition["speed"] < 1.9
    rows = json.loads((tmp_path / "transitions" / "transitions.json").read_text())
    assert [r["direction"] for r in rows] == ["walk_to_run", "run_to_walk"]
    for row in rows:
        assert row["converged"], row
        sequence = load_sequence(tmp_path / row["file"])
        assert sequence.converged and sequence.metrics["cot"] == pytest.approx(
            row["metrics"]["cot"]
        )
        assert {sequence.source.gait, sequence.target.gait} == {"walking", "running"}
    again: list[str] = []
    run_sweep(tmp_path, **options, figures=False, progress=again.append)
    assert not any(line.startswith("optimizing the") for line in again), again
