#!/usr/bin/env python3
"""Writes crates/hgq_record/src/defs.rs: the full ros2msg definition text of every
message type the suite puts on the wire, as rosbag2 (Jazzy) builds it
(rosbag2_cpp LocalMessageDefinitionSource::get_full_text): the type's .msg text, then
for each dependency not seen yet, depth first in sorted order,
"\n" + 80 '=' + "\nMSG: pkg/Type\n" + its text.

    python3 crates/hgq_record/tools/gen_defs.py tests/.venv/share > crates/hgq_record/src/defs.rs

tests/python/test_record.py::test_definitions_match_jazzy runs it against the
.msg files of the PyPI Jazzy wheels and compares.
"""
import os
import re
import sys

TYPES = [
    "builtin_interfaces/msg/Time",
    "diagnostic_msgs/msg/DiagnosticArray",
    "geometry_msgs/msg/PointStamped",
    "geometry_msgs/msg/PoseStamped",
    "geometry_msgs/msg/PoseWithCovarianceStamped",
    "geometry_msgs/msg/Twist",
    "nav_msgs/msg/OccupancyGrid",
    "nav_msgs/msg/Odometry",
    "nav_msgs/msg/Path",
    "rcl_interfaces/msg/Log",
    "rosgraph_msgs/msg/Clock",
    "sensor_msgs/msg/PointCloud2",
    "std_msgs/msg/Float64MultiArray",
    "tf2_msgs/msg/TFMessage",
    "visualization_msgs/msg/MarkerArray",
]
PRIMITIVES = {
    "bool", "byte", "char", "float32", "float64", "int8", "uint8", "int16", "uint16",
    "int32", "uint32", "int64", "uint64", "string", "wstring",
}
SEP = "=" * 80 + "\n"
# tf2_msgs is not among the PyPI Jazzy wheels tests/.venv installs: its .msg text
# (ros2/geometry2, jazzy, tf2_msgs/msg/TFMessage.msg) when the file is missing.
FALLBACK = {("tf2_msgs", "TFMessage"): "geometry_msgs/TransformStamped[] transforms\n"}


def read(share, pkg, name):
    path = os.path.join(share, pkg, "msg", name + ".msg")
    if not os.path.exists(path) and (pkg, name) in FALLBACK:
        return FALLBACK[(pkg, name)]
    with open(os.path.join(share, pkg, "msg", name + ".msg"), encoding="utf-8") as f:
        return f.read()


def deps(text, pkg):
    out = set()
    for line in text.splitlines():
        words = line.split("#", 1)[0].split()
        if len(words) < 2:
            continue
        t = re.sub(r"(<=\d+)?(\[.*\])?$", "", words[0])
        t = re.sub(r"<=\d+$", "", t)
        if t in PRIMITIVES:
            continue
        p, n = (t.split("/")[0], t.split("/")[-1]) if "/" in t else (pkg, t)
        out.add(f"{p}/{n}")
    return out


def full_text(share, ros_type):
    pkg, _, name = ros_type.split("/")
    seen = set()
    result = []

    def rec(p, n):
        text = read(share, p, n)
        result.append(text)
        for d in sorted(deps(text, p)):
            if d not in seen:
                seen.add(d)
                result.append("\n" + SEP + "MSG: " + d + "\n")
                dp, dn = d.split("/")
                rec(dp, dn)

    rec(pkg, name)
    return "".join(result)


def main():
    share = sys.argv[1]
    print("//! Full ros2msg definition texts (rosbag2's format) of the message types the")
    print("//! suite uses, generated from ROS 2 Jazzy's .msg files by")
    print("//! `crates/hgq_record/tools/gen_defs.py tests/.venv/share`. Do not edit.")
    print()
    print("/// `(type name, full definition text)`, sorted by type name.")
    print("pub const DEFINITIONS: &[(&str, &str)] = &[")
    for t in TYPES:
        text = full_text(share, t)
        print(f"    (\n        {t!r},\n        r####\"{text}\"####,\n    ),".replace("'", '"'))
    print("];")


if __name__ == "__main__":
    main()
