"""The two-axis supply map (studies/supply_map.py, ``pneumo-twin extended --map-2d``): a weak
regulator combined with a narrow supply pipe.

Trends (each checked at two points, A_331, coarse grid, 0.5 L vessel, four cycles):
- the two restrictions act in series on the stroke: behind a starved regulator a narrow pipe
  still chokes while the chamber fills, so the forward stroke is longer than with either
  restriction alone;
- the energy error is the regulator's: a starved regulator cannot refill the vessel between
  strokes whatever the pipe, so DTVA overestimates E_c by more than 5 % with the narrow and
  with the wide pipe, and the rule of thumb (the series conductance against the valve's) says
  so at both points.
"""

import dataclasses

import pytest

from pneumo_twin.models.supply_network import DTVA_ERROR_LIMIT_PCT, dtva_misestimates
from pneumo_twin.studies import supply_map

pytestmark = pytest.mark.timeout(600)

STARVED = 1e-9      # [m^3/(s Pa)]: 44 times below the valve's supply way
NARROW, WIDE = 0.004, 0.008     # [m]


@pytest.fixture(scope="module")
def small_vessel_plant(plant):
    machine = plant.machines[0]
    machine = dataclasses.replace(machine, vessel=dataclasses.replace(machine.vessel,
                                                                      volume=0.5e-3))
    return dataclasses.replace(plant, machines=(machine,))


@pytest.fixture(scope="module")
def rows(small_vessel_plant, tmp_path_factory):
    regulator = small_vessel_plant.machines[0].regulator.sonic_conductance
    result, _ = supply_map.run_supply_map_2d(
        small_vessel_plant, "A_331", regulator_conductances=(STARVED, regulator),
        supply_bores=(NARROW, WIDE), grid_spacing=0.08, min_cycles=4, max_cycles=4,
        cache_dir=None, dtva_cache_dir=tmp_path_factory.mktemp("dtva"), workers=2)
    return {(r["value"], r["supply_bore"]): r for r in result}


def test_points_combine_both_axes(small_vessel_plant):
    points = supply_map.map_2d_points(small_vessel_plant, regulator_conductances=(1e-9, 1e-8),
                                      supply_bores=(0.004, 0.006, 0.008))
    assert len(points) == 6
    for axis, (conductance, bore), spec in points:
        assert axis == supply_map.TWO_AXES
        assert spec.machine.regulator.sonic_conductance == conductance
        assert {u.supply_pipe.inner_diameter for u in spec.machine.units} == {bore}
        assert spec.machine.vessel == small_vessel_plant.machines[0].vessel


@pytest.mark.slow
def test_a_narrow_pipe_behind_a_starved_regulator_lengthens_the_stroke_further(
        small_vessel_plant, rows):
    regulator = small_vessel_plant.machines[0].regulator.sonic_conductance
    both = rows[(STARVED, NARROW)]["forward_motion_time_extended_s"]
    assert both > 1.03 * rows[(STARVED, WIDE)]["forward_motion_time_extended_s"]
    assert both > 1.03 * rows[(regulator, NARROW)]["forward_motion_time_extended_s"]
    # the narrow pipe chokes: p_s at the valve dips deeper than behind the wide one
    assert rows[(STARVED, NARROW)]["p_s_min_Pa"] < 0.6 * rows[(STARVED, WIDE)]["p_s_min_Pa"]


@pytest.mark.slow
def test_a_starved_regulator_misleads_dtva_with_either_pipe(small_vessel_plant, rows, tmp_path):
    machine = small_vessel_plant.machines[0]
    for bore in (NARROW, WIDE):
        starved = rows[(STARVED, bore)]
        assert starved["dtva_error_pct"] > DTVA_ERROR_LIMIT_PCT
        assert starved["vessel_pressure_min_Pa"] < \
            rows[(machine.regulator.sonic_conductance, bore)]["vessel_pressure_min_Pa"] - 0.05e6
        varied = dataclasses.replace(
            machine, regulator=dataclasses.replace(machine.regulator, sonic_conductance=STARVED),
            units=tuple(dataclasses.replace(u, supply_pipe=dataclasses.replace(
                u.supply_pipe, inner_diameter=bore)) for u in machine.units))
        assert dtva_misestimates(varied, varied.units[0])
    listed = list(rows.values())
    assert supply_map.supply_map_2d_figure(listed, tmp_path / "map2d.png").stat().st_size > 10_000
    assert supply_map.map_2d_markdown(listed).count("\n") == len(listed) + 1
