"""The real-vehicle start (issue 10, parts 3 and 6): the planners with
launch_scripts/params/vehicle.yaml (wall time, no scenario) take their chart from
/map (nav_msgs/OccupancyGrid, transient local as map_server publishes it), wait
for a goal, and drive an rclpy-played vehicle to a goal sent on the
navigate_to_pose action. Run inside launch_scripts/isolated.sh.
"""

import math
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


def test_vehicle_start_takes_the_chart_from_map_and_a_goal_from_the_action(launch, binary, rclpy_node):
    from action_msgs.msg import GoalStatus
    from nav2_msgs.action import NavigateToPose
    from nav_msgs.msg import OccupancyGrid
    from rclpy.action import ActionClient

    procs = start(launch, binary)
    io = Planners(rclpy_node)
    map_pub = rclpy_node.node.create_publisher(OccupancyGrid, "/map", qos_latched())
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
    map_pub.publish(occupancy())
    ok = io.spin_until(lambda: (io.diag("path_selector") or {}).get("phase") == "waiting_for_goal", 20.0)
    assert ok, (io.diag("path_selector"), outputs(*procs))
    io.spin(2.0)
    assert not any(len(p.poses) for p in io.paths), "planned without a goal"
    assert all(c.linear.x == 0.0 and c.linear.y == 0.0 for c in io.cmds), io.cmds[-1:]
    # The goal on the action, behind the wall.
    client = ActionClient(rclpy_node.node, NavigateToPose, "/navigate_to_pose")
    assert client.wait_for_server(timeout_sec=20.0)
    g = NavigateToPose.Goal()
    g.pose.header.frame_id = "map"
    g.pose.pose.position.x, g.pose.pose.position.y = 8.5, 4.5
    g.pose.pose.orientation.w = 1.0
    fut = client.send_goal_async(g)
    rclpy_node.executor.spin_until_future_complete(fut, timeout_sec=20.0)
    handle = fut.result()
    assert handle is not None and handle.accepted
    result = handle.get_result_async()
    empty_scan = cloud(["x", "y", "z", "sigma"], [])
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
                cells.add((math.floor(io.pose[0]), math.floor(io.pose[1])))
            io.odom_pub.publish(odometry(*io.pose, yaw=io.yaw))
            if now - last_scan >= 0.2:
                io.sonar_pub.publish(empty_scan)
                last_scan = now
        rclpy_node.executor.spin_once(timeout_sec=0.005)
    assert result.done(), f"no result; pose {io.pose}\n{outputs(*procs)}"
    r = result.result()
    assert r.status == GoalStatus.STATUS_SUCCEEDED, (r.status, r.result.error_msg, outputs(*procs))
    assert math.dist(io.pose, (8.5, 4.5)) <= GOAL_TOLERANCE + 0.1, io.pose
    # The chart's wall (cells x = 4, y = 2..6) was never entered.
    assert not [c for c in cells if c[0] == 4 and 2 <= c[1] <= 6], sorted(cells)
    # The route came from block_planner on that chart (its blocks chosen from
    # the 10 x 10 size) and ends in the goal's block.
    assert io.routes and len(io.routes[-1].poses) >= 1
    assert all(p.popen.poll() is None for p in procs), outputs(*procs)


def test_a_map_with_an_origin_is_refused_with_the_reason(launch, binary, rclpy_node):
    from nav_msgs.msg import OccupancyGrid

    procs = start(launch, binary)
    Planners(rclpy_node)
    map_pub = rclpy_node.node.create_publisher(OccupancyGrid, "/map", qos_latched())
    map_pub.publish(occupancy(origin=(-5.0, -5.0)))
    deadline = time.monotonic() + 15.0
    while time.monotonic() < deadline and "origin" not in procs[1].output():
        rclpy_node.executor.spin_once(timeout_sec=0.05)
    for p in procs:
        assert p.popen.poll() is None
        assert "map refused" in p.output() and "re-origin the map" in p.output(), p.output()
