"""Haptic tunnel: stiff across a hand path, compliant along it (anisotropic K_d)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np
import pinocchio as pin

from exo_vsa.allocation import ImpedanceTarget
from exo_vsa.exceptions import ParameterError
from exo_vsa.patients import PatientModel
from exo_vsa.tasks.ik import hand_path_ik
from exo_vsa.tasks.reference_task import ReferenceTask, TargetCache
from exo_vsa.tasks.trajectory import waypoint_reference
from exo_vsa.validation import scalar


def tunnel_stiffness(tangent: np.ndarray, across: float, along: float) -> np.ndarray:
    """``K = k_across (I - t t^T) + k_along t t^T`` [N/m], 3x3, for a path tangent ``t``.

    Raises:
        ParameterError: zero tangent, or negative stiffness.
    """
    tangent = np.asarray(tangent, dtype=float)
    norm = float(np.linalg.norm(tangent))
    if tangent.shape != (3,) or not (np.isfinite(norm) and norm > 1e-12):
        raise ParameterError("tangent", tangent, "a non-zero finite (3,) vector")
    if not (across >= 0.0 and along >= 0.0):
        raise ParameterError("across/along", (across, along), "stiffnesses >= 0 [N/m]")
    unit = tangent / norm
    projector = np.outer(unit, unit)
    return across * (np.eye(3) - projector) + along * projector


@dataclass(frozen=True)
class TunnelParams:
    """The tunnel.

    Attributes:
        half_length: Half the straight path's length [m]. Default 0.10 m.
        resolution: Path sample spacing [m]. Default 1 mm (the nearest-point error).
        stiffness_across: Across-path stiffness [N/m]. Default 1000 (haptic tunnels/virtual
            fixtures use 500-2000 N/m; Abbott, Marayong & Okamura, Robotics Research 2007).
        stiffness_along: Along-path stiffness [N/m]. Default 20: nearly free, kept > 0 so the
            allocator keeps that direction compliant instead of treating it as "don't care".
        move_time: The patient's stroke from one end to the other [s]. Default 2.0 s.
        hold_time: Rest at each end [s]. Default 0.5 s.
        physical_limit: Hybrid field [N/m] (``ImpedanceTarget.physical_limit``): the springs
            carry the field's eigenvalues up to it, the motors the rest. Default 300 N/m: a
            moderate physical stiffness (joint springs are then 25-170 N·m/rad), so an impact
            or a fault meets springs of that order, not of the 1000 N/m across the path;
            None: springs alone (they then force 105-287 N/m along the path).
    """

    half_length: float = 0.10
    resolution: float = 0.001
    stiffness_across: float = 1000.0
    stiffness_along: float = 20.0
    move_time: float = 2.0
    hold_time: float = 0.5
    physical_limit: float | None = 300.0

    def __post_init__(self) -> None:
        scalar("half_length", self.half_length, 1e-3, 0.3)
        scalar("resolution", self.resolution, 1e-4, self.half_length)
        scalar("stiffness_across", self.stiffness_across, 0.0)
        scalar("stiffness_along", self.stiffness_along, 0.0)
        scalar("move_time", self.move_time, 1e-3)
        scalar("hold_time", self.hold_time, 0.0)


class HapticTunnelTask(ReferenceTask):
    """A straight hand path through the start hand position, horizontal and tangential to the
    sphere about the shoulder (perpendicular to the shoulder-to-hand line, so the compliant
    direction is one the four joints can make compliant; the stiff radial direction is
    across-path, where stiff is wanted).

    Target: :func:`tunnel_stiffness` with the path tangent (constant on a straight path) and
    the feed-forward as ``joint_torque``. Command, each tick: Pinocchio forward kinematics of
    the measured ``q``, the nearest path sample (the hand's projection on the path, within
    ``resolution``), ``q_eq`` the IK configuration of that sample (precomputed), ``tau_ff`` the
    exo's gravity at it (precomputed; the patient carries their own arm). The spring thus
    pulls only across the path. The patient (voluntary, impairment 0.3 by default) strokes
    along it; their weakened arm-weight support sags the hand, which the tunnel corrects.

    Args:
        impairment: Default patient's impairment [0, 1]. Default 0.3.
        params: The tunnel.
    """

    name: ClassVar[str] = "haptic-tunnel"
    summary: ClassVar[str] = "stiff across a straight hand path, compliant along it"
    default_duration: ClassVar[float] = 10.0
    needs_exoskeleton: ClassVar[str | None] = (
        "the tunnel runs tangential to the sphere about the shoulder at the origin, and its "
        "patient strokes along it with a human arm"
    )

    def __init__(self, impairment: float = 0.3, params: TunnelParams | None = None) -> None:
        self.impairment = scalar("impairment", impairment, 0.0, 1.0)
        self.params = params or TunnelParams()

    def setup(self, exo: Any, duration: float, dt: float) -> np.ndarray:
        self.prepare(exo, duration, dt)
        p = self.params
        q_start = exo.neutral()
        centre = exo.hand_position(q_start)
        radial = centre / np.linalg.norm(centre)
        tangent = np.cross(np.array([0.0, 0.0, 1.0]), radial)
        self.tangent = tangent / np.linalg.norm(tangent)
        samples = int(round(2.0 * p.half_length / p.resolution)) + 1
        offsets = np.linspace(-p.half_length, p.half_length, samples)
        self.path = centre + offsets[:, None] * self.tangent
        self.q_path = hand_path_ik(exo, self.path, q_start)
        self.feedforward_path = self.gravity_models.along(self.q_path, 0.0)
        hand = waypoint_reference(
            [centre, self.path[0], self.path[-1], centre],
            [p.move_time / 2, p.move_time, p.move_time / 2],
            p.hold_time,
            duration,
            dt,
        )
        self.hand_path_reference(hand, q_start)
        self.stiffness = tunnel_stiffness(self.tangent, p.stiffness_across, p.stiffness_along)
        self._data = exo.model.createData()
        self._cache = TargetCache()
        self._distance = np.empty(samples)
        self._nearest = samples // 2
        return self.joint_ref.position[0].copy()

    def patient(self) -> PatientModel:
        return self.default_patient(self.impairment)

    def nearest(self, q: np.ndarray) -> int:
        """Index of the path sample nearest to the hand at ``q`` (Pinocchio FK)."""
        pin.forwardKinematics(self.exo.model, self._data, q)
        hand = pin.updateFramePlacement(self.exo.model, self._data, self.exo.hand_frame_id)
        # on a straight sampled path the projection is the offset along the tangent
        offset = float(np.dot(hand.translation - self.path[0], self.tangent))
        index = int(round(offset / self.params.resolution))
        last = self.path.shape[0] - 1
        return 0 if index < 0 else (last if index > last else index)

    def command(self, t: float, q: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        j = self._nearest = self.nearest(q)
        return self.q_path[j], self.feedforward_path[j]

    def target(self, t: float, q: np.ndarray, v: np.ndarray) -> ImpedanceTarget:
        torque = self.feedforward_path[self._nearest]
        return self._cache.get(
            torque,
            0.0,
            None,
            lambda: ImpedanceTarget(
                cartesian_stiffness=self.stiffness,
                joint_torque=torque,
                physical_limit=self.params.physical_limit,
            ),
        )

    def metrics(self, log: Any) -> dict[str, Any]:
        hand = getattr(log, "hand", None)
        if hand is None or len(hand) == 0:
            return {}
        relative = np.asarray(hand) - self.path[0]
        along = relative @ self.tangent
        across = relative - along[:, None] * self.tangent
        distance = np.linalg.norm(across, axis=1)
        return {
            "tunnel_deviation_rms_m": float(np.sqrt(np.mean(distance**2))),
            "tunnel_deviation_max_m": float(distance.max()),
            "tunnel_travel_m": float(along.max() - along.min()),
        }
