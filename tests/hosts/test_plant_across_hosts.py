"""A plant across hosts: three network namespaces joined by a bridge, one ROS domain.

Host ``a`` runs machine_a (``pneumo-twin plant CONFIG --machines machine_a``), host ``b``
machine_b, host ``c`` the compressor and the recorder (``--compressor --record``) and an
observer of the compressor's diagnostics; a second plant (machine_b again) runs on another
ROS domain in host ``a``. Per DDS configuration (multicast discovery; the multicast-less
profiles of ``config/dds/`` on hosts without any multicast route):

- first run: the compressor names the units of machine_b missing (WARN) while only machine_a
  runs; then, with both, the plant energy is the sum over both machines' units and its mass
  exactly the sum of their cumulative draws; the recorder in ``c`` holds every message both
  machines published (the nodes' own counts); the other domain's plant is never seen;
- second run: machine_b's link goes down: the compressor reports its unit lost within the
  liveliness lease + 1 s, keeps its mass and serves machine_a; link up: machine_b is served
  again and its mass is not counted twice.

Every process runs in a namespace the test made; the namespaces go, also on failure.
"""
from __future__ import annotations

import json
import sys
import time
from pathlib import Path

import pytest

from hostlib import (DDS_PROFILES, HERE, HostProcess, Observer, clock_offset_env, domain_env,
                     host_network, wait_for)

pytestmark = [pytest.mark.ros, pytest.mark.slow, pytest.mark.timeout(240)]

CONFIG = HERE / "two_machines.yaml"
MACHINE_A_UNITS = ("machine_a/unit_a", "machine_a/unit_b")
MACHINE_B_UNITS = ("machine_b/unit_a",)
UNITS = MACHINE_A_UNITS + MACHINE_B_UNITS
GRACE = 3.0          # [s] missing_grace_s of the compressor
START_TIMEOUT = 60.0  # [s] for processes to start and discover each other (a loaded machine)
RECORDER = "plant_recorder"
COMPRESSOR = "pneumo_twin/plant/compressor"
OUTAGE = 2.0         # [s] machine_b's link is down

# name -> (multicast route on the hosts, profile environment, discovery-server profile or None)
CONFIGURATIONS = {
    "multicast": (True, {}, None),
    "static_peers": (False, {"FASTRTPS_DEFAULT_PROFILES_FILE":
                             str(DDS_PROFILES / "static_peers.xml")}, None),
    "discovery_server": (False, {"FASTRTPS_DEFAULT_PROFILES_FILE":
                                 str(DDS_PROFILES / "discovery_client.xml")},
                         DDS_PROFILES / "discovery_server.xml"),
}
# machine_b's wall clock in the first run, off by [s]: every check holds with a host whose
# clock is wrong (the compressor compares the stamps of one unit only, never across hosts)
CLOCK_OFFSET_B = {"multicast": 0.0, "static_peers": 90.0, "discovery_server": -3600.0}
OTHER_SERVER = ("10.213.13.3",)   # the server address in the shipped profiles
SERVER_CODE = ("import rclpy, signal, sys; rclpy.init(); node = rclpy.create_node('dds_server'); "
               "print('READY', flush=True); signal.signal(signal.SIGINT, lambda *a: sys.exit(0));"
               " rclpy.spin(node)")


def _plant(network, host, args, env, log, report=None):
    argv = ["pneumo-twin", "plant", CONFIG, "--quiet", *args]
    if report is not None:
        argv += ["--report", report]
    process = HostProcess(network, host, argv, env, log)
    network.started.append(process)
    return process


def _value(status, key):
    return float(status["values"][key])


def _mass(status, unit):
    return _value(status, f"{unit}.cumulative_mass")


def _served(status, units, more_than=None):
    """Every unit in ``units`` seen, alive and drawing (above ``more_than`` if given)."""
    if status is None:
        return False
    v = status["values"]
    return all(v.get(f"{u}.alive") == "True" and int(v.get(f"{u}.reports", 0)) >= 1
               and (more_than is None or _mass(status, u) > more_than[u]) for u in units)


def _start_server(network, host, env, server_profile, log):
    proc = HostProcess(network, host, [sys.executable, "-c", SERVER_CODE],
                       dict(env, FASTRTPS_DEFAULT_PROFILES_FILE=str(server_profile)), log)
    network.started.append(proc)
    wait_for(lambda: "READY" in proc.text(), START_TIMEOUT, "the discovery server",
             proc.check_running)


def _start_common(network, name, domain, tmp):
    """Environment, discovery server (if any) and observer in host c."""
    multicast, profile_env, server = CONFIGURATIONS[name]
    env = domain_env(domain, profile_env)
    if server is not None:
        _start_server(network, "c", env, server, tmp / "dds_server.log")
    observer = Observer(network, "c", CONFIG, env, tmp / "observer.log")
    network.started.append(observer)
    observer.start_following()
    return env, observer


class Run:
    """What one configuration's two runs gave."""

    def __init__(self, name, root):
        self.name, self.root = name, root
        self.missing = None             # the compressor's status naming machine_b missing
        self.report_c = self.report_a = self.report_other = None
        self.graphs = []                # observer's publisher counts (first run)
        self.outage = {}                # the second run's timeline and statuses


def _other_plant_env(run, network, other_domain, tmp):
    """The environment of the plant on the other domain. With a discovery server, its own
    server (host a, another port and GUID prefix): the clients of one server discover each
    other whatever their ROS_DOMAIN_ID (found by this test), so one server per plant."""
    _, profile_env, server = CONFIGURATIONS[run.name]
    if server is None:
        return domain_env(other_domain, profile_env)
    own = {}
    for path in (server, Path(profile_env["FASTRTPS_DEFAULT_PROFILES_FILE"])):
        text = path.read_text()
        for old, new in ((OTHER_SERVER[0], network.address("a")), ("11811", "11812"),
                         ("4d.4f.54.57", "4d.4f.54.58")):
            assert old in text, (path, old)
            text = text.replace(old, new)
        own[path] = tmp / f"other_{path.name}"
        own[path].write_text(text)
    env = domain_env(other_domain, {"FASTRTPS_DEFAULT_PROFILES_FILE": str(own[Path(
        profile_env["FASTRTPS_DEFAULT_PROFILES_FILE"])])})
    _start_server(network, "a", env, own[server], tmp / "other_dds_server.log")
    return env


def _stop_all(processes):
    """SIGINT to each, then wait for each: ``{name: exit status}``."""
    for process in processes.values():
        process.interrupt()
    return {name: process.stop() for name, process in processes.items()}


def _first_run(run, network, domain, other_domain):
    tmp = run.root / "first"
    tmp.mkdir()
    env, observer = _start_common(network, run.name, domain, tmp)
    machine_env = dict(env, PNEUMO_TWIN_RECORDER=RECORDER)   # wait for c's recorder
    c = _plant(network, "c", ["--compressor", "--record", "--record-dir", tmp / "bag",
                              "--set", f"compressor:missing_grace_s={GRACE!r}"],
               env, tmp / "c.log", tmp / "report_c")
    a = _plant(network, "a", ["--machines", "machine_a"], machine_env, tmp / "a.log",
               tmp / "report_a")

    def alive():
        for p in (observer, c, a):
            p.check_running()

    # machine_b not started yet: named missing once the grace period is over
    run.missing = wait_for(lambda: observer.first_after(0, lambda s: s["values"].get(
        "missing_units") == ",".join(MACHINE_B_UNITS)), START_TIMEOUT,
        "the compressor to name machine_b's unit missing (machine_a seen)", alive)
    b = _plant(network, "b", ["--machines", "machine_b"],
               dict(machine_env, **clock_offset_env(run.root, CLOCK_OFFSET_B[run.name])),
               tmp / "b.log")
    other = HostProcess(network, "a", ["pneumo-twin", "plant", CONFIG, "--machines",
                                       "machine_b", "--report", tmp / "report_other"],
                        _other_plant_env(run, network, other_domain, tmp), tmp / "other.log")
    network.started.append(other)       # its live table shows its cycles
    wait_for(lambda: _served(observer.last(), UNITS) and observer.last()["values"].get(
        "missing_units") == "", START_TIMEOUT, "every unit served", lambda: (alive(),
                                                                            b.check_running()))
    start = observer.last()
    wait_for(lambda: all(int(observer.last()["values"][f"{u}.reports"])
                         >= int(start["values"][f"{u}.reports"]) + 2 for u in UNITS),
             30, "two more cycles of every unit", alive)
    wait_for(lambda: "machine_b/unit_a" in other.text(), START_TIMEOUT,
             "a cycle of the plant on the other domain", lambda: (alive(), other.check_running()))
    # producers first, then the compressor (it takes their last draws), the recorder last
    codes = _stop_all({"a": a, "b": b, "other": other})
    codes["c"] = c.stop()
    observer.stop()
    assert codes == {"a": 0, "b": 0, "other": 0, "c": 0}, {
        n: p.text()[-2000:] for n, p in (("a", a), ("b", b), ("c", c), ("other", other))}
    run.report_c = json.loads((tmp / "report_c" / "report.json").read_text())
    run.report_a = json.loads((tmp / "report_a" / "report.json").read_text())
    run.report_other = json.loads((tmp / "report_other" / "report.json").read_text())
    run.graphs = list(observer.graphs)
    run.statuses_first = list(observer.statuses)


def _second_run(run, network, domain):
    tmp = run.root / "second"
    tmp.mkdir()
    env, observer = _start_common(network, run.name, domain, tmp)
    c = _plant(network, "c", ["--compressor"], env, tmp / "c.log", tmp / "report_c")
    a = _plant(network, "a", ["--machines", "machine_a"], env, tmp / "a.log")
    b = _plant(network, "b", ["--machines", "machine_b"], env, tmp / "b.log")
    processes = (observer, c, a, b)

    def alive():
        for p in processes:
            p.check_running()

    wait_for(lambda: _served(observer.last(), UNITS), START_TIMEOUT, "every unit served", alive)
    timeline = run.outage
    timeline["before"] = observer.last()
    timeline["down"] = time.monotonic()
    network.set_link("b", up=False)
    timeline["lost"] = wait_for(lambda: observer.first_after(timeline["down"], lambda s: (
        s["values"]["lost_units"] == ",".join(MACHINE_B_UNITS))), 10,
        "the compressor to report machine_b lost", alive)
    wait_for(lambda: time.monotonic() > timeline["down"] + OUTAGE, OUTAGE + 1, "the outage")
    timeline["during"] = observer.last()
    timeline["up"] = time.monotonic()
    network.set_link("b", up=True)
    kept = {u: _mass(timeline["during"], u) for u in UNITS}
    timeline["back"] = wait_for(lambda: observer.first_after(timeline["up"], lambda s: (
        s["values"]["lost_units"] == "" and _served(s, MACHINE_B_UNITS, kept))), 20,
        "machine_b served again", alive)
    timeline["statuses"] = list(observer.statuses)
    codes = _stop_all({"a": a, "b": b})
    codes["c"] = c.stop()
    observer.stop()
    assert codes == {"a": 0, "b": 0, "c": 0}, {n: p.text()[-2000:] for n, p in
                                               (("a", a), ("b", b), ("c", c))}
    run.report_second = json.loads((tmp / "report_c" / "report.json").read_text())


@pytest.fixture(scope="module", params=list(CONFIGURATIONS))
def across(request, tmp_path_factory, ros_domain_id, other_ros_domain_id):
    """The first run, in each configuration."""
    name = request.param
    run = Run(name, tmp_path_factory.mktemp(f"hosts_{name}"))
    with host_network(["a", "b", "c"], multicast=CONFIGURATIONS[name][0],
                      tag=name[:2]) as network:
        _first_run(run, network, ros_domain_id, other_ros_domain_id)
    return run


@pytest.fixture(scope="module", params=["multicast", "static_peers"])
def outage(request, tmp_path_factory, ros_domain_id):
    """The second run (machine_b's link down and up): with multicast discovery and with the
    static peers (the discovery server is the other multicast-less configuration: its first
    run only, to keep the folder's time short)."""
    name = request.param
    run = Run(name, tmp_path_factory.mktemp(f"outage_{name}"))
    with host_network(["a", "b", "c"], multicast=CONFIGURATIONS[name][0],
                      tag="o" + name[:2]) as network:
        _second_run(run, network, ros_domain_id)
    return run


def _final_masses(report):
    """The actuators' own cumulative draws (their last diagnostics) and the compressor's last
    status values, as received in host c."""
    diag = report["diagnostics"]
    own = {}
    for unit in UNITS:
        machine, name = unit.split("/")
        own[unit] = float(diag[f"pneumo_twin/{machine}/{name}/actuator"]["values"]
                          ["cumulative_mass"])
    return own, diag[COMPRESSOR]["values"]


def test_compressor_names_the_units_of_a_host_not_started(across):
    status = across.missing
    assert status["level"] == 1                                      # WARN
    assert "machine_b/unit_a" in status["message"]
    assert not any(u in status["message"] for u in MACHINE_A_UNITS)
    assert all(status["values"][f"{u}.alive"] == "True" for u in MACHINE_A_UNITS)
    # (the grace period itself: tests/hosts/test_selection.py; the observer in host c may
    # match the compressor after it has passed)


def test_plant_energy_is_the_sum_of_both_machines_units(across):
    report = across.report_c
    own, compressor = _final_masses(report)
    total = 0.0
    for unit in UNITS:                        # the compressor's order: the configuration's
        assert float(compressor[f"{unit}.cumulative_mass"]) == own[unit], unit
        assert own[unit] > 0
        total += own[unit]
    e_m = float(compressor["specific_energy"])
    assert float(compressor["cumulative_mass"]) == total
    assert report["plant_energy"]["cumulative_mass"] == total
    assert report["plant_energy"]["cumulative_energy"] == e_m * total
    assert report["compressor"]["cumulative_energy"] == e_m * total
    # Host a's own view of machine_a's units agrees with what host c received.
    for unit in MACHINE_A_UNITS:
        assert report_a_mass(across, unit) == own[unit]
    # each cycle of both machines was reported to host c, energy e_m times its mass
    for unit in UNITS:
        cycles = report["units"][unit]["cycles"]
        assert len(cycles) >= 2 and [c["cycle_index"] for c in cycles] == \
            list(range(1, len(cycles) + 1)), unit
        for c in cycles:
            assert c["energy"] == pytest.approx(c["specific_energy"] * c["air_mass"], rel=1e-12)


def report_a_mass(run, unit):
    return run.report_a["units"][unit]["cumulative_mass_kg"]


def test_recorder_in_host_c_holds_every_message_of_both_machines(across):
    bag = across.report_c["bag"]
    assert bag["closed"], bag["error"]
    published, recorded = bag["published_counts"], bag["message_counts"]
    for unit in UNITS:
        machine, name = unit.split("/")
        # (valve_command and supply: in the nodes layout; a composed machine couples its
        # units and supply inside its process)
        for topic in ("state", "supply_draw", "cycle_report"):
            key = f"/{machine}/{name}/{topic}"
            assert published.get(key, 0) > 0, key
    for machine in ("machine_a", "machine_b"):
        assert published.get(f"/{machine}/distribution", 0) > 0
    assert {k: (published[k], recorded.get(k, 0)) for k in published
            if recorded.get(k, 0) != published[k]} == {}
    assert bag["not_recorded"] == {}
    print(f"{across.name}: {bag['message_count']} messages recorded in host c, on "
          f"{len(recorded)} topics, each as many as published")


def test_a_plant_on_another_domain_is_not_seen(across):
    # the other plant ran meanwhile in host a (cycles completed), on the same topic names
    other = across.report_other["units"]["machine_b/unit_a"]
    assert len(other["cycles"]) >= 1 and other["cumulative_mass_kg"] > 0
    # ... and this domain's graph never held a second writer of a draw topic
    assert across.graphs, "no graph seen by the observer"
    worst = {t: max(g["publishers"][t] for g in across.graphs) for t in across.graphs[0]
             ["publishers"]}
    assert set(worst.values()) == {1}, worst
    # nor did its masses reach this domain's compressor (exact sum of this plant's own)
    own, compressor = _final_masses(across.report_c)
    assert float(compressor["machine_b/unit_a.cumulative_mass"]) == own["machine_b/unit_a"]


def test_dead_host_lost_within_the_lease_kept_and_served_again(outage):
    from pneumo_twin.nodes.interface import LIVELINESS_LEASE_S

    across = outage
    t = across.outage
    before, lost, during, back = t["before"], t["lost"], t["during"], t["back"]
    delay = lost["t"] - t["down"]
    print(f"{across.name}: machine_b lost {delay:.2f} s after its link went down, served "
          f"again {back['t'] - t['up']:.2f} s after it came up")
    assert delay <= LIVELINESS_LEASE_S + 1.0
    assert lost["level"] == 2 and "machine_b/unit_a" in lost["message"]
    assert not any(u in lost["message"] for u in MACHINE_A_UNITS)
    # kept: machine_b's mass unchanged from the loss to the end of the outage, the value the
    # ERROR names; served: machine_a's grew meanwhile
    outage = [s for s in t["statuses"] if lost["t"] <= s["t"] <= during["t"]]
    assert {_mass(s, "machine_b/unit_a") for s in outage} == {_mass(lost, "machine_b/unit_a")}
    assert f"{_mass(lost, 'machine_b/unit_a'):.6g} kg" in lost["message"]
    assert _mass(before, "machine_b/unit_a") > 0
    for unit in MACHINE_A_UNITS:
        assert _mass(during, unit) > _mass(lost, unit)
    # the plant's mass is the sum of the units' at every status: machine_b's kept in it
    for s in t["statuses"]:
        assert _value(s, "cumulative_mass") == sum(_mass(s, u) for u in UNITS)
    assert back["level"] == 0
    # no mass counted twice: what the compressor holds at the end is each actuator's own
    # cumulative draw, also for machine_b, whose draws of the outage arrived late or not at all
    # (the net mass through a valve's supply port can step back a little: backflow)
    own, compressor = _final_masses(across.report_second)
    for unit in UNITS:
        assert float(compressor[f"{unit}.cumulative_mass"]) == own[unit], unit
    assert float(compressor["cumulative_mass"]) == sum(own[u] for u in UNITS)


def test_a_machine_whose_clock_is_off_is_served_alike(across):
    """machine_b's stamps are off by its clock's offset (the shim took effect), and the
    energy and recording checks above hold for it all the same."""
    units = across.report_c["units"]
    a_end = units["machine_a/unit_a"]["cycles"][-1]["end_time"]
    b_end = units["machine_b/unit_a"]["cycles"][-1]["end_time"]
    offset = CLOCK_OFFSET_B[across.name]
    # both ran until the same stop, within a few cycles of each other
    assert abs((b_end - a_end) - offset) < 10.0, (b_end - a_end, offset)
    own, compressor = _final_masses(across.report_c)
    assert float(compressor["machine_b/unit_a.cumulative_mass"]) == own["machine_b/unit_a"]
