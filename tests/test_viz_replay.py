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
