"""Catalogue data and defaults of the energy-saving advisor.

Offers: CYLINDER_BORES, PISTON_ROD_DIAMETERS, TUBE_INNER_DIAMETERS, MIN_REGULATED_GAUGE_PRESSURE,
DEFAULT_MAX_SLOWDOWN, DEFAULT_FORCE_MARGIN, DEFAULT_DWELL_CUT, DEFAULT_TARIFF,
NO_SAVING_BELOW, smaller_bores, rod_diameter_for, valve_effective_diameter.

Sources
-------
- ISO 6432:2015, Pneumatic fluid power -- Single rod cylinders, 1 000 kPa (10 bar) series,
  bores from 8 mm to 25 mm -- Mounting dimensions: bores 8, 10, 12, 16, 20, 25 mm and their
  piston rods 4, 4, 6, 6, 8, 10 mm.
- ISO 15552:2018, Pneumatic fluid power -- Cylinders with detachable mountings, 1 000 kPa
  (10 bar) series, bores from 32 mm to 320 mm -- Basic, mounting and accessories dimensions:
  bores 32, 40, 50, 63, 80, 100, 125, 160, 200, 250, 320 mm and their piston rods 12, 16, 20,
  20, 25, 25, 32, 40, 40, 50, 63 mm.
- Polyurethane tubing, outer diameter x wall (FESTO PUN series, the common sizes of ISO 14743
  push-in fittings): 4 x 0.75, 6 x 1, 8 x 1.25, 10 x 1.5, 12 x 2, 16 x 2.5 mm, i.e. inner
  diameters 2.5, 4, 5.5, 7, 8, 11 mm.
"""

from __future__ import annotations

import math

from pneumo_twin.models.parameters import Tariff
from pneumo_twin.physics.constants import (GAS_CONSTANT, HEAT_CAPACITY_RATIO,
                                           ISO6358_REFERENCE_DENSITY,
                                           ISO6358_REFERENCE_TEMPERATURE)

__all__ = ["CYLINDER_BORES", "PISTON_ROD_DIAMETERS", "TUBE_INNER_DIAMETERS",
           "MIN_REGULATED_GAUGE_PRESSURE", "DEFAULT_MAX_SLOWDOWN", "DEFAULT_FORCE_MARGIN",
           "DEFAULT_DWELL_CUT", "DEFAULT_TARIFF", "NO_SAVING_BELOW", "smaller_bores",
           "rod_diameter_for", "valve_effective_diameter"]

PISTON_ROD_DIAMETERS = {
    # ISO 6432 (bore -> rod) [m]
    0.008: 0.004, 0.010: 0.004, 0.012: 0.006, 0.016: 0.006, 0.020: 0.008, 0.025: 0.010,
    # ISO 15552 (bore -> rod) [m]
    0.032: 0.012, 0.040: 0.016, 0.050: 0.020, 0.063: 0.020, 0.080: 0.025, 0.100: 0.025,
    0.125: 0.032, 0.160: 0.040, 0.200: 0.040, 0.250: 0.050, 0.320: 0.063,
}
"""Piston-rod diameter of each standard bore [m] (ISO 6432 and ISO 15552)."""

CYLINDER_BORES = tuple(sorted(PISTON_ROD_DIAMETERS))
"""Standard bores, ISO 6432 (8-25 mm) then ISO 15552 (32-320 mm) [m]."""

TUBE_INNER_DIAMETERS = (0.0025, 0.004, 0.0055, 0.007, 0.008, 0.011)
"""Inner diameters of the common polyurethane tubes 4, 6, 8, 10, 12, 16 mm OD [m]."""

MIN_REGULATED_GAUGE_PRESSURE = 0.5e5
"""Lowest outlet pressure of a unit's regulator, gauge [Pa] (0.5 bar: the low end of the usual
0.5-7 and 0.5-10 bar ranges); no pressure below p_a + this is advised."""

DEFAULT_MAX_SLOWDOWN = 0.05
"""Largest accepted growth of each motion time [-] (5 %)."""

DEFAULT_FORCE_MARGIN = 1.5
"""Required static pneumatic force over static load [-] (a load ratio of 2/3, inside the 50-70 %
that cylinder makers recommend for moving loads)."""

DEFAULT_DWELL_CUT = 0.10
"""Relative shortening of the dwell the dwell measure evaluates [-] (10 %)."""

DEFAULT_TARIFF = Tariff(price_per_kWh=0.20, currency="EUR")
"""Tariff used when the plant configures none: 0.20 EUR/kWh (assumed, of the order of EU
non-household prices 2023-2024) and ``Tariff``'s default grid factor."""

NO_SAVING_BELOW = 1e-3
"""A measure saving less than this fraction of E_c is reported as "no saving" [-]: below the
accuracy of a periodic cycle (periodicity tolerance 1e-4, integrator 1e-5) it means nothing."""


def smaller_bores(bore):
    """The standard bores below ``bore`` [m], largest first (ISO 6432 / ISO 15552)."""
    return tuple(b for b in reversed(CYLINDER_BORES) if b < bore * (1.0 - 1e-9))


def rod_diameter_for(bore):
    """Piston-rod diameter of the standard ``bore`` [m]."""
    return PISTON_ROD_DIAMETERS[bore]


def valve_effective_diameter(sonic_conductance):
    """Diameter of the round nozzle that chokes at the same mass flow as a valve way [m].

    Parameters
    ----------
    sonic_conductance : float
        ISO 6358 sonic conductance C [m^3/(s Pa)].

    Returns
    -------
    float
        ``sqrt(4 S / pi)`` with the effective area ``S = C rho_0 sqrt(R T_0) / psi*``,
        ``psi* = sqrt(gamma) (2 / (gamma + 1))^((gamma + 1) / (2 (gamma - 1)))`` [m].

    Notes
    -----
    Equates the ISO 6358 choked flow ``C p rho_0`` (at T_0) with the isentropic choked flow
    of a nozzle of area S (the 'S = 5 C' rule of thumb, C in dm^3/(s bar), S in mm^2). A
    valve-to-cylinder tube narrower than this would throttle more than the valve.

    Examples
    --------
    >>> round(valve_effective_diameter(4.4043e-8) * 1e3, 2)   # Metal Work SOV 35 SOB 00 [mm]
    5.31
    """
    gamma = HEAT_CAPACITY_RATIO
    choked = math.sqrt(gamma) * (2.0 / (gamma + 1.0)) ** ((gamma + 1.0) / (2.0 * (gamma - 1.0)))
    area = (sonic_conductance * ISO6358_REFERENCE_DENSITY
            * math.sqrt(GAS_CONSTANT * ISO6358_REFERENCE_TEMPERATURE) / choked)
    return math.sqrt(4.0 * area / math.pi)
