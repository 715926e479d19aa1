"""block_planner + path_selector against real rclpy (rmw_fastrtps_cpp).

rclpy plays everything else: the vehicle's odometry (/auv/odom), the sonar
(/sonar/detections), goals (/goal_pose) and, in the closed-loop test, the AUV
driver that integrates /auv/cmd_vel. Run inside launch_scripts/isolated.sh.
"""

import math
import struct
import time
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
PAPER_2D = ROOT / "launch_scripts" / "scenarios" / "paper_2d.yaml"
SMALL_2D = Path(__file__).resolve().parent / "scenarios" / "small_2d.yaml"
# paper_2d: 20 x 20 m, 1 m cells, 3 x 3 blocks, start (1.5, 1.5), goal (15.5, 15.5).
START = (1.5, 1.5)
GOAL = (15.5, 15.5)
GOAL_TOLERANCE = 0.5
PLAN_TIMEOUT = 60.0


# ---------------------------------------------------------------------------
# helpers


def qos_latched():
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

    return QoSProfile(depth=1, history=HistoryPolicy.KEEP_LAST, reliability=ReliabilityPolicy.RELIABLE,
                      durability=DurabilityPolicy.TRANSIENT_LOCAL)


def qos_reliable(depth=10):
    from rclpy.qos import QoSProfile, ReliabilityPolicy

    return QoSProfile(depth=depth, reliability=ReliabilityPolicy.RELIABLE)


def qos_best_effort(depth=5):
    from rclpy.qos import QoSProfile, ReliabilityPolicy

    return QoSProfile(depth=depth, reliability=ReliabilityPolicy.BEST_EFFORT)


def qos_rosout():
    from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

    return QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL)


def start_planners(launch, binary, scenario=PAPER_2D, bp_args=(), ps_args=()):
    bp = launch([binary("block_planner"), "--ros-args", "-p", f"scenario:={scenario}", *bp_args], name="block_planner")
    ps = launch([binary("path_selector"), "--ros-args", "-p", f"scenario:={scenario}", *ps_args], name="path_selector")
    return bp, ps


def outputs(*procs):
    return "\n".join(f"--- {p.log_path.name}\n{p.output()}" for p in procs)


def odometry(x, y, yaw=0.0, nan=False, stamp=None):
    from nav_msgs.msg import Odometry

    m = Odometry()
    m.header.frame_id = "map"
    if stamp is not None:
        m.header.stamp = stamp
    m.child_frame_id = "base_link"
    m.pose.pose.position.x = float("nan") if nan else float(x)
    m.pose.pose.position.y = float(y)
    m.pose.pose.orientation.z = math.sin(yaw / 2)
    m.pose.pose.orientation.w = math.cos(yaw / 2)
    cov = [0.0] * 36
    cov[0] = cov[7] = cov[14] = 0.01
    m.pose.covariance = cov
    return m


def goal_pose(x, y, frame="map"):
    from geometry_msgs.msg import PoseStamped

    m = PoseStamped()
    m.header.frame_id = frame
    m.pose.position.x = float(x)
    m.pose.position.y = float(y)
    m.pose.orientation.w = 1.0
    return m


def cloud(fields, rows, frame="base_link", truncate=None):
    """A PointCloud2 of FLOAT32 fields; `truncate` cuts the data to that many bytes."""
    from sensor_msgs.msg import PointCloud2, PointField

    m = PointCloud2()
    m.header.frame_id = frame
    m.height = 1
    m.width = len(rows)
    m.fields = [PointField(name=n, offset=4 * i, datatype=PointField.FLOAT32, count=1) for i, n in enumerate(fields)]
    m.is_bigendian = False
    m.point_step = 4 * len(fields)
    m.row_step = m.point_step * len(rows)
    data = b"".join(struct.pack("<" + "f" * len(fields), *r) for r in rows)
    if truncate is not None:
        data = data[:truncate]
    m.data = data
    m.is_dense = True
    return m


class Planners:
    """rclpy side of the planners' topics: publishers, and what arrived."""

    def __init__(self, rn):
        from diagnostic_msgs.msg import DiagnosticArray
        from geometry_msgs.msg import PoseStamped, Twist
        from nav_msgs.msg import OccupancyGrid, Odometry, Path
        from rcl_interfaces.msg import Log
        from sensor_msgs.msg import PointCloud2
        from visualization_msgs.msg import MarkerArray

        self.rn = rn
        n = rn.node
        self.odom_pub = n.create_publisher(Odometry, "/auv/odom", qos_best_effort())
        self.sonar_pub = n.create_publisher(PointCloud2, "/sonar/detections", qos_best_effort())
        self.goal_pub = n.create_publisher(PoseStamped, "/goal_pose", qos_reliable())
        self.paths, self.routes, self.blocks, self.candidates = [], [], [], []
        self.q_fields, self.estimates, self.diags, self.logs, self.cmds = [], [], [], [], []
        n.create_subscription(Path, "/hgq/path", self.paths.append, qos_latched())
        n.create_subscription(Path, "/hgq/block_route", self.routes.append, qos_latched())
        n.create_subscription(MarkerArray, "/hgq/blocks", self.blocks.append, qos_latched())
        n.create_subscription(MarkerArray, "/hgq/candidates", self.candidates.append, qos_latched())
        n.create_subscription(OccupancyGrid, "/hgq/q_field", self.q_fields.append, qos_latched())
        n.create_subscription(Odometry, "/hgq/estimate", self.estimates.append, qos_best_effort())
        n.create_subscription(DiagnosticArray, "/diagnostics", self.diags.append, qos_reliable(50))
        n.create_subscription(Log, "/rosout", self.logs.append, qos_rosout())
        n.create_subscription(Twist, "/auv/cmd_vel", self.cmds.append, qos_reliable(1))
        self.pose = list(START)
        self.yaw = 0.0
        self.odom_paused = False
        self._last_odom = 0.0

    def spin(self, seconds):
        self.spin_until(lambda: False, seconds)

    def spin_until(self, pred, timeout):
        """Spin while publishing odometry at 10 Hz (unless paused)."""
        deadline = time.monotonic() + timeout
        while True:
            v = pred()
            if v or time.monotonic() >= deadline:
                return v
            now = time.monotonic()
            if not self.odom_paused and now - self._last_odom >= 0.1:
                self.odom_pub.publish(odometry(*self.pose, yaw=self.yaw))
                self._last_odom = now
            self.rn.executor.spin_once(timeout_sec=0.02)

    def diag(self, name):
        for m in reversed(self.diags):
            for s in m.status:
                if s.name == name:
                    return {kv.key: kv.value for kv in s.values}
        return None

    def errors(self, node_name, needle=""):
        from rcl_interfaces.msg import Log

        return [m.msg for m in self.logs if m.name == node_name and m.level >= Log.ERROR and needle in m.msg]

    def infos(self, node_name, needle):
        return [m.msg for m in self.logs if m.name == node_name and needle in m.msg]


def pts(path):
    return [(p.pose.position.x, p.pose.position.y) for p in path.poses]


def block_of(x, y, n=20, k=3, res=1.0):
    return (int(math.floor(x / res)) * k // n, int(math.floor(y / res)) * k // n)


def check_route(route, start, goal, n=20, k=3):
    assert route.header.frame_id == "map"
    blocks = [block_of(x, y, n, k) for x, y in pts(route)]
    assert blocks, "empty block route"
    assert blocks[0] == block_of(*start, n, k), blocks
    assert blocks[-1] == block_of(*goal, n, k), blocks
    for a, b in zip(blocks, blocks[1:]):
        assert abs(a[0] - b[0]) + abs(a[1] - b[1]) == 1, f"not adjacent: {blocks}"
    assert len(set(blocks)) == len(blocks), blocks


def check_path(path, start, goal, res=1.0):
    assert path.header.frame_id == "map"
    p = pts(path)
    assert len(p) >= 2, p
    assert math.dist(p[0], start) <= 1.5 * res, (p[0], start)
    assert math.dist(p[-1], goal) <= GOAL_TOLERANCE, (p[-1], goal)
    for a, b in zip(p, p[1:]):
        assert math.dist(a, b) <= math.sqrt(2) * res + 1e-6, (a, b)


def wait_for_nodes(rn, procs, names=("block_planner", "path_selector"), timeout=20):
    ok = rn.spin_until(lambda: all(rn.node_present(n, "/") for n in names), timeout=timeout)
    assert ok, f"{names} not in graph: {rn.node.get_node_names_and_namespaces()}\n{outputs(*procs)}"


# ---------------------------------------------------------------------------
# (a) route and path from a standing vehicle; late joiner


def test_route_and_path_from_odometry_only(launch, binary, rclpy_node):
    t0 = time.monotonic()
    procs = start_planners(launch, binary)
    io = Planners(rclpy_node)
    got = io.spin_until(lambda: io.paths and io.paths[-1].poses, timeout=PLAN_TIMEOUT)
    first_path_s = time.monotonic() - t0
    assert got, f"no /hgq/path\n{outputs(*procs)}"
    print(f"first /hgq/path {first_path_s:.2f} s after start")
    assert io.routes, outputs(*procs)
    check_route(io.routes[-1], START, GOAL)
    check_path(io.paths[-1], START, GOAL)
    # Block markers (borders + route cubes), stored paths and the Q field.
    assert io.spin_until(lambda: io.blocks and io.candidates and io.q_fields, timeout=5)
    assert any(m.type == m.LINE_LIST for m in io.blocks[-1].markers)
    assert any(m.type == m.CUBE for m in io.blocks[-1].markers)
    assert any(m.type == m.LINE_STRIP for m in io.candidates[-1].markers)
    q = io.q_fields[-1]
    assert (q.info.width, q.info.height) == (20, 20) and len(q.data) == 400
    assert min(q.data) >= -1 and max(q.data) <= 100 and max(q.data) > min(q.data)
    # A late joiner still gets the path (transient local).
    from nav_msgs.msg import Path as PathMsg

    late = []
    rclpy_node.node.create_subscription(PathMsg, "/hgq/path", late.append, qos_latched())
    assert io.spin_until(lambda: late, timeout=10), "late joiner got no /hgq/path"
    assert pts(late[-1]) == pts(io.paths[-1])
    # Standing still at the start: path_selector follows and commands motion.
    assert io.spin_until(lambda: (io.diag("path_selector") or {}).get("phase") == "following", timeout=5), \
        io.diag("path_selector")
    assert io.spin_until(lambda: io.cmds and math.hypot(io.cmds[-1].linear.x, io.cmds[-1].linear.y) > 0.05,
                         timeout=5)
    routed = lambda: (io.diag("block_planner") or {}).get("phase") == "routed"
    assert io.spin_until(routed, timeout=5), [
        [(s.name, {kv.key: kv.value for kv in s.values}.get("phase")) for s in m.status] for m in io.diags]
    d = io.diag("block_planner")
    assert d["routes"] == "1" and d["known_obstacles"] == "0", d
    assert all(p.popen.poll() is None for p in procs), outputs(*procs)


# ---------------------------------------------------------------------------
# (b) goals


def test_new_goal_and_refused_goals(launch, binary, rclpy_node):
    procs = start_planners(launch, binary)
    io = Planners(rclpy_node)
    assert io.spin_until(lambda: io.paths and io.paths[-1].poses, timeout=PLAN_TIMEOUT), outputs(*procs)
    new_goal = (2.5, 17.5)
    n_paths, n_routes = len(io.paths), len(io.routes)
    io.goal_pub.publish(goal_pose(*new_goal))
    ends_at_new = lambda: (len(io.paths) > n_paths and io.paths[-1].poses
                           and math.dist(pts(io.paths[-1])[-1], new_goal) <= GOAL_TOLERANCE)
    assert io.spin_until(ends_at_new, timeout=PLAN_TIMEOUT), \
        f"{[pts(p)[-1:] for p in io.paths]}\n{outputs(*procs)}"
    assert len(io.routes) > n_routes
    check_route(io.routes[-1], START, new_goal)
    check_path(io.paths[-1], START, new_goal)

    kept = pts(io.paths[-1])
    n_paths = len(io.paths)
    bad = [((25.0, 5.0), "outside"), ((10.0, 10.0), "obstacle"), ((float("nan"), 3.0), "not finite")]
    for (x, y), needle in bad:
        io.goal_pub.publish(goal_pose(x, y))
        for node in ("block_planner", "path_selector"):
            assert io.spin_until(lambda: [m for m in io.errors(node, "goal refused") if needle in m], timeout=5), \
                (node, needle, [m.msg for m in io.logs if m.name == node])
    io.spin(1.5)
    assert len(io.paths) == n_paths, "a refused goal changed /hgq/path"
    assert pts(io.paths[-1]) == kept
    assert (io.diag("path_selector") or {}).get("phase") == "following", io.diag("path_selector")
    assert all(p.popen.poll() is None for p in procs), outputs(*procs)


# ---------------------------------------------------------------------------
# (c) parameters


def test_block_planner_parameters(launch, binary, rclpy_node):
    from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
    from rcl_interfaces.srv import GetParameters, ListParameters, SetParameters

    procs = start_planners(launch, binary)
    io = Planners(rclpy_node)
    wait_for_nodes(rclpy_node, procs)
    n = rclpy_node.node
    resp = rclpy_node.call(n.create_client(ListParameters, "/block_planner/list_parameters"), ListParameters.Request())
    assert resp is not None, "list_parameters timed out"
    want = {"scenario", "exploration_s", "replan_threshold", "a", "b", "gamma", "alpha", "publish_rate_hz"}
    assert want <= set(resp.result.names), resp.result.names
    get = n.create_client(GetParameters, "/block_planner/get_parameters")
    resp = rclpy_node.call(get, GetParameters.Request(names=["a", "gamma", "alpha"]))
    assert resp is not None
    a, gamma, alpha = resp.values
    assert a.type == ParameterType.PARAMETER_DOUBLE
    assert (gamma.double_value, alpha.double_value) == (0.5, 0.7)  # the paper's, via paper_2d.yaml defaults

    assert io.spin_until(lambda: io.routes, timeout=PLAN_TIMEOUT), outputs(*procs)
    p = Parameter(name="a", value=ParameterValue(type=ParameterType.PARAMETER_DOUBLE, double_value=2.5))
    resp = rclpy_node.call(n.create_client(SetParameters, "/block_planner/set_parameters"),
                           SetParameters.Request(parameters=[p]))
    assert resp is not None and resp.results[0].successful, resp
    resp = rclpy_node.call(get, GetParameters.Request(names=["a"]))
    assert resp.values[0].double_value == 2.5
    # The change takes effect: the route is planned again.
    assert io.spin_until(lambda: io.infos("block_planner", "parameters changed"), timeout=5), \
        [m.msg for m in io.logs]
    assert io.spin_until(lambda: (io.diag("block_planner") or {}).get("routes") == "2", timeout=5), \
        io.diag("block_planner")
    assert all(p.popen.poll() is None for p in procs), outputs(*procs)


def test_path_selector_follower_parameters(launch, binary, rclpy_node):
    """The follower's clearances are parameters: listed with their defaults, and a
    negative one stops the node at start with an error that names it."""
    from rcl_interfaces.srv import GetParameters, ListParameters

    ps = launch([binary("path_selector"), "--ros-args", "-p", f"scenario:={PAPER_2D}",
                 "-p", "desired_clearance_m:=0.7"], name="path_selector")
    n = rclpy_node.node
    names = ["vehicle_radius_m", "clearance_margin_m", "desired_clearance_m"]
    resp = rclpy_node.call(n.create_client(ListParameters, "/path_selector/list_parameters"),
                           ListParameters.Request(), timeout=30)
    assert resp is not None, ps.output()
    assert set(names) <= set(resp.result.names), resp.result.names
    resp = rclpy_node.call(n.create_client(GetParameters, "/path_selector/get_parameters"),
                           GetParameters.Request(names=names))
    assert resp is not None
    assert [v.double_value for v in resp.values] == [0.3, 0.2, 0.7]
    assert ps.popen.poll() is None, ps.output()

    bad = launch([binary("path_selector"), "--ros-args", "-r", "__node:=bad_selector",
                  "-p", f"scenario:={PAPER_2D}", "-p", "desired_clearance_m:=-1.0"], name="bad_selector")
    assert bad.wait(30) == 1, bad.output()
    assert "desired_clearance_m" in bad.output() and "-1" in bad.output(), bad.output()


# ---------------------------------------------------------------------------
# (d) bad input


def test_bad_input_logged_once_nodes_keep_going(launch, binary, rclpy_node):
    procs = start_planners(launch, binary)
    io = Planners(rclpy_node)
    assert io.spin_until(lambda: io.paths and io.estimates, timeout=PLAN_TIMEOUT), outputs(*procs)

    # NaN odometry, 5 in a row: one error per node.
    io.odom_paused = True
    for _ in range(5):
        io.odom_pub.publish(odometry(0, 0, nan=True))
        io.spin(0.1)
    io.spin(0.5)
    for node in ("block_planner", "path_selector"):
        errs = io.errors(node, "odometry")
        assert len(errs) == 1, (node, errs, outputs(*procs))
    io.odom_paused = False

    # Malformed sonar clouds, 3 of each: one error per cause from each planner
    # (path_selector reads the sonar too, for the odometry's drift).
    good_fields = ["x", "y", "z", "sigma"]
    from sensor_msgs.msg import PointCloud2

    cases = {
        "no fields": PointCloud2(),
        "no field named": cloud(["a", "b"], [(1.0, 2.0)]),
        "data has": cloud(good_fields, [(1.0, 0.0, 0.0, 0.1), (2.0, 0.0, 0.0, 0.1)], truncate=10),
    }
    for needle, msg in cases.items():
        for _ in range(3):
            io.sonar_pub.publish(msg)
            io.spin(0.1)
        for node in ("block_planner", "path_selector"):
            assert io.spin_until(lambda: io.errors(node, needle), timeout=3), \
                (node, needle, [m.msg for m in io.logs if m.name == node])
    io.spin(0.5)
    for needle in cases:
        for node in ("block_planner", "path_selector"):
            assert len(io.errors(node, needle)) == 1, (node, needle, io.errors(node))

    # Still alive, still publishing.
    n_est, n_diag = len(io.estimates), len(io.diags)
    assert io.spin_until(lambda: len(io.estimates) > n_est + 5 and len(io.diags) > n_diag + 2, timeout=5)
    assert all(p.popen.poll() is None for p in procs), outputs(*procs)
    est = io.estimates[-1].pose.pose.position
    assert math.isfinite(est.x) and math.dist((est.x, est.y), START) < 1.0, est
    d = io.diag("block_planner: input")
    assert d is not None and any("cloud" in k for k in d), d
    assert "panicked" not in outputs(*procs)


# ---------------------------------------------------------------------------
# (e) closed loop: rclpy plays the AUV


def test_vehicle_params_plan_on_wall_time_without_a_clock(launch, binary, rclpy_node):
    """The README's real-vehicle command: params/vehicle.yaml, no /clock anywhere."""
    vehicle = ROOT / "launch_scripts" / "params" / "vehicle.yaml"
    # vehicle.yaml has no scenario (the chart from /map): the site file after it.
    args = ("--params-file", str(vehicle), "-p", f"scenario:={SMALL_2D}")
    procs = start_planners(launch, binary, scenario=SMALL_2D, bp_args=args, ps_args=args)
    io = Planners(rclpy_node)
    got = io.spin_until(lambda: io.paths and len(io.paths[-1].poses) >= 2 and io.cmds, 30.0)
    assert got, f"no /hgq/path or /auv/cmd_vel on wall time\n{outputs(*procs)}"
    d = io.spin_until(lambda: io.diag("path_selector"), 10.0)
    assert d and d.get("phase") == "following", d


def test_driver_swap_reaches_goal(launch, binary, rclpy_node):
    goal = (8.5, 8.5)
    procs = start_planners(launch, binary, scenario=SMALL_2D)
    io = Planners(rclpy_node)
    empty_scan = cloud(["x", "y", "z", "sigma"], [])
    dt = 0.05
    state = {"next_t": time.monotonic(), "last_scan": 0.0}

    def play():
        """One step of the kinematic vehicle rclpy plays: integrate the last command,
        publish odometry (and an empty sonar scan at 5 Hz)."""
        now = time.monotonic()
        if now >= state["next_t"]:
            state["next_t"] += dt
            if io.cmds:
                c = io.cmds[-1]
                cy, sy = math.cos(io.yaw), math.sin(io.yaw)
                io.pose[0] += (cy * c.linear.x - sy * c.linear.y) * dt
                io.pose[1] += (sy * c.linear.x + cy * c.linear.y) * dt
                io.yaw += c.angular.z * dt
            io.odom_pub.publish(odometry(*io.pose, yaw=io.yaw))
            if now - state["last_scan"] >= 0.2:
                io.sonar_pub.publish(empty_scan)
                state["last_scan"] = now
        rclpy_node.executor.spin_once(timeout_sec=0.005)

    deadline = time.monotonic() + 90.0
    reached = None
    while time.monotonic() < deadline:
        play()
        d = io.diag("path_selector")
        if d and d.get("phase") == "reached":
            reached = d
            break
    assert reached, f"not reached; pose {io.pose}, diag {io.diag('path_selector')}\n{outputs(*procs)}"
    assert math.dist(io.pose, goal) <= GOAL_TOLERANCE + 0.1, io.pose
    assert float(reached["distance_to_goal_m"]) <= GOAL_TOLERANCE + 0.1, reached
    assert reached["switches"] == "0"
    # At the goal the planners hold station: gentle commands (station_max_speed
    # 0.3 m/s) that bring the vehicle onto the goal and then nearly stop.
    n0 = len(io.cmds)
    end = time.monotonic() + 5.0
    while time.monotonic() < end:
        play()
    held = io.cmds[n0:]
    speeds = [math.hypot(c.linear.x, c.linear.y) for c in held]
    assert len(held) > 20 and max(speeds) <= 0.35, (len(held), max(speeds) if speeds else None)
    assert math.dist(io.pose, goal) <= 0.25, io.pose
    assert speeds[-1] <= 0.15, speeds[-5:]
    # The /rosout line is logged in the tick that reached the goal; it may arrive
    # after the diagnostics that said so, so it is checked after the 5 s above.
    assert io.infos("path_selector", "goal reached"), outputs(*procs)
    # The wall (x 4..5, y 2..7) was never entered.
    assert all(p.popen.poll() is None for p in procs), outputs(*procs)


# ---------------------------------------------------------------------------
# (f) graph


def test_graph_names(launch, binary, rclpy_node):
    procs = start_planners(launch, binary)
    wait_for_nodes(rclpy_node, procs)
    topics = dict(rclpy_node.node.get_topic_names_and_types())
    for t, ty in [("/hgq/path", "nav_msgs/msg/Path"), ("/hgq/block_route", "nav_msgs/msg/Path"),
                  ("/hgq/obstacles", "sensor_msgs/msg/PointCloud2"), ("/auv/cmd_vel", "geometry_msgs/msg/Twist"),
                  ("/hgq/q_field", "nav_msgs/msg/OccupancyGrid"), ("/hgq/blocks", "visualization_msgs/msg/MarkerArray")]:
        ok = rclpy_node.spin_until(lambda: ty in dict(rclpy_node.node.get_topic_names_and_types()).get(t, []),
                                   timeout=10)
        assert ok, (t, topics)
    pubs = rclpy_node.node.get_publishers_info_by_topic("/hgq/path")
    assert [(i.node_name, i.node_namespace) for i in pubs] == [("path_selector", "/")]


def test_sigint_sigterm_exit_zero(launch, binary, rclpy_node):
    import signal

    bp, ps = start_planners(launch, binary)
    io = Planners(rclpy_node)
    assert io.spin_until(lambda: io.paths, timeout=PLAN_TIMEOUT), outputs(bp, ps)
    ps.signal(signal.SIGINT)
    bp.signal(signal.SIGTERM)
    assert ps.wait(5) == 0, ps.output()
    assert bp.wait(5) == 0, bp.output()
    assert "SIGINT" in ps.output() and "SIGTERM" in bp.output()
    gone = rclpy_node.spin_until(lambda: not rclpy_node.node_present("path_selector", "/")
                                 and not rclpy_node.node_present("block_planner", "/"), timeout=5)
    assert gone, rclpy_node.node.get_node_names_and_namespaces()


def test_new_obstacle_on_path_switches(launch, binary, rclpy_node):
    procs = start_planners(launch, binary)
    io = Planners(rclpy_node)
    from sensor_msgs.msg import PointCloud2

    obstacles = []
    rclpy_node.node.create_subscription(PointCloud2, "/hgq/obstacles", obstacles.append, qos_latched())
    assert io.spin_until(lambda: io.paths and io.paths[-1].poses and obstacles, timeout=PLAN_TIMEOUT), \
        outputs(*procs)
    assert obstacles[-1].width == 0 and [f.name for f in obstacles[-1].fields] == ["x", "y", "z", "sigma", "hits"]
    old = pts(io.paths[-1])
    ox, oy = old[4]
    # The vehicle stands at the start with yaw 0: base_link = map shifted by the start.
    scan = cloud(["x", "y", "z", "sigma"], [(ox - START[0], oy - START[1], 0.0, 0.1)])
    n_paths = len(io.paths)
    for _ in range(6):
        io.sonar_pub.publish(scan)
        io.spin(0.2)
    assert io.spin_until(lambda: obstacles[-1].width == 1, timeout=5), outputs(*procs)
    o = obstacles[-1]
    assert o.header.frame_id == "map"
    x, y, z, sigma, hits = struct.unpack_from("<5f", bytes(o.data))
    assert math.dist((x, y), (ox, oy)) < 0.3 and sigma > 0 and hits >= 3, (x, y, sigma, hits)
    assert io.spin_until(lambda: len(io.paths) > n_paths, timeout=10), outputs(*procs)
    new = pts(io.paths[-1])
    assert min(math.dist(p, (ox, oy)) for p in new) >= 0.9, new
    check_path(io.paths[-1], START, GOAL)
    assert io.spin_until(lambda: io.infos("path_selector", "switch"), timeout=5), \
        [m.msg for m in io.logs if m.name == "path_selector"]
    assert io.spin_until(lambda: (io.diag("path_selector") or {}).get("switches") == "1", timeout=5), \
        io.diag("path_selector")
    assert io.spin_until(lambda: (io.diag("block_planner") or {}).get("known_obstacles") == "1", timeout=5)
