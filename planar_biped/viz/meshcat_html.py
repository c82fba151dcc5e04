"""meshcat without a server: record the viewer's commands, write one offline HTML page.

The page needs no server and no network: meshcat's commands are recorded in memory
(:class:`RecordingWindow`) and written with the installed three.js bundle
(``meshcat/viewer/dist/main.min.js``) inlined (:func:`recorded_html`). meshcat is imported
lazily (:func:`import_meshcat`), so the core package imports without it.
"""

from __future__ import annotations

import base64
import html as html_lib
import json
from pathlib import Path
from typing import Any

from planar_biped.errors import BadInput


def import_meshcat() -> Any:
    """meshcat (with its animation and geometry modules) or a one-line BadInput."""
    try:
        import meshcat
        import meshcat.animation
        import meshcat.geometry
        import meshcat.transformations
        import pinocchio.visualize  # noqa: F401
        import umsgpack  # noqa: F401
    except ImportError as exc:
        missing = exc.name or "meshcat"
        raise BadInput(
            f"replay needs meshcat and {missing} is not importable: "
            "pip install 'meshcat>=0.3.2' (part of planar-biped's viz dependencies)"
        ) from None
    return meshcat


class RecordingWindow:
    """A meshcat window that keeps the packed commands in memory instead of sending them."""

    def __init__(self) -> None:
        self.commands: list[bytes] = []

    def send(self, command: Any) -> None:
        import umsgpack

        self.commands.append(umsgpack.packb(command.lower()))


def _viewer_js() -> str:
    """The installed meshcat three.js bundle, safe to inline in a <script> element."""
    meshcat = import_meshcat()
    path = Path(meshcat.__file__).parent / "viewer" / "dist" / "main.min.js"
    try:
        js = path.read_text(encoding="utf-8")
    except OSError as exc:
        raise BadInput(f"meshcat's viewer bundle is missing ({path}): {exc}") from None
    return js.replace("</script", "<\\/script")


STATUS_JS = """
// the gait state of the frame on screen: t, step, phase, speed (status: per-frame arrays)
const box = document.getElementById("status");
function show() {
  const a = viewer.animator;
  const clip = a.actions.length ? a.actions[0].time : 0;
  const i = Math.max(0, Math.min(status.t.length - 1, Math.round(clip * status.fps)));
  box.textContent = "t " + status.t[i].toFixed(3) + " s   step " + status.step[i] + "/" +
    status.steps + "   " + status.phase[i] + "   base speed " + status.vx[i].toFixed(2) +
    " m/s (gait " + status.speed.toFixed(2) + " m/s)" +
    (status.slowdown != 1 ? "   " + status.slowdown + "x slower" : "");
  requestAnimationFrame(show);
}
requestAnimationFrame(show);
"""


def recorded_html(commands: list[bytes], title: str, status: dict | None = None) -> str:
    """One self-contained HTML page that replays recorded meshcat commands (no network).

    ``status`` (per-frame arrays ``t`` [s], ``step``, ``phase``, ``vx`` [m/s], and ``fps``,
    ``steps``, ``speed`` [m/s], ``slowdown``; :func:`planar_biped.viz.frames.frame_status`) adds a
    line under the title that follows the animation: time, step number, phase and speed.
    """
    encoded = json.dumps([base64.b64encode(c).decode("ascii") for c in commands])
    caption = html_lib.escape(title)
    status_js = f"const status = {json.dumps(status)};\n{STATUS_JS}" if status else ""
    return (
        "<!DOCTYPE html>\n<html><head><meta charset=utf-8>"
        f"<title>{caption}</title>"
        "<style>body{margin:0;overflow:hidden}"
        "#meshcat-pane{width:100vw;height:100vh;overflow:hidden}"
        "#caption{position:absolute;left:8px;top:6px;font:13px sans-serif;color:#223;"
        "pointer-events:none}#status{position:absolute;left:8px;top:24px;"
        "font:13px monospace;color:#223;pointer-events:none;white-space:pre}"
        "</style></head>\n<body><div id=meshcat-pane></div>"
        f"<div id=caption>{caption}</div><div id=status></div>\n"
        f"<script>{_viewer_js()}</script>\n"
        "<script>\n"
        'var viewer = new MeshCat.Viewer(document.getElementById("meshcat-pane"));\n'
        f"var commands = {encoded};\n"
        "for (const c of commands) {\n"
        "  const s = atob(c); const b = new Uint8Array(s.length);\n"
        "  for (let i = 0; i < s.length; i++) b[i] = s.charCodeAt(i);\n"
        "  viewer.handle_command_bytearray(b);\n"
        "}\n"
        "// replay.html#t=1.5 opens paused at 1.5 s of the animation\n"
        "const seek = /(?:^#|&)t=([0-9]*\\.?[0-9]+)/.exec(window.location.hash);\n"
        "if (seek) { viewer.animator.pause(); viewer.animator.seek(parseFloat(seek[1])); }\n"
        f"{status_js}"
        "</script></body></html>\n"
    )
