"""Random mobile manipulators for property tests and the random-robot study.

A robot is drawn from a vector of numbers in [0, 1) (``robot_from_unit``): the
hypothesis strategy of tests/test_random_robots.py draws that vector (so it can
shrink a counterexample), scripts/random_robots.py draws it with numpy. The ranges
(docs/robustness.md; docs/architecture.md, section 9):

- a planar base (x, y, theta) of 10-200 kg, its first joint 0.1-0.8 m up and up
  to 0.3 m off its centre;
- 2-7 revolute joints, each about a body axis x, y or z; link lengths 0.1-1 m along
  the link's x, the next joint at the link's end with up to 0.1 m of sideways offset;
- link masses 0.1-20 kg, centres of mass 20-80 % along the link and up to 0.05 m
  off its axis, inertias of a solid box length x w x w with w 0.02-0.2 m
  (so always physically valid);
- postures: each joint in +/- 1.5 rad; no torque limits (URDF effort 1e12: the
  toolkit clips tau_q at a URDF's effort, and a clipped law is not the paper's);
- the gains: TCP translation stiffness 10-2000 N/m per axis (Table 3: 1000),
  joint damping 0.1-50 Nms/rad, constant damping or the double diagonalization
  (xi = 0.7); admittance inertia 0.5-100 (kg, kg m^2) and damping 1-200 per axis
  (Table 3: 7.5 / 24); the ideal platform (kp 400, kd 50), gravity on.
"""

from __future__ import annotations

import dataclasses
import os

import numpy as np

from wbimp_drake.robot.model import RobotPlants
from wbimp_drake.robot.tcp_check import immovable_axes
from wbimp_drake.scenario.schema import Scenario

MIN_JOINTS, MAX_JOINTS = 2, 7
AXES = {"x": "1 0 0", "y": "0 1 0", "z": "0 0 1"}
# Numbers used: 6 for the base, 10 per joint, 10 for gains; 3 per joint for the
# joint damping are among the joint's 10.
UNIT_SIZE = 6 + 10 * MAX_JOINTS + 10


def _between(u, lo, hi, log=False):
    if log:
        return float(np.exp(np.log(lo) + u * (np.log(hi) - np.log(lo))))
    return float(lo + u * (hi - lo))


@dataclasses.dataclass(frozen=True)
class RandomLink:
    """One revolute joint and the link it moves."""

    axis: str  # "x", "y" or "z" of the parent's joint frame
    origin: tuple[float, float, float]  # the joint's position in the parent link's frame (m)
    length: float  # to the next joint (m)
    mass: float  # kg
    com: tuple[float, float, float]  # in the link frame (m)
    width: float  # of the box whose inertia the link has (m)
    angle: float  # posture (rad)
    damping: float  # joint damping of the controller (Nms/rad)


@dataclasses.dataclass(frozen=True)
class RandomRobot:
    """A drawn mobile manipulator and its controller's gains."""

    base_mass: float
    base_inertia: float  # about z (kg m^2)
    links: tuple[RandomLink, ...]
    stiffness: tuple[float, float, float]  # TCP translation x, y, z (N/m)
    m_adm: tuple[float, float, float]  # x, y, theta
    d_adm: tuple[float, float, float]
    double_diagonalization: bool

    def urdf(self) -> str:
        """The robot as URDF text: base link, links link1..linkN, joints joint1..N, frame tcp."""
        b = self.base_inertia
        parts = [
            '<?xml version="1.0"?>', '<robot name="random_robot">',
            f'  <link name="base"><inertial><mass value="{self.base_mass!r}"/>'
            f'<inertia ixx="{b!r}" ixy="0" ixz="0" iyy="{b!r}" iyz="0" izz="{b!r}"/>'
            "</inertial></link>",
            '  <joint name="base_planar" type="planar"><parent link="world"/>'
            '<child link="base"/><axis xyz="0 0 1"/></joint>',
        ]
        parent = "base"
        for i, link in enumerate(self.links, start=1):
            parts.append(_link_urdf(f"link{i}", link))
            parts.append(
                f'  <joint name="joint{i}" type="revolute"><parent link="{parent}"/>'
                f'<child link="link{i}"/><origin xyz="{_xyz(link.origin)}"/>'
                f'<axis xyz="{AXES[link.axis]}"/>'
                '<limit lower="-6.3" upper="6.3" effort="1e12" velocity="1e6"/></joint>'
            )
            parent = f"link{i}"
        parts.append(f'  <frame name="tcp" link="{parent}" xyz="{self.links[-1].length!r} 0 0"/>')
        parts.append("</robot>")
        return "\n".join(parts) + "\n"

    def apply_to(self, scenario: Scenario, model_path: str | os.PathLike) -> Scenario:
        """Sets ``scenario``'s robot, gains, admittance and platform to this robot's.

        The TCP task commands the translation axes the arm moves at its posture (an
        arm of parallel x joints never moves its TCP along x: robot/tcp_check.py).
        """
        scenario.robot.model = str(model_path)
        scenario.robot.base_joints = ["base_planar"]
        scenario.robot.tcp_frame = "tcp"
        scenario.robot.posture = [0.0, 0.0, 0.0] + [link.angle for link in self.links]
        scenario.robot.gravity = [0.0, 0.0, -9.81]
        impedance = scenario.impedance
        impedance.translation_axes, impedance.rotation = "xyz", False
        impedance.stiffness = list(self.stiffness)
        impedance.joint_damping = [link.damping for link in self.links]
        impedance.damping = "double_diagonalization" if self.double_diagonalization else "constant"
        impedance.damping_ratio = 0.7
        impedance.compensation = True
        scenario.admittance.mass, scenario.admittance.damping = list(self.m_adm), list(self.d_adm)
        scenario.platform.kind = "ideal"
        immovable = _immovable_axes(scenario)
        impedance.translation_axes = "".join(a for a in "xyz" if a not in immovable)
        impedance.stiffness = [k for a, k in zip("xyz", self.stiffness) if a not in immovable]
        return scenario


def _immovable_axes(scenario):
    plants = RobotPlants(scenario.robot)
    return immovable_axes(plants.float_plant, plants.model, "xyz", False)


def _xyz(values):
    return " ".join(repr(float(v)) for v in values)


def _link_urdf(name, link):
    m, length, w = link.mass, link.length, link.width
    ixx = m * (2 * w * w) / 12.0
    iyy = izz = m * (length * length + w * w) / 12.0
    return (
        f'  <link name="{name}"><inertial><origin xyz="{_xyz(link.com)}"/>'
        f'<mass value="{m!r}"/><inertia ixx="{ixx!r}" ixy="0" ixz="0" iyy="{iyy!r}" '
        f'iyz="0" izz="{izz!r}"/></inertial></link>'
    )


def robot_from_unit(num_joints: int, unit: np.ndarray) -> RandomRobot:
    """The robot that ``num_joints`` (2-7) and ``unit`` (UNIT_SIZE numbers in [0, 1)) give."""
    u = np.asarray(unit, dtype=float)
    if not MIN_JOINTS <= num_joints <= MAX_JOINTS or u.shape != (UNIT_SIZE,):
        raise ValueError(f"num_joints must be {MIN_JOINTS}-{MAX_JOINTS} and unit {UNIT_SIZE} numbers")
    base, joints, gains = u[:6], u[6:6 + 10 * MAX_JOINTS].reshape(MAX_JOINTS, 10), u[-10:]
    links, origin = [], (_between(base[2], -0.3, 0.3), _between(base[3], -0.3, 0.3),
                         _between(base[4], 0.1, 0.8))
    for k in range(num_joints):
        j = joints[k]
        length = _between(j[1], 0.1, 1.0)
        links.append(RandomLink(
            axis="xyz"[min(int(j[0] * 3), 2)],
            origin=origin,
            length=length,
            mass=_between(j[2], 0.1, 20.0, log=True),
            com=(length * _between(j[3], 0.2, 0.8), _between(j[4], -0.05, 0.05),
                 _between(j[5], -0.05, 0.05)),
            width=_between(j[6], 0.02, 0.2),
            angle=_between(j[7], -1.5, 1.5),
            damping=_between(j[8], 0.1, 50.0, log=True),
        ))
        origin = (length, _between(j[9], -0.1, 0.1), 0.0)
    return RandomRobot(
        base_mass=_between(base[0], 10.0, 200.0, log=True),
        base_inertia=_between(base[1], 0.5, 20.0, log=True),
        links=tuple(links),
        stiffness=tuple(_between(v, 10.0, 2000.0, log=True) for v in gains[:3]),
        m_adm=tuple(_between(v, 0.5, 100.0, log=True) for v in gains[3:6]),
        d_adm=tuple(_between(v, 1.0, 200.0, log=True) for v in gains[6:9]),
        double_diagonalization=bool(gains[9] >= 0.5),
    )


def draw_robot(rng: np.random.Generator) -> RandomRobot:
    """A robot drawn with a numpy Generator."""
    return robot_from_unit(int(rng.integers(MIN_JOINTS, MAX_JOINTS + 1)), rng.random(UNIT_SIZE))
