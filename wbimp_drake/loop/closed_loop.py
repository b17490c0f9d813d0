"""Wires plant, admittance, impedance controller and platform into one closed loop (DESIGN 1)."""

import dataclasses

import numpy as np
import scipy.optimize

from pydrake.multibody.plant import AddMultibodyPlantSceneGraph
from pydrake.multibody.tree import PlanarJoint
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import Adder, MatrixGain, Multiplexer, ZeroOrderHold

from wbimp_drake.control.admittance import AdmittanceSystem
from wbimp_drake.common.errors import ConfigError
from wbimp_drake.robot.couplings import active_torque_map, joint_couplings
from wbimp_drake.control.impedance import WholeBodyImpedanceController
from wbimp_drake.platforms.ideal import IdealPlatform
from wbimp_drake.platforms.lag import LagPlatform
from wbimp_drake.platforms.type12.systems import add_type12_platform
from wbimp_drake.robot.model import RobotPlants, add_robot, describe_robot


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


@dataclasses.dataclass(frozen=True)
class StateLayout:
    """Where the plant's (q, v) and the admittance's (r_des, rd_des) sit in the
    Diagram's continuous state vector."""

    size: int
    q: np.ndarray
    v: np.ndarray
    r_des: np.ndarray
    rd_des: np.ndarray
    num_base: int

    @staticmethod
    def of(loop, context):
        probe = context.Clone()
        total = probe.get_continuous_state_vector().size()
        probe.SetContinuousState(np.zeros(total))
        plant_context = loop.plant.GetMyMutableContextFromRoot(probe)
        n_plant = loop.robot.num_states
        loop.plant.SetPositionsAndVelocities(plant_context, np.arange(1.0, n_plant + 1))
        admittance_context = loop.admittance.GetMyMutableContextFromRoot(probe)
        n_adm = 2 * loop.robot.num_base
        admittance_context.SetContinuousState(np.arange(1.0, n_adm + 1) + n_plant)
        marked = probe.get_continuous_state_vector().CopyToVector()
        where = {int(value): i for i, value in enumerate(marked) if value}
        plant_slots = np.array([where[k] for k in range(1, n_plant + 1)])
        adm_slots = np.array([where[n_plant + k] for k in range(1, n_adm + 1)])
        npos, nr = loop.robot.num_positions, loop.robot.num_base
        return StateLayout(
            size=total,
            q=plant_slots[:npos],
            v=plant_slots[npos:],
            r_des=adm_slots[:nr],
            rd_des=adm_slots[nr:],
            num_base=nr,
        )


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


def add_closed_loop(builder, *, scenario, control_period=0.0):
    """Adds plant, admittance, impedance controller and ideal platform to ``builder``.

    Args:
        control_period: 0 for the continuous controller that ``Linearize`` needs; a
            period (s) samples the controller's outputs through a zero-order hold,
            as on the robot (1 kHz).
    """
    robot_plants = RobotPlants(scenario.robot)
    plant, scene_graph = AddMultibodyPlantSceneGraph(builder, time_step=0.0)
    add_robot(plant, scenario.robot)
    plant.Finalize()
    robot = describe_robot(plant, scenario.robot)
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
    platform = _add_platform(builder, scenario, robot_plants, plant)
    generalized_force = builder.AddNamedSystem(
        "generalized_force", Multiplexer([robot.num_base, robot.num_plant_upper])
    )
    tau_virt = controller.get_tau_virt_output_port()
    tau_q = controller.get_tau_q_output_port()
    tau_comp = controller.get_tau_comp_output_port()
    holds = ()
    if control_period > 0:
        tau_virt = _sampled(builder, "tau_virt_hold", tau_virt, control_period)
        tau_q = _sampled(builder, "tau_q_hold", tau_q, control_period)
        # The part of the held tau_q that compensates, held alike: a logger then
        # reads it without re-evaluating the controller between its samples.
        tau_comp = _sampled(builder, "tau_comp_hold", tau_comp, control_period)
        holds = (tau_virt.get_system(), tau_q.get_system(), tau_comp.get_system())

    state = plant.get_state_output_port()
    upper_force = _upper_body_force(builder, robot, tau_q, state)
    builder.Connect(state, controller.get_state_input_port())
    builder.Connect(tau_virt, admittance.get_tau_virt_input_port())
    builder.Connect(admittance.get_rdd_des_output_port(), controller.get_rdd_des_input_port())
    builder.Connect(admittance.get_m_adm_output_port(), controller.get_m_adm_input_port())
    builder.Connect(state, platform.plant_state)
    for admittance_output, platform_input in (
        (admittance.get_r_des_output_port(), platform.r_des),
        (admittance.get_rd_des_output_port(), platform.rd_des),
        (admittance.get_rdd_des_output_port(), platform.rdd_des),
    ):
        if platform_input is not None:  # the lag platform reads rd_des only
            builder.Connect(admittance_output, platform_input)
    if platform.tau_q is not None:
        builder.Connect(upper_force, platform.tau_q)
    builder.Connect(platform.f_r, generalized_force.get_input_port(0))
    builder.Connect(upper_force, generalized_force.get_input_port(1))
    builder.Connect(
        generalized_force.get_output_port(0),
        plant.get_applied_generalized_force_input_port(),
    )
    return ClosedLoopSystems(
        plant=plant,
        scene_graph=scene_graph,
        admittance=admittance,
        controller=controller,
        platform=platform,
        robot=robot,
        tau_q=tau_q,
        tau_comp=tau_comp,
        robot_plants=robot_plants,
        holds=holds,
    )


@dataclasses.dataclass
class PlatformPorts:
    """The ports every platform model offers the closed loop (DESIGN 3)."""

    kind: str
    system: object  # IdealPlatform, LagPlatform, or the type (1,2) Type12PlatformPorts
    plant_state: object
    r_des: object  # None where the platform does not read it
    rd_des: object
    rdd_des: object
    f_r: object
    tau_q: object = None  # the ideal platform needs the upper body's force
    external_forces: object = None  # ... and any push on the plant


def _add_platform(builder, scenario, robot_plants, plant):
    kind = scenario.platform.kind
    if kind == "ideal":
        ideal = builder.AddNamedSystem(
            "ideal_platform", IdealPlatform(robot_plants, scenario.platform.ideal)
        )
        return PlatformPorts(
            kind=kind,
            system=ideal,
            plant_state=ideal.get_state_input_port(),
            r_des=ideal.get_r_des_input_port(),
            rd_des=ideal.get_rd_des_input_port(),
            rdd_des=ideal.get_rdd_des_input_port(),
            f_r=ideal.get_f_r_output_port(),
            tau_q=ideal.get_tau_q_input_port(),
            external_forces=ideal.get_external_forces_input_port(),
        )
    if kind == "lag":
        lag = builder.AddNamedSystem("lag_platform", LagPlatform(robot_plants, scenario.platform.lag))
        return PlatformPorts(
            kind=kind,
            system=lag,
            plant_state=lag.get_state_input_port(),
            r_des=None,
            rd_des=lag.get_rd_des_input_port(),
            rdd_des=None,
            f_r=lag.get_f_r_output_port(),
            tau_q=lag.get_tau_q_input_port(),
            external_forces=lag.get_external_forces_input_port(),
        )
    base = scenario.robot.base_joints
    if len(base) != 1 or not isinstance(plant.GetJointByName(base[0]), PlanarJoint):
        raise ConfigError(
            f"platform.kind 'type12' needs a planar base: robot.base_joints must be one "
            f"PlanarJoint, got {base!r}"
        )
    wheels = add_type12_platform(builder, config=scenario.platform.type12, plant=plant)
    return PlatformPorts(
        kind=kind,
        system=wheels,
        plant_state=wheels.plant_state,
        r_des=wheels.r_des,
        rd_des=wheels.rd_des,
        rdd_des=wheels.rdd_des,
        f_r=wheels.f_r,
    )


def _upper_body_force(builder, robot, tau_q, state):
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


# The platform models whose closed loop Linearize handles (DESIGN 3).
LINEARIZABLE_PLATFORMS = ("ideal", "lag")
# Largest |xdot| accepted as "at rest" (units of the state derivatives).
EQUILIBRIUM_TOLERANCE = 1e-9


def settle_to_equilibrium(loop, context):
    """Moves the positions (r_des with r) to where the closed loop is at rest.

    The nominal posture is one when the controller balances gravity exactly and
    every null-space task is satisfied there; a coupled passive joint that sags
    under gravity, or a manipulability gradient, moves it a little. A least-squares
    solve on the time derivatives finds the nearest rest state.
    """
    derivatives = loop.diagram.EvalTimeDerivatives(context).CopyToVector()
    if np.abs(derivatives).max() <= EQUILIBRIUM_TOLERANCE:
        return context
    plant, nr = loop.plant, loop.robot.num_base
    plant_context = plant.GetMyMutableContextFromRoot(context)
    admittance_context = loop.admittance.GetMyMutableContextFromRoot(context)
    start = plant.GetPositions(plant_context).copy()

    def set_positions(q):
        plant.SetPositionsAndVelocities(plant_context, np.concatenate([q, np.zeros(q.size)]))
        admittance_context.SetContinuousState(np.concatenate([q[:nr], np.zeros(nr)]))

    def residual(q):
        set_positions(q)
        return loop.diagram.EvalTimeDerivatives(context).CopyToVector()

    solution = scipy.optimize.least_squares(residual, start, xtol=1e-14, ftol=1e-14, gtol=1e-14)
    set_positions(solution.x)
    remaining = np.abs(residual(solution.x)).max()
    if not np.isfinite(remaining) or remaining > 1e3 * EQUILIBRIUM_TOLERANCE:
        raise ConfigError(
            f"robot.posture: no rest state of the closed loop near the nominal posture "
            f"(largest |xdot| {remaining:.2e})"
        )
    return context


def build_closed_loop(scenario):
    """A fresh continuous-time closed-loop Diagram of the scenario (Fig. 5 structure).

    The controller and the platform model hold their own copy of the robot plant,
    so the Diagram converts to AutoDiffXd and ``Linearize`` works on it.
    """
    if scenario.platform.kind not in LINEARIZABLE_PLATFORMS:
        raise ConfigError(
            f"platform.kind {scenario.platform.kind!r} is simulated only; the stability "
            "study linearizes the loop with the ideal or the lag platform"
        )
    builder = DiagramBuilder()
    systems = add_closed_loop(builder, scenario=scenario)
    diagram = builder.Build()
    diagram.set_name("whole_body_impedance_closed_loop")
    return ClosedLoop(diagram=diagram, systems=systems)
