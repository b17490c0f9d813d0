"""A small mobile manipulator whose joints all have URDF ``<dynamics damping>``.

A 4 kg cart on a prismatic base joint ``r`` (x), a shoulder and an elbow pitching
about y with point-like links: gravity loads both arm joints and every joint is
damped, as in most ROS URDFs. The platforms must put the joints' damping into the
base force (issue 12, item 1).
"""

import numpy as np

from wbimp_drake.robot.config import RobotConfig
from wbimp_drake.scenario.schema import Scenario

# Damping coefficients (N s/m, N m s/rad), in the plant's velocity order.
DAMPING = np.array([6.0, 0.8, 0.3])
POSTURE = [0.0, 0.5, 0.9]

URDF = f"""<?xml version="1.0"?>
<robot name="damped_arm">
  <link name="cart">
    <inertial><mass value="4.0"/><inertia ixx="0.1" ixy="0" ixz="0" iyy="0.1" iyz="0" izz="0.1"/></inertial>
  </link>
  <joint name="r" type="prismatic">
    <parent link="world"/><child link="cart"/><axis xyz="1 0 0"/>
    <limit lower="-100" upper="100" effort="1000" velocity="100"/>
    <dynamics damping="{DAMPING[0]}"/>
  </joint>
  <link name="upper_arm">
    <inertial><origin xyz="0.4 0 0"/><mass value="1.5"/>
      <inertia ixx="0.001" ixy="0" ixz="0" iyy="0.001" iyz="0" izz="0.001"/></inertial>
  </link>
  <joint name="shoulder" type="revolute">
    <parent link="cart"/><child link="upper_arm"/><origin xyz="0 0 0.3"/><axis xyz="0 1 0"/>
    <limit lower="-3" upper="3" effort="100" velocity="10"/>
    <dynamics damping="{DAMPING[1]}"/>
  </joint>
  <link name="forearm">
    <inertial><origin xyz="0.3 0 0"/><mass value="0.8"/>
      <inertia ixx="0.001" ixy="0" ixz="0" iyy="0.001" iyz="0" izz="0.001"/></inertial>
  </link>
  <joint name="elbow" type="revolute">
    <parent link="upper_arm"/><child link="forearm"/><origin xyz="0.4 0 0"/><axis xyz="0 1 0"/>
    <limit lower="-3" upper="3" effort="100" velocity="10"/>
    <dynamics damping="{DAMPING[2]}"/>
  </joint>
  <frame name="tcp" link="forearm" xyz="0.3 0 0" rpy="0 0 0"/>
</robot>
"""


def write_urdf(directory):
    path = directory / "damped_arm.urdf"
    path.write_text(URDF)
    return str(path)


def robot_config(path):
    return RobotConfig(model=path, base_joints=["r"], tcp_frame="tcp", posture=list(POSTURE))


def scenario(path, kind="ideal"):
    """The 3-DOF scenario's admittance and impedance on the damped arm."""
    result = Scenario()
    result.description = "damped arm"
    result.robot = robot_config(path)
    result.impedance.stiffness = [50.0]
    result.platform.kind = kind
    return result.validate()
