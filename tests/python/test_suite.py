"""The whole suite: auv_sim, obstacle_sensor, block_planner and path_selector together.

Every test starts the four release binaries with the arguments launch_scripts/sim.sh
gives them (params file, scenario, use_sim_time true, real_time_factor for auv_sim)
on its own ROS_DOMAIN_ID, and watches the suite from rclpy (rmw_fastrtps_cpp).
The sim.sh tests run the script itself. Run inside launch_scripts/isolated.sh:

    launch_scripts/isolated.sh env HGQ_TARGET_DIR=$CARGO_TARGET_DIR \
        /work/venv/bin/python -m pytest -v tests/python/test_suite.py

Every wait is bounded (wall seconds, generous: the machine may be loaded).
"""

import math
import os
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parent))
import suite_lib as sl  # noqa: E402

PAPER_2D = sl.SCENARIOS / "paper_2d.yaml"
PAPER_3D = sl.SCENARIOS / "paper_3d_300.yaml"
SMALL_2D = sl.TEST_SCENARIOS / "small_2d.yaml"
UNREACHABLE_2D = sl.TEST_SCENARIOS / "unreachable_2d.yaml"
RTF = 4.0
FIRST_PATH_S = 90.0      # wall: start to first /hgq/path
MISSION_S = 300.0        # wall: a whole mission at RTF 4
SPAWN_REPLAN_S = 60.0    # wall: spawn to a path that avoids it
SIM_SH = sl.ROOT / "launch_scripts" / "sim.sh"


# ---------------------------------------------------------------------------
# fixtures and helpers


@pytest.fixture
def suite(launch, binary):
    """``suite(scenario, rtf=RTF) -> {name: Proc}``: the four nodes, killed at teardown."""

    def start(scenario, rtf=RTF):
        for n in sl.NODES:
            binary(n)  # fails the test with a clear message if not built
        procs = {}
        for name, argv in sl.suite_commands(scenario, rtf=rtf, bins=binary("auv_sim").parent):
            procs[name] = launch(argv, name=name)
        return procs

    return start


@pytest.fixture
def io_factory(rclpy_node):
    def make(dims=2):
        return sl.SuiteIO(rclpy_node.node, rclpy_node.executor, dims=dims)

    return make


def outputs(procs, tail=40):
    out = []
    for name, p in procs.items():
        lines = p.output().splitlines()[-tail:]
        out.append(f"--- {name} (rc {p.popen.poll()})\n" + "\n".join(lines))
    return "\n".join(out)


def alive(procs):
    dead = {n: p.popen.poll() for n, p in procs.items() if p.popen.poll() is not None}
    assert not dead, f"node(s) died: {dead}\n{outputs(procs)}"


def check_path_shape(scn, msg, vehicle):
    """frame map; first pose near the vehicle; last pose at the goal; steps <= one cell."""
    assert msg.header.frame_id == "map", msg.header.frame_id
    pts = sl.path_points(msg, scn.dims)
    assert len(pts) >= 2, pts
    assert math.dist(pts[0], vehicle) <= 1.5 * scn.res, (pts[0], vehicle)
    assert math.dist(pts[-1], scn.goal) <= sl.GOAL_TOLERANCE, (pts[-1], scn.goal)
    for a, b in zip(pts, pts[1:]):
        ca, cb = scn.cell_of(a), scn.cell_of(b)
        # neighbouring cells (4-/8-connected in 2D, the paper's 10 actions in 3D)
        assert max(abs(x - y) for x, y in zip(ca, cb)) <= 1, ("more than one cell apart", a, b)
        assert math.dist(a, b) <= math.sqrt(scn.dims) * scn.res + 1e-6, (a, b)
    return pts


class TruthWatch:
    """Checks every ground-truth sample against the scenario's true obstacles."""

    def __init__(self, scn, io):
        self.scn, self.io, self.seen, self.inside = scn, io, 0, []

    def __call__(self):
        cells = self.scn.true_cells()
        for w, t, p in self.io.truth[self.seen:]:
            if self.scn.inside_obstacle(p, cells):
                self.inside.append((round(t, 2), tuple(round(v, 2) for v in p), self.scn.cell_of(p)))
        self.seen = len(self.io.truth)


def run_mission(io, procs, watch, timeout=MISSION_S, stop_on_collision=True):
    """Spin until path_selector says reached/unreachable or (with stop_on_collision)
    auv_sim counts a collision."""

    def done():
        if watch is not None:
            watch()
        if any(p.popen.poll() is not None for p in procs.values()):
            return "died"
        if io.phase() in ("reached", "unreachable"):
            return io.phase()
        if stop_on_collision and io.max_collisions > 0:
            return "collision"
        return None

    return io.spin_until(done, timeout=timeout, step=0.02)


def assert_mission_ok(scn, io, procs, watch, verdict, allow_disc_contact=False):
    """The goal is reached and the vehicle's centre never entered a true obstacle cell;
    unless allow_disc_contact, auv_sim also counted no contact of the vehicle's disc."""
    ps = io.diag("path_selector")
    auv = io.diag("auv_sim")
    where = io.position()
    info = (f"verdict {verdict}; path_selector {ps}; auv_sim {auv}; truth {where}; "
            f"inside obstacle {watch.inside[:5] if watch else None}\n{outputs(procs)}")
    assert verdict == "reached", info
    # auv_sim's collision count (vehicle disc against true cells) must stay 0 ...
    io.spin_until(lambda: False, timeout=1.5)  # one more auv_sim diagnostics period
    if not allow_disc_contact:
        assert io.max_collisions == 0, info
        assert int((io.diag("auv_sim") or {}).get("collisions", "0")) == 0, info
    # ... and the vehicle's centre never entered a true obstacle cell (Python check).
    if watch is not None:
        watch()
        assert not watch.inside, info
    # ground truth at the goal: path_selector decides on its Kalman estimate, so allow
    # the estimate's error (0.25 m) on top of goal_tolerance_m.
    assert where is not None and math.dist(where, scn.goal) <= sl.GOAL_TOLERANCE + 0.25, info
    assert float(ps["distance_to_goal_m"]) <= sl.GOAL_TOLERANCE + 1e-6, info


# ---------------------------------------------------------------------------
# tests


def test_graph_has_all_four_nodes(suite, rclpy_node):
    procs = suite(PAPER_2D)
    names = lambda: {n for n, ns in rclpy_node.node.get_node_names_and_namespaces() if ns == "/"}
    ok = rclpy_node.spin_until(lambda: set(sl.NODES) <= names(), timeout=30)
    assert ok, f"graph: {rclpy_node.node.get_node_names_and_namespaces()}\n{outputs(procs)}"
    alive(procs)


def test_echo_path_frame_start_goal_steps_and_late_joiner(suite, rclpy_node, io_factory):
    from nav_msgs.msg import Path as PathMsg

    scn = sl.Scenario(PAPER_2D)
    # Subscribe before the nodes start, and run in real time (rtf 1), so the first
    # path (planned at sim t ~0) is seen before the first switch (paper_2d's first
    # new obstacle appears at t = 4 s).
    io = io_factory(scn.dims)
    t0 = time.monotonic()
    procs = suite(PAPER_2D, rtf=1.0)
    got = io.spin_until(lambda: io.paths and io.paths[0][2].poses and io.truth, timeout=FIRST_PATH_S)
    assert got, (f"within {FIRST_PATH_S}s: {len(io.paths)} /hgq/path, {len(io.truth)} ground truth\n"
                 f"{outputs(procs)}")
    print(f"first /hgq/path {time.monotonic() - t0:.2f} s after start")
    w_first, _, first = io.paths[0]
    stamp = first.header.stamp.sec + first.header.stamp.nanosec * 1e-9
    # ground truth when the path was made (its stamp, sim time), else when it arrived
    near = [(abs(t - stamp), p) for w, t, p in io.truth]
    vehicle = min(near)[1] if near and min(near)[0] < 0.2 else io.truth[0][2]
    print(f"first path stamped t={stamp:.2f}s, {len(first.poses)} poses, vehicle at {vehicle}")
    check_path_shape(scn, first, vehicle)

    # A subscriber created after the first path still gets the latest one.
    late = []
    rclpy_node.node.create_subscription(PathMsg, "/hgq/path", lambda m: late.append(m), sl.qos_latched())
    assert io.spin_until(lambda: late, timeout=15), "late joiner got no /hgq/path (transient local)"
    # The latest published before the late sample came (paths may be republished
    # meanwhile, so compare with the last one seen by the first subscriber).
    io.spin_until(lambda: False, timeout=0.5)
    assert sl.path_points(late[-1], scn.dims) == io.latest_points(), "late joiner's path differs"
    assert late[-1].header.frame_id == "map"
    alive(procs)


def test_mission_paper_2d_reaches_goal_without_collision(suite, io_factory):
    scn = sl.Scenario(PAPER_2D)
    procs = suite(PAPER_2D)
    io = io_factory(scn.dims)
    watch = TruthWatch(scn, io)
    t0 = time.monotonic()
    verdict = run_mission(io, procs, watch)
    sim_t = io.truth[-1][1] if io.truth else float("nan")
    print(f"paper_2d: {verdict} after {time.monotonic() - t0:.1f} wall s / {sim_t:.1f} sim s; "
          f"path_selector {io.diag('path_selector')}; auv_sim {io.diag('auv_sim')}")
    assert_mission_ok(scn, io, procs, watch, verdict)
    # At the goal the vehicle holds station against the current (20 s of sim time).
    n0 = len(io.truth)
    io.spin_until(lambda: io.truth and io.truth[-1][1] > io.truth[n0 - 1][1] + 20.0, timeout=30)
    held = [math.dist(p[:2], scn.goal[:2]) for _, _, p in io.truth[n0:]]
    print(f"station keeping: {len(held)} samples, farthest {max(held):.2f} m from the goal")
    assert len(held) > 50 and max(held) < 1.0, (max(held) if held else None, io.diag("path_selector"))


SONAR_HALF_FOV_DEG = 55.0  # inside the simulated sonar's 120 degrees


def in_sonar_view(io, point):
    """Whether `point` lies within the sonar's field of view from the vehicle now."""
    here, yaw = io.position(), io.yaw
    if here is None or yaw is None:
        return False
    bearing = math.atan2(point[1] - here[1], point[0] - here[0]) - yaw
    bearing = (bearing + math.pi) % (2.0 * math.pi) - math.pi
    return abs(math.degrees(bearing)) <= SONAR_HALF_FOV_DEG


def spawn_ahead(io, scn, watch, procs, min_ahead, max_ahead):
    """Drops an obstacle on the cell of a pose `min_ahead..max_ahead` m ahead of the
    vehicle along the followed /hgq/path and inside the sonar's field of view (an
    obstacle that appears ahead of the vehicle; waits up to 30 s for such a pose);
    returns (centre, cell, index of the paths seen before it, wall and sim time)."""
    j = None
    deadline = time.monotonic() + 30
    while j is None and time.monotonic() < deadline:
        watch()
        pts = io.latest_points()
        j = sl.pick_spawn(scn, pts, io.position(), min_ahead=min_ahead, max_ahead=max_ahead)
        if j is not None and not in_sonar_view(io, scn.centre(scn.cell_of(pts[j]))):
            j = None
        if j is None:
            io.spin_until(lambda: False, timeout=0.05)
    assert j is not None, f"no pose {min_ahead}-{max_ahead} m ahead of {io.position()} on {io.latest_points()}"
    pts = io.latest_points()
    vehicle = io.position()
    cell = scn.cell_of(pts[j])
    centre = scn.centre(cell)
    assert math.dist(centre, vehicle) > 1.0
    n_paths = len(io.paths)
    w0, s0 = time.monotonic(), io.sim_time
    io.spawn(centre)
    scn.spawn(centre, radius=0.5)  # auv_sim/obstacle_sensor spawn_radius_m (default.yaml)
    print(f"spawned at {centre} (cell {cell}, pose {j}/{len(pts)}), vehicle at "
          f"{tuple(round(v, 2) for v in vehicle)}, {math.dist(centre, vehicle):.2f} m away, sim t={s0:.2f}")
    return centre, cell, n_paths, w0, s0


def wait_avoiding(io, scn, watch, procs, centre, n_paths):
    """The first /hgq/path after `n_paths` that keeps clear of `centre`."""

    def avoiding():
        watch()
        for w, s, m in io.paths[n_paths:]:
            if sl.clear_of(sl.path_points(m, scn.dims), centre, 0.5):
                return (w, s, m)
        return None

    got = io.spin_until(avoiding, timeout=SPAWN_REPLAN_S, step=0.02)
    assert got, (f"no new /hgq/path clear of {centre} within {SPAWN_REPLAN_S}s "
                 f"({len(io.paths) - n_paths} new path(s)); path_selector {io.diag('path_selector')}\n"
                 f"{outputs(procs)}")
    return got


def test_two_obstacles_spawned_2_to_3_m_ahead_are_avoided_without_contact(suite, io_factory):
    """Issue 8's live case: an obstacle dropped 2-3 m ahead on the followed path, and a
    second one 2-3 m ahead on the path the first switched to, as soon as it switched
    and a pose 2-3 m ahead on it lies in the sonar's view (README, known limitations:
    an obstacle that appears outside the sonar's view can be met before it is seen).
    The mission must reach the goal with no contact of the vehicle's disc (auv_sim's
    collision count) and its centre never in a true cell."""
    scn = sl.Scenario(PAPER_2D)
    procs = suite(PAPER_2D)
    io = io_factory(scn.dims)
    watch = TruthWatch(scn, io)
    # The first spawn comes once the vehicle has left the start area (sim t > 8 s):
    # dropped at t ~1 s, 2 m ahead of the start, it pushes the detour onto the map's
    # first row, where the followed line keeps only 0.5 m from the chart's edge
    # (README, known limitations; a separate weakness from the reaction this tests).
    following = lambda: (watch() or True) and io.phase() == "following" and io.paths and io.truth \
        and io.sim_time is not None and io.sim_time > 8.0
    assert io.spin_until(following, timeout=FIRST_PATH_S), (
        f"not following: {io.diag('path_selector')}; /hgq/path samples {len(io.paths)} "
        f"(publishers seen: {io.publishers_seen('/hgq/path')}), "
        f"ground truth {'yes' if io.truth else 'none'}, sim time {io.sim_time}, "
        f"auv_sim's diagnostics {io.diag('auv_sim')}\n{outputs(procs)}")

    latencies = []
    spawned = []
    for k in range(2):
        centre, cell, n_paths, w0, s0 = spawn_ahead(io, scn, watch, procs, 2.0, 3.0)
        spawned.append((centre, cell))
        w1, s1, new = wait_avoiding(io, scn, watch, procs, centre, n_paths)
        sim_lat = (s1 - s0) if (s1 is not None and s0 is not None) else float("nan")
        latencies.append((w1 - w0, sim_lat))
        print(f"spawn {k + 1}: new path clear of it {w1 - w0:.3f} wall s, {sim_lat:.3f} sim s later")
        assert new.header.frame_id == "map"
        assert math.dist(sl.path_points(new, scn.dims)[-1], scn.goal) <= sl.GOAL_TOLERANCE
        assert io.max_collisions == 0, f"contact before spawn {k + 1} was avoided: {io.diag('auv_sim')}"

    verdict = run_mission(io, procs, watch)
    print(f"after the spawns: {verdict}; path_selector {io.diag('path_selector')}; "
          f"auv_sim {io.diag('auv_sim')}; safety {io.diag('path_selector: safety')}")
    assert int(io.diag("path_selector").get("switches", "0")) >= 2, io.diag("path_selector")
    assert_mission_ok(scn, io, procs, watch, verdict)
    for centre, cell in spawned:
        assert not [x for x in watch.inside if x[2] == cell], f"entered the spawned cell {cell}"


def test_namespace_moves_every_suite_topic(launch, binary, rclpy_node):
    """`-r __ns:=/auv1` on every node: the suite's topics live under /auv1 (the
    planners plan there), none is left at the root; /clock, /tf, /rosout and
    /diagnostics stay global as in ROS."""
    from nav_msgs.msg import Path as PathMsg

    extra = {n: ["-r", "__ns:=/auv1"] for n in sl.NODES}
    procs = {}
    for name, argv in sl.suite_commands(SMALL_2D, rtf=RTF, bins=binary("auv_sim").parent, extra=extra):
        procs[name] = launch(argv, name=name)
    got = []
    rclpy_node.node.create_subscription(PathMsg, "/auv1/hgq/path", got.append, sl.qos_latched())
    ok = rclpy_node.spin_until(lambda: got and len(got[-1].poses) >= 2, timeout=FIRST_PATH_S)
    assert ok, f"no /auv1/hgq/path\n{outputs(procs)}"
    alive(procs)
    topics = dict(rclpy_node.node.get_topic_names_and_types())
    for t in ["auv/odom", "auv/cmd_vel", "sonar/detections", "hgq/path", "hgq/block_route", "hgq/obstacles"]:
        assert "/auv1/" + t in topics, (t, sorted(topics))
        assert "/" + t not in topics, (t, sorted(topics))
    assert "/clock" in topics


def test_3d_paper_3d_300_reaches_goal_with_varying_z(suite, io_factory):
    scn = sl.Scenario(PAPER_3D)
    assert scn.dims == 3
    procs = suite(PAPER_3D)
    io = io_factory(scn.dims)
    assert io.spin_until(lambda: io.paths and io.paths[0][2].poses and io.truth, timeout=FIRST_PATH_S), \
        outputs(procs)
    pts = check_path_shape(scn, io.paths[0][2], io.truth[-1][2])
    zs = {round(p[2], 6) for p in pts}
    assert len(zs) > 1, f"all z equal: {zs}"
    # The random obstacles are drawn by the Rust RNG: collisions come from auv_sim only.
    verdict = run_mission(io, procs, None, stop_on_collision=False)
    auv = io.diag("auv_sim") or {}
    print(f"paper_3d_300: {verdict}; path_selector {io.diag('path_selector')}; auv_sim {auv}")
    assert verdict == "reached", f"verdict {verdict}; auv_sim {auv}\n{outputs(procs)}"
    # The vehicle's centre never enters a true obstacle cell. (Its 0.3 m disc may still
    # graze a cell edge in 3D with noise: see the README's known limitations.)
    assert float(auv.get("min_clearance_m", "0")) > 0.0, f"auv_sim {auv}\n{outputs(procs)}"
    print(f"paper_3d_300 disc contacts (auv_sim collisions): {auv.get('collisions')}")
    assert len(io.truth[-1][2]) == 3 and abs(io.truth[-1][2][2] - scn.goal[2]) <= sl.GOAL_TOLERANCE + 0.25


# ---------------------------------------------------------------------------
# launch_scripts/sim.sh


def sim_sh_env(ros_env, tmp_path, name):
    env = dict(ros_env)
    env["HGQ_PREBUILT"] = "1"
    env["HGQ_TARGET_DIR"] = str(sl.target_dir())
    env["HGQ_LOG_DIR"] = str(tmp_path / f"log-{name}")
    return env


def test_sim_sh_small_scenario_exits_zero(launch, ros_env, tmp_path, binary):
    binary("hgq_monitor")
    p = launch([SIM_SH, "--scenario", SMALL_2D, "--rtf", "5", "--timeout", "300"],
               env=sim_sh_env(ros_env, tmp_path, "ok"), name="sim_sh")
    try:
        rc = p.wait(timeout=360)
    except subprocess.TimeoutExpired:
        pytest.fail(f"sim.sh did not finish in 360 s\n{p.output()[-3000:]}")
    out = p.output()
    print(out[-1500:])
    assert rc == 0, out[-3000:]
    assert "phase=" in out and re.search(r"phase=(following|reached)", out), out[-3000:]
    assert "goal reached" in out


def test_sim_sh_unreachable_scenario_fails(launch, ros_env, tmp_path, binary):
    binary("hgq_monitor")
    p = launch([SIM_SH, "--scenario", UNREACHABLE_2D, "--rtf", "5", "--timeout", "120"],
               env=sim_sh_env(ros_env, tmp_path, "unreachable"), name="sim_sh")
    try:
        rc = p.wait(timeout=200)
    except subprocess.TimeoutExpired:
        pytest.fail(f"sim.sh did not finish in 200 s\n{p.output()[-3000:]}")
    out = p.output()
    print(out[-1500:])
    assert rc != 0, out[-3000:]
    assert rc == 2, f"expected hgq_monitor's 'unreachable' status 2, got {rc}\n{out[-3000:]}"
    assert "unreachable" in out.lower(), out[-3000:]


def test_sim_sh_sigterm_leaves_no_nodes(launch, ros_env, tmp_path, binary):
    binary("hgq_monitor")
    p = launch([SIM_SH, "--scenario", PAPER_2D, "--rtf", "1", "--timeout", "0", "--forever"],
               env=sim_sh_env(ros_env, tmp_path, "sigterm"), name="sim_sh")
    assert p.wait_for_output("phase=", timeout=90), p.output()[-3000:]
    pids = {name: int(pid) for name, pid in re.findall(r"started (\w+) \(pid (\d+)", p.output())}
    assert set(sl.NODES) <= set(pids), pids
    pids["hgq_monitor"] = None  # started without a 'started' line; found via /proc below
    for name, pid in pids.items():
        if pid is not None:
            assert Path(f"/proc/{pid}").exists(), (name, pid)
    children = _children(p.pid)
    p.signal(signal.SIGTERM)  # sim.sh only, not its process group
    rc = p.wait(timeout=30)
    assert rc == 143, (rc, p.output()[-2000:])
    time.sleep(0.5)
    left = [(n, pid) for n, pid in pids.items() if pid is not None and _alive(pid)]
    left += [("child", c) for c in children if _alive(c)]
    assert not left, f"processes left behind: {left}\n{p.output()[-2000:]}"


def _children(pid):
    out = []
    try:
        for t in Path(f"/proc/{pid}/task").iterdir():
            out += [int(c) for c in (t / "children").read_text().split()]
    except OSError:
        pass
    return out


def _alive(pid):
    try:
        st = Path(f"/proc/{pid}/stat").read_text()
    except OSError:
        return False
    return st.rsplit(")", 1)[1].split()[0] != "Z"
