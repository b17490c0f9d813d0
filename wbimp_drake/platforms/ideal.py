"""The ideal platform of Sect. 3.1 (rd = rd_des), made exact inside MultibodyPlant."""

import dataclasses

import numpy as np

from pydrake.common.value import AbstractValue
from pydrake.multibody.plant import ExternallyAppliedSpatialForce_
from pydrake.systems.framework import BasicVector_, LeafSystem_
from pydrake.systems.scalar_conversion import TemplateSystem

from wbimp_drake.platforms.base_force import base_force_for_acceleration
from wbimp_drake.common.validation import require_positive


@dataclasses.dataclass
class IdealPlatformConfig:
    """Gains of the base tracking error e = r - r_des, which obeys e'' + kd e' + kp e = 0.

    The defaults put its poles at -10 and -40 (1/s), apart from the paper's poles.

    Attributes:
        kp: stiffness of the tracking error (1/s^2).
        kd: damping of the tracking error (1/s).
    """

    kp: float = 400.0
    kd: float = 50.0

    def validate(self):
        require_positive(self.kp, "platform.kp")
        require_positive(self.kd, "platform.kd")

    def tracking_poles(self):
        """The two roots of s^2 + kd s + kp."""
        return np.roots([1.0, self.kd, self.kp])


@TemplateSystem.define("IdealPlatform_")
def IdealPlatform_(T):
    class Impl(LeafSystem_[T]):
        """Chooses the base force that makes the plant's base follow the admittance.

        With h = C v - tau_g the plant's bias and gravity terms, the base force

            f_r = h_r + M_rr a + M_rq qdd,
            qdd = M_qq^-1 (tau_q - h_q - M_qr a),
            a   = rdd_des + kd (rd_des - rd) + kp (r_des - r),

        gives the plant's own forward dynamics rdd = a exactly, whatever force tau_q
        acts on the plant's upper-body coordinates (joint torques plus any coupling
        mechanism). This realizes the paper's assumption rd = rd_des
        (Sect. 3.1) with a tracking error whose poles stay apart from the rest.
        External forces on the plant (a push at the TCP) enter h when they are
        wired to ``external_forces`` too, as the real platform's high-gain loops
        reject them.

        .. pydrake_system::

            name: IdealPlatform
            input_ports:
            - state
            - tau_q
            - r_des
            - rd_des
            - rdd_des
            - external_forces (optional)
            output_ports:
            - f_r

        ``external_forces`` is the list of ExternallyAppliedSpatialForce that the
        plant also receives; unconnected, there are none.

        Numeric parameters: kp, kd.

        Args:
            robot_plants: the system's own copy of the robot (RobotPlants).
            config: IdealPlatformConfig.
        """

        def _construct(self, robot_plants, config, converter=None):
            LeafSystem_[T].__init__(self, converter=converter)
            config.validate()
            self._robot_plants = robot_plants
            self._config = config
            model = robot_plants.model
            self._plant = robot_plants.plant_for(T)
            self._plant_context = robot_plants.context_for(T, "ideal_platform")
            self._nr = model.num_base
            self._npos = model.num_positions
            self._gains_index = self.DeclareNumericParameter(
                BasicVector_[T]([config.kp, config.kd])
            )
            self._state = self.DeclareVectorInputPort("state", model.num_states)
            self._tau_q = self.DeclareVectorInputPort("tau_q", model.num_plant_upper)
            self._r_des = self.DeclareVectorInputPort("r_des", self._nr)
            self._rd_des = self.DeclareVectorInputPort("rd_des", self._nr)
            self._rdd_des = self.DeclareVectorInputPort("rdd_des", self._nr)
            self._external_forces = self.DeclareAbstractInputPort(
                "external_forces", AbstractValue.Make([ExternallyAppliedSpatialForce_[T]()])
            )
            self._f_r = self.DeclareVectorOutputPort(
                "f_r",
                self._nr,
                self._calc_f_r,
                prerequisites_of_calc={
                    self.all_input_ports_ticket(),
                    self.all_parameters_ticket(),
                },
            )

        def _construct_copy(self, other, converter=None):
            Impl._construct(self, other._robot_plants, other._config, converter=converter)

        def get_state_input_port(self):
            return self._state

        def get_tau_q_input_port(self):
            return self._tau_q

        def get_r_des_input_port(self):
            return self._r_des

        def get_rd_des_input_port(self):
            return self._rd_des

        def get_rdd_des_input_port(self):
            return self._rdd_des

        def get_external_forces_input_port(self):
            return self._external_forces

        def get_f_r_output_port(self):
            return self._f_r

        def _calc_f_r(self, context, output):
            nr, npos = self._nr, self._npos
            x = self._state.Eval(context)
            kp, kd = context.get_numeric_parameter(self._gains_index).CopyToVector()
            r, rd = x[:nr], x[npos : npos + nr]
            a = (
                self._rdd_des.Eval(context)
                + kd * (self._rd_des.Eval(context) - rd)
                + kp * (self._r_des.Eval(context) - r)
            )
            forces = []
            if self._external_forces.HasValue(context):
                forces = self._external_forces.Eval(context)
            output.SetFromVector(
                base_force_for_acceleration(
                    self._plant, self._plant_context, nr, x, a, self._tau_q.Eval(context), forces
                )
            )

    return Impl


IdealPlatform = IdealPlatform_[None]
