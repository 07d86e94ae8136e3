"""Everything that touches meshcat lives here: scene commands, the static HTML, the server process.

The rest of :mod:`exo_vsa.viz` speaks in numpy arrays and calls these helpers, so a change of
meshcat version touches one file.

Three pieces:

- :class:`RecordingWindow`: a stand-in for meshcat's ``ViewerWindow`` that keeps every lowered
  command instead of sending it over ZeroMQ. Pinocchio's ``MeshcatVisualizer`` draws into it as
  into a live viewer, which is how the static replay reuses Pinocchio's geometry and placements.
- :func:`static_html`: one self-contained HTML page (meshcat's ``main.min.js`` inlined, the scene
  as base64 msgpack decoded synchronously, no network loads).
- :class:`ServerProcess`: meshcat's websocket/ZeroMQ bridge as a child process bound to one
  address (``127.0.0.1`` by default; meshcat's own server listens on every interface), stopped by
  its handle on :meth:`ServerProcess.close`, at interpreter exit, and when its parent dies.
"""

from __future__ import annotations

import atexit
import base64
import contextlib
import io
import os
import selectors
import subprocess
import sys
import time
from collections.abc import Sequence
from html import escape as html_escape
from pathlib import Path
from typing import Any

import meshcat
import meshcat.geometry as mg
import numpy as np
import umsgpack

from exo_vsa.exceptions import ViewerError

#: three.js ``InterpolateDiscrete``: a track that holds each key until the next (step changes).
INTERPOLATE_DISCRETE = 2300
#: Root of every node the library draws (meshcat-python's default prefix).
ROOT = "/meshcat"
#: The default camera node; its position is in the camera parent's Y-up frame: (x, z, -y).
CAMERA_NODE = "/Cameras/default/rotated/<object>"

_VIEWER_JS = Path(meshcat.__file__).parent / "viewer" / "dist" / "main.min.js"


class RecordingWindow:
    """A meshcat window that records lowered commands instead of sending them.

    Attributes:
        commands: The lowered commands (dicts meshcat's JS ``handle_command`` understands), in the
            order they were sent.
        web_url: Always ``""`` (nothing is served).
    """

    def __init__(self) -> None:
        self.commands: list[dict[str, Any]] = []
        self.web_url = ""

    def send(self, command: Any) -> None:
        """Record one meshcat command (``SetObject``, ``SetTransform``, ...)."""
        self.commands.append(command.lower())


def recording_visualizer() -> tuple[meshcat.Visualizer, RecordingWindow]:
    """Return a ``meshcat.Visualizer`` drawing into a fresh :class:`RecordingWindow`."""
    window = RecordingWindow()
    return meshcat.Visualizer(window=window), window


def connect(zmq_url: str, timeout_s: float = 5.0) -> meshcat.Visualizer:
    """Connect a meshcat client to a running server; replies slower than ``timeout_s`` raise.

    Args:
        zmq_url: The server's ZeroMQ address, e.g. ``tcp://127.0.0.1:6000``.
        timeout_s: Receive/send timeout of the request socket [s], so a dead server never hangs
            the caller.
    """
    import zmq

    with contextlib.redirect_stdout(io.StringIO()):  # meshcat prints the URL; callers print it
        visualizer = meshcat.Visualizer(zmq_url=zmq_url)
    socket = visualizer.window.zmq_socket
    socket.setsockopt(zmq.RCVTIMEO, int(timeout_s * 1000))
    socket.setsockopt(zmq.SNDTIMEO, int(timeout_s * 1000))
    socket.setsockopt(zmq.LINGER, 0)
    return visualizer


# --- scene elements ---------------------------------------------------------------------------


def colour_int(rgb: Sequence[float]) -> int:
    """Return the 0xRRGGBB integer of an RGB triple in [0, 1]."""
    r, g, b = (int(round(255 * min(max(float(c), 0.0), 1.0))) for c in rgb[:3])
    return (r << 16) + (g << 8) + b


def set_sphere(
    vis: meshcat.Visualizer, path: str, radius: float, rgb: Sequence[float], opacity: float = 1.0
) -> None:
    """Draw a sphere of ``radius`` [m] at ``path`` (its node's origin)."""
    material = mg.MeshPhongMaterial(color=colour_int(rgb), opacity=opacity, transparent=opacity < 1)
    vis[path].set_object(mg.Sphere(radius), material)


def set_box(
    vis: meshcat.Visualizer,
    path: str,
    lengths: Sequence[float],
    rgb: Sequence[float],
    opacity: float = 1.0,
) -> None:
    """Draw a box of side ``lengths`` [m] centred on ``path``'s origin."""
    material = mg.MeshPhongMaterial(color=colour_int(rgb), opacity=opacity, transparent=opacity < 1)
    vis[path].set_object(mg.Box([float(x) for x in lengths]), material)


class _Torus(mg.Geometry):
    """three.js ``TorusGeometry``: a ring of ``radius`` [m] and ``tube`` [m] about the local z."""

    def __init__(self, radius: float, tube: float) -> None:
        super().__init__()
        self.radius, self.tube = float(radius), float(tube)

    def lower(self, object_data: Any) -> dict[str, Any]:
        return {
            "uuid": self.uuid,
            "type": "TorusGeometry",
            "radius": self.radius,
            "tube": self.tube,
            "radialSegments": 12,
            "tubularSegments": 36,
        }


def set_torus(
    vis: meshcat.Visualizer, path: str, radius: float, tube: float, rgb: Sequence[float]
) -> None:
    """Draw a ring (torus) of ``radius`` and tube radius ``tube`` [m] about the node's local z."""
    vis[path].set_object(_Torus(radius, tube), mg.MeshPhongMaterial(color=colour_int(rgb)))


def set_cylinder(
    vis: meshcat.Visualizer,
    path: str,
    radius: float,
    length: float,
    rgb: Sequence[float],
    opacity: float = 1.0,
) -> None:
    """Draw a cylinder of ``radius`` and ``length`` [m] along the node's local z."""
    rotate_y_to_z = np.array([[1, 0, 0, 0], [0, 0, -1, 0], [0, 1, 0, 0], [0, 0, 0, 1.0]])
    shape = type("_CylinderZ", (mg.Cylinder,), {"intrinsic_transform": lambda self: rotate_y_to_z})
    material = mg.MeshPhongMaterial(color=colour_int(rgb), opacity=opacity, transparent=opacity < 1)
    vis[path].set_object(shape(length, radius), material)


def set_wire_sphere(vis: meshcat.Visualizer, path: str, radius: float, rgb: Sequence[float]):
    """Draw a wireframe sphere of ``radius`` [m] (a target drawn around an achieved solid)."""
    material = mg.MeshBasicMaterial(color=colour_int(rgb), wireframe=True)
    vis[path].set_object(mg.Sphere(radius), material)


def set_polyline(
    vis: meshcat.Visualizer, path: str, points: np.ndarray, rgb: Sequence[float], width: float = 2
) -> None:
    """Draw a polyline through ``points`` (M, 3) [m] in world coordinates."""
    geometry = mg.PointsGeometry(np.ascontiguousarray(points.T, dtype=np.float32))
    material = mg.LineBasicMaterial(color=colour_int(rgb), linewidth=width)
    vis[path].set_object(mg.Line(geometry, material))


def set_transform(vis: meshcat.Visualizer, path: str, matrix: np.ndarray) -> None:
    """Set the 4x4 homogeneous transform of ``path`` relative to its parent."""
    vis[path].set_transform(matrix)


def set_property(vis: meshcat.Visualizer, path: str, key: str, value: Any) -> None:
    """Set a node property (``visible``, ``color`` [r, g, b, a], ``scale``, ``position``)."""
    vis[path].set_property(key, value)


def frame_scene(
    vis: meshcat.Visualizer,
    centre: np.ndarray,
    camera_offset: np.ndarray,
    floor_z: float | None = None,
    axes: bool = True,
) -> None:
    """Aim meshcat's camera at ``centre`` from ``centre + camera_offset`` (world, Z up) [m].

    meshcat 0.3's orbit camera always looks at the world origin (no ``set_cam_target``), so the
    drawn scene (``/meshcat``), the grid and the axes are shifted by ``-centre`` together: the
    picture is the same as a camera aimed at ``centre``, and orbiting turns around the robot.

    Args:
        floor_z: Height [m] (world) of meshcat's grid, the floor; None leaves it at z = 0.
        axes: False hides meshcat's unlabelled red/green/blue world axes.
    """
    shift = np.eye(4)
    shift[:3, 3] = -np.asarray(centre, dtype=float)
    for path in (ROOT, "/Grid", "/Axes"):
        vis[path].set_transform(shift)
    if floor_z is not None:
        grid = shift.copy()
        grid[2, 3] += float(floor_z)
        vis["/Grid"].set_transform(grid)
    if not axes:
        vis["/Axes"].set_property("visible", False)
    x, y, z = (float(c) for c in camera_offset)
    vis[CAMERA_NODE].set_property("position", [x, z, -y])


# --- animation --------------------------------------------------------------------------------


def _float32_ext(values: np.ndarray) -> umsgpack.Ext:
    """Pack a float array as meshcat's msgpack Float32Array extension (4 bytes a number)."""
    return umsgpack.Ext(0x17, np.ascontiguousarray(values, dtype=np.float32).ravel().tobytes())


def track(name: str, jstype: str, times: np.ndarray, values: np.ndarray, discrete: bool = False):
    """Return one lowered three.js keyframe track.

    Args:
        name: Object property, e.g. ``"position"``, ``"quaternion"``, ``"scale"``, ``"visible"``.
        jstype: three.js track type: ``"vector3"``, ``"quaternion"`` (x, y, z, w), ``"bool"``.
        times: Key times (K,) [s].
        values: Key values (K, d), flattened row by row.
        discrete: Hold each key until the next one instead of interpolating.
    """
    lowered: dict[str, Any] = {
        "name": "." + name,
        "type": jstype,
        "times": _float32_ext(times),
        "values": _float32_ext(values) if jstype != "bool" else [bool(v) for v in values],
    }
    if discrete:
        lowered["interpolation"] = INTERPOLATE_DISCRETE
    return lowered


#: The ``fps`` written in every clip. three.js's ``AnimationClip.parse`` divides the key times
#: by it (meshcat-python writes frame numbers); our key times are seconds, so 1: the replay
#: plays in real time (with the frame rate written here it played ``fps`` times too fast).
CLIP_FPS = 1.0


def animation_command(clips: dict[str, list[dict[str, Any]]], play: bool = True) -> dict[str, Any]:
    """Return the lowered ``set_animation`` command for ``{node path: [tracks]}``.

    Args:
        clips: Tracks per node path (absolute, e.g. ``/meshcat/pinocchio/visuals/link1_0``),
            key times in seconds.
        play: Start playing (looping) on load; False shows frame 0 until "play" is pressed.
    """
    return {
        "type": "set_animation",
        "path": "",
        "animations": [
            {"path": path, "clip": {"fps": CLIP_FPS, "name": "default", "tracks": tracks}}
            for path, tracks in clips.items()
        ],
        "options": {"play": bool(play), "repetitions": 1e9},
    }


def quaternions_xyzw(rotations: np.ndarray) -> np.ndarray:
    """Return unit quaternions (K, 4) as (x, y, z, w) of rotation matrices (K, 3, 3).

    The columns are normalised first, so a transform carrying a mesh scale gives its rotation.
    Consecutive quaternions are sign-aligned so interpolation takes the short way.
    """
    import pinocchio as pin

    out = np.empty((len(rotations), 4))
    for i, rotation in enumerate(rotations):
        unit = rotation / np.linalg.norm(rotation, axis=0)
        q = pin.Quaternion(unit).normalized()
        out[i] = (q.x, q.y, q.z, q.w)
        if i and float(out[i] @ out[i - 1]) < 0.0:
            out[i] = -out[i]
    return out


def transform_from_command(command: dict[str, Any]) -> np.ndarray:
    """Return the 4x4 matrix of a lowered ``set_transform`` command (stored column-major)."""
    return np.asarray(command["matrix"], dtype=float).reshape(4, 4).T


# --- static HTML ------------------------------------------------------------------------------

_HTML = """<!DOCTYPE html>
<html>
<head><meta charset="utf-8"><title>{title}</title>
<style>body {{ margin: 0; }} #meshcat-pane {{ width: 100vw; height: 100vh; overflow: hidden; }}
{style}
</style></head>
<body>
<div id="meshcat-pane"></div>
{overlay}
<script>
{viewer_js}
</script>
<script>
var viewer = new MeshCat.Viewer(document.getElementById("meshcat-pane"));
function exoVsaBytes(text) {{
  var raw = atob(text), bytes = new Uint8Array(raw.length);
  for (var i = 0; i < raw.length; i++) bytes[i] = raw.charCodeAt(i);
  return bytes;
}}
var exoVsaCommands = [
{commands}
];
for (var i = 0; i < exoVsaCommands.length; i++) {{
  viewer.handle_command_bytearray(exoVsaBytes(exoVsaCommands[i]));
}}
</script>
{script}
</body>
</html>
"""


def static_html(
    commands: Sequence[dict[str, Any]],
    title: str = "exo_vsa replay",
    overlay: str = "",
    style: str = "",
    script: str = "",
) -> str:
    """Return a self-contained HTML page that replays lowered meshcat ``commands`` in order.

    meshcat's ``main.min.js`` is inlined and each command is a base64 msgpack string decoded
    synchronously (meshcat's own ``static_html`` uses ``fetch`` on data URLs, whose completion
    order is not guaranteed, and needs a running server).

    Args:
        commands: Lowered meshcat commands.
        title: Page title (HTML-escaped here).
        overlay: HTML drawn over the 3D view (legend, readout), inserted as given.
        style: CSS added to the page's style sheet.
        script: A ``<script>`` element run after the scene is loaded (``viewer`` is defined).
    """
    encoded = ",\n".join(
        '"' + base64.b64encode(umsgpack.packb(cmd)).decode("ascii") + '"' for cmd in commands
    )
    viewer_js = _VIEWER_JS.read_text(encoding="utf-8").replace("</script", "<\\/script")
    return _HTML.format(
        title=html_escape(title),
        viewer_js=viewer_js,
        commands=encoded,
        overlay=overlay,
        style=style,
        script=script,
    )


def decode_html_commands(html: str) -> list[dict[str, Any]]:
    """Return the meshcat commands embedded in a page written by :func:`static_html`."""
    start = html.index("var exoVsaCommands = [") + len("var exoVsaCommands = [")
    end = html.index("];", start)
    chunks = [c.strip().strip('"') for c in html[start:end].split(",") if c.strip()]
    return [umsgpack.unpackb(base64.b64decode(chunk)) for chunk in chunks]


def decode_float32(ext: Any) -> np.ndarray:
    """Return the float array packed by :func:`track` (a msgpack Float32Array extension)."""
    return np.frombuffer(ext.data, dtype=np.float32)


# --- server process ---------------------------------------------------------------------------

#: Servers not closed yet; strong references, so one whose owner was dropped still stops at exit.
_LIVE_SERVERS: set[ServerProcess] = set()


def _close_all() -> None:
    for server in list(_LIVE_SERVERS):
        server.close()


atexit.register(_close_all)


class ServerProcess:
    """meshcat's websocket + ZeroMQ bridge in a child process bound to one address.

    Started by ``python -m exo_vsa.viz._server``; it exits by itself when this process dies.

    Attributes:
        host: Address both listeners are bound to.
        web_url: The URL the browser page is really served at.
        zmq_url: The ZeroMQ address commands are sent to.
        process: The child process handle (``pid``, ``poll()``).
    """

    def __init__(self, host: str = "127.0.0.1", port: int | None = None, timeout_s: float = 10.0):
        """Start the server and wait (at most ``timeout_s`` [s]) for its two URLs.

        Raises:
            ViewerError: The server did not start or did not report its URLs in time.
        """
        self.host = host
        args = [sys.executable, "-u", "-m", "exo_vsa.viz._server", "--host", host]
        args += ["--parent-pid", str(os.getpid())]
        if port is not None:
            args += ["--port", str(int(port))]
        self.process = subprocess.Popen(
            args,
            stdout=subprocess.PIPE,
            stderr=subprocess.DEVNULL,
            stdin=subprocess.DEVNULL,
            start_new_session=True,  # Ctrl-C in a terminal reaches us, not the server; we stop it
        )
        _LIVE_SERVERS.add(self)
        urls: dict[str, str] = {}
        deadline = time.monotonic() + timeout_s
        if self.process.stdout is None:  # cannot happen with stdout=PIPE; narrows the type
            raise ViewerError("server stdout is not a pipe")
        selector = selectors.DefaultSelector()
        selector.register(self.process.stdout, selectors.EVENT_READ)
        buffer = b""
        while len(urls) < 2:
            remaining = deadline - time.monotonic()
            if remaining <= 0 or self.process.poll() is not None:
                self.close()
                raise ViewerError(f"server did not start on {host!r} (exit {self.process.poll()})")
            if not selector.select(timeout=remaining):
                continue
            chunk = os.read(self.process.stdout.fileno(), 4096)
            buffer += chunk
            *lines, rest = buffer.split(b"\n")
            buffer = rest
            for line in lines:
                key, _, value = line.decode("utf-8", "replace").strip().partition("=")
                if key in ("zmq_url", "web_url"):
                    urls[key] = value
        selector.close()
        self.zmq_url = urls["zmq_url"]
        self.web_url = urls["web_url"]

    @property
    def running(self) -> bool:
        """Whether the child process is still alive."""
        return self.process.poll() is None

    def close(self, timeout_s: float = 3.0) -> None:
        """Stop the server by its handle: terminate, kill after ``timeout_s`` [s]; idempotent."""
        if self.process.poll() is None:
            self.process.terminate()
            try:
                self.process.wait(timeout=timeout_s)
            except subprocess.TimeoutExpired:
                self.process.kill()
                self.process.wait()
        if self.process.stdout is not None:
            self.process.stdout.close()
        _LIVE_SERVERS.discard(self)
