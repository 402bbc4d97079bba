"""Calibration: uncertainties from the Jacobian, identifiability flags, recovery of known
parameters from synthetic records."""

import math

import numpy as np
import pytest

from unit_record_cases import make_record
from pneumo_twin.errors import DomainError
from pneumo_twin.models.calibration import (DEFAULT_FIT, FITTABLE, MAX_CORRELATION,
                                            calibrate_unit, fit_parameters,
                                            integrated_autocorrelation_time,
                                            parameter_statistics, unit_value, with_unit_value)
from pneumo_twin.models.unit_record import read_unit_record


def test_uncertainty_of_a_straight_line_fit_is_the_textbook_one():
    rng = np.random.default_rng(3)
    t = np.linspace(0.0, 1.0, 4000)
    jacobian = np.column_stack([np.ones_like(t), t])
    sigma = 0.2
    residual = rng.normal(0.0, sigma, t.size)
    stats = parameter_statistics(jacobian, residual)
    textbook = sigma ** 2 * np.linalg.inv(jacobian.T @ jacobian)
    assert stats.autocorrelation_time == pytest.approx(1.0, abs=0.3)   # white noise
    assert stats.sigma == pytest.approx(np.sqrt(np.diag(textbook)), rel=0.15)
    # intercept and slope of a line on [0, 1] correlate at about -sqrt(3)/2
    assert stats.correlation[0, 1] == pytest.approx(-math.sqrt(3.0) / 2.0, abs=0.01)


@pytest.mark.parametrize("phi", [0.0, 0.5, 0.8, 0.95])
def test_autocorrelation_time_of_an_ar1_series(phi):
    rng = np.random.default_rng(7)
    noise = rng.normal(size=60000)
    series = np.empty_like(noise)
    series[0] = noise[0]
    for k in range(1, noise.size):
        series[k] = phi * series[k - 1] + noise[k]
    assert integrated_autocorrelation_time(series) == pytest.approx((1 + phi) / (1 - phi),
                                                                    rel=0.2)


@pytest.mark.parametrize("width", [1, 15, 40])
def test_uncertainty_with_correlated_residuals_matches_the_scatter_of_repeated_fits(width):
    """Fit a line to many realisations of noise correlated over ``width`` samples: the
    reported standard uncertainty equals the standard deviation of the fitted values."""
    rng = np.random.default_rng(width)
    n = 3000
    t = np.linspace(-1.0, 1.0, n)
    jacobian = np.column_stack([np.ones(n), t])
    solve = np.linalg.pinv(jacobian)
    estimates, reported = [], []
    for _ in range(300):
        noise = np.convolve(rng.normal(size=n + width), np.ones(width), mode="valid")[:n]
        estimates.append(solve @ noise)
        if len(reported) < 20:
            reported.append(parameter_statistics(jacobian, noise - jacobian @ (solve @ noise))
                            .sigma)
    scatter = np.std(estimates, axis=0)
    assert np.mean(reported, axis=0) == pytest.approx(scatter, rel=0.25)


def test_a_parameter_the_data_do_not_see_has_infinite_uncertainty():
    rng = np.random.default_rng(1)
    jacobian = np.column_stack([np.linspace(0, 1, 500), np.zeros(500)])
    stats = parameter_statistics(jacobian, rng.normal(size=500))
    assert math.isfinite(stats.sigma[0]) and stats.sigma[1] == math.inf


def test_fit_bounds_come_from_the_parameter_ranges(plant_unit):
    plant, machine, unit = plant_unit
    parameters = {p.name: p for p in fit_parameters(list(FITTABLE), unit, 6.25e5,
                                                    plant.ambient)}
    ratio = parameters["valve_critical_ratio"]
    assert 0.0 < ratio.lower < ratio.start < ratio.upper < 1.0          # b in (0, 1)
    assert parameters["coulomb_friction"].lower == 0.0                  # F_c >= 0
    drive = (6.25e5 - plant.ambient.pressure) * unit.cylinder.area_alpha
    assert parameters["coulomb_friction"].upper == pytest.approx(drive)
    assert parameters["cracking_pressure_alpha"].lower == 0.0
    volume = parameters["dead_volume_alpha"]
    assert volume.lower > 0.0 and volume.scale == "log" and volume.unit == "m^3"
    for parameter in parameters.values():
        assert parameter.value(parameter.variable(parameter.upper)) == pytest.approx(
            parameter.upper)
    with pytest.raises(DomainError, match="one of"):
        fit_parameters(["friction"], unit, 6.25e5)
    with pytest.raises(DomainError, match="once"):
        fit_parameters(["moving_mass", "moving_mass"], unit, 6.25e5)


@pytest.fixture(scope="module")
def own_record(plant_unit, tmp_path_factory):
    """A 1.2 s record of unit_a made by the model with the unit's own (isothermal) heat."""
    plant, machine, unit = plant_unit
    record, _ = make_record(tmp_path_factory.mktemp("fit") / "own.csv", unit, plant.ambient,
                            switches=(0.05, 0.55, 1.05), duration=1.2)
    return record


def _start(unit, changes):
    for name, factor in changes.items():
        path = FITTABLE[name][0]
        unit = with_unit_value(unit, path, unit_value(unit, path) * factor)
    return unit


@pytest.mark.slow
def test_calibrate_recovers_known_parameters_and_its_uncertainty_covers_the_error(
        plant_unit, own_record):
    plant, machine, truth = plant_unit
    changes = {"viscous_friction": 0.6, "dead_volume_beta": 1.3, "orifice_alpha": 0.8,
               "orifice_beta": 1.25}
    result = calibrate_unit(_start(truth, changes), own_record, list(changes), plant.ambient)
    assert result.cost_after < 0.2 * result.cost_before
    for parameter, value, sigma, identified in zip(result.parameters, result.values,
                                                   result.sigmas, result.identified):
        true = unit_value(truth, parameter.path)
        assert identified, parameter.name
        assert value == pytest.approx(true, rel=0.02), parameter.name     # stated tolerance
        assert abs(value - true) <= 3.0 * sigma, parameter.name           # covered


def test_a_throttle_that_never_meters_is_flagged_not_reported_precisely(plant_unit, tmp_path):
    plant, machine, truth = plant_unit
    # Only a forward stroke: throttle alpha's orifice never meters (side alpha fills through
    # its check valve), so the record says nothing about it.
    record, _ = make_record(tmp_path / "forward.csv", truth, plant.ambient, switches=(0.05,),
                            duration=0.45)
    start = _start(truth, {"orifice_alpha": 1.5, "orifice_beta": 1.1})
    result = calibrate_unit(start, record, ["orifice_alpha", "orifice_beta"], plant.ambient,
                            max_evaluations=6)
    flags = dict(zip((p.name for p in result.parameters), result.flags))
    assert "not identified" in flags["orifice_alpha"]
    assert not result.identified[0] and result.sigmas[0] > 0.25 * result.values[0]
    assert flags["orifice_beta"] == ""
    assert result.values[1] == pytest.approx(unit_value(truth, FITTABLE["orifice_beta"][0]),
                                             rel=0.01)


def test_friction_laws_that_trade_against_each_other_are_flagged(plant_unit, tmp_path):
    plant, machine, truth = plant_unit
    record, _ = make_record(tmp_path / "short.csv", truth, plant.ambient, switches=(0.05,),
                            duration=0.45)
    result = calibrate_unit(truth, record, ["coulomb_friction", "viscous_friction"],
                            plant.ambient, max_evaluations=3)
    # One stroke at one speed: F_c + c v is pinned, F_c and c are not.
    assert abs(result.statistics.correlation[0, 1]) > MAX_CORRELATION
    assert all("not identified" in flag for flag in result.flags)


@pytest.mark.slow
def test_calibrate_on_the_shipped_record_with_another_heat_model(plant_unit):
    """records/unit_a_synthetic.csv: made with convective heat (h = 30), fitted adiabatic."""
    from pathlib import Path

    plant, machine, unit = plant_unit
    path = Path(__file__).resolve().parents[2] / "records" / "unit_a_synthetic.csv"
    record = read_unit_record(path, ambient_pressure=plant.ambient.pressure, stroke=unit.stroke)
    true = {key[len("true_"):]: record.record.metadata_float(key)
            for key in record.metadata if key.startswith("true_")}
    assert set(true) == set(DEFAULT_FIT)
    result = calibrate_unit(unit, record, DEFAULT_FIT, plant.ambient, heat="adiabatic")
    fitted = dict(zip((p.name for p in result.parameters), result.values))
    # Stated tolerances under the heat-model error: conductances 2 %, dead volumes 5 %,
    # the friction force at the stroke's 0.5-1 m/s 5 %.
    for name in ("orifice_alpha", "orifice_beta"):
        assert fitted[name] == pytest.approx(true[name], rel=0.02)
    for name in ("dead_volume_alpha", "dead_volume_beta"):
        assert fitted[name] == pytest.approx(true[name], rel=0.05)
    for speed in (0.5, 1.0):
        assert (fitted["coulomb_friction"] + fitted["viscous_friction"] * speed) == \
            pytest.approx(true["coulomb_friction"] + true["viscous_friction"] * speed, rel=0.05)
    assert result.errors_after.position_rms_pct < 0.5
    assert result.errors_after.chamber_pressure_alpha_rms_pct < 1.0
