"""The paper's procedure end to end, offline: air mass per cycle -> electrical energy per cycle.

For every actuation unit of a plant: the periodic work cycle of the dynamic model (steps 1a-3a
of the paper's Figure 5), the air mass per the plant's accounting, E_c = e_m m_c with e_m at the
compressor's operating point (Eq. 30-31), the traditional steady-state E_ss, E_r = E_c / E_ss,
tau_pbeta (Eq. 33) and t_r = t_d / tau_pbeta; then totals per machine and for the plant, and
the projection over production hours.

Offers: UnitAssessment, PlantAssessment, assess_unit, assess_machine_extended, assess_plant,
MODELS, EXTENDED_CYCLES.

Notes
-----
Two supply models (``MODELS``), named as ``Machine.supply_model``. ``ideal``: each unit alone
at the machine's constant p_s (the paper's DTVA model, Section 3; ``dtva`` is accepted as an
alias). ``extended``: the whole machine co-simulated with its
regulator, pipes and vessel (Section 4.2, :mod:`pneumo_twin.models.machine`, line coupling),
so its units share and disturb one supply; the air mass of a unit is the mean over its cycles
after the first (``EXTENDED_CYCLES``: units with different periods never repeat exactly).
``auto`` takes each machine's ``supply_model``. E_ss, tau_pbeta and t_r are the same in both:
the steady-state method knows nothing of the supply dynamics.
Totals per cycle add one cycle of every unit; totals per hour and per year add each unit at its
own cycle rate.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

from pneumo_twin.errors import DomainError
from pneumo_twin.models.measured import plant_specific_energy
from pneumo_twin.models.parameters import ActuationUnit, Machine, Plant
from pneumo_twin.physics.energy import (EnergyProjection, cycle_energy, energy_ratio,
                                        project_energy_for, steady_state_air_mass,
                                        unit_time_ratio)

__all__ = ["UnitAssessment", "PlantAssessment", "assess_unit", "assess_machine_extended",
           "assess_plant", "MODELS", "MODEL_ALIASES", "EXTENDED_CYCLES"]

MODELS = ("auto", "ideal", "extended")
"""Supply models of the assessment: each machine's own, constant p_s, or the Section 4.2
supply."""

MODEL_ALIASES = {"dtva": "ideal"}
"""Older spellings of ``MODELS`` entries still accepted (``assess --model dtva``)."""

EXTENDED_CYCLES = 4
"""Cycles of every unit in an extended assessment; the first (from rest) is not counted."""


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
    model: str = "ideal"

    def as_dict(self) -> dict:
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
            "supply_model": self.model,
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

    def totals(self, machine: str | None = None) -> dict:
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
    def machines(self) -> list[str]:
        """Machine names in configuration order."""
        return list(dict.fromkeys(u.machine for u in self.units))


def assess_unit(plant: Plant, machine: Machine, unit: ActuationUnit, specific_energy: float, *,
                simulate: Callable | None = None) -> UnitAssessment:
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
        from pneumo_twin.models.throttle_target import resolve_unit
        from pneumo_twin.models.work_cycle import simulate_work_cycle

        def simulate(unit, ambient, supply_pressure, supply_temperature):
            unit = resolve_unit(unit, ambient, supply_pressure=supply_pressure,
                                supply_temperature=supply_temperature)
            return simulate_work_cycle(unit, ambient, supply_pressure=supply_pressure,
                                       supply_temperature=supply_temperature)

    result = simulate(unit, plant.ambient, machine.supply_pressure, machine.supply_temperature)
    return _assessment(
        plant, machine, unit, result.unit, specific_energy, model="ideal",
        supply_port_mass=result.supply_mass, chamber_mass=result.chamber_beta_discharged_mass,
        period=result.period, forward_motion_time=result.forward_motion_time,
        backward_motion_time=result.backward_motion_time,
        max_forward_velocity=result.max_forward_velocity,
        residual_beta_pressure=result.residual_chamber_pressure_beta)


def assess_machine_extended(plant: Plant, machine: Machine, specific_energy: float, *,
                            cycles: int = EXTENDED_CYCLES) -> list[UnitAssessment]:
    """Assess every unit of ``machine`` with its Section 4.2 supply, co-simulated as a whole.

    Parameters
    ----------
    plant, machine : Plant, Machine
        The parameter sets; the machine needs its ``regulator``, ``inlet_pipe``, ``vessel``
        and every unit's ``supply_pipe``.
    specific_energy : float
        e_m at the compressor's operating point [J/kg] (Eq. 30).
    cycles : int
        Cycles of every unit, >= 2; the masses, times and velocities are the means over the
        cycles after the first.

    Returns
    -------
    list of UnitAssessment
        In the machine's unit order, ``model = "extended"``.

    Raises
    ------
    DomainError
        A machine without the extended supply's parts (naming the missing key).
    """
    import numpy as np

    from pneumo_twin.models.machine import MachineCoSimulation

    if int(cycles) < 2:
        raise DomainError("cycles", cycles, ">= 2")
    simulation = MachineCoSimulation(plant, machine, supply_model="extended")
    result = simulation.run(cycles=int(cycles))
    out = []
    for unit, resolved in zip(machine.units, simulation.units):
        records = result.cycles[unit.name][1:int(cycles)]

        def mean(name, records=records):
            return float(np.mean([getattr(record, name) for record in records]))
        out.append(_assessment(
            plant, machine, unit, resolved, specific_energy, model="extended",
            supply_port_mass=mean("supply_port_mass"),
            chamber_mass=mean("chamber_beta_discharge_mass"), period=mean("period"),
            forward_motion_time=mean("forward_motion_time"),
            backward_motion_time=mean("backward_motion_time"),
            max_forward_velocity=mean("max_forward_velocity"),
            residual_beta_pressure=mean("residual_beta_pressure")))
    return out


def _assessment(plant, machine, unit, resolved, specific_energy, *, model, supply_port_mass,
                chamber_mass, period, forward_motion_time, backward_motion_time,
                max_forward_velocity, residual_beta_pressure):
    """The UnitAssessment of one unit's cycle figures (Eq. 30-33; E_ss at the nominal p_s)."""
    ambient = plant.ambient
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
        period=period, forward_motion_time=forward_motion_time,
        backward_motion_time=backward_motion_time, max_forward_velocity=max_forward_velocity,
        forward_velocity_target=unit.work_cycle.forward_velocity_target,
        residual_beta_pressure=residual_beta_pressure, beta_orifice_conductance=orifice,
        supply_pressure=machine.supply_pressure, model=model,
        projection=project_energy_for(energy, period, plant.operation, plant.tariff))


def _warn_weak_supply(machine, temperature):
    """Warn (``warnings``) for each unit whose supply lies where DTVA misestimates E_c by more
    than ``DTVA_ERROR_LIMIT_PCT`` (``supply_network.dtva_misestimates``)."""
    import warnings

    from pneumo_twin.models.supply_network import (DTVA_ERROR_LIMIT_PCT,
                                                   DTVA_RELIABLE_CONDUCTANCE_RATIO,
                                                   dtva_misestimates, supply_conductance_ratio)

    for unit in machine.units:
        if dtva_misestimates(machine, unit, temperature):
            ratio = supply_conductance_ratio(machine, unit, temperature)
            warnings.warn(
                f"{machine.name}/{unit.name}: supply conductance / valve conductance = "
                f"{ratio:.2f} < {DTVA_RELIABLE_CONDUCTANCE_RATIO:g}: the constant-p_s (DTVA) "
                f"model may misestimate E_c by more than {DTVA_ERROR_LIMIT_PCT:g} % "
                f"(docs/extended.md, supply map); assess it with the extended supply model",
                stacklevel=3)


def assess_plant(plant: Plant, *, progress: Callable[[int, int, str], None] | None = None,
                 model: str = "auto") -> PlantAssessment:
    """Assess every unit of ``plant``.

    Parameters
    ----------
    plant : Plant
        A validated plant (relative record paths already resolved by the loader).
    progress : callable, optional
        ``progress(done, total, label)`` called before each unit (each extended machine) and
        at the end.
    model : {"auto", "ideal", "extended"}
        Supply model (``MODELS``; ``"dtva"`` is an alias of ``"ideal"``); ``auto``: each
        machine's ``supply_model``.

    Returns
    -------
    PlantAssessment

    Raises
    ------
    DomainError, RecordError
        When the compressor's record cannot be analysed or p_d lies outside its range.

    Warns
    -----
    UserWarning
        For each unit whose supply (regulator and supply pipe) is weak enough for DTVA to
        misestimate its E_c by more than 5 % (``supply_network.dtva_misestimates``).
    """
    model = MODEL_ALIASES.get(model, model)
    if model not in MODELS:
        raise DomainError("model", model, "one of " + ", ".join(MODELS))
    specific_energy = plant_specific_energy(plant)
    total = len(plant.units())
    assessments = []
    for machine in plant.machines:
        _warn_weak_supply(machine, plant.ambient.temperature)
        extended = model == "extended" or (model == "auto"
                                           and machine.supply_model == "extended")
        if extended:
            if progress:
                progress(len(assessments), total, f"{machine.name}: {len(machine.units)} "
                                                  "units with the extended supply")
            assessments.extend(assess_machine_extended(plant, machine, specific_energy))
            continue
        for unit in machine.units:
            if progress:
                progress(len(assessments), total, f"{machine.name}/{unit.name}")
            assessments.append(assess_unit(plant, machine, unit, specific_energy))
    if progress:
        progress(total, total, "done")
    return PlantAssessment(plant=plant.name, units=tuple(assessments),
                           specific_energy=specific_energy,
                           distribution_pressure=plant.distribution_pressure)
