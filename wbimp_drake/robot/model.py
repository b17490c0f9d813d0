"""The robot as data: load a model file into a MultibodyPlant and check its structure.

Every controller in wbimp-drake works on a plant whose first n_r generalized
coordinates are the base (r) and whose remaining ones are the upper body (q):
y = (r, q), eq. (10). The scenario's ``RobotConfig`` names the model file, the base
joints, the TCP frame and the nominal posture; nothing about a particular robot is
hard-coded.
"""

import functools
from collections.abc import Hashable
from importlib import resources
from pathlib import Path

import numpy as np

from pydrake.autodiffutils import AutoDiffXd
from pydrake.multibody.plant import MultibodyPlant, MultibodyPlant_
from pydrake.multibody.tree import FrameIndex, JointIndex, ModelInstanceIndex
from pydrake.systems.framework import Context, Context_

from wbimp_drake.common.errors import ConfigError
from wbimp_drake.common.validation import require_finite_vector
from wbimp_drake.robot import coordinates, joint_edits, mass_check, parsing, posture_check
from wbimp_drake.robot.config import RobotConfig, RobotModel
from wbimp_drake.robot.couplings import coupled_rest_posture, coupling_matrix
from wbimp_drake.robot.merged_welds import merge_welded_bodies
from wbimp_drake.robot.model_error import ModelErrorConfig, apply_model_error

MODELS_PACKAGE = "wbimp_models"


def models_directory() -> Path:
    """The installed models/ directory (it holds package.xml of ``wbimp_models``)."""
    return Path(str(resources.files("wbimp_drake.models")))


def add_robot(plant: MultibodyPlant, config: RobotConfig) -> list[ModelInstanceIndex]:
    """Parses the robot into ``plant`` (not yet finalized) and sets gravity; a model
    that is missing or does not parse is a ConfigError (robot/parsing.py has the
    parser's policy).

    Parameters
    ----------
    plant : MultibodyPlant
        The plant to add the robot to, not yet finalized.
    config : RobotConfig
        The robot.

    Returns
    -------
    list of ModelInstanceIndex
        The model instances added.

    Examples
    --------
    >>> from pydrake.multibody.plant import MultibodyPlant
    >>> from wbimp_drake import RobotConfig, add_robot
    >>> plant = MultibodyPlant(time_step=0.0)
    >>> _ = add_robot(plant, RobotConfig()); plant.Finalize()
    >>> plant.num_positions(), plant.gravity_field().gravity_vector()
    (3, array([ 0.  ,  0.  , -9.81]))
    """
    instances, _ = parsing.parse_model(plant, config, {MODELS_PACKAGE: models_directory()})
    joint_edits.mount_base(plant, config)
    joint_edits.lock_joints(plant, config)
    gravity = require_finite_vector(config.gravity, "robot.gravity", size=3)
    plant.mutable_gravity_field().set_gravity_vector(gravity)
    return instances


def make_robot_plant(config: RobotConfig) -> MultibodyPlant:
    """A finalized continuous-time plant of the robot alone, for controllers to own."""
    plant = MultibodyPlant(time_step=0.0)
    add_robot(plant, config)
    plant.Finalize()
    return plant


def describe_robot(plant: MultibodyPlant, config: RobotConfig, check_posture: bool = True) -> RobotModel:
    """Checks that ``plant`` fits the y = (r, q) convention and returns a RobotModel.

    ``check_posture``: refuse a posture outside the position limits (robot/posture_check.py).
    """
    if plant.num_positions() != plant.num_velocities():
        raise ConfigError(
            f"robot.model {config.model!r}: joints with quaternions are not supported "
            f"(nq = {plant.num_positions()}, nv = {plant.num_velocities()}); a model "
            "whose root link floats needs a base: robot.base: {kind: planar, link: ROOT_LINK}"
        )
    config = coordinates.resolve_robot_config(plant, config)
    joints_by_name = {}
    for index in plant.GetJointIndices():
        joint = plant.get_joint(JointIndex(index))
        joints_by_name.setdefault(joint.name(), joint)
    num_base = _check_base_joints(plant, config, joints_by_name)
    if not plant.HasFrameNamed(config.tcp_frame):
        frames = [plant.get_frame(FrameIndex(i)).name() for i in range(plant.num_frames())]
        raise ConfigError(
            f"robot.tcp_frame: no frame {config.tcp_frame!r} in the model"
            + parsing.close_matches(config.tcp_frame, frames, "frame")
        )
    posture = require_finite_vector(
        config.posture, "robot.posture", size=plant.num_positions()
    )
    nv = plant.num_velocities()
    coordinate_joint = [""] * nv
    for joint in joints_by_name.values():
        for k in range(joint.num_velocities()):
            coordinate_joint[joint.velocity_start() + k] = joint.name()
    independent, S, dependent = coupling_matrix(config, joints_by_name, num_base, nv)
    posture = coupled_rest_posture(plant, config, posture, independent, S, dependent)
    upper_names = [coordinate_joint[i] for i in independent[num_base:]]
    model = RobotModel(
        config=config,
        num_base=num_base,
        num_positions=plant.num_positions(),
        num_velocities=nv,
        tcp_frame=config.tcp_frame,
        posture=posture,
        independent=independent,
        coupling_matrix=S,
        torque_limits=_torque_limits(config, upper_names),
        joint_names=tuple(coordinate_joint[i] for i in independent),
        coupled=np.array(dependent, dtype=int),
    )
    report = parsing.load_report(config)
    if check_posture:
        posture_check.check_posture_in_limits(plant, model, locked_limits(config))
    mass_check.check_moving_masses(plant, config, report.nonpositive_masses if report else {})
    mass_check.check_mass_matrix(plant, config, posture, S, independent, coordinate_joint)
    return model


def locked_limits(config: RobotConfig) -> dict[str, tuple[float, float, float]]:
    """Each locked joint's (value, lower, upper) as the last load of ``config.model`` made them."""
    report = parsing.load_report(config)
    return report.locked_limits if report is not None else {}


def _check_base_joints(plant, config, joints_by_name):
    """Checks robot.base_joints are the plant's first coordinates; returns n_r."""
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
    if next_velocity >= plant.num_velocities():
        raise ConfigError(
            "robot.base_joints: the model has no upper-body joints besides the base"
        )
    return next_velocity


def _torque_limits(config, upper_names):
    """robot.torque_limits per controlled upper-body joint; inf where none is given."""
    limits = np.full(len(upper_names), np.inf)
    for name, limit in config.torque_limits.items():
        if name not in upper_names:
            raise ConfigError(
                f"robot.torque_limits: {name!r} is not a controlled upper-body joint"
            )
        if not (np.isfinite(limit) and limit > 0):
            raise ConfigError(f"robot.torque_limits[{name!r}] must be > 0, got {limit}")
        limits[upper_names.index(name)] = limit
    for group, names in config.joint_groups.items():
        for name in names:
            if name not in upper_names:
                raise ConfigError(
                    f"robot.joint_groups[{group!r}]: {name!r} is not a controlled upper-body joint"
                )
    return limits


class RobotPlants:
    """A controller's own copy of the robot plant, per scalar type.

    Scalar conversion (Linearize does one on every call) would otherwise parse the
    model and convert the plant again; here the AutoDiffXd plant is made once and
    shared by every converted copy of the systems that use it.

    Parameters
    ----------
    config : RobotConfig
    model_error : ModelErrorConfig, optional
        An active one gives every context of these plants the perturbed inertias
        (the controller's model).
    check_posture : bool
        Refuse a posture outside the position limits or whose gravity torques
        exceed the torque limits (``wbimp robot`` shows the table first, then
        refuses; ``--suggest-posture`` starts from such a posture).

    Examples
    --------
    >>> from wbimp_drake import RobotConfig, RobotPlants
    >>> plants = RobotPlants(RobotConfig())
    >>> plants.model.num_base, plants.float_plant.num_velocities()
    (1, 3)
    """

    def __init__(self, config: RobotConfig, model_error: ModelErrorConfig | None = None,
                 check_posture: bool = True):
        self.config = config
        self.float_plant = make_robot_plant(config)
        self.model = describe_robot(self.float_plant, config, check_posture)
        if check_posture:
            coordinates.check_posture_holds(self.float_plant, self.model)
        self._contexts = {}
        self._parameters = None  # a float context holding the parameters, if not the defaults
        self.link_errors = []
        if model_error is not None and model_error.is_active():
            self._parameters = self.float_plant.CreateDefaultContext()
            self.link_errors = apply_model_error(self.float_plant, self._parameters, model_error)

    def create_context(self, scalar_type: type) -> Context | Context_[AutoDiffXd]:
        """A new context of ``plant_for(scalar_type)`` with these plants' parameters."""
        context = self.plant_for(scalar_type).CreateDefaultContext()
        if self._parameters is not None:
            context.SetTimeStateAndParametersFrom(self._parameters)
        return context

    @functools.cached_property
    def autodiff_plant(self) -> MultibodyPlant_[AutoDiffXd]:
        return self.float_plant.ToAutoDiffXd()

    @functools.cached_property
    def merged_plant(self) -> MultibodyPlant:
        """float_plant with each group of welded bodies as one body and the TCP frame
        (robot/merged_welds.py): its dynamics at fewer bodies' cost, for the fast
        simulation; float_plant itself where that cannot be built or where the
        contexts carry other parameters (a model error)."""
        merged = None
        if self._parameters is None:
            merged = merge_welded_bodies(self.float_plant, [self.model.tcp_frame])
        return self.float_plant if merged is None else merged

    def plant_for(self, scalar_type: type) -> MultibodyPlant | MultibodyPlant_[AutoDiffXd]:
        return self.float_plant if scalar_type is float else self.autodiff_plant

    def context_for(self, scalar_type: type, owner: Hashable) -> Context | Context_[AutoDiffXd]:
        """One plant context per scalar type and owning system kind, made once.

        Every scalar-converted copy of a system (Linearize makes one per call) works
        in the same context instead of allocating its own: pydrake keeps converted
        Python systems alive, so per-copy contexts would pile up.
        """
        key = (scalar_type, owner)
        if key not in self._contexts:
            self._contexts[key] = self.create_context(scalar_type)
        return self._contexts[key]


def vertical_reach(robot_plants: RobotPlants) -> tuple[float, float]:
    """(z of the first upper-body joint, how far the TCP can be from it) at any posture.

    The sum of the fixed distances between consecutive joint frames of the chain
    from the base to the TCP bounds the TCP's distance from the first upper-body
    joint; a planar base takes the TCP anywhere horizontally, so only the height is
    bounded. Infinite with prismatic joints in the chain.
    """
    plant, model = robot_plants.float_plant, robot_plants.model
    context = plant.CreateDefaultContext()
    plant.SetPositions(context, model.posture)
    tcp = plant.GetFrameByName(model.tcp_frame)
    base_bodies = {plant.GetJointByName(name).child_body().index() for name in model.config.base_joints}
    point = tcp.CalcPoseInWorld(context).translation()
    reach, body = 0.0, tcp.body()
    joint_by_child = {}
    for index in plant.GetJointIndices():
        joint = plant.get_joint(JointIndex(index))
        joint_by_child[joint.child_body().index()] = joint
    while body.index() not in base_bodies:
        joint = joint_by_child[body.index()]
        if joint.type_name() == "prismatic":
            return 0.0, np.inf
        origin = joint.frame_on_child().CalcPoseInWorld(context).translation()
        reach += np.linalg.norm(point - origin)
        point = joint.frame_on_parent().CalcPoseInWorld(context).translation()
        body = joint.parent_body()
    return float(point[2]), float(reach)
