"""One Simulator monitor for every simulation: stop checks and observers, per step."""

import numpy as np

from pydrake.systems.framework import EventStatus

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

    def __init__(self, diagram, checks=(), observers=()):
        self._diagram = diagram
        self._checks = tuple(checks)
        self._observers = tuple(observers)
        self.stopped_at = np.nan
        self.because = ""

    def __call__(self, root_context):
        for check in self._checks:
            reason = check(root_context)
            if reason:
                self.stopped_at, self.because = root_context.get_time(), reason
                return EventStatus.ReachedTermination(self._diagram, reason)
        for observe in self._observers:
            observe(root_context)
        return _DID_NOTHING

    @property
    def stopped(self):
        return bool(self.because)


def port_value(port, root_context):
    """The value of an output port, evaluated in its system's part of the root context."""
    return port.Eval(port.get_system().GetMyContextFromRoot(root_context))
