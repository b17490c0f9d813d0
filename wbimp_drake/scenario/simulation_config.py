"""The scenario's ``simulation:`` section: how long and how finely a run simulates,
and the checks of Drake's SimulatorConfig inside it."""

import dataclasses
import typing

from pydrake.systems.analysis import GetIntegrationSchemes, SimulatorConfig

from wbimp_drake.common.errors import ConfigError
from wbimp_drake.common.validation import require_nonnegative, require_positive


def same_fields(a: typing.Any, b: typing.Any) -> bool:
    """Dataclass equality that compares a SimulatorConfig field by its values."""
    if type(a) is not type(b):
        return NotImplemented
    return all(
        repr(getattr(a, f.name)) == repr(getattr(b, f.name))
        if isinstance(getattr(a, f.name), SimulatorConfig)
        else getattr(a, f.name) == getattr(b, f.name)
        for f in dataclasses.fields(a)
    )


def default_simulator_config() -> SimulatorConfig:
    """RK2 in fixed steps (of simulation.control_period, see SimulationConfig)."""
    return SimulatorConfig(
        integration_scheme="runge_kutta2", max_step_size=0.01, accuracy=1e-5,
        use_error_control=True,
    )


@dataclasses.dataclass
class SimulationConfig:
    """How long and how finely to simulate, and when a run counts as diverged.

    Attributes:
        duration: simulated time (s).
        control_period: the controller's sampling period (s); 0 runs it continuously.
        log_period: spacing of the logged samples (s).
        simulator: Drake's SimulatorConfig, applied with ApplySimulatorConfig, except
            that the integrator's step is also at most control_period when the
            controller is sampled (so a fixed-step integrator steps at it). The
            default, "runge_kutta2", has no error estimate and steps at
            control_period: the fastest, and on E1 within 1e-6 rad of
            "runge_kutta3" at accuracy 1e-8 (scripts/bench_sim.py); "runge_kutta3"
            with use_error_control controls the error to ``accuracy``.
        max_torque: a run stops as diverged once any |tau_q| exceeds it (N or Nm).
        max_kinetic_energy: ... or once the plant's kinetic energy exceeds it (J).
        stop_at_torque_limit: ... or once a joint reaches its limit in
            robot.torque_limits (the robot's emergency stop in E3).
        plot_joint: the upper-body joint of the joint figure (Fig. 8); empty for the
            first one.
    """

    duration: float = 5.0
    control_period: float = 0.001
    log_period: float = 0.005
    simulator: SimulatorConfig = dataclasses.field(default_factory=default_simulator_config)
    max_torque: float = 1.0e4
    max_kinetic_energy: float = 1.0e4
    stop_at_torque_limit: bool = True
    plot_joint: str = ""

    __eq__ = same_fields  # SimulatorConfig compares by identity

    def max_step_size(self) -> float:
        """The integrator's largest step: simulator.max_step_size, and at most the
        control period when the controller is sampled."""
        step = self.simulator.max_step_size
        return min(step, self.control_period) if self.control_period > 0 else step

    def validate(self) -> None:
        require_positive(self.duration, "simulation.duration")
        require_nonnegative(self.control_period, "simulation.control_period")
        require_positive(self.log_period, "simulation.log_period")
        for name in ("control_period", "log_period"):
            if getattr(self, name) > self.duration:
                raise ConfigError(
                    f"simulation.{name} must be at most simulation.duration "
                    f"({self.duration} s), got {getattr(self, name)}"
                )
        validate_simulator(self.simulator, "simulation.simulator")
        if self.simulator.integration_scheme in FIXED_STEP_SCHEMES and self.control_period <= 0:
            raise ConfigError(
                f"simulation.simulator.integration_scheme {self.simulator.integration_scheme} "
                "has no error estimate and steps at simulation.control_period, which must "
                "then be > 0"
            )
        require_positive(self.max_torque, "simulation.max_torque")
        require_positive(self.max_kinetic_energy, "simulation.max_kinetic_energy")


# Drake's integrators without an error estimate: they take fixed steps.
FIXED_STEP_SCHEMES = ("explicit_euler", "runge_kutta2", "semi_explicit_euler")


def validate_simulator(config: SimulatorConfig, field: str) -> None:
    """Checks a SimulatorConfig: a scheme Drake knows, a step and accuracy > 0."""
    schemes = GetIntegrationSchemes()
    if config.integration_scheme not in schemes:
        raise ConfigError(
            f"{field}.integration_scheme must be one of {', '.join(schemes)}, "
            f"got {config.integration_scheme!r}"
        )
    require_positive(config.max_step_size, f"{field}.max_step_size")
    require_positive(config.accuracy, f"{field}.accuracy")
    require_nonnegative(config.target_realtime_rate, f"{field}.target_realtime_rate")
    if config.start_time != 0:
        raise ConfigError(f"{field}.start_time must be 0, got {config.start_time!r}")
