#!/usr/bin/env python3
"""One rclpy participant for test_discovery.py: subscribes to the suite's topics, each
with the QoS a user's tool would use (best effort for sensor data and /clock, transient
local for the latched topics, reliable otherwise), and prints one JSON line when every topic has delivered a sample or when
--timeout-s has passed: {"counts": {topic: n}, "first_s": {topic: s}, "nodes": [...],
"action_s": seconds until the navigate_to_pose server was ready, or null}.

    discovery_reader.py --timeout-s 40        (ROS_DOMAIN_ID from the environment)

Not a test by itself; run inside launch_scripts/isolated.sh like every DDS process.
"""

import argparse
import importlib
import json
import os
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
import suite_lib as sl  # noqa: E402

# topic -> (module, type, QoS: best_effort | reliable | latched)
TOPICS = {
    "/clock": ("rosgraph_msgs.msg", "Clock", "best_effort"),
    "/auv/ground_truth": ("nav_msgs.msg", "Odometry", "best_effort"),
    "/auv/odom": ("nav_msgs.msg", "Odometry", "best_effort"),
    "/sonar/detections": ("sensor_msgs.msg", "PointCloud2", "best_effort"),
    "/auv/cmd_vel": ("geometry_msgs.msg", "Twist", "reliable"),
    "/tf": ("tf2_msgs.msg", "TFMessage", "reliable"),
    "/hgq/estimate": ("nav_msgs.msg", "Odometry", "reliable"),
    "/diagnostics": ("diagnostic_msgs.msg", "DiagnosticArray", "reliable"),
    "/hgq/path": ("nav_msgs.msg", "Path", "latched"),
    "/hgq/block_route": ("nav_msgs.msg", "Path", "latched"),
    "/tf_static": ("tf2_msgs.msg", "TFMessage", "latched"),
}
QOS = {"best_effort": lambda: sl.qos_best_effort(5), "reliable": lambda: sl.qos_reliable(10),
       "latched": sl.qos_latched}


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--timeout-s", type=float, default=40.0)
    ap.add_argument("--name", default="discovery_reader")
    args = ap.parse_args()
    import rclpy
    from rclpy.executors import SingleThreadedExecutor

    rclpy.init()
    node = rclpy.create_node(args.name)
    t0 = time.monotonic()
    counts = {t: 0 for t in TOPICS}
    first = {}

    def cb(topic):
        def f(_m):
            counts[topic] += 1
            first.setdefault(topic, round(time.monotonic() - t0, 3))

        return f

    for topic, (mod, name, qos) in TOPICS.items():
        node.create_subscription(getattr(importlib.import_module(mod), name), topic, cb(topic), QOS[qos]())
    # The action path_selector serves: an rclpy client sees it only when all five of
    # its endpoints (three services, two topics) are matched.
    from nav2_msgs.action import NavigateToPose
    from rclpy.action import ActionClient

    action = ActionClient(node, NavigateToPose, "navigate_to_pose")
    action_s = None
    ex = SingleThreadedExecutor()
    ex.add_node(node)
    while time.monotonic() - t0 < args.timeout_s and not (all(counts.values()) and action_s is not None):
        ex.spin_once(timeout_sec=0.05)
        if action_s is None and action.server_is_ready():
            action_s = round(time.monotonic() - t0, 3)
    nodes = sorted(f"{ns.rstrip('/')}/{n}" for n, ns in node.get_node_names_and_namespaces())
    print(json.dumps({"counts": counts, "first_s": first, "nodes": nodes, "action_s": action_s,
                      "elapsed_s": round(time.monotonic() - t0, 3)}), flush=True)
    # No rclpy.shutdown(): under this crowd Fast DDS's participant teardown was seen to
    # hang for over 30 s after the result was out; the result is all this process owes.
    os._exit(0)


if __name__ == "__main__":
    main()
