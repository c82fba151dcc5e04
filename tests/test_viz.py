"""Replay (planar_biped.viz): tiling of steps, the offline HTML file, and its rendering.

The optimizer does not exist yet, so the gait is SYNTHETIC (kinematically plausible, not a
solution of the equations of motion): :func:`synthetic_gait` builds and saves it. To replay a
real gait instead, make :func:`gait_path` return that file's path.
"""

from __future__ import annotations

import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from planar_biped.cli import main
from planar_biped.errors import BadInput
from planar_biped.gait import METRICS, Gait, Trajectory, load_gait, save_gait
from planar_biped.model.robot import load_robot

STEP_LENGTH = 0.5  # [m]
STEP_DURATION = 0.5  # [s]
N_SAMPLES = 200


def synthetic_gait(tmp_path: Path, *, grf: np.ndarray | None = None) -> Path:
    """A synthetic walking step of human_five_link at 1 m/s, saved as a gait file; its path.

    Leg 0 is the stance leg: its thigh sweeps from foot-ahead to foot-behind while the swing
    leg does the opposite with its knee bending (0.1 -> 0.9 -> 0.1 rad), the trunk pitched
    0.05 rad forward. The base (x, z) keeps the stance foot at the world origin; at the end the
    swing foot is on the ground ``STEP_LENGTH`` ahead, so the next step is the same motion with
    the legs swapped. v and a are np.gradient of q; u and grf are zero unless grf is given.
    """
    robot = load_robot("human_five_link")
    (thigh, shank), _ = robot.segment_lengths()
    knee0, pitch = 0.1, 0.05
    # hip-to-foot distance and its angle from the thigh for a knee bent by knee0
    reach = float(np.hypot(thigh + shank * np.cos(knee0), shank * np.sin(knee0)))
    offset = float(np.arctan2(shank * np.sin(knee0), thigh + shank * np.cos(knee0)))
    theta = float(np.arcsin(STEP_LENGTH / (2.0 * reach)))  # half the angle between the legs

    t = np.linspace(0.0, STEP_DURATION, N_SAMPLES)
    s = t / STEP_DURATION
    leg_angle = -theta + 2.0 * theta * s  # stance hip-to-foot angle about +y (world) [rad]
    stance_leg, swing_leg = robot.legs
    q = np.zeros((N_SAMPLES, 7))
    q[:, 2] = pitch
    q[:, stance_leg.hip_index] = stance_leg.hip_sign * (leg_angle - offset - pitch)
    q[:, stance_leg.knee_index] = stance_leg.knee_sign * knee0
    q[:, swing_leg.hip_index] = swing_leg.hip_sign * (-leg_angle - offset - pitch)
    q[:, swing_leg.knee_index] = swing_leg.knee_sign * (knee0 + 0.8 * np.sin(np.pi * s))
    for i in range(N_SAMPLES):
        foot = robot.foot_position(q[i], 0)
        q[i, 0] -= foot[0]
        q[i, 1] -= foot[1]
    v = np.gradient(q, t, axis=0)
    a = np.gradient(v, t, axis=0)
    trajectory = Trajectory(
        coordinates=robot.coordinates,
        legs=((stance_leg.hip, stance_leg.knee), (swing_leg.hip, swing_leg.knee)),
        feet=(stance_leg.foot, swing_leg.foot),
        t=t,
        phase=("stance",) * N_SAMPLES,
        q=q,
        v=v,
        a=a,
        u=np.zeros((N_SAMPLES, 4)),
        grf=np.zeros((N_SAMPLES, 2)) if grf is None else np.broadcast_to(grf, (N_SAMPLES, 2)),
        stance_leg=0,
    )
    metrics = {
        "cot": 0.2,
        "w_stat": 0.05,
        "w_imp": 0.02,
        "w_mech_neg": 0.03,
        "delta": 0.95,
        "u_max": 150.0,
        "u_max_hip": 150.0,
        "u_max_knee": 90.0,
        "step_length": STEP_LENGTH,
        "step_frequency": 1.0 / STEP_DURATION,
        "step_duration": STEP_DURATION,
        "stance_duration": STEP_DURATION,
        "flight_duration": 0.0,
    }
    assert set(metrics) == set(METRICS)
    gait = Gait(
        gait="walking",
        speed=STEP_LENGTH / STEP_DURATION,
        c_P=0.01,
        mu=0.8,
        converged=False,  # not an optimizer result
        robot={
            "name": "human_five_link",
            "urdf": "human_five_link",
            "urdf_sha256": robot.urdf_sha256,
            "mass": 80.0,
        },
        metrics=metrics,
        parameters={"method": "synthetic"},  # no orbit: a kinematic step, not an HZD optimum
        trajectory=trajectory,
    )
    return save_gait(gait, tmp_path / "synthetic_walking.json")


@pytest.fixture(scope="module")
def gait_path(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The gait file every test replays (swap in a real gait file here when there is one)."""
    return synthetic_gait(tmp_path_factory.mktemp("gait"))


@pytest.fixture(scope="module")
def robot():
    return load_robot("human_five_link")


@pytest.fixture(scope="module")
def recorded(gait_path, robot):
    from planar_biped.viz import replay

    return replay(load_gait(gait_path), robot=robot)


def test_drawing_the_frames_reports_progress(gait_path, robot, monkeypatch):
    """A long replay says how far it is while it draws its frames (a 200-step page took 43 s
    on a loaded machine with no output): ``[k/n] frames drawn`` lines, k rising to below n."""
    from planar_biped.viz import meshcat_viewer

    monkeypatch.setattr(meshcat_viewer, "PROGRESS_EVERY", 0.0)
    lines: list[str] = []
    page = meshcat_viewer.replay(load_gait(gait_path), robot=robot, steps=2, progress=lines.append)
    counts = [tuple(map(int, re.match(r"\[(\d+)/(\d+)\] frames drawn", s).groups())) for s in lines]
    n = len(page.frames.t)
    assert counts and all(total == n for _, total in counts)
    assert [k for k, _ in counts] == sorted({k for k, _ in counts}) and counts[-1][0] < n


def test_synthetic_gait_is_a_step_of_the_stated_length(gait_path, robot):
    """The fixture: stance foot at the origin all step; swing foot lands step_length ahead."""
    gait = load_gait(gait_path)
    q = gait.trajectory.q
    for i in (0, N_SAMPLES // 2, -1):
        np.testing.assert_allclose(robot.foot_position(q[i], 0), [0.0, 0.0], atol=1e-12)
    np.testing.assert_allclose(robot.foot_position(q[-1], 1), [STEP_LENGTH, 0.0], atol=1e-9)
    assert robot.foot_position(q[N_SAMPLES // 2], 1)[1] > 0.05  # swing foot clears the ground
    np.testing.assert_allclose(robot.swap_legs(q[-1])[2:], q[0][2:], atol=1e-12)


def test_steps_of_tiles_steps_with_swapped_legs_and_shifted_x(gait_path, robot):
    """Step k is step 0 shifted k*step_length in x and k*step_duration in time, legs swapped."""
    from planar_biped.viz.frames import steps_of

    gait = load_gait(gait_path)
    steps, fps = 4, 30
    t, q, stance_foot, grf = steps_of(gait, steps, fps=fps, robot=robot)
    assert len(t) == round(fps * steps * STEP_DURATION) + 1
    assert q.shape == (len(t), 7) and stance_foot.shape == grf.shape == (len(t), 2)
    np.testing.assert_allclose(np.diff(t), 1.0 / fps)
    per_step = int(np.rint(fps * STEP_DURATION))  # frames per step (15)
    q0 = gait.trajectory.q[0]
    for k in range(steps):
        i = k * per_step
        expected = robot.swap_legs(q0) if k % 2 else q0.copy()
        expected[0] += k * STEP_LENGTH
        np.testing.assert_allclose(q[i], expected, atol=1e-9)
        # the stance foot of step k is on the ground, k step lengths ahead
        np.testing.assert_allclose(stance_foot[i], [k * STEP_LENGTH, 0.0], atol=1e-9)
    # the hips really exchange: leg 0's hip in step 1 is leg 1's hip in step 0
    hip0, hip1 = robot.legs[0].hip_index, robot.legs[1].hip_index
    assert q[per_step + 3, hip0] == pytest.approx(q[3, hip1], abs=1e-9)
    assert q[per_step + 3, hip1] == pytest.approx(q[3, hip0], abs=1e-9)
    # the base advances by one step length per step: 1 m/s on average
    assert q[-1, 0] - q[0, 0] == pytest.approx(steps * STEP_LENGTH, abs=1e-6)


def test_steps_of_slowdown_gives_more_frames_of_the_same_motion(gait_path, robot):
    """slowdown=2 samples gait time twice as densely; the motion itself is unchanged."""
    from planar_biped.viz.frames import steps_of

    gait = load_gait(gait_path)
    fast = steps_of(gait, 2, fps=30, robot=robot)
    slow = steps_of(gait, 2, fps=30, slowdown=2.0, robot=robot)
    assert len(slow.t) == 2 * (len(fast.t) - 1) + 1
    np.testing.assert_allclose(slow.q[::2], fast.q, atol=1e-12)


def test_steps_of_rejects_bad_arguments(gait_path, robot):
    """steps < 1 or a non-positive fps is a one-line BadInput."""
    from planar_biped.viz.frames import steps_of

    gait = load_gait(gait_path)
    with pytest.raises(BadInput, match="steps"):
        steps_of(gait, 0, robot=robot)
    with pytest.raises(BadInput, match="fps"):
        steps_of(gait, 2, fps=0.0, robot=robot)


def test_html_is_self_contained_and_holds_the_animation(recorded):
    """No http(s) URL except the XHTML namespace, no <script src>, one set_animation command."""
    page = recorded.html
    urls = set(re.findall(r"https?://[^\s\"'<>)]*", page))
    assert urls <= {"http://www.w3.org/1999/xhtml"}, urls
    assert not re.search(r"<script[^>]*\bsrc\s*=", page, flags=re.IGNORECASE)
    assert "<link" not in page.lower()
    assert "MeshCat.Viewer" in page and "handle_command_bytearray" in page
    import base64
    import json

    import umsgpack

    blob = re.search(r"var commands = (\[.*?\]);", page, flags=re.DOTALL).group(1)
    commands = [umsgpack.unpackb(base64.b64decode(c)) for c in json.loads(blob)]
    animations = [c for c in commands if c["type"] == "set_animation"]
    assert len(animations) == 1
    paths = {a["path"] for a in animations[0]["animations"]}
    assert any("/planar_biped/robot/visuals/" in p for p in paths)
    assert "/meshcat/planar_biped/stance_foot" in paths
    assert "/meshcat/planar_biped" in paths  # the scene shifts so the camera follows the robot
    n_frames = len(recorded.frames.t)
    track = next(
        t
        for a in animations[0]["animations"]
        if a["path"] == "/meshcat/planar_biped/stance_foot"
        for t in a["clip"]["tracks"]
        if t["name"] == ".position"
    )
    assert len(track["keys"]) == n_frames == 6 * 15 + 1


def test_replay_object_displays_inline_and_saves(recorded, tmp_path):
    """Replay has _repr_html_ (an iframe srcdoc) and save() writes the same page."""
    snippet = recorded._repr_html_()
    assert snippet.startswith("<iframe srcdoc=") and "MeshCat" in snippet
    path = recorded.save(tmp_path / "sub" / "r.html")
    assert path.read_text(encoding="utf-8") == recorded.html
    assert recorded.duration == pytest.approx(6 * STEP_DURATION)


def test_grf_arrow_points_along_the_force_with_1mm_per_newton(tmp_path, robot):
    """A vertical 784.8 N force gives a 0.7848 m vertical shaft starting at the stance foot."""
    import meshcat

    from planar_biped.viz.frames import steps_of
    from planar_biped.viz.meshcat_html import RecordingWindow
    from planar_biped.viz.meshcat_viewer import _build_scene

    gait = load_gait(synthetic_gait(tmp_path, grf=np.array([0.0, 784.8])))
    frames = steps_of(gait, 1, robot=robot)
    window = RecordingWindow()
    _build_scene(
        meshcat.Visualizer(window=window), robot, frames, gait,
        fps=30, grf=True, grf_scale=1e-3, follow=False,
    )  # fmt: skip
    import umsgpack

    animation = umsgpack.unpackb(window.commands[-1])
    clip = {a["path"]: a["clip"] for a in animation["animations"]}[
        "/meshcat/planar_biped/grf/shaft"
    ]
    tracks = {t["name"]: t["keys"] for t in clip["tracks"]}
    assert tracks[".scale"][0]["value"] == pytest.approx([1.0, 0.7848, 1.0])
    x, y, z = tracks[".position"][0]["value"]  # drawn in front of the robot (y < 0)
    assert [x, z] == pytest.approx([0.0, 0.7848 / 2], abs=1e-9) and y < -0.1
    # the cylinder's +y axis turned to world +z: quaternion of a +90 deg turn about x
    x, y, z, w = tracks[".quaternion"][0]["value"]
    assert [abs(x), y, z, abs(w)] == pytest.approx([np.sqrt(0.5), 0, 0, np.sqrt(0.5)], abs=1e-9)


def test_replay_without_meshcat_is_a_one_line_bad_input(gait_path, robot, monkeypatch):
    """The viz stack is optional: without meshcat, replay says what to install."""
    from planar_biped import viz

    monkeypatch.setitem(sys.modules, "meshcat", None)
    with pytest.raises(BadInput, match="pip install") as info:
        viz.replay(load_gait(gait_path), robot=robot)
    assert "\n" not in str(info.value)


def test_core_package_imports_without_the_viz_stack():
    """Importing planar_biped (and planar_biped.viz) does not import meshcat."""
    code = (
        "import sys, planar_biped, planar_biped.viz, planar_biped.cli\n"
        "assert 'meshcat' not in sys.modules, 'meshcat imported eagerly'\n"
        "assert 'pinocchio.visualize' not in sys.modules\n"
    )
    env = {**os.environ, "PYTHONPATH": str(Path(__file__).resolve().parent.parent)}
    subprocess.run([sys.executable, "-c", code], check=True, env=env)


def test_cli_replay_bad_gait_file_exits_2(tmp_path, capsys):
    """A missing or corrupted gait file is exit status 2 with one line on stderr."""
    assert main(["replay", str(tmp_path / "missing.json"), "--html", str(tmp_path / "x.html")]) == 2
    bad = tmp_path / "bad.json"
    bad.write_text("{not json")
    assert main(["replay", str(bad), "--html", str(tmp_path / "x.html")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 2 and all(line.startswith("planar-biped: error:") for line in err)
    assert not (tmp_path / "x.html").exists()


def test_cli_replay_live_starts_and_stops_the_server(gait_path, monkeypatch, capsys):
    """Without --html the CLI starts meshcat-server, prints its URL and stops it on Ctrl-C."""
    from planar_biped.cli import commands

    def interrupt() -> None:
        raise KeyboardInterrupt

    monkeypatch.setattr(commands, "_wait_until_interrupted", interrupt)
    assert main(["replay", str(gait_path), "--steps", "1"]) == 0
    out = capsys.readouterr().out
    assert re.search(r"http://127\.0\.0\.1:\d+/static/", out), out


# ---- rendering in headless Chromium ---------------------------------------------------------
def _chromium() -> str:
    exe = shutil.which("chromium") or shutil.which("chromium-browser")
    if exe is None:
        reason = "chromium is not installed (apt-get install chromium) - needed to render replays"
        if os.environ.get("CI"):
            pytest.fail(f"CI must run the browser test: {reason}")
        pytest.skip(reason)
    return exe


def _screenshot(exe: str, url: str, png: Path, virtual_ms: int, profile: Path) -> np.ndarray:
    from PIL import Image

    cmd = [
        exe, "--headless", "--no-sandbox", "--disable-gpu", "--disable-quic",
        "--disable-background-networking", "--disable-component-update", "--disable-sync",
        "--no-first-run", f"--user-data-dir={profile}", f"--virtual-time-budget={virtual_ms}",
        f"--screenshot={png}", "--window-size=800,600", url,
    ]  # fmt: skip
    run = subprocess.run(cmd, capture_output=True, text=True, timeout=120)
    assert png.is_file(), (
        f"chromium wrote no screenshot (exit {run.returncode}): {run.stderr[-2000:]}"
    )
    return np.asarray(Image.open(png).convert("RGB")).astype(int)


def _colour_masks(img: np.ndarray) -> dict[str, np.ndarray]:
    """Pixels of the URDF materials (lit): grey trunk, red left leg, blue right leg."""
    r, g, b = img[..., 0], img[..., 1], img[..., 2]
    return {
        "red": (r > 90) & (r > 1.8 * g) & (r > 1.8 * b),
        "blue": (b > 90) & (b > 1.8 * r) & (b > 1.4 * g),
        "grey": (np.abs(r - g) < 10) & (np.abs(g - b) < 10) & (r > 50) & (r < 215),
    }


CAPTION_ROWS = 30  # screenshot rows [px] holding the page's caption


def _check_robot_drawn(img: np.ndarray, label: str) -> np.ndarray:
    """Not blank; grey, red and blue present; robot centred above a visible ground. Its mask."""
    assert img.shape == (600, 800, 3)
    background = np.median(img.reshape(-1, 3), axis=0)
    differs = np.abs(img - background).sum(axis=2) > 30
    assert differs.mean() > 0.05, f"{label}: the image is nearly uniform"
    masks = _colour_masks(img)
    for mask in masks.values():
        mask[:CAPTION_ROWS] = False  # the caption and meshcat's "Open Controls" bar
    for colour, mask in masks.items():
        assert mask.sum() > 100, f"{label}: too few {colour} pixels ({mask.sum()})"
    robot = masks["red"] | masks["blue"] | masks["grey"]
    rows, cols = np.nonzero(robot)
    assert 250 < np.median(cols) < 550, f"{label}: the robot is not centred (camera target)"
    r, g, b = img[..., 0], img[..., 1], img[..., 2]
    sand = (r > g) & (g > b + 15) & (r - b < 90) & (r > 100)  # the ground's lit colour
    below_feet = sand[rows.max() :].mean() if rows.max() < 599 else 0.0
    assert sand.mean() > 0.1 and below_feet > 0.3, f"{label}: no ground under the robot"
    return robot


def test_html_replay_renders_the_robot_and_animates(gait_path, tmp_path):
    """`replay GAIT --html` renders in Chromium (robot colours, ground); the pose changes.

    The playing animation's phase at a given --virtual-time-budget varies from run to run
    (page load runs partly on real time), so the pose comparison opens the page at two fixed
    animation times with the file's ``#t=SECONDS`` fragment (paused there; deterministic).
    """
    exe = _chromium()
    out = tmp_path / "replay.html"
    assert main(["replay", str(gait_path), "--html", str(out)]) == 0
    playing = _screenshot(exe, out.resolve().as_uri(), tmp_path / "play.png", 1500, tmp_path / "p0")
    _check_robot_drawn(playing, "playing, 1500 ms")
    shots, regions = {}, []
    for k, (t, ms) in enumerate(((0.25, 500), (1.0, 1500))):  # 1.5 steps apart: legs swapped
        url = f"{out.resolve().as_uri()}#t={t}"
        shots[t] = _screenshot(exe, url, tmp_path / f"shot_{t}.png", ms, tmp_path / f"p{k + 1}")
        regions.append(_check_robot_drawn(shots[t], f"#t={t}"))
    changed = np.abs(shots[0.25] - shots[1.0]).sum(axis=2) > 60
    moved = (changed & (regions[0] | regions[1])).sum()
    assert moved > 300, f"the robot did not move between t=0.25 s and t=1.0 s ({moved} pixels)"


def test_html_page_shows_time_step_phase_and_speed(recorded):
    """The page holds per-frame t [s], step number, phase and speed, and a line showing them."""
    import json

    page = recorded.html
    assert "<div id=status></div>" in page and "requestAnimationFrame(show)" in page
    status = json.loads(re.search(r"const status = (\{.*?\});\n", page).group(1))
    n = len(recorded.frames.t)
    assert len(status["t"]) == len(status["step"]) == len(status["phase"]) == n
    assert status["steps"] == 6 and status["step"][0] == 1 and status["step"][-1] == 6
    assert status["phase"][0] == "stance leg 0" and status["phase"][n // 6 + 2] == "stance leg 1"
    assert status["speed"] == pytest.approx(STEP_LENGTH / STEP_DURATION)
    assert np.median(status["vx"]) == pytest.approx(STEP_LENGTH / STEP_DURATION, rel=0.2)


def test_missing_mesh_file_is_drawn_as_a_stand_in(tmp_path, capfd):
    """A visual mesh whose file is gone: a 5 cm sphere instead, and a note naming the file."""
    from planar_biped.model.robot import Robot
    from planar_biped.viz import visual_geometry

    source = Path(load_robot("human_five_link").urdf_path).read_text(encoding="utf-8")
    box = re.search(r"<box [^>]*/>", source).group(0)
    urdf = tmp_path / "meshy.urdf"
    urdf.write_text(source.replace(box, '<mesh filename="meshes/trunk.stl" />', 1))
    geometry = visual_geometry(Robot(urdf))
    err = capfd.readouterr().err
    assert "meshes/trunk.stl not found; drawn as a 5 cm sphere" in err
    assert geometry.ngeoms == len(re.findall(r"<visual>", source))
