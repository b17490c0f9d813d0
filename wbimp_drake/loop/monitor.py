"""One Simulator monitor for every simulation: stop checks and observers, per step, and
the whole-body run's divergence check (a non-finite state, a torque or energy bound)."""

from __future__ import annotations

import typing

import numpy as np

from pydrake.systems.framework import Context, Diagram, EventStatus, OutputPort

from wbimp_drake.loop.closed_loop import ClosedLoopSystems
from wbimp_drake.scenario.simulation_config import SimulationConfig

# What a monitor returns at every step the run goes on (the simulator copies it).
_DID_NOTHING = EventStatus.DidNothing()


class RunMonitor:
    """A Simulator monitor that stops a run at the first check that fails.

    Each check takes the root context and returns a reason (a non-empty string) to
    stop the run there, or "" / None; each observer takes the root context and
    records what it needs (extremes between logged samples, say). Checks run first,
    so no observer sees a state that stops the run.

    Attributes:
        stopped_at: simulated time of the stop (s); nan while the run goes on.
        because: the failing check's reason; "" while the run goes on.
    """

    def __init__(self, diagram: Diagram,
                 checks: typing.Iterable[typing.Callable[[Context], str | None]] = (),
                 observers: typing.Iterable[typing.Callable[[Context], None]] = ()) -> None:
        self._diagram = diagram
        self._checks = tuple(checks)
        self._observers = tuple(observers)
        self.stopped_at = np.nan
        self.because = ""

    def __call__(self, root_context: Context) -> EventStatus:
        for check in self._checks:
            reason = check(root_context)
            if reason:
                self.stopped_at, self.because = root_context.get_time(), reason
                return EventStatus.ReachedTermination(self._diagram, reason)
        for observe in self._observers:
            observe(root_context)
        return _DID_NOTHING

    @property
    def stopped(self) -> bool:
        return bool(self.because)


def port_value(port: OutputPort, root_context: Context) -> typing.Any:
    """The value of an output port, evaluated in its system's part of the root context."""
    return port.Eval(port.get_system().GetMyContextFromRoot(root_context))


TORQUE_LIMIT_STOP = " reached its torque limit"  # a torque-limit stop's reason, after the joint


def torque_limit_joint(because: str) -> typing.Optional[str]:
    """The joint named by a divergence_check reason of a torque-limit stop, or None."""
    if because and because.endswith(TORQUE_LIMIT_STOP):
        return because[: -len(TORQUE_LIMIT_STOP)]
    return None


def divergence_check(systems: ClosedLoopSystems,
                     config: SimulationConfig) -> typing.Callable[[Context], str]:
    """A RunMonitor check: the reason the whole-body run must stop here, or ""."""
    tau_q_port = systems.tau_q
    limits = systems.robot.torque_limits * (1.0 - 1e-9)
    # Below this |tau_q| no stop condition on the torques can hold.
    torque_bound = np.minimum(limits, config.max_torque) if config.stop_at_torque_limit else (
        np.full(limits.shape, config.max_torque)
    )
    names = systems.robot.joint_names[systems.robot.num_base :]
    body, max_energy = systems.body, config.max_kinetic_energy
    kinetic_energy = body.kinetic_energy
    # (root context, tau_q's context, the body's) of the last call: the subsystems'
    # contexts are looked up once per simulator, not at every step.
    found = [None, None, None]

    def check(root_context: Context) -> str:
        if root_context is not found[0]:
            found[:] = (root_context, tau_q_port.get_system().GetMyContextFromRoot(root_context),
                        body.system.GetMyContextFromRoot(root_context))
        tau_q = tau_q_port.Eval(found[1])
        plant_context = found[2]
        energy = kinetic_energy(plant_context)
        # The common case first, in three numpy calls (a NaN state fails energy <= max;
        # logical_and.reduce is all() without ndarray.all's Python-level wrapper).
        if energy <= max_energy and np.logical_and.reduce(np.abs(tau_q) < torque_bound):
            return ""
        state = body.positions_and_velocities(plant_context)
        if not np.all(np.isfinite(state)):
            return "the state is not finite"
        if not np.all(np.isfinite(tau_q)):
            return "tau_q is not finite"
        if np.abs(tau_q).max() > config.max_torque:
            return f"|tau_q| = {np.abs(tau_q).max():.1f} exceeded simulation.max_torque"
        if config.stop_at_torque_limit and np.any(np.abs(tau_q) >= limits):
            return names[int(np.argmax(np.abs(tau_q) >= limits))] + TORQUE_LIMIT_STOP
        if energy > config.max_kinetic_energy:
            return f"kinetic energy {energy:.1f} J exceeded simulation.max_kinetic_energy"
        return ""

    return check
