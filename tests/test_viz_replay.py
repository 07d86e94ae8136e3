"""Tests of the self-contained HTML replay: no network loads, every moving body animated, 30 fps."""

import math
import re

import numpy as np
import pinocchio as pin
import pytest
from _viz_data import ARM_URDF, short_log

from exo_vsa.exceptions import ParameterError, URDFError
from exo_vsa.viz import _meshcat
from exo_vsa.viz.replay import frame_indices, write_html_replay

# A reference that leaves the page: src/href attributes, CSS url(), or JS/CSS imports.
_ATTRIBUTE = re.compile(r"""(?:\bsrc|\bhref)\s*=\s*["']?\s*([^"'\s>]+)""", re.IGNORECASE)
_CSS_URL = re.compile(r"""url\(\s*["']?([^"')\s]+)""", re.IGNORECASE)
_NETWORK = re.compile(r"^(?:[a-z][a-z0-9+.-]*:)?//|^(?:https?|wss?|ftp):", re.IGNORECASE)
_NAMESPACES = {"http://www.w3.org/1999/xhtml", "http://www.w3.org/2000/svg"}
# meshcat's Viewer.connect() builds its websocket URL from the page's own host; the static page
# never calls connect() (checked below), and file:// pages have no host.
_OWN_HOST_TEMPLATE = "ws://${location.host}`"


@pytest.fixture(scope="module")
def replay(tmp_path_factory):
    """The HTML replay of the short log, its info and its decoded commands."""
    path = tmp_path_factory.mktemp("replay") / "run.html"
    info = write_html_replay(path, ARM_URDF, short_log(), fps=30)
    html = path.read_text(encoding="utf-8")
    return info, html, _meshcat.decode_html_commands(html)


def _animation(commands):
    (animation,) = [c for c in commands if c["type"] == "set_animation"]
    return {a["path"]: a["clip"] for a in animation["animations"]}


def test_replay_is_self_contained(replay):
    """No src, href or url() points anywhere but the page itself (data: URIs only)."""
    _, html, _ = replay
    refs = _ATTRIBUTE.findall(html) + _CSS_URL.findall(html)
    assert refs, "the inlined viewer has data: URIs; finding none means the scan is broken"
    for ref in refs:
        assert not _NETWORK.match(ref), f"network reference {ref!r}"
        assert ref.startswith(("data:", "#")) or not re.match(r"^[a-z]+:", ref), ref
    # Any absolute URL left is an XML namespace string inside the script, not a load.
    urls = set(re.findall(r"(?:https?|wss?)://[^\s\"'<>)]+", html))
    assert urls <= _NAMESPACES | {_OWN_HOST_TEMPLATE}, urls - _NAMESPACES
    page_script = html[html.index("var viewer = new MeshCat.Viewer") :]
    assert ".connect(" not in page_script and "fetch(" not in page_script
    assert "<script src" not in html.lower() and "<link" not in html.lower()


def test_frame_count_matches_the_decimation(replay):
    """1.5 s at 30 fps is 46 frames; every placement track has 46 keys spaced 1/30 s."""
    info, _, commands = replay
    assert info.frames == math.floor(1.5 * 30 + 1e-9) + 1 == 46
    assert info.duration_s == pytest.approx(1.5)
    clips = _animation(commands)
    for path in (p for p in clips if "/pinocchio/" in p):
        for track in clips[path]["tracks"]:
            times = _meshcat.decode_float32(track["times"])
            assert len(times) == info.frames
            np.testing.assert_allclose(np.diff(times), 1 / 30, rtol=1e-5)


def test_every_moving_body_is_animated_at_pinocchios_placement(replay):
    """Each visual whose placement changes has position/quaternion tracks equal to Pinocchio's."""
    info, _, commands = replay
    clips = _animation(commands)
    log = short_log()
    model = pin.buildModelFromUrdf(str(ARM_URDF))
    visual = pin.buildGeomFromUrdf(model, str(ARM_URDF), pin.GeometryType.VISUAL)
    data, gdata = model.createData(), visual.createData()
    placements = []  # (frames, geometries) of pin.SE3
    for i in frame_indices(log["t"], 30):
        pin.forwardKinematics(model, data, log["q"][i])
        pin.updateGeometryPlacements(model, data, visual, gdata)
        placements.append([pin.SE3(m) for m in gdata.oMg])
    moving = []
    for g, obj in enumerate(visual.geometryObjects):
        matrices = np.array([frame[g].homogeneous for frame in placements])
        path = f"/meshcat/pinocchio/visuals/{obj.name}"
        if np.ptp(matrices, axis=0).max() < 1e-9:
            continue  # the fixed base: drawn once at its pose, not animated
        moving.append(obj.name)
        assert path in clips and path in info.animated_paths, f"moving body {obj.name}"
        tracks = {t["name"]: t for t in clips[path]["tracks"]}
        assert set(tracks) == {".position", ".quaternion"}
        position = _meshcat.decode_float32(tracks[".position"]["values"]).reshape(-1, 3)
        np.testing.assert_allclose(position, matrices[:, :3, 3], atol=1e-5)
        xyzw = _meshcat.decode_float32(tracks[".quaternion"]["values"]).reshape(-1, 4)
        for f, frame in enumerate(placements):
            x, y, z, w = (float(c) for c in xyzw[f])
            rotation = pin.Quaternion(w, x, y, z).normalized().matrix()
            np.testing.assert_allclose(rotation, frame[g].rotation, atol=1e-5)
    # The post and plate are static; the shoulder sphere only rotates, and still counts.
    assert sorted(moving) == sorted(
        [
            "shoulder_abduction_link_0",
            "shoulder_flexion_link_0",
            "upper_arm_0",
            "forearm_0",
            "hand_0",
        ]
    )


def test_overlays_are_animated_and_invalid_stiffness_hides_the_ellipsoid(replay):
    """The ellipsoid follows the hand; inf/NaN stiffness frames draw it hidden and are counted."""
    info, _, commands = replay
    clips = _animation(commands)
    log = short_log()
    index = frame_indices(log["t"], 30)
    tracks = {t["name"]: t for t in clips["/meshcat/overlays/ellipsoid"]["tracks"]}
    position = _meshcat.decode_float32(tracks[".position"]["values"]).reshape(-1, 3)
    np.testing.assert_allclose(position, log["hand_position"][index], atol=1e-5)
    (scale_track,) = clips["/meshcat/overlays/ellipsoid/shape"]["tracks"]
    scale = _meshcat.decode_float32(scale_track["values"]).reshape(-1, 3)
    bad = ~np.all(np.isfinite(log["cartesian_stiffness"][index]), axis=(1, 2))
    assert bad.any() and info.ellipsoid_invalid_frames == int(bad.sum())
    assert np.all(scale[bad] < 1e-5) and np.all(scale[~bad] > 1e-4)
    for joint in log["joint_names"]:
        assert f"/meshcat/overlays/joints/{joint}" in clips
        assert f"/meshcat/overlays/joints/{joint}/torque" in clips


def test_exactly_one_collar_colour_is_shown_per_frame(replay):
    """The colour bins of a joint's collar show one bin at every frame (discrete tracks)."""
    info, _, commands = replay
    clips = _animation(commands)
    times = np.arange(info.frames) / 30
    base = "/meshcat/overlays/joints/elbow_flexion/collar"
    shown = np.zeros(info.frames)
    for path, clip in clips.items():
        if path.startswith(base + "/bin"):
            (track,) = clip["tracks"]
            assert track["interpolation"] == _meshcat.INTERPOLATE_DISCRETE
            key_times = _meshcat.decode_float32(track["times"])
            values = _meshcat.decode_float32(track["values"]).reshape(-1, 3)[:, 0]
            held = values[np.searchsorted(key_times, times + 1e-6, side="right") - 1]
            shown += held > 0.5
    np.testing.assert_array_equal(shown, 1)


def test_log_from_npz_with_its_own_urdf(tmp_path):
    """An .npz log carrying urdf_xml replays with urdf=None, same frame count."""
    log = short_log()
    np.savez(tmp_path / "log.npz", **log)
    info = write_html_replay(tmp_path / "a.html", None, tmp_path / "log.npz", fps=10)
    assert info.frames == 16 and info.size_bytes == (tmp_path / "a.html").stat().st_size


def test_bad_inputs_raise_typed_errors(tmp_path):
    """Bad fps, a q of the wrong width, a missing key or an unknown joint raise before writing."""
    log = short_log()
    with pytest.raises(ParameterError, match="fps"):
        write_html_replay(tmp_path / "x.html", ARM_URDF, log, fps=0)
    with pytest.raises(ParameterError, match="q"):
        write_html_replay(tmp_path / "x.html", ARM_URDF, {**log, "q": log["q"][:, :3]})
    with pytest.raises(ParameterError, match="'t'"):
        write_html_replay(tmp_path / "x.html", ARM_URDF, {"q": log["q"]})
    with pytest.raises(URDFError, match="wrist"):
        write_html_replay(tmp_path / "x.html", ARM_URDF, {**log, "hand_frame": np.array("wrist")})
    assert not (tmp_path / "x.html").exists()


def test_frame_indices_pick_the_nearest_sample():
    """At 1 kHz sampled at 30 fps, frame k takes sample round(k * 1000 / 30)."""
    t = np.arange(1001) / 1000.0
    index = frame_indices(t, 30)
    assert len(index) == 31
    np.testing.assert_array_equal(index, np.round(np.arange(31) * 1000 / 30).astype(int))


@pytest.fixture(scope="module")
def exo_replay(tmp_path_factory):
    """A 10 s synthetic run of the exoskeleton (100 Hz) with a target stiffness, replayed."""
    from exo_vsa.robot import load_exoskeleton
    from exo_vsa.viz.demo_log import synthetic_log

    exo = load_exoskeleton()
    log = synthetic_log(exo.urdf_xml, exo.hand_frame, duration_s=10.0, rate_hz=100.0)
    log["cartesian_stiffness_target"] = 2.0 * log["cartesian_stiffness"]
    log["task"] = np.array("assist-reaching")
    path = tmp_path_factory.mktemp("exo") / "replay.html"
    info = write_html_replay(path, None, log)
    html = path.read_text(encoding="utf-8")
    return info, html, _meshcat.decode_html_commands(html)


def test_ten_second_exoskeleton_replay_is_at_most_5_mb(exo_replay):
    """A 10 s run at 30 fps with body, legend and both ellipsoids stays one file <= 5 MB."""
    info, _, _ = exo_replay
    assert info.frames == 301
    assert info.size_bytes <= 5_000_000


def test_body_is_drawn_at_the_fitted_stature_with_the_floor_under_the_feet(exo_replay):
    """The body nodes exist, the stature is the default patient's, the grid sits at the feet."""
    info, _, commands = exo_replay
    assert info.stature == pytest.approx(1.75, abs=0.005)
    objects = {c["path"] for c in commands if c["type"] == "set_object"}
    for part in ("torso", "head", "left_shoulder", "floor"):
        assert f"/meshcat/body/{part}" in objects
    grid = [c for c in commands if c["type"] == "set_transform" and c["path"] == "/Grid"][-1]
    root = [c for c in commands if c["type"] == "set_transform" and c["path"] == "/meshcat"][-1]
    floor = (
        _meshcat.transform_from_command(grid)[2, 3] - _meshcat.transform_from_command(root)[2, 3]
    )
    assert floor == pytest.approx(-0.818 * info.stature, abs=0.01)
    hidden = [c for c in commands if c["type"] == "set_property" and c["path"] == "/Axes"]
    assert hidden and hidden[-1]["property"] == "visible" and hidden[-1]["value"] is False


def test_target_ellipsoid_is_animated_when_the_log_carries_it(exo_replay):
    """With a logged target stiffness, a second (target) ellipsoid is scaled every frame, and
    the legend names it; its radii exceed the achieved ones for a stiffer target."""
    info, html, commands = exo_replay
    assert info.target_ellipsoid
    clips = _animation(commands)
    target = _meshcat.decode_float32(
        clips["/meshcat/overlays/target_ellipsoid/shape"]["tracks"][0]["values"]
    )
    achieved = _meshcat.decode_float32(
        clips["/meshcat/overlays/ellipsoid/shape"]["tracks"][0]["values"]
    )
    assert len(target) == 3 * info.frames
    assert np.all(np.sort(target.reshape(-1, 3)) >= np.sort(achieved.reshape(-1, 3)) - 1e-6)
    assert "target hand stiffness" in html


def test_legend_states_the_scales_it_draws_with(exo_replay):
    """The legend's colour bar ends are the replay's stiffness range; the title names the task;
    the time readout starts at the first sample's time."""
    info, html, _ = exo_replay
    k_min, k_max = info.stiffness_range
    assert f"{k_min:.3g}" in html and f"{k_max:.3g} N·m/rad" in html
    assert '<div id="exo-vsa-title">assist-reaching' in html
    assert 'id="exo-vsa-time" data-time="0.000"' in html
    assert "5 cm per decade" in html


def test_body_false_draws_no_body_and_keeps_the_grid_at_the_origin(tmp_path):
    """body=False: no body nodes, and the grid moves with the scene only (no floor offset)."""
    info = write_html_replay(tmp_path / "r.html", ARM_URDF, short_log(), body=False)
    commands = _meshcat.decode_html_commands((tmp_path / "r.html").read_text())
    assert info.stature is None
    assert not [c for c in commands if c.get("path", "").startswith("/meshcat/body")]
    grid = [c for c in commands if c["type"] == "set_transform" and c["path"] == "/Grid"][-1]
    root = [c for c in commands if c["type"] == "set_transform" and c["path"] == "/meshcat"][-1]
    np.testing.assert_allclose(
        _meshcat.transform_from_command(grid), _meshcat.transform_from_command(root)
    )


def test_torque_bars_start_outside_the_ring(replay):
    """Each bar runs in the ring's plane (collar x) from BAR_OFFSET (the ring's outer edge)
    outwards, on the torque's side."""
    from exo_vsa.viz.scene import BAR_OFFSET

    info, _, commands = replay
    clips = _animation(commands)
    tracks = clips["/meshcat/overlays/joints/elbow_flexion/torque"]["tracks"]
    centre = _meshcat.decode_float32(tracks[0]["values"]).reshape(-1, 3)
    length = _meshcat.decode_float32(tracks[1]["values"]).reshape(-1, 3)
    np.testing.assert_array_equal(centre[:, 1:], 0.0)  # in the ring's plane, along its x
    centre, length = centre[:, 0], length[:, 0]
    drawn = length > 1e-4
    assert drawn.any()
    near_end = np.abs(centre[drawn]) - 0.5 * length[drawn]
    np.testing.assert_allclose(near_end, BAR_OFFSET, atol=1e-6)


def test_every_clip_lasts_the_whole_replay(replay):
    """The replay plays in real time and in step: every clip's fps is 1 (three.js divides key
    times by it; the keys are seconds) and its last key is the last frame (a clip lasts until
    its last key; a shorter one would loop on its own period)."""
    info, _, commands = replay
    for path, clip in _animation(commands).items():
        assert clip["fps"] == _meshcat.CLIP_FPS == 1.0
        last = max(float(_meshcat.decode_float32(t["times"])[-1]) for t in clip["tracks"])
        assert last == pytest.approx(info.duration_s, abs=1e-5), path
