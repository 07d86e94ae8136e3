"""A run as one self-contained HTML file: a meshcat animation that plays in a browser, no server.

:func:`write_html_replay` samples a SimLog at ``fps`` (default 30), draws the robot through
Pinocchio's ``MeshcatVisualizer`` into a recording meshcat window, turns the per-frame placements
of every moving visual into animation tracks, adds the overlays (stiffness ellipsoid at the hand
and the task's target ellipsoid when the log has one, joint stiffness rings, spring torque bars,
reference path, target), draws the patient's body and the floor around an arm exoskeleton
(:mod:`exo_vsa.viz.body`), frames the camera on the robot and writes one HTML page with
meshcat's viewer script inlined, a title with the task's name and a time readout, and a legend
with the collar colour bar (:mod:`exo_vsa.viz.legend`). Nothing in the page loads from the
network.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from exo_vsa.exceptions import ParameterError
from exo_vsa.files import replace_atomically
from exo_vsa.viz import _meshcat
from exo_vsa.viz import body as body_geometry
from exo_vsa.viz import overlays as ov
from exo_vsa.viz.legend import STYLE, LegendContent, legend_html, readout_script
from exo_vsa.viz.scene import (
    ELLIPSOID,
    JOINTS,
    TARGET_ELLIPSOID,
    TARGET_STIFFNESS_KEYS,
    RobotScene,
    load_log,
    torque_bar_centre,
)

#: Collar colours in the replay (the log scale split in this many bins).
COLOUR_BINS = 9
#: Scale of a hidden node (three.js needs a non-singular matrix).
HIDDEN = 1e-6


@dataclass(frozen=True)
class ReplayInfo:
    """What :func:`write_html_replay` wrote.

    Attributes:
        path: The HTML file.
        frames: Animation frames (samples of the log at ``fps``).
        fps: Frame rate [Hz].
        duration_s: Animated duration, ``(frames - 1) / fps`` [s].
        size_bytes: File size [bytes].
        animated_paths: meshcat paths with animation tracks (every moving visual, and the
            overlay nodes).
        ellipsoid_invalid_frames: Frames whose stiffness had inf/NaN or a negative eigenvalue
            (ellipsoid hidden), or had no stiffness logged.
        ellipsoid_clipped_frames: Frames with an ellipsoid radius capped at its maximum.
        torque_clipped_frames: Frames with a torque bar capped (or a NaN torque).
        stiffness_range: (k_min, k_max) of the collar colour scale [N·m/rad].
        stature: Height [m] of the drawn body, or None when no body is drawn.
        target_ellipsoid: Whether the task's target stiffness ellipsoid is drawn.
    """

    path: Path
    frames: int
    fps: float
    duration_s: float
    size_bytes: int
    animated_paths: tuple[str, ...]
    ellipsoid_invalid_frames: int
    ellipsoid_clipped_frames: int
    torque_clipped_frames: int
    stiffness_range: tuple[float, float]
    stature: float | None = None
    target_ellipsoid: bool = False


#: A paused page shows frame 0 of every track (the overlays' too, which have no pose before the
#: animation runs): three.js applies a track only to an action that was started, so start the
#: animation, pause it and seek to 0. meshcat's "play" then plays from there.
_HOLD_FIRST_FRAME = """<script>
viewer.animator.play(); viewer.animator.pause(); viewer.animator.seek(0);
</script>"""


def frame_indices(t: np.ndarray, fps: float) -> np.ndarray:
    """Return the log sample nearest to each frame time ``t[0] + k / fps``, k = 0 .. floor(D fps).

    Args:
        t: Sample times (N,) [s], non-decreasing.
        fps: Frame rate [Hz], > 0.
    """
    duration = float(t[-1] - t[0])
    count = int(math.floor(duration * fps + 1e-9)) + 1
    times = t[0] + np.arange(count) / fps
    right = np.clip(np.searchsorted(t, times), 1, max(len(t) - 1, 1))
    left = right - 1
    if len(t) == 1:
        return np.zeros(count, dtype=int)
    nearer_left = np.abs(times - t[left]) <= np.abs(t[right] - times)
    return np.where(nearer_left, left, right)


def _stiffness_range(log: Mapping[str, np.ndarray]) -> tuple[float, float]:
    values = np.asarray(log.get("stiffness", []), dtype=float).ravel()
    values = values[np.isfinite(values) & (values > 0)]
    if len(values) == 0 or values.min() * 1.01 >= values.max():
        return ov.STIFFNESS_COLOUR_RANGE
    return float(values.min()), float(values.max())


def _tracks_of_transforms(times: np.ndarray, matrices: np.ndarray) -> list[dict[str, Any]]:
    return [
        _meshcat.track("position", "vector3", times, matrices[:, :3, 3]),
        _meshcat.track(
            "quaternion", "quaternion", times, _meshcat.quaternions_xyzw(matrices[:, :3, :3])
        ),
    ]


def write_html_replay(
    path: str | Path,
    urdf_xml_or_path: str | Path | None,
    log: Mapping[str, Any] | str | Path,
    fps: float = 30.0,
    overlays: bool = True,
    package_dirs: Sequence[str | Path] = (),
    stiffness_range: tuple[float, float] | None = None,
    show_model: bool = True,
    autoplay: bool = True,
    title: str = "exo_vsa replay",
    body: bool | None = None,
    task: str | None = None,
    legend: bool = True,
) -> ReplayInfo:
    """Write a self-contained HTML replay of a SimLog; return what was written.

    Args:
        path: Output ``.html`` file (its folder is created).
        urdf_xml_or_path: URDF XML or path of the simulated model; None uses the log's
            ``urdf_xml``.
        log: SimLog mapping or ``.npz`` path (layout in :mod:`exo_vsa.viz.scene`).
        fps: Animation frame rate [Hz], in (0, 120]; the log is sampled at the nearest sample.
        overlays: Draw the stiffness ellipsoid, joint collars, torque bars, reference path and
            target (False: the robot alone).
        package_dirs: Folders for ``package://`` mesh paths.
        stiffness_range: Collar colour range (k_min, k_max) [N·m/rad]; default the log's
            finite positive stiffness range.
        show_model: False hides the robot and overlays (the same page with an empty scene; the
            browser test's reference).
        autoplay: Play (looping) when the page opens; False shows frame 0 until "play" in
            meshcat's Animations panel is pressed (a deterministic picture, for tests).
        title: HTML page title.
        body: Draw the patient's body and put the floor under the feet; None (default): when
            the model is an arm exoskeleton (:attr:`RobotScene.is_arm_exoskeleton`). The
            stature comes from the model (:meth:`RobotScene.stature`).
        task: Task name in the page's title line; None: the log's ``task`` if it has one.
        legend: Draw the title, time readout and legend over the view.

    Raises:
        ParameterError: Bad ``fps``, log layout, or no URDF given or logged.
        URDFError: The URDF does not load or lacks a logged joint or frame.
    """
    if not 0 < fps <= 120:
        raise ParameterError("fps", fps, "(0, 120] [Hz]")
    arrays = load_log(log)
    scene = _scene_of(arrays, urdf_xml_or_path, package_dirs)
    k_range = stiffness_range or _stiffness_range(arrays)
    if task is None:
        task = str(arrays["task"].item()) if "task" in arrays else ""
    draw_body = scene.is_arm_exoskeleton if body is None else body
    stature = scene.stature() if draw_body else None
    target_key = next((key for key in TARGET_STIFFNESS_KEYS if key in arrays), None)
    draw_target = overlays and target_key is not None

    index = frame_indices(arrays["t"], fps)
    times = np.arange(len(index)) / fps
    vis, window = _meshcat.recording_visualizer()
    viz = scene.attach(vis, show_overlays=overlays, colour_bins=COLOUR_BINS)
    if overlays:
        scene.draw_static(vis, arrays)
        if draw_target:
            scene.draw_target_ellipsoid(vis)
    if stature is not None:
        scene.draw_body(vis, stature)

    clips, hands, joint_frames = _pose_tracks(viz, window, scene, arrays, index, times)
    invalid = clipped = torque_clipped = 0
    if overlays:
        invalid, clipped, torque_clipped = _overlay_tracks(
            clips,
            arrays,
            index,
            times,
            scene,
            (hands, joint_frames),
            (k_range, target_key if draw_target else None),
        )
        root = _meshcat.ROOT
        clips = {(k if k.startswith("/") else f"{root}/{k}"): v for k, v in clips.items()}
    _frame_view(vis, scene, arrays, index, hands, stature)
    if not show_model:
        _meshcat.set_property(vis, _meshcat.ROOT, "visible", False)
    window.commands.append(_meshcat.animation_command(clips, play=autoplay))

    out = Path(path)
    out.parent.mkdir(parents=True, exist_ok=True)
    page: dict[str, str] = {}
    if legend:
        content = LegendContent(
            task=task,
            t0=float(arrays["t"][0]),
            duration=(len(index) - 1) / fps,
            stiffness_range=k_range,
            colour_bins=COLOUR_BINS,
            overlays=overlays,
            target_ellipsoid=draw_target,
            reference=_has_reference(arrays),
            target_point="target" in arrays,
            stature=stature,
        )
        page = {
            "overlay": legend_html(content),
            "style": STYLE,
            "script": readout_script(content.t0),
        }
    if not autoplay:
        page["script"] = page.get("script", "") + _HOLD_FIRST_FRAME
    html = _meshcat.static_html(window.commands, title=title, **page).encode("utf-8")
    replace_atomically(out, lambda handle: handle.write(html), durable=False)  # never half a page
    return ReplayInfo(
        path=out,
        frames=len(index),
        fps=float(fps),
        duration_s=(len(index) - 1) / fps,
        size_bytes=out.stat().st_size,
        animated_paths=tuple(sorted(clips)),
        ellipsoid_invalid_frames=invalid,
        ellipsoid_clipped_frames=clipped,
        torque_clipped_frames=torque_clipped,
        stiffness_range=k_range,
        stature=stature,
        target_ellipsoid=draw_target,
    )


def _scene_of(arrays: Mapping[str, Any], urdf: str | Path | None, package_dirs: Any) -> Any:
    """The :class:`RobotScene` of the log (its URDF, joints and hand frame unless given),
    checked against the logged configurations."""
    if urdf is None:
        if "urdf_xml" not in arrays:
            raise ParameterError("urdf_xml_or_path", None, "URDF XML/path, or a log with urdf_xml")
        urdf = str(arrays["urdf_xml"].item())
    hand_frame = str(arrays["hand_frame"].item()) if "hand_frame" in arrays else None
    joint_names = [str(n) for n in arrays["joint_names"]] if "joint_names" in arrays else None
    scene = RobotScene(urdf, package_dirs, joint_names, hand_frame)
    if arrays["q"].shape[1] != scene.model.nq:
        raise ParameterError("q", arrays["q"].shape, f"(N, nq={scene.model.nq}) for this URDF")
    return scene


def _has_reference(arrays: Mapping[str, Any]) -> bool:
    """Whether the log carries a hand reference on at least one sample."""
    reference = arrays.get("hand_reference")
    return reference is not None and bool(np.isfinite(reference).all(axis=1).any())


def _pose_tracks(viz, window, scene, arrays, index, times) -> tuple:  # noqa: ANN001
    """Let Pinocchio place every visual at every frame and keep its ``set_transform``
    commands as animation tracks: ``(clips, hand positions, joint frames)`` per frame."""
    start = len(window.commands)
    placements: dict[str, list[np.ndarray]] = {}
    joint_frames, hands = [], []
    for i in index:
        viz.display(arrays["q"][i])
        joint_frames.append(scene.joint_transforms())
        hands.append(scene.hand_position())
    for command in window.commands[start:]:
        placements.setdefault(command["path"], []).append(_meshcat.transform_from_command(command))
    first = {cmd["path"]: cmd for cmd in window.commands[start:][::-1]}  # keeps the first of each
    del window.commands[start:]
    window.commands.extend(first.values())  # frame 0 pose (and any mesh scale) before playing
    clips: dict[str, list[dict[str, Any]]] = {}
    for node, matrices in placements.items():
        stacked = np.array(matrices)
        if np.ptp(stacked, axis=0).max() > 1e-9:
            clips[node] = _tracks_of_transforms(times, stacked)
    return clips, hands, joint_frames


def _overlay_tracks(clips, arrays, index, times, scene, frames, ranges) -> tuple[int, int, int]:  # noqa: ANN001
    """The ellipsoids', collars' and torque bars' tracks into ``clips``; returns the invalid
    and clipped ellipsoid frames and the clipped torque frames."""
    hands, joint_frames = frames
    k_range, target_key = ranges
    hand = arrays["hand_position"][index] if "hand_position" in arrays else np.array(hands)
    stiffness = arrays.get("cartesian_stiffness")
    invalid, clipped = _ellipsoid_tracks(clips, times, stiffness, index, hand, ELLIPSOID)
    if target_key is not None:
        target = arrays[str(target_key)]
        _ellipsoid_tracks(clips, times, target, index, hand, TARGET_ELLIPSOID)
    torque_clipped = _joint_tracks(clips, times, arrays, index, scene, joint_frames, k_range)
    return invalid, clipped, torque_clipped


def _frame_view(vis, scene, arrays, index, hands, stature) -> None:  # noqa: ANN001
    """Frame the camera on the robot, the hand's path, the references and the body; the
    floor under the feet when a body is drawn."""
    sample = index[np.linspace(0, len(index) - 1, min(len(index), 24)).round().astype(int)]
    extra = [np.array(hands)]
    for key in ("hand_reference", "hand_position"):
        if key in arrays:
            extra.append(arrays[key][index])
    if "target" in arrays:
        extra.append(arrays["target"][None, :])
    if stature is not None:
        extra.append(body_geometry.framing_points(stature))
    centre, offset = scene.framing(arrays["q"][sample], np.vstack(extra))
    floor = body_geometry.floor_height(stature) + 0.002 if stature is not None else None
    _meshcat.frame_scene(vis, centre, offset, floor_z=floor, axes=False)


def _ellipsoid_tracks(clips, times, stiffness, index, hand, node) -> tuple[int, int]:
    """Add an ellipsoid's pose and scale tracks at ``node`` for the (N, 3, 3) ``stiffness``
    [N/m] (None: hidden); return (invalid, clipped) frame counts."""
    count = len(index)
    rotations = np.tile(np.eye(3), (count, 1, 1))
    radii = np.full((count, 3), HIDDEN)
    invalid = clipped = 0
    for f, i in enumerate(index):
        if stiffness is None:
            invalid += 1
            continue
        ellipsoid = ov.stiffness_ellipsoid(stiffness[i])
        rotations[f] = ellipsoid.axes if ellipsoid.valid else rotations[f - 1]
        if ellipsoid.valid:
            radii[f] = np.maximum(ellipsoid.radii, HIDDEN)
        invalid += not ellipsoid.valid
        clipped += ellipsoid.clipped
    matrices = np.tile(np.eye(4), (count, 1, 1))
    matrices[:, :3, :3] = rotations
    matrices[:, :3, 3] = np.where(np.isfinite(hand), hand, 0.0)
    clips[node] = _tracks_of_transforms(times, matrices)
    clips[f"{node}/shape"] = [_meshcat.track("scale", "vector3", times, radii)]
    return invalid, clipped


def _joint_tracks(clips, times, arrays, index, scene, joint_frames, k_range) -> int:
    """Add collar (colour bin) and torque bar tracks per joint; return the capped-bar frames."""
    torque_clipped = 0
    for j, joint in enumerate(scene.joints):
        base = f"{JOINTS}/{joint.name}"
        clips[base] = _tracks_of_transforms(times, np.array([frames[j] for frames in joint_frames]))
        if "stiffness" in arrays:
            bins = np.array(
                [
                    min(int(ov.stiffness_fraction(k, *k_range) * COLOUR_BINS), COLOUR_BINS - 1)
                    if math.isfinite(k) or k == math.inf
                    else -1
                    for k in arrays["stiffness"][index, j].astype(float)
                ]
            )
            for b in range(COLOUR_BINS):
                shown = np.where(bins == b, 1.0, HIDDEN)
                change = np.flatnonzero(np.diff(shown, prepend=np.nan))
                # a key at the last frame too: a clip lasts until its last key, and a shorter
                # clip would loop on its own period, out of step with the robot
                change = np.union1d(change, [len(shown) - 1])
                scale = np.repeat(shown[change, None], 3, axis=1)
                track = _meshcat.track("scale", "vector3", times[change], scale, discrete=True)
                clips[f"{base}/collar/bin{b}"] = [track]
        if "spring_torque" in arrays:
            lengths = np.zeros(len(index))
            for f, tau in enumerate(arrays["spring_torque"][index, j].astype(float)):
                lengths[f], capped = ov.torque_bar_length(tau)
                torque_clipped += capped
            zeros, ones = np.zeros((len(index), 2)), np.ones((len(index), 2))
            position = np.column_stack([torque_bar_centre(lengths), zeros])
            scale = np.column_stack([np.maximum(np.abs(lengths), HIDDEN), ones])
            clips[f"{base}/torque"] = [
                _meshcat.track("position", "vector3", times, position),
                _meshcat.track("scale", "vector3", times, scale),
            ]
    return torque_clipped
