"""Meshcat visualisation: a live viewer, self-contained HTML replays, and overlay geometry.

meshcat is used only by :mod:`exo_vsa.viz._meshcat` (and the server entry point
:mod:`exo_vsa.viz._server`); :mod:`exo_vsa.viz.overlays` is pure numpy.
"""

from exo_vsa.exceptions import ViewerError
from exo_vsa.viz.overlays import (
    Ellipsoid,
    stiffness_colour,
    stiffness_ellipsoid,
    torque_bar_length,
)
from exo_vsa.viz.replay import ReplayInfo, write_html_replay
from exo_vsa.viz.scene import RobotScene, load_log
from exo_vsa.viz.viewer import LiveViewer, display_available, replay_loop, start_live_viewer

__all__ = [
    "Ellipsoid",
    "LiveViewer",
    "ReplayInfo",
    "RobotScene",
    "ViewerError",
    "display_available",
    "load_log",
    "replay_loop",
    "start_live_viewer",
    "stiffness_colour",
    "stiffness_ellipsoid",
    "torque_bar_length",
    "write_html_replay",
]
