"""The admittance and the impedance controller as sections of the closed loop.

``add_admittance`` and ``add_impedance_controller`` each add one section and return
its named ports; ``fast`` chooses the section's float-only variant (the admittance
as a Drake LinearSystem, the fused controller of control/fast_controller.py behind
one hold), equal to the scalar-convertible one to rounding.
"""

import dataclasses
import typing

import numpy as np
import numpy.typing as npt

from pydrake.systems.framework import Diagram, DiagramBuilder, InputPort, OutputPort, System
from pydrake.systems.primitives import Demultiplexer, LinearSystem, Multiplexer, ZeroOrderHold

from wbimp_drake.control.admittance import AdmittanceConfig, AdmittanceSystem, validate_admittance
from wbimp_drake.control.fast_controller import FastImpedanceController
from wbimp_drake.control.impedance import WholeBodyImpedanceController, pose_vector
from wbimp_drake.control.impedance_config import ImpedanceConfig
from wbimp_drake.robot.model import RobotPlants


@dataclasses.dataclass(frozen=True)
class AdmittancePorts:
    """The admittance section's ports.

    Attributes:
        system: the admittance (AdmittanceSystem, or the float-only variant's system).
        tau_virt: its force input.
        outputs: by loop signal: "r_des", "rd_des", "rdd_des", "references" (the
            three stacked, float-only variant) and "m_adm" (the Drake variant).
        tau_ext: the external force input (the Drake variant's), or None.
    """

    system: System
    tau_virt: InputPort
    outputs: typing.Mapping[str, OutputPort]
    tau_ext: typing.Optional[InputPort] = None


@dataclasses.dataclass(frozen=True)
class ControllerPorts:
    """The impedance controller section's ports (after any sampling).

    Attributes:
        system: the controller.
        inputs: by loop signal: "state", "tcp_des", and "rdd_des" and "m_adm" (Drake
            variant) or "references" and "rigid_body_terms" (float-only variant).
        tau_virt, tau_q, tau_comp: its outputs, held when sampled.
        tcp_start: the desired TCP pose it holds at rest (7-vector), where the TCP
            command starts.
        holds: the zero-order holds, each to start at its input (simulate()).
    """

    system: System
    inputs: typing.Mapping[str, InputPort]
    tau_virt: OutputPort
    tau_q: OutputPort
    tau_comp: OutputPort
    tcp_start: np.ndarray
    holds: tuple[System, ...] = ()


def nominal_tcp_pose(robot_plants: RobotPlants) -> np.ndarray:
    """The TCP pose at the robot's nominal posture, as the controller's tcp_des."""
    plant = robot_plants.float_plant
    context = plant.CreateDefaultContext()
    plant.SetPositions(context, robot_plants.model.posture)
    return pose_vector(plant.GetFrameByName(robot_plants.model.tcp_frame).CalcPoseInWorld(context))


def admittance_system(mass: npt.ArrayLike, damping: npt.ArrayLike,
                      initial_position: npt.ArrayLike) -> LinearSystem:
    """M rdd + D rd = tau_virt as a LinearSystem with state (r_des, rd_des) and output
    (r_des, rd_des, rdd_des), starting at rest at ``initial_position``."""
    mass, damping, _ = validate_admittance(mass, damping)
    n = mass.size
    zero, eye = np.zeros((n, n)), np.eye(n)
    rate, gain = np.diag(-damping / mass), np.diag(1.0 / mass)
    system = LinearSystem(
        A=np.block([[zero, eye], [zero, rate]]),
        B=np.vstack([zero, gain]),
        C=np.block([[eye, zero], [zero, eye], [zero, rate]]),
        D=np.vstack([zero, zero, gain]),
    )
    system.configure_default_state(np.concatenate([initial_position, np.zeros(n)]))
    return system


def saturated_admittance(config: AdmittanceConfig, initial_position: npt.ArrayLike) -> Diagram:
    """The AdmittanceSystem with its force limit, as a Diagram with the
    LinearSystem's ports: input tau_virt, output (r_des, rd_des, rdd_des)."""
    builder = DiagramBuilder()
    admittance = builder.AddNamedSystem("admittance", AdmittanceSystem(
        config.mass, config.damping, config.max_force, initial_position=initial_position))
    n = admittance.num_axes()
    joined = builder.AddNamedSystem("references", Multiplexer([n, n, n]))
    outputs = (admittance.get_r_des_output_port(), admittance.get_rd_des_output_port(),
               admittance.get_rdd_des_output_port())
    for index, port in enumerate(outputs):
        builder.Connect(port, joined.get_input_port(index))
    builder.ExportInput(admittance.get_tau_virt_input_port(), "tau_virt")
    builder.ExportOutput(joined.get_output_port(0), "references")
    diagram = builder.Build()
    diagram.set_name("saturated_admittance")
    return diagram


def add_admittance(builder: DiagramBuilder, *, config: AdmittanceConfig, initial_position: np.ndarray,
                   fast: bool = False) -> AdmittancePorts:
    """Adds the admittance (3) named "admittance", at rest at ``initial_position``.

    ``fast``: a LinearSystem (with a force limit, saturated_admittance's Diagram)
    whose one output is split for the loop signals r_des, rd_des, rdd_des.
    """
    config.validate(num_axes=len(initial_position))
    if not fast:
        system = builder.AddNamedSystem("admittance", AdmittanceSystem(
            mass=config.mass, damping=config.damping, max_force=config.max_force,
            initial_position=initial_position))
        outputs = {"r_des": system.get_r_des_output_port(), "rd_des": system.get_rd_des_output_port(),
                   "rdd_des": system.get_rdd_des_output_port(), "m_adm": system.get_m_adm_output_port()}
        return AdmittancePorts(system, system.get_tau_virt_input_port(), outputs,
                               system.get_tau_ext_input_port())
    if config.max_force:
        system = saturated_admittance(config, initial_position)
    else:
        system = admittance_system(config.mass, config.damping, initial_position)
    system = builder.AddNamedSystem("admittance", system)
    nr = len(initial_position)
    split = builder.AddNamedSystem("admittance_split", Demultiplexer([nr, nr, nr]))
    builder.Connect(system.get_output_port(), split.get_input_port())
    outputs = {"references": system.get_output_port()}
    outputs.update({name: split.get_output_port(i) for i, name in enumerate(("r_des", "rd_des", "rdd_des"))})
    return AdmittancePorts(system, system.get_input_port(), outputs)


def controller_fast_unsupported(config: ImpedanceConfig, control_period: float) -> typing.Optional[str]:
    """None if the controller's float-only variant applies, else why not."""
    if control_period <= 0:
        return "the fast path samples the controller (simulation.control_period > 0)"
    if config.model_error.is_active():
        return "impedance.model_error (the fast controller shares the true plant's terms)"
    return None


def add_impedance_controller(builder: DiagramBuilder, *, config: ImpedanceConfig,
                             robot_plants: RobotPlants, m_adm: npt.ArrayLike, control_period: float = 0.0,
                             fast: bool = False, shares_terms: bool = False) -> ControllerPorts:
    """Adds the whole-body impedance controller (11)-(17) named "impedance".

    Args:
        robot_plants: the true robot's RobotPlants; the controller's model is its
            own copy, with impedance.model_error if that is active.
        m_adm: the admittance inertia's diagonal (for the float-only variant).
        control_period: 0 for the continuous controller that ``Linearize`` needs; a
            period (s) samples the outputs through zero-order holds, as on the robot.
        fast: the fused float-only controller behind one hold (control_period > 0).
        shares_terms: (fast) its rigid_body_terms input will be the body's, whose
            plant evaluations run on the merged plant: so do the controller's.
    """
    config.validate(num_upper=robot_plants.model.num_upper)
    if fast:
        return _add_fast_controller(builder, config, robot_plants, m_adm, control_period, shares_terms)
    # The controller's model may differ from the true robot (impedance.model_error).
    if config.model_error.validate().is_active():
        robot_plants = RobotPlants(robot_plants.config, config.model_error)
    system = builder.AddNamedSystem("impedance", WholeBodyImpedanceController(robot_plants, config))
    inputs = {"state": system.get_state_input_port(), "tcp_des": system.get_tcp_des_input_port(),
              "rdd_des": system.get_rdd_des_input_port(), "m_adm": system.get_m_adm_input_port()}
    outputs = [system.get_tau_virt_output_port(), system.get_tau_q_output_port(),
               system.get_tau_comp_output_port()]
    holds = ()
    if control_period > 0:
        # tau_comp, the held tau_q's compensation part, held alike: a logger then
        # reads it without re-evaluating the controller between its samples.
        holds = tuple(builder.AddNamedSystem(f"{name}_hold", ZeroOrderHold(control_period, port.size()))
                      for name, port in zip(("tau_virt", "tau_q", "tau_comp"), outputs))
        for hold, port in zip(holds, outputs):
            builder.Connect(port, hold.get_input_port())
        outputs = [hold.get_output_port() for hold in holds]
    return ControllerPorts(system, inputs, *outputs, tcp_start=system.default_tcp_des(), holds=holds)


def _add_fast_controller(builder, config, robot_plants, m_adm, control_period, shares_terms):
    system = builder.AddNamedSystem("impedance", FastImpedanceController(
        robot_plants, config, m_adm, merged=shares_terms))
    hold = builder.AddNamedSystem("commands_hold", ZeroOrderHold(
        control_period, system.get_commands_output_port().size()))
    commands = builder.AddNamedSystem("commands_split", Demultiplexer(system.split()))
    builder.Connect(system.get_commands_output_port(), hold.get_input_port())
    builder.Connect(hold.get_output_port(), commands.get_input_port())
    inputs = {"state": system.get_state_input_port(), "tcp_des": system.get_tcp_des_input_port(),
              "references": system.get_admittance_input_port()}
    if shares_terms:
        inputs["rigid_body_terms"] = system.get_rigid_body_terms_input_port()
    # The one hold, twice: simulate() starts each hold at its input, and the second
    # pass gives tau_q the rdd_des of the first pass's tau_virt, as the three holds
    # of the scalar-convertible loop are started one after the other.
    return ControllerPorts(system, inputs, *(commands.get_output_port(i) for i in range(3)),
                           tcp_start=nominal_tcp_pose(robot_plants), holds=(hold, hold))
