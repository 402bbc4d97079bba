"""Parameter sets of a pneumatic plant, as frozen dataclasses.

Every numeric field carries its unit and its allowed range in the field metadata; the same
metadata validates programmatic construction (``__post_init__`` raises
:class:`~pneumo_twin.errors.DomainError`) and YAML loading (:mod:`pneumo_twin.config`, which
reports every problem with its file and key path). All pressures are absolute [Pa].

Offers: Ambient, ValveWay, ThrottleValve, Pipe, Cylinder, ForceWindow, Load, HeatExchange,
WorkCycle, ActuationUnit, Regulator, Vessel, Machine, SpecificPowerSource, Compressor,
Operation, Tariff, Plant, quantity.

Sign conventions: chamber alpha pushes the piston forward (x increasing), chamber beta pushes it
back; an external force is positive when it opposes the forward motion (paper Eq. 1).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

from pneumo_twin.errors import DomainError

__all__ = [
    "Ambient", "ValveWay", "ThrottleValve", "Pipe", "Cylinder", "ForceWindow", "Load",
    "HeatExchange", "WorkCycle", "ActuationUnit", "Regulator", "Vessel", "Machine",
    "SpecificPowerSource", "Compressor", "Operation", "Tariff", "Plant", "quantity",
]

_REQUIRED = dataclasses.MISSING


def quantity(unit: str, *, gt: float | None = None, ge: float | None = None,
             lt: float | None = None, le: float | None = None, default: Any = _REQUIRED,
             doc: str = "") -> Any:
    """A numeric dataclass field with a unit and bounds (``None`` default means optional)."""
    bounds = {"gt": gt, "ge": ge, "lt": lt, "le": le}
    return field(default=default, metadata={"unit": unit, "bounds": bounds, "doc": doc})


def choice(*choices: str, default: Any = _REQUIRED, doc: str = "") -> Any:
    """A string dataclass field restricted to ``choices``."""
    return field(default=default, metadata={"choices": choices, "doc": doc})


def range_text(bounds: dict[str, float | None], unit: str) -> str:
    """Human-readable allowed range, e.g. ``'in (0, 1)'`` or ``'> 0 m'``."""
    low = ("(", bounds["gt"]) if bounds["gt"] is not None else ("[", bounds["ge"])
    high = (")", bounds["lt"]) if bounds["lt"] is not None else ("]", bounds["le"])
    suffix = f" {unit}" if unit and unit != "-" else ""
    if low[1] is not None and high[1] is not None:
        return f"in {low[0]}{low[1]:g}, {high[1]:g}{high[0]}{suffix}"
    if low[1] is not None:
        return f"{'>' if low[0] == '(' else '>='} {low[1]:g}{suffix}"
    if high[1] is not None:
        return f"{'<' if high[0] == ')' else '<='} {high[1]:g}{suffix}"
    return f"a finite number{suffix}"


def value_problem(value: Any, meta: Mapping[str, Any]) -> str | None:
    """The constraint ``value`` violates for a field with ``meta``, or ``None`` if it is valid."""
    if "choices" in meta:
        if value not in meta["choices"]:
            return "one of " + ", ".join(meta["choices"])
        return None
    unit, bounds = meta["unit"], meta["bounds"]
    constraint = range_text(bounds, unit)
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        return f"a number, {constraint}"
    if not math.isfinite(value):
        return constraint
    if bounds["gt"] is not None and not value > bounds["gt"]:
        return constraint
    if bounds["ge"] is not None and not value >= bounds["ge"]:
        return constraint
    if bounds["lt"] is not None and not value < bounds["lt"]:
        return constraint
    if bounds["le"] is not None and not value <= bounds["le"]:
        return constraint
    return None


class ParameterSet:
    """Base of every parameter set: validates its fields and cross-field rules on construction.

    Nested parameter sets validate themselves when they are built, so a finished tree is valid.
    """

    def cross_checks(self) -> list[tuple[str, Any, str]]:
        """Rules that involve several fields: ``[(key, value, constraint), ...]``."""
        return []

    def own_problems(self) -> list[tuple[str, Any, str]]:
        """Every ``(key, value, constraint)`` this set violates, nested sets excluded."""
        problems = []
        for f in dataclasses.fields(self):
            value = getattr(self, f.name)
            if value is not None and ("bounds" in f.metadata or "choices" in f.metadata):
                constraint = value_problem(value, f.metadata)
                if constraint:
                    problems.append((f.name, value, constraint))
        return problems + self.cross_checks()

    def __post_init__(self):
        problems = self.own_problems()
        if problems:
            raise DomainError(*problems[0])


@dataclass(frozen=True, kw_only=True)
class Ambient(ParameterSet):
    """Ambient (atmospheric) conditions around the machine."""

    pressure: float = quantity("Pa", gt=0, default=101325.0, doc="ambient pressure p_a, absolute")
    temperature: float = quantity("K", gt=0, default=293.15, doc="ambient temperature T_a")


@dataclass(frozen=True, kw_only=True)
class ValveWay(ParameterSet):
    """One valve way characterised by ISO 6358 (paper Eq. 10-11)."""

    sonic_conductance: float | None = quantity(
        "m^3/(s Pa)", gt=0, default=None,
        doc="sonic conductance C at ISO 6358 reference conditions; a throttle orifice may "
        "leave it out when a velocity target sets it")
    critical_pressure_ratio: float = quantity("-", gt=0, lt=1, doc="critical pressure ratio b")
    subsonic_index: float = quantity("-", gt=0, le=1, default=0.5, doc="subsonic index m")
    cracking_pressure: float = quantity("Pa", ge=0, default=0.0, doc="cracking pressure dp_c")


@dataclass(frozen=True, kw_only=True)
class ThrottleValve(ParameterSet):
    """Throttle valve with built-in check valve (paper Eq. 12).

    The check valve passes the free flow into the chamber; the adjustable orifice meters the
    flow out of the chamber.
    """

    check_valve: ValveWay
    orifice: ValveWay


@dataclass(frozen=True, kw_only=True)
class Pipe(ParameterSet):
    """A pneumatic line: a lumped control volume in the actuation-unit model (Eq. 4-5)."""

    length: float = quantity("m", gt=0, doc="pipe length")
    inner_diameter: float = quantity("m", gt=0, doc="inner diameter")
    roughness: float = quantity("m", ge=0, default=1.5e-6, doc="absolute wall roughness")

    @property
    def volume(self) -> float:
        """Internal volume [m^3]."""
        return math.pi / 4.0 * self.inner_diameter ** 2 * self.length


@dataclass(frozen=True, kw_only=True)
class Cylinder(ParameterSet):
    """Double-acting cylinder, rod or rodless (rod_diameter = 0)."""

    bore: float = quantity("m", gt=0, doc="bore diameter")
    max_stroke: float = quantity("m", gt=0, doc="maximum stroke s_max")
    dead_volume_alpha: float = quantity("m^3", gt=0, doc="chamber alpha volume at x = 0")
    dead_volume_beta: float = quantity("m^3", gt=0, doc="chamber beta volume at x = s_max")
    rod_diameter: float = quantity("m", ge=0, default=0.0, doc="rod diameter, 0 for rodless")

    def cross_checks(self) -> list[tuple[str, Any, str]]:
        if self.rod_diameter >= self.bore:
            return [("rod_diameter", self.rod_diameter, f"< bore ({self.bore:g} m)")]
        return []

    @property
    def area_alpha(self) -> float:
        """Piston area on the alpha (cap) side A_alpha [m^2]."""
        return math.pi / 4.0 * self.bore ** 2

    @property
    def area_beta(self) -> float:
        """Piston area on the beta (rod) side A_beta [m^2]."""
        return math.pi / 4.0 * (self.bore ** 2 - self.rod_diameter ** 2)


@dataclass(frozen=True, kw_only=True)
class ForceWindow(ParameterSet):
    """An external force acting over a portion of the configured stroke.

    Positive ``force`` opposes the forward motion. Fractions are of the configured stroke s,
    measured from the rear end-stop (x = 0).
    """

    force: float = quantity("N", doc="force, positive opposing the forward motion")
    start_fraction: float = quantity("-", ge=0, le=1, default=0.0, doc="start, fraction of s")
    end_fraction: float = quantity("-", ge=0, le=1, default=1.0, doc="end, fraction of s")
    during: str = choice("forward", "backward", "always", default="always",
                         doc="motion phase in which the force acts")

    def cross_checks(self) -> list[tuple[str, Any, str]]:
        if self.end_fraction < self.start_fraction:
            return [("end_fraction", self.end_fraction,
                     f">= start_fraction ({self.start_fraction:g})")]
        return []


@dataclass(frozen=True, kw_only=True)
class Load(ParameterSet):
    """Mechanical load on the piston (paper Eq. 1)."""

    moving_mass: float = quantity("kg", gt=0, doc="piston, carriage and payload M")
    coulomb_friction: float = quantity("N", ge=0, default=0.0, doc="Coulomb friction force")
    viscous_friction: float = quantity("N s/m", ge=0, default=0.0, doc="viscous coefficient")
    incline_deg: float = quantity("deg", ge=-90, le=90, default=0.0,
                                  doc="incline of the forward direction above the horizontal; "
                                      "90 = vertical, gravity opposing the forward stroke")
    forces: tuple[ForceWindow, ...] = ()


@dataclass(frozen=True, kw_only=True)
class HeatExchange(ParameterSet):
    """Heat exchange of chambers and pipes with the environment (paper Eq. 14-15)."""

    mode: str = choice("isothermal", "adiabatic", "convective", default="isothermal")
    heat_transfer_coefficient: float = quantity(
        "W/(m^2 K)", ge=0, default=0.0, doc="wall heat-transfer coefficient, convective mode")


@dataclass(frozen=True, kw_only=True)
class WorkCycle(ParameterSet):
    """Forward motion, dwell, backward motion and stop (paper Section 3).

    The configured stroke is ``stroke`` if given, else s_max (1 - end_stop_pct / 100).
    A velocity target, when given, sets the corresponding throttle orifice conductance.
    """

    dwell_time: float = quantity("s", ge=0, doc="dwell t_d at the forward end-stop")
    stop_time: float = quantity("s", ge=0, default=0.1, doc="stop t_s at the rear end-stop")
    end_stop_pct: float | None = quantity("%", ge=0, lt=100, default=None,
                                          doc="forward end-stop position s_es")
    stroke: float | None = quantity("m", gt=0, default=None, doc="configured stroke s")
    forward_velocity_target: float | None = quantity(
        "m/s", gt=0, default=None, doc="maximum forward velocity v_p; sets throttle_beta")
    backward_velocity_target: float | None = quantity(
        "m/s", gt=0, default=None, doc="maximum backward velocity; sets throttle_alpha")

    def cross_checks(self) -> list[tuple[str, Any, str]]:
        if self.stroke is not None and self.end_stop_pct is not None:
            return [("stroke", self.stroke, "given alone: stroke and end_stop_pct exclude "
                                            "each other")]
        return []


@dataclass(frozen=True, kw_only=True)
class ActuationUnit(ParameterSet):
    """One actuation unit: 5/2 valve, two throttle valves, two pipes, cylinder and load."""

    name: str
    cylinder: Cylinder
    load: Load
    directional_valve: ValveWay
    throttle_alpha: ThrottleValve
    throttle_beta: ThrottleValve
    pipe_alpha: Pipe
    pipe_beta: Pipe
    work_cycle: WorkCycle
    heat_exchange: HeatExchange = HeatExchange()
    supply_pipe: Pipe | None = None
    load_case: str = ""
    min_tube_length: float = quantity(
        "m", gt=0, default=0.1, doc="shortest plausible valve-to-cylinder tube (valve mounted "
        "on the cylinder): the floor of pneumo-twin advise's tube measure")

    def cross_checks(self) -> list[tuple[str, Any, str]]:
        problems = []
        stroke = self.work_cycle.stroke
        if stroke is not None and stroke > self.cylinder.max_stroke:
            problems.append(("work_cycle.stroke", stroke,
                             f"<= cylinder.max_stroke ({self.cylinder.max_stroke:g} m)"))
        if (self.throttle_beta.orifice.sonic_conductance is None
                and self.work_cycle.forward_velocity_target is None):
            problems.append(("throttle_beta.orifice.sonic_conductance", None,
                             "> 0 m^3/(s Pa), or set work_cycle.forward_velocity_target"))
        if (self.throttle_alpha.orifice.sonic_conductance is None
                and self.work_cycle.backward_velocity_target is None):
            problems.append(("throttle_alpha.orifice.sonic_conductance", None,
                             "> 0 m^3/(s Pa), or set work_cycle.backward_velocity_target"))
        for way in ("directional_valve", "throttle_alpha.check_valve",
                    "throttle_beta.check_valve"):
            owner = self
            for part in way.split("."):
                owner = getattr(owner, part)
            if owner.sonic_conductance is None:
                problems.append((way + ".sonic_conductance", None, "> 0 m^3/(s Pa)"))
        return problems

    @property
    def stroke(self) -> float:
        """Configured stroke s [m]."""
        if self.work_cycle.stroke is not None:
            return self.work_cycle.stroke
        end_stop_pct = self.work_cycle.end_stop_pct or 0.0
        return self.cylinder.max_stroke * (1.0 - end_stop_pct / 100.0)

    @property
    def end_stop_pct(self) -> float:
        """End-stop position s_es = 100 (s_max - s) / s_max [%]."""
        return 100.0 * (self.cylinder.max_stroke - self.stroke) / self.cylinder.max_stroke


@dataclass(frozen=True, kw_only=True)
class Regulator(ParameterSet):
    """Relieving pressure regulator of a machine (paper Section 4.2)."""

    set_pressure: float = quantity("Pa", gt=0, doc="outlet set pressure p_dn, absolute")
    sonic_conductance: float = quantity("m^3/(s Pa)", gt=0, doc="fully open supply way C")
    critical_pressure_ratio: float = quantity("-", gt=0, lt=1, default=0.3, doc="b")
    relief_sonic_conductance: float = quantity("m^3/(s Pa)", gt=0, default=1e-9,
                                               doc="relief way C")
    proportional_band: float = quantity("Pa", gt=0, default=2e4,
                                        doc="outlet pressure drop from closed to fully open")
    time_constant: float = quantity("s", gt=0, default=5e-3, doc="poppet response time")


@dataclass(frozen=True, kw_only=True)
class Vessel(ParameterSet):
    """A 0-D receiver volume."""

    volume: float = quantity("m^3", gt=0, doc="internal volume")
    heat_exchange: str = choice("isothermal", "adiabatic", default="isothermal")


@dataclass(frozen=True, kw_only=True)
class Machine(ParameterSet):
    """An automatic machine: its supply (ideal or extended) and its actuation units."""

    name: str
    units: tuple[ActuationUnit, ...]
    supply_model: str = choice("ideal", "extended", default="ideal",
                               doc="ideal: constant p_s at every valve; extended: regulator, "
                                   "pipes and vessel (Section 4.2)")
    supply_pressure: float = quantity("Pa", gt=0, default=7.1e5,
                                      doc="p_s at the directional valves (ideal supply)")
    supply_temperature: float = quantity("K", gt=0, default=293.15, doc="T_s")
    regulator: Regulator | None = None
    inlet_pipe: Pipe | None = None
    vessel: Vessel | None = None
    # Assumed: natural and mild forced convection, wall at ambient. Pressure waves stay
    # adiabatic (their speed is sqrt(gamma R T)); slow flow relaxes to the wall temperature.
    supply_pipe_heat_exchange: HeatExchange = HeatExchange(mode="convective",
                                                           heat_transfer_coefficient=20.0)
    supply_pipe_friction: str = choice("blasius", "haaland", "none", default="blasius",
                                       doc="wall friction of the inlet and supply pipes above "
                                           "Re 4000 (laminar 64/Re below); haaland uses each "
                                           "pipe's roughness")

    def cross_checks(self) -> list[tuple[str, Any, str]]:
        problems = []
        if not self.units:
            problems.append(("units", [], "a list of at least one actuation unit"))
        names = [unit.name for unit in self.units]
        for name in sorted({n for n in names if names.count(n) > 1}):
            problems.append(("units", name, "unique unit names"))
        if self.supply_model == "extended":
            for key in ("regulator", "inlet_pipe", "vessel"):
                if getattr(self, key) is None:
                    problems.append((key, None, "given when supply_model is extended"))
            for index, unit in enumerate(self.units):
                if unit.supply_pipe is None:
                    problems.append((f"units[{index}].supply_pipe", None,
                                     "given when supply_model is extended"))
        return problems


@dataclass(frozen=True, kw_only=True)
class SpecificPowerSource(ParameterSet):
    """Where the compressor's ISO 1217 specific power P_spec comes from (Eq. 25-29)."""

    mode: str = choice("constant", "tank_filling", default="constant")
    specific_power: float | None = quantity("J/m^3", gt=0, default=None,
                                            doc="P_spec at inlet conditions, constant mode")
    record: str | None = field(default=None, metadata={
        "path": True, "doc": "tank-filling CSV, relative to the config file"})
    tank_volume: float | None = quantity("m^3", gt=0, default=None, doc="tank volume V; "
                                         "default: the record's tank_volume_m3 comment")
    tank_temperature: float | None = quantity("K", gt=0, default=None,
                                              doc="tank air temperature T_a (Eq. 27); "
                                                  "default: the inlet temperature")
    window: float = quantity("s", gt=0, default=60.0,
                             doc="local-regression window of the pressure derivative")
    fit_degree: int = field(default=2, metadata={"bounds": {"gt": None, "ge": 1, "lt": None,
                                                            "le": 4}, "unit": "-",
                                                 "doc": "polynomial degree of the P_spec fit"})

    def cross_checks(self) -> list[tuple[str, Any, str]]:
        if self.mode == "constant" and self.specific_power is None:
            return [("specific_power", None, "> 0 J/m^3 when mode is constant")]
        problems = []
        if self.mode == "tank_filling" and self.record is None:
            problems.append(("record", None, "a CSV path when mode is tank_filling"))
        return problems


@dataclass(frozen=True, kw_only=True)
class Compressor(ParameterSet):
    """The compressed-air supply unit (ISO 1217)."""

    name: str
    specific_power: SpecificPowerSource
    inlet_pressure: float = quantity("Pa", gt=0, default=101325.0, doc="inlet p_1, absolute")
    inlet_temperature: float = quantity("K", gt=0, default=293.15, doc="inlet T_1")


@dataclass(frozen=True, kw_only=True)
class Operation(ParameterSet):
    """Production hours, for energy per shift and per year."""

    shift_hours: float = quantity("h", gt=0, le=24, default=8.0, doc="hours per shift")
    hours_per_year: float = quantity("h", gt=0, le=8784, default=4000.0,
                                     doc="operating hours per year")


@dataclass(frozen=True, kw_only=True)
class Tariff(ParameterSet):
    """Electricity price."""

    price_per_kWh: float = quantity("currency/kWh", ge=0, doc="price of one kWh")
    currency: str = "EUR"
    grid_co2_factor: float = quantity(
        "kg/kWh", ge=0, default=0.25, doc="CO2 emitted per kWh of grid electricity "
        "(default: about the EU-27 generation average of 2022, EEA)")


@dataclass(frozen=True, kw_only=True)
class Plant(ParameterSet):
    """A plant: compressor, distribution at p_d, machines (paper Figure 1)."""

    name: str
    compressor: Compressor
    machines: tuple[Machine, ...]
    distribution_pressure: float = quantity("Pa", gt=0, doc="plant distribution p_d, absolute")
    ambient: Ambient = Ambient()
    operation: Operation = Operation()
    tariff: Tariff | None = None
    accounting: str = choice("supply_port", "chamber_beta_discharge", default="supply_port",
                             doc="air mass per cycle: drawn at the supply port (section E), "
                                 "or the paper's chamber-beta discharge")

    def cross_checks(self) -> list[tuple[str, Any, str]]:
        problems = []
        if not self.machines:
            problems.append(("machines", [], "a list of at least one machine"))
        names = [machine.name for machine in self.machines]
        for name in sorted({n for n in names if names.count(n) > 1}):
            problems.append(("machines", name, "unique machine names"))
        return problems

    def units(self) -> list[tuple[Machine, ActuationUnit]]:
        """Every ``(machine, unit)`` pair of the plant, in configuration order."""
        return [(machine, unit) for machine in self.machines for unit in machine.units]
