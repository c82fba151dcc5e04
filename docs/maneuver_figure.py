"""docs/transition_maneuver.png: walk -> transition -> run at 2 m/s (COM height, trunk pitch),
docs/replay_walking.png: the 2 m/s walk replayed in the offline meshcat page, as headless
Chromium draws it, and docs/maneuvers.json: the transition maneuvers' numbers that
docs/results.md quotes (its "maneuvers" block).

    python docs/maneuver_figure.py OUT_FOLDER [--no-screenshot]

Writes into OUT_FOLDER (docs/regenerate.py copies the figures and maneuvers.json into docs/);
the commands are the ones the README and docs/results.md show, run in OUT_FOLDER as a user
would, and maneuvers.json records them. ``--no-screenshot`` skips the replay screenshot
(which needs chromium).
"""

from __future__ import annotations

import argparse
import json
import shutil
import subprocess
import sys
from pathlib import Path

SPEED = 2.0  # [m/s] the maneuvers at one speed, and the figure
SLOW, FAST = 1.8, 2.2  # [m/s] walking at SLOW -> running at FAST and back


def _run(out: Path, *command: str) -> str:
    """Run ``command`` in ``out``; the command as a user types it."""
    print("$", " ".join(command), flush=True)
    subprocess.run(command, check=True, cwd=out)
    return " ".join(command)


def _gait(out: Path, gait: str, speed: float, name: str) -> tuple[str, dict]:
    """Optimize one periodic gait into ``name``; the name and its entry of maneuvers.json."""
    command = _run(out, "planar-biped", "optimize", gait, "--speed", f"{speed}", "--out", name)
    doc = json.loads((out / name).read_text(encoding="utf-8"))
    entry = {"gait": gait, "speed": doc["speed"], "cot": doc["metrics"]["cot"]}
    return name, {**entry, "converged": doc["converged"], "command": command}


def _maneuver(out: Path, source: str, target: str, seq: str, *options: str) -> dict:
    """One ``transition`` command's sequence file as an entry of maneuvers.json."""
    command = _run(out, "planar-biped", "transition", source, target, *options, "--out", seq)
    doc = json.loads((out / seq).read_text(encoding="utf-8"))
    return {
        "direction": doc["direction"],
        "from_speed": doc["from"]["speed"],
        "to_speed": doc["to"]["speed"],
        "steps": len(doc["steps"]),
        "cot": doc["metrics"]["cot"],
        "converged": doc["converged"],
        "command": command,
    }


def _simulation(out: Path, seq: str, report: str) -> dict:
    """``simulate SEQ --report``: how closely the steps after the transition reproduce the
    target orbit (worst relative errors of their duration and speed)."""
    from planar_biped.cli import build_parser

    before, after = "3", "5"
    command = _run(out, "planar-biped", "simulate", seq, "--steps-before", before,
                   "--steps-after", after, "--report", report)  # fmt: skip
    doc = json.loads((out / report).read_text(encoding="utf-8"))
    errors = doc["target_errors"]
    parser = build_parser()  # the perturbation the command ran with: its default
    sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    return {
        "sequence": seq,
        "target_gait": doc["target"]["gait"],
        "steps_before": int(before),
        "steps_after": len(errors),
        "perturb": sub.choices["simulate"].get_default("perturb"),
        "worst_duration_error": max(abs(e["duration"]) for e in errors),
        "worst_speed_error": max(abs(e["speed"]) for e in errors),
        "matches_target": doc["matches_target"],
        "failure": doc["failure"],
        "command": command,
    }


def maneuvers(out: Path) -> dict:
    """Optimize the gaits and the maneuvers, simulate the walk -> run one: maneuvers.json."""
    walk, walking = _gait(out, "walking", SPEED, "w.json")
    run, running = _gait(out, "running", SPEED, "r.json")
    slow, slow_walking = _gait(out, "walking", SLOW, "w_slow.json")
    fast, fast_running = _gait(out, "running", FAST, "r_fast.json")
    doc = {
        "gaits": [walking, running, slow_walking, fast_running],
        "walk_to_run": _maneuver(out, walk, run, "t.json"),
        "run_to_walk": _maneuver(out, run, walk, "rw.json"),
        "run_to_walk_two_steps": _maneuver(out, run, walk, "rw2.json", "--steps", "2"),
        "walk_to_run_slow_fast": _maneuver(out, slow, fast, "t_slow_fast.json"),
        "run_to_walk_fast_slow": _maneuver(out, fast, slow, "t_fast_slow.json"),
        "simulation": _simulation(out, "t.json", "rep.json"),
    }
    commands = [e["command"] for e in doc["gaits"]]
    commands += [v["command"] for k, v in doc.items() if k != "gaits"]
    return {"commands": commands, **doc}


def _screenshot(out: Path, walk: str) -> None:
    html = out / "r.html"
    _run(out, "planar-biped", "replay", walk, "--html", html.name)
    chromium = shutil.which("chromium") or shutil.which("chromium-browser")
    if chromium is None:
        raise SystemExit("docs/replay_walking.png needs chromium (apt-get install chromium)")
    png = out / "replay_walking.png"
    url = html.as_uri() + "#t=0.15"
    command = [chromium, "--headless", "--no-sandbox", "--disable-gpu", "--no-first-run",
               f"--user-data-dir={out / 'profile'}", "--virtual-time-budget=3000",
               f"--screenshot={png}", "--window-size=800,600", url]  # fmt: skip
    print("$", " ".join(command), flush=True)
    subprocess.run(command, capture_output=True)  # its exit status varies; the file tells
    if not png.is_file():
        raise SystemExit("chromium wrote no screenshot of the replay")


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("out", type=Path, help="output folder")
    parser.add_argument("--no-screenshot", action="store_true", help="skip replay_walking.png")
    args = parser.parse_args(argv)
    out = args.out.resolve()
    out.mkdir(parents=True, exist_ok=True)
    doc = maneuvers(out)
    (out / "maneuvers.json").write_text(json.dumps(doc, indent=1) + "\n", encoding="utf-8")
    print(f"wrote {out / 'maneuvers.json'}")
    _run(out, sys.executable, "-m", "planar_biped.viz.sequence_plots", "t.json",
         "transition_maneuver.png", "--before", "3", "--after", "3")  # fmt: skip
    if not args.no_screenshot:
        _screenshot(out, "w.json")


if __name__ == "__main__":
    main()
