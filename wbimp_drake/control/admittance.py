"""The platform admittance of Sect. 3.2: virtual inertia and damping, eq. (3) and (18)."""

import dataclasses

import numpy as np
import numpy.typing as npt

from pydrake.systems.framework import BasicVector_, Context_, ContinuousState_, InputPort_, LeafSystem_, OutputPort_
from pydrake.systems.scalar_conversion import TemplateSystem

from wbimp_drake.common.errors import ConfigError
from wbimp_drake.common.scalars import saturate
from wbimp_drake.common.validation import (
    require_finite_vector,
    require_nonnegative_vector,
    require_positive_vector,
)


@dataclasses.dataclass
class AdmittanceConfig:
    """Virtual platform inertia and damping of eq. (3), diagonals per base axis.

    Defaults are one axis (the 3-DOF linear robot).

    Attributes:
        mass: diagonal of M_adm, eqs. (4)-(5) (kg; kg m^2 for the heading).
        damping: diagonal of D_adm, eq. (6) (kg/s; kg m^2/s for the heading).
        max_force: per-axis bound on the admittance force (N; Nm); empty for none.
            With K_i = 1/d_i of eq. (8) it bounds the base speed to max_force/d_i.

    Examples
    --------
    >>> from wbimp_drake import AdmittanceConfig
    >>> AdmittanceConfig(mass=[7.5, 7.5, 2.5], damping=[24.0, 24.0, 8.0]).validate(num_axes=3)
    >>> AdmittanceConfig(mass=[0.0]).validate()
    Traceback (most recent call last):
    ...
    wbimp_drake.common.errors.ConfigError: admittance.mass[0] must be > 0, got 0.0
    """

    mass: list[float] = dataclasses.field(default_factory=lambda: [1.0])
    damping: list[float] = dataclasses.field(default_factory=lambda: [1.0])
    max_force: list[float] = dataclasses.field(default_factory=list)

    def validate(self, num_axes: int | None = None) -> None:
        mass, _, _ = validate_admittance(self.mass, self.damping, self.max_force)
        if num_axes is not None and mass.size != num_axes:
            raise ConfigError(
                f"admittance.mass must have one entry per base coordinate ({num_axes}), "
                f"got {mass.size}"
            )


def validate_admittance(mass: npt.ArrayLike, damping: npt.ArrayLike, max_force: npt.ArrayLike = (),
                        *, field: str = "admittance"
                        ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Checks M_adm > 0, D_adm >= 0 and an optional per-axis force limit > 0.

    Returns the three arrays (max_force empty when no limit is set).
    """
    mass = require_positive_vector(mass, f"{field}.mass")
    damping = require_nonnegative_vector(damping, f"{field}.damping")
    if damping.size != mass.size:
        raise ConfigError(
            f"{field}.damping must have {mass.size} entries like {field}.mass, "
            f"got {damping.size}"
        )
    max_force = require_finite_vector(max_force, f"{field}.max_force")
    if max_force.size:
        max_force = require_positive_vector(max_force, f"{field}.max_force")
        if max_force.size != mass.size:
            raise ConfigError(
                f"{field}.max_force must be empty or have {mass.size} entries, "
                f"got {max_force.size}"
            )
    return mass, damping, max_force


@TemplateSystem.define("AdmittanceSystem_")
def AdmittanceSystem_(T: type) -> type:
    class Impl(LeafSystem_[T]):
        """Simulates the desired base motion M_adm rdd_des + D_adm rd_des = tau, eq. (3).

        tau = tau_virt + tau_ext, clipped per axis to +/- max_force when a limit is
        set: with K_i = 1/d_i of eq. (8) that bounds the base speed to
        max_force_i / d_i (Sect. 3.2). rdd_des is eq. (18).

        .. pydrake_system::

            name: AdmittanceSystem
            input_ports:
            - tau_virt
            - tau_ext
            output_ports:
            - r_des
            - rd_des
            - rdd_des
            - m_adm

        m_adm is the diagonal of M_adm, for controllers that model the base with the
        admittance inertia (eq. (20)). tau_ext is optional: left unconnected it counts as zero.

        The continuous state is (r_des, rd_des). M_adm and D_adm are numeric
        parameters of the context (diagonals, see ``set_mass`` and
        ``set_damping``), so a sweep re-uses one context.

        Args:
            mass: diagonal of M_adm, n_r entries > 0 (kg, or kg m^2 for rotations).
            damping: diagonal of D_adm, n_r entries >= 0 (kg/s, or kg m^2/s).
            max_force: per-axis limit of |tau| (N or Nm); empty for no limit.
            initial_position: r_des at t = 0 in the default context (m, rad).

        Examples
        --------
        >>> from wbimp_drake import AdmittanceSystem
        >>> admittance = AdmittanceSystem(mass=[2.0], damping=[4.0])
        >>> [admittance.get_output_port(i).get_name() for i in range(3)]
        ['r_des', 'rd_des', 'rdd_des']
        >>> context = admittance.CreateDefaultContext()
        >>> admittance.get_input_port(0).FixValue(context, [8.0])  # tau_virt (N)
        <pydrake.systems.framework.FixedInputPortValue object at ...>
        >>> admittance.get_output_port(2).Eval(context)  # rdd_des = tau / m at rest
        array([4.])
        """

        def _construct(
            self, mass, damping, max_force=(), initial_position=None, converter=None
        ):
            LeafSystem_[T].__init__(self, converter=converter)
            mass, damping, max_force = validate_admittance(mass, damping, max_force)
            n = mass.size
            self._n = n
            self._mass_init = mass
            self._damping_init = damping
            self._max_force = max_force
            position = (
                np.zeros(n)
                if initial_position is None
                else require_finite_vector(initial_position, "admittance.initial_position")
            )
            self._initial_position = position
            self._mass_index = self.DeclareNumericParameter(BasicVector_[T](mass))
            self._damping_index = self.DeclareNumericParameter(BasicVector_[T](damping))
            # Starts at rest at initial_position.
            self.DeclareContinuousState(
                BasicVector_[T](np.concatenate([position, np.zeros(n)])), n, n, 0
            )
            self._tau_virt = self.DeclareVectorInputPort("tau_virt", n)
            self._tau_ext = self.DeclareVectorInputPort("tau_ext", n)
            state_only = {self.xc_ticket()}
            everything = {
                self.xc_ticket(),
                self.all_parameters_ticket(),
                self.all_input_ports_ticket(),
            }
            self._r_des = self.DeclareVectorOutputPort(
                "r_des", n, self._calc_r_des, prerequisites_of_calc=state_only
            )
            self._rd_des = self.DeclareVectorOutputPort(
                "rd_des", n, self._calc_rd_des, prerequisites_of_calc=state_only
            )
            self._rdd_des = self.DeclareVectorOutputPort(
                "rdd_des", n, self._calc_rdd_des, prerequisites_of_calc=everything
            )
            self._m_adm = self.DeclareVectorOutputPort(
                "m_adm",
                n,
                self._calc_m_adm,
                prerequisites_of_calc={self.all_parameters_ticket()},
            )

        def _construct_copy(self, other, converter=None):
            Impl._construct(
                self,
                other._mass_init,
                other._damping_init,
                other._max_force,
                other._initial_position,
                converter=converter,
            )

        def num_axes(self) -> int:
            return self._n

        def get_tau_virt_input_port(self) -> InputPort_[T]:
            return self._tau_virt

        def get_tau_ext_input_port(self) -> InputPort_[T]:
            return self._tau_ext

        def get_r_des_output_port(self) -> OutputPort_[T]:
            return self._r_des

        def get_rd_des_output_port(self) -> OutputPort_[T]:
            return self._rd_des

        def get_rdd_des_output_port(self) -> OutputPort_[T]:
            return self._rdd_des

        def get_m_adm_output_port(self) -> OutputPort_[T]:
            return self._m_adm

        def max_velocity(self) -> np.ndarray:
            """Speed bound max_force / d_i per axis (inf without a limit or damping)."""
            if not self._max_force.size:
                return np.full(self._n, np.inf)
            with np.errstate(divide="ignore"):
                return self._max_force / self._damping_init

        def set_mass(self, context: Context_[T], mass: npt.ArrayLike) -> None:
            mass = require_positive_vector(mass, "admittance.mass", size=self._n)
            context.get_mutable_numeric_parameter(self._mass_index).SetFromVector(mass)

        def set_damping(self, context: Context_[T], damping: npt.ArrayLike) -> None:
            damping = require_nonnegative_vector(
                damping, "admittance.damping", size=self._n
            )
            context.get_mutable_numeric_parameter(self._damping_index).SetFromVector(
                damping
            )

        def _acceleration(self, context):
            x = context.get_continuous_state_vector().CopyToVector()
            rd = x[self._n :]
            tau = self._tau_virt.Eval(context)
            if self._tau_ext.HasValue(context):
                tau = tau + self._tau_ext.Eval(context)
            if self._max_force.size:
                tau = saturate(tau, self._max_force)
            mass = context.get_numeric_parameter(self._mass_index).CopyToVector()
            damping = context.get_numeric_parameter(self._damping_index).CopyToVector()
            return (tau - damping * rd) / mass

        def _calc_r_des(self, context, output):
            x = context.get_continuous_state_vector().CopyToVector()
            output.SetFromVector(x[: self._n])

        def _calc_rd_des(self, context, output):
            x = context.get_continuous_state_vector().CopyToVector()
            output.SetFromVector(x[self._n :])

        def _calc_rdd_des(self, context, output):
            output.SetFromVector(self._acceleration(context))

        def _calc_m_adm(self, context, output):
            output.SetFromVector(context.get_numeric_parameter(self._mass_index).CopyToVector())

        def DoCalcTimeDerivatives(self, context: Context_[T], derivatives: ContinuousState_[T]) -> None:
            x = context.get_continuous_state_vector().CopyToVector()
            # Through the (cached) rdd_des port: the platform has usually asked already.
            derivatives.get_mutable_vector().SetFromVector(
                np.concatenate([x[self._n :], self._rdd_des.Eval(context)])
            )

    return Impl


AdmittanceSystem = AdmittanceSystem_[None]
