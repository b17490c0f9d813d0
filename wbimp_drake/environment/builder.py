"""Adds the environment to the closed loop: the surface's contact on the TCP, and the
part that gives the admittance a rest state while the TCP presses (docs/contact.md)."""

import dataclasses
import typing

import numpy as np

from pydrake.geometry import (
    Box,
    Cylinder,
    GeometryInstance,
    MakePhongIllustrationProperties,
    SceneGraph,
)
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import JacobianWrtVariable
from pydrake.systems.framework import DiagramBuilder, InputPort, OutputPort, System
from pydrake.systems.primitives import AffineSystem, MatrixGain

from wbimp_drake.common.errors import ConfigError
from wbimp_drake.environment.config import EnvironmentConfig, SurfaceConfig
from wbimp_drake.environment.contact import SurfaceContact
from wbimp_drake.platforms.ports import BodyPorts
from wbimp_drake.robot.model import RobotPlants


@dataclasses.dataclass
class EnvironmentSystems:
    """What ``add_environment`` added.

    Attributes:
        contact: the SurfaceContact.
        rest_state: the system that drives the admittance's tau_ext (the contact
            itself for ``reaction``, a posture spring, a projection), or None.
    """

    contact: System
    rest_state: typing.Optional[System] = None


def base_pressing_direction(robot_plants: RobotPlants, normal: np.ndarray) -> np.ndarray:
    """n_r = J_b^T n: the pressing direction in base coordinates, with J_b the base
    body's translational Jacobian over the base coordinates at the posture."""
    plant, model = robot_plants.float_plant, robot_plants.model
    context = plant.CreateDefaultContext()
    plant.SetPositions(context, model.posture)
    base = plant.GetJointByName(robot_plants.config.base_joints[-1]).child_body().body_frame()
    world = plant.world_frame()
    J = plant.CalcJacobianTranslationalVelocity(
        context, JacobianWrtVariable.kV, base, np.zeros(3), world, world)
    return J[:, : model.num_base].T @ normal


def check_environment(config: EnvironmentConfig, robot_plants: RobotPlants) -> None:
    """The surface against the robot at its posture (EnvironmentConfig.check_robot)."""
    plant, model = robot_plants.float_plant, robot_plants.model
    context = plant.CreateDefaultContext()
    plant.SetPositions(context, model.posture)
    base = plant.GetJointByName(robot_plants.config.base_joints[-1]).child_body()
    config.check_robot(
        p_base=base.EvalPoseInWorld(context).translation(),
        p_tcp_des=plant.GetFrameByName(model.tcp_frame).CalcPoseInWorld(context).translation(),
        num_base=model.num_base)


def rest_state_system(config: EnvironmentConfig, robot_plants: RobotPlants) -> typing.Optional[System]:
    """The system in front of the admittance's tau_ext for ``base_spring`` (input
    r_des: tau_ext = -K_b (r_des - r_0), r_0 the posture's base) or ``projection``
    (input tau_virt: tau_ext = -n_r n_r^T tau_virt / |n_r|^2); None otherwise."""
    nr = robot_plants.model.num_base
    if config.rest_state == "base_spring":
        K = np.diag(np.asarray(config.base_stiffness, dtype=float))
        r_0 = np.asarray(robot_plants.model.posture[:nr], dtype=float)
        return AffineSystem(np.zeros((0, 0)), np.zeros((0, nr)), np.zeros(0), np.zeros((nr, 0)), -K, K @ r_0)
    if config.rest_state == "projection":
        n_r = base_pressing_direction(robot_plants, config.surface.unit_normal())
        if not n_r @ n_r > 1e-12:
            raise ConfigError(
                f"environment.rest_state 'projection': the pressing direction "
                f"{list(config.surface.normal)} has no base component to project out")
        return MatrixGain(-np.outer(n_r, n_r) / (n_r @ n_r))
    return None


def add_environment(builder: DiagramBuilder, *, config: EnvironmentConfig, robot_plants: RobotPlants,
                    body: BodyPorts, r_des: OutputPort, tau_virt: OutputPort,
                    tau_ext: typing.Optional[InputPort]) -> typing.Optional[EnvironmentSystems]:
    """Adds the SurfaceContact "surface_contact" on ``body``'s TCP and, per
    ``config.rest_state``, what drives the admittance's ``tau_ext`` (None when a
    momentum observer drives it); returns them, or None when ``config`` is inactive."""
    if not config.is_active():
        return None
    check_environment(config, robot_plants)
    contact = builder.AddNamedSystem("surface_contact", SurfaceContact(robot_plants, config.surface))
    builder.Connect(body.state, contact.get_state_input_port())
    output, inputs = body.tcp_force
    for port in inputs:
        builder.Connect(contact.GetOutputPort(output), port)
    if tau_ext is None or config.rest_state == "none":
        return EnvironmentSystems(contact=contact)
    if config.rest_state == "reaction":
        builder.Connect(contact.GetOutputPort("tau_ext_r"), tau_ext)
        return EnvironmentSystems(contact=contact, rest_state=contact)
    rest = builder.AddNamedSystem(f"rest_state_{config.rest_state}", rest_state_system(config, robot_plants))
    builder.Connect(r_des if config.rest_state == "base_spring" else tau_virt, rest.get_input_port())
    builder.Connect(rest.get_output_port(), tau_ext)
    return EnvironmentSystems(contact=contact, rest_state=rest)


def _pane_pose(surface: SurfaceConfig) -> RigidTransform:
    """The pane box's pose: its x along the surface's width, z along the normal, 5 mm
    behind the surface (the box is 1 cm thick)."""
    u, v = surface.axes()
    normal = surface.unit_normal()
    return RigidTransform(RotationMatrix(np.c_[u, v, normal]),
                          np.asarray(surface.point, dtype=float) + 0.005 * normal)


def register_environment_visuals(scene_graph: SceneGraph, plant: MultibodyPlant, tcp_frame: str,
                                 config: EnvironmentConfig, tcp_rotation: RotationMatrix) -> None:
    """Registers the pane (anchored; surface.size, else 1.5 m x 1.0 m) and, wiping, the
    wiper (a disk of the wiper's radius on the TCP's body, its face on the surface
    with the TCP at ``tcp_rotation``) with ``scene_graph`` for a recording:
    illustration only, no proximity role, so the plant's dynamics stay as they are
    (the contact is SurfaceContact's)."""
    surface = config.surface
    width, height = surface.size if surface.size else (1.5, 1.0)
    pane = GeometryInstance(_pane_pose(surface), Box(width, height, 0.01), "environment_pane")
    pane.set_illustration_properties(MakePhongIllustrationProperties([0.55, 0.75, 0.95, 0.5]))
    scene_graph.RegisterAnchoredGeometry(scene_graph.RegisterSource("environment"), pane)
    if not config.wiping.is_active():
        return
    frame = plant.GetFrameByName(tcp_frame)
    face = tcp_rotation.inverse() @ surface.unit_normal()  # the normal in the TCP's frame
    X_TW = RigidTransform(RotationMatrix.MakeFromOneVector(face, 2), -0.01 * face)  # 1 cm thick disk
    wiper = GeometryInstance(frame.GetFixedPoseInBodyFrame() @ X_TW,
                             Cylinder(config.wiping.wiper_radius, 0.02), "environment_wiper")
    wiper.set_illustration_properties(MakePhongIllustrationProperties([0.2, 0.3, 0.8, 0.8]))
    scene_graph.RegisterGeometry(plant.get_source_id(), plant.GetBodyFrameIdOrThrow(frame.body().index()),
                                 wiper)
