"""The whole-body impedance for the fast simulation: float only, one fused output.

The law is control/impedance_law.py's, called as WholeBodyImpedanceController calls
it (``plant_terms``, then ``evaluate_step``), with ``commands_kernel`` for its
``step_terms`` and ``upper_body_torque``: one compiled call per step. What differs is
the shell around it. The simulation samples the controller once per control period, so every input
port, output port, hold and crossing into Python or numba costs per step: this
system has one output, (tau_virt, tau_q, tau_comp), for one zero-order hold and a
Demultiplexer, reads the admittance's whole output (r_des, rd_des, rdd_des), and
loads one plant context per step where another system gives it M, C v and tau_g.
Linearize and the pole maps keep the scalar-convertible WholeBodyImpedanceController.
"""

from __future__ import annotations

import numpy as np

from pydrake.common.value import AbstractValue
from pydrake.systems.framework import Context, InputPort, LeafSystem, OutputPort, ValueProducer

from wbimp_drake.common.scalars import float_values
from wbimp_drake.common.validation import require_positive_vector
from wbimp_drake.control import impedance_law as law
from wbimp_drake.control.impedance_config import ImpedanceConfig, ImpedanceLawSetup
from wbimp_drake.control.impedance_law import RigidBodyTerms
from wbimp_drake.control.impedance_numerics import COMMANDS_KERNEL, Gains
from wbimp_drake.control.self_collision import check_capsule_bodies
from wbimp_drake.robot.model import RobotPlants


class FastImpedanceController(LeafSystem):
    """WholeBodyImpedanceController's outputs at fixed gains, fused into one vector.

    .. pydrake_system::

        name: FastImpedanceController
        input_ports:
        - state
        - admittance
        - tcp_des
        - rigid_body_terms (optional)
        output_ports:
        - commands

    ``state`` is the plant state, ``admittance`` (r_des, rd_des, rdd_des) of the
    admittance, ``tcp_des`` the desired TCP pose (p_WT in m, quaternion w x y z).
    ``commands`` is (tau_virt (n_r), tau_q (n_q), tau_comp (n_q)), each as the
    WholeBodyImpedanceController output of that name; ``split`` gives the sizes.
    ``rigid_body_terms``: M, C v and tau_g of the plant at ``state`` (a
    control.impedance_law.RigidBodyTerms) from a system that has them already;
    unconnected, the controller asks its own plant.

    Args:
        robot_plants: the controller's own copy of the robot (RobotPlants).
        config: ImpedanceConfig; its gains are fixed here.
        m_adm: the admittance inertia's diagonal (n_r), for Mbar of eq. (20).
        merged: whether the plant evaluations run on robot_plants.merged_plant (the
            same quantities to rounding, sooner) rather than its float_plant; the
            manipulability gradient's central differences, which magnify rounding a
            millionfold, stay on float_plant.
    """

    def __init__(self, robot_plants: RobotPlants, config: ImpedanceConfig, m_adm: np.ndarray,
                 merged: bool = False):
        super().__init__()
        model = robot_plants.model
        config.validate(num_upper=model.num_upper)
        self._setup = ImpedanceLawSetup.from_config(model, config)
        self._plant = robot_plants.merged_plant if merged else robot_plants.float_plant
        self._tcp = self._plant.GetFrameByName(model.tcp_frame)
        check_capsule_bodies(self._plant, self._setup.collision)
        self._gradient_plant = robot_plants.float_plant
        self._gradient_tcp = self._gradient_plant.GetFrameByName(model.tcp_frame)
        self._nr, self._nq, self._npos = model.num_base, model.num_upper, model.num_positions
        stiffness = np.asarray(config.stiffness, dtype=float)
        self._gains = Gains(stiffness, float_values(stiffness),
                            np.asarray(config.joint_damping, dtype=float),
                            require_positive_vector(m_adm, "admittance.mass", size=self._nr))
        self._weight = 1.0 if config.compensation else 0.0
        self._state = self.DeclareVectorInputPort("state", model.num_states)
        self._admittance = self.DeclareVectorInputPort("admittance", 3 * self._nr)
        self._tcp_des = self.DeclareVectorInputPort("tcp_des", 7)
        self._rigid_body_terms = self.DeclareAbstractInputPort(
            "rigid_body_terms", AbstractValue.Make(object()))
        # Plant contexts at (q, v), at (q, v without base velocities) and for the
        # manipulability gradient's shifted positions, in this system's Context.
        self._plant_contexts = self.DeclareCacheEntry(
            description="plant contexts",
            value_producer=ValueProducer(
                allocate=lambda: AbstractValue.Make(self.create_plant_contexts()),
                calc=self._calc_plant_contexts,
            ),
            prerequisites_of_calc={self._state.ticket()},
        )
        self._commands = self.DeclareVectorOutputPort(
            "commands", self._nr + 2 * self._nq, self._calc_commands,
            prerequisites_of_calc={self.all_input_ports_ticket()},
        )

    def split(self) -> list[int]:
        """The sizes of (tau_virt, tau_q, tau_comp) in ``commands``."""
        return [self._nr, self._nq, self._nq]

    def get_state_input_port(self) -> InputPort:
        return self._state

    def get_admittance_input_port(self) -> InputPort:
        return self._admittance

    def get_tcp_des_input_port(self) -> InputPort:
        return self._tcp_des

    def get_rigid_body_terms_input_port(self) -> InputPort:
        return self._rigid_body_terms

    def get_commands_output_port(self) -> OutputPort:
        return self._commands

    def create_plant_contexts(self) -> list[Context]:
        """The three plant contexts ``commands`` reads (``load_state`` sets them)."""
        return [self._plant.CreateDefaultContext(), self._plant.CreateDefaultContext(),
                self._gradient_plant.CreateDefaultContext()]

    def load_state(self, contexts: list[Context], x: np.ndarray, with_velocities: bool = True) -> None:
        """Sets the plant contexts of ``commands``: the second at x without base
        velocities and, ``with_velocities``, the first at x (``commands`` reads it only
        without rigid_body_terms)."""
        if with_velocities:
            self._plant.SetPositionsAndVelocities(contexts[0], x)
        self._plant.SetPositionsAndVelocities(
            contexts[1], law.state_without_base_velocity(x, self._npos, self._nr)
        )

    def _calc_plant_contexts(self, context, value):
        self.load_state(value.get_mutable_value(), self._state.Eval(context),
                        with_velocities=not self._rigid_body_terms.HasValue(context))

    def commands(self, contexts: list[Context], x: np.ndarray, rdd_des: np.ndarray,
                 pose_des: np.ndarray, terms: RigidBodyTerms | None = None) -> np.ndarray:
        """(tau_virt, tau_q, tau_comp) at the plant state x, as one vector.

        ``contexts``: ``create_plant_contexts``', loaded with x by ``load_state``.
        ``terms``: the plant's RigidBodyTerms at x, if known.
        """
        context, without_base, scratch = contexts
        plant_terms = law.plant_terms(self._plant, context, without_base, self._tcp, terms,
                                      collision=self._setup.collision)

        def gradient() -> np.ndarray:
            return law.manipulability_gradient(
                self._gradient_plant, scratch, x[: self._npos], self._gradient_tcp, self._setup)

        return law.evaluate_step(COMMANDS_KERNEL(True), gradient, plant_terms, x, pose_des,
                                 self._gains, self._setup, rdd_des, self._weight)

    def _calc_commands(self, context, output):
        rdd_des = self._admittance.Eval(context)[2 * self._nr :]
        terms = None
        if self._rigid_body_terms.HasValue(context):
            terms = self._rigid_body_terms.Eval(context)
        output.SetFromVector(self.commands(
            self._plant_contexts.Eval(context), self._state.Eval(context), rdd_des,
            self._tcp_des.Eval(context), terms,
        ))

