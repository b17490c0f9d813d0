"""The whole-body impedance for the fast simulation: float only, one fused output.

The law is control/impedance_law.py's, called here as WholeBodyImpedanceController
calls it; what differs is the shell around it. The simulation samples the controller
once per control period, so every input port, output port and hold between it and
the rest costs per step: this system has one output, (tau_virt, tau_q, tau_comp),
for one zero-order hold and a Demultiplexer, and reads the admittance's whole output
(r_des, rd_des, rdd_des). Linearize and the pole maps keep the scalar-convertible
WholeBodyImpedanceController.
"""

import numpy as np

from pydrake.common.value import AbstractValue
from pydrake.systems.framework import LeafSystem, ValueProducer

from wbimp_drake.common.jit import FloatKernel
from wbimp_drake.control import impedance_law as law
from wbimp_drake.control.impedance_config import ImpedanceLawSetup
from wbimp_drake.common.validation import require_positive_vector


# The law's manipulability test, compiled from its source like the law's torques.
MANIPULABILITY_SHORTFALL = FloatKernel(law.manipulability_shortfall)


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
    platforms.prescribed_base.RigidBodyTerms) from a system that has them already;
    unconnected, the controller asks its own plant.

    Args:
        robot_plants: the controller's own copy of the robot (RobotPlants).
        config: ImpedanceConfig; its gains are fixed here.
        m_adm: the admittance inertia's diagonal (n_r), for Mbar of eq. (20).
    """

    def __init__(self, robot_plants, config, m_adm):
        super().__init__()
        model = robot_plants.model
        config.validate(num_upper=model.num_upper)
        self._setup = ImpedanceLawSetup.from_config(model, config)
        self._plant = robot_plants.float_plant
        self._tcp = self._plant.GetFrameByName(model.tcp_frame)
        self._nr, self._nq, self._npos = model.num_base, model.num_upper, model.num_positions
        self._stiffness = np.asarray(config.stiffness, dtype=float)
        self._joint_damping = np.asarray(config.joint_damping, dtype=float)
        self._weight = 1.0 if config.compensation else 0.0
        self._m_adm = require_positive_vector(m_adm, "admittance.mass", size=self._nr)
        self._state = self.DeclareVectorInputPort("state", model.num_states)
        self._admittance = self.DeclareVectorInputPort("admittance", 3 * self._nr)
        self._tcp_des = self.DeclareVectorInputPort("tcp_des", 7)
        self._rigid_body_terms = self.DeclareAbstractInputPort(
            "rigid_body_terms", AbstractValue.Make(object()))
        # Plant contexts at (q, v), at (q, v without base velocities) and for the
        # manipulability gradient's shifted positions: cache entries (STYLE.md).
        self._plant_contexts = self.DeclareCacheEntry(
            description="plant contexts",
            value_producer=ValueProducer(
                allocate=lambda: AbstractValue.Make([self._plant.CreateDefaultContext() for _ in range(3)]),
                calc=self._calc_plant_contexts,
            ),
            prerequisites_of_calc={self._state.ticket()},
        )
        self._commands = self.DeclareVectorOutputPort(
            "commands", self._nr + 2 * self._nq, self._calc_commands,
            prerequisites_of_calc={self.all_input_ports_ticket()},
        )

    def split(self):
        """The sizes of (tau_virt, tau_q, tau_comp) in ``commands``."""
        return [self._nr, self._nq, self._nq]

    def get_state_input_port(self):
        return self._state

    def get_admittance_input_port(self):
        return self._admittance

    def get_tcp_des_input_port(self):
        return self._tcp_des

    def get_rigid_body_terms_input_port(self):
        return self._rigid_body_terms

    def get_commands_output_port(self):
        return self._commands

    def load_state(self, contexts, x):
        """Sets the plant contexts (at x, at x without base velocities) of ``commands``."""
        self._plant.SetPositionsAndVelocities(contexts[0], x)
        self._plant.SetPositionsAndVelocities(
            contexts[1], law.state_without_base_velocity(x, self._npos, self._nr)
        )

    def _calc_plant_contexts(self, context, value):
        self.load_state(value.get_mutable_value(), self._state.Eval(context))

    def commands(self, contexts, x, rdd_des, pose_des, terms=None):
        """(tau_virt, tau_q, tau_comp) at the plant state x, as one vector.

        ``contexts``: three plant contexts, the first two loaded with x by
        ``load_state``. ``terms``: the plant's RigidBodyTerms at x, if known.
        """
        setup, plant, nr = self._setup, self._plant, self._nr
        context, without_base, scratch = contexts
        if terms is None:
            robot = law.evaluate_robot(plant, context, self._tcp, setup)
            coupling, gravity = law.coupling_and_gravity(plant, context, without_base, setup)
        else:
            robot, coupling, gravity = robot_at_state(plant, context, without_base, self._tcp, setup, terms)
        y, yd = x[: self._npos][setup.independent], x[self._npos :][setup.independent]
        shortfall, gradient = 0.0, None
        if setup.manipulability_gain > 0:
            shortfall = MANIPULABILITY_SHORTFALL(True)(
                robot.J, setup.arm, setup.manipulability_threshold
            )
            if shortfall > 0:
                gradient = law.manipulability_gradient(
                    plant, scratch, x[: self._npos], self._tcp, setup
                )
        tau, _ = law.whole_body_torque(
            robot, y, yd, pose_des, self._stiffness, self._joint_damping, self._m_adm, setup,
            shortfall, gradient, compiled=True,
        )
        tau_q, compensation = law.UPPER_BODY_TORQUE(True)(
            tau, robot.M, rdd_des, coupling, self._weight, gravity, nr, setup.torque_limits,
            setup.limited,
        )
        return np.concatenate([tau[:nr], tau_q, compensation])

    def _calc_commands(self, context, output):
        rdd_des = self._admittance.Eval(context)[2 * self._nr :]
        terms = None
        if self._rigid_body_terms.HasValue(context):
            terms = self._rigid_body_terms.Eval(context)
        output.SetFromVector(self.commands(
            self._plant_contexts.Eval(context), self._state.Eval(context), rdd_des,
            self._tcp_des.Eval(context), terms,
        ))


def robot_at_state(plant, plant_context, context_without_base, tcp, setup, terms):
    """law.evaluate_robot and law.coupling_and_gravity with M, C v and tau_g given.

    The same arithmetic on the same plant quantities (tests/test_fast_simulation.py
    holds them equal); only the bias term without base velocities is the plant's.
    Returns (RobotAtState, C_qr rd, g_q).
    """
    p_WT, R_WT, quaternion = law.tcp_pose(plant, plant_context, tcp)
    J = law.plant_tcp_jacobian(plant, plant_context, tcp) @ setup.S
    M = setup.S.T @ terms.M @ setup.S if setup.has_couplings else terms.M
    S_T, nr = setup.S.T, setup.nr
    coriolis = (S_T @ terms.Cv)[nr:]
    coriolis_qq = (S_T @ plant.CalcBiasTerm(context_without_base))[nr:]
    gravity = -(S_T @ terms.g)[nr:]
    # The layouts of law.evaluate_robot's (writable, C order): one compiled specialization.
    robot = law.RobotAtState(p_WT=np.array(p_WT), R_WT=np.ascontiguousarray(R_WT), quaternion=quaternion,
                             J=np.ascontiguousarray(J), M=np.ascontiguousarray(M))
    return robot, coriolis - coriolis_qq, gravity
