"""Hardening III (issue 36), gait files: parameters that cannot rebuild an orbit are refused
where the file is read, in one line naming the field, exit 2.

Each case reproduces a finding of the issue's probe and failed before its fix: ``theta_plus``
1e300, a nested ``alpha``, NaN in ``alpha`` and a negative ``flight_duration`` gave internal
errors or exit 1 (the simulation ran, or crashed, on them).
"""

from __future__ import annotations

import copy
import dataclasses
import json
import math
from pathlib import Path
from typing import Any

import pytest
from support.gaits import optimal_gait

from planar_biped.cli import main
from planar_biped.errors import GaitFileError
from planar_biped.gait import load_gait
from planar_biped.hzd.gait_parameters import DEGREE_KEYS, MAX_DEGREE
from planar_biped.hzd.orbits import ORBITS

ERROR = "planar-biped: error: "


@pytest.fixture(scope="module")
def docs() -> dict[str, dict[str, Any]]:
    """The gait-file contents of the optimal walking and running gaits at 2 m/s."""
    return {kind: optimal_gait(kind, 2.0).to_dict() for kind in ("walking", "running")}


def _edited(doc: dict[str, Any], **parameters: Any) -> dict[str, Any]:
    out = copy.deepcopy(doc)
    out["parameters"].update(parameters)
    return out


def _write(tmp_path: Path, doc: dict[str, Any]) -> Path:
    path = tmp_path / "gait.json"
    path.write_text(json.dumps(doc), encoding="utf-8")  # NaN written as JSON's NaN
    return path


def _alpha(doc: dict[str, Any]) -> list[list[float]]:
    return copy.deepcopy(doc["parameters"]["alpha"])


CASES = {  # name: (gait, edit of the parameters, words of the message)
    "theta_plus 1e300": ("walking", lambda d: {"theta_plus": 1e300}, "theta_plus is 1e+300"),
    "nested alpha": ("walking", lambda d: {"alpha": [_alpha(d)]}, "parameters.alpha must be"),
    "NaN in alpha": (
        "walking",
        lambda d: {"alpha": [[math.nan, *_alpha(d)[0][1:]], *_alpha(d)[1:]]},
        "alpha[0][0] must be a finite number",
    ),
    "negative flight": ("running", lambda d: {"flight_duration": -0.02}, "flight_duration is"),
    "ragged alpha": (
        "running",
        lambda d: {"alpha": [_alpha(d)[0][:-1], *_alpha(d)[1:]]},
        "parameters.alpha must be",
    ),
    "alpha of another degree": (
        "walking",
        lambda d: {"alpha": [[*row, row[-1]] for row in _alpha(d)]},
        "not the degree",
    ),
    "alpha 1e3 rad": (
        "walking",
        lambda d: {"alpha": [[1e3, *_alpha(d)[0][1:]], *_alpha(d)[1:]]},
        "beyond ±2π",
    ),
    "theta in reverse": (
        "walking",
        lambda d: {
            "theta_plus": d["parameters"]["theta_minus"],
            "theta_minus": d["parameters"]["theta_plus"],
        },
        "not below theta_minus",
    ),
    "delta a string": ("running", lambda d: {"delta": "0.96"}, "delta must be a finite"),
    "L_minus infinite": ("walking", lambda d: {"L_minus": math.inf}, "L_minus must be a finite"),
    "flight of an hour": ("running", lambda d: {"flight_duration": 3600.0}, "at most 10 s"),
    "degree beyond the maximum": (
        "walking",
        lambda d: {"alpha": [row + [row[-1]] * (MAX_DEGREE) for row in _alpha(d)]},
        f"degree 1 to {MAX_DEGREE}",
    ),
}


@pytest.mark.parametrize("name", list(CASES))
def test_malformed_parameters_are_refused_where_the_file_is_read(
    tmp_path: Path, docs: dict[str, dict[str, Any]], name: str
) -> None:
    gait, edit, words = CASES[name]
    path = _write(tmp_path, _edited(docs[gait], **edit(docs[gait])))
    with pytest.raises(GaitFileError) as caught:
        load_gait(path)
    message = str(caught.value)
    assert "\n" not in message and message.startswith(str(path)), message
    assert words in message, message


def test_a_missing_parameter_is_named(tmp_path: Path, docs: dict[str, dict[str, Any]]) -> None:
    doc = copy.deepcopy(docs["running"])
    del doc["parameters"]["alpha_flight"]
    with pytest.raises(GaitFileError, match="parameters lack 'alpha_flight'"):
        load_gait(_write(tmp_path, doc))


@pytest.mark.parametrize(
    "name", ["theta_plus 1e300", "nested alpha", "NaN in alpha", "negative flight"]
)
def test_simulate_and_replay_exit_2_in_one_line_on_malformed_parameters(
    tmp_path: Path, docs: dict[str, dict[str, Any]], name: str, capfd: pytest.CaptureFixture[str]
) -> None:
    """The issue's four cases, through the commands a user runs on a file."""
    gait, edit, words = CASES[name]
    path = _write(tmp_path, _edited(docs[gait], **edit(docs[gait])))
    html = tmp_path / "replay.html"
    for argv in (
        ["simulate", str(path), "--steps", "2"],
        ["replay", str(path), "--html", str(html)],
    ):
        code = main(argv)
        err = capfd.readouterr().err.strip()
        assert code == 2, (argv, err)
        assert "\n" not in err and err.startswith(ERROR) and words in err, err
    assert not html.exists()


def test_the_optimizers_gaits_pass_the_check(
    tmp_path: Path, docs: dict[str, dict[str, Any]]
) -> None:
    """The check refuses nothing an optimization writes (walking and running at 2 m/s)."""
    for doc in docs.values():
        assert load_gait(_write(tmp_path, doc)).parameters == doc["parameters"]


def test_the_checked_fields_are_the_orbits_fields() -> None:
    """The Bézier points the check knows are the orbits' array fields."""
    arrays = {
        f.name for orbit in ORBITS.values() for f in dataclasses.fields(orbit)
        if f.name.startswith("alpha")
    }  # fmt: skip
    assert arrays == set(DEGREE_KEYS)
