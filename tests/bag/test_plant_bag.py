"""The plant twin recorded and replayed: one recorded run of the default plant serves every test.

The module fixture runs the default plant as node processes for five cycles of every unit
(about 20 s, unit_c's cycle being 2.7 s) with ``record_dir`` set (what ``--record`` does), and a
second recorder that is SIGKILLed mid-run. Then:

- the bag, read by ``mcap`` and by ``rosbags``, holds every twin topic with exactly the count
  each node says it published (``published:<topic>`` in its last diagnostics), timestamps
  monotonic per topic;
- ``pneumo-twin bag report`` on it gives the live cycle reports' air mass and energy;
- the recorded valve commands and supply pressures, replayed (``pneumo-twin replay``) into
  fresh actuator nodes on a ``/clock`` in the recorded time frame, give the recorded cycle
  reports again;
- the recorded mass draws alone, replayed into a fresh compressor node, give the recorded
  plant energy;
- the killed recorder's file, recovered, holds every message up to its last flush.

Every wait for a process or an endpoint is bounded and fails the test.
"""
from __future__ import annotations

import json
import os
import queue
import signal
import subprocess
import sys
import threading
import time
from collections import Counter, defaultdict
from dataclasses import dataclass, field
from pathlib import Path

import pytest
from bagtools import (DISCOVERY_TIMEOUT, mcap_files, read_mcap, read_rosbags, recorder_process,
                      run_module, wait_until)

TWIN_TESTS = Path(__file__).resolve().parent.parent / "twin"
if str(TWIN_TESTS) not in sys.path:
    sys.path.insert(0, str(TWIN_TESTS))

from twinlib import START_TIMEOUT, spin_until, wait_ready  # noqa: E402

pytestmark = [pytest.mark.ros, pytest.mark.slow, pytest.mark.timeout(150)]

CYCLES = 5
MACHINE = "machine_1"
UNITS = ("unit_a", "unit_b", "unit_c")
REPLAY_AGREEMENT = 0.01      # air mass per cycle, replayed actuators vs recorded reports
ENERGY_AGREEMENT = 0.005     # plant energy per cycle, replayed compressor vs recorded reports
REPORT_AGREEMENT = 0.01      # bag report vs live cycle reports
KILL_FLUSH_PERIOD = 0.5      # [s] flush period of the recorder that is SIGKILLed
KILL_MARGIN = 1.0            # [s] beyond it, for the flush timer's delay under load
CLOCK_PERIOD = 0.002         # [s] between /clock messages of the actuator replay
LEAD = 0.5                   # [s] of simulated time before the first replayed message


@dataclass
class Recorded:
    """The recorded run: plant, runner (monitor included), bag, killed recorder's bag."""

    plant: object
    config: Path
    runner: object
    bag: Path
    killed: Path
    kill_ns: int
    root: Path
    _rows: list = field(default=None, repr=False)

    @property
    def rows(self):
        """``read_mcap`` of the bag (decoded once)."""
        if self._rows is None:
            self._rows = read_mcap(self.bag)
        return self._rows

    def recorded_reports(self):
        """``{unit: {cycle_index: CycleReport}}`` decoded from the bag."""
        reports = defaultdict(dict)
        for topic, _, _, _, msg in self.rows:
            if topic.endswith("/cycle_report"):
                reports[msg.unit][msg.cycle_index] = msg
        return reports


@pytest.fixture(scope="module")
def recorded(tmp_path_factory):
    from pneumo_twin.plant.runner import PlantRunner
    from pneumo_twin.config import default_config_path, load_plant

    root = tmp_path_factory.mktemp("plant_bag")
    config = default_config_path().resolve()
    plant = load_plant(config)
    env = dict(os.environ, PYTHONUNBUFFERED="1")
    # A second recorder, independent of the plant's, to be SIGKILLed mid-run.
    doomed = recorder_process(root / "killed", env, f"flush_period_s:={KILL_FLUSH_PERIOD}")
    runner = PlantRunner(plant, str(config), processes=True, cycles=CYCLES, print_table=False,
                         log_dir=root / "logs", record_dir=root / "bag", layout="nodes")
    try:
        runner.start()
        wait_ready(runner)
        monitor = runner.monitor
        # Early, so that the extra recorder loads the machine for a short part of the run.
        spin_until(runner, lambda: len(monitor.reports[f"{MACHINE}/unit_a"]) >= 2, 60,
                   "two cycles of unit_a")
        kill_ns = time.time_ns()
        doomed.send_signal(signal.SIGKILL)
        doomed.communicate(timeout=10)
        spin_until(runner, lambda: monitor.completed_cycles() >= CYCLES, 120,
                   f"{CYCLES} cycle reports of every unit")
    finally:
        runner.stop()
        if doomed.poll() is None:
            doomed.kill()
            doomed.communicate()
    assert runner.recording.metadata is not None, runner.recording.error
    return Recorded(plant, config, runner, root / "bag", root / "killed", kill_ns, root)


def _type_name(msg_type):
    return f"{msg_type.__module__.split('.')[0]}/msg/{msg_type.__name__}"


def _time_ns(stamp):
    return stamp.sec * 1_000_000_000 + stamp.nanosec


def _stamp_ns(header):
    return _time_ns(header.stamp)


# --- the bag ----------------------------------------------------------------------------------

def test_bag_holds_every_published_message_in_order(recorded):
    from pneumo_twin.plant.recording import twin_topics
    from pneumo_twin.plant.report import published_totals, report_data

    published = published_totals(recorded.runner.monitor)
    topics = {name: _type_name(msg_type) for name, msg_type, _ in twin_topics(recorded.plant)}
    mcap_counts = Counter(row[0] for row in recorded.rows)
    mcap_types = {row[0]: row[1] for row in recorded.rows}
    ros_rows, ros_counts = read_rosbags(recorded.bag)
    metadata = {t.name: t.message_count for t in recorded.runner.recording.metadata.topics}
    print(f"{'topic':<34} {'published':>9} {'mcap':>6} {'rosbags':>7}")
    for name in topics:
        print(f"{name:<34} {published.get(name, 0):>9} {mcap_counts[name]:>6} "
              f"{ros_counts.get(name, ('', 0))[1]:>7}")
    assert set(topics) == set(mcap_counts) == set(ros_counts) == set(published)
    for name, type_name in topics.items():
        assert mcap_types[name] == type_name and ros_counts[name][0] == type_name
        assert published[name] > 0, name
        assert mcap_counts[name] == ros_counts[name][1] == metadata[name] == published[name], \
            (name, published[name], mcap_counts[name], ros_counts[name][1])
    assert len(ros_rows) == len(recorded.rows) == sum(published.values())
    assert report_data(recorded.runner)["bag"]["not_recorded"] == {}

    # Monotonic per topic: the receive time (log_time) in both readers, and the header stamp
    # per publisher (/diagnostics has one per node: per status name).
    for name, log_times in _by_topic((r[0], r[2]) for r in recorded.rows).items():
        assert all(a <= b for a, b in zip(log_times, log_times[1:])), f"mcap log_time {name}"
    for name, log_times in _by_topic((r[0], r[2]) for r in ros_rows).items():
        assert all(a <= b for a, b in zip(log_times, log_times[1:])), f"rosbags time {name}"
    stamps = defaultdict(list)
    for topic, _, _, publish_time, msg in recorded.rows:
        key = (topic, msg.status[0].name) if topic == "/diagnostics" else topic
        stamps[key].append(_stamp_ns(msg.header))
        assert publish_time == stamps[key][-1]
    for key, values in stamps.items():
        assert all(a <= b for a, b in zip(values, values[1:])), f"header stamps of {key}"

    # The extended supply's pressures along the flow path are all filled in.
    states = [m for topic, _, _, _, m in recorded.rows if topic == f"/{MACHINE}/distribution"]
    assert states
    for m in states:
        assert m.model == 1   # MODEL_EXTENDED (the bag reader's dynamic types carry no constants)
        assert 1e5 < m.vessel_pressure < m.regulator_pressure * 1.05 < m.inlet_pressure * 1.05

    # Same content through both readers: the cycle reports are the live ones.
    live = recorded.runner.monitor.reports
    ros_reports = {(m.unit, m.cycle_index): m.air_mass for t, _, _, m in ros_rows
                   if t.endswith("/cycle_report")}
    for unit, by_index in recorded.recorded_reports().items():
        for row in live[f"{MACHINE}/{unit}"]:
            assert by_index[row["cycle_index"]].air_mass == row["air_mass"]
            assert ros_reports[(unit, row["cycle_index"])] == row["air_mass"]


def _by_topic(pairs):
    out = defaultdict(list)
    for topic, value in pairs:
        out[topic].append(value)
    return out


def test_bag_report_matches_the_live_cycle_reports(recorded):
    result = run_module("pneumo_twin.commands.bag", "report", recorded.bag, "--format", "json",
                        timeout=90)
    assert result.returncode == 0, result.stderr
    data = json.loads(result.stdout)
    live = recorded.runner.monitor.reports
    errors = defaultdict(list)
    late = []
    for row in data["per_cycle"]:
        reference = sorted(live[f"{row['machine']}/{row['unit']}"],
                           key=lambda r: r["cycle_index"])[row["cycle"] - 1]
        # The report's cycle starts at the EXTEND's stamp; the actuator started it there, or
        # on arrival when the command came after its stamp (a busy machine).
        start_offset = reference["start_time"] - row["start_s"]
        assert -1e-6 < start_offset < 0.2, (row, reference)
        if start_offset > 1e-6:
            late.append((row["unit"], row["cycle"], round(start_offset * 1e3, 1)))
        mass_error = row["air_mass_g"] * 1e-3 / reference["air_mass"] - 1.0
        energy_error = row["cycle_energy_J"] / reference["energy"] - 1.0
        errors[row["unit"]].append((mass_error, energy_error))
    print("bag report vs live cycle reports, air mass error per cycle [%]:",
          {u: [round(100 * m, 3) for m, _ in es] for u, es in errors.items()},
          f"; cycles started late by a late EXTEND [ms]: {late}")
    # Cycles run from one EXTEND edge to the next: the last one, closed by the end marker,
    # is not among them.
    assert {u: len(es) for u, es in errors.items()} == {u: CYCLES - 1 for u in UNITS}
    worst = max(max(abs(m), abs(e)) for es in errors.values() for m, e in es)
    assert worst < REPORT_AGREEMENT, errors


# --- replay -----------------------------------------------------------------------------------

def _start_node(executable, name, params, log_path, env):
    """A node executable of the package, at the plant's actuator priority; output to a file."""
    from ament_index_python.packages import get_package_prefix

    from pneumo_twin.plant.supervision import REALTIME_NICE, child_setup

    exe = Path(get_package_prefix("pneumo_twin")) / "lib" / "pneumo_twin" / executable
    args = [str(exe), "--ros-args", "-r", f"__node:={name}"]
    for key, value in params.items():
        args += ["-p", f"{key}:={value}"]
    with open(log_path, "w") as log:
        return subprocess.Popen(args, stdin=subprocess.DEVNULL, stdout=log,
                                stderr=subprocess.STDOUT, env=env,
                                preexec_fn=child_setup(REALTIME_NICE))


def _wait_ready(processes, spin, timeout=START_TIMEOUT):
    def ready():
        for log, process in processes:
            if process.poll() is not None:
                pytest.fail(f"{log.name} exited with {process.returncode}:\n"
                            f"{log.read_text()[-2000:]}", pytrace=False)
            if "READY" not in log.read_text().split():
                return False
        return True
    wait_until(ready, timeout, "the replay's nodes to print READY", spin=spin)


def _stop_all(processes, timeout=10.0):
    for _, process in processes:
        if process.poll() is None:
            process.send_signal(signal.SIGINT)
    for _, process in processes:
        try:
            process.wait(timeout=timeout)
        except subprocess.TimeoutExpired:
            process.kill()
            process.wait()


class _Replay:
    """``pneumo-twin replay`` as ``python -m pneumo_twin.commands.replay``, stdout read by a
    thread (its lines in a queue)."""

    def __init__(self, bag, topics, env, *options):
        cmd = [sys.executable, "-m", "pneumo_twin.commands.replay", str(bag), "--topics",
               *topics, "--timeout", str(DISCOVERY_TIMEOUT), *options]
        self.process = subprocess.Popen(cmd, env=env, stdin=subprocess.PIPE,
                                        stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                                        text=True)
        self.lines = queue.Queue()
        self.stdout = []
        self._pump_thread = threading.Thread(target=self._pump, daemon=True)
        self._pump_thread.start()

    def _pump(self):
        for line in self.process.stdout:
            self.stdout.append(line)
            self.lines.put(line.strip())

    def saw(self, token):
        while True:
            try:
                if self.lines.get_nowait() == token:
                    return True
            except queue.Empty:
                return False

    def go(self):
        self.process.stdin.write("\n")
        self.process.stdin.flush()

    def check(self):
        """Fail the test if the replay exited with an error."""
        code = self.process.poll()
        if code not in (None, 0):
            pytest.fail(f"replay exited with {code}: {self.process.stderr.read()}",
                        pytrace=False)
        return code

    def finish(self, timeout=30.0):
        """Wait for the replay to exit (0); its whole stdout."""
        try:
            self.process.wait(timeout=timeout)
        except subprocess.TimeoutExpired:
            self.kill()
            pytest.fail(f"replay did not finish within {timeout:g} s", pytrace=False)
        self._pump_thread.join(timeout=5.0)
        err = self.process.stderr.read()
        assert self.process.returncode == 0, err
        assert "Traceback" not in err
        return "".join(self.stdout)

    def kill(self):
        if self.process.poll() is None:
            self.process.kill()
            self.process.wait()


class _SimClock:
    """``/clock`` in the recorded time frame [ns since the UNIX epoch].

    Held at ``first_ns - LEAD`` until :meth:`advance`; then runs at the wall rate up to just
    before ``first_ns`` and holds there until :meth:`anchor` (the first replayed message
    arrived): from then on it reads ``first_ns`` plus the time since, so each replayed message
    reaches the actuators at about the clock time it reached the live ones (its log time).
    """

    def __init__(self, first_ns):
        self.first_ns = first_ns
        self._base = (None, first_ns - int(LEAD * 1e9))     # (monotonic, ns)
        self._cap = first_ns - 10_000_000

    def advance(self):
        self._base = (time.monotonic(), self._base[1])

    def anchor(self, monotonic):
        if self._cap is not None:
            self._cap = None
            self._base = (monotonic, self.first_ns)

    @property
    def held(self):
        """True once the clock waits at the cap for the first replayed message."""
        return self._cap is not None and self.now_ns() >= self._cap

    def now_ns(self):
        start, ns = self._base
        if start is not None:
            ns += int((time.monotonic() - start) * 1e9)
        return ns if self._cap is None else min(ns, self._cap)


def test_replayed_commands_and_supply_reproduce_the_cycle_reports(recorded, ros_node,
                                                                  ros_executor, ros_env):
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from rosgraph_msgs.msg import Clock

    from pneumo_msgs.msg import CycleReport, SupplyPressure, ValveCommand
    from pneumo_twin.nodes import interface

    commands = [interface.valve_command_topic(MACHINE, u) for u in UNITS]
    supplies = [interface.supply_topic(MACHINE, u) for u in UNITS]
    first_ns = min(r[2] for r in recorded.rows if r[0] in commands + supplies)
    clock = _SimClock(first_ns)
    clock_pub = ros_node.create_publisher(Clock, "/clock", QoSProfile(
        depth=10, reliability=ReliabilityPolicy.BEST_EFFORT))
    reports = defaultdict(dict)
    arrivals = []

    def arrived(_msg):
        arrivals.append(time.monotonic())
        clock.anchor(arrivals[0])

    subscriptions = []
    for unit in UNITS:
        ros_node.create_subscription(
            CycleReport, interface.cycle_report_topic(MACHINE, unit),
            lambda msg, unit=unit: reports[unit].setdefault(msg.cycle_index, msg),
            interface.REPORT_QOS)
    for topic in commands:
        subscriptions.append(ros_node.create_subscription(ValveCommand, topic, arrived,
                                                          interface.COMMAND_QOS))
    for topic in supplies:
        subscriptions.append(ros_node.create_subscription(SupplyPressure, topic, arrived,
                                                          interface.SUPPLY_QOS))
    next_tick = [time.monotonic()]

    def tick():
        msg = Clock()
        msg.clock.sec, msg.clock.nanosec = divmod(clock.now_ns(), 1_000_000_000)
        clock_pub.publish(msg)
        ros_executor.spin_once(timeout_sec=0.0)
        next_tick[0] += CLOCK_PERIOD
        time.sleep(max(0.0, next_tick[0] - time.monotonic()))

    nodes = []
    replay = None
    try:
        for unit in UNITS:
            log = recorded.root / f"replay_{unit}.log"
            nodes.append((log, _start_node(
                "actuator_node", f"replay_{unit}_actuator",
                {"config": recorded.config, "machine": MACHINE, "unit": unit,
                 "use_sim_time": "true"}, log, ros_env)))
        _wait_ready(nodes, tick)
        # An actuator drops supply samples until its clock has started (at its first /clock,
        # ActuatorNode.on_supply): each one takes the clock before the replay's first sample.
        wait_until(lambda: clock_pub.get_subscription_count() >= len(UNITS), DISCOVERY_TIMEOUT,
                   "the replayed actuators' /clock subscriptions", spin=tick)
        # The replay waits for two subscriptions per topic (a fresh actuator and this test),
        # this test for the replay's publishers; then the clock runs up to the first message.
        replay = _Replay(recorded.bag, commands + supplies, ros_env, "--wait-for-subscribers",
                         "2", "--start-paused")
        wait_until(lambda: replay.saw("PAUSED") or replay.check() is not None,
                   DISCOVERY_TIMEOUT + 10, "the replay to match its subscribers", spin=tick)
        wait_until(lambda: all(s.get_publisher_count() >= 1 for s in subscriptions),
                   DISCOVERY_TIMEOUT, "the replay's publishers", spin=tick)
        clock.advance()
        wait_until(lambda: clock.held, 2 * LEAD, "the clock to reach the bag", spin=tick)
        replay.go()
        duration = recorded.runner.recording.metadata.duration * 1e-9
        wait_until(lambda: all(len(reports[u]) >= CYCLES for u in UNITS)
                   or replay.check() not in (None, 0), duration + 30,
                   lambda: f"{CYCLES} cycle reports of every replayed unit, have "
                           f"{ {u: len(reports[u]) for u in UNITS} }", spin=tick)
        out = replay.finish()
    finally:
        if replay is not None:
            replay.kill()
        _stop_all(nodes)
    assert "replayed" in out and f"on {len(commands + supplies)} topic(s)" in out, out

    recorded_reports = recorded.recorded_reports()
    errors, shifts = {}, {}
    for unit in UNITS:
        live = recorded_reports[unit]
        assert sorted(reports[unit]) == sorted(live) == list(range(1, CYCLES + 1))
        errors[unit] = [reports[unit][k].air_mass / live[k].air_mass - 1.0 for k in sorted(live)]
        # The same cycles, started by the same commands: at their stamps (to the ns), or on
        # arrival for a command that reached the live actuator after its stamp.
        shifts[unit] = [(_time_ns(reports[unit][k].cycle_start)
                         - _time_ns(live[k].cycle_start)) * 1e-9 for k in sorted(live)]
    print("replayed actuators vs recorded cycle reports, air mass error per cycle [%]:",
          {u: [round(100 * e, 3) for e in es] for u, es in errors.items()},
          "; largest cycle-start shift [ms]:",
          {u: round(1e3 * max(map(abs, s)), 3) for u, s in shifts.items()})
    assert max(abs(d) for s in shifts.values() for d in s) < 0.02, shifts
    worst = max(abs(e) for es in errors.values() for e in es)
    assert worst < REPLAY_AGREEMENT, errors


def test_replayed_draws_give_a_fresh_compressor_the_recorded_plant_energy(recorded, ros_node,
                                                                          ros_spin, ros_env):
    from diagnostic_msgs.msg import DiagnosticArray

    from pneumo_twin.nodes import interface

    draws = [interface.supply_draw_topic(MACHINE, u) for u in UNITS]
    status = {}

    def on_diagnostics(msg):
        for item in msg.status:
            if item.name == "pneumo_twin/plant/compressor":
                status.update({kv.key: kv.value for kv in item.values})

    ros_node.create_subscription(DiagnosticArray, interface.DIAGNOSTICS_TOPIC, on_diagnostics,
                                 interface.DIAGNOSTICS_QOS)
    log = recorded.root / "replay_compressor.log"
    nodes = [(log, _start_node("compressor_node", "replay_compressor",
                               {"config": recorded.config}, log, ros_env))]
    replay = None
    try:
        _wait_ready(nodes, ros_spin)
        # The energy is the sum of the units' last cumulative masses: it does not depend on
        # the timing, so the draws go four times as fast.
        replay = _Replay(recorded.bag, draws, ros_env, "--wait-for-subscribers", "1",
                         "--rate", "4")
        duration = recorded.runner.recording.metadata.duration * 1e-9
        wait_until(lambda: replay.check() is not None, duration / 4 + DISCOVERY_TIMEOUT + 20,
                   "the replay of the draws", spin=ros_spin)
        out = replay.finish()
        # SIGINT: the compressor publishes its last diagnostics (and waits for delivery).
        nodes[0][1].send_signal(signal.SIGINT)
        wait_until(lambda: nodes[0][1].poll() is not None, 15, "the compressor to stop",
                   spin=ros_spin)
        for _ in range(10):
            ros_spin()
    finally:
        if replay is not None:
            replay.kill()
        _stop_all(nodes)
    assert nodes[0][1].returncode == 0, log.read_text()[-2000:]
    assert f"on {len(draws)} topic(s)" in out, out

    # Recorded: each unit's last cumulative draw, the live compressor's last state, the
    # cycle reports (E_c = e_m m_c per cycle, m_c the supply-port mass).
    final_draw = {}
    compressor = None
    for topic, _, _, _, msg in recorded.rows:
        if topic in draws and len(msg.cumulative_mass):
            final_draw[msg.unit] = float(msg.cumulative_mass[-1])
        elif topic == interface.COMPRESSOR_TOPIC:
            compressor = msg
    reports = recorded.recorded_reports()
    e_m = float(status["specific_energy"])
    fresh_mass = float(status["cumulative_mass"])
    assert fresh_mass == compressor.cumulative_mass             # the same sum, exactly
    assert e_m * fresh_mass == pytest.approx(compressor.cumulative_energy, rel=1e-12)
    errors = {}
    for unit in UNITS:
        mass = float(status[f"{MACHINE}/{unit}.cumulative_mass"])
        assert mass == final_draw[unit]
        per_cycle = sum(r.energy for r in reports[unit].values()) / CYCLES
        errors[unit] = e_m * mass / CYCLES / per_cycle - 1.0
    plant_per_cycle = sum(r.energy for by in reports.values() for r in by.values()) / CYCLES
    errors["plant"] = e_m * fresh_mass / CYCLES / plant_per_cycle - 1.0
    print(f"fresh compressor: {e_m * fresh_mass / 1e3:.3f} kJ over {CYCLES} cycles of every "
          f"unit; energy per cycle vs the recorded reports [%]:",
          {k: round(100 * e, 4) for k, e in errors.items()})
    assert max(abs(e) for e in errors.values()) < ENERGY_AGREEMENT, errors


# --- a killed recorder ------------------------------------------------------------------------

def _raw(bag):
    """``(stream, data, log_time)`` of every message, with the ``mcap`` reader (CRCs checked);
    the stream is the topic, or for ``/diagnostics`` (one publisher per node) the topic and
    the status name."""
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory

    out = []
    decoders = {}
    for path in mcap_files(bag):
        with open(path, "rb") as stream:
            for schema, channel, message in make_reader(
                    stream, validate_crcs=True).iter_messages(log_time_order=False):
                key = channel.topic
                if key == "/diagnostics":
                    if schema.id not in decoders:
                        decoders[schema.id] = DecoderFactory().decoder_for("cdr", schema)
                    key = (key, decoders[schema.id](message.data).status[0].name)
                out.append((key, bytes(message.data), message.log_time))
    return out


def test_killed_recorder_recovers_every_message_up_to_its_last_flush(recorded):
    assert not (recorded.killed / "metadata.yaml").exists()
    out = recorded.root / "killed_recovered"
    result = run_module("pneumo_twin.commands.bag", "recover", recorded.killed, "-o", out,
                        timeout=90)
    assert "Traceback" not in result.stderr
    assert result.returncode == 0, result.stderr
    assert "not closed" in result.stderr
    recovered = _raw(out)
    _, counts = read_rosbags(out)               # the second reader opens it too
    assert sum(c for _, c in counts.values()) == len(recovered) == len(read_mcap(out))

    # The recorder writes what it takes in order, a chunk at a time, so the file holds, for
    # each stream (a topic; a node's status on /diagnostics), the messages it took up to its
    # last flush: a run of that stream without a hole, byte for byte as in the full bag (it
    # did not hold the nodes back, so it missed their first messages). Its last flush was
    # at most flush period + margin before the SIGKILL.
    full = defaultdict(list)
    flushed_before = recorded.kill_ns - int((KILL_FLUSH_PERIOD + KILL_MARGIN) * 1e9)
    expected = set()           # the topics with a message that old
    for key, data, log_time in _raw(recorded.bag):
        full[key].append(data)
        if log_time < flushed_before:
            expected.add(key if isinstance(key, str) else key[0])
    got = defaultdict(list)
    for key, data, _ in recovered:
        got[key].append(data)
    holes = {}
    for key, messages in got.items():
        start = full[key].index(messages[0]) if messages[0] in full[key] else -1
        if start < 0 or full[key][start:start + len(messages)] != messages:
            holes[key] = len(messages)
    last_ns = max(log_time for _, _, log_time in recovered)
    topics = {key if isinstance(key, str) else key[0] for key in got}
    print(f"killed recorder: {len(recovered)} messages recovered on {len(topics)} topics, the "
          f"last received {(recorded.kill_ns - last_ns) * 1e-9:.3f} s before the SIGKILL")
    assert not holes, f"recovered streams that are not a run of the recorded one: {holes}"
    assert expected <= topics, f"topics not recovered: {sorted(expected - topics)}"
    assert last_ns > flushed_before
    assert len(recovered) > 300
