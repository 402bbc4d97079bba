"""A bag written in-process from every pneumo_msgs type reads back intact with two
independent readers (mcap + mcap_ros2, rosbags), and with pneumo_twin's own reader."""
from __future__ import annotations

import time

import pytest
import yaml

from bagtools import leaf_values, read_mcap, read_rosbags, same

pytestmark = [pytest.mark.ros, pytest.mark.timeout(60)]

ROUNDS = 12


@pytest.fixture(scope="module")
def synthetic():
    """(topics [(name, type)], messages [(topic, bytes, log_ns, publish_ns)], originals)."""
    from msgfill import fill, interface_types, message_class
    from rclpy.serialization import serialize_message

    types = interface_types("pneumo_msgs")
    topics = [(f"/m1/{t.rsplit('/', 1)[1].lower()}", t) for t in types]
    t0 = time.time_ns()
    messages, originals = [], {}
    for k in range(ROUNDS):
        for i, (topic, type_name) in enumerate(topics):
            msg = fill(message_class(type_name))
            msg.header.stamp.sec, msg.header.stamp.nanosec = 1000 + k, 1000 * i
            log_time = t0 + (k * len(topics) + i) * 1_000_000
            messages.append((topic, serialize_message(msg), log_time))
            originals[(topic, k)] = (msg, log_time, (1000 + k) * 10**9 + 1000 * i)
    return topics, messages, originals


@pytest.fixture(params=["zstd", "lz4", "none"])
def bag(request, tmp_path, synthetic):
    from pneumo_twin.bag import write_bag

    topics, messages, _ = synthetic
    path = tmp_path / "synthetic"
    write_bag(path, topics, messages, compression=request.param, chunk_size=4096)
    return path


def _by_topic(rows):
    grouped = {}
    for row in rows:
        grouped.setdefault(row[0], []).append(row)
    return grouped


def test_bag_directory_layout_and_metadata(bag, synthetic):
    topics, messages, _ = synthetic
    assert sorted(p.name for p in bag.iterdir()) == ["metadata.yaml", "synthetic_0.mcap"]
    info = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert info["version"] == 9 and info["storage_identifier"] == "mcap"
    assert info["message_count"] == len(messages)
    assert info["relative_file_paths"] == ["synthetic_0.mcap"]
    assert info["files"][0]["message_count"] == len(messages)
    first, last = messages[0][2], messages[-1][2]
    assert info["starting_time"]["nanoseconds_since_epoch"] == first
    assert info["duration"]["nanoseconds"] == last - first
    counted = {t["topic_metadata"]["name"]: t for t in info["topics_with_message_count"]}
    assert set(counted) == {name for name, _ in topics}
    for name, type_name in topics:
        entry = counted[name]
        assert entry["message_count"] == ROUNDS
        assert entry["topic_metadata"]["type"] == type_name
        assert entry["topic_metadata"]["serialization_format"] == "cdr"
        assert entry["topic_metadata"]["type_description_hash"].startswith("RIHS01_")
        qos = entry["topic_metadata"]["offered_qos_profiles"]
        assert qos and qos[0]["reliability"] == "reliable" and qos[0]["history"] == "keep_last"


def test_mcap_reader_reads_every_message_with_its_values(bag, synthetic):
    topics, _, originals = synthetic
    rows = read_mcap(bag)
    grouped = _by_topic(rows)
    assert set(grouped) == {name for name, _ in topics}
    for name, type_name in topics:
        got = grouped[name]
        assert len(got) == ROUNDS
        assert all(schema == type_name for _, schema, *_ in got)
        log_times = [r[2] for r in got]
        assert log_times == sorted(log_times), f"{name}: log times not monotonic"
        for k, (_, _, log_time, publish_time, decoded) in enumerate(got):
            original, want_log, want_publish = originals[(name, k)]
            assert log_time == want_log
            assert publish_time == want_publish  # header.stamp [ns]
            want, have = leaf_values(original), leaf_values(decoded)
            assert set(want) == set(have), name
            bad = [p for p in want if not same(want[p], have[p])]
            assert not bad, f"{name}[{k}]: fields differ: {bad}"


def test_rosbags_reader_reads_every_message_with_its_values(bag, synthetic):
    topics, _, originals = synthetic
    rows, counts = read_rosbags(bag)
    assert counts == {name: (type_name, ROUNDS) for name, type_name in topics}
    grouped = _by_topic(rows)
    for name, _ in topics:
        got = grouped[name]
        assert [r[2] for r in got] == sorted(r[2] for r in got)
        for k, (_, _, timestamp, decoded) in enumerate(got):
            original, want_log, _ = originals[(name, k)]
            assert timestamp == want_log
            want, have = leaf_values(original), leaf_values(decoded)
            assert set(want) == set(have), name
            bad = [p for p in want if not same(want[p], have[p])]
            assert not bad, f"{name}[{k}]: fields differ: {bad}"


def test_own_reader_agrees_and_finds_no_problem(bag, synthetic):
    from pneumo_twin.bag import BagReader

    _, messages, _ = synthetic
    reader = BagReader(bag)
    got = [(m.topic, m.data, m.log_time) for m in reader.messages()]
    assert got == [(t, d, log) for t, d, log in messages]
    assert reader.problems == []


def test_schema_is_the_full_rosbag2_definition():
    from pneumo_twin.bag.msgdef import SEPARATOR, full_definition

    text = full_definition("pneumo_msgs/msg/PlantEnergy")
    blocks = text.split(f"\n{SEPARATOR}\n")
    assert [b.split("\n", 1)[0] for b in blocks[1:]] == [
        "MSG: pneumo_msgs/MachineEnergy", "MSG: std_msgs/Header", "MSG: builtin_interfaces/Time"]
    assert "pneumo_msgs/MachineEnergy[] machines" in blocks[0]


def test_split_by_size_and_duration(tmp_path, synthetic):
    from pneumo_twin.bag import BagReader, BagWriter

    topics, messages, _ = synthetic
    with BagWriter(tmp_path / "by_size", chunk_size=2048, max_file_size_bytes=20_000) as writer:
        ids = {name: writer.add_topic(name, type_name) for name, type_name in topics}
        for topic, data, log_time in messages:
            writer.write(ids[topic], data, log_time)
    files = sorted(p.name for p in (tmp_path / "by_size").glob("*.mcap"))
    assert len(files) >= 2 and "by_size_1.mcap" in files
    rows, counts = read_rosbags(tmp_path / "by_size")
    assert sum(c for _, c in counts.values()) == len(messages)
    assert len(read_mcap(tmp_path / "by_size")) == len(messages)
    assert [(m.topic, m.data) for m in BagReader(tmp_path / "by_size").messages()] == \
        [(t, d) for t, d, _ in messages]

    with BagWriter(tmp_path / "by_time", chunk_size=2048, max_file_duration_s=0.02) as writer:
        ids = {name: writer.add_topic(name, type_name) for name, type_name in topics}
        for topic, data, log_time in messages:  # 1 ms apart: 108 ms in all
            writer.write(ids[topic], data, log_time)
    assert len(list((tmp_path / "by_time").glob("*.mcap"))) >= 3
    assert len(read_mcap(tmp_path / "by_time")) == len(messages)


def test_time_based_flush_puts_a_complete_chunk_on_disk(tmp_path, synthetic):
    """Without close, a flushed chunk is readable by the summary-less path."""
    from pneumo_twin.bag import BagReader, BagWriter

    topics, messages, _ = synthetic
    now = [0]
    writer = BagWriter(tmp_path / "open", flush_period=0.5, clock=lambda: now[0])
    ids = {name: writer.add_topic(name, type_name) for name, type_name in topics}
    for topic, data, log_time in messages[:10]:
        writer.write(ids[topic], data, log_time)
    assert not writer.flush_if_due()
    now[0] = int(0.5e9)
    assert writer.flush_if_due()
    reader = BagReader(writer.file_paths[-1])
    assert len(list(reader.messages())) == 10
    assert [p.kind for p in reader.problems] == ["truncated"]
    writer.close()
