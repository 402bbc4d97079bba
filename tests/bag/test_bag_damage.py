"""Damaged bags: a flipped byte in a chunk, a truncated tail, a missing schema, an empty file.

Each is reported on one line naming the file (and offset), never read back as wrong numbers,
and what is readable is recovered into a bag that two independent readers open. The CLI runs as
a subprocess and must never print a traceback.
"""
from __future__ import annotations

import re
import shutil
import time

import pytest
from bagtools import read_mcap, read_rosbags, run_module

pytestmark = [pytest.mark.ros, pytest.mark.timeout(60)]

N = 300
BAG_CLI = "pneumo_twin.commands.bag"


def _draw(k):
    from pneumo_msgs.msg import SupplyDraw

    msg = SupplyDraw(machine="m1", unit="unit_a", cycle_index=k, sample_period=0.001)
    msg.header.stamp.sec, msg.header.stamp.nanosec = 50 + k // 1000, (k % 1000) * 10**6
    msg.cumulative_mass = [1e-5 * k + 1e-7 * i for i in range(8)]
    msg.mass_flow = [0.001 * k] * 8
    return msg


def _command(k):
    from pneumo_msgs.msg import ValveCommand

    return ValveCommand(unit="unit_a", command=k % 2, cycle_index=k)


@pytest.fixture
def good_bag(tmp_path):
    """A closed bag of N SupplyDraw and N ValveCommand messages in many small chunks."""
    from rclpy.serialization import serialize_message

    from pneumo_twin.bag import write_bag

    t0 = time.time_ns()
    messages = []
    for k in range(N):
        messages.append(("/m1/unit_a/supply_draw", serialize_message(_draw(k)),
                         t0 + 2 * k * 1000))
        messages.append(("/m1/unit_a/valve_command", serialize_message(_command(k)),
                         t0 + (2 * k + 1) * 1000))
    path = tmp_path / "good"
    write_bag(path, [("/m1/unit_a/supply_draw", "pneumo_msgs/msg/SupplyDraw"),
                     ("/m1/unit_a/valve_command", "pneumo_msgs/msg/ValveCommand")],
              messages, chunk_size=2048)
    return path


def _chunk_indexes(mcap_path):
    from mcap.reader import make_reader

    with open(mcap_path, "rb") as stream:
        return sorted(make_reader(stream).get_summary().chunk_indexes,
                      key=lambda c: c.chunk_start_offset)


def _check_values(bag):
    """Every message of ``bag`` decodes to exactly what was written for its cycle_index."""
    rows = read_mcap(bag)
    for _, schema, _, _, decoded in rows:
        k = decoded.cycle_index
        if schema == "pneumo_msgs/msg/SupplyDraw":
            assert list(decoded.cumulative_mass) == list(_draw(k).cumulative_mass)
            assert list(decoded.mass_flow) == list(_draw(k).mass_flow)
        else:
            assert decoded.command == k % 2
    return rows


def _no_traceback(result):
    assert "Traceback" not in result.stderr, result.stderr
    assert "Traceback" not in result.stdout, result.stdout


def test_flipped_byte_in_a_chunk_is_reported_and_the_rest_recovered(good_bag, tmp_path):
    mcap_path = good_bag / "good_0.mcap"
    chunks = _chunk_indexes(mcap_path)
    assert len(chunks) >= 5
    victim = chunks[len(chunks) // 2]
    data = bytearray(mcap_path.read_bytes())
    data[victim.chunk_start_offset + victim.chunk_length // 2] ^= 0x40
    mcap_path.write_bytes(bytes(data))

    info = run_module(BAG_CLI, "info", good_bag)
    _no_traceback(info)
    assert info.returncode == 1
    lines = [line for line in info.stderr.splitlines() if "corrupt chunk" in line]
    assert len(lines) == 1, info.stderr
    assert str(mcap_path) in lines[0] and f"offset {victim.chunk_start_offset}" in lines[0]
    lost = int(re.search(r"(\d+) message\(s\) on (/\S+)", lines[0]).group(1))
    assert lost > 0 and "/m1/unit_a/" in lines[0]

    out = tmp_path / "repaired"
    result = run_module(BAG_CLI, "recover", good_bag, "-o", out)
    _no_traceback(result)
    assert result.returncode == 0, result.stderr
    assert f"recovered {2 * N - lost} message(s)" in result.stdout
    rows = _check_values(out)  # never silently wrong numbers
    assert len(rows) == 2 * N - lost
    _, counts = read_rosbags(out)
    assert sum(c for _, c in counts.values()) == 2 * N - lost
    assert run_module(BAG_CLI, "info", out).returncode == 0


def test_uncompressed_chunk_damage_is_caught_by_the_crc(tmp_path):
    from rclpy.serialization import serialize_message

    from pneumo_twin.bag import BagReader, write_bag

    path = tmp_path / "plain"
    write_bag(path, [("/d", "pneumo_msgs/msg/SupplyDraw")],
              [("/d", serialize_message(_draw(k)), 10**18 + k) for k in range(100)],
              compression="none", chunk_size=2048)
    mcap_path = path / "plain_0.mcap"
    chunk = _chunk_indexes(mcap_path)[1]
    data = bytearray(mcap_path.read_bytes())
    data[chunk.chunk_start_offset + chunk.chunk_length - 20] ^= 0x01  # inside a float64
    mcap_path.write_bytes(bytes(data))
    reader = BagReader(path)
    messages = list(reader.messages())
    assert [p.kind for p in reader.problems] == ["corrupt_chunk"]
    assert "CRC mismatch" in reader.problems[0].message
    assert 0 < len(messages) < 100


def test_damaged_chunk_length_is_skipped_with_the_summary_index(good_bag):
    from pneumo_twin.bag import BagReader

    mcap_path = good_bag / "good_0.mcap"
    chunks = _chunk_indexes(mcap_path)
    data = bytearray(mcap_path.read_bytes())
    data[chunks[2].chunk_start_offset + 8] ^= 0x10  # high byte of the record length
    mcap_path.write_bytes(bytes(data))
    reader = BagReader(good_bag)
    count = sum(1 for _ in reader.messages())
    kinds = [p.kind for p in reader.problems]
    assert "bad_record" in kinds, reader.problems
    assert 0 < count < 2 * N


def test_truncated_tail_recovers_every_complete_chunk(good_bag, tmp_path):
    mcap_path = good_bag / "good_0.mcap"
    chunks = _chunk_indexes(mcap_path)
    cut = chunks[-3]
    complete = {m[2] for m in read_mcap(good_bag) if m[2] < cut.message_start_time}
    killed = tmp_path / "killed"
    killed.mkdir()
    data = mcap_path.read_bytes()[:cut.chunk_start_offset + cut.chunk_length // 2]
    (killed / "killed_0.mcap").write_bytes(data)  # no metadata.yaml: never closed

    out = tmp_path / "killed_recovered"
    result = run_module(BAG_CLI, "recover", killed)
    _no_traceback(result)
    assert result.returncode == 0, result.stderr
    assert f"recovered {len(complete)} message(s)" in result.stdout
    assert "file ends inside a chunk record" in result.stderr
    assert "no metadata.yaml" in result.stderr
    rows = _check_values(out)
    assert {r[2] for r in rows} == complete
    _, counts = read_rosbags(out)
    assert sum(c for _, c in counts.values()) == len(complete)


def _bag_with_unknown_schema(path, with_metadata):
    """SupplyDraw on a good channel, ValveCommand on a channel whose schema id is absent."""
    from mcap.writer import Writer
    from rclpy.serialization import serialize_message

    from pneumo_twin.bag.metadata import BagMetadata, FileInfo, TopicInfo, write_metadata
    from pneumo_twin.bag.msgdef import full_definition

    path.mkdir()
    with open(path / f"{path.name}_0.mcap", "wb") as stream:
        writer = Writer(stream)
        writer.start(profile="ros2", library="test")
        schema = writer.register_schema("pneumo_msgs/msg/SupplyDraw", "ros2msg",
                                        full_definition("pneumo_msgs/msg/SupplyDraw").encode())
        draw = writer.register_channel("/draw", "cdr", schema)
        command = writer.register_channel("/command", "cdr", 99)
        for k in range(20):
            writer.add_message(draw, 10**18 + 2 * k, serialize_message(_draw(k)), 0)
            writer.add_message(command, 10**18 + 2 * k + 1, serialize_message(_command(k)), 0)
        writer.finish()
    if with_metadata:
        write_metadata(path, BagMetadata(
            topics=[TopicInfo("/draw", "pneumo_msgs/msg/SupplyDraw", message_count=20),
                    TopicInfo("/command", "pneumo_msgs/msg/ValveCommand", message_count=20)],
            files=[FileInfo(f"{path.name}_0.mcap", 10**18, 39, 40)]))


def test_missing_schema_without_a_type_name_drops_only_that_topic(tmp_path):
    bag = tmp_path / "noschema"
    _bag_with_unknown_schema(bag, with_metadata=False)
    result = run_module(BAG_CLI, "recover", bag, "-o", tmp_path / "out")
    _no_traceback(result)
    assert result.returncode == 0, result.stderr
    problem = [line for line in result.stderr.splitlines() if "schema id 99" in line]
    assert len(problem) == 1 and "/command" in problem[0] and "not read" in problem[0]
    assert "/draw: 20" in result.stdout and "/command" not in result.stdout
    _, counts = read_rosbags(tmp_path / "out")
    assert counts == {"/draw": ("pneumo_msgs/msg/SupplyDraw", 20)}


def test_missing_schema_is_rebuilt_from_the_installed_type_named_in_metadata(tmp_path):
    bag = tmp_path / "named"
    _bag_with_unknown_schema(bag, with_metadata=True)
    result = run_module(BAG_CLI, "recover", bag, "-o", tmp_path / "out")
    _no_traceback(result)
    assert result.returncode == 0, result.stderr
    assert "rebuilt from the installed pneumo_msgs/msg/ValveCommand" in result.stderr
    rows = _check_values(tmp_path / "out")
    assert len(rows) == 40


def test_empty_file_and_missing_bag_give_one_line(tmp_path):
    bag = tmp_path / "empty"
    bag.mkdir()
    (bag / "empty_0.mcap").write_bytes(b"")
    info = run_module(BAG_CLI, "info", bag)
    _no_traceback(info)
    assert info.returncode == 1 and "empty file" in info.stderr
    recover = run_module(BAG_CLI, "recover", bag)
    _no_traceback(recover)
    assert recover.returncode == 1
    assert recover.stderr.strip().splitlines()[-1].startswith("pneumo-twin: error: ")
    missing = run_module(BAG_CLI, "info", tmp_path / "nope")
    _no_traceback(missing)
    assert missing.returncode == 2
    assert missing.stderr.strip() == f"pneumo-twin: error: {tmp_path / 'nope'}: no such bag " \
                                     "(directory or .mcap file)"
    shutil.rmtree(bag)
