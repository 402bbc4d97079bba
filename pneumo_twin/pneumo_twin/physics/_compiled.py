"""Compiled (numba) twins of the plain-Python physics functions, for the compiled kernels.

The fluids pattern: each twin is ``njit`` applied to the very function of its physics module,
so an equation has one implementation and the physics modules import without numba. The
actuation-unit kernel (:mod:`pneumo_twin.models.unit_kernel`) calls these.

Offers (private to the kernels): ``_chamber_volumes``, ``_chamber_volume_rates``,
``_chamber_wall_area``, ``_stored_mass``, ``_internal_energy``,
``_pressure_from_internal_energy``, ``_temperature_from_internal_energy``,
``_convective_heat_rate``, ``_internal_energy_rate`` (:mod:`~pneumo_twin.physics.chamber`);
``_pneumatic_force``, ``_friction_force`` (``np.tanh`` compiles on scalars),
``_force_window_weight``, ``_piston_acceleration`` (:mod:`~pneumo_twin.physics.piston`).
A twin that no kernel calls is not kept.
"""

from numba import njit

from pneumo_twin.physics import chamber, piston

__all__ = []

_chamber_volumes = njit(cache=True)(chamber.chamber_volumes)
_chamber_volume_rates = njit(cache=True)(chamber.chamber_volume_rates)
_chamber_wall_area = njit(cache=True)(chamber.chamber_wall_area)
_stored_mass = njit(cache=True)(chamber.stored_mass)
_internal_energy = njit(cache=True)(chamber.internal_energy)
_pressure_from_internal_energy = njit(cache=True)(chamber.pressure_from_internal_energy)
_temperature_from_internal_energy = njit(cache=True)(chamber.temperature_from_internal_energy)
_convective_heat_rate = njit(cache=True)(chamber.convective_heat_rate)
_internal_energy_rate = njit(cache=True)(chamber.internal_energy_rate)

_pneumatic_force = njit(cache=True)(piston.pneumatic_force)
_friction_force = njit(cache=True)(piston.friction_force)
_force_window_weight = njit(cache=True)(piston.force_window_weight)
_piston_acceleration = njit(cache=True)(piston.piston_acceleration)
