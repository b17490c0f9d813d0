"""What a platform kind is and what it adds to a Diagram: PlatformKind, PlatformPorts.

A platform model sits between the admittance and the plant (docs/architecture.md,
section 3). Each kind (``platforms/ideal.py``, ``lag.py``, ``type12/builder.py``)
declares one PlatformKind; ``platforms/registry.py`` lists them.
"""

import dataclasses
import typing

# The closed loop's signals a platform may read, by the name of its input port:
# the admittance's r_des, rd_des, rdd_des; the force on the plant's upper-body
# coordinates (tau_q); the pushes the plant receives (external_forces, connected
# only when the scenario pushes).
LOOP_SIGNALS = ("r_des", "rd_des", "rdd_des", "tau_q", "external_forces")


@dataclasses.dataclass(frozen=True)
class PlatformTraits:
    """What a platform model is, as the loop builder and the stability analysis see it.

    Attributes:
        linearizable: Linearize handles the closed loop with it (smooth everywhere,
            no singular rest state).
        feeds_back_r_des: it drives the base error e = (r - r_des, rd - rd_des) to
            zero through linear error dynamics of its own, so e = 0 is an invariant
            subspace of the closed loop and e's poles split off (the ideal platform).
    """

    linearizable: bool
    feeds_back_r_des: bool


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
    system: object  # the system that computes f_r
    plant_state: object  # InputPort
    f_r: object  # OutputPort
    inputs: typing.Mapping[str, object] = dataclasses.field(default_factory=dict)
    outputs: typing.Mapping[str, object] = dataclasses.field(default_factory=dict)
    subsystems: typing.Mapping[str, object] = dataclasses.field(default_factory=dict)

    def __post_init__(self):
        unknown = sorted(set(self.inputs) - set(LOOP_SIGNALS))
        if unknown:
            raise ValueError(
                f"platform {self.kind!r} reads unknown loop signals {unknown} "
                f"(known: {', '.join(LOOP_SIGNALS)})"
            )

    def reads(self, signal):
        """Whether the platform has an input for the loop signal ``signal``."""
        return signal in self.inputs

    @property
    def r_des(self):
        return self.inputs["r_des"]

    @property
    def rd_des(self):
        return self.inputs["rd_des"]

    @property
    def rdd_des(self):
        return self.inputs["rdd_des"]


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
    """

    name: str
    config_type: type
    add: typing.Callable
    traits: PlatformTraits
    summary: str
