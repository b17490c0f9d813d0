"""The scenario's ``robot:`` section and what ``describe_robot`` makes of it.

RobotConfig (with its base and couplings) is what a user writes; RobotModel is the
loaded robot's sizes and indices. Every robot module reads them, so they sit below
the modules that parse, edit and check the plant (robot/model.py loads it).
"""

import dataclasses

import numpy as np

# robot.posture's default: the 3-DOF robot's (RobotConfig's defaults are that robot).
DEFAULT_POSTURE = (0.0, 0.5, 0.5)
# robot.base.kind: "" (the model has its base joints) or the joint the toolkit adds.
BASE_KINDS = ("", "planar")


@dataclasses.dataclass
class RobotBaseConfig:
    """A base joint the toolkit adds, for models without one (most ROS URDFs).

    Attributes:
        kind: "" (the model has its base joints) or "planar" (x, y and yaw of
            ``link`` in the world's x-y plane, the root link's only joint).
        link: the model's root link, e.g. ``base_footprint``.
        joint: the added joint's name; ``robot.base_joints`` is then [joint].
    """

    kind: str = ""
    link: str = ""
    joint: str = "base_planar"


@dataclasses.dataclass
class JointCouplingConfig:
    """A passive joint driven by others through a mechanism:
    q_joint = sum(ratios * q_leaders) + offset.

    The plant realizes it with a stiff spring-damper on the coupling error (so the
    closed loop stays continuous and linearizable); the controllers treat it as exact
    and work in the independent coordinates only.

    Attributes:
        joint: the passive joint.
        leaders: the joints it follows.
        ratios: one per leader.
        stiffness: of the mechanism, on the coupling error (Nm/rad).
        damping: of the mechanism (Nms/rad).
        offset: q_joint where every leader is at 0 (rad or m).
    """

    joint: str = ""
    leaders: list[str] = dataclasses.field(default_factory=list)
    ratios: list[float] = dataclasses.field(default_factory=list)
    stiffness: float = 2.0e4
    damping: float = 300.0
    offset: float = 0.0


@dataclasses.dataclass
class RobotConfig:
    """Which robot, and how the controller sees it (``robot:``; defaults: Fig. 3's robot).

    Attributes
    ----------
    model : str
        ``package://wbimp_models/...`` URL of a built-in model, or a path to a
        URDF/SDF file.
    base_joints : list of str
        The joints that form the base r, in order; their coordinates must be the
        plant's first generalized coordinates.
    tcp_frame : str
        The frame whose pose the Cartesian impedance controls.
    posture : list of float
        Nominal generalized positions, one per plant position. A coupled passive
        joint's entry is replaced by where its mechanism holds it.
    gravity : list of float
        Gravity vector in the world frame (m/s^2).
    couplings : list of JointCouplingConfig
        Passive joints coupled to others (Justin's torso4_joint).
    torque_limits : dict of str to float
        Per upper-body joint name, the largest |torque| (Nm or N).
    joint_groups : dict of str to list of str
        Named groups of controlled joints ("torso", "arm") that run summaries
        report on; empty for one group of all upper-body joints.
    base : RobotBaseConfig
        A planar joint the toolkit adds from the world to the model's root link,
        for models without base joints (then base_joints is its joint).
    packages : dict of str to str
        ``package://`` names and their folders, besides the built-in and the
        installed description packages (example-robot-data).
    locked_joints : list of str
        Joints welded at their posture value (names or globs such as
        ``hand_*``): wheels, head, fingers.
    repair_inertias : bool
        Accept Drake's nearest valid inertia for links whose inertia is
        physically invalid, reporting each; else such a link is an error.
    posture_by_joint : dict of str to float
        The posture by joint name instead of ``posture`` (0 for joints not
        named; also the locked joints' values); setting both is an error.

    Examples
    --------
    >>> from wbimp_drake import RobotConfig
    >>> config = RobotConfig()
    >>> config.base_joints, config.tcp_frame, config.posture
    (['r'], 'tcp', [0.0, 0.5, 0.5])
    """

    model: str = "package://wbimp_models/linear3dof/linear3dof.urdf"
    base_joints: list[str] = dataclasses.field(default_factory=lambda: ["r"])
    tcp_frame: str = "tcp"
    posture: list[float] = dataclasses.field(default_factory=lambda: list(DEFAULT_POSTURE))
    gravity: list[float] = dataclasses.field(default_factory=lambda: [0.0, 0.0, -9.81])
    couplings: list[JointCouplingConfig] = dataclasses.field(default_factory=list)
    torque_limits: dict[str, float] = dataclasses.field(default_factory=dict)
    joint_groups: dict[str, list[str]] = dataclasses.field(default_factory=dict)
    base: RobotBaseConfig = dataclasses.field(default_factory=RobotBaseConfig)
    packages: dict[str, str] = dataclasses.field(default_factory=dict)
    locked_joints: list[str] = dataclasses.field(default_factory=list)
    repair_inertias: bool = False
    posture_by_joint: dict[str, float] = dataclasses.field(default_factory=dict)


@dataclasses.dataclass(frozen=True, eq=False)
class RobotModel:
    """What the systems need to know about a loaded robot: sizes and indices.

    The controllers work in the independent coordinates y = (r, q): all of the
    plant's coordinates except coupled passive joints. ``coupling_matrix`` S maps
    them to the plant's (v = S y_dot); S^T maps plant forces back.
    """

    config: RobotConfig
    num_base: int  # n_r
    num_positions: int
    num_velocities: int
    tcp_frame: str
    posture: np.ndarray
    independent: np.ndarray  # plant coordinates that are y, in order
    coupling_matrix: np.ndarray  # S, (num_velocities, len(independent))
    torque_limits: np.ndarray  # per upper-body independent coordinate; inf if none
    joint_names: tuple[str, ...]  # name of the joint of each independent coordinate
    # The passive coordinate of each of config.couplings, in its order.
    coupled: np.ndarray = dataclasses.field(default_factory=lambda: np.zeros(0, dtype=int))

    @property
    def num_upper(self) -> int:
        """n_q, the number of independent upper-body coordinates (controlled joints)."""
        return self.independent.size - self.num_base

    @property
    def num_states(self) -> int:
        """Size of the plant state (positions and velocities)."""
        return self.num_positions + self.num_velocities

    @property
    def num_plant_upper(self) -> int:
        """The plant's upper-body coordinates, coupled passive joints included."""
        return self.num_velocities - self.num_base

    def has_couplings(self) -> bool:
        return self.independent.size != self.num_velocities
