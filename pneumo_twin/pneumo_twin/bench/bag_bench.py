"""Recorder throughput: ActuatorState messages per second written without drops.

Offers: ``run(format="table" | "json")``, ``publisher_main``.

One recorder process (``pneumo_twin.nodes.recorder``, as installed) records one topic of
``pneumo_msgs/ActuatorState`` that a publisher in another process publishes at a paced target
rate, in bursts every 5 ms from a tight loop, for ``duration`` seconds after the recorder
matched. The publisher is reliable keep-all (a sample the transport loses is resent, never
overwritten before it is acknowledged), the recorder runs with its default parameters
(``queue_depth`` 10000, ``drain_period_s`` 0.01, zstd, flush every 1 s). Once the publisher
has every message acknowledged, the recorder gets SIGTERM, closes
its bag, and the bag is read back (every chunk CRC-checked): written = messages in the bag,
dropped = sent - written. The rates step up (20k, 30k, 40k, 60k msg/s by default) until a run
drops; the headline figures are those of the fastest run without drops.

``messages_per_s`` = written / publishing time; ``megabytes_per_s`` = CDR payload bytes
written / publishing time / 1e6; ``recorder_cpu_fraction`` = recorder CPU time (user + system)
during the run / wall time (1.0 = one core).

Run as ``python -m pneumo_twin.bench.bag_bench [--json] [--rates 20000 40000] [--duration 3]``
in a sourced environment (``. scripts/env``); it uses the shell's ROS_DOMAIN_ID.
"""

from __future__ import annotations

import argparse
import json
import os
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

__all__ = ["run", "publisher_main", "DEFAULT_RATES"]

DEFAULT_RATES = (20000, 30000, 40000, 60000)
_MATCH_TIMEOUT = 15.0


def _cpu_seconds(pid):
    """User + system CPU time of a process [s] (Linux /proc), or NaN."""
    try:
        fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
        return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")
    except (OSError, IndexError, ValueError):
        return float("nan")


def publisher_main(argv=None):
    """The publisher process: ``--topic T --rate R --duration S``; prints one JSON line."""
    parser = argparse.ArgumentParser(prog="bag_bench publisher")
    parser.add_argument("--topic", required=True)
    parser.add_argument("--rate", type=float, required=True)
    parser.add_argument("--duration", type=float, required=True)
    args = parser.parse_args(argv)

    import rclpy
    from rclpy.duration import Duration
    from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy

    from pneumo_msgs.msg import ActuatorState

    rclpy.init(args=[])
    node = rclpy.create_node(f"bag_bench_publisher_{os.getpid()}")
    qos = QoSProfile(history=HistoryPolicy.KEEP_ALL, reliability=ReliabilityPolicy.RELIABLE)
    publisher = node.create_publisher(ActuatorState, args.topic, qos)
    try:
        deadline = time.monotonic() + _MATCH_TIMEOUT
        while publisher.get_subscription_count() < 1:
            if time.monotonic() > deadline:
                print(json.dumps({"error": f"no subscriber on {args.topic} within "
                                           f"{_MATCH_TIMEOUT:g} s"}), flush=True)
                return 2
            time.sleep(0.01)
        msg = ActuatorState(unit="unit_a", phase=ActuatorState.PHASE_FORWARD, valve_command=1,
                            position=0.1234, velocity=0.98, chamber_alpha_pressure=6.1e5,
                            chamber_beta_pressure=2.3e5, pipe_alpha_pressure=6.2e5,
                            pipe_beta_pressure=2.2e5, chamber_alpha_temperature=293.1,
                            chamber_beta_temperature=280.4, pipe_alpha_temperature=293.0,
                            pipe_beta_temperature=285.2, valve_alpha_mass_flow=1.1e-3,
                            valve_beta_mass_flow=-9.0e-4, throttle_alpha_mass_flow=1.0e-3,
                            throttle_beta_mass_flow=-8.5e-4, supply_pressure=7.0e5,
                            supply_temperature=293.15)
        total = int(args.rate * args.duration)
        burst = max(1, int(round(args.rate * 0.005)))
        sent = 0
        start = time.monotonic()
        while sent < total:
            for _ in range(min(burst, total - sent)):
                msg.cycle_index = sent
                msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(time.time_ns(), 10**9)
                publisher.publish(msg)
                sent += 1
            pause = start + sent / args.rate - time.monotonic()
            if pause > 0:
                time.sleep(pause)
        elapsed = time.monotonic() - start
        acked = publisher.wait_for_all_acked(Duration(seconds=10.0))
        print(json.dumps({"sent": sent, "elapsed_s": elapsed, "acked": bool(acked)}),
              flush=True)
        return 0
    finally:
        node.destroy_node()
        rclpy.try_shutdown()


def _one_run(rate, duration, workdir, index, recorder_parameters=()):
    from pneumo_twin.bag.reader import BagReader

    topic = f"/bag_bench_{os.getpid()}_{index}/actuator_state"
    bag = Path(workdir) / f"bench_{index}"
    recorder = subprocess.Popen(
        [sys.executable, "-m", "pneumo_twin.nodes.recorder", "--ros-args",
         "-p", f"output:={bag}", "-p", f"include_regex:=^{topic}$",
         "-p", "discovery_period_s:=0.2", "-r", f"__node:=bag_bench_recorder_{index}",
         *[arg for item in recorder_parameters for arg in ("-p", item)]],
        stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    publisher = None
    try:
        publisher = subprocess.Popen(
            [sys.executable, "-m", "pneumo_twin.bench.bag_bench", "--publisher", "--topic",
             topic, "--rate", str(rate), "--duration", str(duration)],
            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        cpu0, wall0 = _cpu_seconds(recorder.pid), time.monotonic()
        out, err = publisher.communicate(timeout=_MATCH_TIMEOUT + duration + 30)
        cpu1, wall1 = _cpu_seconds(recorder.pid), time.monotonic()
        lines = [line for line in out.splitlines() if line.startswith("{")]
        result = json.loads(lines[-1]) if lines else {"error": err.strip()[-300:]}
        if "error" in result:
            raise RuntimeError(f"publisher at {rate:g} msg/s: {result['error']}")
        recorder.send_signal(signal.SIGTERM)
        recorder.wait(timeout=30)
        reader = BagReader(bag)
        written, payload = 0, 0
        for message in reader.messages(topics=[topic]):
            written += 1
            payload += len(message.data)
        elapsed = result["elapsed_s"]
        return {"target_rate": rate, "sent": result["sent"], "written": written,
                "dropped": result["sent"] - written, "elapsed_s": elapsed,
                "messages_per_s": written / elapsed, "megabytes_per_s": payload / elapsed / 1e6,
                "message_bytes": payload / written if written else 0.0,
                "recorder_cpu_fraction": (cpu1 - cpu0) / (wall1 - wall0),
                "problems": [str(p) for p in reader.problems]}
    finally:
        for proc in (publisher, recorder):
            if proc is not None and proc.poll() is None:
                proc.kill()
                proc.wait()


def run(format="table", rates=DEFAULT_RATES, duration=3.0, recorder_parameters=()):
    """Measure the recorder's throughput without drops.

    Parameters
    ----------
    format : {"table", "json"}
        Print a table, or one JSON object.
    rates : sequence of float
        Target publishing rates to try, increasing [msg/s]; stops after the first with drops.
    duration : float
        Publishing time of each run [s].
    recorder_parameters : sequence of str
        Extra recorder parameters, ``"name:=value"``.

    Returns
    -------
    dict
        ``messages_per_s``, ``megabytes_per_s``, ``dropped`` (of the fastest drop-free run, or
        of the first run when every run dropped), ``runs`` (every run's figures).
    """
    runs = []
    with tempfile.TemporaryDirectory(prefix="pneumo_bag_bench_") as workdir:
        for index, rate in enumerate(rates):
            runs.append(_one_run(rate, duration, workdir, index, recorder_parameters))
            if runs[-1]["dropped"]:
                break
    clean = [r for r in runs if r["dropped"] == 0]
    best = max(clean, key=lambda r: r["messages_per_s"]) if clean else runs[0]
    result = {"messages_per_s": best["messages_per_s"],
              "megabytes_per_s": best["megabytes_per_s"], "dropped": best["dropped"],
              "target_rate": best["target_rate"], "cores": os.cpu_count(), "runs": runs}
    if format == "json":
        print(json.dumps(result, indent=2))
    else:
        print(f"recorder throughput, pneumo_msgs/ActuatorState "
              f"({best['message_bytes']:.0f} B CDR), publisher in another process, "
              f"{os.cpu_count()} cores")
        print(f"{'target [msg/s]':>15}  {'sent':>8}  {'written':>8}  {'dropped':>8}  "
              f"{'msg/s':>9}  {'MB/s':>6}  {'recorder CPU':>12}")
        for r in runs:
            print(f"{r['target_rate']:>15.0f}  {r['sent']:>8}  {r['written']:>8}  "
                  f"{r['dropped']:>8}  {r['messages_per_s']:>9.0f}  {r['megabytes_per_s']:>6.2f}"
                  f"  {r['recorder_cpu_fraction']:>11.0%}")
        print(f"without drops: {best['messages_per_s']:.0f} msg/s, "
              f"{best['megabytes_per_s']:.2f} MB/s (dropped {best['dropped']})")
    return result


def main(argv=None):
    argv = sys.argv[1:] if argv is None else argv
    if argv and argv[0] == "--publisher":
        return publisher_main(argv[1:])
    parser = argparse.ArgumentParser(prog="python -m pneumo_twin.bench.bag_bench",
                                     description="Recorder throughput without drops.")
    parser.add_argument("--json", action="store_true")
    parser.add_argument("--rates", type=float, nargs="+", default=list(DEFAULT_RATES))
    parser.add_argument("--duration", type=float, default=3.0)
    parser.add_argument("--recorder-parameter", "-p", action="append", default=[],
                        metavar="NAME:=VALUE", help="extra recorder parameter; repeatable")
    args = parser.parse_args(argv)
    try:
        run("json" if args.json else "table", rates=args.rates, duration=args.duration,
            recorder_parameters=args.recorder_parameter)
    except (RuntimeError, subprocess.TimeoutExpired) as error:
        print(f"bag_bench: error: {error}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
