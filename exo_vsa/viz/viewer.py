"""The live viewer: Pinocchio's ``MeshcatVisualizer`` fed by a simulator callback at <= 30 Hz.

:class:`LiveViewer` starts meshcat's server bound to ``127.0.0.1`` (unless a host is passed),
prints the URL it really serves, and exposes :meth:`LiveViewer.on_state`, a callback a simulator
calls every tick: it returns at once (two float comparisons) unless a frame is due, so the control
loop is not slowed. The server process is stopped by its handle at :meth:`LiveViewer.close`, on
leaving a ``with`` block, at interpreter exit and on Ctrl-C; it also exits by itself when its
parent dies. :func:`start_live_viewer` returns None with a printed reason on a machine with no
display and no browser, so headless runs never block. :func:`replay_loop` plays a SimLog in a loop
until Ctrl-C (``exo-vsa view``).
"""

from __future__ import annotations

import ipaddress
import math
import os
import sys
import threading
import time
import webbrowser
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin

from exo_vsa.exceptions import ParameterError
from exo_vsa.viz import _meshcat
from exo_vsa.viz import overlays as ov
from exo_vsa.viz.replay import frame_indices
from exo_vsa.viz.scene import ELLIPSOID, JOINTS, RobotScene, load_log, torque_bar_centre

#: Default refresh rate of the live viewer [Hz].
DEFAULT_RATE_HZ = 30.0
#: TCP ports a user may ask for (0, "any free port", is refused: meshcat would print port 0 in a
#: URL it does not serve; leaving the port out takes the first free one from 7000).
PORT_RANGE = (1, 65535)


def check_port(port: Any) -> int | None:
    """Return ``port`` as an int (None stays None), or raise if it is not a TCP port.

    Raises:
        ParameterError: Not an integer in :data:`PORT_RANGE` (0 and 70000 included).
    """
    if port is None:
        return None
    low, high = PORT_RANGE
    if isinstance(port, bool) or not isinstance(port, (int, np.integer)) or not low <= port <= high:
        raise ParameterError(
            "port",
            port,
            f"an integer in [{low}, {high}]",
            "leave it out to take the first free port from 7000; 0 (any port) is not supported",
        )
    return int(port)


def is_loopback(host: str) -> bool:
    """Whether ``host`` is a loopback address (``127.0.0.0/8``, ``::1``, ``localhost``)."""
    try:
        return ipaddress.ip_address(host).is_loopback
    except ValueError:
        return host == "localhost"


def exposure_warning(host: str, web_url: str, zmq_url: str) -> str:
    """What a server bound to ``host`` exposes, as a warning ("" on a loopback address)."""
    if is_loopback(host):
        return ""
    return (
        f"exo_vsa viewer: WARNING: listening on {host!r}, not loopback: anyone who can reach this "
        f"machine can open the viewer page {web_url} (HTTP and websocket, no authentication: "
        f"the robot model and its motion) and send scene commands to the ZeroMQ port {zmq_url} "
        "(no authentication: can draw into or clear the viewer). Use the default 127.0.0.1 "
        "and an SSH tunnel to view from another machine."
    )


def display_available() -> tuple[bool, str]:
    """Return whether a browser can show the viewer here, and why (not)."""
    if sys.platform in ("darwin", "win32"):
        return True, f"desktop platform {sys.platform}"
    for variable in ("DISPLAY", "WAYLAND_DISPLAY"):
        if os.environ.get(variable):
            return True, f"${variable} is set"
    try:
        browser = webbrowser.get()
    except webbrowser.Error:
        return False, "no display ($DISPLAY/$WAYLAND_DISPLAY unset) and no web browser found"
    name = getattr(browser, "name", type(browser).__name__)
    if type(browser).__name__ in ("GenericBrowser", "BackgroundBrowser") or name in (
        "www-browser",
    ):
        return False, f"no display; only a console browser ({name}) found"
    return True, f"browser {name}"


def _reachable_samples(model: Any, count: int = 48) -> np.ndarray:
    """Return ``count`` configurations spread over the joint limits (neutral where unbounded)."""
    neutral = pin.neutral(model)
    low, high = np.array(model.lowerPositionLimit), np.array(model.upperPositionLimit)
    bounded = np.isfinite(low) & np.isfinite(high) & (high - low < 1e3)
    rng = np.random.default_rng(0)  # the same framing every run
    samples = np.tile(neutral, (count, 1))
    samples[:, bounded] = rng.uniform(low[bounded], high[bounded], (count, int(bounded.sum())))
    return np.vstack([neutral, samples])


class LiveViewer:
    """A meshcat server plus Pinocchio's ``MeshcatVisualizer``, updated by :meth:`on_state`.

    Attributes:
        url: The URL the viewer page is served at (on ``host``).
        host: The address the server's listeners are bound to.
        period_s: Minimum time between two drawn frames [s] (1 / rate).
        frames_drawn: Frames sent to the viewer so far.
        frames_skipped: Due frames replaced by a newer one before the drawing thread got to
            them (background mode; a viewer shows the latest state, the count says how many).
        failed: Why updates stopped (server gone), or "" while healthy; updates are then skipped.
        server: The server process handle (``server.process.pid``).
    """

    def __init__(
        self,
        urdf: str | Path,
        package_dirs: Sequence[str | Path] = (),
        joint_names: Sequence[str] | None = None,
        hand_frame: str | None = None,
        host: str = "127.0.0.1",
        port: int | None = None,
        rate_hz: float = DEFAULT_RATE_HZ,
        overlays: bool = True,
        stiffness_range: tuple[float, float] = ov.STIFFNESS_COLOUR_RANGE,
        quiet: bool = False,
        background: bool = True,
    ) -> None:
        """Start the server, load the robot, print the URL.

        Args:
            urdf: URDF XML or path of the simulated model.
            package_dirs: Folders for ``package://`` mesh paths.
            joint_names: Actuated joints (order of ``extras`` arrays); default all 1-dof joints.
            hand_frame: Frame of the hand (ellipsoid position when ``extras`` has none).
            host: Address to bind; ``127.0.0.1`` unless the user asks for another.
            port: HTTP port; default the first free one from 7000.
            rate_hz: Maximum refresh rate [Hz], in (0, 120].
            overlays: Draw the ellipsoid, joint collars and torque bars.
            stiffness_range: Collar colour range (k_min, k_max) [N·m/rad].
            quiet: Do not print the URL.
            background: Draw in a thread, so a due :meth:`on_state` only copies the state
                (microseconds) instead of waiting for about 20 ZeroMQ round trips (milliseconds).

        Raises:
            ParameterError: ``rate_hz`` out of range, ``port`` not in [1, 65535].
            URDFError: The URDF is refused by the guard or does not load.
            ViewerError: The server did not start.
        """
        if not 0 < rate_hz <= 120:
            raise ParameterError("rate_hz", rate_hz, "(0, 120] [Hz]")
        port = check_port(port)
        self.scene = RobotScene(urdf, package_dirs, joint_names, hand_frame)
        self.period_s = 1.0 / rate_hz
        self.overlays = overlays
        self.stiffness_range = stiffness_range
        self.frames_drawn = 0
        self.frames_skipped = 0
        self.failed = ""
        self._draw_lock = threading.Lock()
        self._pending: tuple[np.ndarray, dict[str, np.ndarray]] | None = None
        self._wake = threading.Condition()
        self._closing = False
        self._worker: threading.Thread | None = None
        self._next_t = -math.inf
        self._last_t = -math.inf
        self._grid_start, self._grid_count = 0.0, 0
        self.server = _meshcat.ServerProcess(host=host, port=port)
        self.host = host
        self.url = self.server.web_url
        try:
            self._vis = _meshcat.connect(self.server.zmq_url)
            self._viz = self.scene.attach(self._vis, show_overlays=overlays)
            self.frame(_reachable_samples(self.scene.model))
        except Exception:
            self.close()
            raise
        if background:
            self._worker = threading.Thread(target=self._drain, name="exo_vsa-viewer", daemon=True)
            self._worker.start()
        warning = exposure_warning(host, self.url, self.server.zmq_url)
        if warning:  # printed even when quiet: it is about who else can connect
            print(warning, file=sys.stderr, flush=True)
        if not quiet:
            where = "loopback only" if not warning else f"on {host}: reachable from other machines"
            print(f"exo_vsa viewer: open {self.url} (listening {where})", flush=True)

    def frame(self, q_samples: np.ndarray, extra_points: np.ndarray | None = None) -> None:
        """Aim the camera so the robot at configurations ``q_samples`` (K, nq) fills the view.

        The viewer starts framed on configurations spread over the joint limits; a caller that
        knows the motion (a task's trajectory, a log) can frame it tighter.

        Args:
            q_samples: Configurations (K, nq) [rad].
            extra_points: Other points (M, 3) [m] to keep in view (hand path, target).
        """
        centre, offset = self.scene.framing(np.atleast_2d(q_samples), extra_points)
        with self._draw_lock:
            _meshcat.frame_scene(self._vis, centre, offset)

    def draw_static(self, log: Mapping[str, np.ndarray]) -> None:
        """Draw the reference path and the target of a SimLog."""
        with self._draw_lock:  # one thread at a time on the ZeroMQ socket
            self.scene.draw_static(self._vis, log)

    def on_state(self, t: float, q: Any, extras: Mapping[str, Any] | None = None) -> bool:
        """Draw the state if a frame is due; a simulator calls this every tick.

        Frames are due on a grid of ``period_s`` from the first call, so a 1 kHz stream is drawn
        at 30 Hz on average. When not due it returns False after two float comparisons. When ``t``
        goes back (a replay restarts), the call draws and the grid restarts.

        Args:
            t: Simulation time [s].
            q: Configuration (nq,) [rad].
            extras: Optional ``stiffness`` (n_act,) [N·m/rad], ``spring_torque`` (n_act,) [N·m],
                ``hand_position`` (3,) [m], ``cartesian_stiffness`` (3, 3) [N/m].

        Returns:
            Whether a frame was due (drawn, or queued for the drawing thread in background mode).
        """
        if self._last_t <= t < self._next_t or self.failed:
            return False
        if t < self._last_t or t >= self._next_t + self.period_s:  # restart, first call, or lag
            self._grid_start, self._grid_count = t, 0
        self._grid_count += 1
        # Due times start + n * period (counted, not summed, so they do not drift); 1 ns slack
        # so a sample exactly on the grid is due despite rounding.
        self._next_t = self._grid_start + self._grid_count * self.period_s - 1e-9
        self._last_t = t
        if self._worker is None:
            return self.draw(q, extras)
        state = np.array(q, dtype=float)
        copied = {key: np.array(value, dtype=float) for key, value in (extras or {}).items()}
        with self._wake:
            if self._pending is not None:
                self.frames_skipped += 1
            self._pending = (state, copied)
            self._wake.notify()
        return True

    def _drain(self) -> None:
        """Drawing thread: draw the latest pending state until closed."""
        while True:
            with self._wake:
                while self._pending is None and not self._closing:
                    self._wake.wait()
                if self._closing:
                    return
                state, extras = self._pending  # type: ignore[misc]
                self._pending = None
            self.draw(state, extras)
            with self._wake:
                self._wake.notify_all()  # for flush()

    def flush(self, timeout_s: float = 5.0) -> bool:
        """Wait until the drawing thread has drawn the pending state; return whether it has."""
        deadline = time.monotonic() + timeout_s
        with self._wake:
            while self._pending is not None and not self.failed:
                remaining = deadline - time.monotonic()
                if remaining <= 0:
                    return False
                self._wake.wait(remaining)
        with self._draw_lock:  # a draw in progress has finished
            return not self.failed

    def draw(self, q: Any, extras: Mapping[str, Any] | None = None) -> bool:
        """Draw a configuration now (no rate limit); return False if the viewer has failed.

        Args:
            q: Configuration (nq,) [rad].
            extras: As in :meth:`on_state`.
        """
        with self._draw_lock:
            if self.failed:
                return False
            try:
                self._viz.display(np.asarray(q, dtype=float))
                if self.overlays:
                    self._draw_overlays(extras or {})
            except Exception as error:  # a dead server must not kill the simulation
                self.failed = f"viewer stopped: {type(error).__name__}: {error}"
                print(f"exo_vsa viewer: {self.failed}", file=sys.stderr)
                return False
            self.frames_drawn += 1
            return True

    def _draw_overlays(self, extras: Mapping[str, Any]) -> None:
        vis = self._vis
        for j, matrix in enumerate(self.scene.joint_transforms()):
            base = f"{JOINTS}/{self.scene.joints[j].name}"
            _meshcat.set_transform(vis, base, matrix)
            if "stiffness" in extras:
                rgb = ov.stiffness_colour(float(extras["stiffness"][j]), *self.stiffness_range)
                _meshcat.set_property(vis, f"{base}/collar", "color", [*rgb, 1.0])
            if "spring_torque" in extras:
                length, _ = ov.torque_bar_length(float(extras["spring_torque"][j]))
                bar = np.diag([max(abs(length), 1e-6), 1.0, 1.0, 1.0])
                bar[0, 3] = float(torque_bar_centre(length))
                _meshcat.set_transform(vis, f"{base}/torque", bar)
        if "cartesian_stiffness" in extras:
            ellipsoid = ov.stiffness_ellipsoid(np.asarray(extras["cartesian_stiffness"]))
            hand = extras.get("hand_position")
            hand = self.scene.hand_position() if hand is None else np.asarray(hand, dtype=float)
            pose = np.eye(4)
            pose[:3, :3] = ellipsoid.axes
            pose[:3, 3] = np.where(np.isfinite(hand), hand, 0.0)
            _meshcat.set_transform(vis, ELLIPSOID, pose)
            radii = ellipsoid.radii if ellipsoid.valid else np.zeros(3)
            _meshcat.set_property(vis, f"{ELLIPSOID}/shape", "scale", [max(r, 1e-6) for r in radii])

    def open_browser(self) -> bool:
        """Open the viewer URL in a browser if one exists; return whether one was launched."""
        ok, reason = display_available()
        if not ok:
            print(f"exo_vsa viewer: not opening a browser: {reason}")
            return False
        return webbrowser.open(self.url, new=2)

    def close(self) -> None:
        """Stop the drawing thread and the server process (idempotent)."""
        with self._wake:
            self._closing = True
            self._wake.notify_all()
        if self._worker is not None:
            self._worker.join(timeout=5.0)
        self.server.close()

    def __enter__(self) -> LiveViewer:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def start_live_viewer(urdf: str | Path, force: bool = False, **kwargs: Any) -> LiveViewer | None:
    """Return a :class:`LiveViewer`, or None (with a printed reason) where nothing could show it.

    Args:
        urdf: URDF XML or path.
        force: Start even with no display and no browser (e.g. to view through an SSH tunnel).
        **kwargs: Passed to :class:`LiveViewer`.
    """
    ok, reason = display_available()
    if not ok and not force:
        print(f"exo_vsa viewer: skipped ({reason}); write an HTML replay instead")
        return None
    return LiveViewer(urdf, **kwargs)


def replay_loop(
    viewer: LiveViewer,
    log: Mapping[str, Any] | str | Path,
    loops: int | None = None,
    speed: float = 1.0,
) -> int:
    """Play a SimLog in the live viewer at real time, looping until Ctrl-C; return frames drawn.

    Args:
        viewer: A started viewer on the log's model.
        log: SimLog mapping or ``.npz`` path.
        loops: Number of passes (None: until Ctrl-C).
        speed: Playback speed factor (> 0).
    """
    if not speed > 0:
        raise ParameterError("speed", speed, "> 0")
    arrays = load_log(log)
    viewer.draw_static(arrays)
    step = max(1, len(arrays["q"]) // 24)
    points = [arrays[key] for key in ("hand_position", "hand_reference") if key in arrays]
    viewer.frame(arrays["q"][::step], np.vstack(points) if points else None)
    index = frame_indices(arrays["t"], 1.0 / viewer.period_s)
    names = ("stiffness", "spring_torque", "hand_position", "cartesian_stiffness")
    drawn = 0
    passes = 0
    try:
        while loops is None or passes < loops:
            start = time.monotonic()
            for i in index:
                t = float(arrays["t"][i] - arrays["t"][0])
                extras = {key: arrays[key][i] for key in names if key in arrays}
                drawn += viewer.draw(arrays["q"][i], extras)  # frames are already at the rate
                delay = start + t / speed - time.monotonic()
                if delay > 0:
                    time.sleep(delay)
            passes += 1
    except KeyboardInterrupt:
        print("\nexo_vsa viewer: stopped", flush=True)
    return drawn
