"""Orifice conductance from a target motion, found by root finding on the model."""

import dataclasses

import pytest

from pneumo_twin.errors import DomainError
from pneumo_twin.models.throttle_target import (_RESOLVED, orifice_conductance_for_target,
                                                resolve_unit, resolve_velocity_targets)
from pneumo_twin.models.work_cycle import simulate_work_cycle


@pytest.mark.parametrize("velocity", [0.5, 1.0])
def test_beta_orifice_gives_the_requested_forward_velocity(unit_factory, ambient,
                                                           supply_pressure, velocity):
    result = orifice_conductance_for_target(unit_factory(end_stop_pct=10.0), ambient,
                                            max_velocity=velocity,
                                            supply_pressure=supply_pressure)
    assert result.unit.throttle_beta.orifice.sonic_conductance == result.sonic_conductance
    # An independent run with the conductance found.
    cycle = simulate_work_cycle(result.unit, ambient, supply_pressure=supply_pressure,
                                output_interval=None)
    assert cycle.max_forward_velocity == pytest.approx(velocity, rel=0.01)


def test_faster_targets_need_wider_orifices(unit_factory, ambient, supply_pressure):
    unit = unit_factory()
    slow = orifice_conductance_for_target(unit, ambient, max_velocity=0.4)
    fast = orifice_conductance_for_target(unit, ambient, max_velocity=0.8)
    assert fast.sonic_conductance > slow.sonic_conductance


def test_forward_motion_time_target(unit_factory, ambient, supply_pressure):
    result = orifice_conductance_for_target(unit_factory(), ambient, motion_time=0.6,
                                            supply_pressure=supply_pressure)
    assert result.cycle.forward_motion_time == pytest.approx(0.6, rel=0.01)


def test_work_cycle_target_is_resolved(unit_factory, ambient, supply_pressure):
    unit = unit_factory(forward_velocity_target=0.7)
    resolved = resolve_velocity_targets(unit, ambient, supply_pressure=supply_pressure)
    assert resolved.throttle_beta.orifice.sonic_conductance != \
        unit.throttle_beta.orifice.sonic_conductance
    cycle = simulate_work_cycle(resolved, ambient, supply_pressure=supply_pressure)
    assert cycle.max_forward_velocity == pytest.approx(0.7, rel=0.01)
    # simulate_work_cycle simulates the unit it is given: the configured orifice, not the target
    as_given = simulate_work_cycle(unit, ambient, supply_pressure=supply_pressure)
    assert abs(as_given.max_forward_velocity / 0.7 - 1.0) > 0.02


def test_resolve_unit_is_memoised_on_the_parameters_not_the_name(unit_factory, ambient,
                                                                  supply_pressure):
    unit = unit_factory(forward_velocity_target=0.55)
    first = resolve_unit(unit, ambient, supply_pressure=supply_pressure)
    hits = _RESOLVED.hits
    renamed = resolve_unit(dataclasses.replace(unit, name="another"), ambient,
                           supply_pressure=supply_pressure)
    assert _RESOLVED.hits == hits + 1
    assert renamed.name == "another" and first.name == unit.name
    assert renamed.throttle_beta == first.throttle_beta
    assert first.throttle_beta.orifice.sonic_conductance == pytest.approx(
        resolve_velocity_targets(unit, ambient, supply_pressure=supply_pressure)
        .throttle_beta.orifice.sonic_conductance, rel=1e-12)
    # another supply pressure is another resolution
    lower = resolve_unit(unit, ambient, supply_pressure=0.8 * supply_pressure)
    assert lower.throttle_beta.orifice.sonic_conductance != \
        first.throttle_beta.orifice.sonic_conductance
    # a unit without targets comes back as it is
    plain = unit_factory()
    assert resolve_unit(plain, ambient, supply_pressure=supply_pressure) is plain


def test_unreachable_target_names_the_reachable_range(unit_factory, ambient):
    with pytest.raises(DomainError, match=r"^max_velocity = 50\.0: must be in \["):
        orifice_conductance_for_target(unit_factory(), ambient, max_velocity=50.0)
    with pytest.raises(DomainError, match="^side"):
        orifice_conductance_for_target(unit_factory(), ambient, side="gamma", max_velocity=1.0)
