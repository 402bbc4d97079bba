"""Statistics of a real-time loop: how far behind the clock each tick ends, how late it starts.

Used by the twin's nodes (plain Python, tested without ROS).

Offers: TickStats.
"""

from __future__ import annotations

import math
from collections import deque

import numpy as np

__all__ = ["TickStats"]


class TickStats:
    """Lag and tick-delay statistics of a real-time loop.

    ``lag`` is the clock time at the end of a tick minus the model time it reached; ``delay``
    how much later than one period after the previous tick a tick started. A tick with either
    above ``lag_limit`` is an overrun. Percentiles over the last ``history`` ticks.

    Parameters
    ----------
    period : float
        Tick period [s].
    lag_limit : float
        [s].
    history : int
        Ticks kept for the percentiles.
    """

    def __init__(self, period: float, lag_limit: float, history: int = 6000) -> None:
        self.period = float(period)
        self.lag_limit = float(lag_limit)
        self.lags = deque(maxlen=history)
        self.delays = deque(maxlen=history)
        self.reset()

    def reset(self) -> None:
        """Forget everything (the start-up is not the loop keeping up)."""
        self.ticks = 0
        self.overruns = 0
        self.max_lag = 0.0
        self.max_delay = 0.0
        self.last_lag = 0.0
        self.last_overrun = -math.inf
        self._last_start = None
        self.lags.clear()
        self.delays.clear()

    def record(self, start: float, lag: float) -> bool:
        """One tick that started at clock time ``start`` [s] and ended ``lag`` [s] behind;
        return True when it is an overrun."""
        delay = 0.0 if self._last_start is None else start - self._last_start - self.period
        self._last_start = start
        self.ticks += 1
        self.last_lag = lag
        self.max_lag = max(self.max_lag, lag)
        self.max_delay = max(self.max_delay, delay)
        self.lags.append(lag)
        self.delays.append(delay)
        overrun = lag > self.lag_limit or delay > self.lag_limit
        if overrun:
            self.overruns += 1
            self.last_overrun = start
        return overrun

    def percentile(self, which: str, q: float) -> float:
        """``q``-th percentile of ``"lag"`` or ``"delay"`` [s] (NaN before any tick)."""
        values = self.lags if which == "lag" else self.delays
        return float(np.percentile(np.fromiter(values, float), q)) if values else math.nan

    def summary(self) -> dict:
        """The figures for the diagnostics: ticks, overruns, lags and delays [s]."""
        return {"ticks": self.ticks, "overruns": self.overruns, "lag": self.last_lag,
                "max_lag": self.max_lag, "max_tick_delay": self.max_delay,
                "lag_p50": self.percentile("lag", 50), "lag_p99": self.percentile("lag", 99),
                "tick_delay_p99": self.percentile("delay", 99), "lag_limit": self.lag_limit}
