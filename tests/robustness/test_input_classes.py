"""Bad input, by class: every member of each class gives one clear line per problem (file, key,
a bounded excerpt of the value, what is allowed), never a traceback, a hang or a silent value.

Each test generates many members of its class from a seeded random generator, so that what is
fixed is the class and not one example.
"""
from __future__ import annotations

import codecs
import json
import random
import string
import time
from pathlib import Path

import pytest
import yaml

from pneumo_twin.config import MAX_DEPTH, ConfigError, load_plant, load_plant_text
from pneumo_twin.errors import EXCERPT_LENGTH, TextFileError, excerpt, read_text_file
from pneumo_twin.models.parameters import ROS_NAME, ros_name_problem

REPO = Path(__file__).resolve().parents[2]
DEFAULT = REPO / "config" / "plant.yaml"
RECORD = REPO / "records" / "tank_filling_synthetic.csv"
UNIT = "plant.machines[0].units[0]"


@pytest.fixture(scope="module")
def default_text():
    """The default plant with its record path made absolute (the text loads from anywhere)."""
    return DEFAULT.read_text().replace("../records/", f"{RECORD.parent}/")


@pytest.fixture(scope="module")
def default_mapping(default_text):
    return json.loads(json.dumps(yaml.safe_load(default_text)))


def _problems(text, source="bad.yaml"):
    with pytest.raises(ConfigError) as raised:
        load_plant_text(text, source)
    problems = raised.value.problems
    assert problems
    for line in problems:
        assert "\n" not in line and line.startswith(f"{source}: "), line
        assert len(line) < 600, line  # a bounded excerpt, whatever the value
    return problems


def _set(mapping, path, value):
    keys = []
    for part in path.split("."):
        name, _, rest = part.partition("[")
        keys.append(name)
        if rest:
            keys.append(int(rest.rstrip("]")))
    target = mapping
    for key in keys[:-1]:
        target = target[key]
    target[keys[-1]] = value


NUMERIC_KEYS = [f"{UNIT}.cylinder.bore", f"{UNIT}.load.moving_mass",
                f"{UNIT}.work_cycle.dwell_time", "plant.distribution_pressure",
                "plant.machines[0].supply_pressure", f"{UNIT}.pipe_alpha.length",
                "plant.compressor.specific_power.fit_degree", "plant.operation.shift_hours"]


# --- encodings ------------------------------------------------------------------------------

def _encoded_members(text, rng):
    """The plant text in encodings that are not UTF-8, and binary garbage."""
    members = [codecs.BOM_UTF16_LE + text.encode("utf-16-le"),
               codecs.BOM_UTF16_BE + text.encode("utf-16-be"),
               text.encode("utf-16"), text.encode("utf-32"),
               text.replace("paper-test-rig", "r\u00e9sum\u00e9").encode("latin-1"),
               text.encode("utf-8").replace(b"unit_a", b"unit_\x00a"),
               b"\x00" * 64]
    for _ in range(12):
        data = bytearray(text.encode("utf-8"))
        for _ in range(rng.randint(1, 5)):
            data.insert(rng.randrange(len(data)), rng.choice([0x80, 0xC3, 0xFF, 0xFE, 0xED]))
        members.append(bytes(data))
    members += [rng.randbytes(rng.randint(1, 4000)) for _ in range(10)]
    return members


def test_every_loader_refuses_text_that_is_not_utf8_in_one_line(tmp_path, default_text):
    from pneumo_twin.bag.metadata import MetadataError, read_metadata
    from pneumo_twin.records import RecordError, read_record

    rng = random.Random(14)
    members = _encoded_members(default_text, rng)
    refused = 0
    for index, data in enumerate(members):
        path = tmp_path / f"bad{index}.yaml"
        path.write_bytes(data)
        try:
            text = data.decode("utf-8")
            decodable = "\x00" not in text and not text.startswith(("\ufeff\x00", "\x00"))
        except UnicodeDecodeError:
            decodable = False
        with pytest.raises(ConfigError) as raised:
            load_plant(path)  # every node and command loads through this
        line, = raised.value.problems
        assert line.startswith(f"{path}: ") and "\n" not in line
        if not decodable:
            refused += 1
            assert "UTF" in line or "text" in line, line
            with pytest.raises(TextFileError):
                read_text_file(path)
            with pytest.raises(RecordError, match="UTF|text"):
                read_record(path)
            bag = tmp_path / f"bag{index}"
            bag.mkdir()
            (bag / "metadata.yaml").write_bytes(data)
            with pytest.raises(MetadataError, match="UTF|text"):
                read_metadata(bag)
    assert refused >= len(members) - 5


# --- numbers --------------------------------------------------------------------------------

def test_huge_integers_are_refused_with_a_bounded_excerpt(default_text):
    rng = random.Random(4300)
    mapping = yaml.safe_load(default_text)
    for _ in range(12):
        digits = rng.choice([309, 400, 4299, 4301, 5000, 20000])
        number = str(rng.randint(1, 9)) + "".join(rng.choice(string.digits)
                                                  for _ in range(digits - 1))
        key = rng.choice(NUMERIC_KEYS)
        leaf = key.rsplit(".", 1)[-1]
        copy = json.loads(json.dumps(mapping))
        _set(copy, key, "HUGE_NUMBER_HERE")
        text = yaml.safe_dump(copy).replace("HUGE_NUMBER_HERE", number)
        started = time.perf_counter()
        problems = _problems(text)
        assert time.perf_counter() - started < 2.0
        joined = "\n".join(problems)
        if digits > 4300:
            assert "digits" in joined
        else:
            assert any(leaf in line for line in problems), problems


AMBIGUOUS = ["0_7_5", "6_25000", "1_000.5", "010", "0x1F", "0o17", "0b101", "1:30",
             "190:20:30", "+0_1", "1__0"]


def test_ambiguous_numbers_are_refused_not_guessed(default_text):
    rng = random.Random(75)
    for written in AMBIGUOUS:
        for quoted in (False, True):
            key = rng.choice([k for k in NUMERIC_KEYS
                              if "fit_degree" not in k and "length" not in k])
            leaf = key.rsplit(".", 1)[-1]
            value = f'"{written}"' if quoted else written
            start = default_text.index(f" {leaf}: ") + 1
            end = default_text.index("\n", start)
            line = default_text[start:end]
            comment = line[line.index("#"):] if "#" in line else ""
            text = default_text[:start] + f"{leaf}: {value}  {comment}" + default_text[end:]
            try:
                load_plant_text(text, "bad.yaml")
            except ConfigError as error:
                assert all("\n" not in p for p in error.problems)
                continue
            # Only a YAML string that is a plain decimal number may load (none of these is).
            pytest.fail(f"{leaf}: {value} was accepted")


def test_a_pressure_in_bar_must_say_absolute_or_gauge(default_mapping):
    rng = random.Random(6)
    for _ in range(8):
        number = f"{rng.uniform(5, 9):.3g}"
        mapping = json.loads(json.dumps(default_mapping))
        _set(mapping, "plant.machines[0].supply_pressure", f"{number} bar")
        problems = _problems(yaml.safe_dump(mapping))
        assert any("bar(a)" in p and "bar(g)" in p for p in problems), problems
        for spelled, expected in ((f"{number} bar(a)", float(number) * 1e5),
                                  (f"{number} bar(g)", float(number) * 1e5 + 101325.0)):
            mapping["plant"]["machines"][0]["supply_pressure"] = spelled
            mapping["plant"]["distribution_pressure"] = 1.2e6
            plant = load_plant_text(yaml.safe_dump(mapping))
            assert plant.machines[0].supply_pressure == pytest.approx(expected)
    # A pressure difference is neither: "0.2 bar" is read, "0.2 bar(g)" refused.
    mapping = json.loads(json.dumps(default_mapping))
    way = f"{UNIT}.throttle_alpha.check_valve"
    _set(mapping, way, {"sonic_conductance": 3e-8, "critical_pressure_ratio": 0.3,
                        "cracking_pressure": "0.2 bar"})
    plant = load_plant_text(yaml.safe_dump(mapping))
    assert plant.units()[0][1].throttle_alpha.check_valve.cracking_pressure == \
        pytest.approx(2e4)
    _set(mapping, f"{way}.cracking_pressure", "0.2 bar(g)")
    assert any("pressure difference" in p for p in _problems(yaml.safe_dump(mapping)))


# --- structure ------------------------------------------------------------------------------

def test_nesting_deeper_than_the_limit_is_one_line_at_any_depth(default_text):
    rng = random.Random(1000)
    for _ in range(10):
        depth = rng.choice([MAX_DEPTH + 1, MAX_DEPTH + 7, 500, 2000, 20000])
        opener, closer = rng.choice([("[", "]"), ("{a: ", "}")])
        value = opener * depth + "1" + closer * depth
        key = rng.choice(["name", "extra", "accounting"])
        text = default_text.replace("  name: paper-test-rig", f"  name: paper-test-rig\n"
                                    f"  {key}_x: {value}", 1)
        problems = _problems(text)
        assert len(problems) == 1 and "nesting" in problems[0], problems


def test_alias_bombs_are_refused_quickly_with_a_bounded_excerpt(default_text):
    rng = random.Random(9)
    for _ in range(6):
        breadth, depth = rng.randint(6, 12), rng.randint(6, 9)
        lines = [f"  b0: &b0 [{', '.join(['x'] * breadth)}]"]
        lines += [f"  b{i}: &b{i} [{', '.join([f'*b{i - 1}'] * breadth)}]"
                  for i in range(1, depth)]
        where = rng.choice(["plant", "unit"])
        if where == "plant":
            text = default_text.replace("  name: paper-test-rig",
                                        "  name: paper-test-rig\n" + "\n".join(lines), 1)
        else:
            text = default_text.replace("  name: paper-test-rig",
                                        "  name: paper-test-rig\n" + "\n".join(lines), 1)
            text = text.replace("load_case: A ", f"load_case: *b{depth - 1} ", 1)
        started = time.perf_counter()
        problems = _problems(text)
        assert time.perf_counter() - started < 3.0, (breadth, depth)
        if where == "unit":
            assert any(f"{UNIT}.load_case = [[" in p and "a string" in p for p in problems)


def test_duplicate_keys_are_refused_wherever_they_are(default_text):
    lines = default_text.splitlines()
    rng = random.Random(2)
    candidates = [i for i, line in enumerate(lines)
                  if ":" in line and not line.lstrip().startswith(("#", "-", "<<"))
                  and line.split(":")[0].strip().isidentifier()
                  and not line.rstrip().endswith(":") and "&" not in line
                  and line.count("{") == line.count("}")]
    for index in rng.sample(candidates, 12):
        line = lines[index]
        copy = list(lines)
        copy.insert(index + 1, line)
        problems = _problems("\n".join(copy))
        key = line.split(":")[0].strip()
        assert "given twice" in problems[0] and repr(key) in problems[0], problems


# --- names ----------------------------------------------------------------------------------

_BAD_CHARS = "-. /:~!@#$%^&*()+=[]{}|;,<>?`'\"\\\u00e9\u00fc\u4e2d\u2013\t"


def _random_name(rng, valid):
    first = string.ascii_letters + "_"
    rest = string.ascii_letters + string.digits + "_"
    if valid:
        return rng.choice(first) + "".join(rng.choice(rest) for _ in range(rng.randint(0, 20)))
    kind = rng.randrange(3)
    if kind == 0:
        return rng.choice(string.digits) + "".join(rng.choice(rest)
                                                   for _ in range(rng.randint(0, 8)))
    if kind == 1:
        return ""
    name = [rng.choice(rest) for _ in range(rng.randint(1, 10))]
    name.insert(rng.randrange(len(name) + 1), rng.choice(_BAD_CHARS))
    return "".join(name)


def test_names_that_ros_rejects_are_refused_by_the_loader(default_mapping):
    rng = random.Random(11)
    for _ in range(40):
        valid = rng.random() < 0.3
        name = _random_name(rng, valid)
        mapping = json.loads(json.dumps(default_mapping))
        where = rng.choice(["machine", "unit"])
        key = "plant.machines[0].name" if where == "machine" else f"{UNIT}.name"
        _set(mapping, key, name)
        text = yaml.safe_dump(mapping, allow_unicode=True)
        if valid:
            load_plant_text(text)
            continue
        problems = _problems(text)
        assert any(f"{key} = " in p for p in problems), (name, problems)


@pytest.mark.ros
def test_the_name_rule_is_exactly_rclpys(default_mapping):
    from rclpy.exceptions import NameValidationException
    from rclpy.validate_full_topic_name import validate_full_topic_name
    from rclpy.validate_node_name import validate_node_name
    from rclpy.validate_topic_name import validate_topic_name

    rng = random.Random(12)
    names = [_random_name(rng, rng.random() < 0.5) for _ in range(400)]
    names += ["_", "__a", "a__b", "a" * 230, "A1", "1", "_1", "ab_"]
    for name in names:
        ok = True
        for check, text in ((validate_node_name, name), (validate_topic_name, name),
                            (validate_full_topic_name, f"/m/{name}/valve_command")):
            try:
                check(text)
            except NameValidationException:
                ok = False
        assert (ros_name_problem(name) is None) == ok, (name, ok)
        assert bool(ROS_NAME.match(name)) == ok


# --- excerpts -------------------------------------------------------------------------------

def _random_value(rng, depth=0):
    kind = rng.randrange(7 if depth < 6 else 4)
    if kind == 0:
        return rng.uniform(-1e300, 1e300)
    if kind == 1:
        return rng.choice([-1, 1]) * 10**rng.randint(1, 20000) + rng.randint(0, 9)
    if kind == 2:
        return "".join(rng.choice(string.printable) for _ in range(rng.randint(0, 300)))
    if kind == 3:
        return None
    if kind == 4:
        return [_random_value(rng, depth + 1) for _ in range(rng.randint(0, 6))]
    if kind == 5:
        return {str(i): _random_value(rng, depth + 1) for i in range(rng.randint(0, 4))}
    return tuple(_random_value(rng, depth + 1) for _ in range(rng.randint(0, 5)))


def test_excerpt_is_bounded_one_line_and_cheap_for_any_value():
    rng = random.Random(80)
    shared = ["x"] * 10
    for _ in range(8):  # an alias bomb as Python builds it: shared lists, 10**9 leaves
        shared = [shared] * 10
    for value in [_random_value(rng) for _ in range(200)] + [shared, 10**100000]:
        started = time.perf_counter()
        text = excerpt(value)
        assert time.perf_counter() - started < 0.05
        assert len(text) <= EXCERPT_LENGTH and "\n" not in text and "\r" not in text
