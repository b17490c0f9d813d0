"""A surface the TCP presses on, as a spring-damper along its normal: the contact
as a linearizable system of the closed loop (docs/contact.md)."""

import numpy as np

from pydrake.autodiffutils import AutoDiffXd
from pydrake.common.value import AbstractValue
from pydrake.multibody.math import SpatialForce_
from pydrake.multibody.plant import ExternallyAppliedSpatialForce_
from pydrake.multibody.tree import JacobianWrtVariable
from pydrake.systems.framework import BasicVector_, Context_, InputPort_, LeafSystem_, ValueProducer

from wbimp_drake.common.scalars import float_value
from wbimp_drake.common.templates import TemplateSystem
from wbimp_drake.environment.config import SurfaceConfig
from wbimp_drake.robot.model import RobotPlants


def surface_force(p_WT: np.ndarray, v_WT: np.ndarray, point: np.ndarray, normal: np.ndarray,
                  stiffness: float | AutoDiffXd, damping: float | AutoDiffXd,
                  bounds: tuple[np.ndarray, np.ndarray] | None = None) -> np.ndarray:
    """F = -n max(0, k delta + d delta') while delta = n . (p_WT - point) > 0, else 0 (N).

    ``bounds`` (axes, half_size): a pane, the rows of ``axes`` (2 x 3) the surface's
    unit axes, ``half_size`` half its extent along them (m); off the pane, no force.

    Kelvin-Voigt along the unit normal n (into the surface): linear in the state
    wherever the TCP is strictly in contact and pressing, which is where a rest
    state in contact is linearized. The surface pushes and never pulls.
    """
    delta = normal @ (p_WT - point)
    push = stiffness * delta + damping * (normal @ v_WT)
    if float_value(delta) <= 0.0 or float_value(push) <= 0.0:
        return 0.0 * p_WT
    if bounds is not None:
        offset = np.array([float_value(value) for value in bounds[0] @ (p_WT - point)])
        if np.any(np.abs(offset) > bounds[1]):
            return 0.0 * p_WT
    return -push * normal


def hunt_crossley_equivalent(stiffness: float, dissipation: float, penetration: float) -> tuple[float, float]:
    """(k, d) of the spring-damper that Drake's compliant point contact linearizes to at
    rest at ``penetration`` (m): its Hunt-Crossley force k delta (1 + c delta') has
    dF/d delta = k and dF/d delta' = k c delta there (``stiffness`` k in N/m, the
    pair's combined point_contact_stiffness; ``dissipation`` c in s/m). The
    damping vanishes as the penetration does."""
    return float(stiffness), float(stiffness * dissipation * penetration)


@TemplateSystem.define("SurfaceContact_")
def SurfaceContact_(T: type) -> type:
    class Impl(LeafSystem_[T]):
        """The force of a surface on the TCP (``surface_force``), applied to the plant.

        .. pydrake_system::

            name: SurfaceContact
            input_ports:
            - state
            output_ports:
            - spatial_forces
            - force_W
            - tau_ext_r
            - penetration

        ``spatial_forces`` is the force at the TCP for the plant's
        applied_spatial_force input (and a platform's external_forces); ``force_W``
        the force (N, world frame); ``tau_ext_r`` its base rows J_r^T F, what a
        force sensor at the wrist gives the admittance (``rest_state: reaction``);
        ``penetration`` delta (m). The stiffness and damping are numeric
        parameters (k, d), so a map over the environment's stiffness re-uses one
        context. The plant context is a cache entry on the state input.

        Args:
            robot_plants: the system's own copy of the robot (RobotPlants).
            surface: SurfaceConfig (point, normal, stiffness N/m, damping N s/m).
        """

        def _construct(self, robot_plants: RobotPlants, surface: SurfaceConfig, converter=None):
            LeafSystem_[T].__init__(self, converter=converter)
            surface.validate()
            self._robot_plants = robot_plants
            self._surface = surface
            model = robot_plants.model
            plant = robot_plants.plant_for(T)
            self._plant = plant
            self._nr = model.num_base
            self._tcp = plant.GetFrameByName(model.tcp_frame)
            self._point = np.asarray(surface.point, dtype=float)
            self._normal = surface.unit_normal()
            half = surface.half_size()
            self._bounds = None if half is None else (np.array(surface.axes()), half)
            self._state = self.DeclareVectorInputPort("state", model.num_states)
            self._gains = self.DeclareNumericParameter(
                BasicVector_[T]([surface.stiffness, surface.damping]))
            self._plant_context = self.DeclareCacheEntry(
                description="plant context at the state input",
                value_producer=ValueProducer(
                    allocate=lambda: AbstractValue.Make(plant.CreateDefaultContext()),
                    calc=self._load_state),
                prerequisites_of_calc={self._state.ticket()})
            needs = {self._state.ticket(), self.all_parameters_ticket()}
            self.DeclareAbstractOutputPort(
                "spatial_forces", lambda: AbstractValue.Make([ExternallyAppliedSpatialForce_[T]()]),
                self._calc_spatial_forces, prerequisites_of_calc=needs)
            self.DeclareVectorOutputPort("force_W", 3, self._calc_force, prerequisites_of_calc=needs)
            self.DeclareVectorOutputPort("tau_ext_r", self._nr, self._calc_tau_ext_r,
                                         prerequisites_of_calc=needs)
            self.DeclareVectorOutputPort("penetration", 1, self._calc_penetration,
                                         prerequisites_of_calc={self._state.ticket()})

        def _construct_copy(self, other, converter=None):
            Impl._construct(self, other._robot_plants, other._surface, converter=converter)

        def get_state_input_port(self) -> InputPort_[T]:
            return self._state

        def set_stiffness(self, context: Context_[T], stiffness: float, damping: float) -> None:
            """Sets k (N/m) and d (N s/m) in ``context``."""
            context.get_mutable_numeric_parameter(self._gains).SetFromVector(
                [stiffness, damping])

        def _load_state(self, context, value):
            self._plant.SetPositionsAndVelocities(value.get_mutable_value(), self._state.Eval(context))

        def _tcp_motion(self, context):
            plant_context = self._plant_context.Eval(context)
            world = self._plant.world_frame()
            J = self._plant.CalcJacobianTranslationalVelocity(
                plant_context, JacobianWrtVariable.kV, self._tcp, np.zeros(3), world, world)
            v = self._plant.GetVelocities(plant_context)
            return self._tcp.CalcPoseInWorld(plant_context).translation(), J @ v, J

        def _force_and_jacobian(self, context):
            p_WT, v_WT, J = self._tcp_motion(context)
            stiffness, damping = context.get_numeric_parameter(self._gains).CopyToVector()
            return surface_force(p_WT, v_WT, self._point, self._normal, stiffness, damping,
                                 self._bounds), J

        def _calc_spatial_forces(self, context, output):
            force, _ = self._force_and_jacobian(context)
            applied = ExternallyAppliedSpatialForce_[T]()
            applied.body_index = self._tcp.body().index()
            applied.p_BoBq_B = self._tcp.GetFixedPoseInBodyFrame().translation()
            applied.F_Bq_W = SpatialForce_[T](0.0 * force, force)
            output.set_value([applied])

        def _calc_force(self, context, output):
            output.SetFromVector(self._force_and_jacobian(context)[0])

        def _calc_tau_ext_r(self, context, output):
            force, J = self._force_and_jacobian(context)
            output.SetFromVector(J[:, : self._nr].T @ force)

        def _calc_penetration(self, context, output):
            p_WT = self._tcp_motion(context)[0]
            output.SetFromVector([self._normal @ (p_WT - self._point)])

    return Impl


SurfaceContact = SurfaceContact_[None]
