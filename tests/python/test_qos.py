"""QoS as ROS practice has it (issue 10, part 7): every topic of the suite that is
not sensor-rate or /clock reaches an rclpy subscriber made with rclpy's default
QoS (reliable, volatile, keep last 10), the way `ros2 topic echo` and RViz
subscribe. /sonar/detections (SensorDataQoS) and /clock (best effort, as rclcpp's
ClockQoS) are the exceptions, and they reach a best-effort reader.
Run inside launch_scripts/isolated.sh.
"""

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
import suite_lib as sl  # noqa: E402
from test_suite import outputs  # noqa: E402

SMALL_2D = sl.TEST_SCENARIOS / "small_2d.yaml"

# topic -> message type, subscribed with rclpy's default QoS (depth 10).
DEFAULT_QOS = {
    "/auv/cmd_vel": ("geometry_msgs.msg", "Twist"),
    "/auv/odom": ("nav_msgs.msg", "Odometry"),
    "/auv/ground_truth": ("nav_msgs.msg", "Odometry"),
    "/tf": ("tf2_msgs.msg", "TFMessage"),
    "/sim/obstacles": ("visualization_msgs.msg", "MarkerArray"),
    "/sim/world_changes": ("sensor_msgs.msg", "PointCloud2"),
    "/hgq/goal": ("geometry_msgs.msg", "PoseStamped"),
    "/hgq/odom_drift": ("geometry_msgs.msg", "PoseWithCovarianceStamped"),
    "/hgq/obstacles": ("sensor_msgs.msg", "PointCloud2"),
    "/hgq/block_route": ("nav_msgs.msg", "Path"),
    "/hgq/blocks": ("visualization_msgs.msg", "MarkerArray"),
    "/hgq/path": ("nav_msgs.msg", "Path"),
    "/hgq/candidates": ("visualization_msgs.msg", "MarkerArray"),
    "/hgq/q_field": ("nav_msgs.msg", "OccupancyGrid"),
    "/hgq/estimate": ("nav_msgs.msg", "Odometry"),
    "/hgq/selector_journal": ("std_msgs.msg", "Float64MultiArray"),
    "/hgq/planner_journal": ("std_msgs.msg", "Float64MultiArray"),
    "/diagnostics": ("diagnostic_msgs.msg", "DiagnosticArray"),
}
SENSOR = {
    "/sonar/detections": ("sensor_msgs.msg", "PointCloud2"),
    "/clock": ("rosgraph_msgs.msg", "Clock"),
}


def msg_type(mod, name):
    import importlib

    return getattr(importlib.import_module(mod), name)


def test_every_topic_reaches_a_reader_with_rclpy_default_qos(launch, binary, rclpy_node):
    from geometry_msgs.msg import PoseStamped

    node = rclpy_node.node
    got = {t: 0 for t in list(DEFAULT_QOS) + list(SENSOR)}

    def counter(topic):
        def cb(_m):
            got[topic] += 1

        return cb

    # Made before the suite starts, so the volatile readers see the latched
    # topics' first samples too.
    for topic, (mod, name) in DEFAULT_QOS.items():
        node.create_subscription(msg_type(mod, name), topic, counter(topic), 10)
    edges, static = set(), set()
    from tf2_msgs.msg import TFMessage

    def tf_edges(into):
        def cb(m):
            into.update((t.header.frame_id, t.child_frame_id) for t in m.transforms)

        return cb

    node.create_subscription(TFMessage, "/tf", tf_edges(edges), 100)
    node.create_subscription(TFMessage, "/tf_static", tf_edges(static), sl.qos_latched())
    for topic, (mod, name) in SENSOR.items():
        node.create_subscription(msg_type(mod, name), topic, counter(topic), sl.qos_best_effort(5))
    goal_pub = node.create_publisher(PoseStamped, "/goal_pose", 10)  # default QoS too
    procs = {}
    for name, argv in sl.suite_commands(SMALL_2D, rtf=2.0, bins=binary("auv_sim").parent):
        procs[name] = launch(argv, name=name)
    ok = rclpy_node.spin_until(lambda: got["/hgq/path"] > 0 and got["/auv/cmd_vel"] > 5, 90.0)
    assert ok, f"{got}\n{outputs(procs)}"
    # A goal from a default-QoS publisher is taken (hgq/goal republishes it).
    before = got["/hgq/goal"]
    g = PoseStamped()
    g.header.frame_id = "map"
    g.pose.position.x, g.pose.position.y = 8.5, 1.5
    g.pose.orientation.w = 1.0
    deadline = 20.0
    while got["/hgq/goal"] == before and deadline > 0:
        goal_pub.publish(g)
        rclpy_node.spin_for(0.5)
        deadline -= 0.5
    rclpy_node.spin_for(3.0)
    missing = [t for t, n in got.items() if n == 0]
    assert not missing, f"nothing on {missing} ({got})\n{outputs(procs)}"
    # REP-105 on /tf: auv_sim sends odom -> base_link, path_selector map -> odom (its
    # drift estimate), and obstacle_sensor's mount is on /tf_static.
    assert {("odom", "base_link"), ("map", "odom")} <= edges, edges
    assert ("base_link", "sonar_link") in static, static
