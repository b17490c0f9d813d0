"""What a platform kind is and what it adds to a Diagram: PlatformKind, PlatformPorts,
and the simulated robot on its platform, BodyPorts.

A platform model sits between the admittance and the plant (docs/architecture.md,
section 3). Each kind (``platforms/ideal.py``, ``lag.py``, ``type12/builder.py``)
declares one PlatformKind; ``platforms/registry.py`` lists them.
"""

import dataclasses
import typing

import numpy as np

from pydrake.systems.framework import InputPort, OutputPort, System

# The closed loop's signals a platform may read, by the name of its input port:
# the admittance's r_des, rd_des, rdd_des, or the three stacked (references, for a
# float-only variant); the force on the plant's upper-body coordinates (tau_q);
# the pushes the plant receives (external_forces, connected only when the
# scenario pushes).
LOOP_SIGNALS = ("r_des", "rd_des", "rdd_des", "references", "tau_q", "external_forces")


@dataclasses.dataclass(frozen=True)
class PlatformTraits:
    """What a platform model is, as the loop builder and the stability analysis see it.

    Attributes:
        linearizable: Linearize handles the closed loop with it (smooth everywhere,
            no singular rest state).
        feeds_back_r_des: it drives the base error e = (r - r_des, rd - rd_des) to
            zero through linear error dynamics of its own, so e = 0 is an invariant
            subspace of the closed loop and e's poles split off (the ideal platform).
        observable: it follows a velocity command that the disturbance observer
            (platforms/disturbance_observer.py) corrects.
    """

    linearizable: bool
    feeds_back_r_des: bool
    observable: bool = False


@dataclasses.dataclass(frozen=True)
class PlatformPorts:
    """What a platform kind's ``add`` put in a builder, and the ports to wire.

    Every platform reads the plant's state (``plant_state``) and puts out the
    generalized force on the base coordinates (``f_r``). ``inputs`` holds exactly
    the LOOP_SIGNALS it reads; a signal it does not read has no entry. ``outputs``
    and ``subsystems`` hold what else it offers, for logging and tests (the type
    (1,2) platform's wheel states, its velocity controller).
    """

    kind: str
    traits: PlatformTraits
    system: System  # the system that computes f_r
    plant_state: InputPort
    f_r: OutputPort
    inputs: typing.Mapping[str, InputPort] = dataclasses.field(default_factory=dict)
    outputs: typing.Mapping[str, OutputPort] = dataclasses.field(default_factory=dict)
    subsystems: typing.Mapping[str, System] = dataclasses.field(default_factory=dict)

    def __post_init__(self):
        unknown = sorted(set(self.inputs) - set(LOOP_SIGNALS))
        if unknown:
            raise ValueError(
                f"platform {self.kind!r} reads unknown loop signals {unknown} "
                f"(known: {', '.join(LOOP_SIGNALS)})"
            )

    def reads(self, signal: str) -> bool:
        """Whether the platform has an input for the loop signal ``signal``."""
        return signal in self.inputs

    @property
    def r_des(self) -> InputPort:
        return self.inputs["r_des"]

    @property
    def rd_des(self) -> InputPort:
        return self.inputs["rd_des"]

    @property
    def rdd_des(self) -> InputPort:
        return self.inputs["rdd_des"]


@dataclasses.dataclass(frozen=True)
class BodyPorts:
    """The simulated robot on its platform, as the rest of the loop sees it.

    Two variants export it: the Diagram's MultibodyPlant with a platform kind's
    systems around it (``platforms/body.py``), and a float-only system that
    integrates the robot's state itself (``platforms/prescribed_base.py``).

    Attributes:
        system: the system that holds the robot's state.
        state: the robot's (positions, velocities), laid out as MultibodyPlant's.
        inputs: per loop signal it reads ("tau_q": the controlled joints' torques;
            "r_des", "rd_des", "rdd_des", or "references" = the three stacked), the
            input ports that signal drives.
        tcp_force: (output port name, input ports): which output of a force on the
            TCP (TcpPush, OperatorHand: "spatial_forces" or "force_W") drives
            which of its inputs.
        base_force: the input ports a force on the base body ("spatial_forces")
            drives; empty where the variant takes none.
        generalized_force: the generalized force applied to the plant (f_r, upper
            body), or None where there is none.
        rigid_body_terms: M, C v and tau_g at the state (RigidBodyTerms), or None;
            a controller reading them evaluates its plant as this variant does.
        plant: the Diagram's MultibodyPlant, or None.
        scene_graph: its SceneGraph, or None.
        platform: the platform kind's PlatformPorts, or None.
        set_positions: ``set_positions(system_context, q)``, velocities kept.
        positions_and_velocities: ``positions_and_velocities(system_context)``.
        kinetic_energy: ``kinetic_energy(system_context)`` (J).
    """

    system: System
    state: OutputPort
    inputs: typing.Mapping[str, tuple[InputPort, ...]]
    tcp_force: tuple[str, tuple[InputPort, ...]]
    set_positions: typing.Callable[..., None]
    positions_and_velocities: typing.Callable[..., np.ndarray]
    kinetic_energy: typing.Callable[..., float]
    base_force: tuple[InputPort, ...] = ()
    generalized_force: typing.Optional[OutputPort] = None
    rigid_body_terms: typing.Optional[OutputPort] = None
    plant: typing.Optional[System] = None
    scene_graph: typing.Optional[System] = None
    platform: typing.Optional[PlatformPorts] = None


@dataclasses.dataclass(frozen=True)
class FastVariant:
    """A platform kind's float-only variant, for the simulation's fast path.

    Attributes:
        add: ``add(builder, *, config, robot_plants, pushed, visualized)`` adds the
            robot on this platform and returns its BodyPorts; ``config`` is the
            kind's settings, ``pushed`` whether a force on the TCP is wired to it,
            ``visualized`` whether it needs a SceneGraph.
        unsupported: ``unsupported(config, robot_plants)``: None if ``add``
            simulates this robot, else the reason why not.
    """

    add: typing.Callable[..., BodyPorts]
    unsupported: typing.Callable[..., typing.Optional[str]]


class PlatformSettings(typing.Protocol):
    """What every platform kind's settings dataclass (PlatformKind.config_type) has."""

    def validate(self, field: str) -> None: ...

    def describe(self) -> str: ...


@dataclasses.dataclass(frozen=True)
class PlatformKind:
    """One registered platform kind.

    Attributes:
        name: the value of ``platform.kind`` in a scenario; also the name of the
            PlatformConfig field that holds its settings.
        config_type: the dataclass of its settings; it has ``validate(field)`` and
            ``describe()`` ("" when there is nothing to add to the kind's name).
        add: ``add(builder, *, config, robot_plants, plant)`` adds the platform's
            systems to ``builder`` and returns its PlatformPorts; ``config`` is an
            instance of ``config_type``, ``robot_plants`` the controllers' own
            RobotPlants, ``plant`` the Diagram's finalized MultibodyPlant.
        traits: PlatformTraits.
        summary: what it is, in a few words (for help texts and errors).
        fast: its FastVariant, or None when the simulation runs it on the Drake
            loop only.
    """

    name: str
    config_type: type
    add: typing.Callable[..., PlatformPorts]
    traits: PlatformTraits
    summary: str
    fast: typing.Optional[FastVariant] = None
