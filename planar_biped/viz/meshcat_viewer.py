"""Replay a gait in meshcat: a live viewer, an inline notebook view, or one offline HTML file.

Frames and units (DESIGN.md): world x forward, y to the robot's left, z up; the robot moves in
the x-z plane; positions in [m], times in [s], forces in [N]. The camera looks from the robot's
right side (from -y), so the robot walks from left to right on the screen.

The gait file holds one step; :func:`~planar_biped.viz.frames.steps_of` tiles it into consecutive
steps (the legs' roles swapped every other step, each step shifted by the step length) and
resamples it to a fixed frame rate. :func:`replay` draws those frames with Pinocchio's
``MeshcatVisualizer`` (the URDF's visual geometry), a ground plane, a marker on the stance
foot and, optionally, the ground reaction force as an arrow from the stance foot.

The offline HTML file needs no server and no network (:mod:`planar_biped.viz.meshcat_html`).
meshcat and ``pinocchio.visualize`` are imported lazily, so the core package imports without
them.
"""

from __future__ import annotations

import os
import re
import sys
import time
import webbrowser
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from planar_biped.errors import BadInput
from planar_biped.files import atomic_write_text
from planar_biped.viz.frames import Frames, frame_status, steps_of
from planar_biped.viz.meshcat_html import RecordingWindow, import_meshcat, recorded_html
from planar_biped.viz.meshcat_server import LOOPBACK, live_viewer

if TYPE_CHECKING:
    from planar_biped.gait import Gait
    from planar_biped.model.robot import Robot

ROOT = "planar_biped"  # every object this module draws lives under /meshcat/planar_biped
GRF_SCALE = 1e-3  # default arrow length per newton [m/N]: 1 mm per N
PROGRESS_EVERY = 1.0  # [s] between progress lines while frames are drawn
_TINY = 1e-6  # scale of a hidden object (zero scale makes three.js matrices singular)

GROUND_COLOR = 0xC8BC96  # sand
GROUND_LINE_COLOR = 0x7A6E50
MARKER_COLOR = 0xFFB000  # amber: distinct from the URDF's grey, red and blue
GRF_COLOR = 0x20A040  # green
BACKGROUND_TOP = [0.92, 0.95, 1.0]
BACKGROUND_BOTTOM = [0.72, 0.80, 0.90]
STAND_IN = '<sphere radius="0.05" />'  # drawn where a visual mesh file is missing
_MISSING_MESH = re.compile(r"Mesh (.+?) could not be found")


def _rotation_y_to(direction_xz: np.ndarray) -> np.ndarray:
    """A 3x3 rotation taking meshcat's cylinder axis (+y) to the world x-z direction given."""
    phi = float(np.arctan2(direction_xz[0], direction_xz[1]))  # angle from +z toward +x
    c, s = np.cos(phi), np.sin(phi)
    rot_y = np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])
    rot_x = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]])  # +y -> +z
    return rot_y @ rot_x


def _pose(position_xyz: np.ndarray, rotation: np.ndarray | None = None) -> np.ndarray:
    T = np.eye(4)
    if rotation is not None:
        T[:3, :3] = rotation
    T[:3, 3] = position_xyz
    return T


CAMERA_TARGET_Z = 0.8  # height the camera looks at [m]
CAMERA_OFFSET = (0.0, 0.4, 2.6)  # camera from its target in three.js axes (x, z, -y) [m]


def _camera_targets(frames: Frames, gait: Gait, follow: bool) -> np.ndarray:
    """World (x, y, z) the camera looks at in each frame [m].

    Following: x moves at the gait's mean speed (step_length / step_duration) from the first
    frame's base x, which keeps the robot centred without the jitter of the base's own x.
    Not following: the middle of the walk, fixed.
    """
    step_length = float(gait.metrics["step_length"])
    step_duration = float(gait.metrics["step_duration"])
    if follow:
        x = float(frames.q[0, 0]) + (step_length / step_duration) * frames.t
    else:
        x = np.full_like(frames.t, 0.5 * (frames.q[0, 0] + frames.q[-1, 0]))
    return np.column_stack([x, np.zeros_like(x), np.full_like(x, CAMERA_TARGET_Z)])


def _marker_y(robot: Robot) -> float:
    """y [m] at which the stance marker and the force arrow are drawn: just in front of the robot.

    The motion is planar, so y only decides what hides what: drawn at the foot's own y, the
    arrow would vanish inside the stance shank whenever the force points along the leg.
    """
    import pinocchio as pin

    pin.forwardKinematics(robot.model, robot.data, np.zeros(robot.model.nq))
    feet_y = [
        pin.updateFramePlacement(robot.model, robot.data, leg.foot_frame_id).translation[1]
        for leg in robot.legs
    ]
    return -float(np.max(np.abs(feet_y))) - 0.1


def visual_geometry(robot: Robot) -> Any:
    """The URDF's visual geometry (``pin.GeometryModel``) for the viewer.

    A mesh file that cannot be found (a URDF copied without its meshes, or the copy a gait
    file carries) is drawn as a 5 cm sphere instead, with a note on stderr naming the file.
    """
    import pinocchio as pin

    text, folders = robot.urdf_text, [str(robot.urdf_path.parent)]
    for _ in range(text.count("<mesh") + 1):
        try:
            return pin.buildGeomFromUrdfString(
                robot.model, text, pin.GeometryType.VISUAL, None, folders
            )
        except ValueError as exc:
            missing = _MISSING_MESH.search(str(exc))
            replaced = _without_mesh(text, missing[1]) if missing else text
            if replaced == text:
                raise BadInput(
                    f"cannot load the visual geometry of {robot.urdf_path}: {exc}"
                ) from None
            print(
                f"planar-biped: note: mesh file {missing[1]} not found; drawn as a 5 cm sphere",
                file=sys.stderr,
            )
            text = replaced
    raise BadInput(f"cannot load the visual geometry of {robot.urdf_path}")


def _without_mesh(text: str, filename: str) -> str:
    """URDF ``text`` with every ``<mesh filename=...>`` of ``filename`` replaced by STAND_IN."""
    quoted = re.escape(filename)
    pattern = rf"<mesh\b[^>]*filename=[\"']{quoted}[\"'][^>]*?(?:/>|>\s*</mesh>)"
    return re.sub(pattern, STAND_IN, text)


def _build_scene(
    vis: Any,
    robot: Robot,
    frames: Frames,
    gait: Gait,
    *,
    fps: float,
    grf: bool,
    grf_scale: float,
    follow: bool,
    progress: Callable[[str], None] | None = None,
) -> None:
    """Draw the robot, ground, stance marker, force arrow and camera, and the animation
    (``progress``: a ``[k/n] frames drawn`` line about once a second).

    meshcat 0.3.2's orbit controls always look at the viewer's origin (and pin 4.1's camera
    helpers need a newer meshcat), so the camera stays put, looking from -y at the origin, and
    the whole scene (``/meshcat/planar_biped``) is shifted by minus the camera target instead.
    """
    import meshcat.animation
    import meshcat.geometry as mg
    from pinocchio.visualize import MeshcatVisualizer

    vis[ROOT].delete()
    visual = visual_geometry(robot)
    viz = MeshcatVisualizer(robot.model, visual, visual)
    viz.initViewer(viewer=vis)
    viz.loadViewerModel(f"{ROOT}/robot")

    vis["/Background"].set_property("top_color", BACKGROUND_TOP)
    vis["/Background"].set_property("bottom_color", BACKGROUND_BOTTOM)
    vis["/Grid"].set_property("visible", False)
    vis["/Axes"].set_property("visible", False)
    vis["/Cameras/default"].set_transform(np.eye(4))
    vis["/Cameras/default/rotated/<object>"].set_property("position", list(CAMERA_OFFSET))

    # ground: a thin wide box with its top at z = -1 mm, and a line every half metre
    x_lo = float(np.min(frames.q[:, 0])) - 3.0
    x_hi = float(np.max(frames.q[:, 0])) + 3.0
    ground = vis[f"{ROOT}/ground"]
    ground["plane"].set_object(
        mg.Box([x_hi - x_lo, 2.0, 0.02]), mg.MeshLambertMaterial(color=GROUND_COLOR)
    )
    ground["plane"].set_transform(_pose(np.array([(x_lo + x_hi) / 2, 0.0, -0.011])))
    line_material = mg.MeshLambertMaterial(color=GROUND_LINE_COLOR)
    for i, x in enumerate(np.arange(np.ceil(x_lo * 2) / 2, x_hi, 0.5)):
        ground[f"line{i}"].set_object(mg.Box([0.01, 2.0, 0.002]), line_material)
        ground[f"line{i}"].set_transform(_pose(np.array([x, 0.0, -0.0005])))

    marker = vis[f"{ROOT}/stance_foot"]
    marker.set_object(mg.Sphere(0.045), mg.MeshLambertMaterial(color=MARKER_COLOR))
    if grf:
        grf_material = mg.MeshLambertMaterial(color=GRF_COLOR)
        vis[f"{ROOT}/grf/shaft"].set_object(mg.Cylinder(1.0, 0.012), grf_material)  # along y
        vis[f"{ROOT}/grf/head"].set_object(
            mg.Cylinder(0.08, radiusTop=0.0, radiusBottom=0.03), grf_material
        )  # a cone, tip toward +y

    targets = _camera_targets(frames, gait, follow)
    marker_y = _marker_y(robot)
    anim = meshcat.animation.Animation(default_framerate=fps)
    real = viz.viewer
    said = time.monotonic()
    for i in range(len(frames.t)):
        if progress is not None and time.monotonic() - said >= PROGRESS_EVERY:
            progress(f"[{i}/{len(frames.t)}] frames drawn")
            said = time.monotonic()
        with anim.at_frame(real, i) as frame:
            viz.viewer = frame
            _draw_frame(frame, viz, frames, i, marker_y, grf_scale if grf else None)
            frame[ROOT].set_transform(_pose(-targets[i]))
    viz.viewer = real
    # the first frame also as the static scene (shown before the animation starts)
    viz.display(frames.q[0])
    vis[ROOT].set_transform(_pose(-targets[0]))
    real.set_animation(anim, play=True, repetitions=1000)


def _draw_frame(
    frame: Any, viz: Any, frames: Frames, i: int, marker_y: float, grf_scale: float | None
) -> None:
    """Frame ``i`` of the animation: the robot, the stance-foot marker (hidden in flight) and,
    with a ``grf_scale`` [m/N], the force arrow."""
    viz.display(frames.q[i])
    foot = frames.stance_foot[i]
    shown = bool(np.all(np.isfinite(foot)))
    foot_xyz = np.array([foot[0], marker_y, foot[1]]) if shown else np.zeros(3)
    frame[f"{ROOT}/stance_foot"].set_transform(_pose(foot_xyz))
    frame[f"{ROOT}/stance_foot"].set_property(
        "scale", "vector3", [1.0, 1.0, 1.0] if shown else [_TINY] * 3
    )
    if grf_scale is not None:
        _arrow_frame(frame, foot_xyz, frames.grf[i] if shown else np.zeros(2), grf_scale)


def _arrow_frame(frame: Any, foot_xyz: np.ndarray, force_xz: np.ndarray, scale: float) -> None:
    """Place the force arrow of one animation frame: from the foot, along F, |F| * scale long."""
    magnitude = float(np.hypot(force_xz[0], force_xz[1]))
    length = magnitude * scale  # [m]
    if length < 1e-4:
        for part in ("shaft", "head"):
            frame[f"{ROOT}/grf/{part}"].set_transform(_pose(foot_xyz))
            frame[f"{ROOT}/grf/{part}"].set_property("scale", "vector3", [_TINY] * 3)
        return
    direction = np.asarray(force_xz, dtype=float) / magnitude
    rotation = _rotation_y_to(direction)
    d3 = np.array([direction[0], 0.0, direction[1]])
    frame[f"{ROOT}/grf/shaft"].set_transform(_pose(foot_xyz + d3 * length / 2, rotation))
    frame[f"{ROOT}/grf/shaft"].set_property("scale", "vector3", [1.0, length, 1.0])
    frame[f"{ROOT}/grf/head"].set_transform(_pose(foot_xyz + d3 * (length + 0.04), rotation))
    frame[f"{ROOT}/grf/head"].set_property("scale", "vector3", [1.0, 1.0, 1.0])


def _title(gait: Gait, steps: int) -> str:
    m = gait.metrics
    return (
        f"{gait.robot.get('name', 'robot')}: {gait.gait} at {gait.speed:.2f} m/s, "
        f"step {m['step_length']:.3f} m / {m['step_duration']:.3f} s, cot {m['cot']:.4f}, "
        f"{steps} steps"
    )


@dataclass(frozen=True, eq=False, repr=False)
class Replay:
    """A recorded, self-contained replay: ``.html`` (one page, no network) and its frames.

    In Jupyter it displays inline (an ``<iframe srcdoc>``); :meth:`save` writes the page.
    """

    html: str
    frames: Frames
    fps: float

    @property
    def duration(self) -> float:
        """Playback length of the animation [s]."""
        return (len(self.frames.t) - 1) / self.fps

    def __repr__(self) -> str:
        return (
            f"<Replay: {len(self.frames.t)} frames at {self.fps:g} fps, {self.duration:.2f} s, "
            f"HTML {len(self.html) / 1e6:.2f} MB; .save(path) writes it>"
        )

    def save(self, path: str | os.PathLike) -> Path:
        """Write the page to ``path`` atomically; returns the path."""
        try:
            return atomic_write_text(path, self.html)
        except OSError as exc:
            raise BadInput(f"cannot write the replay HTML to {path}: {exc}") from None

    def _repr_html_(self, height: int = 420) -> str:
        srcdoc = self.html.replace("&", "&amp;").replace('"', "&quot;")
        return (
            f'<iframe srcdoc="{srcdoc}" style="width:100%;height:{height}px;border:none"></iframe>'
        )


def record(
    robot: Robot,
    frames: Frames,
    gait: Gait,
    title: str,
    status: dict[str, Any] | None,
    **options: Any,
) -> Replay:
    """Frames recorded as one offline page (the scene of :func:`replay`; ``gait`` sets the
    camera's speed). ``options``: ``fps``, ``grf``, ``grf_scale``, ``follow``."""
    meshcat = import_meshcat()
    window = RecordingWindow()
    _build_scene(meshcat.Visualizer(window=window), robot, frames, gait, **options)
    html = recorded_html(window.commands, title, status)
    return Replay(html=html, frames=frames, fps=options["fps"])


def replay(
    gait: Gait,
    *,
    steps: int = 6,
    robot: Robot | None = None,
    grf: bool = True,
    html: str | os.PathLike | None = None,
    viewer: Any | None = None,
    live: bool = False,
    open_browser: bool = False,
    fps: float = 30.0,
    slowdown: float = 1.0,
    grf_scale: float = GRF_SCALE,
    follow: bool = True,
    host: str = LOOPBACK,
    progress: Callable[[str], None] | None = None,
) -> Any:
    """Replay ``steps`` steps of a gait in meshcat, seen from the robot's right side.

    - ``html=path``: no server at all; the scene and animation are recorded in memory and
      written (atomically) as ONE self-contained HTML file (three.js inlined, no http(s)
      fetch, no CDN). Returns the :class:`~pathlib.Path`.
    - ``live=True`` or ``viewer=<meshcat.Visualizer>``: draws into that viewer (a new one
      starts a meshcat server listening on ``host`` only, 127.0.0.1 by default, that ends
      with this process: :mod:`planar_biped.viz.meshcat_server`). Returns the Visualizer;
      stop a server it started with ``vis.window.server_proc.terminate()``.
    - otherwise: returns a :class:`Replay` (``.html``, ``.save(path)``), which a Jupyter
      notebook displays inline.

    The robot is ``Robot(gait.resolve_urdf())`` unless given; its URDF visual geometry is
    drawn by Pinocchio's ``MeshcatVisualizer``. A sphere marks the stance foot; with
    ``grf`` the ground reaction force is an arrow from the stance foot along F, ``grf_scale``
    [m/N] long per newton (default 1 mm per N). Marker and arrow are drawn at the stance
    foot's (x, z) but just in front of the robot in y, so that the legs never hide them.
    ``fps`` [1/s] is the frame rate, the animation plays ``slowdown`` times slower than real
    time, and with ``follow`` the camera moves along x at the gait's mean speed.
    ``open_browser`` opens the HTML file or the live viewer's URL in a web browser.
    ``progress`` gets a line about once a second while the frames are drawn.

    The HTML page loops the animation; ``page.html#t=1.5`` opens it paused at 1.5 s.
    """
    import_meshcat()  # BadInput naming the extra to install when meshcat is missing
    if html is not None and (live or viewer is not None):
        raise BadInput("replay: give either html=<file> or live=True / viewer=..., not both")
    if robot is None:
        from planar_biped.gait import robot_of

        robot = robot_of(gait)
    if not np.isfinite(grf_scale) or grf_scale <= 0.0:
        raise BadInput(f"grf_scale must be a positive number [m/N], got {grf_scale!r}")
    frames = steps_of(gait, steps, fps=fps, slowdown=slowdown, robot=robot)
    options = {"fps": fps, "grf": grf, "grf_scale": grf_scale, "follow": follow,
               "progress": progress}  # fmt: skip

    if html is None and (live or viewer is not None):
        vis = viewer if viewer is not None else live_viewer(host)
        _build_scene(vis, robot, frames, gait, **options)
        if open_browser:
            vis.open()
        return vis

    status = frame_status(gait, frames, steps, fps, slowdown)
    recorded = record(robot, frames, gait, _title(gait, steps), status, **options)
    if html is None:
        return recorded
    path = recorded.save(html)
    if open_browser:
        webbrowser.open(Path(path).resolve().as_uri())
    return path
