"""Whether a run's motion decays: the envelope of a signal over windows, and its rate.

The envelope of a signal is its largest magnitude in each window of ENVELOPE_WINDOW
seconds, the windows laid back to back so that the last one ends with the run. The
growth rate is the slope of a least-squares line through the logarithm of the
envelope against the windows' mid-times (1/s): negative for a motion that decays,
positive for one that grows; an oscillation e^(sigma t) cos(omega t) whose period is
under a window has the rate sigma.

The fit takes the later half of the time between ``start`` and the run's end, but at
least MIN_WINDOWS windows, so that the fast modes of a transient have died out and
the slowest mode, the one that decides, sets the slope. A signal whose envelope has
come down to REST_FRACTION of its peak (or below REST_FLOOR) is at rest from that
window on; only the windows before it enter the fit. The envelope of an oscillation
is its amplitude when a window holds a half-period: above 2 * ENVELOPE_WINDOW (an
oscillation under pi / ENVELOPE_WINDOW, 6.3 rad/s) the fit sees the oscillation too.
"""

import dataclasses

import numpy as np

ENVELOPE_WINDOW = 0.5  # s
MIN_WINDOWS = 4
# A signal is at rest once its envelope is below this fraction of its peak ...
REST_FRACTION = 1e-6
# ... or below this absolute floor (the signal's units), rounding noise of a state at rest.
REST_FLOOR = 1e-12
# A rate counts as above or below a bound when it is this many standard errors past it
# (a fit over 4 to 10 windows: one standard error is what its scatter supports).
SIGNIFICANCE = 1.0


def min_fit_span() -> float:
    """The shortest time after ``start`` that a fit needs (s)."""
    return MIN_WINDOWS * ENVELOPE_WINDOW


@dataclasses.dataclass
class Decay:
    """The fitted envelope of one signal.

    Attributes:
        growth_rate: the fitted slope of log(envelope) (1/s); None when the signal is
            at rest over the whole fit window or never moved.
        rate_error: the slope's standard error (1/s): how well a line fits the
            envelope (0 for an exponential, large for a motion that wanders).
        window: (start, end) of the fit (s).
        at_rest: the envelope came down to rest within the fit window.
        moved: the signal rose above rest at some time after ``start``.
    """

    growth_rate: float | None
    window: tuple[float, float]
    at_rest: bool
    moved: bool
    rate_error: float = 0.0

    def decays(self, tolerance: float) -> bool:
        """The envelope decays: to rest, or at a rate clearly below -tolerance (by
        SIGNIFICANCE standard errors)."""
        if self.at_rest:
            return True
        return self.growth_rate is not None and (
            self.growth_rate + SIGNIFICANCE * self.rate_error < -tolerance)

    def grows(self, tolerance: float) -> bool:
        """The envelope grows at a rate clearly above tolerance."""
        return self.growth_rate is not None and (
            self.growth_rate - SIGNIFICANCE * self.rate_error > tolerance)

    def sustained(self, tolerance: float) -> bool:
        """Neither decays nor grows, and the fit is sure of it: its rate is known
        to within tolerance."""
        return (self.growth_rate is not None and not self.decays(tolerance)
                and not self.grows(tolerance) and SIGNIFICANCE * self.rate_error <= tolerance)


def envelope(time: np.ndarray, signal: np.ndarray, start: float, end: float,
             window: float = ENVELOPE_WINDOW) -> tuple[np.ndarray, np.ndarray]:
    """(mid-times, max |signal| per window) of the back-to-back windows in [start, end]
    that end at ``end``; every window holds at least one sample."""
    time, magnitude = np.asarray(time), np.abs(np.asarray(signal))
    count = int(np.floor((end - start) / window + 1e-9))
    edges = end - window * np.arange(count, -1, -1)
    mids, peaks = [], []
    for lo, hi in zip(edges[:-1], edges[1:]):
        inside = (time >= lo - 1e-12) & (time <= hi + 1e-12)
        if np.any(inside):
            mids.append(0.5 * (lo + hi))
            peaks.append(float(magnitude[inside].max()))
    return np.array(mids), np.array(peaks)


def fit_decay(time: np.ndarray, signal: np.ndarray, start: float, window: float = ENVELOPE_WINDOW,
              min_windows: int = MIN_WINDOWS) -> Decay | None:
    """The Decay of ``signal`` after ``start`` (see the module docstring), or None
    when the run lasts less than ``min_windows`` windows after ``start``."""
    time = np.asarray(time, dtype=float)
    end = float(time[-1])
    if end - start < min_windows * window - 1e-9:
        return None
    span = window * np.floor(max(min_windows * window, 0.5 * (end - start)) / window + 1e-9)
    fit_start = end - span
    after = time >= start
    peak = float(np.abs(np.asarray(signal)[after]).max()) if np.any(after) else 0.0
    rest = max(REST_FLOOR, REST_FRACTION * peak)
    mids, peaks = envelope(time, signal, fit_start, end, window)
    moving = peaks > rest
    if peak <= REST_FLOOR:
        return Decay(growth_rate=None, window=(fit_start, end), at_rest=False, moved=False)
    at_rest = not moving[-1]
    if at_rest:  # the windows before the first one at rest
        first_rest = int(np.argmin(moving))
        mids, peaks = mids[:first_rest], peaks[:first_rest]
    if mids.size < 2:
        return Decay(growth_rate=None, window=(fit_start, end), at_rest=at_rest, moved=True)
    # A window at rest amid moving ones counts at the rest level (never log 0).
    slope, error = _fitted_slope(mids, np.log(np.maximum(peaks, rest)))
    return Decay(growth_rate=slope, window=(fit_start, end), at_rest=at_rest, moved=True,
                 rate_error=error)


def _fitted_slope(x, y):
    """(slope, its standard error) of the least-squares line through (x, y)."""
    (slope, _), residuals, *_ = np.polyfit(x, y, 1, full=True)
    if x.size < 3:
        return float(slope), 0.0
    spread = float(np.sum((x - x.mean()) ** 2))
    variance = float(residuals[0]) / (x.size - 2) if residuals.size else 0.0
    return float(slope), float(np.sqrt(variance / spread))
