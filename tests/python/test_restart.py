"""Restarts keep the mission (issue 12, part 3): a planner killed with SIGKILL
mid-mission and started again 2 s later gets the mission's goal back from the
other planner's latched `hgq/goal` and the vehicle still reaches it. The goal is
not the scenario's: it came on the navigate_to_pose action, so a restarted node
that fell back to its scenario would drive elsewhere. Run inside
launch_scripts/isolated.sh.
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
from test_navigate import Nav, wait_ready  # noqa: E402
from test_suite import alive, outputs  # noqa: E402

SMALL_2D = sl.TEST_SCENARIOS / "small_2d.yaml"  # the scenario's goal: (8.5, 8.5)
GOAL = (8.5, 4.5)  # behind the wall x = 4..5, y = 2..7


@pytest.mark.parametrize("victim", ["path_selector", "block_planner"])
def test_a_planner_killed_mid_mission_comes_back_to_the_same_goal(victim, launch, binary, rclpy_node):
    argv = dict(sl.suite_commands(SMALL_2D, rtf=1.0, bins=binary("auv_sim").parent))
    procs = {name: launch(a, name=name) for name, a in argv.items()}
    io = sl.SuiteIO(rclpy_node.node, rclpy_node.executor)
    nav = Nav(rclpy_node)
    wait_ready(rclpy_node, io, procs, nav)
    nav.send(*GOAL)
    t0 = time.monotonic()
    assert io.spin_until(lambda: io.latest_points() and math.dist(io.latest_points()[-1], GOAL) < 0.5, 20.0), (
        io.latest_points(), outputs(procs))
    rclpy_node.spin_for(4.0)
    start = io.position()
    os.kill(procs[victim].pid, signal.SIGKILL)
    procs[victim].wait(timeout=10)
    rclpy_node.spin_for(2.0)
    procs[victim] = launch(argv[victim], name=f"{victim}-restarted")
    # The restarted node takes the mission's goal from hgq/goal, and the vehicle
    # gets there.
    ok = io.spin_until(
        lambda: io.phase() == "reached" and math.dist(io.position(), GOAL) <= sl.GOAL_TOLERANCE + 0.2, 120.0
    )
    alive(procs)
    assert ok, f"not reached: at {io.position()}, phase {io.phase()}\n{outputs(procs)}"
    assert math.dist(start, GOAL) > 1.0, "killed too late to matter"
    log = procs[victim].output()
    if victim == "path_selector":
        assert "from hgq/goal" in log, log[-2000:]
    else:
        assert "taken by path_selector" in log, log[-2000:]
    assert io.max_collisions == 0, io.diag("auv_sim")
    print(f"{victim}: killed at {start}, reached {GOAL} {time.monotonic() - t0:.1f} s after the goal")


def test_a_simulator_restart_is_a_time_jump_and_the_mission_goes_on(launch, binary, rclpy_node, tmp_path):
    """auv_sim killed and restarted: /clock starts again from 0 and the vehicle is
    back at the start. The planners reset their time-based state (the clock went
    back), obstacle_sensor's scans resume at once, and the goal is reached. The run,
    recorded by hgq_record (on wall time), replays identical through the journals,
    the clock jump included."""
    bag = tmp_path / "restart.mcap"
    recorder = launch([binary("hgq_record"), "-o", str(bag)], name="hgq_record")
    rclpy_node.spin_for(1.0)  # its readers discovered before the suite writes
    # The simulation holds 2 s at each start (as sim.sh --record): the recorder
    # matches the new auv_sim's writers before its first odometry.
    argv = dict(sl.suite_commands(SMALL_2D, rtf=2.0, bins=binary("auv_sim").parent,
                                  extra={"auv_sim": ["-p", "start_delay_s:=2.0"]}))
    procs = {name: launch(a, name=name) for name, a in argv.items()}
    io = sl.SuiteIO(rclpy_node.node, rclpy_node.executor)
    nav = Nav(rclpy_node)
    wait_ready(rclpy_node, io, procs, nav)
    nav.send(*GOAL)
    assert io.spin_until(lambda: io.sim_time and io.sim_time > 8.0, 30.0), io.sim_time
    before = io.position()
    n_paths = len(io.paths)
    os.kill(procs["auv_sim"].pid, signal.SIGKILL)
    procs["auv_sim"].wait(timeout=10)
    rclpy_node.spin_for(1.0)
    procs["auv_sim"] = launch(argv["auv_sim"], name="auv_sim-restarted")
    assert io.spin_until(lambda: io.sim_time is not None and io.sim_time < 5.0, 20.0), io.sim_time
    ok = io.spin_until(
        lambda: io.phase() == "reached" and math.dist(io.position(), GOAL) <= sl.GOAL_TOLERANCE + 0.2, 120.0
    )
    alive(procs)
    assert ok, f"not reached after the restart: at {io.position()}, phase {io.phase()}\n{outputs(procs)}"
    assert math.dist(before, (1.5, 1.5)) > 1.0, "restarted before it had moved"
    for name in ("path_selector", "block_planner"):
        assert "the clock went back" in procs[name].output(), procs[name].output()[-2000:]
    # A new plan from the start after the restart.
    assert len(io.paths) > n_paths
    first_after = sl.path_points(io.paths[n_paths][2], 2)
    assert math.dist(first_after[0], (1.5, 1.5)) <= 1.5, first_after[:2]
    assert io.max_collisions == 0, io.diag("auv_sim")
    recorder.signal(signal.SIGINT)
    assert recorder.popen.wait(timeout=30) == 0, recorder.output()
    r = subprocess.run([str(binary("hgq")), "replay", str(bag), "--check", "--scenario", str(SMALL_2D)],
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stdout + r.stderr
    assert "replay: identical (block routes, obstacles; paths, commands, switches)" in r.stdout, r.stdout
    for who, what in (("block_planner", "updates"), ("path_selector", "ticks")):
        f = re.search(who + r" journal: (\d+) of (\d+) " + what + " followed", r.stdout)
        assert f and f.group(1) == f.group(2) and int(f.group(1)) > 0, r.stdout


SMALL_2D_DRIFT = sl.TEST_SCENARIOS / "small_2d_drift.yaml"  # small_2d, odometry drifting 0.1 m/sqrt(s)


def _vec(s):
    """A diagnostics value `[x, y, z]`."""
    return [float(v) for v in s.strip("[]").split(",")]


def test_a_restarted_path_selector_starts_from_block_planners_drift(launch, binary, rclpy_node):
    """path_selector killed once the odometry has drifted by some 0.4 m: the
    restarted node's map -> odom on /tf is block_planner's drift estimate
    (hgq/odom_drift) over the 3 s from its first transform, not zero, and follows
    it while the drift grows. With a
    drift near half a cell, an estimate learned again from zero takes the
    returns of the wall's cells for their neighbours' and stays off (0.5 m off
    after 3 s when the hand-over is cut out)."""
    from diagnostic_msgs.msg import DiagnosticArray
    from tf2_msgs.msg import TFMessage

    argv = dict(sl.suite_commands(SMALL_2D_DRIFT, rtf=2.0, bins=binary("auv_sim").parent))
    procs = {name: launch(a, name=name) for name, a in argv.items()}
    io = sl.SuiteIO(rclpy_node.node, rclpy_node.executor)
    tf = []  # (wall, (x, y)) of map -> odom (path_selector's -drift)
    upper = []  # (wall, (x, y)) of block_planner's drift, from its diagnostics

    def on_tf(m):
        for t in m.transforms:
            if t.child_frame_id.endswith("odom"):
                tf.append((time.monotonic(), (t.transform.translation.x, t.transform.translation.y)))

    def on_diag(m):
        for st in m.status:
            vals = {kv.key: kv.value for kv in st.values}
            if st.name == "block_planner" and "odom_drift_m" in vals:
                upper.append((time.monotonic(), tuple(_vec(vals["odom_drift_m"])[:2])))

    rclpy_node.node.create_subscription(TFMessage, "/tf", on_tf, sl.qos_reliable(100))
    rclpy_node.node.create_subscription(DiagnosticArray, "/diagnostics", on_diag, sl.qos_reliable(50))

    assert io.spin_until(lambda: upper and math.hypot(*upper[-1][1]) > 0.4, 90.0), (
        upper[-1:], io.sim_time, outputs(procs))
    alive(procs)
    os.kill(procs["path_selector"].pid, signal.SIGKILL)
    procs["path_selector"].wait(timeout=10)
    rclpy_node.spin_for(1.0)
    before = upper[-1][1]
    killed_at = time.monotonic()
    procs["path_selector"] = launch(argv["path_selector"], name="path_selector-restarted")
    assert io.spin_until(lambda: tf and tf[-1][0] > killed_at, 20.0), outputs(procs)
    first = next(x for x in tf if x[0] > killed_at)
    rclpy_node.spin_for(3.5)
    alive(procs)

    def upper_at(t):
        return min(upper, key=lambda u: abs(u[0] - t))[1]

    # Each transform of the restarted node against block_planner's drift nearest in time.
    after = [x for x in tf if first[0] <= x[0] <= first[0] + 3.0]
    gaps = [math.dist(p, (-upper_at(t)[0], -upper_at(t)[1])) for t, p in after]
    print(f"block_planner's drift {before} at the restart, {upper_at(after[-1][0])} 3 s after "
          f"path_selector's first /tf; path_selector's map->odom first {first[1]}, after 3 s "
          f"{after[-1][1]}; off by at most {max(gaps):.3f} m over {len(gaps)} transforms")
    log = procs["path_selector"].output()
    assert "taken from block_planner" in log, log[-3000:]
    assert len(gaps) >= 4, after
    # The hand-over itself: the first transform is block_planner's drift at the
    # restart, and the restarted node follows block_planner's newer estimates while
    # its own is unsettled (ChartDrift::is_following): 0.013 m off at most with two
    # loaded cores. Taking one sample and then learning alone trailed the fast drift
    # by 0.16-0.20 m in full CI runs; an estimate from zero is 0.5 m off.
    start_gap = math.dist(first[1], (-before[0], -before[1]))
    assert start_gap < 0.15, (start_gap, first, before)
    assert max(gaps) < 0.1, (gaps, after)
    assert math.hypot(*after[-1][1]) > 0.3, after[-1]


SMALL_2D_NEW = sl.TEST_SCENARIOS / "small_2d_new.yaml"  # small_2d with 3 obstacles the chart lacks


def _xy(msg):
    return [(p[0], p[1]) for p in sl.cloud_xyz(msg)]


def test_a_restarted_block_planner_takes_back_the_obstacles_it_had_confirmed(launch, binary, rclpy_node):
    """block_planner killed with SIGKILL once it has confirmed obstacles the chart
    lacks: the restarted node takes them back from path_selector's latched
    hgq/held_obstacles, so its /hgq/obstacles holds them again (count and
    positions) within about a second of its first, instead of confirming them one
    by one again; path_selector plans on the restarted node's route and the
    vehicle reaches the goal without contact."""
    from sensor_msgs.msg import PointCloud2

    argv = dict(sl.suite_commands(SMALL_2D_NEW, rtf=1.0, bins=binary("auv_sim").parent))
    procs = {name: launch(a, name=name) for name, a in argv.items()}
    io = sl.SuiteIO(rclpy_node.node, rclpy_node.executor)
    clouds = []  # (wall, [(x, y)])
    rclpy_node.node.create_subscription(
        PointCloud2, "/hgq/obstacles", lambda m: clouds.append((time.monotonic(), _xy(m))), sl.qos_latched())
    held = []  # (wall, [(x, y)]): path_selector's hgq/held_obstacles
    rclpy_node.node.create_subscription(
        PointCloud2, "/hgq/held_obstacles", lambda m: held.append((time.monotonic(), _xy(m))), sl.qos_latched())
    nav = Nav(rclpy_node)
    wait_ready(rclpy_node, io, procs, nav)
    nav.send(*GOAL)

    def known():
        return int((io.diag("block_planner") or {}).get("known_obstacles", "0"))

    assert io.spin_until(lambda: known() >= 2, 40.0), (known(), outputs(procs))
    # The latched cloud that says so (it can reach this reader after the diagnostics
    # do: seen empty 1 s later once, on a loaded machine).
    assert io.spin_until(lambda: clouds and len(clouds[-1][1]) >= 2, 20.0), (
        known(), len(clouds), outputs(procs))
    rclpy_node.spin_for(1.0)
    before = clouds[-1][1]
    print(f"held by path_selector at the kill: {held[-1][1] if held else None}")
    start = io.position()
    os.kill(procs["block_planner"].pid, signal.SIGKILL)
    procs["block_planner"].wait(timeout=10)
    rclpy_node.spin_for(2.0)
    selector_log_at = len(procs["path_selector"].output())
    restarted_at = time.monotonic()
    procs["block_planner"] = launch(argv["block_planner"], name="block_planner-restarted")
    assert io.spin_until(lambda: clouds[-1][0] > restarted_at, 20.0), outputs(procs)
    first = next(c for c in clouds if c[0] > restarted_at)
    rclpy_node.spin_for(1.5)

    def cell(p):
        return (math.floor(p[0]), math.floor(p[1]))

    def holds_before(pts):
        """Each obstacle of before has a point in pts within 0.35 m, about a third of
        a cell (an estimate of few hits moves by a few tenths with the returns
        since), its own unless two of before lie in one cell: a second track in a
        cell is taken back into the first, wherever in the cell the merged
        estimate lies (seen in CI: (6.58, 8.24) and (6.56, 8.68) came back as one
        at (6.61, 8.55); (6.47, 8.68) and (6.61, 8.29) as one at (6.41, 8.61),
        0.37 m from the second). pts may hold more: obstacles first confirmed
        since the restart."""
        left = list(pts)
        taken = {}  # cell of before -> the point of pts that holds it
        for b in before:
            near = [a for a in left if math.dist(a, b) < 0.35]
            if near:
                a = min(near, key=lambda a: math.dist(a, b))
                left.remove(a)
                taken[cell(b)] = a
            elif cell(b) not in taken:
                return False
        return True

    after = [c for c in clouds if first[0] <= c[0] <= first[0] + 1.2]
    print(f"before the kill: {len(before)} obstacles {before}; after the restart, within 1.2 s of its first "
          f"/hgq/obstacles ({len(first[1])} points): {[len(c[1]) for c in after]} points")
    log = procs["block_planner"].output()
    print([ln for ln in log.splitlines() if "obstacle" in ln][:4])
    assert "taken back from path_selector" in log, log[-3000:]
    assert any(holds_before(c[1]) for c in after), (before, after)
    ok = io.spin_until(
        lambda: io.phase() == "reached" and math.dist(io.position(), GOAL) <= sl.GOAL_TOLERANCE + 0.2, 120.0
    )
    alive(procs)
    assert ok, f"not reached: at {io.position()}, phase {io.phase()}\n{outputs(procs)}"
    assert math.dist(start, GOAL) > 1.0, "killed too late to matter"
    # Taken back, not confirmed again: the restarted node's confirmations are
    # of obstacles it did not hold before.
    taken = next(c for c in after if holds_before(c[1]))
    print(f"held again {taken[0] - first[0]:.2f} s after the restarted node's first /hgq/obstacles: "
          f"{len(taken[1])} points, {len(taken[1]) - len(before)} new since the restart")
    assert len(taken[1]) - len(before) <= log.count("new obstacle(s) confirmed"), (taken, log[-3000:])
    # path_selector took the restarted node's route (it planned on a block route after the restart).
    selector_after = procs["path_selector"].output()[selector_log_at:]
    # path_selector takes the restarted node's route: it plans on it, or it is the
    # route it follows already; one for the scenario's goal (before the restarted
    # node took the mission's) is set aside until the mission's comes.
    routes = [ln for ln in selector_after.splitlines() if "block route" in ln or "route_goal" in ln]
    print("path_selector after the restart:", routes[:4])
    assert "not followed" not in selector_after or "route_goal resolved" in selector_after, selector_after[-3000:]
    assert "planning failed" not in selector_after, selector_after[-3000:]
    assert io.max_collisions == 0, io.diag("auv_sim")


def test_a_restarted_obstacle_sensor_releases_no_obstacle_twice(launch, binary, rclpy_node):
    """obstacle_sensor killed with SIGKILL after three new obstacles appeared (two
    timed at 0.5 s, one by the vehicle's nearness) and started again 1 s later: it
    takes them from auv_sim's latched sim/world_changes, so it holds all three
    before its own schedule runs and announces none of them again; the one timed
    at 25 s, after the restart, it releases once."""
    from visualization_msgs.msg import MarkerArray

    argv = dict(sl.suite_commands(SMALL_2D_NEW, rtf=2.0, bins=binary("auv_sim").parent))
    procs = {name: launch(a, name=name) for name, a in argv.items()}
    io = sl.SuiteIO(rclpy_node.node, rclpy_node.executor)
    markers = []  # (wall, cells) of /sim/obstacles
    rclpy_node.node.create_subscription(
        MarkerArray, "/sim/obstacles",
        lambda m: markers.append((time.monotonic(), sum(len(k.points) for k in m.markers))), sl.qos_latched())
    wall, new = 5, 4  # the charted wall's cells; the scenario's new obstacles, one cell each
    assert io.spin_until(lambda: io.sim_time and io.sim_time > 6.0, 40.0), (io.sim_time, outputs(procs))
    assert markers and markers[-1][1] == wall + 3, (markers[-3:], procs["obstacle_sensor"].output()[-3000:])
    os.kill(procs["obstacle_sensor"].pid, signal.SIGKILL)
    procs["obstacle_sensor"].wait(timeout=10)
    rclpy_node.spin_for(1.0)
    restarted_at = time.monotonic()
    procs["obstacle_sensor"] = launch(argv["obstacle_sensor"], name="obstacle_sensor-restarted")
    assert io.spin_until(lambda: "taken from auv_sim" in procs["obstacle_sensor"].output(), 20.0), outputs(procs)
    rclpy_node.spin_for(1.0)
    restarted_sim = io.sim_time
    assert restarted_sim < 24.0, f"restarted too late for the 25 s obstacle: {restarted_sim}"
    # Its /sim/obstacles (latched: the rclpy reader gets the newest once matched).
    assert io.spin_until(lambda: markers[-1][0] > restarted_at and markers[-1][1] == wall + 3, 10.0), markers[-3:]
    log = procs["obstacle_sensor"].output()
    # Taken from auv_sim's record (one latched sample or more: each adds what is new).
    taken = sum(int(n) for n in re.findall(r"(\d+) released dynamic obstacle\(s\) and 0 spawned cell\(s\) taken", log))
    assert taken == 3, log[-3000:]
    assert "dynamic obstacle appeared" not in log, log[-3000:]
    # The late one: released by the restarted sensor, once.
    assert io.spin_until(lambda: io.sim_time and io.sim_time > 27.0, 40.0), io.sim_time
    alive(procs)
    log = procs["obstacle_sensor"].output()
    assert log.count("dynamic obstacle appeared") == 1, log[-3000:]
    assert markers[-1][1] == wall + new, markers[-3:]
    print(f"obstacle_sensor restarted at sim {restarted_sim:.1f} s: held {wall + 3} cells at once, "
          f"{markers[-1][1]} after the 25 s release; its releases: {log.count('dynamic obstacle appeared')}")
