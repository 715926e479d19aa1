"""The navigate_to_pose action (nav2_msgs/action/NavigateToPose, Jazzy) and the
hgq/get_plan service (nav_msgs/srv/GetPlan), driven from real rclpy against the
whole suite (issue 10, parts 1 and 2).

nav2_msgs' Python type support is generated into tests/.venv by
tests/setup_venv.sh (tests/interfaces/build.py). Run inside
launch_scripts/isolated.sh. Every wait is bounded (wall seconds, generous).
"""

import math
import sys
import time
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parent))
import suite_lib as sl  # noqa: E402
from test_suite import alive, outputs  # noqa: E402

SMALL_2D = sl.TEST_SCENARIOS / "small_2d.yaml"
UNREACHABLE_2D = sl.TEST_SCENARIOS / "unreachable_2d.yaml"
RTF = 4.0
READY_S = 90.0
MISSION_S = 240.0

# Jazzy's NavigateToPose passes the failing step's code through; hgq's are the
# planner's (nav2_msgs/action/ComputePathToPose).
GOAL_OUTSIDE_MAP, GOAL_OCCUPIED, NO_VALID_PATH, UNKNOWN = 204, 206, 208, 200


@pytest.fixture
def suite(launch, binary):
    def start(scenario, rtf=RTF):
        procs = {}
        for name, argv in sl.suite_commands(scenario, rtf=rtf, bins=binary("auv_sim").parent):
            procs[name] = launch(argv, name=name)
        return procs

    return start


class Nav:
    """An rclpy NavigateToPose client with its feedback log."""

    def __init__(self, helper, name="/navigate_to_pose"):
        from nav2_msgs.action import NavigateToPose
        from rclpy.action import ActionClient

        self.h, self.T = helper, NavigateToPose
        self.client = ActionClient(helper.node, NavigateToPose, name)
        self.feedback = []  # (wall, feedback)

    def ready(self, timeout=READY_S):
        return self.client.wait_for_server(timeout_sec=timeout)

    def send(self, x, y, frame="map"):
        g = self.T.Goal()
        g.pose.header.frame_id = frame
        g.pose.pose.position.x, g.pose.pose.position.y = float(x), float(y)
        g.pose.pose.orientation.w = 1.0
        g.behavior_tree = "ignored.xml"
        fut = self.client.send_goal_async(
            g, feedback_callback=lambda m: self.feedback.append((time.monotonic(), m.feedback))
        )
        self.h.executor.spin_until_future_complete(fut, timeout_sec=30.0)
        assert fut.done(), "no answer to send_goal"
        handle = fut.result()
        assert handle.accepted, "hgq accepts every goal and ends refused ones with a code"
        return handle

    def result(self, handle, timeout):
        fut = handle.get_result_async()
        self.h.executor.spin_until_future_complete(fut, timeout_sec=timeout)
        assert fut.done(), f"no result within {timeout} s"
        r = fut.result()
        return r.status, r.result


def wait_ready(helper, io, procs, nav):
    """The suite has planned its scenario goal and the action server is up."""
    assert nav.ready(), f"navigate_to_pose server not found\n{outputs(procs)}"
    ok = io.spin_until(lambda: io.phase() == "following" and io.latest_path() is not None, READY_S)
    alive(procs)
    assert ok, f"the suite did not start following (phase {io.phase()})\n{outputs(procs)}"


def test_a_navigate_to_pose_goal_runs_to_success_with_feedback(suite, rclpy_node, launch):
    from action_msgs.msg import GoalStatus

    procs = suite(SMALL_2D, rtf=1.0)  # real time: feedback is counted in wall time
    io = sl.SuiteIO(rclpy_node.node, rclpy_node.executor)
    nav = Nav(rclpy_node)
    wait_ready(rclpy_node, io, procs, nav)
    goal = (8.5, 1.5)  # not the scenario's (8.5, 8.5): the action sets it
    handle = nav.send(*goal)
    status, result = nav.result(handle, MISSION_S)
    alive(procs)
    assert status == GoalStatus.STATUS_SUCCEEDED, (status, result.error_code, result.error_msg)
    assert result.error_code == 0 and result.error_msg == ""
    p = io.position()
    assert math.dist(p, goal) <= sl.GOAL_TOLERANCE + 0.2, p
    # Feedback at >= 1 Hz (wall), with the fields Nav2 clients read.
    fb = nav.feedback
    assert len(fb) >= 5, len(fb)
    gaps = [b[0] - a[0] for a, b in zip(fb, fb[1:])]
    assert max(gaps) <= 1.0 + 0.5, f"feedback gap {max(gaps):.2f} s"
    first, last = fb[0][1], fb[-1][1]
    assert first.current_pose.header.frame_id == "map"
    assert first.distance_remaining > last.distance_remaining
    assert first.distance_remaining >= math.dist((1.5, 1.5), goal) - 1.0
    t = [f.navigation_time.sec + f.navigation_time.nanosec * 1e-9 for _, f in fb]
    assert t == sorted(t) and t[-1] > t[0]
    eta = [f.estimated_time_remaining.sec for _, f in fb]
    assert eta[0] >= eta[-1]
    assert all(f.number_of_recoveries >= 0 for _, f in fb)
    # block_planner took the action's goal too (latched hgq/goal): the route ends
    # in the goal's block.
    assert io.spin_until(lambda: io.phase() == "reached", 10.0)


def test_refused_goals_end_with_nav2_error_codes_and_the_mission_goes_on(
    suite, rclpy_node, launch
):
    from action_msgs.msg import GoalStatus

    procs = suite(UNREACHABLE_2D)
    io = sl.SuiteIO(rclpy_node.node, rclpy_node.executor)
    nav = Nav(rclpy_node)
    assert nav.ready(), outputs(procs)
    assert io.spin_until(lambda: io.phase() not in (None, "waiting_for_odometry"), READY_S)
    for goal, code, words in [
        ((30.0, 2.0), GOAL_OUTSIDE_MAP, "outside the map"),
        ((7.5, 7.5), GOAL_OCCUPIED, "obstacle"),
        ((8.5, 8.5), NO_VALID_PATH, "cannot be reached"),
        ((float("nan"), 2.0), GOAL_OUTSIDE_MAP, "not finite"),
    ]:
        status, result = nav.result(nav.send(*goal), 30.0)
        assert status == GoalStatus.STATUS_ABORTED, (goal, status)
        assert result.error_code == code, (goal, result.error_code, result.error_msg)
        assert words in result.error_msg, (goal, result.error_msg)
    status, result = nav.result(nav.send(2.5, 2.5, frame="odom"), 30.0)
    assert (status, result.error_code) == (GoalStatus.STATUS_ABORTED, 202), result.error_msg
    # A reachable goal after all that still works.
    status, result = nav.result(nav.send(2.5, 5.5), MISSION_S)
    alive(procs)
    assert status == GoalStatus.STATUS_SUCCEEDED, (status, result.error_msg, outputs(procs))


def test_cancel_holds_station_and_a_new_goal_preempts(suite, rclpy_node, launch):
    from action_msgs.msg import GoalStatus

    procs = suite(SMALL_2D, rtf=1.0)
    io = sl.SuiteIO(rclpy_node.node, rclpy_node.executor)
    nav = Nav(rclpy_node)
    wait_ready(rclpy_node, io, procs, nav)
    first = nav.send(8.5, 1.5)
    # Preempted by a second goal: the first ends aborted, the second runs.
    rclpy_node.spin_for(2.0)
    second = nav.send(1.5, 8.5)
    status, result = nav.result(first, 30.0)
    assert status == GoalStatus.STATUS_ABORTED, status
    assert "preempted" in result.error_msg, result.error_msg
    # Move for a while, then cancel: the vehicle stops where it is.
    assert io.spin_until(lambda: io.phase() == "following", 30.0)
    rclpy_node.spin_for(3.0)
    fut = second.cancel_goal_async()
    rclpy_node.executor.spin_until_future_complete(fut, timeout_sec=30.0)
    assert fut.done() and len(fut.result().goals_canceling) == 1, "cancel refused"
    status, _ = nav.result(second, 30.0)
    assert status == GoalStatus.STATUS_CANCELED, status
    assert io.spin_until(lambda: io.phase() == "stopped", 10.0), io.phase()
    at_cancel = io.position()
    rclpy_node.spin_for(10.0)
    alive(procs)
    held = io.position()
    assert math.dist(at_cancel, held) <= 1.0, (at_cancel, held)
    assert io.phase() == "stopped"
    assert math.dist(held, (1.5, 8.5)) > 1.0, "it went on to the goal"


def test_get_plan_returns_a_path_without_moving_the_vehicle(suite, rclpy_node, launch):
    from nav_msgs.srv import GetPlan

    procs = suite(SMALL_2D)
    io = sl.SuiteIO(rclpy_node.node, rclpy_node.executor)
    client = rclpy_node.node.create_client(GetPlan, "/hgq/get_plan")
    assert client.wait_for_service(timeout_sec=READY_S), outputs(procs)
    assert io.spin_until(lambda: io.latest_path() is not None, READY_S), outputs(procs)
    followed = [tuple(p) for p in io.latest_points()]
    n_paths = len(io.paths)

    def ask(start, goal, frame="map"):
        req = GetPlan.Request()
        if start is not None:
            req.start.header.frame_id = frame
            req.start.pose.position.x, req.start.pose.position.y = start
        req.goal.header.frame_id = frame
        req.goal.pose.position.x, req.goal.pose.position.y = goal
        resp = rclpy_node.call(client, req, timeout=30.0)
        assert resp is not None, "no answer from hgq/get_plan"
        return resp.plan

    scn = sl.Scenario(SMALL_2D)
    plan = ask((8.5, 1.5), (1.5, 8.5))
    assert plan.header.frame_id == "map"
    pts = [(p.pose.position.x, p.pose.position.y) for p in plan.poses]
    assert len(pts) >= 8
    assert math.dist(pts[0], (8.5, 1.5)) < 1e-6 and math.dist(pts[-1], (1.5, 8.5)) < 1e-6
    for p in pts:
        assert not scn.inside_obstacle(p), p
    for a, b in zip(pts, pts[1:]):
        assert math.dist(a, b) <= math.sqrt(2) + 1e-6
    # An empty start: from the vehicle's estimate.
    here = io.position()
    mine = [(p.pose.position.x, p.pose.position.y) for p in ask(None, (8.5, 1.5)).poses]
    assert mine and math.dist(mine[0], here) <= 2.0, (mine[:1], here)
    # Bad requests: an empty plan (and a logged reason).
    assert ask((8.5, 1.5), (30.0, 1.0)).poses == []
    assert ask((8.5, 1.5), (4.5, 4.5)).poses == []  # inside the wall
    assert ask((8.5, 1.5), (2.5, 2.5), frame="odom").poses == []
    # Nothing moved: the followed path is the same, no new one was published
    # because of the requests, and the goal is the scenario's.
    rclpy_node.spin_for(1.0)
    assert [tuple(p) for p in sl.path_points(io.paths[n_paths - 1][2], 2)] == followed
    assert all(
        math.dist(sl.path_points(m, 2)[-1], (8.5, 8.5)) <= sl.GOAL_TOLERANCE
        for _, _, m in io.paths
    )
    alive(procs)
    log = procs["path_selector"].output()
    assert "hgq/get_plan: no plan" in log and "outside the map" in log, log[-2000:]
