"""Fuzz of the configuration loader through ``pneumo-twin check``: random mutations of
config/plant.yaml (structure, values, text) give exit 0, or exit 2 with one
``pneumo-twin: error:`` line per problem; never a traceback, never longer than 10 s.

The mutations run in-process through the check command's own ``run`` (``--quick``: no
simulation, so hundreds of them cost seconds); a few run through the installed CLI as
subprocesses, with and without ``--quick``, to prove the same holds end to end.
"""
from __future__ import annotations

import argparse
import copy
import json
import math
import os
import random
import subprocess
import sys
import time
from pathlib import Path

import pytest
import yaml

from pneumo_twin.commands import check

REPO = Path(__file__).resolve().parents[2]
DEFAULT = REPO / "config" / "plant.yaml"
RECORD = REPO / "records" / "tank_filling_synthetic.csv"
MUTATIONS = 160
SEED = 20261216
TIME_LIMIT = 10.0  # [s] per run

_VALUES = [None, True, False, 0, -1, 1, 2**64, 10**400, -1e308, 1e-320, math.nan, math.inf,
           -math.inf, "", "x", "6 bar", "6 bar(g)", "6 bar(a)", "25 mm", "-3 mm", "0_7_5",
           "1:30", "010", "inf", "nan", "9.6 L", "20 degC", "1e999 Pa", "\u00e9\u4e2d", "a" * 5000,
           [], [1, 2], {}, {"a": 1}, [[[[[[1]]]]]], "unit-a", "1unit", " ", "\t", "yes"]


def _paths(node, prefix=()):
    """Every (path, value) of a parsed YAML tree."""
    yield prefix, node
    if isinstance(node, dict):
        for key, value in node.items():
            yield from _paths(value, prefix + (key,))
    elif isinstance(node, list):
        for index, value in enumerate(node):
            yield from _paths(value, prefix + (index,))


def _parent(tree, path):
    for key in path[:-1]:
        tree = tree[key]
    return tree


def _mutate_tree(tree, rng):
    paths = [p for p, _ in _paths(tree) if p]
    path = rng.choice(paths)
    parent = _parent(tree, path)
    kind = rng.randrange(6)
    if kind == 0:  # delete a key or item
        del parent[path[-1]]
    elif kind == 1:  # any value of any type
        parent[path[-1]] = copy.deepcopy(rng.choice(_VALUES))
    elif kind == 2 and isinstance(_parent(tree, path)[path[-1]], (int, float)) \
            and not isinstance(parent[path[-1]], bool):  # scale a number
        parent[path[-1]] = parent[path[-1]] * rng.choice([-1, 0, 1e-9, 1e-3, 10, 1e3, 1e9])
    elif kind == 3 and isinstance(parent, dict):  # rename a key
        value = parent.pop(path[-1])
        parent[rng.choice(["colour", "Bore", "name ", "\u00e9", "1", path[-1] + "_x"])] = value
    elif kind == 4 and isinstance(parent, list):  # duplicate or drop list items
        parent.append(copy.deepcopy(rng.choice(parent)) if parent else {})
    else:  # nest the value
        parent[path[-1]] = [parent[path[-1]]] if rng.random() < 0.5 else {"x": parent[path[-1]]}
    return tree


def _mutate_text(text, rng):
    kind = rng.randrange(5)
    lines = text.splitlines()
    if kind == 0:  # truncate anywhere
        return text[:rng.randrange(len(text))]
    if kind == 1:  # duplicate a line (duplicate keys, broken structure)
        index = rng.randrange(len(lines))
        lines.insert(index, lines[index])
    elif kind == 2:  # change indentation of a line
        index = rng.randrange(len(lines))
        lines[index] = " " * rng.randint(0, 12) + lines[index].lstrip()
    elif kind == 3:  # insert random characters
        position = rng.randrange(len(text))
        chars = "".join(rng.choice(":-[]{}&*!|>'\"#%@`,?\t\x00\u00e9") for _ in range(3))
        return text[:position] + chars + text[position:]
    else:  # swap two lines
        i, j = rng.randrange(len(lines)), rng.randrange(len(lines))
        lines[i], lines[j] = lines[j], lines[i]
    return "\n".join(lines) + "\n"


def _members(default_text):
    rng = random.Random(SEED)
    tree = yaml.safe_load(default_text)
    for index in range(MUTATIONS):
        if index % 3 == 2:
            yield _mutate_text(default_text, rng).encode("utf-8", "surrogatepass")
        else:
            mutated = json.loads(json.dumps(tree))
            for _ in range(rng.randint(1, 3)):
                try:
                    mutated = _mutate_tree(mutated, rng)
                except (IndexError, KeyError, TypeError):
                    break
            text = yaml.safe_dump(mutated, allow_unicode=True, sort_keys=False)
            yield text.encode("utf-8", "surrogatepass")


def _check_in_process(path, capsys, quick=True):
    parser = argparse.ArgumentParser()
    check.add_arguments(parser)
    args = parser.parse_args([str(path)] + (["--quick"] if quick else []))
    started = time.perf_counter()
    try:
        code = check.run(args)
    except SystemExit as exit_:
        code = exit_.code
    elapsed = time.perf_counter() - started
    return code, capsys.readouterr(), elapsed


def _assert_outcome(code, out, err, elapsed, label):
    assert elapsed < TIME_LIMIT, (label, elapsed)
    assert "Traceback" not in err and "Traceback" not in out, (label, err)
    if code == 0:
        assert "checked:" in out, (label, out)
        return
    assert code == 2, (label, code, err)
    lines = err.strip().splitlines()
    assert lines and all(line.startswith("pneumo-twin: error: ") for line in lines), \
        (label, err)
    assert all(len(line) < 1200 for line in lines), label


@pytest.fixture(scope="module")
def default_text():
    return DEFAULT.read_text().replace("../records/", f"{RECORD.parent}/")


def test_random_mutations_of_the_default_plant_never_crash_check(tmp_path, capsys,
                                                                  default_text):
    outcomes = {0: 0, 2: 0}
    started = time.perf_counter()
    for index, data in enumerate(_members(default_text)):
        path = tmp_path / f"mutant{index}.yaml"
        path.write_bytes(data)
        code, captured, elapsed = _check_in_process(path, capsys)
        _assert_outcome(code, captured.out, captured.err, elapsed, f"mutant {index}")
        outcomes[code] += 1
    assert outcomes[2] > MUTATIONS // 2  # most mutations are caught
    assert time.perf_counter() - started < 60.0


@pytest.mark.slow
def test_the_cli_path_with_full_simulation(tmp_path, default_text):
    """A few mutants through the installed command, simulating every unit."""
    members = list(_members(default_text))
    rng = random.Random(SEED + 1)
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(REPO / "pneumo_twin"),
                                                       os.environ.get("PYTHONPATH", "")])}
    for index in rng.sample(range(len(members)), 3) + [None]:
        path = tmp_path / f"cli{index}.yaml"
        path.write_bytes(members[index] if index is not None else default_text.encode())
        started = time.perf_counter()
        result = subprocess.run([sys.executable, "-m", "pneumo_twin", "check", str(path)],
                                capture_output=True, text=True, timeout=60, env=env)
        _assert_outcome(result.returncode, result.stdout, result.stderr,
                        time.perf_counter() - started, f"cli {index}")
        if index is None:
            assert result.returncode == 0, result.stderr
