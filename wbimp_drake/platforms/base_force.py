"""The base force that gives the plant's base a commanded acceleration, exactly.

Shared by the platform models that move the base through the plant's own dynamics
(docs/architecture.md, section 3): the ideal platform and the lag platform differ
only in the acceleration they command. ``base_force_for_acceleration`` is the law;
``AccelerationPlatformShell`` the LeafSystem shell both platforms extend with their
commanded-acceleration hook.
"""

import sys
import typing

import numpy as np

from pydrake.autodiffutils import AutoDiffXd, ExtractGradient, ExtractValue
from pydrake.common.value import AbstractValue
from pydrake.math import inv
from pydrake.multibody.plant import (
    ExternallyAppliedSpatialForce,
    ExternallyAppliedSpatialForce_,
    MultibodyPlant,
)
from pydrake.systems.framework import (
    Context,
    DiagramBuilder,
    InputPort,
    LeafSystem_,
    OutputPort,
    System,
    ValueProducer,
)
from pydrake.systems.scalar_conversion import TemplateSystem

from wbimp_drake.platforms.ports import (
    LOOP_SIGNALS,
    FastVariant,
    PlatformKind,
    PlatformPorts,
    PlatformTraits,
)
from wbimp_drake.robot.dynamics import generalized_bias
from wbimp_drake.robot.model import RobotPlants


def base_force_for_acceleration(plant: MultibodyPlant, plant_context: Context, num_base: int,
                                a: np.ndarray, tau_q: np.ndarray,
                                forces: typing.Sequence[ExternallyAppliedSpatialForce] = (),
                                terms: tuple | None = None) -> np.ndarray:
    """f_r such that the plant's forward dynamics give the base acceleration ``a``.

    At the state loaded in ``plant_context``, with h from ``generalized_bias``,

        f_r = h_r + M_rr a + M_rq qdd,   qdd = M_qq^-1 (tau_q - h_q - M_qr a),

    whatever force ``tau_q`` acts on the upper-body coordinates. ``terms``: (M, h,
    M_qq^-1) there (``rigid_body_terms``), where the caller holds them.
    """
    nr = num_base
    M, h, M_qq_inv = rigid_body_terms(plant, plant_context, nr, forces) if terms is None else terms
    qdd = M_qq_inv @ (tau_q - h[nr:] - M[nr:, :nr] @ a)
    return h[:nr] + M[:nr, :nr] @ a + M[:nr, nr:] @ qdd


def rigid_body_terms(plant: MultibodyPlant, plant_context: Context, num_base: int,
                     forces: typing.Sequence[ExternallyAppliedSpatialForce] = ()
                     ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(M, h, M_qq^-1) at the state loaded in ``plant_context``."""
    M = plant.CalcMassMatrix(plant_context)
    return M, generalized_bias(plant, plant_context, forces), inv(M[num_base:, num_base:])


class _HeldTerms:
    """The AutoDiffXd platform's rigid_body_terms and the state (values, derivatives)
    they are at, kept while the state is the same to the bit and no force acts: the
    Linearize calls of a sweep at one rest state read the plant once."""

    __slots__ = ("state", "terms")

    def __init__(self) -> None:
        self.state, self.terms = None, None


class AccelerationPlatformShell:
    """The shell of a platform that commands the base an acceleration, made exact.

    Declares the ports every such platform has, keeps the plant context as a cache
    entry of its own (the state loaded, the ``state`` input its only prerequisite,
    as Drake's InverseDynamics does) and computes

        f_r = base_force_for_acceleration(a),  a = self._commanded_acceleration(...)

    A platform kind (``IdealPlatform_``, ``LagPlatform_``) mixes it into its
    ``LeafSystem_[T]``: its ``_construct`` calls ``self._build_shell(T,
    robot_plants)`` first, then declares its own inputs, parameters and state, and
    it defines ``_commanded_acceleration(context, r, rd)``. The methods are shared
    by every scalar type.

    .. pydrake_system::

        name: AccelerationPlatform
        input_ports:
        - state
        - tau_q
        - external_forces (optional)
        output_ports:
        - f_r

    ``external_forces`` is the list of ExternallyAppliedSpatialForce that the plant
    also receives; unconnected, there are none.
    """

    def _build_shell(self, T, robot_plants):
        model = robot_plants.model
        self._robot_plants = robot_plants
        self._plant = robot_plants.plant_for(T)
        self._nr = model.num_base
        self._npos = model.num_positions
        self._state = self.DeclareVectorInputPort("state", model.num_states)
        self._tau_q = self.DeclareVectorInputPort("tau_q", model.num_plant_upper)
        self._external_forces = self.DeclareAbstractInputPort(
            "external_forces", AbstractValue.Make([ExternallyAppliedSpatialForce_[T]()])
        )
        plant = self._plant
        self._plant_context = self.DeclareCacheEntry(
            description="plant context at the state input",
            value_producer=ValueProducer(
                allocate=lambda: AbstractValue.Make(plant.CreateDefaultContext()),
                calc=self._load_state,
            ),
            prerequisites_of_calc={self._state.ticket()},
        )
        self._held = self.DeclareCacheEntry(
            description="rigid-body terms at the state", prerequisites_of_calc={self._state.ticket()},
            value_producer=ValueProducer(allocate=lambda: AbstractValue.Make(_HeldTerms()),
                                         calc=self._hold_terms))
        self._holds = T is AutoDiffXd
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

    def get_state_input_port(self) -> InputPort:
        return self._state

    def get_tau_q_input_port(self) -> InputPort:
        return self._tau_q

    def get_external_forces_input_port(self) -> InputPort:
        return self._external_forces

    def get_f_r_output_port(self) -> OutputPort:
        return self._f_r

    def _load_state(self, context, value):
        self._plant.SetPositionsAndVelocities(value.get_mutable_value(), self._state.Eval(context))

    def _hold_terms(self, context, value):
        held = value.get_mutable_value()
        x = self._state.Eval(context)
        state = (ExtractValue(x), ExtractGradient(x))
        if held.state is None or not all(np.array_equal(a, b) for a, b in zip(held.state, state)):
            held.state = state
            held.terms = rigid_body_terms(self._plant, self._plant_context.Eval(context), self._nr)

    def _commanded_acceleration(self, context, r, rd):
        raise NotImplementedError("a platform kind defines its commanded acceleration")

    def _calc_f_r(self, context, output):
        nr, npos = self._nr, self._npos
        x = self._state.Eval(context)
        a = self._commanded_acceleration(context, x[:nr], x[npos : npos + nr])
        forces = []
        if self._external_forces.HasValue(context):
            forces = self._external_forces.Eval(context)
        terms = self._held.Eval(context).terms if self._holds and not forces else None
        output.SetFromVector(base_force_for_acceleration(
            self._plant, self._plant_context.Eval(context), nr, a, self._tau_q.Eval(context),
            forces, terms))


def define_acceleration_platform(name: str, shell: type) -> TemplateSystem:
    """The TemplateSystem ``name`` (float, AutoDiffXd) whose systems are ``shell``'s.

    ``shell`` subclasses AccelerationPlatformShell and has ``_build(T,
    robot_plants, config)``; the systems are constructed as ``System(robot_plants,
    config)`` and convert by rebuilding from both.
    """

    def instantiate(T: type) -> type:
        class Impl(shell, LeafSystem_[T]):
            __doc__ = shell.__doc__

            def _construct(self, robot_plants, config, converter=None):
                LeafSystem_[T].__init__(self, converter=converter)
                self._build(T, robot_plants, config)

            def _construct_copy(self, other, converter=None):
                Impl._construct(self, other._robot_plants, other._config, converter=converter)

        return Impl

    return TemplateSystem.define(name, scope=sys.modules[shell.__module__])(instantiate)


def add_acceleration_platform(builder: DiagramBuilder, *, kind: PlatformKind,
                              system: System) -> PlatformPorts:
    """Adds ``system`` named "<kind>_platform"; returns its PlatformPorts.

    The loop signals it reads are those of LOOP_SIGNALS it has an input port for.
    """
    system = builder.AddNamedSystem(f"{kind.name}_platform", system)
    return PlatformPorts(
        kind=kind.name,
        traits=kind.traits,
        system=system,
        plant_state=system.get_state_input_port(),
        f_r=system.get_f_r_output_port(),
        inputs={s: system.GetInputPort(s) for s in LOOP_SIGNALS if system.HasInputPort(s)},
    )


def acceleration_platform_kind(name: str, template: TemplateSystem, *, config_type: type,
                               traits: PlatformTraits, summary: str,
                               fast: FastVariant | None = None) -> PlatformKind:
    """The PlatformKind ``name`` whose ``add`` adds a ``template`` system (of
    define_acceleration_platform) built from the kind's settings."""

    def add(builder: DiagramBuilder, *, config: typing.Any, robot_plants: RobotPlants,
            plant: MultibodyPlant) -> PlatformPorts:
        return add_acceleration_platform(builder, kind=kind, system=template[None](robot_plants, config))

    kind = PlatformKind(name=name, config_type=config_type, add=add, traits=traits, summary=summary,
                        fast=fast)
    return kind
