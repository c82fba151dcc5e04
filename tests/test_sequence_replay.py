"""Replay of a gait sequence: continuous motion through walk -> transition -> run, one page."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from planar_biped.cli import main
from planar_biped.gait import robot_of
from planar_biped.gaits.optimize import optimize_gait
from planar_biped.gaits.transition import optimize_transition
from planar_biped.sequence import save_sequence
from planar_biped.viz.sequence_replay import sequence_frames


@pytest.fixture(scope="module")
def sequence_file(tmp_path_factory) -> Path:
    walk, run = optimize_gait("walking", 2.0), optimize_gait("running", 2.0)
    path = tmp_path_factory.mktemp("seq") / "t.json"
    save_sequence(optimize_transition(walk, run), path)
    return path


@pytest.mark.slow
def test_sequence_frames_are_continuous_and_cover_every_step(sequence_file: Path) -> None:
    """At 1000 frames/s no coordinate jumps (the configuration is continuous through the
    impacts and the leg swaps), time and x advance, and every planned step appears."""
    from planar_biped.sequence import load_sequence

    sequence = load_sequence(sequence_file)
    robot = robot_of(sequence.source)
    frames, labels = sequence_frames(sequence, robot, before=2, after=3, fps=1000.0)
    assert np.all(np.diff(frames.t) > 0) and frames.q[-1, 0] > frames.q[0, 0] + 2.0
    jump = np.abs(np.diff(frames.q, axis=0)).max()
    assert jump < 0.02, jump  # [m, rad] per ms
    assert len(set(labels)) == 2 + len(sequence.steps) + 3


@pytest.mark.slow
def test_cli_replays_a_sequence_as_one_offline_page(sequence_file: Path, tmp_path: Path) -> None:
    out = tmp_path / "seq.html"
    assert main(["replay", str(sequence_file), "--html", str(out)]) == 0
    page = out.read_text()
    assert "<script src" not in page and "transition 1 (step 3)" in page
    status = json.loads(page.split("const status = ", 1)[1].split(";\n", 1)[0])
    assert status["t"][-1] > 1.0 and len(status["phase"]) == len(status["t"])
    assert main(["replay", str(sequence_file)]) == 2  # a sequence needs --html
