"""A surface the TCP presses on, as a spring-damper along its normal: the contact
as a linearizable system of the closed loop, or Drake's point contact as a wrist
force sensor reads it (docs/contact.md)."""

import numpy as np

from pydrake.autodiffutils import AutoDiffXd
from pydrake.common.value import AbstractValue
from pydrake.multibody.math import SpatialForce_
from pydrake.geometry import GeometryId, QueryObject_
from pydrake.multibody.plant import ExternallyAppliedSpatialForce_
from pydrake.multibody.tree import JacobianWrtVariable
from pydrake.systems.framework import BasicVector_, Context_, InputPort_, LeafSystem_, ValueProducer
from pydrake.systems.scalar_conversion import TemplateSystem

from wbimp_drake.common.scalars import float_value
from wbimp_drake.environment.config import SurfaceConfig
from wbimp_drake.robot.model import RobotPlants


def surface_force(p_WT: np.ndarray, v_WT: np.ndarray, point: np.ndarray, normal: np.ndarray,
                  stiffness: float | AutoDiffXd, damping: float | AutoDiffXd,
                  bounds: tuple[np.ndarray, np.ndarray] | None = None,
                  dissipation: float | AutoDiffXd = 0.0) -> np.ndarray:
    """F = -n max(0, k delta (1 + c delta') + d delta') while delta = n . (p_WT - point)
    > 0, else 0 (N).

    ``bounds`` (axes, half_size): a pane, the rows of ``axes`` (2 x 3) the surface's
    unit axes, ``half_size`` half its extent along them (m); off the pane, no force.

    Along the unit normal n (into the surface): Kelvin-Voigt (damping d, N s/m) plus
    Hunt-Crossley (``dissipation`` c, s/m: Drake's compliant point contact). At a
    rest in contact it linearizes to the spring k and the damper d + k c delta.
    The surface pushes and never pulls.
    """
    delta = normal @ (p_WT - point)
    speed = normal @ v_WT
    push = stiffness * delta * (1.0 + dissipation * speed) + damping * speed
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


def hunt_crossley_force(depth: float | AutoDiffXd, rate: float | AutoDiffXd, nhat_BA_W: np.ndarray,
                        stiffness: float, dissipation: float) -> np.ndarray:
    """The force on body B of a point pair (N, world frame), Drake's compliant point
    contact without friction: f_B = -n max(0, k x (1 + c xd)) with x the pair's
    ``depth`` (m), xd its ``rate`` (m/s) and n = ``nhat_BA_W``; ``stiffness`` k and
    ``dissipation`` c the pair's combined values (N/m, s/m)."""
    push = stiffness * depth * (1.0 + dissipation * rate)
    return -(push if float_value(push) > 0.0 else 0.0 * push) * np.asarray(nhat_BA_W)


def combined_stiffness(k_a: float, k_b: float) -> float:
    """Drake's point contact stiffness of a pair, the two in series (N/m)."""
    return k_a * k_b / (k_a + k_b)


@TemplateSystem.define("SurfaceContact_")
def SurfaceContact_(T: type) -> type:
    class Impl(LeafSystem_[T]):
        """The force of a surface on the TCP (``surface_force``), applied to the plant.

        .. pydrake_system::

            name: SurfaceContact
            input_ports:
            - state
            - geometry_query (measured only)
            output_ports:
            - spatial_forces
            - force_W
            - tau_ext_r
            - penetration

        ``spatial_forces`` is the force at the TCP for the plant's
        applied_spatial_force input (and a platform's external_forces); ``force_W``
        the force (N, world frame); ``tau_ext_r`` its base rows J_r^T F, what a
        force sensor at the wrist gives the admittance (``rest_state: reaction``);
        ``penetration`` delta (m). The stiffness, damping and dissipation are
        numeric parameters (k, d, c), so a map over the environment's stiffness
        re-uses one context. The plant context is a cache entry on the state input.

        Measured (``pad`` given, ``environment.contact: point``): the force is the
        plant's own point contact on the wiper's pad, what a wrist force sensor
        reads: Drake's law (``hunt_crossley_force``) on the point pairs of the
        SceneGraph's ``geometry_query``, applied where the plant applies it (the
        pair's midpoint). The plant's ``contact_results`` port would give the same
        numbers, but it reports a dependence on every input of the plant, which
        closes an algebraic loop through the platform and the admittance.
        ``spatial_forces`` then goes to a platform that rejects external forces,
        not to the plant, which has the contact itself.

        Args:
            robot_plants: the system's own copy of the robot (RobotPlants).
            surface: SurfaceConfig (point, normal, stiffness N/m, damping N s/m,
                dissipation s/m).
            pad: the GeometryId of the wiper's pad on the TCP's body, or None.
            pane_stiffness: the pane's point contact stiffness (N/m), measured only.
        """

        def _construct(self, robot_plants: RobotPlants, surface: SurfaceConfig,
                       pad: GeometryId | None = None, pane_stiffness: float = np.inf, converter=None):
            LeafSystem_[T].__init__(self, converter=converter)
            surface.validate()
            self._robot_plants = robot_plants
            self._surface = surface
            self._pad, self._pane_stiffness = pad, pane_stiffness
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
                BasicVector_[T]([surface.stiffness, surface.damping, surface.dissipation]))
            self._plant_context = self.DeclareCacheEntry(
                description="plant context at the state input",
                value_producer=ValueProducer(
                    allocate=lambda: AbstractValue.Make(plant.CreateDefaultContext()),
                    calc=self._load_state),
                prerequisites_of_calc={self._state.ticket()})
            needs = {self._state.ticket(), self.all_parameters_ticket()}
            if pad is not None:
                self._query = self.DeclareAbstractInputPort("geometry_query", AbstractValue.Make(QueryObject_[T]()))
                needs.add(self._query.ticket())
            self.DeclareAbstractOutputPort(
                "spatial_forces", lambda: AbstractValue.Make([ExternallyAppliedSpatialForce_[T]()]),
                self._calc_spatial_forces, prerequisites_of_calc=needs)
            self.DeclareVectorOutputPort("force_W", 3, self._calc_force, prerequisites_of_calc=needs)
            self.DeclareVectorOutputPort("tau_ext_r", self._nr, self._calc_tau_ext_r,
                                         prerequisites_of_calc=needs)
            self.DeclareVectorOutputPort("penetration", 1, self._calc_penetration,
                                         prerequisites_of_calc={self._state.ticket()})

        def _construct_copy(self, other, converter=None):
            Impl._construct(self, other._robot_plants, other._surface, other._pad, other._pane_stiffness,
                            converter=converter)

        def get_state_input_port(self) -> InputPort_[T]:
            return self._state

        def get_geometry_query_input_port(self) -> InputPort_[T]:
            """The SceneGraph's query object (measured only)."""
            return self._query

        def tcp_position(self, context: Context_[T]) -> np.ndarray:
            """p_WT (m) at the state input."""
            return self._tcp_motion(context)[0]

        def set_stiffness(self, context: Context_[T], stiffness: float, damping: float) -> None:
            """Sets k (N/m) and d (N s/m) in ``context``, c kept."""
            gains = context.get_mutable_numeric_parameter(self._gains)
            gains.SetFromVector([stiffness, damping, gains.GetAtIndex(2)])

        def _load_state(self, context, value):
            self._plant.SetPositionsAndVelocities(value.get_mutable_value(), self._state.Eval(context))

        def _tcp_motion(self, context):
            plant_context = self._plant_context.Eval(context)
            world = self._plant.world_frame()
            J = self._plant.CalcJacobianTranslationalVelocity(
                plant_context, JacobianWrtVariable.kV, self._tcp, np.zeros(3), world, world)
            v = self._plant.GetVelocities(plant_context)
            return self._tcp.CalcPoseInWorld(plant_context).translation(), J @ v, J

        def _forces(self, context):
            """[(force on the TCP's body (N, world), its point in the body's frame (m),
            that point's translational Jacobian)], one entry per contact point."""
            p_WT, v_WT, J = self._tcp_motion(context)
            p_BT = self._tcp.GetFixedPoseInBodyFrame().translation()
            if self._pad is None:
                stiffness, damping, dissipation = context.get_numeric_parameter(self._gains).CopyToVector()
                return [(surface_force(p_WT, v_WT, self._point, self._normal, stiffness, damping,
                                       self._bounds, dissipation), p_BT, J)]
            plant_context = self._plant_context.Eval(context)
            stiffness, _, dissipation = context.get_numeric_parameter(self._gains).CopyToVector()
            stiffness = combined_stiffness(stiffness, self._pane_stiffness)
            body, world = self._tcp.body().body_frame(), self._plant.world_frame()
            X_BW = body.CalcPoseInWorld(plant_context).inverse()
            forces = [(0.0 * p_WT, p_BT, J)]
            for pair in self._query.Eval(context).ComputePointPairPenetration():
                if self._pad not in (pair.id_A, pair.id_B):
                    continue
                sign = 1.0 if pair.id_B == self._pad else -1.0  # the pad is B, or A (the pane is the world)
                p_BC = X_BW @ (0.5 * (pair.p_WCa + pair.p_WCb))
                J_C = self._plant.CalcJacobianTranslationalVelocity(
                    plant_context, JacobianWrtVariable.kV, body, p_BC, world, world)
                rate = sign * (pair.nhat_BA_W @ (J_C @ self._plant.GetVelocities(plant_context)))
                forces.append((sign * hunt_crossley_force(pair.depth, rate, pair.nhat_BA_W, stiffness, dissipation),
                               p_BC, J_C))
            return forces[1:] or forces

        def _calc_spatial_forces(self, context, output):
            applied = []
            for force, p_BC, _ in self._forces(context):
                applied.append(ExternallyAppliedSpatialForce_[T]())
                applied[-1].body_index = self._tcp.body().index()
                applied[-1].p_BoBq_B = p_BC
                applied[-1].F_Bq_W = SpatialForce_[T](0.0 * force, force)
            output.set_value(applied)

        def _calc_force(self, context, output):
            output.SetFromVector(sum(force for force, _, _ in self._forces(context)))

        def _calc_tau_ext_r(self, context, output):
            output.SetFromVector(sum(J[:, : self._nr].T @ force for force, _, J in self._forces(context)))

        def _calc_penetration(self, context, output):
            p_WT = self._tcp_motion(context)[0]
            output.SetFromVector([self._normal @ (p_WT - self._point)])

    return Impl


SurfaceContact = SurfaceContact_[None]
