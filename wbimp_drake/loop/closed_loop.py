"""Wires plant, admittance, impedance controller and platform into one closed loop.

The structure is Fig. 5 of the paper (docs/architecture.md, section 1); the
platform is any registered kind (``wbimp_drake.platforms.registry``).
"""

import dataclasses

from pydrake.multibody.plant import AddMultibodyPlantSceneGraph
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import Adder, MatrixGain, Multiplexer, ZeroOrderHold

from wbimp_drake.common.errors import ConfigError
from wbimp_drake.control.admittance import AdmittanceSystem
from wbimp_drake.control.impedance import WholeBodyImpedanceController
from wbimp_drake.control.momentum_observer import add_momentum_observer
from wbimp_drake.loop.equilibrium import settle_to_equilibrium
from wbimp_drake.loop.state_layout import StateLayout
from wbimp_drake.platforms.registry import LINEARIZABLE_KINDS, add_platform
from wbimp_drake.robot.couplings import active_torque_map, joint_couplings
from wbimp_drake.robot.model import RobotPlants, add_robot, describe_robot
from wbimp_drake.robot.tcp_check import check_tcp_moves


@dataclasses.dataclass
class ClosedLoop:
    """A built closed-loop Diagram and its systems, for parameters and states."""

    diagram: object
    systems: "ClosedLoopSystems"

    @property
    def plant(self):
        return self.systems.plant

    @property
    def admittance(self):
        return self.systems.admittance

    @property
    def controller(self):
        return self.systems.controller

    @property
    def robot(self):
        return self.systems.robot

    def create_context(self):
        """A context at rest at the closed loop's equilibrium nearest the nominal posture."""
        context = self.diagram.CreateDefaultContext()
        plant_context = self.plant.GetMyMutableContextFromRoot(context)
        self.plant.SetPositions(plant_context, self.robot.posture)
        settle_to_equilibrium(self, context)
        return context

    def state_layout(self, context):
        """Offsets of each part of the Diagram's continuous state (see StateLayout)."""
        return StateLayout.of(self, context)


@dataclasses.dataclass
class ClosedLoopSystems:
    """What ``add_closed_loop`` added to a builder."""

    plant: object
    scene_graph: object
    admittance: object
    controller: object
    platform: object  # PlatformPorts
    robot: object  # RobotModel
    tau_q: object  # the output port that drives the upper body (after any sampling)
    tau_comp: object  # its compensation part M_qr rdd + C_qr rd (after any sampling)
    robot_plants: object  # the controllers' own RobotPlants
    holds: tuple = ()  # zero-order holds of the sampled controller
    momentum_observer: object = None  # its estimate of tau_r^ext drives the admittance


@dataclasses.dataclass(frozen=True)
class _ControllerOutputs:
    """The controller's outputs as the loop sees them (held, with a control period)."""

    tau_virt: object
    tau_q: object
    tau_comp: object
    holds: tuple


def add_closed_loop(builder, *, scenario, control_period=0.0):
    """Adds plant, admittance, impedance controller and the scenario's platform to ``builder``.

    Parameters
    ----------
    builder : DiagramBuilder
    scenario : Scenario
    control_period : float
        0 for the continuous controller that ``Linearize`` needs; a period (s)
        samples the controller's outputs through a zero-order hold, as on the
        robot (1 kHz).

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
    robot_plants = RobotPlants(scenario.robot)
    check_tcp_moves(robot_plants, scenario.impedance)
    plant, scene_graph = AddMultibodyPlantSceneGraph(builder, time_step=0.0)
    add_robot(plant, scenario.robot)
    plant.Finalize()
    robot = describe_robot(plant, scenario.robot)
    # The platform realizes the base motion on the true robot; the controller's
    # model may differ from it (impedance.model_error).
    controller_plants = robot_plants
    if scenario.impedance.model_error.validate().is_active():
        controller_plants = RobotPlants(scenario.robot, scenario.impedance.model_error)
    admittance, controller = _add_controllers(builder, scenario, robot, controller_plants)
    platform = add_platform(
        builder, config=scenario.platform, robot_plants=robot_plants, plant=plant
    )
    generalized_force = builder.AddNamedSystem(
        "generalized_force", Multiplexer([robot.num_base, robot.num_plant_upper])
    )
    outputs = _controller_outputs(builder, controller, control_period)
    state = plant.get_state_output_port()
    upper_force = add_upper_body_force(builder, robot, outputs.tau_q, state)
    builder.Connect(state, controller.get_state_input_port())
    builder.Connect(outputs.tau_virt, admittance.get_tau_virt_input_port())
    builder.Connect(admittance.get_rdd_des_output_port(), controller.get_rdd_des_input_port())
    builder.Connect(admittance.get_m_adm_output_port(), controller.get_m_adm_input_port())
    _connect_platform(builder, platform, state, admittance, upper_force)
    builder.Connect(platform.f_r, generalized_force.get_input_port(0))
    builder.Connect(upper_force, generalized_force.get_input_port(1))
    builder.Connect(
        generalized_force.get_output_port(0), plant.get_applied_generalized_force_input_port()
    )
    momentum_observer = add_momentum_observer(
        builder, config=scenario.momentum_observer, robot_plants=robot_plants, state=state,
        tau=generalized_force.get_output_port(0), admittance=admittance)
    return ClosedLoopSystems(
        plant=plant,
        scene_graph=scene_graph,
        admittance=admittance,
        controller=controller,
        platform=platform,
        robot=robot,
        tau_q=outputs.tau_q,
        tau_comp=outputs.tau_comp,
        robot_plants=robot_plants,
        holds=outputs.holds,
        momentum_observer=momentum_observer,
    )


def _add_controllers(builder, scenario, robot, robot_plants):
    """The admittance (3) and the whole-body impedance controller (11)-(17)."""
    scenario.admittance.validate(num_axes=robot.num_base)
    scenario.impedance.validate(num_upper=robot.num_upper)
    admittance = builder.AddNamedSystem(
        "admittance",
        AdmittanceSystem(
            mass=scenario.admittance.mass,
            damping=scenario.admittance.damping,
            max_force=scenario.admittance.max_force,
            initial_position=robot.posture[: robot.num_base],
        ),
    )
    controller = builder.AddNamedSystem(
        "impedance", WholeBodyImpedanceController(robot_plants, scenario.impedance)
    )
    return admittance, controller


def _controller_outputs(builder, controller, control_period):
    tau_virt = controller.get_tau_virt_output_port()
    tau_q = controller.get_tau_q_output_port()
    tau_comp = controller.get_tau_comp_output_port()
    if control_period <= 0:
        return _ControllerOutputs(tau_virt, tau_q, tau_comp, holds=())
    tau_virt = _sampled(builder, "tau_virt_hold", tau_virt, control_period)
    tau_q = _sampled(builder, "tau_q_hold", tau_q, control_period)
    # The part of the held tau_q that compensates, held alike: a logger then
    # reads it without re-evaluating the controller between its samples.
    tau_comp = _sampled(builder, "tau_comp_hold", tau_comp, control_period)
    holds = (tau_virt.get_system(), tau_q.get_system(), tau_comp.get_system())
    return _ControllerOutputs(tau_virt, tau_q, tau_comp, holds)


def _connect_platform(builder, platform, state, admittance, upper_force):
    """Connects the loop signals the platform reads (external_forces: by the pusher)."""
    signals = {
        "r_des": admittance.get_r_des_output_port(),
        "rd_des": admittance.get_rd_des_output_port(),
        "rdd_des": admittance.get_rdd_des_output_port(),
        "tau_q": upper_force,
    }
    builder.Connect(state, platform.plant_state)
    for signal, port in platform.inputs.items():
        if signal in signals:
            builder.Connect(signals[signal], port)


def add_upper_body_force(builder, robot, tau_q, state):
    """The force on the plant's upper-body coordinates: the controlled joints'
    torques, plus the coupling mechanism of passive joints if there are any."""
    if not robot.has_couplings():
        return tau_q
    on_joints = builder.AddNamedSystem("active_joints", MatrixGain(active_torque_map(robot)))
    couplings = builder.AddNamedSystem("joint_couplings", joint_couplings(robot))
    total = builder.AddNamedSystem("upper_body_force", Adder(2, robot.num_plant_upper))
    builder.Connect(tau_q, on_joints.get_input_port())
    builder.Connect(state, couplings.get_input_port())
    builder.Connect(on_joints.get_output_port(), total.get_input_port(0))
    builder.Connect(couplings.get_output_port(), total.get_input_port(1))
    return total.get_output_port()


def _sampled(builder, name, port, period):
    hold = builder.AddNamedSystem(name, ZeroOrderHold(period, port.size()))
    builder.Connect(port, hold.get_input_port())
    return hold.get_output_port()


def build_closed_loop(scenario):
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
        kinds = " or ".join(f"the {kind}" for kind in LINEARIZABLE_KINDS)
        raise ConfigError(
            f"platform.kind {scenario.platform.kind!r} is simulated only; the stability "
            f"study linearizes the loop with {kinds} platform"
        )
    builder = DiagramBuilder()
    systems = add_closed_loop(builder, scenario=scenario)
    diagram = builder.Build()
    diagram.set_name("whole_body_impedance_closed_loop")
    return ClosedLoop(diagram=diagram, systems=systems)
