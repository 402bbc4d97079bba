"""The sweep cache: nothing reruns when nothing changed; a change reruns only what it touches."""

import dataclasses
import json

from pneumo_twin.studies.paper_sweep import run_paper_sweep
from pneumo_twin.studies.runner import code_version, spec_key


def _with_beta_unit_change(plant):
    """The plant with unit_b's backward orifice changed (affects case B only)."""
    machine = plant.machines[0]
    units = []
    for unit in machine.units:
        if unit.load_case == "B":
            orifice = dataclasses.replace(unit.throttle_alpha.orifice, sonic_conductance=3.0e-9)
            unit = dataclasses.replace(unit, throttle_alpha=dataclasses.replace(
                unit.throttle_alpha, orifice=orifice))
        units.append(unit)
    return dataclasses.replace(plant, machines=(dataclasses.replace(machine,
                                                                    units=tuple(units)),))


def test_a_second_sweep_runs_nothing_and_a_change_reruns_only_its_case(plant, tmp_path):
    options = dict(cases=["A", "B"], sets=[1], cache_dir=tmp_path, trace_interval=None)
    first = run_paper_sweep(plant, workers=2, **options)
    assert (first.stats.requested, first.stats.distinct, first.stats.simulated) == (18, 18, 18)
    assert len(list(tmp_path.glob("*.json"))) == 18
    second = run_paper_sweep(plant, workers=2, **options)
    assert (second.stats.simulated, second.stats.cached) == (0, 18)
    assert second.rows == first.rows  # a cached result is the fresh one, to the bit
    changed = run_paper_sweep(_with_beta_unit_change(plant), workers=1, **options)
    assert (changed.stats.simulated, changed.stats.cached) == (9, 9)
    assert [r for r in changed.rows if r["case"] == "A"] == \
        [r for r in first.rows if r["case"] == "A"]
    assert [r["E_c_J"] for r in changed.rows if r["case"] == "B"] != \
        [r["E_c_J"] for r in first.rows if r["case"] == "B"]
    forced = run_paper_sweep(plant, workers=1, use_cache=False, **options)
    assert (forced.stats.simulated, forced.stats.cached) == (18, 0)


def test_duplicates_run_once_and_an_interrupted_sweep_resumes(plant, tmp_path):
    options = dict(cases=["A"], cache_dir=tmp_path, trace_interval=None, workers=1)
    partial = run_paper_sweep(plant, sets=[2], **options)
    assert (partial.stats.requested, partial.stats.simulated) == (9, 9)
    # Sets 1 and 3 share six cycles with set 2 (and each other): 19 distinct in all.
    resumed = run_paper_sweep(plant, **options)
    assert (resumed.stats.requested, resumed.stats.distinct) == (27, 19)
    assert (resumed.stats.simulated, resumed.stats.cached) == (10, 9)
    # A cache entry names its configuration and the code version; a corrupt one reruns.
    entry = json.loads(next(tmp_path.glob("*.json")).read_text())
    assert entry["code_version"] == code_version()
    assert entry["key"] == next(tmp_path.glob("*.json")).stem
    victim = next(tmp_path.glob("*.json"))
    victim.write_text("{not json")
    again = run_paper_sweep(plant, **options)
    assert (again.stats.simulated, again.stats.cached) == (1, 18)
    assert len(spec_key.__doc__) > 0
