"""The paper's procedure end to end, offline: air mass per cycle -> electrical energy per cycle.

For every actuation unit of a plant: the periodic work cycle of the dynamic model (steps 1a-3a
of the paper's Figure 5), the air mass per the plant's accounting, E_c = e_m m_c with e_m at the
compressor's operating point (Eq. 30-31), the traditional steady-state E_ss, E_r = E_c / E_ss,
tau_pbeta (Eq. 33) and t_r = t_d / tau_pbeta; then totals per machine and for the plant, and
the projection over production hours.

Offers: UnitAssessment, PlantAssessment, assess_unit, assess_plant.

Notes
-----
The supply of each unit is the machine's constant p_s (the paper's DTVA model, Section 3).
Totals per cycle add one cycle of every unit; totals per hour and per year add each unit at its
own cycle rate.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from pneumo_twin.models.measured import plant_specific_energy
from pneumo_twin.physics.energy import (EnergyProjection, cycle_energy, energy_ratio,
                                        project_energy_for, steady_state_air_mass,
                                        unit_time_ratio)

__all__ = ["UnitAssessment", "PlantAssessment", "assess_unit", "assess_plant"]


@dataclass(frozen=True)
class UnitAssessment:
    """Energy assessment of one actuation unit's periodic work cycle.

    Masses [kg], energies [J], times [s], pressures absolute [Pa].
    """

    machine: str
    unit: str
    load_case: str
    accounting: str
    air_mass: float
    supply_port_mass: float
    chamber_beta_discharge_mass: float
    specific_energy: float
    energy: float
    steady_state_mass: float
    steady_state_energy: float
    energy_ratio: float
    tau_pbeta: float
    time_ratio: float
    period: float
    forward_motion_time: float
    backward_motion_time: float
    max_forward_velocity: float
    forward_velocity_target: float | None
    residual_beta_pressure: float
    beta_orifice_conductance: float
    supply_pressure: float
    projection: EnergyProjection = field(repr=False)

    def as_dict(self):
        """The figures keyed ``name_unit`` (the ``pneumo-twin assess`` JSON keys)."""
        out = {
            "machine": self.machine, "unit": self.unit, "load_case": self.load_case,
            "accounting": self.accounting,
            "air_mass_per_cycle_kg": self.air_mass,
            "supply_port_mass_per_cycle_kg": self.supply_port_mass,
            "chamber_beta_discharge_mass_per_cycle_kg": self.chamber_beta_discharge_mass,
            "specific_energy_J_per_kg": self.specific_energy,
            "energy_per_cycle_J": self.energy,
            "steady_state_air_mass_per_cycle_kg": self.steady_state_mass,
            "steady_state_energy_per_cycle_J": self.steady_state_energy,
            "energy_ratio": self.energy_ratio,
            "tau_pbeta_s": self.tau_pbeta,
            "time_ratio": self.time_ratio,
            "cycle_period_s": self.period,
            "forward_motion_time_s": self.forward_motion_time,
            "backward_motion_time_s": self.backward_motion_time,
            "max_forward_velocity_m_s": self.max_forward_velocity,
            "forward_velocity_target_m_s": self.forward_velocity_target,
            "residual_beta_pressure_Pa": self.residual_beta_pressure,
            "beta_orifice_conductance_m3_per_s_Pa": self.beta_orifice_conductance,
            "supply_pressure_Pa": self.supply_pressure,
        }
        projection = self.projection.as_dict()
        out.update({key: value for key, value in projection.items()
                    if key.startswith(("energy_per_", "cost_", "cycles_per", "currency"))})
        return out


@dataclass(frozen=True)
class PlantAssessment:
    """Every unit's assessment and the totals of its machines and of the plant."""

    plant: str
    units: tuple[UnitAssessment, ...]
    specific_energy: float
    distribution_pressure: float

    def totals(self, machine=None):
        """Sums over the units of ``machine`` (or the plant): per cycle [kg, J], per hour and
        per year [kWh], and cost per year when a tariff is configured."""
        units = [u for u in self.units if machine is None or u.machine == machine]
        out = {
            "air_mass_per_cycle_kg": sum(u.air_mass for u in units),
            "energy_per_cycle_J": sum(u.energy for u in units),
            "steady_state_energy_per_cycle_J": sum(u.steady_state_energy for u in units),
            "energy_per_hour_kWh": sum(u.projection.per_hour_kwh for u in units),
            "energy_per_year_kWh": sum(u.projection.per_year_kwh for u in units),
        }
        out["energy_ratio"] = energy_ratio(out["energy_per_cycle_J"],
                                           out["steady_state_energy_per_cycle_J"])
        costs = [u.projection.cost_per_year for u in units]
        if units and all(cost is not None for cost in costs):
            out["cost_per_year"] = sum(costs)
        return out

    @property
    def machines(self):
        """Machine names in configuration order."""
        return list(dict.fromkeys(u.machine for u in self.units))


def assess_unit(plant, machine, unit, specific_energy, *, simulate=None):
    """Assess one unit of ``plant`` at the machine's constant supply pressure.

    Parameters
    ----------
    plant, machine, unit : Plant, Machine, ActuationUnit
        The parameter sets (``unit`` belongs to ``machine``).
    specific_energy : float
        e_m at the compressor's operating point [J/kg] (Eq. 30).
    simulate : callable, optional
        ``simulate(unit, ambient, supply_pressure, supply_temperature) -> CycleResult``;
        default :func:`pneumo_twin.models.work_cycle.simulate_work_cycle`.

    Returns
    -------
    UnitAssessment
    """
    if simulate is None:
        from pneumo_twin.models.work_cycle import simulate_work_cycle

        def simulate(unit, ambient, supply_pressure, supply_temperature):
            return simulate_work_cycle(unit, ambient, supply_pressure=supply_pressure,
                                       supply_temperature=supply_temperature)

    ambient = plant.ambient
    result = simulate(unit, ambient, machine.supply_pressure, machine.supply_temperature)
    resolved = result.unit
    supply_port_mass = result.supply_mass
    chamber_mass = result.chamber_beta_discharged_mass
    air_mass = chamber_mass if plant.accounting == "chamber_beta_discharge" else supply_port_mass
    temperature = ambient.temperature
    steady_mass = steady_state_air_mass(resolved, machine.supply_pressure, ambient.pressure,
                                        temperature, accounting=plant.accounting)
    energy = cycle_energy(specific_energy, air_mass)
    steady_energy = cycle_energy(specific_energy, steady_mass)
    orifice = resolved.throttle_beta.orifice.sonic_conductance
    tau, t_r = unit_time_ratio(resolved, temperature, orifice_conductance=orifice)
    return UnitAssessment(
        machine=machine.name, unit=unit.name, load_case=unit.load_case,
        accounting=plant.accounting, air_mass=air_mass, supply_port_mass=supply_port_mass,
        chamber_beta_discharge_mass=chamber_mass, specific_energy=specific_energy,
        energy=energy, steady_state_mass=steady_mass, steady_state_energy=steady_energy,
        energy_ratio=energy_ratio(energy, steady_energy), tau_pbeta=tau, time_ratio=t_r,
        period=result.period, forward_motion_time=result.forward_motion_time,
        backward_motion_time=result.backward_motion_time,
        max_forward_velocity=result.max_forward_velocity,
        forward_velocity_target=unit.work_cycle.forward_velocity_target,
        residual_beta_pressure=result.residual_chamber_pressure_beta,
        beta_orifice_conductance=orifice, supply_pressure=machine.supply_pressure,
        projection=project_energy_for(energy, result.period, plant.operation, plant.tariff))


def assess_plant(plant, *, progress=None):
    """Assess every unit of ``plant``.

    Parameters
    ----------
    plant : Plant
        A validated plant (relative record paths already resolved by the loader).
    progress : callable, optional
        ``progress(done, total, label)`` called before each unit and at the end.

    Returns
    -------
    PlantAssessment

    Raises
    ------
    DomainError, RecordError
        When the compressor's record cannot be analysed or p_d lies outside its range.
    """
    specific_energy = plant_specific_energy(plant)
    pairs = plant.units()
    assessments = []
    for index, (machine, unit) in enumerate(pairs):
        if progress:
            progress(index, len(pairs), f"{machine.name}/{unit.name}")
        assessments.append(assess_unit(plant, machine, unit, specific_energy))
    if progress:
        progress(len(pairs), len(pairs), "done")
    return PlantAssessment(plant=plant.name, units=tuple(assessments),
                           specific_energy=specific_energy,
                           distribution_pressure=plant.distribution_pressure)
