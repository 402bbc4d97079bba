"""How a machine's actuation units and their supply are coupled in blocks, offline and live.

Block by block: over a block of length ``h`` every unit advances with its supply inputs held;
then the supply advances over the same block with each unit's mean draw,
``(m_E(t + h) - m_E(t)) / h`` (the difference of the unit's cumulative supply-port mass over
the block, so the supply delivers exactly the mass the units drew). ``h`` is a whole number of
supply time steps. Two ways to hold the supply (``COUPLINGS``):

``line`` (transmission-line coupling, as fluid-power co-simulation couples components through
their lines): a unit sees its supply pipe's *wave pressure* p_w (the pipe-end pressure at zero
draw, the wave arriving along the pipe) and the pipe's characteristic impedance Z = a / A, and
its valve inlet sees ``p_s = p_w - Z q``, solved with the supply-way flow q inside every
right-hand side (:func:`~pneumo_twin.physics.components.line_coupled_supply_flow`). The unit's
own draw lowers its p_s at once, as the expansion wave it sends up the pipe does; what it takes
from the network is the incoming wave only, which its own draw does not change to first order.
Over a block the unit sees p_w as a first-order hold delayed by one block: linear from the
network's value at the start of the previous block to its value at the start of this one
(``ActuationUnitModel.advance(..., supply_pressure_end=...)``), so p_w is continuous and the
unit's integrator runs on across blocks without restarting; temperature and Z are held per
block. The coupling is stable at any block length, and the block is a delay of the incoming
wave. Held (zero-order) p_w over 1 ms blocks, the former scheme, amplified the supply pipes'
acoustic ringing and restarted the unit's step size at every block (``docs/extended.md``,
block study).

``filter``: a unit holds the valve-inlet pressure itself, through a first-order low-pass filter
(``SupplyFilter``). Without the filter this explicit coupling is unstable (the pipe end answers
a step of draw with an acoustic pressure step ``a / A`` per kg/s, and a valve near pressure
equalisation changes its flow by more than ``A / a`` per pascal of p_s); the filter removes the
acoustic swings and tolerates a transport delay between the unit and its supply, which is what
a unit in another process than its distribution needs.

Measured figures (block length, grid, filter against line): ``docs/extended.md`` and
``docs/interface.md``.

Offers: COUPLINGS, DEFAULT_COUPLING, DEFAULT_COUPLING_INTERVAL, DEFAULT_LINE_COUPLING_INTERVAL,
LINE_BLOCK_CELLS, line_coupling_interval, DEFAULT_SUPPLY_FILTER_TIME, DEFAULT_GRID_SPACING,
MAX_WAVE_SPEED, supply_time_step, SupplyFilter, initial_supply_state.
"""

from __future__ import annotations

import math

import numpy as np

from pneumo_twin.errors import DomainError
from pneumo_twin.models.parameters import Ambient, Machine
from pneumo_twin.physics.lag import first_order_lag

__all__ = ["COUPLINGS", "DEFAULT_COUPLING", "DEFAULT_COUPLING_INTERVAL",
           "DEFAULT_LINE_COUPLING_INTERVAL", "LINE_BLOCK_CELLS", "line_coupling_interval",
           "DEFAULT_SUPPLY_FILTER_TIME", "DEFAULT_GRID_SPACING", "MAX_WAVE_SPEED",
           "supply_time_step", "SupplyFilter", "initial_supply_state"]

DEFAULT_COUPLING_INTERVAL = 2e-3
"""Coupling block of the co-simulation [s] (also the SupplyDraw sample period of the twin)."""

COUPLINGS = ("line", "filter")
"""How the units see the supply: ``line``, the supply pipe's wave pressure and impedance,
p_s = p_w - Z q solved with each unit's supply-way flow (transmission-line coupling); ``filter``,
the valve-inlet pressure held over a block through ``SupplyFilter`` (what the ROS twin does
across its transport delay)."""

DEFAULT_COUPLING = "line"

DEFAULT_LINE_COUPLING_INTERVAL = 5e-4
"""Longest coupling block of the line coupling [s]: the wave pressure reaches the units one
block late (first-order hold), so the block is a delay; see ``line_coupling_interval`` and the
block study in ``docs/extended.md``."""

LINE_BLOCK_CELLS = 6
"""Longest line-coupling block in supply-grid transits, ``LINE_BLOCK_CELLS * dx / MAX_WAVE_SPEED``
(0.43 ms on the 40 mm live grid, 0.11 ms on the paper's 10 mm).

Why: the network reflects the wave arriving at a pipe end at once, while the unit answers the
wave of one block earlier, so the end's reflection is ``1 - 2 beta exp(-i omega h)`` with
``beta = Z G / (1 + Z G)`` (G the unit's linearised conductance): above 1 in magnitude near
``omega h = pi``. Frequencies the grid resolves (up to about ``a / (8 dx)``) must stay below
``1 / (2 h)``, or the coupling pumps the pipes' acoustic ringing."""


def line_coupling_interval(machine: Machine,
                           grid_spacing: float | None = None) -> float:
    """Default block of the line coupling [s].

    ``DEFAULT_LINE_COUPLING_INTERVAL``, shortened to ``LINE_BLOCK_CELLS`` grid transits
    (``grid_spacing``, default ``DEFAULT_GRID_SPACING``) and to the one-way wave transit
    ``L / MAX_WAVE_SPEED`` of the shortest supply pipe (the delayed wave must not lag the
    pipe's own reflections).

    Parameters
    ----------
    machine : Machine
    grid_spacing : float, optional
        Supply pipe cell width [m], > 0.
    """
    interval = DEFAULT_LINE_COUPLING_INTERVAL
    if machine.supply_model == "extended":
        spacing = DEFAULT_GRID_SPACING if grid_spacing is None else float(grid_spacing)
        if not (math.isfinite(spacing) and spacing > 0):
            raise DomainError("grid_spacing", spacing, "> 0 m")
        interval = min(interval, LINE_BLOCK_CELLS * spacing / MAX_WAVE_SPEED)
        pipes = [unit.supply_pipe.length for unit in machine.units if unit.supply_pipe]
        if pipes:
            interval = min(interval, min(pipes) / MAX_WAVE_SPEED)
    return interval

DEFAULT_SUPPLY_FILTER_TIME = 0.1
"""Time constant of the valve-inlet pressure filter between supply and units [s] (see the
module notes)."""

DEFAULT_GRID_SPACING = 0.04
"""Cell width of the supply pipes in the twin [m]: four times the paper's 10 mm, which does not
run in real time on two cores; per-cycle masses within 0.02 % of 5 mm (``docs/extended.md``,
grid study)."""


MAX_WAVE_SPEED = 560.0
"""Largest |u| + a the supply time step is sized for [m/s]: a = 343 m/s at 293 K plus a flow
velocity up to about 217 m/s, which a filling chamber's draw reaches at the end of an 8 mm
supply pipe (the paper's 2e-5 s at 10 mm, Courant 1 at 500 m/s, is refused by the CFL check at
the default plant's unit_c)."""


def supply_time_step(grid_spacing: float,
                     coupling_interval: float = DEFAULT_COUPLING_INTERVAL) -> float:
    """Largest supply time step <= ``grid_spacing / MAX_WAVE_SPEED`` that divides the coupling
    interval into whole steps [s].

    Parameters
    ----------
    grid_spacing : float
        Supply pipe cell width [m], > 0.
    coupling_interval : float
        Coupling block [s], > 0.
    """
    if not (math.isfinite(grid_spacing) and grid_spacing > 0):
        raise DomainError("grid_spacing", grid_spacing, "> 0 m")
    if not (math.isfinite(coupling_interval) and coupling_interval > 0):
        raise DomainError("coupling_interval", coupling_interval, "> 0 s")
    largest = grid_spacing / MAX_WAVE_SPEED
    return coupling_interval / math.ceil(coupling_interval / largest * (1.0 - 1e-12))


class SupplyFilter:
    """First-order low-pass filter of the valve-inlet pressure and temperature a unit holds.

    Parameters
    ----------
    time_constant : float
        tau [s], >= 0 (0: no filtering).
    pressure : float or ndarray
        Initial pressure, absolute [Pa].
    temperature : float or ndarray
        Initial temperature [K].

    Notes
    -----
    ``update(p, T, dt)`` moves the output by ``1 - exp(-dt / tau)`` of its distance to the
    input, the exact response of the filter to an input held over ``dt``.
    """

    def __init__(self, time_constant: float, pressure: float, temperature: float):
        if not (math.isfinite(time_constant) and time_constant >= 0):
            raise DomainError("supply_filter_time", time_constant, ">= 0 s")
        self.time_constant = float(time_constant)
        self.pressure = np.array(pressure, dtype=float) if np.ndim(pressure) else float(pressure)
        self.temperature = (np.array(temperature, dtype=float) if np.ndim(temperature)
                            else float(temperature))

    def update(self, pressure, temperature, dt: float):
        """Feed an input held over ``dt`` [s] (floats, or arrays of one value per unit);
        return the filtered ``(pressure, temperature)``."""
        self.pressure = first_order_lag(self.pressure, pressure, dt, self.time_constant)
        self.temperature = first_order_lag(self.temperature, temperature, dt,
                                           self.time_constant)
        return self.pressure, self.temperature


def initial_supply_state(machine: Machine, ambient: Ambient) -> tuple[float, float]:
    """``(pressure [Pa abs], temperature [K])`` at the valve inlets before any draw.

    Ideal supply: ``machine.supply_pressure`` and ``supply_temperature``; extended: the network's
    initial state, the regulator set pressure at the ambient temperature.
    """
    if machine.supply_model == "extended" and machine.regulator is not None:
        return float(machine.regulator.set_pressure), float(ambient.temperature)
    return float(machine.supply_pressure), float(machine.supply_temperature)
