"""When the supply matters (studies/supply_map.py, ``pneumo-twin extended --map``): the map's
trends are the physics', and the rule of thumb the assessment warns with agrees with them.

Trends (each checked between two points of the map, A_331, coarse grid, few cycles):
- a regulator starved far below the valve's demand (C_reg = 1e-9 against the valve's 4.4e-8)
  cannot refill the vessel between strokes: the vessel pressure sags, the forward stroke is
  slower and the chambers are charged to a lower pressure, so E_c falls by far, DTVA (constant
  p_s) overestimates it by more than 5 % and the steady-state method overestimates more;
- a narrow supply pipe (4 mm) chokes while a chamber fills: p_s at the valve inlet drops much
  deeper and the forward stroke is longer, but the choked pipe throttles the draw, so the
  vessel behind it sags no more and DTVA stays within 5 %;
- without a vessel (a 10 mL junction) the regulator alone follows the draw: the pressure
  behind the supply pipe sags further than in a vessel.
The points are taken around a 0.5 L vessel, so that the starved states settle within the
test's four cycles (the map's 9.6 L vessel takes 30).
"""

import dataclasses
import math
import warnings

import pytest

from pneumo_twin.models.assessment import _warn_weak_supply
from pneumo_twin.models.supply_network import (DTVA_ERROR_LIMIT_PCT, dtva_misestimates,
                                               supply_conductance, supply_conductance_ratio)
from pneumo_twin.studies import supply_map

pytestmark = pytest.mark.timeout(600)


def _machine(plant, **changes):
    machine = plant.machines[0]
    if "regulator" in changes:
        machine = dataclasses.replace(machine, regulator=dataclasses.replace(
            machine.regulator, sonic_conductance=changes["regulator"]))
    if "bore" in changes:
        machine = dataclasses.replace(machine, units=tuple(
            dataclasses.replace(u, supply_pipe=dataclasses.replace(
                u.supply_pipe, inner_diameter=changes["bore"])) for u in machine.units))
    return machine


SMALL_VESSEL = 0.5e-3    # [m^3]: the starved states settle within the test's few cycles


@pytest.fixture(scope="module")
def small_vessel_plant(plant):
    """The default plant with a 0.5 L vessel."""
    machine = plant.machines[0]
    machine = dataclasses.replace(machine, vessel=dataclasses.replace(machine.vessel,
                                                                      volume=SMALL_VESSEL))
    return dataclasses.replace(plant, machines=(machine,))


@pytest.fixture(scope="module")
def rows(small_vessel_plant, tmp_path_factory):
    """Four points of the map around a 0.5 L vessel: the plant's regulator, a starved one, a
    4 mm pipe, no vessel."""
    machine = small_vessel_plant.machines[0]
    result, _ = supply_map.run_supply_map(
        small_vessel_plant, "A_331",
        regulator_conductances=(1e-9, machine.regulator.sonic_conductance),
        supply_bores=(0.004,), vessel_volumes=(supply_map.NO_VESSEL_VOLUME,),
        grid_spacing=0.08, min_cycles=4, max_cycles=4, cache_dir=None,
        dtva_cache_dir=tmp_path_factory.mktemp("dtva"), workers=2)
    return {(r["axis"], r["value"]): r for r in result}


def test_the_supply_conductance_is_the_regulator_and_the_choked_pipe_in_series(plant):
    machine = plant.machines[0]
    unit = machine.units[0]
    both = supply_conductance(machine, unit)
    assert both < min(machine.regulator.sonic_conductance,
                      supply_conductance(_machine(plant, regulator=1e-4), unit))
    ratios = [supply_conductance_ratio(_machine(plant, regulator=c), unit)
              for c in (1e-9, 1e-8, 1e-7, 1e-6)]
    assert ratios == sorted(ratios)
    bores = [supply_conductance_ratio(machine, _machine(plant, bore=d).units[0])
             for d in (0.004, 0.006, 0.008, 0.012)]
    assert bores == sorted(bores)
    # a very strong regulator leaves the pipe: C_pipe ~ D^2
    wide, narrow = (supply_conductance(_machine(plant, regulator=1e-4, bore=d),
                                       _machine(plant, bore=d).units[0]) for d in (0.008, 0.004))
    assert wide / narrow == pytest.approx(4.0, rel=1e-6)
    assert math.isinf(supply_conductance(machine, dataclasses.replace(unit, supply_pipe=None)))


def test_the_assessment_warns_for_a_starved_supply_only(plant):
    with pytest.warns(UserWarning, match="may misestimate E_c by more than 5 %"):
        _warn_weak_supply(_machine(plant, regulator=1e-9), plant.ambient.temperature)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        _warn_weak_supply(plant.machines[0], plant.ambient.temperature)
        _warn_weak_supply(_machine(plant, bore=0.004), plant.ambient.temperature)


@pytest.mark.slow
def test_a_starved_regulator_lowers_e_c_slows_the_stroke_and_misleads_dtva(small_vessel_plant,
                                                                           rows):
    base = rows[("regulator_conductance",
                  small_vessel_plant.machines[0].regulator.sonic_conductance)]
    starved = rows[("regulator_conductance", 1e-9)]
    assert starved["vessel_pressure_min_Pa"] < base["vessel_pressure_min_Pa"] - 0.05e6
    assert starved["forward_motion_time_extended_s"] > base["forward_motion_time_extended_s"]
    assert starved["E_c_extended_J"] < 0.9 * base["E_c_extended_J"]
    assert starved["dtva_error_pct"] > DTVA_ERROR_LIMIT_PCT > abs(base["dtva_error_pct"])
    assert starved["overestimation_pct"] > base["overestimation_pct"]


@pytest.mark.slow
def test_a_narrow_supply_pipe_chokes_deep_dips_and_longer_strokes_but_dtva_holds(
        small_vessel_plant, rows):
    base = rows[("regulator_conductance",
                  small_vessel_plant.machines[0].regulator.sonic_conductance)]
    narrow = rows[("supply_bore", 0.004)]
    assert narrow["p_s_min_Pa"] < 0.6 * base["p_s_min_Pa"]
    assert narrow["forward_motion_time_extended_s"] > \
        1.05 * base["forward_motion_time_extended_s"]
    # the choked pipe throttles the draw: the vessel behind it sags no more than with 8 mm
    assert narrow["vessel_pressure_min_Pa"] > base["vessel_pressure_min_Pa"] - 1e3
    assert abs(narrow["dtva_error_pct"]) < DTVA_ERROR_LIMIT_PCT


@pytest.mark.slow
def test_without_a_vessel_the_pressure_behind_the_pipe_sags_further(small_vessel_plant, rows):
    base = rows[("regulator_conductance",
                  small_vessel_plant.machines[0].regulator.sonic_conductance)]
    bare = rows[("vessel_volume", supply_map.NO_VESSEL_VOLUME)]
    assert bare["vessel_pressure_min_Pa"] < base["vessel_pressure_min_Pa"] - 5e3


@pytest.mark.slow
def test_the_rule_of_thumb_agrees_with_the_regulator_axis_and_the_figures_are_written(
        small_vessel_plant, rows, tmp_path):
    for (axis, value), row in rows.items():
        if axis != "regulator_conductance":
            continue
        machine = _machine(small_vessel_plant, regulator=value)
        assert dtva_misestimates(machine, machine.units[0]) == (
            abs(row["dtva_error_pct"]) > DTVA_ERROR_LIMIT_PCT), row
    listed = list(rows.values())
    for path in (supply_map.supply_map_figure(listed, tmp_path / "map.png"),
                 supply_map.supply_ratio_figure(listed, tmp_path / "ratio.png")):
        assert path.stat().st_size > 10_000
    assert supply_map.map_markdown(listed).count("\n") == len(listed) + 1
