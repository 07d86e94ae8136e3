"""The robot and its overlays as a scene, shared by the live viewer and the static replay.

A :class:`RobotScene` holds the Pinocchio model and visual model of a URDF, draws them through
Pinocchio's ``MeshcatVisualizer`` into any meshcat visualizer (live or recording), adds the overlay
nodes, and computes per-sample overlay placements. :func:`load_log` reads a SimLog (dict or
``.npz``) and checks its layout.

SimLog layout (N samples): ``t`` (N,) [s]; ``q`` (N, nq) [rad]; optional ``v`` (N, nv);
``joint_names`` (n_act,); ``stiffness`` (N, n_act) [N·m/rad]; ``pivot`` (N, n_act) [m];
``spring_torque`` (N, n_act) [N·m]; ``hand_position`` (N, 3) [m]; ``hand_reference`` (N, 3) [m];
``cartesian_stiffness`` (N, 3, 3) [N/m] (rows may hold inf/NaN); ``target`` (3,) [m];
``urdf_xml`` (0-d str); ``hand_frame`` (0-d str).

Node layout (under meshcat's ``/meshcat`` root): ``pinocchio/visuals/<geometry>`` (Pinocchio's),
``overlays/ellipsoid`` (+ ``/shape``), ``overlays/target_ellipsoid`` (+ ``/shape``, drawn when
the log carries a target stiffness, :data:`TARGET_STIFFNESS_KEYS`), ``overlays/joints/<joint>``
(+ ``/collar``, ``/torque``), ``overlays/reference``, ``overlays/target``, ``body/<part>`` (the
patient's body and the floor, :mod:`exo_vsa.viz.body`).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin

from exo_vsa.exceptions import ParameterError, URDFError
from exo_vsa.robot.urdf_guard import MAX_URDF_BYTES, check_urdf, decode_utf8
from exo_vsa.sim.log import read_npz
from exo_vsa.viz import _meshcat, body, overlays

OVERLAYS = "overlays"
ELLIPSOID = f"{OVERLAYS}/ellipsoid"
JOINTS = f"{OVERLAYS}/joints"
REFERENCE = f"{OVERLAYS}/reference"
TARGET = f"{OVERLAYS}/target"
TARGET_ELLIPSOID = f"{OVERLAYS}/target_ellipsoid"
BODY = "body"
#: Log keys read as the task's target Cartesian stiffness (N, 3, 3) [N/m], first found wins.
TARGET_STIFFNESS_KEYS = ("cartesian_stiffness_target", "target_cartesian_stiffness")
#: Collar (joint stiffness colour) ring: radius and tube radius [m]. The ring goes round the
#: joint's actuator (cylinders of 0.05 m radius in the exoskeleton's URDF), so it shows from
#: every side instead of hiding inside it.
COLLAR_RADIUS, COLLAR_TUBE = 0.068, 0.013
#: Overlay colours (RGB in [0, 1]), shared with the replay's legend.
ELLIPSOID_RGB, TARGET_ELLIPSOID_RGB = (0.98, 0.98, 0.98), (0.55, 0.1, 0.75)
TORQUE_RGB, REFERENCE_RGB, TARGET_RGB = (0.1, 0.8, 0.2), (1.0, 1.0, 0.2), (0.9, 0.1, 0.9)
#: Torque bar cross-section [m].
BAR_WIDTH = 0.016
#: Torque bars start at the ring's outer edge [m] and run outwards in the ring's plane, along
#: the collar frame's x: a bar along the joint axis hid inside the actuator cylinder, end-on to
#: the default camera for the exoskeleton's horizontal axes (their collar x is vertical).
BAR_OFFSET = COLLAR_RADIUS + COLLAR_TUBE


def torque_bar_centre(length: float | np.ndarray) -> float | np.ndarray:
    """Return the bar's centre along the collar frame's x [m] for a signed bar ``length`` [m]:
    it runs from ``BAR_OFFSET`` to ``BAR_OFFSET + |length|`` on the torque's side (positive
    torque about the joint axis: +x)."""
    return np.sign(length) * BAR_OFFSET + 0.5 * np.asarray(length)


#: Allowance for link thickness around the origins used for framing [m].
LINK_MARGIN = 0.06
#: meshcat's default camera vertical field of view [deg].
CAMERA_FOV_DEG = 75.0

_REQUIRED = ("t", "q")
#: Joints that make a URDF the exoskeleton of a human arm (the body is drawn around it).
_ARM_JOINTS = ("shoulder_flexion", "elbow_flexion")
_PER_JOINT = ("stiffness", "pivot", "spring_torque")


def _bounding_radius(geometry_object: Any) -> float:
    """Radius [m] of a sphere about a visual's origin that holds its whole shape."""
    shape = geometry_object.geometry
    try:
        shape.computeLocalAABB()
        return float(shape.aabb_radius + np.linalg.norm(shape.aabb_center))
    except (AttributeError, RuntimeError):
        return LINK_MARGIN


def load_log(log: Mapping[str, Any] | str | Path) -> dict[str, np.ndarray]:
    """Return a SimLog as a dict of arrays, checking the shapes of the keys it uses.

    Args:
        log: A mapping of named arrays or the path of an ``.npz`` file in the SimLog layout.

    Raises:
        LogError: The ``.npz`` file is damaged, oversized or holds a refused array
            (:func:`exo_vsa.sim.log.read_npz`).
        ParameterError: A required key is missing or an array has the wrong shape.
    """
    if isinstance(log, (str, Path)):
        path = Path(log)
        if not path.is_file():
            raise ParameterError("log", str(path), "an existing .npz file")
        arrays = read_npz(path)  # bounded: no pickle, no zip bomb, no lying .npy header
    else:
        arrays = {key: np.asarray(value) for key, value in log.items()}
    for key in _REQUIRED:
        if key not in arrays:
            raise ParameterError("log", sorted(arrays), f"a SimLog with key {key!r}")
    t, q = arrays["t"].astype(float), arrays["q"].astype(float)
    n = len(t)
    if t.ndim != 1 or n < 1 or not np.all(np.isfinite(t)) or np.any(np.diff(t) < 0):
        raise ParameterError("t", t.shape, "(N,) finite, non-decreasing times [s], N >= 1")
    if q.ndim != 2 or len(q) != n:
        raise ParameterError("q", q.shape, f"({n}, nq) [rad]")
    arrays["t"], arrays["q"] = t, q
    n_act = len(arrays["joint_names"]) if "joint_names" in arrays else None
    for key in _PER_JOINT:
        if key in arrays:
            shape = arrays[key].shape
            if len(shape) != 2 or shape[0] != n or (n_act is not None and shape[1] != n_act):
                raise ParameterError(key, shape, f"({n}, n_act={n_act})")
    for key in ("hand_position", "hand_reference"):
        if key in arrays and arrays[key].shape != (n, 3):
            raise ParameterError(key, arrays[key].shape, f"({n}, 3) [m]")
    if "cartesian_stiffness" in arrays and arrays["cartesian_stiffness"].shape != (n, 3, 3):
        raise ParameterError(
            "cartesian_stiffness", arrays["cartesian_stiffness"].shape, f"({n}, 3, 3)"
        )
    for key in TARGET_STIFFNESS_KEYS:
        if key in arrays and arrays[key].shape != (n, 3, 3):
            raise ParameterError(key, arrays[key].shape, f"({n}, 3, 3) [N/m]")
    if "target" in arrays and arrays["target"].shape != (3,):
        raise ParameterError("target", arrays["target"].shape, "(3,) [m]")
    return arrays


def urdf_source(urdf: str | Path) -> tuple[str, Path | None]:
    """Return (URDF XML, its path or None) from XML text or a file path (size-bounded, UTF-8).

    Raises:
        URDFError: The path does not exist, is above the guard's size bound or is not UTF-8.
    """
    text = str(urdf)
    if text.lstrip().startswith("<"):
        return text, None
    path = Path(text)
    if not path.is_file():
        raise URDFError("file", f"{path} does not exist and is not URDF XML")
    if path.stat().st_size > MAX_URDF_BYTES:
        raise URDFError(path.name, f"file is above the {MAX_URDF_BYTES} byte bound")
    return decode_utf8(path.read_bytes(), path.name), path


def urdf_text(urdf: str | Path) -> str:
    """Return URDF XML from XML text or a file path (see :func:`urdf_source`)."""
    return urdf_source(urdf)[0]


def _as_str(value: Any) -> str:
    return str(np.asarray(value).item()) if np.ndim(value) == 0 else str(value)


def _meshcat_visualizer_class() -> Any:
    """``pinocchio.visualize.MeshcatVisualizer``, imported without trimesh when it is not needed.

    ``pinocchio.visualize`` imports every visualizer; its viser one tries ``import trimesh``
    before ``import viser``, so without viser installed (not an exo_vsa dependency) the import
    fails anyway, after trimesh has cost about a second (trimesh, scipy.spatial). Where viser is
    missing and trimesh not yet loaded, trimesh is blocked for that one import (the viser
    visualizer is then unavailable, as it would be); the block is lifted straight after.
    """
    import importlib.util
    import sys

    if "pinocchio.visualize" in sys.modules or "trimesh" in sys.modules:
        from pinocchio.visualize import MeshcatVisualizer

        return MeshcatVisualizer
    blocked = importlib.util.find_spec("viser") is None
    if blocked:
        sys.modules["trimesh"] = None  # type: ignore[assignment]  # import raises ImportError
    try:
        from pinocchio.visualize import MeshcatVisualizer
    finally:
        if blocked and sys.modules.get("trimesh", 0) is None:
            del sys.modules["trimesh"]
    return MeshcatVisualizer


@dataclass(frozen=True)
class JointOverlay:
    """Where an actuated joint's collar and torque bar are drawn.

    Attributes:
        name: Joint name in the URDF.
        joint_id: Pinocchio joint index.
        align: (3, 3) rotation from the joint frame to a frame whose z is the joint axis.
    """

    name: str
    joint_id: int
    align: np.ndarray


def _rotation_z_to(axis: np.ndarray) -> np.ndarray:
    """Return a rotation taking the z axis onto the unit vector ``axis``."""
    z = axis / np.linalg.norm(axis)
    helper = np.array([1.0, 0, 0]) if abs(z[0]) < 0.9 else np.array([0, 1.0, 0])
    x = np.cross(helper, z)
    x /= np.linalg.norm(x)
    return np.column_stack([x, np.cross(z, x), z])


class RobotScene:
    """A URDF's Pinocchio model and visual geometry, and the overlay nodes drawn with it.

    Attributes:
        model: Pinocchio kinematic model.
        visual_model: Pinocchio visual geometry model.
        joints: Overlay placement of each actuated joint, in ``joint_names`` order.
        hand_frame_id: Pinocchio frame index of the hand, or None.
    """

    def __init__(
        self,
        urdf: str | Path,
        package_dirs: Sequence[str | Path] = (),
        joint_names: Sequence[str] | None = None,
        hand_frame: str | None = None,
    ) -> None:
        """Build the models.

        Args:
            urdf: URDF XML text or path.
            package_dirs: Folders searched for ``package://`` mesh paths.
            joint_names: Actuated joints that get a collar and a torque bar (default: every
                one-degree-of-freedom joint).
            hand_frame: Frame whose origin is the hand (default: the last frame of the model).

        Raises:
            URDFError: The URDF is refused by the guard (:func:`~exo_vsa.robot.urdf_guard.
                check_urdf`: a log's ``urdf_xml`` naming a mesh outside the URDF's folder and
                ``package_dirs`` included), does not parse, or lacks a joint or frame name.
        """
        # Every URDF goes through the guard, a log's urdf_xml too: Pinocchio would read (and a
        # replay embed) any mesh file it names.
        xml, path = urdf_source(urdf)
        xml = check_urdf(xml, path, package_dirs).xml
        try:
            self.model = pin.buildModelFromXML(xml)
            self.visual_model = pin.buildGeomFromUrdfString(
                self.model,
                xml,
                pin.GeometryType.VISUAL,
                package_dirs=[str(d) for d in package_dirs],
            )
        except (RuntimeError, ValueError) as error:
            raise URDFError("robot", f"Pinocchio could not load it: {error}") from error
        self.data = self.model.createData()
        names = list(self.model.names)
        if joint_names is None:
            joint_names = [n for i, n in enumerate(names) if i > 0 and self.model.nvs[i] == 1]
        q0 = pin.neutral(self.model)
        pin.computeJointJacobians(self.model, self.data, q0)
        joints = []
        for name in joint_names:
            name = _as_str(name)
            if name not in names:
                raise URDFError(f"joint {name!r}", f"not in the URDF; joints: {names[1:]}")
            joint_id = names.index(name)
            jacobian = pin.getJointJacobian(self.model, self.data, joint_id, pin.LOCAL)
            axis = jacobian[3:, self.model.idx_vs[joint_id]]
            if np.linalg.norm(axis) < 1e-9:  # prismatic joint: draw along its translation
                axis = jacobian[:3, self.model.idx_vs[joint_id]]
            joints.append(JointOverlay(name, joint_id, _rotation_z_to(axis)))
        self.joints = joints
        frames = [f.name for f in self.model.frames]
        if hand_frame is not None and hand_frame not in frames:
            raise URDFError(f"frame {hand_frame!r}", f"not in the URDF; frames: {frames}")
        self.hand_frame_id = (
            self.model.getFrameId(hand_frame) if hand_frame is not None else len(frames) - 1
        )
        self.viz: Any = None

    # --- drawing ---------------------------------------------------------------------------

    def attach(self, vis: Any, show_overlays: bool = True, colour_bins: int = 0) -> Any:
        """Load the robot into meshcat visualizer ``vis`` through Pinocchio; return the visualizer.

        Args:
            vis: A ``meshcat.Visualizer`` (live or :func:`_meshcat.recording_visualizer`).
            show_overlays: Also create the overlay nodes (collars, bars, ellipsoid).
            colour_bins: 0 for one collar per joint whose colour is set live; n > 0 for n collars
                of fixed colours (bin centres of the log scale) of which an animation shows one,
                since a meshcat animation can move and scale nodes but not recolour them.
        """
        MeshcatVisualizer = _meshcat_visualizer_class()  # noqa: N806
        viz = MeshcatVisualizer(self.model, None, self.visual_model, data=self.data)
        viz.initViewer(viewer=vis)
        viz.loadViewerModel(rootNodeName="pinocchio")
        self.viz = viz
        if show_overlays:
            self._draw_overlay_nodes(vis, colour_bins)
        return viz

    def _draw_overlay_nodes(self, vis: Any, colour_bins: int) -> None:
        _meshcat.set_sphere(vis, f"{ELLIPSOID}/shape", 1.0, ELLIPSOID_RGB, opacity=0.45)
        _meshcat.set_property(vis, f"{ELLIPSOID}/shape", "scale", [1e-6] * 3)
        for joint in self.joints:
            base = f"{JOINTS}/{joint.name}"
            if colour_bins == 0:
                _meshcat.set_torus(vis, f"{base}/collar", COLLAR_RADIUS, COLLAR_TUBE, (0.86,) * 3)
            for k in range(colour_bins):
                rgb = overlays.colour_at((k + 0.5) / colour_bins)
                path = f"{base}/collar/bin{k}"
                _meshcat.set_torus(vis, path, COLLAR_RADIUS, COLLAR_TUBE, rgb)
                _meshcat.set_property(vis, path, "scale", [1e-6] * 3)
            _meshcat.set_box(vis, f"{base}/torque", (1.0, BAR_WIDTH, BAR_WIDTH), TORQUE_RGB)
            _meshcat.set_property(vis, f"{base}/torque", "scale", [1e-6, 1.0, 1.0])

    def draw_target_ellipsoid(self, vis: Any) -> None:
        """Create the target stiffness ellipsoid node (a wireframe, hidden until scaled)."""
        _meshcat.set_wire_sphere(vis, f"{TARGET_ELLIPSOID}/shape", 1.0, TARGET_ELLIPSOID_RGB)
        _meshcat.set_property(vis, f"{TARGET_ELLIPSOID}/shape", "scale", [1e-6] * 3)

    @property
    def is_arm_exoskeleton(self) -> bool:
        """Whether the model is an exoskeleton of a right arm (its joints name the shoulder and
        the elbow), so a body belongs around it."""
        return all(name in self.model.names for name in _ARM_JOINTS)

    def stature(self) -> float:
        """The patient's height [m] the model was fitted to, from its shoulder-to-elbow
        distance at the neutral configuration (:func:`exo_vsa.viz.body.stature_from_upper_arm`).

        Raises:
            URDFError: The model has no shoulder and elbow joints.
        """
        if not self.is_arm_exoskeleton:
            raise URDFError("robot", f"no {_ARM_JOINTS} joints: not an arm exoskeleton")
        data = self.model.createData()
        pin.forwardKinematics(self.model, data, pin.neutral(self.model))
        shoulder, elbow = (self.model.getJointId(name) for name in _ARM_JOINTS)
        length = np.linalg.norm(data.oMi[elbow].translation - data.oMi[shoulder].translation)
        return body.stature_from_upper_arm(float(length))

    def draw_body(self, vis: Any, stature: float) -> None:
        """Draw the patient's body and the floor (:func:`exo_vsa.viz.body.body_shapes`)."""
        for shape in body.body_shapes(stature):
            path = f"{BODY}/{shape.name}"
            if shape.kind == "box":
                _meshcat.set_box(vis, path, shape.size, shape.rgb, shape.opacity)
            elif shape.kind == "sphere":
                _meshcat.set_sphere(vis, path, shape.size[0], shape.rgb, shape.opacity)
            else:
                radius, length = shape.size
                _meshcat.set_cylinder(vis, path, radius, length, shape.rgb, shape.opacity)
            matrix = np.eye(4)
            matrix[:3, 3] = shape.centre
            _meshcat.set_transform(vis, path, matrix)

    def draw_static(self, vis: Any, log: Mapping[str, np.ndarray]) -> None:
        """Draw the reference hand path and the target of ``log`` if it has them."""
        if "hand_reference" in log:
            points = overlays.hand_path(log["hand_reference"])
            if len(points) >= 2:
                _meshcat.set_polyline(vis, REFERENCE, points, REFERENCE_RGB, width=3)
        if "target" in log and np.all(np.isfinite(log["target"])):
            _meshcat.set_sphere(vis, TARGET, 0.025, TARGET_RGB)
            matrix = np.eye(4)
            matrix[:3, 3] = log["target"]
            _meshcat.set_transform(vis, TARGET, matrix)

    # --- per-sample geometry ---------------------------------------------------------------

    def joint_transforms(self) -> list[np.ndarray]:
        """Return each actuated joint's collar frame (4x4, world) after forward kinematics."""
        out = []
        for joint in self.joints:
            placement = self.data.oMi[joint.joint_id]
            matrix = np.eye(4)
            matrix[:3, :3] = placement.rotation @ joint.align
            matrix[:3, 3] = placement.translation
            out.append(matrix)
        return out

    def hand_position(self) -> np.ndarray:
        """Return the hand frame's origin [m] (world) after forward kinematics."""
        pin.updateFramePlacement(self.model, self.data, self.hand_frame_id)
        return np.array(self.data.oMf[self.hand_frame_id].translation)

    def framing(self, q_samples: np.ndarray, extra_points: np.ndarray | None = None):
        """Return (centre, camera offset) [m] so the swept robot fills most of the view.

        The camera looks along the direction in which the swept visual origins spread least (so
        the robot shows its widest side), lifted by 25 degrees, from the smallest distance that
        keeps every visual (its origin grown by its bounding-sphere radius, from coal's local
        AABB) and every joint origin (grown by a link-thickness margin) inside meshcat's
        75-degree vertical field of view of a 4:3 or wider window, plus 5 %.
        """
        points: list[np.ndarray] = []
        margins: list[float] = []
        geom_data = self.visual_model.createData()
        bounds = [_bounding_radius(g) for g in self.visual_model.geometryObjects]
        for q in q_samples:
            pin.forwardKinematics(self.model, self.data, q)
            pin.updateGeometryPlacements(self.model, self.data, self.visual_model, geom_data)
            points.extend(np.array(m.translation) for m in geom_data.oMg)
            margins.extend(bounds)
            points.extend(np.array(m.translation) for m in self.data.oMi)
            margins.extend([LINK_MARGIN] * len(self.data.oMi))
        cloud = np.array(points)
        margin = np.array(margins)
        if extra_points is not None and len(extra_points):
            finite = extra_points[np.all(np.isfinite(extra_points), axis=1)]
            cloud = np.vstack([cloud, finite])
            margin = np.concatenate([margin, np.full(len(finite), LINK_MARGIN)])
        low, high = cloud.min(axis=0), cloud.max(axis=0)
        centre = 0.5 * (low + high)
        _, _, vt = np.linalg.svd(cloud - cloud.mean(axis=0), full_matrices=False)
        view = vt[-1] if len(vt) == 3 else np.array([1.0, 0.0, 0.0])
        view = view - view[2] * np.array([0, 0, 1.0])  # horizontal, then lift
        if np.linalg.norm(view) < 1e-6:
            view = np.array([1.0, 0.0, 0.0])
        view /= np.linalg.norm(view)
        if view @ np.array([1.0, -0.5, 0.0]) < 0:
            view = -view
        lift = math.radians(25.0)
        direction = math.cos(lift) * view + math.sin(lift) * np.array([0, 0, 1.0])
        # Fit every point (grown by LINK_MARGIN) in the view: a point at `up` above and `right`
        # of the axis and `depth` towards the camera needs a distance >= depth + up / tan(fov/2)
        # (vertically; horizontally with a 4:3 or wider view's half-angle).
        right = np.cross(direction, [0, 0, 1.0])
        right = (
            right / np.linalg.norm(right) if np.linalg.norm(right) > 1e-9 else np.array([0, 1.0, 0])
        )
        up = np.cross(right, direction)
        tan_v = math.tan(math.radians(CAMERA_FOV_DEG) / 2)
        tan_h = tan_v * 4 / 3
        rel = cloud - centre
        depth = rel @ direction + margin
        needed = np.maximum(
            depth + (np.abs(rel @ up) + margin) / tan_v,
            depth + (np.abs(rel @ right) + margin) / tan_h,
        )
        distance = max(float(needed.max()) * 1.05, 0.3)  # [m] not inside a tiny model
        return centre, distance * direction
