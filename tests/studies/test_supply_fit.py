"""The rig's supply fitted to the paper's Figure 21 (studies/supply_fit.py,
``pneumo-twin extended --fit-figure-21``): the feature extraction on generated histories, the
fit's outcome against the described features, why the throttle has to be freed, why the
regulator and the vessel are not identified, and the fitted plant through the config
loader. No ROS."""

import dataclasses
from pathlib import Path

import numpy as np
import pytest

from pneumo_twin.config import load_plant_text
from pneumo_twin.studies import supply_fit

REPO = Path(__file__).resolve().parents[2]

pytestmark = pytest.mark.timeout(180)


def _generated_history(rng):
    """A chamber-alpha history with a known peak, dip and final value: a rise to the peak,
    a fall to the dip while the piston travels, an exponential climb after the end-stop."""
    t = np.arange(0.0, 0.6, 1e-3)
    peak, dip = rng.uniform(3e5, 6e5), rng.uniform(1.5e5, 2.9e5)
    final = rng.uniform(6.0e5, 6.5e5)
    t_peak, t_end = (round(rng.uniform(a, b), 3) for a, b in ((0.02, 0.08), (0.12, 0.3)))
    tau = rng.uniform(0.02, 0.08)
    p = np.where(t <= t_peak, 1e5 + (peak - 1e5) * np.sin(0.5 * np.pi * t / t_peak),
                 peak + (dip - peak) * (t - t_peak) / (t_end - t_peak))
    after = t > t_end
    p[after] = final - (final - dip) * np.exp(-(t[after] - t_end) / tau)
    p[-1] = final
    stroke = 0.3
    start = 0.8 * t_peak
    x = np.clip(stroke * (t - start) / (t_end - start), 0.0, stroke)
    return {"time": t, "position": x, "chamber_pressure_alpha": p, "stroke": stroke}, \
        (peak, dip, final, t_end, tau)


def test_features_of_generated_histories():
    rng = np.random.default_rng(21)
    for _ in range(50):
        history, (peak, dip, final, t_end, tau) = _generated_history(rng)
        features = supply_fit.alpha_features(history)
        assert features["peak"] == pytest.approx(peak, rel=1e-9)
        assert features["dip"] == pytest.approx(dip, rel=1e-9)
        assert features["final"] == final
        assert features["t_dip"] == pytest.approx(t_end, abs=1.5e-3)
        assert features["t_peak"] < features["t_dip"]
        # 90 % of an exponential climb: tau ln 10
        assert features["climb_time"] == pytest.approx(tau * np.log(10.0), abs=2e-3)


def test_target_of_each_reading():
    gauge = supply_fit.figure21_target("gauge", ambient_pressure=101325.0,
                                       nominal_pressure=6.25e5)
    absolute = supply_fit.figure21_target("absolute", ambient_pressure=101325.0,
                                          nominal_pressure=6.25e5)
    assert np.allclose(gauge["values"] - absolute["values"], [101325.0, 101325.0, 0.0])
    assert absolute["values"][:2].tolist() == [0.4e6, 0.2e6]
    with pytest.raises(Exception, match="reading"):
        supply_fit.figure21_target("bar", ambient_pressure=1e5, nominal_pressure=6e5)


@pytest.fixture(scope="module")
def gauge_fit(plant):
    """The gauge-reading fit on the 40 mm grid (about 17 strokes of 0.6 s)."""
    return supply_fit.fit_figure21(plant, "gauge", sensitivity=False, check_grid_spacing=None)


@pytest.mark.slow
def test_fit_reproduces_the_described_history(gauge_fit, plant):
    """Peak near 0.4 MPa(g), dip near 0.2 MPa(g), then a climb slower than the rise to the
    nominal p_s: each within one standard uncertainty of the described value."""
    features, target = gauge_fit["features"], gauge_fit["target"]
    for name, value, sigma in zip(target["features"], target["values_Pa"],
                                  target["sigmas_Pa"]):
        assert abs(features[name] - value) < sigma, name
    p_a = plant.ambient.pressure
    assert abs(features["peak"] - p_a - 0.4e6) < 0.05e6
    assert abs(features["dip"] - p_a - 0.2e6) < 0.05e6
    assert abs(features["final"] - plant.machines[0].supply_pressure) < 0.01e6
    assert features["t_peak"] < features["t_dip"] <= features["t_end_stop"] + 1e-3
    assert features["climb_time"] > features["rise_time"]          # "a final slow increase"
    assert gauge_fit["chi_square"] < 1.0
    assert all(np.isfinite(gauge_fit["coordinate_sigmas"]))
    # the dip is held by chamber beta behind the opened throttle (equal piston areas)
    history = gauge_fit["history"]
    at_dip = np.searchsorted(history["time"], features["t_dip"])
    assert history["chamber_pressure_beta"][at_dip] < features["dip"]


def test_the_paper_throttle_cannot_dip_to_the_described_pressure(plant):
    """With the cases' 1 m/s regulation chamber beta vents too slowly: even through a narrow
    3.5 mm supply bore chamber alpha stays far above 0.2 MPa(g) during the stroke."""
    parameters = supply_fit.RigParameters(
        throttle_beta_conductance=supply_fit.case_throttle_conductance(plant),
        supply_pipe_diameter=3.5e-3)
    features = supply_fit.alpha_features(supply_fit.first_stroke(plant, parameters))
    assert features["dip"] - plant.ambient.pressure > 0.2e6 + 2 * supply_fit.TEXT_RESOLUTION


def test_regulator_and_vessel_do_not_shape_the_first_stroke(plant):
    """From a full 9.6 L vessel a tenfold weaker regulator moves the features by less than
    a tenth of the target's uncertainty: the fit cannot identify it."""
    parameters = supply_fit.RigParameters(throttle_beta_conductance=3.4e-8,
                                          supply_pipe_diameter=3.6e-3)
    base = supply_fit.alpha_features(supply_fit.first_stroke(plant, parameters))
    regulator = plant.machines[0].regulator
    weak = supply_fit.alpha_features(supply_fit.first_stroke(
        plant, parameters, supply_changes={
            "sonic_conductance": regulator.sonic_conductance / 10.0}))
    for name in ("peak", "dip"):
        assert abs(weak[name] - base[name]) < 0.1 * supply_fit.TEXT_RESOLUTION
    assert abs(weak["final"] - base["final"]) < 0.5 * supply_fit.NOMINAL_RESOLUTION


@pytest.mark.parametrize("diameter", [2.5e-3, 3.58e-3, 4.0e-3, 6.1e-3])
def test_fitted_parameters_round_trip_through_the_config_loader(plant, diameter):
    parameters = supply_fit.RigParameters(throttle_beta_conductance=3.4e-8,
                                          supply_pipe_diameter=diameter)
    config = REPO / "config" / "plant.yaml"
    text = supply_fit.fitted_plant_yaml(config.read_text(encoding="utf-8"), parameters,
                                        base_dir=config.parent)
    reread = load_plant_text(text, source="plant_figure21.yaml", base_dir="/nonexistent")
    expected = supply_fit.fitted_plant(plant, parameters)
    assert [u.supply_pipe for u in reread.machines[0].units] == \
        [u.supply_pipe for u in expected.machines[0].units]
    assert {u.supply_pipe.inner_diameter for u in reread.machines[0].units} == {diameter}
    # nothing else moved
    assert dataclasses.replace(reread, compressor=plant.compressor) == \
        dataclasses.replace(expected, compressor=plant.compressor)


@pytest.mark.slow
def test_the_fit_round_trips_through_the_config_loader(gauge_fit):
    config = REPO / "config" / "plant.yaml"
    text = supply_fit.fitted_plant_yaml(config.read_text(encoding="utf-8"),
                                        gauge_fit["parameters"], base_dir=config.parent)
    reread = load_plant_text(text, source="plant_figure21.yaml")
    assert {u.supply_pipe.inner_diameter for u in reread.machines[0].units} == {
        gauge_fit["parameters"].supply_pipe_diameter}


def test_coupling_alternation_measures_a_period_two_oscillation():
    rng = np.random.default_rng(2)
    t = np.arange(0.0, 0.6, 1e-3)
    for _ in range(20):
        amplitude = rng.uniform(1e3, 2e5)
        smooth = 5e5 + 1e5 * np.sin(2 * np.pi * t / rng.uniform(0.05, 0.5))
        history = {"time": t, "supply_pressure": smooth + amplitude * (-1.0) ** np.arange(len(t))}
        features = {"t_end_stop": 0.3}
        measured = supply_fit.coupling_alternation(history, features)
        for part in ("stroke", "after"):
            assert measured[part] == pytest.approx(amplitude, rel=0.02, abs=200.0)
        resolved = supply_fit.coupling_alternation({"time": t, "supply_pressure": smooth},
                                                   features)
        assert max(resolved.values()) < 200.0
