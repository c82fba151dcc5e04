"""docs/transition_maneuver.png: walk -> transition -> run at 2 m/s (COM height, trunk pitch),
and docs/replay_walking.png: the 2 m/s walk replayed in the offline meshcat page, as headless
Chromium draws it.

    python docs/maneuver_figure.py OUT_FOLDER

Writes into OUT_FOLDER (docs/regenerate.py copies the figures into docs/); the commands are
the ones the README shows.
"""

from __future__ import annotations

import shutil
import subprocess
import sys
from pathlib import Path


def _run(*command: str) -> None:
    print("$", " ".join(command), flush=True)
    subprocess.run(command, check=True)


def main(out: Path) -> None:
    out.mkdir(parents=True, exist_ok=True)
    walk, run, seq = out / "w.json", out / "r.json", out / "t.json"
    _run("planar-biped", "optimize", "walking", "--speed", "2.0", "--out", str(walk))
    _run("planar-biped", "optimize", "running", "--speed", "2.0", "--out", str(run))
    _run("planar-biped", "transition", str(walk), str(run), "--out", str(seq))
    _run(sys.executable, "-m", "planar_biped.viz.sequence_plots", str(seq),
         str(out / "transition_maneuver.png"), "--before", "3", "--after", "3")  # fmt: skip
    html = out / "r.html"
    _run("planar-biped", "replay", str(walk), "--html", str(html))
    chromium = shutil.which("chromium") or shutil.which("chromium-browser")
    if chromium is None:
        raise SystemExit("docs/replay_walking.png needs chromium (apt-get install chromium)")
    png = out / "replay_walking.png"
    url = html.resolve().as_uri() + "#t=0.15"
    command = [chromium, "--headless", "--no-sandbox", "--disable-gpu", "--no-first-run",
               f"--user-data-dir={out / 'profile'}", "--virtual-time-budget=3000",
               f"--screenshot={png}", "--window-size=800,600", url]  # fmt: skip
    print("$", " ".join(command), flush=True)
    subprocess.run(command, capture_output=True)  # its exit status varies; the file tells
    if not png.is_file():
        raise SystemExit("chromium wrote no screenshot of the replay")


if __name__ == "__main__":
    main(Path(sys.argv[1]))
