#!/usr/bin/env python3
"""Print the first /hgq/path the suite publishes and exit 0; exit 1 after a timeout.

    python3 /hgq/docker/echo_path.py [--timeout S] [--topic /hgq/path]

rclpy from the image's venv (the ros-jazzy-* wheels of tests/requirements.txt), Fast DDS.
Run it in the network namespace of the suite (`podman exec`, or compose's echo service).
The topic is reliable + transient local, so a late joiner gets the last path.
"""
import argparse
import sys
import time

import rclpy
from nav_msgs.msg import Path
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--timeout", type=float, default=60.0, help="seconds to wait (default 60)")
    ap.add_argument("--topic", default="/hgq/path")
    args = ap.parse_args()

    rclpy.init()
    node = rclpy.create_node("hgq_echo_path")
    qos = QoSProfile(depth=1, history=HistoryPolicy.KEEP_LAST, reliability=ReliabilityPolicy.RELIABLE,
                     durability=DurabilityPolicy.TRANSIENT_LOCAL)
    got = []
    node.create_subscription(Path, args.topic, got.append, qos)
    t0 = time.monotonic()
    try:
        while not got and time.monotonic() - t0 < args.timeout:
            rclpy.spin_once(node, timeout_sec=0.2)
    finally:
        node.destroy_node()
        rclpy.shutdown()
    if not got:
        print(f"echo_path: no {args.topic} within {args.timeout:g} s", file=sys.stderr)
        return 1
    m = got[0]
    print(f"{args.topic}: {len(m.poses)} poses in frame '{m.header.frame_id}', "
          f"after {time.monotonic() - t0:.1f} s")
    for ps in m.poses:
        p = ps.pose.position
        print(f"  {p.x:8.2f} {p.y:8.2f} {p.z:8.2f}")
    return 0 if m.poses else 1


if __name__ == "__main__":
    sys.exit(main())
