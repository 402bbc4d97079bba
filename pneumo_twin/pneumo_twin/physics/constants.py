"""Physical constants and ISO 6358 reference conditions used by the physics core.

Offers: GAS_CONSTANT, HEAT_CAPACITY_RATIO, ISOCHORIC_HEAT_CAPACITY, ISOBARIC_HEAT_CAPACITY,
ISO6358_REFERENCE_DENSITY, ISO6358_REFERENCE_TEMPERATURE, STANDARD_GRAVITY,
STANDARD_AMBIENT_PRESSURE, STANDARD_AMBIENT_TEMPERATURE.

Notes
-----
Air is a perfect gas with constant specific heats (paper Section 2.2.2). The specific gas
constant is the dry-air value R = 287.05 J/(kg K) (molar gas constant 8.31446 J/(mol K) over
the dry-air molar mass 28.9647 g/mol, rounded); the paper does not state its value, and its
tables of t_r reproduce with this one (tau_pbeta of Eq. 33 at T = 293.15 K).

References
----------
ISO 6358-1:2013, Pneumatic fluid power -- Determination of flow-rate characteristics of
components using compressible fluids -- Part 1 (reference density and temperature, ANR).
"""

__all__ = [
    "GAS_CONSTANT", "HEAT_CAPACITY_RATIO", "ISOCHORIC_HEAT_CAPACITY", "ISOBARIC_HEAT_CAPACITY",
    "ISO6358_REFERENCE_DENSITY", "ISO6358_REFERENCE_TEMPERATURE", "STANDARD_GRAVITY",
    "STANDARD_AMBIENT_PRESSURE", "STANDARD_AMBIENT_TEMPERATURE",
]

GAS_CONSTANT = 287.05
"""Specific gas constant of dry air R [J/(kg K)]."""

HEAT_CAPACITY_RATIO = 1.4
"""Ratio of specific heats gamma = c_p / c_v of air [-]."""

ISOCHORIC_HEAT_CAPACITY = GAS_CONSTANT / (HEAT_CAPACITY_RATIO - 1.0)
"""Specific isochoric heat capacity c_v = R / (gamma - 1) [J/(kg K)]."""

ISOBARIC_HEAT_CAPACITY = HEAT_CAPACITY_RATIO * ISOCHORIC_HEAT_CAPACITY
"""Specific isobaric heat capacity c_p = gamma R / (gamma - 1) [J/(kg K)]."""

ISO6358_REFERENCE_DENSITY = 1.185
"""ISO 6358 reference air density rho_0 (ANR: 100 kPa, 20 degC, 65 % RH) [kg/m^3]."""

ISO6358_REFERENCE_TEMPERATURE = 293.15
"""ISO 6358 reference temperature T_0 [K]."""

STANDARD_GRAVITY = 9.80665
"""Standard acceleration of gravity g [m/s^2]."""

STANDARD_AMBIENT_PRESSURE = 101325.0
"""Standard atmosphere, absolute [Pa]."""

STANDARD_AMBIENT_TEMPERATURE = 293.15
"""Ambient temperature used when none is given [K]."""
