"""ISO 1217 tailoring from a tank filling (paper Eq. 25-30): recovery, noise handling, refusals."""

from pathlib import Path

import numpy as np
import pytest

from pneumo_twin.errors import DomainError
from pneumo_twin.physics import compressor
from pneumo_twin.physics.compressor import (SpecificPowerCurve, SyntheticCompressor,
                                            analyse_tank_filling, inlet_density,
                                            local_linear_regression, specific_energy,
                                            tank_air_mass, tank_mass_flow)
from pneumo_twin.physics.constants import GAS_CONSTANT
from pneumo_twin.records import read_tank_filling_record

REPO = Path(__file__).resolve().parents[2]
SHIPPED = REPO / "records" / "tank_filling_synthetic.csv"
MODEL = SyntheticCompressor()


def _curve(record, volume=0.7, **kwargs):
    analysis = analyse_tank_filling(record["time"], record["tank_pressure"],
                                    record["electric_power"], volume, **kwargs)
    return SpecificPowerCurve.fit(analysis)


def _max_error(curve, model):
    p = np.linspace(*curve.pressure_range, 400)
    return float(np.max(np.abs(curve.specific_power(p) / model.specific_power(p) - 1.0)))


def test_shipped_record_is_the_documented_model_and_recovers_it_within_1_percent():
    record = read_tank_filling_record(SHIPPED)
    assert any(line == f"compressor model: {MODEL.describe()}" for line in record.comments)
    assert record.comments[0].startswith("synthetic:")
    curve = _curve(record, volume=record.metadata_float("tank_volume_m3"))
    assert _max_error(curve, MODEL) < 0.01
    # The range covers most of the filling (window/2 lost at each end), 1 bar(g) to 11 bar abs.
    low, high = curve.pressure_range
    assert low < 2.6e5 and high > 1.05e6


@pytest.mark.parametrize("seed", range(6))
def test_noisy_records_recover_the_generating_law_within_1_percent(seed):
    record = MODEL.tank_filling_record(seed=seed)
    curve = _curve(record)
    assert _max_error(curve, MODEL) < 0.01
    p = np.linspace(*curve.pressure_range, 50)
    assert np.allclose(curve.specific_energy(p), curve.specific_power(p) / inlet_density(
        101325.0, 293.15))


def test_other_compressor_laws_and_tank_sizes_are_recovered():
    model = SyntheticCompressor(flow_at_reference=1.5e-2, flow_slope=-6e-9,
                                power_at_reference=6.0e3, power_slope=3e-3,
                                inlet_temperature=303.15)
    record = model.tank_filling_record(tank_volume=1.5, seed=3)
    curve = _curve(record, volume=1.5, inlet_temperature=303.15)
    assert _max_error(curve, model) < 0.01


def test_model_defaults_give_the_papers_specific_energy_near_8_bar():
    # The synthetic compressor is chosen so that e_m(8e5 Pa abs) is near 405.1 kJ/kg.
    assert MODEL.specific_energy(8e5) == pytest.approx(405.1e3, rel=2e-3)


def test_forward_differences_amplify_noise_and_the_window_does_not():
    record = MODEL.tank_filling_record(seed=11)
    t, p, true_p = record["time"], record["tank_pressure"], record["true_pressure"]
    volume, temperature = 0.7, 293.15
    true_flow = MODEL.inlet_volume_flow(true_p) * inlet_density(101325.0, 293.15)
    # Eq. 28 as printed: forward difference of the tank mass.
    mass = tank_air_mass(p, volume, temperature)
    forward = np.diff(mass) / np.diff(t)
    forward_error = np.std(forward / true_flow[:-1] - 1.0)
    _, smooth = tank_mass_flow(t, p, volume, temperature, window=60.0)
    ok = np.isfinite(smooth)
    window_error = np.std(smooth[ok] / true_flow[ok] - 1.0)
    assert forward_error > 1.0            # the raw Eq. 28 is useless at this noise
    assert window_error < 0.03
    # The regression noise follows sigma_p sqrt(12 / (N (N^2 - 1))) for N = 61 samples.
    n, sigma_p = 61, 1.6e3
    expected = sigma_p * np.sqrt(12.0 / (n * (n * n - 1))) * volume / (GAS_CONSTANT * temperature)
    assert np.std(smooth[ok] - true_flow[ok]) == pytest.approx(expected, rel=0.3)


def test_local_regression_slope_is_exact_for_quadratics_on_uniform_sampling():
    t = np.arange(0.0, 300.0, 0.5)
    y = 3.0 + 2.0 * t - 0.01 * t ** 2
    value, slope = local_linear_regression(t, y, 20.0)
    ok = np.isfinite(slope)
    assert ok.sum() > 500 and not ok[0] and not ok[-1]
    assert np.allclose(slope[ok], 2.0 - 0.02 * t[ok], rtol=0, atol=1e-9)
    # A line under a parabola: the value is biased by the curvature times the window variance.
    variance = np.var(np.arange(-10.0, 10.01, 0.5))
    assert np.allclose(value[ok], y[ok] - 0.01 * variance, rtol=0, atol=1e-8)


def test_local_regression_tolerates_sampling_jitter():
    rng = np.random.default_rng(0)
    t = np.arange(0.0, 300.0) + rng.uniform(-0.2, 0.2, 300)
    y = 3.0 + 2.0 * t - 0.01 * t ** 2
    _, slope = local_linear_regression(t, y, 20.0)
    ok = np.isfinite(slope)
    # Bias y'' (t_mean - t_i + E[u^3] / (2 E[u^2])): jitter moves the window's mean sample
    # time by less than a sampling period from t_i, so |bias| < |y''| * 1 s.
    error = np.abs(slope[ok] - (2.0 - 0.02 * t[ok]))
    assert np.max(error) < 0.02 * 1.0


def test_noise_free_filling_gives_mass_flow_consistent_with_eq_26_to_29():
    t = np.arange(0.0, 800.0)
    p = MODEL.tank_pressure(t, 0.7, 2e5)
    analysis = analyse_tank_filling(t, p, MODEL.electric_power(p), 0.7, window=20.0)
    rho1 = inlet_density(101325.0, 293.15)
    # q = d(pV/RT)/dt and q_V1 = q / rho_1 (inlet density, not the tank density).
    assert np.allclose(analysis.inlet_volume_flow * rho1, analysis.mass_flow)
    assert np.allclose(analysis.inlet_volume_flow,
                       MODEL.inlet_volume_flow(analysis.delivery_pressure), rtol=1e-4)
    assert np.allclose(analysis.specific_power,
                       MODEL.specific_power(analysis.delivery_pressure), rtol=1e-4)


def test_tank_temperature_enters_eq_27():
    t = np.arange(0.0, 400.0)
    p = MODEL.tank_pressure(t, 0.7, 2e5)
    cold = analyse_tank_filling(t, p, MODEL.electric_power(p), 0.7, window=20.0)
    warm = analyse_tank_filling(t, p, MODEL.electric_power(p), 0.7, window=20.0,
                                tank_temperature=1.1 * 293.15)
    assert np.allclose(warm.mass_flow * 1.1, cold.mass_flow)


def test_extrapolation_is_refused_naming_the_pressure_and_range():
    curve = _curve(MODEL.tank_filling_record(seed=2))
    low, high = curve.pressure_range
    assert np.isfinite(curve.specific_power(low)) and np.isfinite(curve.specific_power(high))
    for bad in (0.9 * low, 1.05 * high):
        with pytest.raises(DomainError) as info:
            curve.specific_power(bad)
        assert info.value.parameter == "delivery_pressure"
        assert info.value.value == pytest.approx(bad)
        assert f"{low:.6g}" in str(info.value) and f"{high:.6g}" in str(info.value)
    with pytest.raises(DomainError):
        curve.specific_energy([low, 1.05 * high])


def test_constant_mode_is_valid_at_any_pressure():
    curve = SpecificPowerCurve.constant(4.878e5)
    assert curve.specific_power(3e6) == 4.878e5
    assert curve.specific_energy(2e5) == pytest.approx(4.878e5 / inlet_density(101325.0, 293.15))
    assert curve.specific_energy(8e5) == pytest.approx(405.1e3, rel=1e-3)
    with pytest.raises(DomainError):
        SpecificPowerCurve.constant(-1.0)


def test_specific_energy_is_specific_power_over_inlet_density():
    rho = inlet_density(95e3, 308.15)
    assert rho == pytest.approx(95e3 / (GAS_CONSTANT * 308.15))
    assert specific_energy(5e5, rho) == pytest.approx(5e5 / rho)


def test_analysis_refuses_a_record_that_is_not_filling_or_too_short():
    t = np.arange(0.0, 300.0)
    p = np.concatenate([MODEL.tank_pressure(t[:200], 0.7, 2e5), np.full(100, 5e5)])
    with pytest.raises(DomainError, match="rising"):
        analyse_tank_filling(t, p, np.full(300, 3e3), 0.7, window=20.0)
    with pytest.raises(DomainError, match="window"):
        analyse_tank_filling(t[:50], p[:50], np.full(50, 3e3), 0.7, window=60.0)
    with pytest.raises(DomainError, match="tank_volume"):
        analyse_tank_filling(t, p, np.full(300, 3e3), -0.7)


def test_fit_degree_and_inlet_conditions_are_checked():
    analysis = analyse_tank_filling(*(lambda r: (r["time"], r["tank_pressure"],
                                                 r["electric_power"]))(
        MODEL.tank_filling_record(seed=5)), 0.7)
    with pytest.raises(DomainError, match="degree"):
        SpecificPowerCurve.fit(analysis, degree=7)
    curve = SpecificPowerCurve.fit(analysis, degree=1)
    assert 0 < curve.residual_rms < curve.residual_max < 0.1


def test_doctests():
    import doctest
    assert doctest.testmod(compressor).failed == 0
