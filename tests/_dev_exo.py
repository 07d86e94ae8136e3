"""Temporary stand-in ExoModel for allocator development (not committed)."""
from dataclasses import dataclass
import numpy as np, pinocchio as pin
from exo_vsa.actuator import DSOVSAParams

URDF = """<robot name="arm">
<link name="base"/>
<link name="l1"><inertial><mass value="1.5"/><origin xyz="0 0 0"/><inertia ixx="0.01" iyy="0.01" izz="0.01" ixy="0" ixz="0" iyz="0"/></inertial></link>
<link name="l2"><inertial><mass value="1.0"/><origin xyz="0 0 0"/><inertia ixx="0.01" iyy="0.01" izz="0.01" ixy="0" ixz="0" iyz="0"/></inertial></link>
<link name="upper"><inertial><mass value="2.5"/><origin xyz="0 0 -0.15"/><inertia ixx="0.02" iyy="0.02" izz="0.004" ixy="0" ixz="0" iyz="0"/></inertial></link>
<link name="fore"><inertial><mass value="1.8"/><origin xyz="0 0 -0.13"/><inertia ixx="0.012" iyy="0.012" izz="0.002" ixy="0" ixz="0" iyz="0"/></inertial></link>
<link name="hand"/>
<joint name="shoulder_abduction" type="revolute"><parent link="base"/><child link="l1"/><origin xyz="0 0 1.4"/><axis xyz="1 0 0"/><limit lower="-0.5" upper="2.5" effort="55.7" velocity="4.5"/></joint>
<joint name="shoulder_flexion" type="revolute"><parent link="l1"/><child link="l2"/><axis xyz="0 1 0"/><limit lower="-0.8" upper="3.0" effort="55.7" velocity="4.5"/></joint>
<joint name="shoulder_rotation" type="revolute"><parent link="l2"/><child link="upper"/><axis xyz="0 0 1"/><limit lower="-1.2" upper="1.2" effort="55.7" velocity="4.5"/></joint>
<joint name="elbow_flexion" type="revolute"><parent link="upper"/><child link="fore"/><origin xyz="0 0 -0.3"/><axis xyz="0 1 0"/><limit lower="0" upper="2.5" effort="55.7" velocity="4.5"/></joint>
<joint name="hand_joint" type="fixed"><parent link="fore"/><child link="hand"/><origin xyz="0 0 -0.28"/></joint>
</robot>"""

@dataclass
class DevExo:
    model: object
    data: object
    joint_names: tuple
    actuator_params: tuple
    hand_frame: str
    v_indices: tuple
    q_indices: tuple

def dev_exo():
    model = pin.buildModelFromXML(URDF)
    names = ("shoulder_abduction", "shoulder_flexion", "shoulder_rotation", "elbow_flexion")
    ids = [model.getJointId(n) for n in names]
    return DevExo(model, model.createData(), names, tuple(DSOVSAParams() for _ in names), "hand",
                  tuple(model.joints[i].idx_v for i in ids), tuple(model.joints[i].idx_q for i in ids))
