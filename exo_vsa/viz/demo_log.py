"""A synthetic SimLog (sinusoidal joint motion) for demos, benchmarks and tests of the viewer.

It is kinematics only, not a simulation: joint angles follow sinusoids, joint stiffness sweeps a
log range, the spring torque is stiffness times a small sinusoidal deflection, and the hand's
Cartesian stiffness is Pinocchio's position Jacobian mapping of the joint compliance,
``K_x = (J K_q^{-1} J^T)^{-1}`` [N/m]. Once the simulator writes real logs, use those.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pinocchio as pin

from exo_vsa.viz.scene import urdf_text


def synthetic_log(
    urdf: str | Path,
    hand_frame: str,
    duration_s: float = 2.0,
    rate_hz: float = 1000.0,
    singular_every: int = 0,
) -> dict[str, np.ndarray]:
    """Return a SimLog dict of sinusoidal motion of every 1-dof joint of ``urdf``.

    Args:
        urdf: URDF XML or path.
        hand_frame: Name of the hand frame (its origin is the logged hand position).
        duration_s: Duration [s].
        rate_hz: Sample rate [Hz].
        singular_every: If > 0, every this many samples the Cartesian stiffness row is set to
            inf/NaN (as a singular allocator output would be), to exercise that path.
    """
    xml = urdf_text(urdf)
    model = pin.buildModelFromXML(xml)
    data = model.createData()
    names = [n for i, n in enumerate(model.names) if i > 0 and model.nvs[i] == 1]
    n_act = len(names)
    frame_id = model.getFrameId(hand_frame)
    t = np.arange(int(round(duration_s * rate_hz)) + 1) / rate_hz
    phase = np.arange(n_act)
    amplitude = np.array([0.6, 0.8, 0.5, 0.9, 0.5, 0.5][:n_act])
    offset = np.array([0.3, -0.4, 0.0, -0.9, 0.0, 0.0][:n_act])
    q = offset + amplitude * np.sin(2 * np.pi * 0.4 * t[:, None] + phase)  # [rad]
    v = amplitude * 2 * np.pi * 0.4 * np.cos(2 * np.pi * 0.4 * t[:, None] + phase)  # [rad/s]
    stiffness = 10 ** (
        0.5 + 1.25 * (1 + np.sin(2 * np.pi * 0.25 * t[:, None] + phase))
    )  # [N·m/rad]
    deflection = 0.02 * np.sin(2 * np.pi * 1.1 * t[:, None] + phase)  # [rad]
    hand = np.empty((len(t), 3))
    cartesian = np.empty((len(t), 3, 3))
    for i in range(len(t)):
        pin.computeJointJacobians(model, data, q[i])
        pin.updateFramePlacements(model, data)
        hand[i] = data.oMf[frame_id].translation
        jacobian = pin.getFrameJacobian(model, data, frame_id, pin.LOCAL_WORLD_ALIGNED)[:3]
        compliance = jacobian @ np.diag(1.0 / stiffness[i]) @ jacobian.T
        cartesian[i] = np.linalg.inv(compliance)
    if singular_every > 0:
        cartesian[::singular_every] = np.inf
        cartesian[1::singular_every] = np.nan
    reference = hand + np.array([0.0, 0.0, 0.02])
    return {
        "t": t,
        "q": q,
        "v": v,
        "joint_names": np.array(names),
        "stiffness": stiffness,
        "pivot": np.full_like(stiffness, 0.03),
        "spring_torque": stiffness * deflection,
        "hand_position": hand,
        "hand_reference": reference,
        "cartesian_stiffness": cartesian,
        "target": hand[-1] + np.array([0.05, 0.0, 0.0]),
        "urdf_xml": np.array(xml),
        "hand_frame": np.array(hand_frame),
    }
