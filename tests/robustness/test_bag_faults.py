"""Damaged bags carry their damage into the cycle report: random byte flips in random chunks of
a recorded bag, compared with the undamaged bag, give only cycles equal to the clean ones; every
other cycle is listed as excluded, and the output says how much was lost."""
from __future__ import annotations

import json
import random
import shutil
import subprocess
import sys

import numpy as np
import pytest

from recorded_bag import masses_g, write_recorded_bag

pytestmark = [pytest.mark.ros, pytest.mark.timeout(120)]

CYCLES = 16
TRIALS = 10


@pytest.fixture(scope="module")
def clean_bag(tmp_path_factory):
    return write_recorded_bag(tmp_path_factory.mktemp("clean") / "clean", cycles=CYCLES,
                              chunk_size=2048)


@pytest.fixture(scope="module")
def clean_cycles(clean_bag):
    from pneumo_twin.bag.report import cycle_report

    units, skipped = cycle_report(clean_bag)
    assert skipped == []
    table = {}
    for index, unit in enumerate(units):
        np.testing.assert_allclose(unit.cycles.mass * 1e3, masses_g(CYCLES, index), rtol=1e-3)
        for start, duration, mass in zip(unit.cycles.start, unit.cycles.duration,
                                         unit.cycles.mass):
            table[(unit.unit, round(float(start), 6))] = (float(duration), float(mass))
    return table


def _chunks(mcap_path):
    from mcap.reader import make_reader

    with open(mcap_path, "rb") as stream:
        return sorted(make_reader(stream).get_summary().chunk_indexes,
                      key=lambda c: c.chunk_start_offset)


def _damaged_copy(clean_bag, target, rng, flips):
    shutil.copytree(clean_bag, target)
    mcap_path = target / "clean_0.mcap"
    chunks = _chunks(mcap_path)
    data = bytearray(mcap_path.read_bytes())
    for _ in range(flips):
        chunk = rng.choice(chunks)
        offset = chunk.chunk_start_offset + rng.randrange(chunk.chunk_length)
        data[offset] ^= 1 << rng.randrange(8)
    mcap_path.write_bytes(bytes(data))
    return target


@pytest.mark.slow
def test_random_flips_in_random_chunks_never_give_a_wrong_cycle(clean_bag, clean_cycles,
                                                                tmp_path):
    from pneumo_twin.bag.report import cycle_report

    rng = random.Random(154)
    excluded_total = 0
    for trial in range(TRIALS):
        bag = _damaged_copy(clean_bag, tmp_path / f"d{trial}", rng, rng.choice([1, 2, 5, 20]))
        units, skipped = cycle_report(bag)
        reported = 0
        for unit in units:
            for start, duration, mass in zip(unit.cycles.start, unit.cycles.duration,
                                             unit.cycles.mass):
                clean = clean_cycles.get((unit.unit, round(float(start), 6)))
                assert clean is not None, (trial, unit.unit, start)
                assert duration == pytest.approx(clean[0], abs=1e-9), (trial, unit.unit, start)
                assert mass == pytest.approx(clean[1], rel=1e-12), (trial, unit.unit, start)
                reported += 1
            excluded_total += len(unit.cycles.excluded)
            assert all("lost" in c.reason or "hole" in c.reason for c in unit.cycles.excluded)
        assert reported <= len(clean_cycles)
        assert len(skipped) >= sum(len(u.cycles.excluded) for u in units)
    assert excluded_total > 0


def _cli(*args):
    """The installed command as a subprocess (the CLI path, end to end)."""
    return subprocess.run([sys.executable, "-m", "pneumo_twin", *map(str, args)],
                          capture_output=True, text=True, timeout=60, stdin=subprocess.DEVNULL)


def _run(capsys, *args):
    """``pneumo-twin ARGS`` in this process: (exit code, stdout, stderr)."""
    from pneumo_twin.cli import main

    try:
        code = main([str(a) for a in args])
    except SystemExit as exit_:
        code = exit_.code
    captured = capsys.readouterr()
    return code, captured.out, captured.err


def test_report_table_and_json_say_what_was_lost(clean_bag, clean_cycles, tmp_path, capsys):
    bag = tmp_path / "damaged"
    shutil.copytree(clean_bag, bag)
    mcap_path = bag / "clean_0.mcap"
    chunks = _chunks(mcap_path)
    data = bytearray(mcap_path.read_bytes())
    for chunk in (chunks[len(chunks) // 3], chunks[2 * len(chunks) // 3]):
        data[chunk.chunk_start_offset + chunk.chunk_length // 2] ^= 0x10
    mcap_path.write_bytes(bytes(data))
    result = _cli("bag", "report", bag, "--specific-energy", "4e5", "--format", "json")
    assert result.returncode == 0 and "Traceback" not in result.stderr, result.stderr
    report = json.loads(result.stdout)
    damage = report["damage"]
    assert damage["damaged"] and damage["losses"] == 2 and damage["lost_messages"] > 0
    assert damage["excluded_cycles"] > 0
    for unit in report["units"]:
        assert unit["excluded_cycles"] and unit["time_lost_s"] > 0
    numbers = {(r["unit"], r["cycle"]) for r in report["per_cycle"]}
    for unit in report["units"]:
        for cycle in unit["excluded_cycles"]:
            assert (unit["unit"], cycle["cycle"]) not in numbers
    code, out, err = _run(capsys, "bag", "report", bag, "--specific-energy", "4e5")
    assert code == 0
    assert "DAMAGED BAG" in out and "not reported" in out
    assert "is not reported: it crosses messages lost" in err


def test_info_on_a_bag_cut_before_its_summary_says_unfinished(clean_bag, tmp_path, capsys):
    data = (clean_bag / "clean_0.mcap").read_bytes()
    footer = len(data) - 8 - 29
    summary_start = int.from_bytes(data[footer + 9:footer + 17], "little")
    for name, cut in (("summary", summary_start), ("footer", footer), ("inside", footer - 40)):
        bag = tmp_path / name
        bag.mkdir()
        (bag / f"{name}_0.mcap").write_bytes(data[:cut])
        code, out, err = _run(capsys, "bag", "info", bag)
        assert code == 1 and "damaged or unfinished" in out, (name, out)
        assert "without a summary or footer" in err or \
            "without a valid summary and footer" in err, (name, err)
        assert "no metadata.yaml" in err  # never closed: no metadata either


def test_recover_resyncs_when_the_first_bytes_are_damaged(clean_bag, tmp_path, capsys):
    from pneumo_twin.bag import BagReader

    rng = random.Random(2)
    total = BagReader(clean_bag).scan().message_count
    for trial in range(3):
        bag = tmp_path / f"head{trial}"
        shutil.copytree(clean_bag, bag)
        path = bag / "clean_0.mcap"
        data = bytearray(path.read_bytes())
        for offset in rng.sample(range(0, 8), rng.randint(1, 3)):
            data[offset] ^= 0xFF
        path.write_bytes(bytes(data))
        out = tmp_path / f"rec{trial}"
        code, stdout, stderr = _run(capsys, "bag", "recover", bag, "-o", out)
        assert code == 0, stderr
        assert f"recovered {total} message(s)" in stdout
        assert "magic bytes at offset 0 are damaged" in stderr
        assert _run(capsys, "bag", "info", out)[0] == 0


def test_info_on_a_bag_without_metadata_says_so(clean_bag, tmp_path):
    bag = tmp_path / "killed"
    shutil.copytree(clean_bag, bag)
    (bag / "metadata.yaml").unlink()
    result = _cli("bag", "info", bag, "--format", "json")
    assert "Traceback" not in result.stderr
    assert result.returncode == 1
    info = json.loads(result.stdout)
    assert not info["intact"] and "metadata" in info["state"]
    assert "no metadata.yaml" in result.stderr
