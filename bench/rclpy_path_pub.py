#!/usr/bin/env python3
"""DDS benchmark publisher on rclpy: the counterpart of
crates/hgq_node/examples/path_pub.rs (same flags, same output line).

Publishes ``--warmup + --count`` nav_msgs/Path messages of ``--poses`` poses on
``--topic`` (reliable, volatile, keep last ``--depth``). Message ``i`` carries
``header.frame_id = "i"`` and ``header.stamp = time.time_ns()`` (CLOCK_REALTIME)
taken right before ``publish``. ``--flood`` publishes back to back, otherwise
at ``--rate`` Hz. Starts once a subscription matched (plus ``--settle-s``),
prints ``path_pub: done sent=N seconds=S would_block=0 failed=0`` and stays up
until SIGINT/SIGTERM or ``--linger-s``.
"""

import argparse
import signal
import sys
import time

import rclpy
from geometry_msgs.msg import PoseStamped
from nav_msgs.msg import Path
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy


def parse_args(argv):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--poses", type=int, default=100)
    p.add_argument("--rate", type=float, default=50.0)
    p.add_argument("--count", type=int, default=500)
    p.add_argument("--warmup", type=int, default=50)
    p.add_argument("--topic", default="/bench/path")
    p.add_argument("--depth", type=int, default=10)
    p.add_argument("--flood", action="store_true")
    p.add_argument("--wait-s", type=float, default=20.0)
    p.add_argument("--settle-s", type=float, default=0.5)
    p.add_argument("--linger-s", type=float, default=60.0)
    return p.parse_args(argv)


def bench_qos(depth):
    return QoSProfile(
        reliability=ReliabilityPolicy.RELIABLE,
        durability=DurabilityPolicy.VOLATILE,
        history=HistoryPolicy.KEEP_LAST,
        depth=depth,
    )


def make_path(n):
    """Same shape as path_pub.rs's make_path (values do not matter, size does)."""
    import math

    msg = Path()
    msg.header.frame_id = "0"
    poses = []
    for i in range(n):
        t = i * 0.1
        ps = PoseStamped()
        ps.header.frame_id = "map"
        ps.pose.position.x = t
        ps.pose.position.y = math.sin(t * 0.3)
        ps.pose.position.z = -1.0
        ps.pose.orientation.z = math.sin(t * 0.05)
        ps.pose.orientation.w = math.cos(t * 0.05)
        poses.append(ps)
    msg.poses = poses
    return msg


def main(argv=None):
    o = parse_args(argv)
    rclpy.init()
    stop = []
    signal.signal(signal.SIGTERM, lambda *_: stop.append("SIGTERM"))
    signal.signal(signal.SIGINT, lambda *_: stop.append("SIGINT"))
    node = rclpy.create_node("rclpy_path_pub")
    pub = node.create_publisher(Path, o.topic, bench_qos(o.depth))
    print(f"rclpy_path_pub: {o.poses} poses on {o.topic}, waiting for a subscription", flush=True)

    deadline = time.monotonic() + o.wait_s
    while pub.get_subscription_count() < 1:
        if time.monotonic() > deadline or stop:
            print("rclpy_path_pub: no subscription matched; giving up", flush=True)
            node.destroy_node()
            rclpy.shutdown()
            return 3
        time.sleep(0.02)
    time.sleep(o.settle_s)

    msg = make_path(o.poses)
    total = o.warmup + o.count
    period = 1.0 / o.rate
    start = time.perf_counter()
    sent = 0
    for seq in range(total):
        if stop:
            break
        if not o.flood:
            delay = start + seq * period - time.perf_counter()
            if delay > 0:
                time.sleep(delay)
        msg.header.frame_id = str(seq)
        now = time.time_ns()
        msg.header.stamp.sec = now // 1_000_000_000
        msg.header.stamp.nanosec = now % 1_000_000_000
        pub.publish(msg)
        sent += 1
    secs = time.perf_counter() - start
    print(f"path_pub: done sent={sent} seconds={secs:.6f} would_block=0 failed=0", flush=True)

    deadline = time.monotonic() + o.linger_s
    while not stop and time.monotonic() < deadline:
        time.sleep(0.05)
    node.destroy_node()
    rclpy.shutdown()
    return 0


if __name__ == "__main__":
    sys.exit(main())
