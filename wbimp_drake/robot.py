"""The robot as data: load a model file into a MultibodyPlant and check its structure.

Every controller in wbimp-drake works on a plant whose first n_r generalized
coordinates are the base (r) and whose remaining ones are the upper body (q):
y = (r, q), eq. (10). The scenario's ``RobotConfig`` names the model file, the base
joints, the TCP frame and the nominal posture; nothing about a particular robot is
hard-coded.
"""

import dataclasses
import functools
from importlib import resources
from pathlib import Path

import numpy as np

from pydrake.multibody.parsing import Parser
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import JointIndex

from wbimp_drake.errors import ConfigError
from wbimp_drake.validation import require_finite_vector

MODELS_PACKAGE = "wbimp_models"


@dataclasses.dataclass
class RobotConfig:
    """Which robot, and how the controller sees it.

    Defaults are the 3-DOF linear robot of Fig. 3.

    Attributes:
        model: ``package://wbimp_models/...`` URL of a built-in model, or a path to a
            URDF/SDF file.
        base_joints: the joints that form the base r, in order; their coordinates must
            be the plant's first generalized coordinates.
        tcp_frame: the frame whose pose the Cartesian impedance controls.
        posture: nominal generalized positions y = (r, q), one per plant position.
        gravity: gravity vector in the world frame (m/s^2).
    """

    model: str = "package://wbimp_models/linear3dof/linear3dof.urdf"
    base_joints: list[str] = dataclasses.field(default_factory=lambda: ["r"])
    tcp_frame: str = "tcp"
    posture: list[float] = dataclasses.field(default_factory=lambda: [0.0, 0.5, 0.5])
    gravity: list[float] = dataclasses.field(default_factory=lambda: [0.0, 0.0, -9.81])


@dataclasses.dataclass(frozen=True)
class RobotModel:
    """What the systems need to know about a loaded robot: sizes and indices."""

    config: RobotConfig
    num_base: int  # n_r
    num_positions: int
    num_velocities: int
    tcp_frame: str
    posture: np.ndarray

    @property
    def num_upper(self):
        """n_q, the number of upper-body coordinates."""
        return self.num_velocities - self.num_base

    @property
    def num_states(self):
        return self.num_positions + self.num_velocities


def models_directory():
    """The installed models/ directory (it holds package.xml of ``wbimp_models``)."""
    return Path(str(resources.files("wbimp_drake.models")))


def add_robot(plant, config):
    """Parses the robot into ``plant`` (not yet finalized) and sets gravity.

    Returns the model instances added. Raises ConfigError for a model that is
    missing or does not parse.
    """
    parser = Parser(plant)
    parser.package_map().Add(MODELS_PACKAGE, str(models_directory()))
    try:
        if config.model.startswith("package://"):
            instances = parser.AddModels(url=config.model)
        else:
            path = Path(config.model).expanduser()
            if not path.is_file():
                raise ConfigError(f"robot.model: no such file {config.model!r}")
            parser.package_map().PopulateFromFolder(str(path.parent))
            instances = parser.AddModels(file_name=str(path))
    except RuntimeError as error:
        first_line = str(error).strip().splitlines()[0] if str(error).strip() else ""
        raise ConfigError(
            f"robot.model {config.model!r} does not parse: {first_line}"
        ) from None
    gravity = require_finite_vector(config.gravity, "robot.gravity", size=3)
    plant.mutable_gravity_field().set_gravity_vector(gravity)
    return instances


def make_robot_plant(config):
    """A finalized continuous-time plant of the robot alone, for controllers to own."""
    plant = MultibodyPlant(time_step=0.0)
    add_robot(plant, config)
    plant.Finalize()
    return plant


def describe_robot(plant, config):
    """Checks that ``plant`` fits the y = (r, q) convention and returns a RobotModel."""
    if plant.num_positions() != plant.num_velocities():
        raise ConfigError(
            f"robot.model {config.model!r}: joints with quaternions are not supported "
            f"(nq = {plant.num_positions()}, nv = {plant.num_velocities()})"
        )
    joints_by_name = {}
    for index in range(plant.num_joints()):
        joint = plant.get_joint(JointIndex(index))
        joints_by_name.setdefault(joint.name(), joint)
    if not config.base_joints:
        raise ConfigError("robot.base_joints must name at least one joint, got []")
    next_velocity = 0
    for name in config.base_joints:
        joint = joints_by_name.get(name)
        if joint is None:
            raise ConfigError(
                f"robot.base_joints: no joint {name!r} in the model "
                f"(joints: {', '.join(sorted(joints_by_name))})"
            )
        if joint.num_velocities() == 0:
            raise ConfigError(f"robot.base_joints: joint {name!r} is welded")
        if joint.velocity_start() != next_velocity or joint.position_start() != next_velocity:
            raise ConfigError(
                f"robot.base_joints: joint {name!r} has coordinates starting at "
                f"{joint.position_start()}, expected {next_velocity} "
                "(the base must be the first generalized coordinates)"
            )
        next_velocity += joint.num_velocities()
    if not plant.HasFrameNamed(config.tcp_frame):
        raise ConfigError(f"robot.tcp_frame: no frame {config.tcp_frame!r} in the model")
    posture = require_finite_vector(
        config.posture, "robot.posture", size=plant.num_positions()
    )
    if next_velocity >= plant.num_velocities():
        raise ConfigError(
            "robot.base_joints: the model has no upper-body joints besides the base"
        )
    return RobotModel(
        config=config,
        num_base=next_velocity,
        num_positions=plant.num_positions(),
        num_velocities=plant.num_velocities(),
        tcp_frame=config.tcp_frame,
        posture=posture,
    )


class RobotPlants:
    """A controller's own copy of the robot plant, per scalar type.

    Scalar conversion (Linearize does one on every call) would otherwise parse the
    model and convert the plant again; here the AutoDiffXd plant is made once and
    shared by every converted copy of the systems that use it.
    """

    def __init__(self, config):
        self.config = config
        self.float_plant = make_robot_plant(config)
        self.model = describe_robot(self.float_plant, config)

    @functools.cached_property
    def autodiff_plant(self):
        return self.float_plant.ToAutoDiffXd()

    def plant_for(self, scalar_type):
        return self.float_plant if scalar_type is float else self.autodiff_plant
