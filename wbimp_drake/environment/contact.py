"""A surface the TCP presses on, as a spring-damper along its normal: the contact
as a linearizable system of the closed loop, or Drake's point contact as a wrist
force sensor reads it (docs/contact.md)."""

import numpy as np

from pydrake.autodiffutils import AutoDiffXd
from pydrake.common.value import AbstractValue
from pydrake.multibody.math import SpatialForce_
from pydrake.geometry import GeometryId, QueryObject_
from pydrake.multibody.plant import ExternallyAppliedSpatialForce_, MultibodyPlant_
from pydrake.multibody.tree import Frame_, JacobianWrtVariable
from pydrake.systems.framework import BasicVector_, Context_, InputPort_, LeafSystem_, ValueProducer
from pydrake.systems.scalar_conversion import TemplateSystem

from wbimp_drake.common.scalars import float_value, float_values
from wbimp_drake.environment.config import SurfaceConfig
from wbimp_drake.environment.friction import slipped_anchor, tangential_force
from wbimp_drake.robot.model import RobotPlants


def pressing_force(p_WT: np.ndarray, v_WT: np.ndarray, point: np.ndarray, normal: np.ndarray,
                   stiffness: float | AutoDiffXd, damping: float | AutoDiffXd,
                   bounds: tuple[np.ndarray, np.ndarray] | None = None,
                   dissipation: float | AutoDiffXd = 0.0) -> float | AutoDiffXd:
    """F_n = max(0, k delta (1 + c delta') + d delta') while delta = n . (p_WT - point)
    > 0 and the TCP is on the pane, else 0 (N): ``surface_force``'s normal part."""
    offset = p_WT - point
    delta = normal @ offset
    speed = normal @ v_WT
    push = stiffness * delta * (1.0 + dissipation * speed) + damping * speed
    if float_value(delta) <= 0.0 or float_value(push) <= 0.0:
        return 0.0 * push
    if bounds is not None and np.any(np.abs(float_values(bounds[0] @ offset)) > bounds[1]):
        return 0.0 * push
    return push


def surface_force(p_WT: np.ndarray, v_WT: np.ndarray, point: np.ndarray, normal: np.ndarray,
                  stiffness: float | AutoDiffXd, damping: float | AutoDiffXd,
                  bounds: tuple[np.ndarray, np.ndarray] | None = None,
                  dissipation: float | AutoDiffXd = 0.0, friction: tuple | None = None) -> np.ndarray:
    """F = -n F_n + F_t (N), F_n = max(0, k delta (1 + c delta') + d delta') while
    delta = n . (p_WT - point) > 0, else 0.

    ``bounds`` (axes, half_size): a pane, the rows of ``axes`` (2 x 3) the surface's
    unit axes, ``half_size`` half its extent along them (m); off the pane, no force.

    Along the unit normal n (into the surface): Kelvin-Voigt (damping d, N s/m) plus
    Hunt-Crossley (``dissipation`` c, s/m: Drake's compliant point contact). At a
    rest in contact it linearizes to the spring k and the damper d + k c delta.
    The surface pushes and never pulls. ``friction`` (mu, k_t, d_t, anchor): F_t of
    environment/friction.py's ``tangential_force``; None, frictionless.
    """
    push = pressing_force(p_WT, v_WT, point, normal, stiffness, damping, bounds, dissipation)
    force = -push * normal
    if friction is None or float_value(push) <= 0.0:
        return force
    return force + tangential_force(p_WT, v_WT, normal, push, *friction)


def surface_force_float(p_WT: np.ndarray, v_WT: np.ndarray, point: list[float], normal: list[float],
                        gains: list[float], bounds: tuple[list, list] | None = None,
                        anchor: np.ndarray | None = None) -> np.ndarray:
    """``surface_force`` for floats, in Python's scalar arithmetic (numpy's per-call cost
    on 3-vectors is most of the law's): ``gains`` (k, d, c, mu, k_t, d_t), ``point``,
    ``normal`` and ``bounds`` (axes' rows, half sizes) as lists, ``anchor`` friction's
    (None: frictionless). The fast path's contact calls it at every derivative."""
    px, py, pz = p_WT.tolist()
    vx, vy, vz = v_WT.tolist()
    nx, ny, nz = normal
    ox, oy, oz = px - point[0], py - point[1], pz - point[2]
    delta, speed = nx * ox + ny * oy + nz * oz, nx * vx + ny * vy + nz * vz
    stiffness, damping, dissipation, mu, k_t, d_t = gains
    push = stiffness * delta * (1.0 + dissipation * speed) + damping * speed
    if delta <= 0.0 or push <= 0.0:
        return np.zeros(3)
    if bounds is not None:
        for (ux, uy, uz), half in zip(*bounds):
            if abs(ux * ox + uy * oy + uz * oz) > half:
                return np.zeros(3)
    force = [-push * nx, -push * ny, -push * nz]
    if anchor is not None:
        sx, sy, sz = px - anchor[0], py - anchor[1], pz - anchor[2]
        stretch, along = nx * sx + ny * sy + nz * sz, speed
        tangential = [-(k_t * (s - stretch * n) + d_t * (w - along * n))
                      for s, w, n in ((sx, vx, nx), (sy, vy, ny), (sz, vz, nz))]
        squared = sum(t * t for t in tangential)
        limit = mu * push
        scale = 1.0 if squared <= limit * limit else limit / squared ** 0.5
        force = [f + scale * t for f, t in zip(force, tangential)]
    return np.array(force)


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


def tcp_motion(plant: MultibodyPlant_, plant_context: Context_, tcp: Frame_) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(p_WT (m), v_WT (m/s), J) of the TCP frame ``tcp`` at ``plant_context``, J its
    translational Jacobian over the velocities (world frame)."""
    world = plant.world_frame()
    J = plant.CalcJacobianTranslationalVelocity(plant_context, JacobianWrtVariable.kV, tcp, np.zeros(3), world, world)
    return tcp.CalcPoseInWorld(plant_context).translation(), J @ plant.GetVelocities(plant_context), J


def posture_tcp(robot_plants: RobotPlants) -> np.ndarray:
    """p_WT (m) at the robot's posture: where the desired TCP starts."""
    plant = robot_plants.float_plant
    context = plant.CreateDefaultContext()
    plant.SetPositions(context, robot_plants.model.posture)
    return plant.GetFrameByName(robot_plants.model.tcp_frame).CalcPoseInWorld(context).translation()


@TemplateSystem.define("SurfaceContact_")
def SurfaceContact_(T: type) -> type:
    class Impl(LeafSystem_[T]):
        """The force of a surface on the TCP (``surface_force``), applied to the plant.

        .. pydrake_system::

            name: SurfaceContact
            input_ports:
            - state
            - geometry_query (measured only)
            - rigid_body_terms (optional)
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
        re-uses one context, and so are friction's (mu, k_t, d_t). The plant context
        is a cache entry on the state input; with ``rigid_body_terms`` connected (a
        float system, the fast path's PrescribedBase) it is that one's, at the same
        state on the merged plant, whose kinematics it has evaluated already.

        Friction's anchor, where the contact sticks (environment/friction.py),
        starts at the TCP of the robot's posture, where the desired TCP starts. It
        is a numeric parameter where the loop is linearized (stick only: at rest in
        contact the surface is a spring-damper along all three axes), and with
        ``slip_period`` > 0 (a simulated loop) a discrete state that a periodic
        update lets slip after the TCP past Coulomb's limit.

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
            slip_period: the period (s) of the anchor's slip update; 0 for none.
        """

        def _construct(self, robot_plants: RobotPlants, surface: SurfaceConfig,
                       pad: GeometryId | None = None, pane_stiffness: float = np.inf,
                       slip_period: float = 0.0, converter=None):
            LeafSystem_[T].__init__(self, converter=converter)
            surface.validate()
            self._robot_plants = robot_plants
            self._surface = surface
            self._pad, self._pane_stiffness, self._slip_period = pad, pane_stiffness, slip_period
            model = robot_plants.model
            plant = robot_plants.plant_for(T)
            self._plant = plant
            self._nr = model.num_base
            self._tcp = plant.GetFrameByName(model.tcp_frame)
            self._merged = robot_plants.merged_plant if T is float else None
            self._merged_tcp = self._merged.GetFrameByName(model.tcp_frame) if T is float else None
            self._point = np.asarray(surface.point, dtype=float)
            self._normal = surface.unit_normal()
            half = surface.half_size()
            self._bounds = None if half is None else (np.array(surface.axes()), half)
            self._point_list, self._normal_list = self._point.tolist(), self._normal.tolist()
            self._bounds_lists = None if half is None else (self._bounds[0].tolist(), half.tolist())
            self._state = self.DeclareVectorInputPort("state", model.num_states)
            self._terms = self.DeclareAbstractInputPort("rigid_body_terms", AbstractValue.Make(object()))
            self._gains = self.DeclareNumericParameter(BasicVector_[T](
                [surface.stiffness, surface.damping, surface.dissipation, surface.friction,
                 surface.tangential_stiffness, surface.tangential_damping]))
            anchor = posture_tcp(robot_plants)
            if slip_period > 0:
                self._anchor = self.DeclareDiscreteState(anchor)
                self.DeclarePeriodicDiscreteUpdateEvent(slip_period, 0.0, self._slip)
            else:
                self._anchor = self.DeclareNumericParameter(BasicVector_[T](anchor))
            self._plant_context = self.DeclareCacheEntry(
                description="plant context at the state input",
                value_producer=ValueProducer(
                    allocate=lambda: AbstractValue.Make(plant.CreateDefaultContext()),
                    calc=self._load_state),
                prerequisites_of_calc={self._state.ticket()})
            needs = {self._state.ticket(), self._terms.ticket(), self.all_parameters_ticket()}
            if slip_period > 0:
                needs.add(self.xd_ticket())
            if pad is not None:
                self._query = self.DeclareAbstractInputPort("geometry_query", AbstractValue.Make(QueryObject_[T]()))
                needs.add(self._query.ticket())
            # Every output reads one evaluation: (the forces, their sum, its base rows J_r^T F).
            self._contact_forces = self.DeclareCacheEntry(
                description="contact forces",
                value_producer=ValueProducer(allocate=lambda: AbstractValue.Make([]), calc=self._calc_forces),
                prerequisites_of_calc=needs)
            needs = {self._contact_forces.ticket()}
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
                            other._slip_period, converter=converter)

        def get_state_input_port(self) -> InputPort_[T]:
            return self._state

        def get_rigid_body_terms_input_port(self) -> InputPort_[T]:
            """RigidBodyTerms whose plant context (merged plant) is at the state input."""
            return self._terms

        def get_geometry_query_input_port(self) -> InputPort_[T]:
            """The SceneGraph's query object (measured only)."""
            return self._query

        def tcp_position(self, context: Context_[T]) -> np.ndarray:
            """p_WT (m) at the state input."""
            return self._tcp_motion(context)[0]

        def set_stiffness(self, context: Context_[T], stiffness: float, damping: float) -> None:
            """Sets k (N/m) and d (N s/m) in ``context``, c and friction's kept."""
            gains = context.get_mutable_numeric_parameter(self._gains)
            gains.SetAtIndex(0, stiffness)
            gains.SetAtIndex(1, damping)

        def anchor(self, context: Context_[T]) -> np.ndarray:
            """Friction's anchor (m, world frame): where the contact sticks."""
            if self._slip_period > 0:
                return context.get_discrete_state(self._anchor).CopyToVector()
            return context.get_numeric_parameter(self._anchor).CopyToVector()

        def _friction(self, context, gains):
            """(mu, k_t, d_t, anchor) for surface_force, None without friction."""
            if not self._surface.has_friction():
                return None
            return (*gains[3:6], self.anchor(context))

        def _slip(self, context, discrete_state):
            p_WT, v_WT, _ = self._tcp_motion(context)
            gains = context.get_numeric_parameter(self._gains).CopyToVector()
            pressing = pressing_force(p_WT, v_WT, self._point, self._normal, gains[0], gains[1], self._bounds,
                                      gains[2])
            discrete_state.get_mutable_vector(self._anchor).SetFromVector(slipped_anchor(
                p_WT, self._normal, pressing, gains[3], gains[4], self.anchor(context)))

        def _load_state(self, context, value):
            self._plant.SetPositionsAndVelocities(value.get_mutable_value(), self._state.Eval(context))

        def _tcp_motion(self, context):
            if self._merged is not None and self._terms.HasValue(context):
                return tcp_motion(self._merged, self._terms.Eval(context).plant_context, self._merged_tcp)
            return tcp_motion(self._plant, self._plant_context.Eval(context), self._tcp)

        def _forces(self, context):
            """[(force on the TCP's body (N, world), its point in the body's frame (m),
            that point's translational Jacobian)], one entry per contact point."""
            p_WT, v_WT, J = self._tcp_motion(context)
            p_BT = self._tcp.GetFixedPoseInBodyFrame().translation()
            gains = context.get_numeric_parameter(self._gains).CopyToVector()
            if self._pad is None and T is float:
                anchor = self.anchor(context) if self._surface.has_friction() else None
                return [(surface_force_float(p_WT, v_WT, self._point_list, self._normal_list, gains.tolist(),
                                             self._bounds_lists, anchor), p_BT, J)]
            if self._pad is None:
                return [(surface_force(p_WT, v_WT, self._point, self._normal, gains[0], gains[1],
                                       self._bounds, gains[2], self._friction(context, gains)), p_BT, J)]
            plant_context = self._plant_context.Eval(context)
            stiffness, dissipation = gains[0], gains[2]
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

        def _calc_forces(self, context, value):
            forces = self._forces(context)
            force, tau_ext_r = forces[0][0], forces[0][2][:, : self._nr].T @ forces[0][0]
            for more, _, J in forces[1:]:
                force, tau_ext_r = force + more, tau_ext_r + J[:, : self._nr].T @ more
            value.set_value((forces, force, tau_ext_r))

        def _calc_spatial_forces(self, context, output):
            applied = []
            for force, p_BC, _ in self._contact_forces.Eval(context)[0]:
                applied.append(ExternallyAppliedSpatialForce_[T]())
                applied[-1].body_index = self._tcp.body().index()
                applied[-1].p_BoBq_B = p_BC
                applied[-1].F_Bq_W = SpatialForce_[T](0.0 * force, force)
            output.set_value(applied)

        def _calc_force(self, context, output):
            output.SetFromVector(self._contact_forces.Eval(context)[1])

        def _calc_tau_ext_r(self, context, output):
            output.SetFromVector(self._contact_forces.Eval(context)[2])

        def _calc_penetration(self, context, output):
            p_WT = self._tcp_motion(context)[0]
            output.SetFromVector([self._normal @ (p_WT - self._point)])

    return Impl


SurfaceContact = SurfaceContact_[None]
