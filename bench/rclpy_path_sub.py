#!/usr/bin/env python3
"""DDS benchmark subscriber on rclpy: the counterpart of
crates/hgq_node/examples/path_sub.rs (same flags, same JSON).

Subscribes to nav_msgs/Path on ``--topic`` (reliable, volatile, keep last
``--depth``) and records for every message its sequence number
(``header.frame_id``), its receive time (``time.time_ns()`` first thing in the
callback, i.e. after rclpy deserialised it) and receive - stamp. With
``--raw`` the subscription is ``raw=True``: the callback gets the CDR bytes
and reads only stamp and frame_id from them (see ``parse_raw``), so the figure
is the DDS path without rclpy's Python message conversion (which takes about
0.1 s for 1000 poses on a busy 2-core machine). Prints
``path_sub: ready`` once the subscription exists. Stops when all ``--expect``
messages arrived, ``--idle-s`` after the last message, or after
``--timeout-s``, and writes ``{"received", "unique", "bad", "seq", "recv_ns",
"lat_ns"}`` as JSON to ``--out``.
"""

import argparse
import json
import signal
import struct
import sys
import time

import rclpy
from nav_msgs.msg import Path
from rclpy.executors import SingleThreadedExecutor
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy


def parse_args(argv):
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--topic", default="/bench/path")
    p.add_argument("--expect", type=int, required=True)
    p.add_argument("--depth", type=int, default=10)
    p.add_argument("--idle-s", type=float, default=5.0)
    p.add_argument("--timeout-s", type=float, default=120.0)
    p.add_argument("--out", required=True)
    p.add_argument("--raw", action="store_true",
                   help="take serialized messages; read only stamp and frame_id")
    return p.parse_args(argv)


def parse_raw(data):
    """(stamp_ns, frame_id) from a serialized nav_msgs/Path (XCDR1/CDR).

    Layout: 4-byte encapsulation header (byte 1: 0x01 little, 0x00 big
    endian), then header.stamp as int32 sec, uint32 nanosec at offsets 4 and
    8, then header.frame_id as uint32 length (with the NUL) and the bytes.
    """
    order = "<" if data[1] & 1 else ">"
    sec, nanosec, n = struct.unpack_from(order + "iII", data, 4)
    frame_id = bytes(data[16:16 + n - 1]).decode()
    return sec * 1_000_000_000 + nanosec, frame_id


def main(argv=None):
    o = parse_args(argv)
    rclpy.init()
    stop = []
    signal.signal(signal.SIGTERM, lambda *_: stop.append("SIGTERM"))
    signal.signal(signal.SIGINT, lambda *_: stop.append("SIGINT"))
    node = rclpy.create_node("rclpy_path_sub")
    seqs, recv, lat = [], [], []
    unique = set()
    bad = [0]

    def on_path(msg):
        now = time.time_ns()
        try:
            if o.raw:
                stamp, frame_id = parse_raw(msg)
            else:
                frame_id = msg.header.frame_id
                stamp = msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec
            seq = int(frame_id)
        except (ValueError, struct.error, UnicodeDecodeError):
            bad[0] += 1
            return
        seqs.append(seq)
        recv.append(now)
        lat.append(now - stamp)
        unique.add(seq)

    qos = QoSProfile(
        reliability=ReliabilityPolicy.RELIABLE,
        durability=DurabilityPolicy.VOLATILE,
        history=HistoryPolicy.KEEP_LAST,
        depth=o.depth,
    )
    sub = node.create_subscription(Path, o.topic, on_path, qos, raw=o.raw)
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    print(f"path_sub: ready on {o.topic}", flush=True)

    deadline = time.monotonic() + o.timeout_s
    last_count, last_change = 0, time.monotonic()
    while not stop and len(unique) < o.expect and time.monotonic() < deadline:
        executor.spin_once(timeout_sec=0.1)
        if len(seqs) != last_count:
            last_count, last_change = len(seqs), time.monotonic()
        elif seqs and time.monotonic() - last_change > o.idle_s:
            break

    with open(o.out, "w") as f:
        json.dump(
            {"received": len(seqs), "unique": len(unique), "bad": bad[0],
             "seq": seqs, "recv_ns": recv, "lat_ns": lat},
            f,
        )
    print(f"path_sub: done received={len(seqs)} unique={len(unique)}", flush=True)
    node.destroy_subscription(sub)
    executor.shutdown(timeout_sec=1.0)
    node.destroy_node()
    rclpy.shutdown()
    return 0


if __name__ == "__main__":
    sys.exit(main())
