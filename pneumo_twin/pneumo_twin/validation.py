"""Argument checks shared by the physics and model functions: one ``DomainError`` per bad value.

Offers: ``require_range``, ``require_positive``, ``require_parameter``, ``require_choice``,
``as_scalar_or_array``.

The allowed range of a plant parameter has one source, the ``quantity(...)`` metadata of its
field in :mod:`pneumo_twin.models.parameters`: ``require_parameter`` reads it, so a function
that takes a critical pressure ratio accepts exactly what a configuration file may hold. The
range text of every error is written by ``parameters.range_text`` (``'in (0, 1)'``,
``'> 0 Pa'``).
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any

import numpy as np

from pneumo_twin.errors import DomainError
from pneumo_twin.models.parameters import range_text

__all__ = ["require_range", "require_positive", "require_parameter", "require_choice",
           "as_scalar_or_array"]


def _is_number(value: Any) -> bool:
    return (isinstance(value, (int, float, np.integer, np.floating))
            and not isinstance(value, (bool, np.bool_)))


def require_range(name: str, value: Any, *, gt: float | None = None, ge: float | None = None,
                  lt: float | None = None, le: float | None = None, unit: str = "-") -> float:
    """``value`` as a float when it is a finite number within the bounds, else ``DomainError``.

    Parameters
    ----------
    name : str
        Argument name used in the error (``"orifice.critical_pressure_ratio"``).
    value : float
        The value to check (a bool is not a number here).
    gt, ge, lt, le : float, optional
        Exclusive and inclusive bounds; none of them: any finite number.
    unit : str
        Unit shown with the range (``"-"`` for none).

    Returns
    -------
    float
        The value.

    Raises
    ------
    DomainError
        ``name = value: must be <range>``.

    Examples
    --------
    >>> require_range("b", 0.27, gt=0, lt=1)
    0.27
    >>> require_range("b", 1.0, gt=0, lt=1)
    Traceback (most recent call last):
    ...
    pneumo_twin.errors.DomainError: b = 1.0: must be in (0, 1)
    """
    ok = _is_number(value) and math.isfinite(value)
    ok = ok and (gt is None or value > gt) and (ge is None or value >= ge)
    ok = ok and (lt is None or value < lt) and (le is None or value <= le)
    if not ok:
        bounds = {"gt": gt, "ge": ge, "lt": lt, "le": le}
        raise DomainError(name, value, range_text(bounds, unit))
    return float(value)


def require_positive(name: str, value: Any, unit: str = "-", *,
                     allow_zero: bool = False) -> float:
    """``value`` as a float when it is a finite number > 0 (>= 0 with ``allow_zero``).

    Raises
    ------
    DomainError
        ``name = value: must be > 0 <unit>``.
    """
    # Fast path for the common case (called per block by the live model).
    if type(value) is float and value < math.inf and (value >= 0.0 if allow_zero
                                                      else value > 0.0):
        return value
    if allow_zero:
        return require_range(name, value, ge=0.0, unit=unit)
    return require_range(name, value, gt=0.0, unit=unit)


def require_parameter(parameter_set: type, field_name: str, value: Any,
                      name: str | None = None) -> float:
    """Check ``value`` against the range of ``parameter_set.field_name`` in its metadata.

    Parameters
    ----------
    parameter_set : type
        A parameter dataclass of :mod:`pneumo_twin.models.parameters` (``ValveWay``).
    field_name : str
        The field whose ``quantity(...)`` bounds apply (``"critical_pressure_ratio"``).
    value : float
        The value to check.
    name : str, optional
        Name in the error (default: ``field_name``).

    Returns
    -------
    float
        The value.
    """
    meta = {f.name: f.metadata for f in dataclasses.fields(parameter_set)}[field_name]
    bounds = meta["bounds"]
    unit = meta["unit"]
    return require_range(field_name if name is None else name, value, unit=unit,
                         **{key: bound for key, bound in bounds.items() if bound is not None})


def as_scalar_or_array(value: Any) -> float | np.ndarray:
    """A Python float for a 0-d result, a float array otherwise."""
    value = np.asarray(value, dtype=float)
    return float(value) if value.ndim == 0 else value


def require_choice(name: str, value: Any, choices: tuple[str, ...]) -> Any:
    """``value`` when it is one of ``choices``, else ``DomainError``.

    Raises
    ------
    DomainError
        ``name = value: must be one of <choices>``.

    Examples
    --------
    >>> require_choice("friction", "haaland", ("none", "blasius", "haaland"))
    'haaland'
    >>> require_choice("side", "top", ("left", "right"))
    Traceback (most recent call last):
    ...
    pneumo_twin.errors.DomainError: side = 'top': must be one of left, right
    """
    if value not in choices:
        raise DomainError(name, value, "one of " + ", ".join(choices))
    return value
