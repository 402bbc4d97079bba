"""Bad arguments of the pipe network, its correlations and the regulator: one DomainError each,
naming the argument, the value and the allowed range with its unit (the shared checks of
pneumo_twin.validation); values on the boundary of a closed range are accepted."""

import math

import pytest

from pneumo_twin.errors import DomainError
from pneumo_twin.physics.pipe_line import (PipeNetwork, air_dynamic_viscosity,
                                           darcy_friction_factor, largest_stable_time_step)
from pneumo_twin.physics.regulator import (regulator_mass_flows, regulator_opening_target,
                                           regulator_opening_update,
                                           regulator_steady_outlet_pressure)

REGULATOR = dict(supply="distribution", relief="ambient", set_pressure=7.1e5,
                 sonic_conductance=2e-7, critical_pressure_ratio=0.3,
                 relief_sonic_conductance=1e-9, proportional_band=2e4, time_constant=5e-3)

# (argument, range, unit)
NETWORK = [("time_step", "> 0", "s"), ("cfl_max", "> 0", ""), ("design_mach", ">= 0", ""),
           ("max_operating_temperature", "> 0", "K"), ("artificial_viscosity", ">= 0", "")]
PIPE = [("length", "> 0", "m"), ("inner_diameter", "> 0", "m"), ("grid_spacing", "> 0", "m"),
        ("roughness", ">= 0", "m"), ("heat_transfer_coefficient", ">= 0", "W/(m^2 K)"),
        ("wall_temperature", "> 0", "K"), ("initial_pressure", "> 0", "Pa"),
        ("initial_temperature", "> 0", "K")]
VOLUME = [("volume", "> 0", "m^3"), ("initial_pressure", "> 0", "Pa"),
          ("initial_temperature", "> 0", "K"), ("wall_temperature", "> 0", "K")]
REGULATOR_ARGS = [("set_pressure", "> 0", "Pa"), ("proportional_band", "> 0", "Pa"),
                  ("time_constant", "> 0", "s"), ("initial_opening", "in [-1, 1]", "")]


def _bad_values(bounds, optional=False):
    """Values outside ``bounds`` of every kind: below, non-finite, not a number (None too,
    unless it is the argument's default)."""
    if bounds == "in [-1, 1]":
        return [-1.5, 1.0000001, math.nan, math.inf, "0.5", True]
    low = [-1.0, -1e-300] + ([0.0, 0] if bounds == "> 0" else [])
    return low + [math.nan, math.inf, -math.inf, "1", True, [1.0]] + ([] if optional else [None])


def _message(error):
    return str(error.value)


def _check(error, name, value, bounds, unit):
    text = _message(error)
    assert text.startswith(f"{name} = "), text
    assert text.endswith(f"must be {bounds}" + (f" {unit}" if unit else "")), text
    assert error.value.parameter == name and (error.value.value is value
                                              or error.value.value == value
                                              or value != value)


def _network():
    net = PipeNetwork()
    net.add_reservoir("distribution", 8e5, 293.15)
    net.add_reservoir("ambient", 101325.0, 293.15)
    net.add_pipe("p", 1.0, 0.01)
    return net


@pytest.mark.parametrize("name,bounds,unit", NETWORK)
def test_network_arguments(name, bounds, unit):
    for value in _bad_values(bounds, optional=name == "max_operating_temperature"):
        with pytest.raises(DomainError) as error:
            PipeNetwork(**{name: value})
        _check(error, name, value, bounds, unit)
    if bounds == ">= 0":
        PipeNetwork(**{name: 0.0})


@pytest.mark.parametrize("name,bounds,unit", PIPE)
def test_pipe_arguments(name, bounds, unit):
    net = _network()
    for value in _bad_values(bounds):
        arguments = dict(length=1.0, inner_diameter=0.01)
        arguments[name] = value
        with pytest.raises(DomainError) as error:
            net.add_pipe("q", **arguments)
        _check(error, f"q.{name}", value, bounds, unit)
    if bounds == ">= 0":
        net.add_pipe("q", 1.0, 0.01, **{name: 0.0})


@pytest.mark.parametrize("name,bounds,unit", VOLUME)
def test_volume_arguments(name, bounds, unit):
    net = _network()
    for value in _bad_values(bounds, optional=name == "wall_temperature"):
        arguments = dict(volume=1e-3)
        arguments[name] = value
        with pytest.raises(DomainError) as error:
            net.add_volume("v", **arguments)
        _check(error, f"v.{name}", value, bounds, unit)


@pytest.mark.parametrize("name,bounds,unit", REGULATOR_ARGS)
def test_regulator_arguments(name, bounds, unit):
    for value in _bad_values(bounds):
        net = _network()
        with pytest.raises(DomainError) as error:
            net.connect_regulator("p", "left", **{**REGULATOR, name: value})
        _check(error, f"regulator.{name}", value, bounds, unit)
    if bounds == "in [-1, 1]":
        for value in (-1.0, 1.0):
            _network().connect_regulator("p", "left", **{**REGULATOR, name: value})


def test_choices_sides_and_step_counts():
    net = _network()
    cases = [(lambda: net.add_pipe("q", 1.0, 0.01, friction="colebrook"), "q.friction",
              "one of none, blasius, haaland"),
             (lambda: net.add_pipe("q", 1.0, 0.01, heat_exchange="radiative"),
              "q.heat_exchange", "one of adiabatic, convective, isothermal"),
             (lambda: net.add_volume("v", 1e-3, heat_exchange="convective"), "v.heat_exchange",
              "one of adiabatic, isothermal"),
             (lambda: net.connect_volume("p", "middle", "ambient"), "side", "one of left, right"),
             (lambda: net.add_probe("end", "p", "top"), "side", "one of left, right"),
             (lambda: net.add_probe("face", "p"), "kind", "one of end, volume, cell"),
             (lambda: net.advance(-1), "n_steps", ">= 0"),
             (lambda: net.advance(1, sample_every=0), "sample_every", ">= 1"),
             (lambda: darcy_friction_factor(1e4, model="colebrook"), "model",
              "one of blasius, haaland"),
             (lambda: darcy_friction_factor(-1.0), "reynolds", ">= 0"),
             (lambda: air_dynamic_viscosity(0.0), "temperature", "> 0 K"),
             (lambda: largest_stable_time_step(0.01, 0.0), "wave_speed", "> 0 m/s")]
    for call, name, bounds in cases:
        with pytest.raises(DomainError) as error:
            call()
        assert _message(error).startswith(f"{name} = ")
        assert _message(error).endswith(f"must be {bounds}")
    assert darcy_friction_factor(0) == math.inf


def test_regulator_function_arguments():
    flows = (8e5, 293.15, 7e5, 293.15, 101325.0, 2e-7, 0.3, 1e-9)
    cases = [(lambda v: regulator_opening_target(7e5, 7.1e5, v), "proportional_band", "> 0 Pa",
              [0.0, -2e4, math.nan]),
             (lambda v: regulator_opening_update(0.0, 1.0, v, 5e-3), "time_step", ">= 0 s",
              [-1e-3, math.nan, math.inf]),
             (lambda v: regulator_opening_update(0.0, 1.0, 1e-3, v), "time_constant", "> 0 s",
              [0.0, -1.0, math.nan]),
             (lambda v: regulator_mass_flows(v, *flows), "opening", "in [-1, 1]",
              [1.5, -1.01, math.nan]),
             (lambda v: regulator_steady_outlet_pressure(v, 8e5, 293.15, 7.1e5, 2e4, 2e-7,
                                                         0.3), "draw", ">= 0 kg/s",
              [-1e-3, math.nan, math.inf])]
    for call, name, bounds, values in cases:
        for value in values:
            with pytest.raises(DomainError) as error:
                call(value)
            assert _message(error).startswith(f"{name} = ")
            assert _message(error).endswith(f"must be {bounds}")
    assert regulator_opening_update(0.3, 1.0, 0.0, 5e-3) == 0.3
    assert regulator_opening_update(0.0, 1.0, 5e-3, 5e-3) == pytest.approx(1 - math.exp(-1))
