"""Replay of a unit driven by a record, and the paper's Table 1 errors (Section 2.3)."""

import dataclasses

import numpy as np
import pytest

from unit_record_cases import make_record
from pneumo_twin.models.actuation_unit import ActuationUnitModel
from pneumo_twin.models.calibration import with_unit_value
from pneumo_twin.models.record_replay import (END_STOP_TOLERANCE, Replay, ScheduledValveCommand,
                                              SensorModel, cycle_air_masses, modelling_errors,
                                              pressure_range, replay_record, time_to_end_stop)

ORIFICE_BETA = "throttle_beta.orifice.sonic_conductance"


@pytest.fixture(scope="module")
def nominal(plant_unit, tmp_path_factory):
    plant, machine, unit = plant_unit
    record, truth = make_record(tmp_path_factory.mktemp("rec") / "nominal.csv", unit,
                                plant.ambient)
    return record, truth, replay_record(unit, record, plant.ambient)


def _noise_floor(record, sensor=SensorModel()):
    """RMS pressure error [%] that the sensor noise alone gives."""
    return 100.0 * sensor.pressure_noise * sensor.pressure_full_scale / pressure_range(record)


def test_replay_of_its_own_model_errs_at_the_noise_floor(plant_unit, nominal):
    plant, machine, unit = plant_unit
    record, truth, replay = nominal
    errors = modelling_errors(record, replay, unit.stroke)
    floor = _noise_floor(record)
    # The pressure errors cannot drop below the sensor noise, and stay close to it.
    for value in (errors.chamber_pressure_alpha_rms_pct, errors.chamber_pressure_beta_rms_pct):
        assert 0.85 * floor < value < 1.4 * floor
    # x: the noise of the recorded p_s, applied as the boundary condition, sets its floor
    assert errors.position_rms_pct < 0.2
    assert abs(errors.time_to_end_stop_pct) < 0.5
    assert [m.direction for m in errors.motions] == ["forward", "backward", "forward"]
    assert all(np.isfinite(m.measured) and np.isfinite(m.simulated)
               for m in errors.motions[:2])


def test_the_recorded_supply_pressure_is_the_boundary_condition(plant_unit, nominal):
    plant, machine, unit = plant_unit
    record, truth, replay = nominal
    held = dataclasses.replace(record, supply_pressure=np.full(len(record),
                                                               np.max(record.supply_pressure)))
    errors = modelling_errors(record, replay_record(unit, held, plant.ambient), unit.stroke)
    own = modelling_errors(record, replay, unit.stroke)
    # Ignoring the 0.3 bar sag of p_s leaves errors well above the noise floor.
    assert errors.chamber_pressure_alpha_rms_pct > 2.0 * own.chamber_pressure_alpha_rms_pct


def _forward_motion_time(unit, ambient, switch=0.05):
    """Forward switch to first front contact [s], from the model's own contact event."""
    model = ActuationUnitModel(unit, ambient, supply_pressure=6.25e5, valve_command=0.0)
    block = model.advance(1.0, ScheduledValveCommand(0.0, [switch], [1.0]), 6.25e5, 293.15)
    contact = next(e.time for e in block.events if e.kind == "front_contact")
    return contact - switch


@pytest.mark.parametrize("factor", [0.5, 1.6])
def test_a_record_of_other_parameters_gives_errors_of_the_right_size(plant_unit, tmp_path,
                                                                     factor):
    plant, machine, unit = plant_unit
    other = with_unit_value(unit, ORIFICE_BETA,
                            factor * unit.throttle_beta.orifice.sonic_conductance)
    record, _ = make_record(tmp_path / "other.csv", other, plant.ambient, switches=(0.05, 0.75),
                            duration=0.9, supply_pressure=lambda t: 6.25e5)
    errors = modelling_errors(record, replay_record(unit, record, plant.ambient), unit.stroke)
    measured_time = _forward_motion_time(other, plant.ambient)
    model_time = _forward_motion_time(unit, plant.ambient)
    expected = 100.0 * (measured_time - model_time) / measured_time
    forward = errors.motions[0]
    # t_es from the position traces agrees with the model's contact events within a ms
    assert forward.error_pct == pytest.approx(expected, abs=100.0 * 1.5e-3 / measured_time)
    assert abs(expected) > 15.0          # a throttle set differently is far off
    assert errors.position_rms_pct > 30 * 0.1   # far above the noise-floor figure
    assert errors.chamber_pressure_beta_rms_pct > 10 * _noise_floor(record)


def test_cycle_air_mass_of_the_flow_column_matches_the_replay(plant_unit, nominal):
    record, truth, replay = nominal
    starts, measured, simulated = cycle_air_masses(record, replay)
    assert starts.size == 1
    assert measured[0] == pytest.approx(simulated[0], rel=0.01)
    assert simulated[0] == pytest.approx(
        np.interp(starts[0] + 1.0 - 0.0137, truth["time"], truth["supply_mass"])
        - np.interp(starts[0] - 0.0137, truth["time"], truth["supply_mass"]), rel=0.01)


def test_table_1_definitions_on_known_offsets(plant_unit, nominal):
    plant, machine, unit = plant_unit
    record, _, _ = nominal
    full = pressure_range(record)
    shifted = Replay(time=record.time, position=record.position + 0.01 * unit.stroke,
                     chamber_pressure_alpha=record.chamber_pressure_alpha + 0.02 * full,
                     chamber_pressure_beta=record.chamber_pressure_beta - 0.03 * full,
                     supply_mass=np.zeros(len(record)), heat_mode="isothermal", unit=unit,
                     elapsed=0.0)
    errors = modelling_errors(record, shifted, unit.stroke)
    assert errors.position_rms_pct == pytest.approx(1.0)
    assert errors.chamber_pressure_alpha_rms_pct == pytest.approx(2.0)
    assert errors.chamber_pressure_beta_rms_pct == pytest.approx(3.0)
    assert full == pytest.approx(np.max([record.chamber_pressure_alpha,
                                         record.chamber_pressure_beta])
                                 - np.min([record.chamber_pressure_alpha,
                                           record.chamber_pressure_beta]))


@pytest.mark.parametrize("velocity,delay", [(0.5, 0.02), (1.2, 0.0), (0.2, 0.05)])
@pytest.mark.parametrize("forward", [True, False])
def test_time_to_end_stop_of_a_ramp_is_exact(velocity, delay, forward):
    stroke, switch = 0.24, 0.1
    t = np.arange(0.0, 2.0, 1e-3)
    travel = np.clip(velocity * (t - switch - delay), 0.0, stroke)
    x = travel if forward else stroke - travel
    expected = delay + stroke * (1.0 - END_STOP_TOLERANCE) / velocity
    assert time_to_end_stop(t, x, switch, 2.0, forward, stroke) == pytest.approx(expected,
                                                                                  abs=1e-9)
    # a phase that ends before the end-stop has no time to end-stop
    end = switch + delay + 0.5 * stroke / velocity
    assert np.isnan(time_to_end_stop(t, x, switch, end, forward, stroke))
    # a trace that does not move has none either
    assert np.isnan(time_to_end_stop(t, np.zeros_like(t) if forward else np.full_like(t, stroke),
                                     switch, 2.0, forward, stroke))
