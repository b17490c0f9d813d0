"""Mechanically coupled passive joints, realized as a stiff spring-damper in the plant."""

import numpy as np

from pydrake.systems.framework import LeafSystem_
from pydrake.systems.scalar_conversion import TemplateSystem


@TemplateSystem.define("JointCouplings_")
def JointCouplings_(T):
    class Impl(LeafSystem_[T]):
        """The mechanism's force for couplings q_j = sum(ratio_i q_i) (RobotConfig.couplings).

        For the coupling error phi = q_j - sum(ratio_i q_i), the generalized force
        -(k phi + d phi') dphi/dq acts on the passive joint and its leaders, like a
        stiff linkage. It is smooth and state-only, so the closed loop stays
        continuous and linearizable (Drake's coupler constraint needs a discrete
        SAP plant, which does not linearize).

        .. pydrake_system::

            name: JointCouplings
            input_ports:
            - state
            output_ports:
            - generalized_force

        ``generalized_force`` covers the plant's upper-body coordinates (all but
        the base).

        Args:
            robot: the RobotModel (sizes and the coupling matrix).
        """

        def _construct(self, robot, converter=None):
            LeafSystem_[T].__init__(self, converter=converter)
            self._robot = robot
            nv, nr = robot.num_velocities, robot.num_base
            # Rows: dphi/dq of each coupling over the plant coordinates.
            dependent = [i for i in range(nv) if i not in set(robot.independent)]
            gradients = np.zeros((len(dependent), nv))
            for row, index in enumerate(dependent):
                gradients[row, index] = 1.0
                gradients[row, robot.independent] = -robot.coupling_matrix[index]
            self._gradients = gradients
            couplings = robot.config.couplings
            self._stiffness = np.array([c.stiffness for c in couplings], dtype=float)
            self._damping = np.array([c.damping for c in couplings], dtype=float)
            self._nr, self._npos = nr, robot.num_positions
            self._state = self.DeclareVectorInputPort("state", robot.num_states)
            self.DeclareVectorOutputPort(
                "generalized_force",
                nv - nr,
                self._calc,
                prerequisites_of_calc={self.input_port_ticket(self._state.get_index())},
            )

        def _construct_copy(self, other, converter=None):
            Impl._construct(self, other._robot, converter=converter)

        def get_state_input_port(self):
            return self._state

        def coupling_error(self, x):
            """phi for a plant state x."""
            return self._gradients @ x[: self._npos]

        def _calc(self, context, output):
            x = self._state.Eval(context)
            phi = self._gradients @ x[: self._npos]
            phi_dot = self._gradients @ x[self._npos :]
            force = -self._gradients.T @ (self._stiffness * phi + self._damping * phi_dot)
            output.SetFromVector(force[self._nr :])

    return Impl


JointCouplings = JointCouplings_[None]


def active_torque_map(robot):
    """E: upper-body torques on the controlled joints -> the plant's upper coordinates."""
    nr = robot.num_base
    E = np.zeros((robot.num_plant_upper, robot.num_upper))
    E[robot.independent[nr:] - nr, np.arange(robot.num_upper)] = 1.0
    return E
