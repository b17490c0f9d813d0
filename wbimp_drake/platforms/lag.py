"""The lag platform of DESIGN 3.2: the base velocity follows rd_des through a low-pass."""

import dataclasses

import numpy as np

from pydrake.common.value import AbstractValue
from pydrake.multibody.plant import ExternallyAppliedSpatialForce_
from pydrake.systems.framework import BasicVector_, LeafSystem_
from pydrake.systems.scalar_conversion import TemplateSystem

from wbimp_drake.platforms.base_force import base_force_for_acceleration
from wbimp_drake.common.errors import ConfigError
from wbimp_drake.common.validation import require_positive


@dataclasses.dataclass
class LagPlatformConfig:
    """A velocity-controlled base of finite bandwidth: rdd = omega_v (rd_cmd - rd).

    rd_cmd is rd_des, or with a ``delay`` T > 0 rd_des through the first-order Pade
    approximant (1 - s T/2) / (1 + s T/2) of e^(-s T): unit gain, the phase of a
    pure delay at low frequencies. The ideal platform's rd = rd_des is the limit
    omega_v -> infinity, T = 0. The base position is not fed back, as on a
    velocity-controlled platform: r drifts from r_des by whatever the lag integrates.

    Attributes:
        bandwidth: omega_v, per base axis alike (rad/s, i.e. 1/s).
        delay: T (s); 0 for none.
    """

    bandwidth: float = 20.0
    delay: float = 0.0

    def describe(self):
        """E.g. "20 rad/s, 0.1 s delay"."""
        return f"{self.bandwidth:g} rad/s" + (f", {self.delay:g} s delay" if self.delay else "")

    def validate(self):
        require_positive(self.bandwidth, "platform.lag.bandwidth")
        if not (self.delay >= 0 and np.isfinite(self.delay)):
            raise ConfigError(f"platform.lag.delay must be >= 0, got {self.delay}")


@TemplateSystem.define("LagPlatform_")
def LagPlatform_(T):
    class Impl(LeafSystem_[T]):
        """Chooses the base force that gives the plant's base rdd = omega_v (rd_cmd - rd).

        The force comes from the plant's own dynamics, as for the ideal platform
        (``base_force.base_force_for_acceleration``), so the base velocity is exactly
        a first-order lag of rd_cmd, whatever the upper body does. rd_cmd is the
        admittance's rd_des, or with a delay T its Pade approximant: with the
        state w (one per base axis), w' = (2/T) (rd_des - w), rd_cmd = 2 w - rd_des.
        Pushes enter when they are wired to ``external_forces`` too.

        .. pydrake_system::

            name: LagPlatform
            input_ports:
            - state
            - tau_q
            - rd_des
            - external_forces (optional)
            output_ports:
            - f_r

        Numeric parameter: the bandwidth omega_v (1/s). State: w, with a delay only.

        Args:
            robot_plants: the system's own copy of the robot (RobotPlants).
            config: LagPlatformConfig.
        """

        def _construct(self, robot_plants, config, converter=None):
            LeafSystem_[T].__init__(self, converter=converter)
            config.validate()
            self._robot_plants = robot_plants
            self._config = config
            model = robot_plants.model
            self._plant = robot_plants.plant_for(T)
            self._plant_context = robot_plants.context_for(T, "lag_platform")
            self._nr = model.num_base
            self._npos = model.num_positions
            self._bandwidth_index = self.DeclareNumericParameter(
                BasicVector_[T]([config.bandwidth])
            )
            self._delay = float(config.delay)
            if self._delay > 0:  # at rest w = rd_des = 0
                self.DeclareContinuousState(self._nr)
            self._state = self.DeclareVectorInputPort("state", model.num_states)
            self._tau_q = self.DeclareVectorInputPort("tau_q", model.num_plant_upper)
            self._rd_des = self.DeclareVectorInputPort("rd_des", self._nr)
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
                    self.all_state_ticket(),
                },
            )

        def _construct_copy(self, other, converter=None):
            Impl._construct(self, other._robot_plants, other._config, converter=converter)

        def get_state_input_port(self):
            return self._state

        def get_tau_q_input_port(self):
            return self._tau_q

        def get_rd_des_input_port(self):
            return self._rd_des

        def get_external_forces_input_port(self):
            return self._external_forces

        def get_f_r_output_port(self):
            return self._f_r

        def set_bandwidth(self, context, bandwidth):
            bandwidth = require_positive(bandwidth, "platform.lag.bandwidth")
            context.get_mutable_numeric_parameter(self._bandwidth_index).SetFromVector(
                [bandwidth]
            )

        def _velocity_command(self, context):
            """rd_cmd: rd_des, or its Pade-delayed version."""
            rd_des = self._rd_des.Eval(context)
            if self._delay == 0:
                return rd_des
            return 2.0 * context.get_continuous_state_vector().CopyToVector() - rd_des

        def DoCalcTimeDerivatives(self, context, derivatives):
            if self._delay == 0:
                return
            w = context.get_continuous_state_vector().CopyToVector()
            derivatives.get_mutable_vector().SetFromVector(
                (2.0 / self._delay) * (self._rd_des.Eval(context) - w)
            )

        def _calc_f_r(self, context, output):
            nr, npos = self._nr, self._npos
            x = self._state.Eval(context)
            bandwidth = context.get_numeric_parameter(self._bandwidth_index).GetAtIndex(0)
            a = bandwidth * (self._velocity_command(context) - x[npos : npos + nr])
            forces = []
            if self._external_forces.HasValue(context):
                forces = self._external_forces.Eval(context)
            output.SetFromVector(
                base_force_for_acceleration(
                    self._plant, self._plant_context, nr, x, a, self._tau_q.Eval(context), forces
                )
            )

    return Impl


LagPlatform = LagPlatform_[None]
