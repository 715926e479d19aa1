"""The real-vehicle start and the driver swap (issue 10, parts 3, 5 and 6): the
planners with launch_scripts/params/vehicle.yaml (wall time, no scenario) take their
chart from /map (nav_msgs/OccupancyGrid, transient local as map_server publishes
it), wait for a goal, and drive an rclpy-played vehicle to a goal sent on the
navigate_to_pose action, with its sonar mounted 0.4 m forward in its own frame
(`sonar_link`, on /tf_static). Run inside launch_scripts/isolated.sh.
"""

import math
import re
import signal
import struct
import subprocess
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from test_planners import (  # noqa: E402
    GOAL_TOLERANCE,
    ROOT,
    Planners,
    cloud,
    odometry,
    outputs,
    qos_latched,
)

VEHICLE = ROOT / "launch_scripts" / "params" / "vehicle.yaml"
# The chart's cell (0, 0) corner sits at (-3, -2) in map, as map_server maps often
# start below zero: every map-frame position below is the chart's shifted by it.
ORIGIN = (-3.0, -2.0)


def m(x, y):
    """A chart position (from cell (0, 0)'s corner) in the map frame."""
    return (x + ORIGIN[0], y + ORIGIN[1])


def occupancy(width=10, height=10, res=1.0, wall=True, origin=(0.0, 0.0), data=None):
    """small_2d as an occupancy grid: a wall x 4..5, y 2..7 (100), an unknown
    strip (-1) along y = 9, free (0) elsewhere."""
    from nav_msgs.msg import OccupancyGrid

    m = OccupancyGrid()
    m.header.frame_id = "map"
    m.info.width, m.info.height, m.info.resolution = width, height, float(res)
    m.info.origin.position.x, m.info.origin.position.y = origin
    m.info.origin.orientation.w = 1.0
    if data is None:
        data = [0] * (width * height)
        if wall:
            for y in range(2, 7):
                data[y * width + 4] = 100
        for x in range(width):
            data[(height - 1) * width + x] = -1
    m.data = data
    return m


def start(launch, binary, extra=()):
    procs = []
    for name in ("block_planner", "path_selector"):
        procs.append(
            launch(
                [binary(name), "--ros-args", "--params-file", str(VEHICLE), *extra],
                name=name,
            )
        )
    return procs


def test_vehicle_start_takes_the_chart_from_map_and_a_goal_from_the_action(launch, binary, rclpy_node,
                                                                         tmp_path):
    """... and the run, recorded by hgq_record, replays bit for bit (hgq replay
    --check with vehicle.yaml): the charts from /map, the action's goal and its
    feedback, on wall time."""
    from action_msgs.msg import GoalStatus
    from nav2_msgs.action import NavigateToPose
    from nav_msgs.msg import OccupancyGrid
    from rclpy.action import ActionClient

    from geometry_msgs.msg import TransformStamped
    from sensor_msgs.msg import PointCloud2
    from tf2_msgs.msg import TFMessage

    bag = tmp_path / "vehicle.mcap"
    recorder = launch([binary("hgq_record"), "-o", str(bag)], name="hgq_record")
    rclpy_node.spin_for(1.0)  # its readers discovered before the planners write
    procs = start(launch, binary)
    io = Planners(rclpy_node)
    map_pub = rclpy_node.node.create_publisher(OccupancyGrid, "/map", qos_latched())
    # The driver's sonar: 0.4 m forward of base_link, its mount on /tf_static.
    tf_pub = rclpy_node.node.create_publisher(TFMessage, "/tf_static", qos_latched())
    mount = TransformStamped()
    mount.header.frame_id, mount.child_frame_id = "base_link", "sonar_link"
    mount.transform.translation.x = 0.4
    mount.transform.rotation.w = 1.0
    tf_pub.publish(TFMessage(transforms=[mount]))
    sonar_pub = rclpy_node.node.create_publisher(PointCloud2, "/sonar/detections", 5)
    obstacles = []
    rclpy_node.node.create_subscription(PointCloud2, "/hgq/obstacles", obstacles.append, qos_latched())
    # Before any chart: the planners wait, and say so.
    io.spin(3.0)
    assert all(p.popen.poll() is None for p in procs), outputs(*procs)
    assert not io.paths and not io.routes
    assert "waiting for the chart on /map" in procs[1].output(), outputs(*procs)
    # A malformed grid is refused with one clear error; the planners go on waiting.
    map_pub.publish(occupancy(data=[0] * 7))
    io.spin(2.0)
    for p in procs:
        assert "map refused" in p.output() and "7 values for 10 x 10" in p.output(), outputs(*procs)
    # A good chart: odometry comes in, but with no goal nothing is planned and the
    # commands are zero.
    map_pub.publish(occupancy(origin=ORIGIN))
    io.pose = list(m(1.5, 1.5))
    ok = io.spin_until(lambda: (io.diag("path_selector") or {}).get("phase") == "waiting_for_goal", 20.0)
    assert ok, (io.diag("path_selector"), outputs(*procs))
    io.spin(2.0)
    assert not any(len(p.poses) for p in io.paths), "planned without a goal"
    assert all(c.linear.x == 0.0 and c.linear.y == 0.0 for c in io.cmds), io.cmds[-1:]
    # A new rock the sonar sees 2.8 m ahead of itself, from the start (1.5, 1.5),
    # heading east: 3.2 m ahead of base_link, at (4.7, 1.5) on the chart (a
    # planner that took the scan in base_link would put it at (4.3, 1.5)), so at
    # m(4.7, 1.5) in map.
    rock = cloud(["x", "y", "z", "sigma"], [(2.8, 0.0, 0.0, 0.05)], frame="sonar_link")
    for _ in range(6):
        sonar_pub.publish(rock)
        io.spin(0.25)

    def rock_seen():
        for msg in obstacles[::-1]:
            for x, y, _z, _s, _h in struct.iter_unpack("<5f", bytes(msg.data)):
                cx, cy = x - ORIGIN[0], y - ORIGIN[1]
                if abs(cy - 1.5) < 0.3 and 4.0 <= cx <= 5.0:
                    return cx
        return None

    assert io.spin_until(lambda: rock_seen() is not None, 10.0), (obstacles[-1:], outputs(*procs))
    assert abs(rock_seen() - 4.7) <= 0.15, rock_seen()
    # The goal on the action, behind the wall.
    client = ActionClient(rclpy_node.node, NavigateToPose, "/navigate_to_pose")
    assert client.wait_for_server(timeout_sec=20.0)
    g = NavigateToPose.Goal()
    g.pose.header.frame_id = "map"
    g.pose.pose.position.x, g.pose.pose.position.y = m(8.5, 4.5)
    g.pose.pose.orientation.w = 1.0
    fut = client.send_goal_async(g)
    rclpy_node.executor.spin_until_future_complete(fut, timeout_sec=20.0)
    handle = fut.result()
    assert handle is not None and handle.accepted
    result = handle.get_result_async()
    empty_scan = cloud(["x", "y", "z", "sigma"], [], frame="sonar_link")
    dt, next_t, last_scan = 0.05, time.monotonic(), 0.0
    deadline = time.monotonic() + 90.0
    cells = set()
    while time.monotonic() < deadline and not result.done():
        now = time.monotonic()
        if now >= next_t:
            next_t += dt
            if io.cmds:
                c = io.cmds[-1]
                cy, sy = math.cos(io.yaw), math.sin(io.yaw)
                io.pose[0] += (cy * c.linear.x - sy * c.linear.y) * dt
                io.pose[1] += (sy * c.linear.x + cy * c.linear.y) * dt
                io.yaw += c.angular.z * dt
                cells.add((math.floor(io.pose[0] - ORIGIN[0]), math.floor(io.pose[1] - ORIGIN[1])))
            io.odom_pub.publish(odometry(*io.pose, yaw=io.yaw))
            if now - last_scan >= 0.2:
                sonar_pub.publish(empty_scan)
                last_scan = now
        rclpy_node.executor.spin_once(timeout_sec=0.005)
    assert result.done(), f"no result; pose {io.pose}\n{outputs(*procs)}"
    r = result.result()
    assert r.status == GoalStatus.STATUS_SUCCEEDED, (r.status, r.result.error_msg, outputs(*procs))
    assert math.dist(io.pose, m(8.5, 4.5)) <= GOAL_TOLERANCE + 0.1, io.pose
    # Everything published is in map: the followed path ends at the goal there.
    last = io.paths[-1].poses[-1].pose.position
    assert math.dist((last.x, last.y), m(8.5, 4.5)) <= GOAL_TOLERANCE, (last.x, last.y)
    # The chart's wall (cells x = 4, y = 2..6) and the new rock (4, 1) were never
    # entered, and no scan was refused for its frame.
    assert not [c for c in cells if c[0] == 4 and 1 <= c[1] <= 6], sorted(cells)
    for p in procs:
        assert "no /tf_static transform" not in p.output(), p.output()[-2000:]
    # The route came from block_planner on that chart (its blocks chosen from
    # the 10 x 10 size) and ends in the goal's block.
    assert io.routes and len(io.routes[-1].poses) >= 1
    assert all(p.popen.poll() is None for p in procs), outputs(*procs)
    # The recording replays identical through the cores, from the first chart.
    recorder.popen.send_signal(signal.SIGINT)
    assert recorder.popen.wait(timeout=30) == 0, recorder.output()
    r = subprocess.run([str(binary("hgq")), "replay", str(bag), "--check", "--params", str(VEHICLE)],
                       capture_output=True, text=True, timeout=120, cwd=ROOT)
    assert r.returncode == 0, r.stdout + r.stderr
    assert "replay: identical (block routes, obstacles; paths, commands, switches)" in r.stdout, r.stdout
    for who, what in (("block_planner", "updates"), ("path_selector", "ticks")):
        f = re.search(who + r" journal: (\d+) of (\d+) " + what + " followed", r.stdout)
        assert f and f.group(1) == f.group(2) and int(f.group(1)) > 0, r.stdout
    assert re.search(r"/auv/cmd_vel: recorded (\d+), replayed \1|/auv/cmd_vel: recorded \d+", r.stdout)


def test_a_rotated_map_is_refused_with_the_reason(launch, binary, rclpy_node):
    from nav_msgs.msg import OccupancyGrid

    procs = start(launch, binary)
    Planners(rclpy_node)
    map_pub = rclpy_node.node.create_publisher(OccupancyGrid, "/map", qos_latched())
    grid = occupancy()
    grid.info.origin.orientation.z, grid.info.origin.orientation.w = 0.38268343, 0.92387953  # 45 deg
    map_pub.publish(grid)
    deadline = time.monotonic() + 15.0
    while time.monotonic() < deadline and "rotation" not in procs[1].output():
        rclpy_node.executor.spin_once(timeout_sec=0.05)
    for p in procs:
        assert p.popen.poll() is None
        assert "map refused" in p.output() and "no rotation" in p.output(), p.output()
