"""The sweep: speed parsing, the continuations, the transition, resumption, interruption and
Dask execution."""

from __future__ import annotations

import dataclasses
import itertools
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from support.gaits import optimal_gait

from planar_biped.defaults import DEFAULT_SETTINGS
from planar_biped.errors import BadInput
from planar_biped.gait import load_gait, save_gait
from planar_biped.study.continuation import continuation_chains
from planar_biped.study.results import Point, transition
from planar_biped.study.sweep import parse_speeds, run_sweep


def test_parse_speeds_range_is_inclusive() -> None:
    """start:stop:step includes both ends and has the expected count (11 for the default)."""
    speeds = parse_speeds("1.5:2.5:0.1")
    assert len(speeds) == 11 and speeds[0] == 1.5 and speeds[-1] == 2.5
    assert parse_speeds("2.0,1.5") == [1.5, 2.0]


@pytest.mark.parametrize("text", ["1.5:2.5", "2.5:1.5:0.1", "1:2:0", "a:b:c", "-1,2", "", "0"])
def test_parse_speeds_rejects_malformed_ranges(text: str) -> None:
    """A malformed --speeds is a one-line BadInput, never a traceback from float()."""
    with pytest.raises(BadInput, match="speeds"):
        parse_speeds(text)


def _points(gait: str, cots: dict[float, float]) -> list[Point]:
    return [Point(gait, v, converged=True, metrics={"cot": c}) for v, c in cots.items()]


@pytest.mark.parametrize("count", [1, 2, 3, 4, 11])
def test_every_speed_is_reached_from_both_sides(count: int) -> None:
    """Each chain steps between neighbouring speeds; every speed but the seed is solved by two
    chains, one arriving from each side (the range's ends: from the default guess), the seed
    by three (the default guess, and one chain from each end)."""
    speeds = [round(1.5 + 0.1 * k, 1) for k in range(count)]
    chains = continuation_chains(speeds)
    seed = chains[0].speeds[0]
    for chain in chains:
        index = [speeds.index(v) for v in chain.speeds]
        steps = [b - a for a, b in itertools.pairwise(index)]
        assert len(set(steps)) <= 1 and set(steps) <= {-1, 1}
    for v in speeds:
        arrivals = []
        for chain in chains:
            if v not in chain.speeds:
                continue
            k = chain.speeds.index(v)
            before = chain.speeds[k - 1] if k else (seed if chain.after == 0 else None)
            arrivals.append("cold" if before is None else "below" if before < v else "above")
        if v == seed:  # and from each side that has speeds
            expected = {"cold"} | ({"below"} if v > speeds[0] else set())
            expected |= {"above"} if v < speeds[-1] else set()
        else:  # from both sides, an end of the range from the default guess instead
            ends = {speeds[0]: "below", speeds[-1]: "above"}
            expected = {"below", "above", "cold"} - ({ends[v]} if v in ends else {"cold"})
        assert sorted(arrivals) == sorted(expected), (v, arrivals)


@pytest.mark.slow
@pytest.mark.parametrize(
    ("gait", "speeds"), [("walking", "2.3:2.5:0.1"), ("running", "2.2:2.4:0.1")]
)
def test_a_random_start_at_every_point_finds_no_cheaper_gait(
    tmp_path: Path, gait: str, speeds: str
) -> None:
    """The default sweep leaves nothing to find: with one more (random) start per point no gait
    is cheaper by 0.1 % (where the continuation from one side alone settled 0.2 % dearer)."""
    options = {"speeds": parse_speeds(speeds), "gaits": [gait], "figures": False,
               "maneuvers": False, "progress": lambda _: None}  # fmt: skip
    default = run_sweep(tmp_path / "default", **options)
    more = run_sweep(tmp_path / "more", **options, starts=2)
    for a, b in zip(default.points[gait], more.points[gait], strict=True):
        assert a.converged and b.converged
        assert a.starts["starts"] in (2, 3) and b.starts["starts"] == a.starts["starts"] + 1
        assert b.metrics["cot"] >= a.metrics["cot"] * (1 - 1e-3), a.speed


def test_transition_is_the_interpolated_crossing() -> None:
    """Linear curves crossing at 2.05 m/s give a transition at 2.05 m/s and the cost there."""
    speeds = [1.8, 1.9, 2.0, 2.1, 2.2]
    walk = {v: 0.10 + 0.20 * (v - 2.05) for v in speeds}
    run = {v: 0.10 + 0.05 * (v - 2.05) for v in speeds}
    point, reason = transition({"walking": _points("walking", walk),
                                "running": _points("running", run)})  # fmt: skip
    assert reason == ""
    assert point["speed"] == pytest.approx(2.05)
    assert point["cot"] == pytest.approx(0.10)


def test_transition_ignores_failed_points_and_reports_no_crossing() -> None:
    """Unconverged points are never used; no crossing gives None with the reason."""
    walk = _points("walking", {1.5: 0.2, 2.0: 0.3})
    run = _points("running", {1.5: 0.1, 2.0: 0.1})
    run.append(Point("running", 2.5, converged=False, metrics={"cot": 99.0}))
    point, reason = transition({"walking": walk, "running": run})
    assert point is None and "running is cheaper" in reason


@pytest.mark.slow
def test_sweep_writes_outputs_and_resumes_without_recomputing(tmp_path: Path) -> None:
    """A second sweep over the same folder reuses every converged gait (nothing optimized)."""
    result = run_sweep(tmp_path, speeds=[1.9, 2.0], gaits=["walking"], progress=lambda _: None)
    assert result.computed == 2 and result.reused == 0
    doc = json.loads((tmp_path / "sweep.json").read_text())
    assert doc["format"] == "planar_biped.sweep" and doc["version"] == 1
    assert [p["converged"] for p in doc["gaits"]["walking"]] == [True, True]
    for p in doc["gaits"]["walking"]:
        assert load_gait(tmp_path / p["gait_file"]).converged
    assert (tmp_path / "sweep.csv").read_text().count("\n") == 3
    assert (tmp_path / "table1.md").is_file() and (tmp_path / "fig3a_cot_vs_speed.png").is_file()
    stamps = {p: p.stat().st_mtime_ns for p in (tmp_path / "gaits").iterdir()}
    again = run_sweep(tmp_path, speeds=[1.9, 2.0], gaits=["walking"], progress=lambda _: None)
    assert again.computed == 0 and again.reused == 2
    assert {p: p.stat().st_mtime_ns for p in (tmp_path / "gaits").iterdir()} == stamps


def _sweep_at_2(folder: Path, **settings: float):
    """A walking sweep at 2 m/s into ``folder`` with these NLP settings (no figures)."""
    return run_sweep(
        folder, speeds=[2.0], gaits=["walking"], figures=False, maneuvers=False,
        settings=dataclasses.replace(DEFAULT_SETTINGS, **settings), progress=lambda _: None,
    )  # fmt: skip


def test_a_folder_of_gaits_with_other_nlp_settings_is_refused(tmp_path: Path) -> None:
    """Gaits of the 2 cm clearance are not overwritten by a 5 cm sweep: BadInput naming it."""
    save_gait(optimal_gait("walking", 2.0), tmp_path / "gaits" / "walking_2.000.json")
    with pytest.raises(BadInput, match=r"clearance \(0.02, here 0.05\)"):
        _sweep_at_2(tmp_path, clearance=0.05)
    assert load_gait(tmp_path / "gaits" / "walking_2.000.json").parameters["clearance"] == 0.02


def test_walking_is_reused_whatever_the_shortest_flight_and_sweep_json_records_it(
    tmp_path: Path,
) -> None:
    """Walking has no flight: its gait is reused by a sweep of another min_flight, and the
    sweep's settings are in sweep.json (a later sweep of other settings is refused)."""
    save_gait(optimal_gait("walking", 2.0), tmp_path / "gaits" / "walking_2.000.json")
    result = _sweep_at_2(tmp_path, min_flight=0.05)
    assert result.computed == 0 and result.reused == 1
    doc = json.loads((tmp_path / "sweep.json").read_text())
    assert doc["settings"] == dict(dataclasses.asdict(DEFAULT_SETTINGS), min_flight=0.05)
    with pytest.raises(BadInput, match="min_flight"):
        _sweep_at_2(tmp_path)


def test_an_interrupt_swallowed_by_c_code_still_stops_the_sweep(tmp_path, monkeypatch) -> None:
    """A SIGTERM whose exception C code swallowed (CasADi does inside IPOPT's evaluations)
    stops the sweep after the task it landed in; the points finished are kept."""
    from planar_biped.study import continuation
    from planar_biped.study.results import SweepInterrupted

    ran = []

    def swallowing(task):
        if len(ran) == 3:  # the fourth of seven tasks: the one that completes 1.8 m/s
            try:
                os.kill(os.getpid(), signal.SIGTERM)
            except KeyboardInterrupt:
                pass
        ran.append(task.speed)
        return continuation.run_task.__wrapped__(task)

    swallowing.__wrapped__ = continuation.run_task
    monkeypatch.setattr(continuation, "run_task", swallowing)
    before = signal.getsignal(signal.SIGTERM)  # a background kernel build may guard it
    with pytest.raises(SweepInterrupted) as stop:
        run_sweep(tmp_path, speeds=[1.8, 1.9, 2.0], gaits=["walking"], figures=False,
                  progress=lambda _: None)  # fmt: skip
    assert stop.value.signum == signal.SIGTERM
    assert len(ran) == 4  # no task after the one the signal landed in
    kept = [p.speed for p in stop.value.result.points["walking"] if p.converged]
    assert kept == [1.8]  # the point it completed is kept
    assert [p.name for p in (tmp_path / "gaits").glob("walking_*.json")] == ["walking_1.800.json"]
    assert signal.getsignal(signal.SIGTERM) in (before, signal.SIG_DFL)  # the handler put back


def _ctrl_c_default() -> None:
    signal.signal(signal.SIGINT, signal.SIG_DFL)


@pytest.mark.slow
def test_interrupted_sweep_keeps_finished_gaits_and_resumes(tmp_path: Path) -> None:
    """SIGINT mid-sweep: exit 130, every file intact, and a rerun recomputes no finished gait."""
    out = tmp_path / "sweep"
    # eleven speeds: the signal lands among the points, not as the process ends
    cmd = [sys.executable, "-m", "planar_biped.cli", "sweep", "--speeds", "1.5:2.5:0.1",
           "--gaits", "walking", "--out", str(out)]  # fmt: skip
    env = {**os.environ, "PYTHONPATH": str(Path(__file__).resolve().parents[2])}
    # Ctrl-C's default disposition in the child: a suite run in the background (``pytest &``)
    # passes SIGINT on ignored, and Python then never raises KeyboardInterrupt
    proc = subprocess.Popen(cmd, stderr=subprocess.PIPE, text=True, env=env,
                            preexec_fn=_ctrl_c_default)  # fmt: skip
    deadline = time.time() + 300
    while time.time() < deadline and not list((out / "gaits").glob("walking_*.json")):
        time.sleep(0.02)
    assert list((out / "gaits").glob("walking_*.json")), "no gait finished in 300 s"
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 130, err
    assert "interrupted" in err and "Traceback" not in err
    finished = sorted((out / "gaits").glob("walking_*.json"))
    assert not list(out.rglob("*.tmp")), "a temporary file was left behind"
    stamps = {p.name: p.stat().st_mtime_ns for p in finished}
    for p in finished:
        load_gait(p)  # no partial file
    json.loads((out / "sweep.json").read_text())
    lines: list[str] = []
    result = run_sweep(out, speeds=parse_speeds("1.5:2.5:0.1"), gaits=["walking"],
                       progress=lines.append, figures=False)  # fmt: skip
    assert result.reused == len([p for p in finished if "unconverged" not in p.name])
    assert result.computed == 11 - result.reused
    for p in finished:
        assert p.stat().st_mtime_ns == stamps[p.name] or "unconverged" in p.name


@pytest.mark.slow
def test_sweep_runs_on_a_dask_cluster(tmp_path: Path) -> None:
    """--scheduler sends the work to an existing Dask cluster and gives the same result."""
    distributed = pytest.importorskip("distributed")
    with distributed.LocalCluster(n_workers=1, threads_per_worker=1, processes=False,
                                  dashboard_address=None) as cluster:  # fmt: skip
        result = run_sweep(tmp_path, speeds=[2.0], gaits=["walking"],
                           scheduler=cluster.scheduler_address, figures=False,
                           progress=lambda _: None)  # fmt: skip
    assert result.computed == 1
    assert result.points["walking"][0].converged


def test_an_interrupt_inside_a_c_extension_stops_the_study_not_the_point() -> None:
    """Ctrl-C (or SIGTERM) while CasADi's SWIG code runs surfaces as a SystemError caused by
    it; a sweep run inline (one job) reported that as one point's internal error and went on
    (the interruption test found it: exit 0 instead of 130). It now stops the study."""
    from planar_biped.study.executor import Terminated, _outcome

    def interrupted_in_c():
        try:
            raise Terminated(signal.SIGTERM)
        except KeyboardInterrupt as stop:
            message = "<function DM.__array__> returned a result with an exception set"
            raise SystemError(message) from stop

    with pytest.raises(Terminated):
        _outcome(interrupted_in_c)
    assert "internal error (ZeroDivisionError" in _outcome(lambda: 1 / 0)["reason"]
