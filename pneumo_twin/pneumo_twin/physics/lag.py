"""First-order lag: the exact step of ``tau dy/dt = y* - y`` with the input held.

Offers: ``first_order_lag`` (plain Python; a kernel takes ``numba.njit(first_order_lag)``).

Used for the supply filter of the ROS twin (:class:`pneumo_twin.models.coupling.SupplyFilter`),
and fit for the regulator poppet and any other lagged quantity: one formula, exact for an input
held over the step (zero-order hold), so the result does not depend on how a span is cut into
steps.
"""

import math

__all__ = ["first_order_lag"]


def first_order_lag(value, target, time_step, time_constant):
    """Advance a first-order lag by one step with its input held.

    Parameters
    ----------
    value : float
        Output y at the start of the step (any unit).
    target : float
        Input y*, held over the step (same unit).
    time_step : float
        Step dt [s]; a negative step counts as 0.
    time_constant : float
        tau [s]; tau <= 0 is no lag (the output jumps to the input).

    Returns
    -------
    float
        ``y* + (y - y*) exp(-dt / tau)`` (same unit).

    Examples
    --------
    One time constant covers 63.2 % of the distance to the input:

    >>> round(first_order_lag(0.0, 1.0, 0.5, 0.5), 4)
    0.6321
    >>> first_order_lag(2.0, 5.0, 0.1, 0.0)
    5.0
    """
    if time_constant <= 0.0:
        return target
    weight = -math.expm1(-max(time_step, 0.0) / time_constant)
    return value + weight * (target - value)

