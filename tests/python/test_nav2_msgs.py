"""nav2_msgs/action/NavigateToPose (ROS 2 Jazzy) as generated into tests/.venv by
tests/setup_venv.sh (tests/interfaces/build.py) from tests/interfaces/nav2_msgs.

* The generated classes have exactly Jazzy's fields, types and constants, and the type
  hashes of Jazzy's nav2_msgs (the hash of the full action is what every Jazzy build of
  navigation2 computes for it; it was checked against an independent public listing).
* Goal, result and feedback (and the action's wrapper messages) round-trip through
  rclpy.serialization with distinct values in every field, and the CDR layout of the
  result and feedback is the one Fast CDR gives those fields in that order.
* An rclpy ActionServer and ActionClient in one process exchange a goal, feedback and a
  result over Fast DDS, and a second goal is cancelled (DDS: run inside isolated.sh).
"""

import json
import struct
import sys
import threading
import time
from pathlib import Path

import pytest
from rclpy.serialization import deserialize_message, serialize_message

from builtin_interfaces.msg import Duration, Time
from geometry_msgs.msg import Point, Pose, PoseStamped, Quaternion
from nav2_msgs.action import NavigateToPose
from std_msgs.msg import Header

ACTION = "navigate_to_pose"
# RIHS01 type hashes of Jazzy's nav2_msgs/action/NavigateToPose (rosidl 4.6,
# rosidl_generator_type_description); a change to a field, a type or the order changes them.
JAZZY_HASHES = {
    "nav2_msgs/action/NavigateToPose":
        "RIHS01_a56dba8a3234a1215e610180dc703ae25bbf406dded8b54887891c9732857eab",
    "nav2_msgs/action/NavigateToPose_Goal":
        "RIHS01_22a9dffbd6733011220460bd52edbc7843c8fc86282d40bc7ad3ca176a9dec10",
    "nav2_msgs/action/NavigateToPose_Result":
        "RIHS01_ddbff7fc6d1e51d774d5defdb8398a57cb23fa8709355002d676408bb4860b85",
    "nav2_msgs/action/NavigateToPose_Feedback":
        "RIHS01_9ebc544c7d41bd8c6060b191bf9f5e4ddca6c2f61ee9e04fcb62ed5d67218a33",
    "nav2_msgs/action/NavigateToPose_FeedbackMessage":
        "RIHS01_9d1f6fa2eb975ce733b419ac2e97b134d8ff92b6478b6559feed9a50bdfd82b3",
}


def pose_stamped(frame, sec, nanosec, x, y, z, qz, qw):
    return PoseStamped(
        header=Header(stamp=Time(sec=sec, nanosec=nanosec), frame_id=frame),
        pose=Pose(position=Point(x=x, y=y, z=z),
                  orientation=Quaternion(x=0.0, y=0.0, z=qz, w=qw)))


def sample_goal():
    return NavigateToPose.Goal(
        pose=pose_stamped("map", 12, 345_000_000, 1.5, -2.25, 0.125, 0.6, 0.8),
        behavior_tree="navigate_w_replanning_and_recovery.xml")


def sample_feedback():
    return NavigateToPose.Feedback(
        current_pose=pose_stamped("odom", 13, 7, 0.75, -1.0, 0.0, 0.28, 0.96),
        navigation_time=Duration(sec=4, nanosec=250_000_000),
        estimated_time_remaining=Duration(sec=9, nanosec=5),
        number_of_recoveries=-3,
        distance_remaining=2.5)


def sample_result():
    return NavigateToPose.Result(error_code=9001, error_msg="no behavior tree: nope.xml")


# ---------------------------------------------------------------------------------------
# definition


def test_fields_and_constants_are_jazzys():
    assert NavigateToPose.Goal.get_fields_and_field_types() == {
        "pose": "geometry_msgs/PoseStamped",
        "behavior_tree": "string",
    }
    assert NavigateToPose.Result.get_fields_and_field_types() == {
        "error_code": "uint16",
        "error_msg": "string",
    }
    assert NavigateToPose.Feedback.get_fields_and_field_types() == {
        "current_pose": "geometry_msgs/PoseStamped",
        "navigation_time": "builtin_interfaces/Duration",
        "estimated_time_remaining": "builtin_interfaces/Duration",
        "number_of_recoveries": "int16",
        "distance_remaining": "float",
    }
    # Jazzy defines one error constant (later distributions add more); the generated
    # metaclass lists a type's constants in __prepare__
    assert NavigateToPose.Result.NONE == 0
    for t, constants in ((NavigateToPose.Goal, {}), (NavigateToPose.Result, {"NONE": 0}),
                         (NavigateToPose.Feedback, {})):
        assert type(t).__prepare__(t.__name__, ()) == constants, t.__name__


def test_type_hashes_and_ament_index(monkeypatch):
    monkeypatch.setenv("AMENT_PREFIX_PATH", sys.prefix)
    from ament_index_python import get_package_share_directory, get_resource

    share = Path(get_package_share_directory("nav2_msgs"))
    assert share == Path(sys.prefix) / "share" / "nav2_msgs"
    interfaces, _ = get_resource("rosidl_interfaces", "nav2_msgs")
    assert "action/NavigateToPose.action" in interfaces.split()
    description = json.loads((share / "action" / "NavigateToPose.json").read_text())
    hashes = {h["type_name"]: h["hash_string"] for h in description["type_hashes"]}
    for name, want in JAZZY_HASHES.items():
        assert hashes[name] == want, name


# ---------------------------------------------------------------------------------------
# serialization


@pytest.mark.parametrize("make", [sample_goal, sample_feedback, sample_result],
                         ids=["goal", "feedback", "result"])
def test_roundtrip(make):
    msg = make()
    data = serialize_message(msg)
    back = deserialize_message(data, type(msg))
    assert back == msg
    assert back is not msg
    # field by field, so a failure says which one
    for field in msg.get_fields_and_field_types():
        assert getattr(back, field) == getattr(msg, field), field


def test_roundtrip_goal_values():
    back = deserialize_message(serialize_message(sample_goal()), NavigateToPose.Goal)
    assert back.pose.header.frame_id == "map"
    assert (back.pose.header.stamp.sec, back.pose.header.stamp.nanosec) == (12, 345_000_000)
    p, q = back.pose.pose.position, back.pose.pose.orientation
    assert (p.x, p.y, p.z) == (1.5, -2.25, 0.125)
    assert (q.x, q.y, q.z, q.w) == (0.0, 0.0, 0.6, 0.8)
    assert back.behavior_tree == "navigate_w_replanning_and_recovery.xml"


def test_result_cdr_layout():
    data = serialize_message(sample_result())
    assert data[:4] == b"\x00\x01\x00\x00"  # CDR little endian
    body = data[4:]
    (code,) = struct.unpack_from("<H", body, 0)
    (length,) = struct.unpack_from("<I", body, 4)  # string length aligned to 4
    text = body[8:8 + length]
    assert code == 9001
    assert text == b"no behavior tree: nope.xml\x00"
    assert len(body) == 8 + length


def test_feedback_cdr_layout():
    data = serialize_message(sample_feedback())
    body = data[4:]
    # PoseStamped: Time (int32 sec, uint32 nanosec), frame_id, then Pose's 7 float64 at 8
    sec, nanosec, flen = struct.unpack_from("<iII", body, 0)
    assert (sec, nanosec, flen) == (13, 7, len("odom") + 1)
    off = 12 + flen
    off += -off % 8
    pose = struct.unpack_from("<7d", body, off)
    assert pose == (0.75, -1.0, 0.0, 0.0, 0.0, 0.28, 0.96)
    off += 56
    nav_s, nav_ns, eta_s, eta_ns, recoveries = struct.unpack_from("<iIiIh", body, off)
    assert (nav_s, nav_ns, eta_s, eta_ns, recoveries) == (4, 250_000_000, 9, 5, -3)
    off += 18
    off += -off % 4
    (distance,) = struct.unpack_from("<f", body, off)
    assert distance == 2.5
    assert len(body) == off + 4


def test_roundtrip_action_wrappers():
    from unique_identifier_msgs.msg import UUID

    gid = UUID(uuid=list(range(16)))
    impl = NavigateToPose.Impl
    request = impl.SendGoalService.Request(goal_id=gid, goal=sample_goal())
    response = impl.SendGoalService.Response(accepted=True, stamp=Time(sec=5, nanosec=6))
    fb = impl.FeedbackMessage(goal_id=gid, feedback=sample_feedback())
    res = impl.GetResultService.Response(status=4, result=sample_result())
    for msg in (request, response, fb, res, impl.GetResultService.Request(goal_id=gid)):
        assert deserialize_message(serialize_message(msg), type(msg)) == msg


# ---------------------------------------------------------------------------------------
# ActionServer <-> ActionClient over Fast DDS


class Server:
    """An rclpy NavigateToPose server on its own node, spun by a MultiThreadedExecutor
    in a background thread (execute and cancel callbacks run concurrently).

    behavior_tree selects the behaviour: "reject" is rejected; "until_cancel" sends
    feedback until cancelled; anything else sends feedback until the client has seen
    one (feedback is a volatile topic: published before the subscription matched, it
    is lost), then succeeds with a result echoing the goal."""

    def __init__(self, context):
        import rclpy
        from rclpy.action import ActionServer, CancelResponse, GoalResponse
        from rclpy.callback_groups import ReentrantCallbackGroup
        from rclpy.executors import MultiThreadedExecutor

        self.node = rclpy.create_node("pytest_nav2_server", context=context)
        self.goals = []
        self.feedback_seen = threading.Event()
        self.cancelled = threading.Event()
        self._accept = GoalResponse.ACCEPT
        self._reject = GoalResponse.REJECT
        self.action = ActionServer(
            self.node, NavigateToPose, ACTION,
            execute_callback=self._execute,
            goal_callback=self._goal,
            cancel_callback=lambda _handle: CancelResponse.ACCEPT,
            callback_group=ReentrantCallbackGroup())
        self.executor = MultiThreadedExecutor(num_threads=3, context=context)
        self.executor.add_node(self.node)
        self.thread = threading.Thread(target=self.executor.spin, daemon=True)
        self.thread.start()

    def _goal(self, goal):
        self.goals.append(goal)
        return self._reject if goal.behavior_tree == "reject" else self._accept

    def _execute(self, handle):
        goal = handle.request
        deadline = time.monotonic() + 10.0
        fb = sample_feedback()
        if goal.behavior_tree == "until_cancel":
            fb.number_of_recoveries = 7
            while not handle.is_cancel_requested and time.monotonic() < deadline:
                handle.publish_feedback(fb)
                time.sleep(0.02)
            if handle.is_cancel_requested:
                handle.canceled()
                self.cancelled.set()
                return NavigateToPose.Result(error_code=9000, error_msg="canceled")
            handle.abort()
            return NavigateToPose.Result(error_code=9003, error_msg="no cancel came")
        while not self.feedback_seen.is_set() and time.monotonic() < deadline:
            handle.publish_feedback(fb)
            time.sleep(0.02)
        handle.succeed()
        p = goal.pose.pose.position
        return NavigateToPose.Result(
            error_code=NavigateToPose.Result.NONE,
            error_msg=f"reached {goal.pose.header.frame_id} ({p.x}, {p.y}) "
                      f"with {goal.behavior_tree}")

    def close(self):
        self.executor.shutdown(timeout_sec=2.0)
        self.thread.join(timeout=5.0)
        self.action.destroy()
        self.node.destroy_node()


@pytest.fixture
def action_pair(domain_id):
    import rclpy
    from rclpy.action import ActionClient
    from rclpy.executors import SingleThreadedExecutor

    context = rclpy.Context()
    rclpy.init(context=context, domain_id=domain_id)
    server = Server(context)
    node = rclpy.create_node("pytest_nav2_client", context=context)
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(node)
    client = ActionClient(node, NavigateToPose, ACTION)
    try:
        yield server, client, executor
    finally:
        client.destroy()
        executor.remove_node(node)
        node.destroy_node()
        executor.shutdown(timeout_sec=1.0)
        server.close()
        rclpy.shutdown(context=context)


def wait(executor, future, timeout=10.0):
    executor.spin_until_future_complete(future, timeout_sec=timeout)
    assert future.done(), "timed out"
    return future.result()


def test_action_goal_feedback_result_cancel(action_pair):
    from action_msgs.msg import GoalStatus
    from action_msgs.srv import CancelGoal

    server, client, executor = action_pair
    assert client.wait_for_server(timeout_sec=10.0), "no navigate_to_pose server"

    # 1. goal -> feedback -> result, every field with a distinct value
    feedback = []

    def on_feedback(msg):
        feedback.append(msg.feedback)
        server.feedback_seen.set()

    goal = sample_goal()
    handle = wait(executor, client.send_goal_async(goal, feedback_callback=on_feedback))
    assert handle.accepted
    assert server.goals[-1] == goal
    result = wait(executor, handle.get_result_async())
    assert result.status == GoalStatus.STATUS_SUCCEEDED
    assert result.result.error_code == NavigateToPose.Result.NONE
    assert result.result.error_msg == (
        "reached map (1.5, -2.25) with navigate_w_replanning_and_recovery.xml")
    assert feedback, "no feedback arrived"
    assert feedback[0] == sample_feedback()
    assert feedback[0].number_of_recoveries == -3
    assert feedback[0].distance_remaining == 2.5
    assert feedback[0].estimated_time_remaining == Duration(sec=9, nanosec=5)

    # 2. a rejected goal
    rejected = sample_goal()
    rejected.behavior_tree = "reject"
    assert not wait(executor, client.send_goal_async(rejected)).accepted

    # 3. a goal that runs until cancelled: feedback first, then cancel, then its result
    feedback.clear()
    long_goal = sample_goal()
    long_goal.behavior_tree = "until_cancel"
    handle = wait(executor, client.send_goal_async(long_goal, feedback_callback=on_feedback))
    assert handle.accepted
    deadline = time.monotonic() + 10.0
    while not feedback and time.monotonic() < deadline:
        executor.spin_once(timeout_sec=0.05)
    assert feedback and feedback[-1].number_of_recoveries == 7
    cancel = wait(executor, handle.cancel_goal_async())
    assert cancel.return_code == CancelGoal.Response.ERROR_NONE
    assert [bytes(g.goal_id.uuid) for g in cancel.goals_canceling] == [bytes(handle.goal_id.uuid)]
    result = wait(executor, handle.get_result_async())
    assert result.status == GoalStatus.STATUS_CANCELED
    assert result.result.error_code == 9000
    assert result.result.error_msg == "canceled"
    assert server.cancelled.is_set()
