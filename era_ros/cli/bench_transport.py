"""`era bench transport`: observation latency and loss-free rate between two processes over DDS.

A child process publishes real era_msgs/Observation messages (rgb8 image embedded) stamped at publish
time; this process subscribes with the contract's QoS and measures receive time minus stamp (both
processes read the same system clock). Phase 1 sends at a steady rate for latency percentiles; phase 2
sends bursts at rising rates and counts what arrives, giving the highest rate sustained without loss.
"""
from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time

import numpy as np

from era_ros.report import add_report_command, at_least, report

RATES = (25, 50, 100, 200, 400, 800)
BURST_S = 1.5


def publisher(size: int, count: int, rate: float) -> int:
    """Child side: wait for the subscriber, then run the latency phase and the rate bursts."""
    import rclpy

    from era_ros.contract import convert, topics
    from era_ros.contract.messages import Observation

    rclpy.init()
    node = rclpy.create_node("bench_transport_pub")
    pub = node.create_publisher(topics.message_types()[topics.OBSERVATION], "bench/observation",
                                topics.QOS[topics.OBSERVATION])
    image = np.random.default_rng(0).integers(0, 256, (size, size, 3), dtype=np.uint8)
    msg = convert.observation_to_msg(Observation("", 0, "low", "bench", image))
    while pub.get_subscription_count() == 0:
        time.sleep(0.05)
    time.sleep(1.0)  # let discovery settle on both sides

    def send(phase: str, n: int, hz: float) -> None:
        period, start = 1.0 / hz, time.perf_counter()
        for i in range(n):
            delay = start + i * period - time.perf_counter()
            if delay > 0:
                time.sleep(delay)
            msg.episode_id, msg.step = phase, i
            msg.header.stamp = node.get_clock().now().to_msg()
            pub.publish(msg)

    send("latency", count, rate)
    for hz in RATES:
        time.sleep(0.5)
        send(f"rate{hz}", int(hz * BURST_S), hz)
    time.sleep(0.5)
    msg.episode_id = "end"
    pub.publish(msg)
    time.sleep(1.0)
    node.destroy_node()
    rclpy.shutdown()
    return 0


def measure(size: int, count: int, rate: float, timeout: float = 120.0) -> dict:
    """Parent side: start the publisher process and collect what arrives."""
    import rclpy
    from rclpy.executors import SingleThreadedExecutor

    from era_ros.contract import topics

    arrivals: list[tuple[str, int, int]] = []  # (phase, seq, latency ns)

    def on_msg(msg):
        now = time.time_ns()
        arrivals.append((msg.episode_id, msg.step, now - (msg.header.stamp.sec * 10**9 + msg.header.stamp.nanosec)))

    node = rclpy.create_node(f"bench_transport_sub_{size}")
    node.create_subscription(topics.message_types()[topics.OBSERVATION], "bench/observation", on_msg,
                             topics.READER_QOS[topics.OBSERVATION])
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    child = subprocess.Popen([sys.executable, "-m", "era_ros.cli.bench_transport", "--publisher", "--size", str(size),
                              "--count", str(count), "--rate", str(rate)])
    deadline = time.monotonic() + timeout
    while not any(a[0] == "end" for a in arrivals) and time.monotonic() < deadline and child.poll() is None:
        executor.spin_once(timeout_sec=0.05)
    child.wait(timeout=30)
    executor.shutdown()
    node.destroy_node()

    lat = np.array([a[2] for a in arrivals if a[0] == "latency"]) / 1e6
    result = {"size": size, "bytes": size * size * 3, "latency_sent": count, "latency_received": int(lat.size),
              "p50_ms": float(np.percentile(lat, 50)) if lat.size else None,
              "p95_ms": float(np.percentile(lat, 95)) if lat.size else None, "bursts": {}}
    best = 0
    for hz in RATES:
        got = len({a[1] for a in arrivals if a[0] == f"rate{hz}"})
        sent = int(hz * BURST_S)
        result["bursts"][str(hz)] = {"sent": sent, "received": got}
        if got == sent:
            best = hz
    result["max_rate_without_loss_hz"] = best
    return result


def measure_in_child(size: int, count: int, rate: float, profile: bool) -> dict:
    """Each transport setting needs fresh processes: FastDDS reads its profile once, at rclpy.init."""
    env = {**os.environ, "ERA_FASTDDS_PROFILE": "1" if profile else "0"}
    env.pop("FASTRTPS_DEFAULT_PROFILES_FILE", None)
    out = subprocess.run([sys.executable, "-m", "era_ros.cli.bench_transport", "--measure", "--size", str(size),
                          "--count", str(count), "--rate", str(rate)], env=env, capture_output=True, text=True,
                         timeout=300)
    if out.returncode != 0:
        raise RuntimeError(f"transport measurement failed:\n{out.stdout}\n{out.stderr}")
    return {**json.loads(out.stdout.strip().splitlines()[-1]), "profile": "era" if profile else "default"}


def run(args) -> int:
    results = [measure_in_child(size, args.count, args.rate, profile)
               for size in args.sizes for profile in (False, True)]
    rows = [[f"{r['size']}x{r['size']}", r["profile"], f"{r['latency_received']}/{r['latency_sent']}", r["p50_ms"],
             r["p95_ms"], r["max_rate_without_loss_hz"],
             " ".join(f"{hz}:{b['received']}/{b['sent']}" for hz, b in r["bursts"].items())] for r in results]
    report(f"Observation transport between two processes (FastDDS, reliable QoS, latency at {args.rate:g} Hz; "
           "profile default = FastDDS built-ins, era = era_ros/contract/fastdds.xml)",
           ["image", "profile", "received", "p50 ms", "p95 ms", "max loss-free Hz", "bursts Hz:received/sent"], rows,
           {"results": results}, args.json)
    return 0


def register(subparsers) -> None:
    p = add_report_command(subparsers, "transport", run,
                           "observation pub->sub latency and loss-free rate between processes", __doc__,
                           "results[] with size, profile, bytes, p50_ms, p95_ms, latency_sent/received, "
                           "bursts{hz: {sent, received}}, max_rate_without_loss_hz.")
    p.add_argument("--sizes", type=int, nargs="+", default=[224, 500], help="square image sizes to send")
    p.add_argument("--count", type=at_least(1), default=200, help="messages in the latency phase")
    p.add_argument("--rate", type=float, default=20.0, help="latency-phase publish rate (Hz)")


if __name__ == "__main__":
    ap = argparse.ArgumentParser()
    ap.add_argument("--publisher", action="store_true")
    ap.add_argument("--measure", action="store_true")
    ap.add_argument("--size", type=int)
    ap.add_argument("--count", type=int)
    ap.add_argument("--rate", type=float)
    a = ap.parse_args()
    if a.measure:
        import rclpy
        rclpy.init()
        print(json.dumps(measure(a.size, a.count, a.rate)))
        rclpy.shutdown()
        sys.exit(0)
    sys.exit(publisher(a.size, a.count, a.rate))
