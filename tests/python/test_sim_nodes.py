"""auv_sim + obstacle_sensor against real rclpy (rmw_fastrtps_cpp).

Each test starts both nodes (release binaries) on its own domain with a small
scenario written to tmp_path: a 20 x 20 m map, the vehicle at (2.5, 10.5) facing
+x with no current and no gusts (odometry noise kept, so covariances are
non-zero), and a wall at x = 9..10, y = 8..13 straight ahead, inside the
sonar's 8 m range. real_time_factor 5 unless a test says otherwise.
Run inside launch_scripts/isolated.sh.
"""

import math
import time

import pytest

SCENARIO = """
name: sim_nodes_test
dims: 2
size: [20.0, 20.0]
resolution: 1.0
blocks: [2, 2]
start: [2.5, 10.5]
goal: [17.5, 17.5]
obstacles:
  - box: {min: [9.0, 8.0], max: [10.0, 13.0]}
vehicle: {current: [0.0, 0.0], gust_sigma: 0.0, thrust_gain_walk_sigma: 0.0, heading_bias_walk_sigma: 0.0}
sonar: {miss_prob: 0.0}
"""

START = (2.5, 10.5)
RTF = 5.0


def qos_best_effort(depth=5):
    from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy

    return QoSProfile(depth=depth, history=HistoryPolicy.KEEP_LAST, reliability=ReliabilityPolicy.BEST_EFFORT)


def qos_reliable(depth=10):
    from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy

    return QoSProfile(depth=depth, history=HistoryPolicy.KEEP_LAST, reliability=ReliabilityPolicy.RELIABLE)


def qos_latched():
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

    return QoSProfile(depth=1, history=HistoryPolicy.KEEP_LAST, reliability=ReliabilityPolicy.RELIABLE,
                      durability=DurabilityPolicy.TRANSIENT_LOCAL)


@pytest.fixture
def scenario(tmp_path):
    p = tmp_path / "scenario.yaml"
    p.write_text(SCENARIO)
    return p


@pytest.fixture
def sim(launch, binary, scenario):
    """Starts auv_sim and obstacle_sensor; returns (auv_sim, obstacle_sensor)."""

    def start(rtf=RTF, auv_params=()):
        common = ["-p", f"scenario:={scenario}", "-p", "use_sim_time:=true"]
        auv = launch([binary("auv_sim"), "--ros-args", *common, "-p", f"real_time_factor:={rtf}",
                      *sum((["-p", p] for p in auv_params), [])], name="auv_sim")
        obs = launch([binary("obstacle_sensor"), "--ros-args", *common], name="obstacle_sensor")
        return auv, obs

    return start


def collect(rclpy_node, msg_type, topic, qos):
    got = []
    rclpy_node.node.create_subscription(msg_type, topic, got.append, qos)
    return got


def wait_msgs(rclpy_node, got, n=1, timeout=15.0, procs=()):
    ok = rclpy_node.spin_until(lambda: len(got) >= n, timeout=timeout)
    assert ok, "no message within %.0fs\n%s" % (timeout, "\n".join(p.output() for p in procs))


def alive(*procs):
    for p in procs:
        assert p.popen.poll() is None, f"process died ({p.popen.returncode}):\n{p.output()}"


def cmd_publisher(rclpy_node):
    from geometry_msgs.msg import Twist

    pub = rclpy_node.node.create_publisher(Twist, "/auv/cmd_vel", qos_reliable(1))
    assert rclpy_node.spin_until(lambda: pub.get_subscription_count() > 0, timeout=15.0), "auv_sim not subscribed"
    return pub


def twist(x=0.0, y=0.0, wz=0.0):
    from geometry_msgs.msg import Twist

    t = Twist()
    t.linear.x, t.linear.y, t.angular.z = float(x), float(y), float(wz)
    return t


def send_for(rclpy_node, pub, msg, seconds, hz=20.0):
    deadline = time.monotonic() + seconds
    while time.monotonic() < deadline:
        pub.publish(msg)
        rclpy_node.spin_for(1.0 / hz)


def diag_values(msgs, name):
    for m in reversed(msgs):
        for s in m.status:
            if s.name == name:
                return {kv.key: kv.value for kv in s.values}
    return None


def test_odometry_reaches_a_reliable_reader(sim, rclpy_node):
    """rclpy's and RViz's default reader is reliable: a best-effort publisher would
    give it nothing."""
    from nav_msgs.msg import Odometry

    auv, obs = sim()
    odom = collect(rclpy_node, Odometry, "/auv/odom", qos_reliable(5))
    wait_msgs(rclpy_node, odom, 3, procs=[auv])
    assert odom[-1].child_frame_id == "base_link"


def test_odometry_frames_covariance_ground_truth_and_tf(sim, rclpy_node):
    from nav_msgs.msg import Odometry

    auv, obs = sim()
    odom = collect(rclpy_node, Odometry, "/auv/odom", qos_best_effort())
    truth = collect(rclpy_node, Odometry, "/auv/ground_truth", qos_best_effort())
    wait_msgs(rclpy_node, odom, 3, procs=[auv])
    wait_msgs(rclpy_node, truth, 3, procs=[auv])
    o = odom[-1]
    assert (o.header.frame_id, o.child_frame_id) == ("odom", "base_link")
    cov = list(o.pose.covariance)
    assert cov[0] > 0 and cov[7] > 0 and cov[35] > 0, cov
    assert list(o.twist.covariance)[0] > 0
    assert abs(o.pose.pose.position.x - START[0]) < 0.5 and abs(o.pose.pose.position.y - START[1]) < 0.5
    g = truth[-1]
    assert (g.header.frame_id, g.child_frame_id) == ("map", "base_link")
    assert abs(g.pose.pose.position.x - START[0]) < 1e-6 and abs(g.pose.pose.position.y - START[1]) < 1e-6
    assert g.header.stamp.sec < 1000, "stamps are sim time from 0"
    # tf2_msgs has no PyPI wheel in tests/requirements.txt: check /tf is offered with
    # its type (the frames are unit-tested in crates/auv_sim/src/convert.rs).
    topics = dict(rclpy_node.node.get_topic_names_and_types())
    assert topics.get("/tf") == ["tf2_msgs/msg/TFMessage"], topics
    # (ros2-client's spinner also announces a /clock reader typed builtin_interfaces/msg/Time.)
    assert "rosgraph_msgs/msg/Clock" in topics.get("/clock", []), topics
    alive(auv, obs)


def test_cmd_vel_moves_forward_then_stops_after_timeout(sim, rclpy_node):
    from nav_msgs.msg import Odometry

    auv, obs = sim()
    truth = collect(rclpy_node, Odometry, "/auv/ground_truth", qos_best_effort())
    wait_msgs(rclpy_node, truth, 1, procs=[auv])
    pub = cmd_publisher(rclpy_node)
    x0 = truth[-1].pose.pose.position.x
    send_for(rclpy_node, pub, twist(x=0.8), 0.6)  # ~3 s of sim time
    moving = truth[-1]
    assert moving.twist.twist.linear.x > 0.3, moving.twist.twist
    # Silence: after cmd_timeout_s (0.5 sim s) the command is zeroed; the first-order
    # lag (1 s) brings the vehicle to rest within a few sim seconds (~1 wall s).
    rclpy_node.spin_for(2.0)
    a = truth[-1]
    rclpy_node.spin_for(1.0)
    b = truth[-1]
    assert a.pose.pose.position.x - x0 > 0.8, (x0, a.pose.pose.position)
    assert abs(a.pose.pose.position.y - START[1]) < 0.1, "forward is +x at yaw 0"
    assert abs(b.twist.twist.linear.x) < 0.02, b.twist.twist
    assert abs(b.pose.pose.position.x - a.pose.pose.position.x) < 0.05
    alive(auv, obs)


def test_clock_runs_faster_than_wall_time_with_rtf_5(sim, rclpy_node):
    from rosgraph_msgs.msg import Clock

    auv, obs = sim(rtf=5.0)
    clock = []
    rclpy_node.node.create_subscription(
        Clock, "/clock", lambda m: clock.append((time.monotonic(), m.clock.sec + m.clock.nanosec * 1e-9)),
        qos_best_effort(1))
    wait_msgs(rclpy_node, clock, 5, procs=[auv])
    w0, s0 = clock[-1]
    rclpy_node.spin_for(3.0)
    w1, s1 = clock[-1]
    ratio = (s1 - s0) / (w1 - w0)
    print(f"sim/wall = {ratio:.2f}")
    assert 3.5 < ratio < 5.5, ratio
    alive(auv, obs)


def test_sonar_sees_the_wall_ahead_in_its_off_centre_frame(sim, rclpy_node):
    import struct

    from sensor_msgs.msg import PointCloud2

    auv, obs = sim()
    clouds = collect(rclpy_node, PointCloud2, "/sonar/detections", qos_best_effort())
    wait_msgs(rclpy_node, clouds, 3, procs=[auv, obs])
    c = clouds[-1]
    # In the sonar's own frame, mounted 0.4 m forward; its transform is on /tf_static.
    assert c.header.frame_id == "sonar_link"
    topics = dict(rclpy_node.node.get_topic_names_and_types())
    assert topics.get("/tf_static") == ["tf2_msgs/msg/TFMessage"], topics
    assert [f.name for f in c.fields] == ["x", "y", "z", "sigma"]
    assert all(f.datatype == 7 for f in c.fields), "FLOAT32"
    assert [f.offset for f in c.fields] == [0, 4, 8, 12] and c.point_step == 16 and not c.is_bigendian

    def rows(m):
        data = bytes(m.data)
        return [struct.unpack_from("<4f", data, i * m.point_step) for i in range(m.width * m.height)]

    pts = [p for m in clouds[-3:] for p in rows(m)]
    # The wall's near face is 6.5 m ahead of base_link (x = 9 - 2.5), 6.1 m of the
    # sonar, across y = -2.5..2.5.
    near = [p for p in pts if 5.2 < p[0] < 7.6 and abs(p[1]) < 3.0 and p[3] > 0]
    assert near, pts
    alive(auv, obs)


def test_spawned_obstacle_reaches_late_joiners_and_bad_spawns_are_refused(sim, rclpy_node):
    from geometry_msgs.msg import PointStamped
    from visualization_msgs.msg import Marker, MarkerArray

    auv, obs = sim()
    first = collect(rclpy_node, MarkerArray, "/sim/obstacles", qos_latched())
    wait_msgs(rclpy_node, first, 1, procs=[obs])
    n0 = len(first[-1].markers[0].points)
    assert first[-1].markers[0].type == Marker.CUBE_LIST and n0 == 5  # the 1 x 5 wall

    pub = rclpy_node.node.create_publisher(PointStamped, "/sim/spawn_obstacle", qos_reliable())
    assert rclpy_node.spin_until(lambda: pub.get_subscription_count() >= 2, timeout=15.0)

    def spawn(x, y):
        m = PointStamped()
        m.header.frame_id = "map"
        m.point.x, m.point.y = x, y
        pub.publish(m)

    spawn(float("nan"), 3.0)
    spawn(25.0, 3.0)
    spawn(15.5, 3.5)
    assert rclpy_node.spin_until(lambda: len(first[-1].markers[0].points) > n0, timeout=10.0), obs.output()
    # A subscriber that joins now still gets the current obstacles (transient local).
    late = collect(rclpy_node, MarkerArray, "/sim/obstacles", qos_latched())
    wait_msgs(rclpy_node, late, 1, procs=[obs])
    pts = {(round(p.x, 2), round(p.y, 2)) for p in late[-1].markers[0].points}
    assert (15.5, 3.5) in pts, pts
    assert len(pts) == n0 + 1
    assert obs.wait_for_output("refusing spawn: spawn point has a non-finite", 5.0), obs.output()
    assert "outside the map" in obs.output()
    assert auv.wait_for_output("spawned obstacle at (15.50, 3.50", 5.0), auv.output()
    alive(auv, obs)


def test_nan_cmd_vel_is_ignored_and_nodes_keep_running(sim, rclpy_node):
    from diagnostic_msgs.msg import DiagnosticArray
    from nav_msgs.msg import Odometry

    auv, obs = sim()
    truth = collect(rclpy_node, Odometry, "/auv/ground_truth", qos_best_effort())
    diags = collect(rclpy_node, DiagnosticArray, "/diagnostics", qos_reliable())
    wait_msgs(rclpy_node, truth, 1, procs=[auv])
    pub = cmd_publisher(rclpy_node)
    send_for(rclpy_node, pub, twist(x=float("nan")), 0.5)
    send_for(rclpy_node, pub, twist(x=0.2, wz=float("inf")), 0.3)
    n = len(truth)
    rclpy_node.spin_for(1.5)
    assert len(truth) > n, "odometry still flows"
    assert abs(truth[-1].pose.pose.position.x - START[0]) < 0.05, "bad commands did not move it"
    out = auv.output()
    assert out.count("ignoring /auv/cmd_vel with a non-finite component") == 1, out
    assert rclpy_node.spin_until(lambda: int((diag_values(diags, "auv_sim") or {}).get("bad_commands", 0)) > 0, 5.0)
    # A valid command after the bad ones still works.
    send_for(rclpy_node, pub, twist(x=0.8), 0.6)
    assert truth[-1].twist.twist.linear.x > 0.3
    alive(auv, obs)


def test_collision_is_counted_in_diagnostics(sim, rclpy_node):
    from diagnostic_msgs.msg import DiagnosticArray
    from nav_msgs.msg import Odometry

    auv, obs = sim()
    truth = collect(rclpy_node, Odometry, "/auv/ground_truth", qos_best_effort())
    diags = collect(rclpy_node, DiagnosticArray, "/diagnostics", qos_reliable())
    wait_msgs(rclpy_node, truth, 1, procs=[auv])
    v = rclpy_node.spin_until(lambda: diag_values(diags, "auv_sim"), timeout=5.0)
    assert v and v["collisions"] == "0" and float(v["min_clearance_m"]) == pytest.approx(6.5, abs=0.01), v
    pub = cmd_publisher(rclpy_node)
    # 1 m/s toward the wall 6.5 m ahead (radius 0.3): contact after ~7 sim s (~1.5 wall s).
    send_for(rclpy_node, pub, twist(x=1.0), 3.0)
    ok = rclpy_node.spin_until(lambda: int((diag_values(diags, "auv_sim") or {}).get("collisions", 0)) >= 1, 5.0)
    assert ok, auv.output()
    v = diag_values(diags, "auv_sim")
    assert float(v["min_clearance_m"]) <= 0.3
    assert "COLLISION #1" in auv.output()
    assert math.isfinite(truth[-1].pose.pose.position.x)
    alive(auv, obs)


def test_sigterm_stops_both_nodes_cleanly(sim, rclpy_node):
    import signal

    from nav_msgs.msg import Odometry

    auv, obs = sim()
    truth = collect(rclpy_node, Odometry, "/auv/ground_truth", qos_best_effort())
    wait_msgs(rclpy_node, truth, 1, procs=[auv])
    for p in (auv, obs):
        p.signal(signal.SIGTERM)
    assert auv.wait(5) == 0 and obs.wait(5) == 0, auv.output() + obs.output()
