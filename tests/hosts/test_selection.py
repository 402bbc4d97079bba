"""Node selection per host (``--machines``, ``--compressor``) and missing-unit detection, without
ROS: generated plants, every selection of their machines."""
from __future__ import annotations

import itertools
import random
import subprocess
import sys
from pathlib import Path

import pytest

from pneumo_twin.plant.specs import plant_specs
from pneumo_twin.config import load_plant
from pneumo_twin.plant.presence import UnitPresence
from pneumo_twin.plant.selection import SelectionError, parse_machines, select_specs

CONFIG = Path(__file__).resolve().parent / "two_machines.yaml"


class _Spec:
    """A NodeSpec stand-in: kind, name, machine."""

    def __init__(self, kind, name, machine=""):
        self.kind, self.name, self.machine = kind, name, machine

    def __repr__(self):
        return self.name


def _generated_plant(rng, n_machines):
    """The specs of a plant of ``n_machines`` machines of 1-4 units, in plant_specs' order
    (nodes layout, or composed: one ``machine`` spec per machine)."""
    specs, names = [], []
    composed = rng.random() < 0.5     # one machine process, as the composed layout has
    for m in range(n_machines):
        name = f"m{m}_{rng.randrange(1000)}"
        names.append(name)
        if composed:
            specs.append(_Spec("machine", f"{name}_distribution", name))
            continue
        specs.append(_Spec("distribution", f"{name}_distribution", name))
        for u in range(rng.randint(1, 4)):
            specs.append(_Spec("actuator", f"{name}_u{u}_actuator", name))
        specs.append(_Spec("controller", f"{name}_cycle_controller", name))
    specs.append(_Spec("compressor", "plant_compressor"))
    return specs, names


@pytest.mark.parametrize("seed", range(8))
def test_every_selection_starts_exactly_its_machines_and_the_compressor(seed):
    rng = random.Random(seed)
    specs, names = _generated_plant(rng, rng.randint(1, 4))
    assert select_specs(specs) == specs                      # the default: everything
    for size in range(len(names) + 1):
        for chosen in itertools.combinations(names, size):
            for compressor in (False, True):
                if not chosen and not compressor:
                    continue
                got = select_specs(specs, chosen, compressor)
                # in the plant's order, each node at most once
                assert got == [s for s in specs if s in got]
                assert {s.machine for s in got if s.kind != "compressor"} == set(chosen)
                for name in chosen:       # a machine's nodes all together
                    assert [s for s in got if s.machine == name] == \
                        [s for s in specs if s.machine == name]
                assert sum(s.kind == "compressor" for s in got) == int(compressor)
    # Hosts that together start each machine and the compressor once start the whole plant.
    shuffled = names[:]
    rng.shuffle(shuffled)
    cut = rng.randint(0, len(shuffled))
    parts = [select_specs(specs, shuffled[:cut], False) if cut else [],
             select_specs(specs, shuffled[cut:], True)]
    assert sorted(s.name for p in parts for s in p) == sorted(s.name for s in specs)


def test_unknown_machine_is_one_line_listing_the_valid_ones():
    plant = load_plant(CONFIG)
    specs = plant_specs(plant, str(CONFIG))
    for wrong in (["machine_c"], ["machine_a", "mach"], ["MACHINE_A"]):
        with pytest.raises(SelectionError) as info:
            select_specs(specs, wrong)
        text = str(info.value)
        assert "\n" not in text and "machine_a, machine_b" in text
        assert all(repr(n) in text for n in wrong if n not in ("machine_a", "machine_b"))
    assert parse_machines(" machine_a , machine_b") == ("machine_a", "machine_b")
    assert parse_machines("") is None
    with pytest.raises(SelectionError):
        parse_machines("machine_a,,machine_b")


def test_command_line_refuses_an_unknown_machine_in_one_line(tmp_path):
    for command, extra in (("plant", []), ("run", ["--out", str(tmp_path / "run")])):
        result = subprocess.run([sys.executable, "-m", "pneumo_twin.cli", command, str(CONFIG),
                                 "--machines", "machine_a,nope", "--no-record", *extra],
                                capture_output=True, text=True, timeout=60)
        assert result.returncode == 2, result.stderr
        errors = [line for line in result.stderr.splitlines() if "error" in line]
        assert "Traceback" not in result.stderr and len(errors) == 1, result.stderr
        assert "'nope'" in errors[0] and "machine_a, machine_b" in errors[0], result.stderr


@pytest.mark.parametrize("seed", range(6))
def test_presence_names_exactly_the_unseen_units_after_the_grace_period(seed):
    rng = random.Random(seed)
    keys = [(f"m{m}", f"u{u}") for m in range(rng.randint(1, 3)) for u in range(rng.randint(1, 3))]
    grace = rng.randint(1, 60) * 0.5        # [s], binary fractions: start + grace is exact
    start = rng.randint(0, 400_000) * 0.25
    presence = UnitPresence(keys, grace, start)
    seen = set(rng.sample(keys, rng.randint(0, len(keys))))
    for key in seen:
        presence.seen(key)
        presence.seen(key)                          # twice is once
    assert presence.missing(start) == []
    assert presence.missing(start + grace * (1 - 1e-9)) == []     # not yet: still starting
    expected = [k for k in keys if k not in seen]                 # configuration order
    assert presence.missing(start + grace) == expected
    assert presence.missing(start + 10 * grace) == expected
    for key in expected:                                          # late, but there
        presence.seen(key)
    assert presence.missing(start + 10 * grace) == []


@pytest.mark.parametrize("grace", [0.0, -1.0, float("nan"), float("inf"), "5"])
def test_presence_refuses_a_bad_grace_period(grace):
    with pytest.raises(ValueError, match="grace_period"):
        UnitPresence([("m", "u")], grace, 0.0)
