"""ros2 launch file for the hgq suite: the same binaries and params file as sim.sh.

    ros2 launch launch_scripts/hgq.launch.py [scenario:=FILE] [rtf:=5.0] [sim:=false]
                                             [namespace:=/auv1] [clock:=false]

namespace puts every node under it (`-r __ns:=`), as sim.sh --namespace does;
clock:=false makes auv_sim follow the /clock already published (sim.sh --no-clock).

Starts auv_sim and obstacle_sensor (unless sim:=false, for a real driver) and
block_planner and path_selector, each as an ExecuteProcess of the release binary in
$HGQ_TARGET_DIR / $CARGO_TARGET_DIR / ./target, with
`--ros-args --params-file launch_scripts/params/default.yaml -p scenario:=...
-p use_sim_time:=...`. Build first: `cargo build --release --bins`.
Progress and verdict: run target/release/hgq_monitor beside it.
"""

import os

from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument, ExecuteProcess
from launch.conditions import IfCondition
from launch.substitutions import LaunchConfiguration

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
TARGET = os.environ.get("HGQ_TARGET_DIR") or os.environ.get("CARGO_TARGET_DIR") or os.path.join(ROOT, "target")
BIN = os.path.join(TARGET, "release")
PARAMS = os.path.join(ROOT, "launch_scripts", "params", "default.yaml")


def node(name, extra=(), condition=None):
    cmd = [
        os.path.join(BIN, name), "--ros-args", "--params-file", PARAMS,
        "-p", ["scenario:=", LaunchConfiguration("scenario")],
        "-p", ["use_sim_time:=", LaunchConfiguration("sim")],
        "-r", ["__ns:=", LaunchConfiguration("namespace")],
        *extra,
    ]
    return ExecuteProcess(cmd=cmd, name=name, output="screen", condition=condition)


def generate_launch_description():
    sim = IfCondition(LaunchConfiguration("sim"))
    return LaunchDescription([
        DeclareLaunchArgument("scenario", default_value=os.path.join(ROOT, "launch_scripts", "scenarios", "paper_2d.yaml"),
                              description="scenario YAML (absolute path)"),
        DeclareLaunchArgument("rtf", default_value="1.0", description="auv_sim real-time factor"),
        DeclareLaunchArgument("sim", default_value="true",
                              description="start auv_sim + obstacle_sensor and use sim time"),
        DeclareLaunchArgument("namespace", default_value="/", description="the vehicle's namespace"),
        DeclareLaunchArgument("clock", default_value="true",
                              description="auv_sim publishes /clock (false: follow the one published)"),
        node("auv_sim", ["-p", ["real_time_factor:=", LaunchConfiguration("rtf")],
                         "-p", ["publish_clock:=", LaunchConfiguration("clock")]], condition=sim),
        node("obstacle_sensor", condition=sim),
        node("block_planner"),
        node("path_selector"),
    ])
