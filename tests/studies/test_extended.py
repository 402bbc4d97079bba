"""The extended model against DTVA (studies/extended.py, ``pneumo-twin extended``): the ideal
supply limit, mass conservation, the command's JSON, grid convergence. No ROS."""

import argparse
import dataclasses
import json

import numpy as np
import pytest

from pneumo_twin.commands import extended as command
from pneumo_twin.errors import DomainError
from pneumo_twin.models.parameters import Pipe
from pneumo_twin.models.work_cycle import simulate_work_cycle
from pneumo_twin.studies import extended

pytestmark = pytest.mark.timeout(180)

COARSE = 0.04   # [m] the coarsest grid of the study: quick, within 0.05 % of 5 mm


@pytest.fixture(scope="module")
def a331_record(plant):
    """A_331 with the extended model of the default plant on the 40 mm grid."""
    cycle = extended.parse_case_label("A_331")
    (_, spec), = extended.extended_specs(plant, [cycle], grid_spacing=COARSE)
    return extended.simulate_extended(spec)


def _stiff_supply_plant(plant):
    """The default plant with short, wide pipes and an ideal regulator (stiff, open)."""
    machine = plant.machines[0]
    regulator = dataclasses.replace(machine.regulator, sonic_conductance=1e-6,
                                    proportional_band=5e3, time_constant=5e-3)
    units = tuple(dataclasses.replace(unit, supply_pipe=Pipe(length=0.1, inner_diameter=0.012))
                  for unit in machine.units)
    machine = dataclasses.replace(machine, regulator=regulator, units=units,
                                  inlet_pipe=Pipe(length=0.2, inner_diameter=0.025))
    return dataclasses.replace(plant, machines=(machine,))


def test_case_labels():
    cycle = extended.parse_case_label("A_231")
    assert (cycle.case, cycle.i, cycle.j, cycle.k, cycle.set) == ("A", 2, 3, 1, 1)
    assert (cycle.end_stop_pct, cycle.velocity_label, cycle.dwell_time) == (10.0, 1.0, 0.1)
    assert extended.parse_case_label("a331").label == "A_331"
    for bad in ("A_431", "D_111", "A31", ""):
        with pytest.raises(DomainError):
            extended.parse_case_label(bad)


@pytest.mark.slow
def test_ideal_supply_limit_reproduces_dtva(plant):
    """Short pipes and a stiff, large-conductance regulator: the extended model's per-cycle
    masses are the DTVA model's (constant p_s = the set pressure) within 1 %."""
    stiff = _stiff_supply_plant(plant)
    cycle = extended.parse_case_label("A_331")
    (_, spec), = extended.extended_specs(stiff, [cycle], grid_spacing=0.02, trace=False,
                                         min_cycles=3)
    record = extended.simulate_extended(spec)
    unit = spec.machine.units[0]
    reference = simulate_work_cycle(unit, plant.ambient,
                                    supply_pressure=spec.machine.supply_pressure,
                                    supply_temperature=spec.machine.supply_temperature,
                                    output_interval=None)
    assert spec.machine.regulator.set_pressure == spec.machine.supply_pressure
    assert record["periodic"]
    assert record["supply_port_mass"] == pytest.approx(reference.supply_mass, rel=0.01)
    assert record["chamber_beta_vented_mass"] == pytest.approx(
        reference.chamber_beta_discharged_mass, rel=0.01)
    assert record["period"] == pytest.approx(reference.period, rel=0.01)
    # a stiff supply: p_s dips by Z q for a wave transit (0.2 ms) only
    assert record["p_s_mean"] > 0.99 * spec.machine.supply_pressure
    # the same ideal-supply limit in the comparison's own terms
    row = extended.comparison_row(
        cycle, record, {"chamber_beta_discharged_mass": reference.chamber_beta_discharged_mass,
                        "supply_mass": reference.supply_mass, "steady_state_mass": {
                            "chamber_beta_discharge": 1.2e-3, "supply_port": 2.4e-3},
                        "start_chamber_pressure_beta": 6.25e5,
                        "residual_chamber_pressure_beta": 2e5, "period": reference.period,
                        "forward_motion_time": reference.forward_motion_time,
                        "max_forward_velocity": reference.max_forward_velocity,
                        "t_r": 1.0, "tau_pbeta": 0.1},
        accounting="chamber_beta_discharge", specific_energy=4e5,
        supply_pressure=spec.machine.supply_pressure)
    assert abs(row["extended_vs_dtva_pct"]) < 1.0


@pytest.mark.slow
def test_extended_model_conserves_mass(a331_record):
    record = a331_record
    inflow = record["regulator_inflow_total"]
    assert inflow > 5e-3                                  # several cycles of ~2.3 g
    assert abs(record["mass_balance_error"]) < 1e-10 * inflow
    assert abs(record["coupling_error"]) < 1e-12 * inflow + 1e-15
    # periodic cycle: what the regulator takes from p_d is what the unit draws (+ relief)
    assert record["regulator_inflow_mass"] == pytest.approx(
        record["supply_port_mass"] + record["regulator_relief_mass"], rel=5e-3)
    # the chamber-beta accounts: vented + pushed back to the supply = the cycle record's
    assert record["chamber_beta_vented_mass"] + record["chamber_beta_recirculated_mass"] \
        == pytest.approx(record["chamber_beta_discharge_mass"], rel=1e-12)
    assert 0.0 <= record["chamber_beta_recirculated_mass"] < 0.01 * \
        record["chamber_beta_discharge_mass"]
    # periodic to the tolerance, and the valve-inlet pressure moves around the set point
    assert record["periodic"] and record["periodicity_change"] < extended.CYCLE_TOLERANCE
    masses = [c["supply_port_mass"] for c in record["per_cycle"]]
    assert abs(masses[-1] / masses[-2] - 1.0) < extended.CYCLE_TOLERANCE
    assert record["p_s_min"] <= record["p_s_held_min"] < record["p_s_mean"] < 6.25e5
    trace = record["trace"]
    assert len(trace["time"]) == len(trace["position"]) == len(trace["draw"])
    assert trace["cycle_end"] == pytest.approx(
        sum(c["period"] for c in record["per_cycle"][-2:]), rel=1e-9)


def _run_command(argv, capsys):
    parser = argparse.ArgumentParser()
    command.add_arguments(parser)
    code = command.run(parser.parse_args(argv))
    return code, capsys.readouterr()


@pytest.mark.slow
def test_command_json(tmp_path, capsys):
    code, captured = _run_command(
        ["--format", "json", "--cases", "A_331", "--grid-spacing", str(COARSE), "--output",
         str(tmp_path / "out"), "--cache-dir", str(tmp_path / "cache"), "--workers", "1",
         "--no-figures"], capsys)
    assert code == 0
    document = json.loads(captured.out)
    assert document["accounting"] == "chamber_beta_discharge"
    (row,) = document["cases"]
    for key in ("case", "E_c_extended_J", "E_c_dtva_J", "E_ss_J", "overestimation_pct",
                "air_mass_extended_kg", "air_mass_dtva_kg", "steady_state_mass_kg",
                "p_s_min_Pa", "p_s_mean_Pa"):
        assert key in row, key
    assert row["case"] == "A_331"
    assert row["overestimation_pct"] == pytest.approx(
        100.0 * (row["E_ss_J"] - row["E_c_extended_J"]) / row["E_c_extended_J"], rel=1e-12)
    e_m = document["specific_energy_J_per_kg"]
    assert row["E_c_extended_J"] == pytest.approx(e_m * row["air_mass_extended_kg"])
    assert row["E_ss_J"] == pytest.approx(e_m * row["steady_state_mass_kg"])
    assert 0.0 < row["overestimation_pct"] < 25.0        # A_331 is partly discharged
    assert row["p_s_min_Pa"] < row["p_s_mean_Pa"] < 6.25e5
    assert "A_331" in captured.err                         # progress on stderr
    assert json.loads((tmp_path / "out" / "extended.json").read_text())["cases"][0] == row
    # a second run reads the extended and DTVA results from the cache
    code, captured = _run_command(
        ["--format", "json", "--cases", "A_331", "--grid-spacing", str(COARSE), "--output",
         str(tmp_path / "out"), "--cache-dir", str(tmp_path / "cache"), "--workers", "1",
         "--no-figures"], capsys)
    again = json.loads(captured.out)
    assert again["cases"][0]["cached"] is True
    assert again["cases"][0]["E_c_extended_J"] == row["E_c_extended_J"]


def test_command_bad_case_is_one_line(tmp_path, capsys):
    with pytest.raises(SystemExit) as exit_info:
        _run_command(["--cases", "A_931", "--output", str(tmp_path)], capsys)
    assert exit_info.value.code == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("pneumo-twin: error: case = 'A_931'")


@pytest.mark.slow
def test_grid_convergence(plant, tmp_path):
    """Coarser grids converge toward the finer one: the valve-inlet pressure error against the
    finest grid falls with the cell width, and the per-cycle masses stay within 0.5 %."""
    study = extended.grid_study(plant, "A_331", (0.04, 0.02, 0.01), timing=False,
                                cache_dir=tmp_path, min_cycles=3)
    rows = {round(row["grid_spacing_m"], 6): row for row in study["rows"]}
    assert study["reference_grid_spacing_m"] == 0.01
    assert rows[0.04]["p_s_rms_difference_Pa"] > rows[0.02]["p_s_rms_difference_Pa"] > 0.0
    assert rows[0.01]["p_s_rms_difference_Pa"] == 0.0
    for row in study["rows"]:
        assert row["error_vs_finest_max_pct"] < extended.LIVE_ERROR_LIMIT_PCT
        assert row["time_step_s"] <= row["grid_spacing_m"] / 560.0 * (1 + 1e-12)  # CFL-matched
    assert study["recommended_grid_spacing_m"] == 0.04
    assert rows[0.04]["cells"] * 4 == rows[0.01]["cells"]


@pytest.mark.slow
def test_figures(plant, a331_record, tmp_path):
    from pneumo_twin.studies.paper_sweep import TRACE_INTERVAL, paper_specs
    from pneumo_twin.studies.runner import simulate_spec

    cycle = extended.parse_case_label("A_331")
    (_, spec), = paper_specs(plant, [cycle], trace_interval=TRACE_INTERVAL)
    dtva = simulate_spec(spec)
    row = extended.comparison_row(cycle, a331_record, dtva,
                                  accounting="chamber_beta_discharge", specific_energy=4.05e5,
                                  supply_pressure=6.25e5)
    paths = [extended.comparison_figure(row, a331_record, dtva, tmp_path / "a.png"),
             extended.supply_pressure_figure([row], [a331_record], tmp_path / "p.png")]
    for path in paths:
        assert path.stat().st_size > 10_000
    assert np.isfinite(row["overestimation_dtva_pct"])
