"""Adds the environment to the closed loop: the surface's contact on the TCP, and the
part that gives the admittance a rest state while the TCP presses (docs/contact.md)."""

import dataclasses
import typing

import numpy as np

from pydrake.geometry import (
    AddContactMaterial,
    Box,
    Cylinder,
    GeometryInstance,
    MakePhongIllustrationProperties,
    Meshcat,
    MeshcatCone,
    ProximityProperties,
    Rgba,
    SceneGraph,
    Sphere,
)
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.multibody.plant import ContactModel, CoulombFriction, MultibodyPlant
from pydrake.multibody.tree import JacobianWrtVariable
from pydrake.systems.framework import Context, DiagramBuilder, InputPort, OutputPort, System
from pydrake.systems.primitives import AffineSystem, MatrixGain

from wbimp_drake.common.errors import ConfigError
from wbimp_drake.environment.config import EnvironmentConfig, SurfaceConfig
from wbimp_drake.environment.contact import SurfaceContact
from wbimp_drake.platforms.ports import BodyPorts
from wbimp_drake.robot.model import RobotPlants

# The pane's proximity box reaches this far (m) behind its surface: deeper than any press.
PANE_DEPTH = 0.2
# The pane's point contact stiffness (N/m): rigid beside the pad, so that the pair's
# combined stiffness k_pad k_pane / (k_pad + k_pane) is the pad's to 1e-9.
PANE_STIFFNESS = 1e15
# An unbounded surface's proximity box (m): wider than any reach.
UNBOUNDED_SIZE = (20.0, 20.0)
# The recording's contact force arrow: its Meshcat path, length per force (m/N), shaft
# radius and head (m).
ARROW_PATH = "/environment/contact_force"
ARROW_SCALE = 0.01
ARROW_RADIUS = 0.006
ARROW_HEAD = 0.04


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


def tcp_rotation_at_posture(robot_plants: RobotPlants) -> RotationMatrix:
    """R_WT, the TCP's orientation at the robot's posture."""
    plant, model = robot_plants.float_plant, robot_plants.model
    context = plant.CreateDefaultContext()
    plant.SetPositions(context, model.posture)
    return plant.GetFrameByName(model.tcp_frame).CalcPoseInWorld(context).rotation()


def _contact_material(stiffness: float, dissipation: float) -> ProximityProperties:
    properties = ProximityProperties()
    AddContactMaterial(dissipation=dissipation, point_stiffness=stiffness,
                       friction=CoulombFriction(0.0, 0.0), properties=properties)
    return properties


def register_contact_geometry(plant: MultibodyPlant, *, config: EnvironmentConfig,
                              robot_plants: RobotPlants) -> None:
    """Registers Drake's point contact of the surface with ``plant`` (the robot
    parsed, not finalized; its model has no collision geometry): the pane, a box
    PANE_DEPTH deep behind the surface (surface.size, else UNBOUNDED_SIZE), and the
    wiper's pad, a sphere of ``config.pad_radius`` on the TCP's body whose front
    point (along the normal, at the posture's TCP orientation) is the TCP, so that
    its penetration is SurfaceContact's delta. Hunt-Crossley with the surface's
    stiffness and dissipation, no friction."""
    surface = config.surface
    width, height = surface.size if surface.size else UNBOUNDED_SIZE
    plant.RegisterCollisionGeometry(plant.world_body(), _pane_pose(surface, PANE_DEPTH),
                                    Box(width, height, PANE_DEPTH), "environment_pane",
                                    _contact_material(PANE_STIFFNESS, surface.dissipation))
    frame = plant.GetFrameByName(robot_plants.model.tcp_frame)
    p_TC = -config.pad_radius * (tcp_rotation_at_posture(robot_plants).inverse() @ surface.unit_normal())
    plant.RegisterCollisionGeometry(frame.body(), frame.GetFixedPoseInBodyFrame() @ RigidTransform(p_TC),
                                    Sphere(config.pad_radius), "environment_pad",
                                    _contact_material(surface.stiffness, surface.dissipation))
    plant.set_contact_model(ContactModel.kPoint)


def contact_geometry(config: EnvironmentConfig, robot_plants: RobotPlants, *,
                     simulated: bool) -> typing.Optional[typing.Callable[[MultibodyPlant], None]]:
    """What registers the environment's contact geometry with the plant before it is
    finalized: for ``contact: point`` in a ``simulated`` loop, else None (the contact
    is SurfaceContact's law)."""
    if not (simulated and config.is_active() and config.contact == "point"):
        return None
    return lambda plant: register_contact_geometry(plant, config=config, robot_plants=robot_plants)


def add_environment(builder: DiagramBuilder, *, config: EnvironmentConfig, robot_plants: RobotPlants,
                    body: BodyPorts, r_des: OutputPort, tau_virt: OutputPort,
                    tau_ext: typing.Optional[InputPort], measured: bool = False,
                    ) -> typing.Optional[EnvironmentSystems]:
    """Adds the SurfaceContact "surface_contact" on ``body``'s TCP and, per
    ``config.rest_state``, what drives the admittance's ``tau_ext`` (None when a
    momentum observer drives it); returns them, or None when ``config`` is inactive.
    ``measured``: the plant has the contact geometry (``contact_geometry``), and
    SurfaceContact reads its contact force instead of applying one to the plant."""
    if not config.is_active():
        return None
    check_environment(config, robot_plants)
    pad = None
    if measured:
        tcp_body = body.plant.GetFrameByName(robot_plants.model.tcp_frame).body()
        (pad,) = [g for g in body.plant.GetCollisionGeometriesForBody(tcp_body)
                  if body.scene_graph.model_inspector().GetName(g).endswith("environment_pad")]
    contact = builder.AddNamedSystem("surface_contact", SurfaceContact(robot_plants, config.surface, pad,
                                                                       PANE_STIFFNESS))
    builder.Connect(body.state, contact.get_state_input_port())
    output, inputs = body.tcp_force
    if measured:
        builder.Connect(body.scene_graph.get_query_output_port(), contact.get_geometry_query_input_port())
        applied = body.plant.get_applied_spatial_force_input_port()
        inputs = [port for port in inputs
                  if not (port.get_system() is body.plant and port.get_index() == applied.get_index())]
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


def _pane_pose(surface: SurfaceConfig, thickness: float) -> RigidTransform:
    """The pose of a pane box ``thickness`` (m) thick whose front face is the surface:
    its x along the surface's width, z along the normal."""
    u, v = surface.axes()
    normal = surface.unit_normal()
    return RigidTransform(RotationMatrix(np.c_[u, v, normal]),
                          np.asarray(surface.point, dtype=float) + 0.5 * thickness * normal)


def register_environment_visuals(scene_graph: SceneGraph, plant: MultibodyPlant, tcp_frame: str,
                                 config: EnvironmentConfig, tcp_rotation: RotationMatrix) -> None:
    """Registers the pane (anchored; surface.size, else 1.5 m x 1.0 m) and, wiping, the
    wiper (a disk of the wiper's radius on the TCP's body, its face on the surface
    with the TCP at ``tcp_rotation``) with ``scene_graph`` for a recording:
    illustration only, no proximity role, so the plant's dynamics stay as they are
    (with ``contact: point`` the plant's proximity pane and pad are its own)."""
    surface = config.surface
    width, height = surface.size if surface.size else (1.5, 1.0)
    pane = GeometryInstance(_pane_pose(surface, 0.01), Box(width, height, 0.01), "environment_pane")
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


class ContactForceArrow:
    """The contact force on the TCP (``contact``'s force_W) as an arrow in a Meshcat
    recording, set at each of its frames (a RecordingFrames drawing): its head at the
    TCP, pointing along the force, ARROW_SCALE m per N long (the shaft reaches into
    the pane), hidden out of contact."""

    def __init__(self, meshcat: Meshcat, contact: System) -> None:
        self._meshcat, self._contact = meshcat, contact
        color = Rgba(0.9, 0.25, 0.1, 1.0)
        meshcat.SetObject(f"{ARROW_PATH}/head", MeshcatCone(ARROW_HEAD, 0.5 * ARROW_HEAD, 0.5 * ARROW_HEAD), color)
        meshcat.SetObject(f"{ARROW_PATH}/shaft", Cylinder(ARROW_RADIUS, 1.0), color)

    def __call__(self, root_context: Context) -> None:
        time_now = root_context.get_time()
        context = self._contact.GetMyContextFromRoot(root_context)
        force = self._contact.GetOutputPort("force_W").Eval(context)
        magnitude = float(np.linalg.norm(force))
        self._meshcat.SetProperty(ARROW_PATH, "visible", magnitude > 0, time_now)
        if not magnitude > 0:
            return
        # The arrow's frame: origin at the TCP, z back along the shaft (the cone's tip at z = 0).
        X_WA = RigidTransform(RotationMatrix.MakeFromOneVector(-force / magnitude, 2),
                              self._contact.tcp_position(context))
        length = ARROW_SCALE * magnitude
        self._meshcat.SetTransform(ARROW_PATH, X_WA, time_now)
        self._meshcat.SetTransform(f"{ARROW_PATH}/shaft", RigidTransform([0.0, 0.0, 0.5 * length]), time_now)
        self._meshcat.SetProperty(f"{ARROW_PATH}/shaft", "scale", [1.0, 1.0, length], time_now)
