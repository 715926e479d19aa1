"""Faults from outside the nodes (issue 12): hostile samples on every topic the two
planners subscribe, and parameters out of range.

* ``test_hostile_samples``: the whole suite on small_2d; once it follows a path, an
  rclpy node publishes raw CDR samples that are truncated, of the wrong layout,
  oversized (a 20 MB PointCloud2 of 10^6 points on /hgq/obstacles and
  /sonar/detections, a 10^5-pose Path on /hgq/block_route, a 4 MB zero-filled
  blob on /goal_pose and /auv/odom), with NaN, big-endian, and goals and spawn
  requests without a frame. Afterwards both planners are alive, still publish
  /diagnostics (and path_selector /auv/cmd_vel), kept the scenario's goal, logged
  the refusals once per cause, no obstacle was spawned, and their RSS (/proc/PID/status VmRSS) is within 2x the
  working RSS measured before, plus what RustDDS itself may still hold of the
  oversized samples (see docs/limits.md).
  path_selector runs with ``trusted_publishers:=false`` here, so the hostile
  samples on ``hgq/obstacles`` and ``hgq/block_route`` reach its content checks
  (with the default, the ones that decode are refused as a foreign node's).
* ``test_foreign_publishers_are_refused``: once the suite follows a path, a
  foreign rclpy node (``/forger``) publishes, on the same topics and with the
  same QoS as block_planner, a forged block route (the other way round the
  wall) and a forged obstacle cloud with an obstacle on the followed path, twice
  each. path_selector logs one refusal per topic naming ``/forger``, plans on
  no route and switches for no obstacle after them, and the vehicle reaches the
  goal. ``test_foreign_publishers_taken_without_trust`` sends the same forgeries
  to a suite with ``trusted_publishers:=false``: they are taken (a new plan on
  the forged route, a switch for the forged obstacle), so the first test can
  fail.
* ``test_out_of_range_parameter_stops_the_node``: ``-p max_speed:=-1`` and
  friends end the node with a non-zero status and a line naming the parameter.
* ``test_set_out_of_range_is_refused``: a live ``set_parameters`` of a negative
  rate is refused with the reason, the old value kept.

Run inside launch_scripts/isolated.sh (conftest refuses otherwise).
"""

import math
import re
import struct
import sys
import time
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parent))
import suite_lib as sl  # noqa: E402

SMALL_2D = sl.TEST_SCENARIOS / "small_2d.yaml"
PLANNERS = ("block_planner", "path_selector")
RTF = 2.0
FIRST_PATH_S = 60.0
# Topics the planners subscribe, by who reads them.
READERS = {
    "/auv/odom": PLANNERS,
    "/sonar/detections": PLANNERS,
    "/hgq/obstacles": ("path_selector",),
    "/hgq/block_route": ("path_selector",),
    "/goal_pose": PLANNERS,
}
STREAMING = ("/auv/odom", "/sonar/detections")
LATCHED = ("/hgq/obstacles", "/hgq/block_route", "/goal_pose", "/sim/spawn_obstacle")


# ---------------------------------------------------------------------------
# helpers


def rss_kb(pid):
    with open(f"/proc/{pid}/status") as f:
        for line in f:
            if line.startswith("VmRSS:"):
                return int(line.split()[1])
    raise AssertionError(f"no VmRSS for pid {pid}")


def sample_rss(rclpy_node, procs, seconds, step=0.2):
    """{name: [kB, ...]} over `seconds` of wall time, spinning meanwhile."""
    out = {n: [] for n in PLANNERS}
    deadline = time.monotonic() + seconds
    while time.monotonic() < deadline:
        for n in PLANNERS:
            out[n].append(rss_kb(procs[n].pid))
        rclpy_node.spin_for(step)
    return out


def outputs(procs, tail=60):
    return "\n".join(
        f"--- {n} (rc {p.popen.poll()})\n" + "\n".join(p.output().splitlines()[-tail:])
        for n, p in procs.items()
    )


def cloud_msg(fields, rows, frame="map", big_endian=False):
    """A PointCloud2 of float32 `fields`, one row of values per point."""
    from sensor_msgs.msg import PointCloud2, PointField

    m = PointCloud2()
    m.header.frame_id = frame
    m.height = 1
    m.width = len(rows)
    m.fields = [PointField(name=f, offset=4 * i, datatype=PointField.FLOAT32, count=1)
                for i, f in enumerate(fields)]
    m.is_bigendian = big_endian
    m.point_step = 4 * len(fields)
    m.row_step = m.point_step * m.width
    fmt = (">" if big_endian else "<") + "f" * len(fields)
    m.data = b"".join(struct.pack(fmt, *r) for r in rows)
    m.is_dense = all(math.isfinite(v) for r in rows for v in r)
    return m


def big_cloud(points, fields):
    """A well-formed cloud of `points` zero points (data built without a Python loop)."""
    from sensor_msgs.msg import PointCloud2, PointField

    m = PointCloud2()
    m.header.frame_id = "map"
    m.height, m.width = 1, points
    m.fields = [PointField(name=f, offset=4 * i, datatype=PointField.FLOAT32, count=1)
                for i, f in enumerate(fields)]
    m.point_step = 4 * len(fields)
    m.row_step = m.point_step * points
    m.data = bytes(m.row_step)
    m.is_dense = True
    return m


def pose(x, y, frame="map"):
    from geometry_msgs.msg import PoseStamped

    p = PoseStamped()
    p.header.frame_id = frame
    p.pose.position.x, p.pose.position.y = float(x), float(y)
    p.pose.orientation.w = 1.0
    return p


def path_msg(points, frame="map"):
    from nav_msgs.msg import Path as PathMsg

    m = PathMsg()
    m.header.frame_id = frame
    m.poses = [pose(x, y, frame) for x, y in points]
    return m


def hostile_samples():
    """{topic: [(what, raw CDR bytes)]} for every topic the planners subscribe."""
    from geometry_msgs.msg import PointStamped, PoseStamped
    from nav_msgs.msg import Odometry, Path as PathMsg
    from rclpy.serialization import serialize_message as ser

    def point_stamped(frame):
        m = PointStamped()
        m.header.frame_id = frame
        m.point.x, m.point.y = 1.5, 8.5
        return m

    det = ["x", "y", "z", "sigma"]
    obs = ["x", "y", "z", "sigma", "hits"]
    nan = float("nan")
    good_scan = ser(cloud_msg(det, [[2.0, 0.0, 0.0, 0.1]], frame="base_link"))
    good_obs = ser(cloud_msg(obs, [[6.5, 6.5, 0.0, 0.1, 3.0]]))
    many = PathMsg()
    many.header.frame_id = "map"
    many.poses = [pose(1.5, 1.5)] * 100_000
    route = ser(path_msg([(2.5, 2.5), (7.5, 2.5), (7.5, 7.5)]))
    odom = Odometry()
    odom.header.frame_id = "odom"
    odom.pose.pose.position.x = nan
    odom.pose.pose.orientation.w = 1.0
    odom_ok = Odometry()
    odom_ok.pose.pose.orientation.w = 1.0
    zero_goal = bytes(len(ser(PoseStamped())))  # exactly a PoseStamped's size, all zeros
    return {
        "/hgq/obstacles": [
            ("oversized 10^6 points, 20 MB", ser(big_cloud(1_000_000, obs))),
            ("wrong layout (fields a b)", ser(cloud_msg(["a", "b"], [[1.0, 2.0]]))),
            ("big-endian", ser(cloud_msg(obs, [[6.5, 6.5, 0.0, 0.1, 3.0]], big_endian=True))),
            ("NaN", ser(cloud_msg(obs, [[nan, 6.5, 0.0, 0.1, 3.0]]))),
            ("truncated", good_obs[:-7]),
            ("a Path's bytes", route),
        ],
        "/hgq/block_route": [
            ("oversized 10^5 poses", ser(many)),
            ("truncated", route[:-9]),
            ("NaN", ser(path_msg([(2.5, 2.5), (nan, 2.5)]))),
            ("a PointCloud2's bytes", good_obs),
        ],
        "/sonar/detections": [
            ("oversized 10^6 points, 16 MB", ser(big_cloud(1_000_000, det))),
            ("wrong layout (fields a b)", ser(cloud_msg(["a", "b"], [[1.0, 2.0]], frame="base_link"))),
            ("big-endian", ser(cloud_msg(det, [[2.0, 0.0, 0.0, 0.1]], frame="base_link", big_endian=True))),
            ("NaN", ser(cloud_msg(det, [[nan, 0.0, 0.0, 0.1]], frame="base_link"))),
            ("truncated", good_scan[:-5]),
        ],
        "/auv/odom": [
            ("zero-filled 1 MB", bytes(1 << 20)),
            ("NaN", ser(odom)),
            ("truncated", ser(odom_ok)[:-11]),
        ],
        "/sim/spawn_obstacle": [
            ("zero-filled 4 MB", bytes(4 << 20)),
            ("zero-filled, a PointStamped's size", bytes(len(ser(PointStamped())))),
            ("empty frame_id", ser(point_stamped(""))),
        ],
        "/goal_pose": [
            ("zero-filled 4 MB", bytes(4 << 20)),
            ("zero-filled, a PoseStamped's size", zero_goal),
            ("empty frame_id", ser(pose(1.5, 8.5, frame=""))),
            ("NaN", ser(pose(nan, 8.5))),
            ("truncated", ser(pose(1.5, 8.5))[:-13]),
        ],
    }


# ---------------------------------------------------------------------------
# hostile samples


def test_hostile_samples(launch, binary, rclpy_node):
    from diagnostic_msgs.msg import DiagnosticArray
    from geometry_msgs.msg import PointStamped, PoseStamped, Twist
    from nav_msgs.msg import Odometry, Path as PathMsg
    from sensor_msgs.msg import PointCloud2

    scn = sl.Scenario(SMALL_2D)
    procs = {}
    extra = {"path_selector": ["-p", "trusted_publishers:=false"]}
    for name, argv in sl.suite_commands(SMALL_2D, rtf=RTF, bins=binary("auv_sim").parent, extra=extra):
        procs[name] = launch(argv, name=name)
    n = rclpy_node.node
    cmds, diags, paths = [], {}, []
    n.create_subscription(Twist, "/auv/cmd_vel", lambda m: cmds.append(time.monotonic()), sl.qos_reliable(1))
    n.create_subscription(PathMsg, "/hgq/path", lambda m: paths.append(m), sl.qos_latched())

    def on_diag(m):
        for s in m.status:
            if s.name in PLANNERS:
                diags.setdefault(s.name, []).append((time.monotonic(), {kv.key: kv.value for kv in s.values}))

    n.create_subscription(DiagnosticArray, "/diagnostics", on_diag, sl.qos_reliable(50))
    ok = rclpy_node.spin_until(lambda: paths and all(diags.get(p) for p in PLANNERS), timeout=FIRST_PATH_S)
    assert ok, f"no /hgq/path or planner diagnostics in {FIRST_PATH_S} s\n{outputs(procs)}"

    pubs = {
        "/hgq/obstacles": n.create_publisher(PointCloud2, "/hgq/obstacles", sl.qos_latched()),
        "/hgq/block_route": n.create_publisher(PathMsg, "/hgq/block_route", sl.qos_latched()),
        "/sonar/detections": n.create_publisher(PointCloud2, "/sonar/detections", sl.qos_reliable(5)),
        "/auv/odom": n.create_publisher(Odometry, "/auv/odom", sl.qos_reliable(5)),
        "/goal_pose": n.create_publisher(PoseStamped, "/goal_pose", sl.qos_reliable(10)),
        "/sim/spawn_obstacle": n.create_publisher(PointStamped, "/sim/spawn_obstacle", sl.qos_reliable(10)),
    }
    samples = hostile_samples()
    # Matched before anything is sent.
    matched = rclpy_node.spin_until(
        lambda: all(pubs[t].get_subscription_count() >= len(r) for t, r in READERS.items())
        and pubs["/sim/spawn_obstacle"].get_subscription_count() >= 2, timeout=20.0)
    assert matched, {t: p.get_subscription_count() for t, p in pubs.items()}

    working = sample_rss(rclpy_node, procs, 3.0)
    during = {p: [] for p in PLANNERS}

    def send(topics):
        for topic in topics:
            for what, raw in samples[topic]:
                pubs[topic].publish(raw)
                s = sample_rss(rclpy_node, procs, 0.4, step=0.1)
                for p in PLANNERS:
                    during[p] += s[p]

    # Streaming topics first: their writers go on publishing, so RustDDS's topic
    # cache drops a hostile sample after `depth` good ones and nothing of it stays.
    send(STREAMING)
    streamed = sample_rss(rclpy_node, procs, 3.0)
    # Then the latched topics and /goal_pose, whose writers are silent now.
    send(LATCHED)
    s = sample_rss(rclpy_node, procs, 3.0)
    for p in PLANNERS:
        during[p] += s[p]
    cmds.clear()
    t_after = time.monotonic()
    after = sample_rss(rclpy_node, procs, 5.0)

    dead = {k: p.popen.poll() for k, p in procs.items() if p.popen.poll() is not None}
    assert not dead, f"node(s) died: {dead}\n{outputs(procs)}"
    figures = {p: {"working": max(working[p]), "after_streaming": streamed[p][-1],
                   "during_max": max(during[p]), "after": after[p][-1]} for p in PLANNERS}
    print("RSS kB:", figures)
    # Still publishing: path_selector commands at 10 Hz of sim time, both diagnose at 2 Hz.
    assert len(cmds) >= 10, f"{len(cmds)} /auv/cmd_vel in 5 s after the hostile samples\n{outputs(procs)}"
    for p in PLANNERS:
        recent = [t for t, _ in diags[p] if t >= t_after]
        assert len(recent) >= 3, f"{p}: {len(recent)} /diagnostics in 5 s\n{outputs(procs)}"
    # The goal is the scenario's: no zero-filled or frameless sample was taken.
    gx, gy = scn.goal[0], scn.goal[1]
    for p in PLANNERS:
        goal = diags[p][-1][1]["goal"]
        got = [float(v) for v in re.findall(r"-?\d+(?:\.\d+)?", goal)]
        assert got[:2] == [gx, gy], f"{p} goal {goal}, expected ({gx}, {gy})\n{outputs(procs)}"
    logs = {p: procs[p].output() for p in PLANNERS}
    for p in PLANNERS:
        assert "new goal" not in logs[p], f"{p} took a goal:\n{logs[p]}"
        assert "empty frame_id" in logs[p], f"{p} did not log the frameless goal:\n{logs[p]}"
        assert "panicked" not in logs[p]
    sel = logs["path_selector"]
    # No zero-filled or frameless spawn request became an obstacle.
    for p in ("auv_sim", "obstacle_sensor"):
        out = procs[p].output()
        assert "spawned obstacle" not in out, f"{p}:\n{out}"
        assert "refusing spawn" in out and "is not map" in out, f"{p}:\n{out}"
    # One line per cause and topic: refused (over its limits) and unreadable.
    for key in ("obstacles_refused", "route_refused", "goal_refused"):
        assert sel.count(f"[{key};") == 1, f"{key}:\n{sel}"
    for key in ("detections_refused", "odometry_refused", "route_read", "obstacles_read", "goal_read",
                "odometry_read", "detections_read"):
        assert sel.count(f"[{key};") <= 1, f"{key}:\n{sel}"
    assert "sample refused: larger than" in sel and "sample refused: a sequence of more than" in sel, sel
    # Memory: within 2x of the working size, plus what RustDDS may still hold of
    # the oversized samples, which the node never decoded: the last sample of a
    # topic (serialized, as received) until `depth` newer ones come, and a
    # reassembly buffer of a sample whose fragments did not all arrive until a
    # later fragmented sample on that reader (docs/limits.md). Before the bounded
    # decode, path_selector kept 242 MB after these samples.
    for p, f in figures.items():
        kept = sum(2 * len(samples[t][0][1]) for t in READERS if p in READERS[t]) // 1024
        assert f["after"] <= 2 * f["working"] + kept, f"{p}: {f}, RustDDS {kept} kB\n{outputs(procs)}"


# ---------------------------------------------------------------------------
# foreign publishers (issue 12 item 2)

FORGER = "forger"
FORGED = "hgq/{topic} from node /forger refused"


def other_route(route_points):
    """small_2d's 2 x 2 blocks: the block route the other way round the wall."""
    centres = [(round(x, 1), round(y, 1)) for x, y in route_points]
    via = (7.5, 2.5) if (2.5, 7.5) in centres else (2.5, 7.5)
    return [(2.5, 2.5), via, (7.5, 7.5)]


def forge(launch, binary, rclpy_node, trusted):
    """Runs small_2d; once path_selector follows a path, a node named /forger
    publishes an obstacle on the followed path, then a forged route (latched,
    reliable, as block_planner does), twice each. Returns (procs, io, log
    offset of path_selector at the forgery, scenario)."""
    import rclpy
    from nav_msgs.msg import Path as PathMsg
    from sensor_msgs.msg import PointCloud2

    scn = sl.Scenario(SMALL_2D)
    extra = {"path_selector": ["-p", f"trusted_publishers:={'true' if trusted else 'false'}"]}
    procs = {}
    for name, argv in sl.suite_commands(SMALL_2D, rtf=RTF, bins=binary("auv_sim").parent, extra=extra):
        procs[name] = launch(argv, name=name)
    io = sl.SuiteIO(rclpy_node.node, rclpy_node.executor, dims=2)
    routes = []
    rclpy_node.node.create_subscription(PathMsg, "/hgq/block_route", routes.append, sl.qos_latched())
    ok = io.spin_until(lambda: routes and io.phase() == "following" and io.latest_points()
                       and io.position(), timeout=FIRST_PATH_S)
    assert ok, f"not following in {FIRST_PATH_S} s\n{outputs(procs)}"
    ok = io.spin_until(lambda: "planned on the block route" in procs["path_selector"].output(), timeout=10.0)
    assert ok, outputs(procs)
    forger = rclpy.create_node(FORGER, context=rclpy_node.context)
    rclpy_node.executor.add_node(forger)
    try:
        route_pub = forger.create_publisher(PathMsg, "/hgq/block_route", sl.qos_latched())
        obs_pub = forger.create_publisher(PointCloud2, "/hgq/obstacles", sl.qos_latched())
        matched = io.spin_until(lambda: route_pub.get_subscription_count() >= 2
                                and obs_pub.get_subscription_count() >= 1, timeout=20.0)
        assert matched, (route_pub.get_subscription_count(), obs_pub.get_subscription_count())
        # An obstacle 3-7 m ahead of the vehicle on the followed path.
        idx, points = None, None
        for _ in range(40):
            points = io.latest_points()
            idx = sl.pick_spawn(scn, points, io.position(), min_ahead=3.0, max_ahead=7.0)
            if idx is not None:
                break
            io.spin_until(lambda: False, timeout=0.25)
        assert idx is not None, f"no cell ahead on {points} from {io.position()}"
        cx, cy = scn.centre(scn.cell_of(points[idx]))
        route = other_route(sl.path_points(routes[-1], 2))
        offset = len(procs["path_selector"].output())
        print(f"forging route {route} and an obstacle at ({cx}, {cy}); vehicle at {io.position()}")
        sel = procs["path_selector"]
        # The obstacle first, then the route: two writers' samples keep no
        # order between them, and a route planned before the obstacle came
        # may pass clear of it (then there is no switch to see).
        for _ in range(2):
            obs_pub.publish(cloud_msg(["x", "y", "z", "sigma", "hits"], [[cx, cy, 0.0, 0.05, 5.0]]))
            io.spin_until(lambda: "new obstacle" in sel.output()[offset:], timeout=3.0)
        for _ in range(2):
            route_pub.publish(path_msg(route))
            io.spin_until(lambda: "planned on the block route" in sel.output()[offset:], timeout=3.0)
        io.spin_until(lambda: False, timeout=2.0)
    finally:
        rclpy_node.executor.remove_node(forger)
        forger.destroy_node()
    return procs, io, offset, scn


def test_foreign_publishers_are_refused(launch, binary, rclpy_node):
    procs, io, offset, scn = forge(launch, binary, rclpy_node, trusted=True)
    sel = procs["path_selector"].output()
    for topic in ("block_route", "obstacles"):
        line = FORGED.format(topic=topic)
        assert sel.count(line) == 1, f"{line!r} {sel.count(line)} times, expected once per writer:\n{sel}"
    after = sel[offset:]
    assert "new obstacle" not in after, f"a forged obstacle was taken:\n{after}"
    assert "planned on the block route" not in after, f"a forged route was planned on:\n{after}"
    ok = io.spin_until(lambda: "goal reached" in procs["path_selector"].output(), timeout=120.0)
    sel = procs["path_selector"].output()
    assert ok, f"goal not reached\n{outputs(procs)}"
    after = sel[offset:]
    assert "new obstacle" not in after and "planned on the block route" not in after, after
    assert "panicked" not in sel
    assert io.max_collisions == 0, outputs(procs)
    dead = {k: p.popen.poll() for k, p in procs.items() if p.popen.poll() is not None}
    assert not dead, f"node(s) died: {dead}\n{outputs(procs)}"


def test_foreign_publishers_taken_without_trust(launch, binary, rclpy_node):
    procs, io, offset, scn = forge(launch, binary, rclpy_node, trusted=False)
    sel = procs["path_selector"].output()
    after = sel[offset:]
    assert "from node /forger refused" not in sel, sel
    assert "planned on the block route" in after, f"the forged route was not planned on:\n{after}"
    assert "new obstacle blocks" in after, f"the forged obstacle caused no switch:\n{after}"


# ---------------------------------------------------------------------------
# parameters


@pytest.mark.parametrize("node, param", [
    ("path_selector", "max_speed"),
    ("path_selector", "control_rate_hz"),
    ("block_planner", "publish_rate_hz"),
    ("auv_sim", "real_time_factor"),
    ("obstacle_sensor", "spawn_radius_m"),
])
def test_out_of_range_parameter_stops_the_node(launch, binary, node, param):
    p = launch([binary(node), "--ros-args", "-p", f"scenario:={SMALL_2D}", "-p", f"{param}:=-1"])
    rc = p.wait(timeout=20)
    out = p.output()
    assert rc != 0, out
    lines = [line for line in out.splitlines() if param in line]
    assert lines and "must be in" in lines[-1] and "got -1" in lines[-1], out


def test_set_out_of_range_is_refused(launch, binary, rclpy_node):
    from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
    from rcl_interfaces.srv import GetParameters, SetParameters

    proc = launch([binary("path_selector"), "--ros-args", "-p", f"scenario:={SMALL_2D}"])
    node = rclpy_node.node
    setp = node.create_client(SetParameters, "/path_selector/set_parameters")
    getp = node.create_client(GetParameters, "/path_selector/get_parameters")

    def set_double(name, v):
        p = Parameter(name=name, value=ParameterValue(type=ParameterType.PARAMETER_DOUBLE, double_value=v))
        resp = rclpy_node.call(setp, SetParameters.Request(parameters=[p]), timeout=20.0)
        assert resp is not None, f"set_parameters timed out\n{proc.output()}"
        return resp.results[0]

    def get_double(name):
        resp = rclpy_node.call(getp, GetParameters.Request(names=[name]), timeout=20.0)
        assert resp is not None, f"get_parameters timed out\n{proc.output()}"
        return resp.values[0].double_value

    r = set_double("control_rate_hz", -1.0)
    assert not r.successful and "control_rate_hz" in r.reason and "must be in" in r.reason, r
    assert get_double("control_rate_hz") == 10.0
    r = set_double("max_speed", float("nan"))
    assert not r.successful, r
    r = set_double("control_rate_hz", 5.0)
    assert r.successful, r.reason
    assert get_double("control_rate_hz") == 5.0
    assert proc.popen.poll() is None, proc.output()
