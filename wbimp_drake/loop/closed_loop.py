"""The one builder of the closed loop: plant and platform, admittance, impedance controller.

The structure is Fig. 5 of the paper (docs/architecture.md, section 1). Each section
is one ``add_*`` that returns named ports; ``fast`` picks each section's float-only
variant (the simulation's fast path), which ``fast_unsupported`` says applies.
"""

from __future__ import annotations

import dataclasses
import operator
import typing

import numpy as np

from pydrake.systems.framework import Context, Diagram, DiagramBuilder, OutputPort, System

from wbimp_drake.common.errors import ConfigError
from wbimp_drake.control.loop_parts import (
    AdmittancePorts,
    ControllerPorts,
    add_admittance,
    add_impedance_controller,
    controller_fast_unsupported,
)
from wbimp_drake.control.momentum_observer import add_momentum_observer, observers_fast_unsupported
from wbimp_drake.environment.builder import EnvironmentSystems, add_environment, contact_geometry
from wbimp_drake.loop.equilibrium import settle_to_equilibrium
from wbimp_drake.loop.state_layout import StateLayout
from wbimp_drake.platforms.ports import BodyPorts, PlatformPorts
from wbimp_drake.platforms.registry import add_platform_body, kinds_with
from wbimp_drake.robot.config import RobotModel
from wbimp_drake.robot.model import RobotPlants
from wbimp_drake.robot.tcp_check import check_tcp_moves
from wbimp_drake.scenario.schema import Scenario


T = typing.TypeVar("T")

# The slip update's period (s) of friction's anchor in a simulated loop whose
# controller runs continuously (else the control period).
SLIP_PERIOD = 1e-3


class _Forwarded(typing.Generic[T]):
    """A read-only attribute that is another one's, by dotted path from the owner."""

    def __init__(self, path: str) -> None:
        self._get = operator.attrgetter(path)

    @typing.overload
    def __get__(self, instance: None, owner: type) -> _Forwarded[T]: ...

    @typing.overload
    def __get__(self, instance: typing.Any, owner: type) -> T: ...

    def __get__(self, instance: typing.Any, owner: type | None = None) -> T | _Forwarded[T]:
        return self if instance is None else self._get(instance)

    def __set__(self, instance: typing.Any, value: typing.Any) -> None:
        raise AttributeError("a forwarded attribute is read-only: set the one it forwards")


@dataclasses.dataclass
class ClosedLoopSystems:
    """What ``add_closed_loop`` added to a builder, by section.

    Attributes:
        body: the robot on its platform (BodyPorts: the plant, or a float-only variant).
        admittance_ports, controller_ports: the sections' named ports.
        robot: the RobotModel; robot_plants: the true robot's RobotPlants.
        momentum_observer: its estimate of tau_r^ext drives the admittance, or None.
        environment: the surface the TCP presses on (EnvironmentSystems), or None.
        fast: whether the sections are their float-only variants.
        plant, scene_graph, platform: the body's; admittance, controller: the sections'
            systems; tau_q: the output that drives the upper body, tau_comp its
            compensation part M_qr rdd + C_qr rd (both after any sampling); holds: the
            zero-order holds of that sampling.
    """

    body: BodyPorts
    admittance_ports: AdmittancePorts
    controller_ports: ControllerPorts
    robot: RobotModel
    robot_plants: RobotPlants
    momentum_observer: System | None = None
    environment: EnvironmentSystems | None = None
    fast: bool = False

    plant = _Forwarded[typing.Optional[System]]("body.plant")
    scene_graph = _Forwarded[typing.Optional[System]]("body.scene_graph")
    platform = _Forwarded[typing.Optional[PlatformPorts]]("body.platform")
    admittance = _Forwarded[System]("admittance_ports.system")
    controller = _Forwarded[System]("controller_ports.system")
    tau_q = _Forwarded[OutputPort]("controller_ports.tau_q")
    tau_comp = _Forwarded[OutputPort]("controller_ports.tau_comp")
    holds = _Forwarded[tuple[System, ...]]("controller_ports.holds")


@dataclasses.dataclass
class ClosedLoop:
    """A built closed-loop Diagram and its systems, for parameters and states
    (``plant``, ``admittance``, ``controller`` and ``robot`` are the systems')."""

    diagram: Diagram
    systems: ClosedLoopSystems

    plant = _Forwarded[typing.Optional[System]]("systems.plant")
    admittance = _Forwarded[System]("systems.admittance")
    controller = _Forwarded[System]("systems.controller")
    robot = _Forwarded[RobotModel]("systems.robot")

    def create_context(self, start: typing.Optional[np.ndarray] = None) -> Context:
        """A context at rest at the closed loop's equilibrium nearest the nominal posture
        (or the plant positions ``start``: a neighbouring loop's rest state)."""
        context = self.diagram.CreateDefaultContext()
        plant_context = self.plant.GetMyMutableContextFromRoot(context)
        self.plant.SetPositions(plant_context, self.robot.posture if start is None else start)
        settle_to_equilibrium(self, context)
        return context

    def state_layout(self, context: Context) -> StateLayout:
        """Offsets of each part of the Diagram's continuous state (see StateLayout)."""
        return StateLayout.of(self, context)


def fast_unsupported(scenario: Scenario, robot_plants: RobotPlants) -> str | None:
    """None if every section of the scenario's loop has a float-only variant that
    simulates it, else the first section's reason why not."""
    return (controller_fast_unsupported(scenario.impedance, scenario.simulation.control_period)
            or observers_fast_unsupported(scenario.base_push, scenario.momentum_observer)
            or scenario.environment.fast_unsupported()
            or scenario.platform.fast_unsupported(robot_plants))


def add_closed_loop(builder: DiagramBuilder, *, scenario: Scenario, control_period: float = 0.0,
                    fast: bool = False, robot_plants: RobotPlants | None = None,
                    visualized: bool = False, simulated: bool = False) -> ClosedLoopSystems:
    """Adds the scenario's plant and platform, admittance, controller and observers to ``builder``.

    Parameters
    ----------
    builder : DiagramBuilder
    scenario : Scenario
    control_period : float
        0 for the continuous controller that ``Linearize`` needs; a period (s) samples
        the controller's outputs through a zero-order hold, as on the robot (1 kHz).
    fast : bool
        Each section's float-only variant (see ``fast_unsupported``).
    robot_plants : RobotPlants, optional
        The scenario's RobotPlants, if loaded already.
    visualized : bool
        The body needs a SceneGraph (for a Meshcat recording).
    simulated : bool
        Simulated, not linearized: ``contact: point`` is then Drake's point contact in the
        plant (else SurfaceContact's law, which linearizes), and friction's anchor slips.

    Returns
    -------
    ClosedLoopSystems
        The systems added (plant, scene graph, admittance, controller, platform...).

    Examples
    --------
    >>> from pydrake.systems.framework import DiagramBuilder
    >>> from wbimp_drake import Scenario, add_closed_loop
    >>> builder = DiagramBuilder()
    >>> systems = add_closed_loop(builder, scenario=Scenario())
    >>> systems.plant.num_positions(), systems.admittance.get_output_port(0).get_name()
    (3, 'r_des')
    """
    robot_plants = robot_plants or RobotPlants(scenario.robot)
    check_tcp_moves(robot_plants, scenario.impedance)
    robot, sections = robot_plants.model, {}
    geometry = contact_geometry(scenario.environment, robot_plants, simulated=simulated and not fast)

    def add_references() -> None:  # between the plant and the platform, in the Diagram's state
        sections["admittance"] = add_admittance(builder, config=scenario.admittance, fast=fast,
                                                initial_position=robot.posture[: robot.num_base],
                                                external=scenario.environment.drives_admittance())

    body = add_platform_body(
        builder, config=scenario.platform, robot_plants=robot_plants, fast=fast,
        pushed=_tcp_is_pushed(scenario), visualized=visualized, before_platform=add_references,
        add_geometry=geometry)
    controller = add_impedance_controller(
        builder, config=scenario.impedance, robot_plants=robot_plants, m_adm=scenario.admittance.mass,
        control_period=control_period, fast=fast, shares_terms=body.rigid_body_terms is not None)
    _connect_sections(builder, body, sections["admittance"], controller)
    momentum_observer, environment = _add_observer_and_environment(
        builder, scenario, robot_plants, body, sections["admittance"], controller, measured=geometry is not None,
        slip_period=(control_period or SLIP_PERIOD) if simulated else 0.0)
    return ClosedLoopSystems(body=body, admittance_ports=sections["admittance"], controller_ports=controller,
                             robot=robot, robot_plants=robot_plants, momentum_observer=momentum_observer,
                             environment=environment, fast=fast)


def _tcp_is_pushed(scenario: Scenario) -> bool:
    """Whether a force acts on the TCP: a push, the operator's hand or a surface."""
    return (scenario.push.is_active() or scenario.operator_hand.is_active()
            or scenario.environment.is_active())


def _connect_sections(builder: DiagramBuilder, body: BodyPorts, admittance: AdmittancePorts,
                      controller: ControllerPorts) -> None:
    """Connects each section's named inputs to the signals of the others."""
    signals = {**admittance.outputs, "tau_q": controller.tau_q, "state": body.state,
               "rigid_body_terms": body.rigid_body_terms}
    for signal, ports in body.inputs.items():
        for port in ports:
            builder.Connect(signals[signal], port)
    for signal, port in controller.inputs.items():
        if signal != "tcp_des":  # the TCP command's, or the port's default pose
            builder.Connect(signals[signal], port)
    builder.Connect(controller.tau_virt, admittance.tau_virt)


def _add_observer_and_environment(builder: DiagramBuilder, scenario: Scenario,
                                  robot_plants: RobotPlants, body: BodyPorts,
                                  admittance: AdmittancePorts, controller: ControllerPorts, *,
                                  measured: bool = False, slip_period: float = 0.0,
                                  ) -> tuple[System | None, EnvironmentSystems | None]:
    """The momentum observer and the surface the TCP presses on, each if the scenario
    has it; the surface's reaction feeds the admittance unless the observer does
    (``measured``: read from the plant's contact, add_environment)."""
    momentum_observer = add_momentum_observer(
        builder, config=scenario.momentum_observer, robot_plants=robot_plants, state=body.state,
        tau=body.generalized_force, admittance=admittance.tau_ext)
    environment = add_environment(
        builder, config=scenario.environment, robot_plants=robot_plants, body=body,
        r_des=admittance.outputs["r_des"], tau_virt=controller.tau_virt,
        tau_ext=None if momentum_observer is not None else admittance.tau_ext, measured=measured,
        slip_period=slip_period)
    return momentum_observer, environment


def build_closed_loop(scenario: Scenario) -> ClosedLoop:
    """A fresh continuous-time closed-loop Diagram of the scenario (Fig. 5 structure).

    The controller and the platform model hold their own copy of the robot plant,
    so the Diagram converts to AutoDiffXd and ``Linearize`` works on it.

    Parameters
    ----------
    scenario : Scenario
        A whole-body scenario on a linearizable platform.

    Returns
    -------
    ClosedLoop
        The Diagram with its systems; ``create_context()`` gives the rest state.

    Examples
    --------
    >>> from wbimp_drake import Scenario, build_closed_loop
    >>> loop = build_closed_loop(Scenario())
    >>> context = loop.create_context()
    >>> loop.diagram.num_continuous_states()  # plant (3 + 3) and admittance (2)
    8
    """
    if not scenario.platform.registered().traits.linearizable:
        kinds = " or ".join(f"the {kind}" for kind in kinds_with("linearizable"))
        raise ConfigError(
            f"platform.kind {scenario.platform.kind!r} is simulated only; the stability "
            f"study linearizes the loop with {kinds} platform"
        )
    builder = DiagramBuilder()
    systems = add_closed_loop(builder, scenario=scenario)
    diagram = builder.Build()
    diagram.set_name("whole_body_impedance_closed_loop")
    return ClosedLoop(diagram=diagram, systems=systems)
