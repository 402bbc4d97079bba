"""The energy-saving advisor (``pneumo-twin advise``): boundaries found by search, savings never
negative, the combination re-simulated, clear messages, a stable JSON document."""

import argparse
import dataclasses
import json
import math
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import yaml

from pneumo_twin.advisor.catalogue import (CYLINDER_BORES, MIN_REGULATED_GAUGE_PRESSURE,
                                           NO_SAVING_BELOW, TUBE_INNER_DIAMETERS,
                                           valve_effective_diameter)
from pneumo_twin.advisor.measures import (AdvisorSettings, apply_parameters)
from pneumo_twin.advisor.plan import advise_plant, advise_unit
from pneumo_twin.advisor.report import PlantAdvice
from pneumo_twin.advisor.search import (Evaluator, force_margin, lowest_feasible,
                                        pressure_for_margin, static_load)
from pneumo_twin.commands import advise
from pneumo_twin.config import load_plant
from pneumo_twin.errors import DomainError
from pneumo_twin.models.parameters import ForceWindow
from pneumo_twin.models.throttle_target import resolve_unit
from pneumo_twin.models.work_cycle import simulate_work_cycle
from pneumo_twin.physics.constants import STANDARD_GRAVITY

REPO = Path(__file__).resolve().parents[2]
CONFIG = REPO / "config" / "plant.yaml"


@pytest.fixture(scope="module")
def plant():
    return load_plant(CONFIG)


@pytest.fixture(scope="module")
def cache(tmp_path_factory):
    return tmp_path_factory.mktemp("advise-cache")


@pytest.fixture(scope="module")
def advice(plant, cache):
    """The default plant's advice (every unit, default rules), simulated once."""
    return advise_plant(plant, cache_dir=cache, workers=2)


def _air_mass(result, plant):
    return (result.chamber_beta_discharged_mass if plant.accounting == "chamber_beta_discharge"
            else result.supply_mass)


def _machine_unit(plant, name):
    for machine, unit in plant.units():
        if unit.name == name:
            return machine, unit
    raise KeyError(name)


# -- fast: the search, the static forces, the per-side supply ----------------------------------

@pytest.mark.parametrize("seed", range(12))
def test_lowest_feasible_brackets_the_boundary_of_generated_slacks(seed):
    rng = np.random.default_rng(seed)
    low, high = 1.5e5, 7e5
    root = rng.uniform(low + 1e4, high - 1e4)
    shape = seed % 3
    calls = []

    def slack(x):
        calls.append(x)
        if shape == 0:
            return (x - root) / root                       # smooth
        if shape == 1:
            return math.tanh(5 * (x - root) / root) ** 3   # flat near the root
        return 0.05 if x >= root else -1.0                 # a jump (a stall below the root)

    found, evaluations = lowest_feasible(slack, low, high)
    assert evaluations == len(calls) <= 40
    assert slack(found) >= 0.0
    assert root <= found <= root + 2.5e-3 * high
    # a feasible low end is returned as it is
    assert lowest_feasible(lambda x: 1.0, low, high) == (low, 1)


def test_static_load_adds_gravity_windows_and_coulomb_friction(plant):
    _, unit_b = _machine_unit(plant, "unit_b")
    _, unit_c = _machine_unit(plant, "unit_c")
    weight = unit_b.load.moving_mass * STANDARD_GRAVITY
    friction = unit_b.load.coulomb_friction
    assert static_load(unit_b, "forward") == pytest.approx(weight + friction)
    assert static_load(unit_b, "backward") == pytest.approx(friction - weight)
    assert static_load(unit_c, "forward") == pytest.approx(100.0 + friction)
    assert static_load(unit_c, "backward") == pytest.approx(friction)
    # overlapping windows add where they overlap, only there
    load = dataclasses.replace(unit_c.load, forces=(
        ForceWindow(force=60.0, start_fraction=0.0, end_fraction=0.5, during="forward"),
        ForceWindow(force=50.0, start_fraction=0.0, end_fraction=1.0, during="always"),
        ForceWindow(force=-30.0, start_fraction=0.45, end_fraction=0.47, during="forward")))
    unit = dataclasses.replace(unit_c, load=load)
    assert static_load(unit, "forward") == pytest.approx(110.0 + friction)
    assert static_load(unit, "backward") == pytest.approx(friction - 50.0)
    # the margin and the pressure that gives it are inverse
    pressure = pressure_for_margin(unit_c, plant.ambient, 1.7, "forward")
    assert force_margin(unit_c, plant.ambient, pressure, "forward") == pytest.approx(1.7)


def test_valve_effective_diameter_is_the_five_c_rule():
    for conductance in np.geomspace(1e-9, 1e-6, 7):
        area_mm2 = math.pi / 4 * (valve_effective_diameter(conductance) * 1e3) ** 2
        assert area_mm2 == pytest.approx(5.0 * conductance * 1e8, rel=0.01)
    assert list(CYLINDER_BORES) == sorted(CYLINDER_BORES)
    assert list(TUBE_INNER_DIAMETERS) == sorted(TUBE_INNER_DIAMETERS)


def test_return_side_pressure_is_a_second_regulator(plant):
    machine, unit = _machine_unit(plant, "unit_a")
    p_s = machine.supply_pressure
    unit = resolve_unit(unit, plant.ambient, supply_pressure=p_s)
    same = simulate_work_cycle(unit, plant.ambient, supply_pressure=p_s, output_interval=None)
    equal = simulate_work_cycle(unit, plant.ambient, supply_pressure=p_s, output_interval=None,
                                return_supply_pressure=p_s)
    assert equal.supply_mass == pytest.approx(same.supply_mass, rel=1e-12)
    assert equal.period == pytest.approx(same.period, rel=1e-12)
    low = 4.0e5
    lower = simulate_work_cycle(unit, plant.ambient, supply_pressure=p_s, output_interval=None,
                                return_supply_pressure=low)
    # side beta refills to the return pressure during the stop, side alpha still to p_s
    assert lower.events[0].state[7] == pytest.approx(low, rel=2e-3)
    assert lower.residual_chamber_pressure_alpha < 1.2 * plant.ambient.pressure
    assert float(lower.events[-1].state[1]) < p_s
    assert lower.totals.supply_mass_beta < same.totals.supply_mass_beta
    assert lower.totals.supply_mass_alpha == pytest.approx(same.totals.supply_mass_alpha,
                                                           rel=0.05)
    assert abs(lower.conservation_residual) < 1e-6 * lower.supply_mass


def test_settings_and_flags_are_checked_in_one_line(capsys):
    with pytest.raises(DomainError, match="max_slowdown"):
        AdvisorSettings(max_slowdown=-0.01)
    with pytest.raises(DomainError, match="force_margin"):
        AdvisorSettings(force_margin=0.9)
    for argv in (["--max-slowdown", "-1"], ["--force-margin", "0.5"], ["--dwell-cut", "100"],
                 ["--unit", "machine_1/nope"]):
        code, _, err = _run(argv + ["--no-figures"], capsys)
        assert code == 2
        lines = err.strip().splitlines()
        assert len(lines) == 1 and lines[0].startswith("pneumo-twin: error: ")
        assert argv[0] in lines[0]


def _run(argv, capsys):
    parser = argparse.ArgumentParser()
    advise.add_arguments(parser)
    try:
        code = advise.run(parser.parse_args(argv))
    except SystemExit as exit_:
        code = exit_.code
    captured = capsys.readouterr()
    return code, captured.out, captured.err


def _plant_file(tmp_path, edit):
    document = yaml.safe_load(CONFIG.read_text())
    specific = document["plant"]["compressor"]["specific_power"]
    specific["record"] = str((CONFIG.parent / specific["record"]).resolve())
    edit(document["plant"])
    path = tmp_path / "plant.yaml"
    path.write_text(yaml.safe_dump(document))
    return path


def test_impossible_rules_and_stalled_units_get_a_message_each(tmp_path, capsys):
    def heavy(plant):
        units = plant["machines"][0]["units"]
        units[2]["load"]["forces"][0]["force"] = 220.0   # margin 1.1 at p_s
    path = _plant_file(tmp_path, heavy)
    code, out, err = _run([str(path), "--max-slowdown", "0", "--unit", "machine_1/unit_c",
                           "--no-figures", "--workers", "1",
                           "--cache-dir", str(tmp_path / "cache"),
                           "--output", str(tmp_path / "out")], capsys)
    assert code == 0, err
    assert "Traceback" not in out + err
    document = json.loads((tmp_path / "out" / "advice.json").read_text())
    unit_c, = document["units"]
    rows = {row["measure"]: row for row in unit_c["rows"]}
    assert rows["supply_pressure"]["status"] == "infeasible"
    assert "forward force margin at 6.250 bar abs is 1.1" in rows["supply_pressure"]["reason"]
    assert rows["bore"]["status"] == "infeasible"
    for row in unit_c["rows"]:
        assert row["saving_per_cycle_J"] == 0.0 or row["measure"] in ("tubes", "dwell",
                                                                      "combined")
        assert row["saving_per_cycle_J"] >= 0.0

    # A unit that cannot reach its end-stop at the configured p_s at all: the plant loader
    # refuses it, in one line naming the unit and why (nothing to advise on)
    def stalled(plant):
        plant["machines"][0]["units"][1]["load"]["moving_mass"] = 40.0   # 392 N > 257 N
    (tmp_path / "stalled").mkdir()
    path = _plant_file(tmp_path / "stalled", stalled)
    code, out, err = _run([str(path), "--unit", "machine_1/unit_b", "--no-figures",
                           "--workers", "1", "--cache-dir", str(tmp_path / "cache"),
                           "--output", str(tmp_path / "out_stalled")], capsys)
    assert code == 2 and "Traceback" not in out + err
    assert re.search(r"unit 'unit_b' resists the forward stroke with 397\.3 N .* the piston "
                     r"cannot move", err), err


@pytest.mark.slow
@pytest.mark.parametrize("case", ["A", "B", "C"])
def test_a_unit_at_its_minimum_gets_no_saving_rows(plant, case, tmp_path):
    machine, unit = _machine_unit(plant, {"A": "unit_a", "B": "unit_b", "C": "unit_c"}[case])
    # smallest ISO 6432 bore, tubes at the configured minimum, a dwell long enough to
    # discharge chamber beta, light loads, and no slowdown allowed
    load = dataclasses.replace(unit.load, moving_mass=0.2, viscous_friction=2.0, forces=tuple(
        dataclasses.replace(w, force=5.0) for w in unit.load.forces))
    cylinder = dataclasses.replace(unit.cylinder, bore=0.008, dead_volume_alpha=3e-6,
                                   dead_volume_beta=3e-6)
    pipes = {f"pipe_{side}": dataclasses.replace(getattr(unit, f"pipe_{side}"),
                                                 length=unit.min_tube_length)
             for side in ("alpha", "beta")}
    work_cycle = dataclasses.replace(unit.work_cycle, dwell_time=1.5,
                                     forward_velocity_target=0.3)
    throttle_alpha = dataclasses.replace(unit.throttle_alpha, orifice=dataclasses.replace(
        unit.throttle_alpha.orifice, sonic_conductance=4e-10))
    small = dataclasses.replace(unit, cylinder=cylinder, load=load, work_cycle=work_cycle,
                                throttle_alpha=throttle_alpha, **pipes)
    result = advise_unit(plant, machine, small, AdvisorSettings(max_slowdown=0.0),
                         specific_energy=4.05e5, cache_dir=tmp_path)
    assert not result.problem
    assert [row.status for row in result.rows] == ["no saving"] * 6, [
        (row.measure, row.status, row.reason) for row in result.rows]
    for row in result.rows:
        assert row.saving_per_cycle_J == 0.0 and row.saving_per_year_kWh == 0.0
        assert row.cost_saving_per_year == 0.0 and row.co2_saving_per_year_kg == 0.0
    assert "fully discharged" in result.rows[4].reason


# -- slow: the default plant's advice ----------------------------------------------------------

@pytest.mark.slow
def test_energy_does_not_grow_as_supply_pressure_falls(plant, advice, cache):
    curve = advice.tradeoff
    pressures = np.array(curve["supply_pressure_Pa"])
    energies = np.array(curve["energy_per_cycle_J"])
    assert len(pressures) >= 8 and np.all(np.diff(pressures) > 0)
    assert np.all(np.diff(energies) > 0), energies
    periods = np.array(curve["cycle_period_s"])
    assert np.all(np.diff(periods) < 0), periods     # lower p_s: a longer cycle
    # every unit, between its advised p_s and 5 % below it and the configured one
    for unit_advice in advice.units:
        machine, configured = _machine_unit(plant, unit_advice.unit)
        row = next(r for r in unit_advice.rows if r.measure == "supply_pressure")
        unit, advised, _ = apply_parameters(configured, row.parameters)
        evaluator = Evaluator(plant.ambient, machine.supply_temperature, cache_dir=cache)
        masses = [evaluator.cycle(unit, p)["supply_mass"]
                  for p in np.linspace(0.95 * advised, machine.supply_pressure, 5)]
        assert np.all(np.diff(masses) > 0), (unit_advice.unit, masses)


@pytest.mark.slow
def test_advised_supply_pressure_is_the_boundary_of_the_rules(plant, advice):
    settings = AdvisorSettings()
    for unit_advice in advice.units:
        machine, configured = _machine_unit(plant, unit_advice.unit)
        row = next(r for r in unit_advice.rows if r.measure == "supply_pressure")
        assert row.status == "saving"
        unit, pressure, _ = apply_parameters(configured, row.parameters)
        assert pressure < machine.supply_pressure
        base = simulate_work_cycle(unit, plant.ambient, supply_pressure=machine.supply_pressure,
                                   output_interval=None)
        assert base.forward_motion_time == pytest.approx(unit_advice.forward_motion_time_s,
                                                         rel=1e-9)

        def keeps_rules(p, unit=unit, base=base):
            cycle = simulate_work_cycle(unit, plant.ambient, supply_pressure=p,
                                        output_interval=None)
            times = (cycle.forward_motion_time <= 1.05 * base.forward_motion_time
                     and cycle.backward_motion_time <= 1.05 * base.backward_motion_time)
            margins = all(force_margin(unit, plant.ambient, p, d) >= settings.force_margin
                          for d in ("forward", "backward"))
            regulator = p >= plant.ambient.pressure + MIN_REGULATED_GAUGE_PRESSURE
            return times and margins and regulator, cycle

        ok, cycle = keeps_rules(pressure)
        assert ok
        assert cycle.supply_mass == pytest.approx(row.air_mass_after_kg, rel=1e-9)
        assert not keeps_rules(0.95 * pressure)[0]


@pytest.mark.slow
def test_savings_are_never_negative(advice):
    for row in advice.rows():
        assert row.status in ("saving", "no saving", "infeasible")
        assert row.saving_per_cycle_J >= 0.0 and row.saving_per_year_kWh >= 0.0
        assert row.cost_saving_per_year >= 0.0 and row.co2_saving_per_year_kg >= 0.0
        if row.status == "saving":
            assert row.energy_after_J < (1 - NO_SAVING_BELOW) * row.energy_before_J
            assert row.saving_per_cycle_J == pytest.approx(row.energy_before_J
                                                           - row.energy_after_J)
            assert max(row.forward_time_change_pct, row.backward_time_change_pct) <= 5.0 + 1e-9


@pytest.mark.slow
def test_combined_saving_is_the_resimulation_and_at_most_the_sum(plant, advice):
    for unit_advice in advice.units:
        machine, configured = _machine_unit(plant, unit_advice.unit)
        combined = unit_advice.combined
        assert combined.status == "saving"
        unit, pressure, return_pressure = apply_parameters(configured, combined.parameters)
        cycle = simulate_work_cycle(unit, plant.ambient, supply_pressure=pressure,
                                    output_interval=None, return_supply_pressure=return_pressure)
        energy = advice.specific_energy_J_per_kg * _air_mass(cycle, plant)
        assert energy == pytest.approx(combined.energy_after_J, rel=1e-9)
        assert cycle.forward_motion_time <= 1.05 * unit_advice.forward_motion_time_s
        assert cycle.backward_motion_time <= 1.05 * unit_advice.backward_motion_time_s
        singles = sum(r.saving_per_cycle_J for r in unit_advice.rows
                      if r.measure not in ("combined", "dwell"))
        best = max(r.saving_per_cycle_J for r in unit_advice.rows if r.measure != "combined")
        assert combined.saving_per_cycle_J <= singles
        assert combined.saving_per_cycle_J >= 0.9 * min(best, singles)


def _documented_keys(section):
    text = (REPO / "docs" / "advisor.md").read_text()
    body = text.split(f"### {section}\n", 1)[1].split("\n#", 1)[0]
    return re.findall(r"^\| `([a-zA-Z0-9_]+)`", body, flags=re.M)


@pytest.mark.slow
def test_json_document_is_documented_and_round_trips(advice, plant, cache, tmp_path, capsys):
    document = advice.as_dict()
    assert json.loads(json.dumps(document)) == document
    assert PlantAdvice.from_dict(json.loads(json.dumps(document))).as_dict() == document
    assert list(document) == _documented_keys("Top level")
    unit = document["units"][0]
    assert list(unit) == _documented_keys("Per unit")
    assert list(unit["rows"][0]) == _documented_keys("Per row")
    assert list(unit["rows"][0]["parameters"]) == _documented_keys("Parameters")
    assert list(document["summary"]) == _documented_keys("Summary")
    assert list(document["tradeoff"]) == _documented_keys("Trade-off curve")
    assert list(document["stats"]) == _documented_keys("Stats")
    # the command gives the same document from the cache, without simulating
    code, out, err = _run(["--format", "json", "--cache-dir", str(cache), "--workers", "1",
                           "--output", str(tmp_path)], capsys)
    assert code == 0
    again = json.loads(out)
    assert again["stats"]["simulated"] == 0
    for key in ("stats",):
        again.pop(key), document.pop(key)
    assert again == document
    assert (tmp_path / "figures" / "energy_per_unit.png").stat().st_size > 10_000
    assert (tmp_path / "figures" / f"tradeoff_{advice.tradeoff['unit']}.png").exists()
    assert "0 cycles simulated" in err and "wall clock" in err


@pytest.mark.slow
def test_the_cached_advice_compiles_nothing_and_imports_no_numba(advice, cache, tmp_path):
    """Every cycle from the cache: the process never imports numba (its import alone takes
    most of a second), so the cached advice stays well within its second."""
    code = ("import sys; from pneumo_twin.cli import main; "
            f"code = main(['advise', '--no-figures', '--format', 'json', '--cache-dir', "
            f"{str(cache)!r}, '--output', {str(tmp_path)!r}]); "
            "assert code == 0, code; "
            "assert 'numba' not in sys.modules, 'the cached advice imported numba'")
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                            cwd=REPO, timeout=120)
    assert result.returncode == 0, result.stderr[-2000:]
    assert "0 cycles simulated" in result.stderr
    assert json.loads(result.stdout)["stats"]["simulated"] == 0


def test_docstring_examples_run():
    import doctest

    from pneumo_twin.advisor import catalogue

    failures, tried = doctest.testmod(catalogue)
    assert tried >= 1 and failures == 0
