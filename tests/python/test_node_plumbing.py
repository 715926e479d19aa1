"""hgq_node plumbing against real rclpy (rmw_fastrtps_cpp).

Starts ``examples/demo_node`` (double parameter ``value``, std_msgs/String
"value=<value>" on the remappable, latched topic ``demo_out`` at 10 Hz) and
checks graph naming, remapping, parameter services, /rosout, params files,
bad-input errors and SIGTERM. Run inside launch_scripts/isolated.sh.
"""

import signal
import subprocess
import time

import pytest

NS = "/plumb"
NAME = "demo_renamed"
TOPIC = "/plumb_out"


def latched_qos():
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

    return QoSProfile(
        depth=1,
        history=HistoryPolicy.KEEP_LAST,
        reliability=ReliabilityPolicy.RELIABLE,
        durability=DurabilityPolicy.TRANSIENT_LOCAL,
    )


def start_demo(launch, binary, *ros_args, extra=()):
    cmd = [binary("demo_node"), *extra, "--ros-args", "-r", f"__ns:={NS}", "-r", f"__node:={NAME}",
           "-r", f"demo_out:={TOPIC}", *ros_args]
    return launch(cmd, name="demo_node")


def wait_for_node(rclpy_node, proc, timeout=15.0):
    t0 = time.monotonic()
    ok = rclpy_node.spin_until(lambda: rclpy_node.node_present(NAME, NS), timeout=timeout)
    assert ok, f"{NS}/{NAME} not in graph: {rclpy_node.node.get_node_names_and_namespaces()}\n{proc.output()}"
    return time.monotonic() - t0


def subscribe_strings(rclpy_node, topic=TOPIC):
    from std_msgs.msg import String

    got = []
    rclpy_node.node.create_subscription(String, topic, lambda m: got.append(m.data), latched_qos())
    return got


def param_client(rclpy_node, srv_type, srv):
    return rclpy_node.node.create_client(srv_type, f"{NS}/{NAME}/{srv}")


def get_params(rclpy_node, names):
    from rcl_interfaces.srv import GetParameters

    resp = rclpy_node.call(param_client(rclpy_node, GetParameters, "get_parameters"),
                           GetParameters.Request(names=names))
    assert resp is not None, "get_parameters timed out"
    return resp.values


def set_double(rclpy_node, name, value):
    from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
    from rcl_interfaces.srv import SetParameters

    p = Parameter(name=name, value=ParameterValue(type=ParameterType.PARAMETER_DOUBLE, double_value=value))
    resp = rclpy_node.call(param_client(rclpy_node, SetParameters, "set_parameters"),
                           SetParameters.Request(parameters=[p]))
    assert resp is not None, "set_parameters timed out"
    return resp.results[0]


def test_graph_name_namespace_and_remapped_latched_topic(launch, binary, rclpy_node):
    proc = start_demo(launch, binary, "-p", "value:=2.5", extra=["user_arg"])
    discovery_s = wait_for_node(rclpy_node, proc)
    print(f"node discovered after {discovery_s:.3f}s")
    # Late joiner: subscribe only now; transient local must deliver.
    got = subscribe_strings(rclpy_node)
    assert rclpy_node.spin_until(lambda: got, timeout=10), proc.output()
    assert got[0] == "value=2.5"
    topics = dict(rclpy_node.node.get_topic_names_and_types())
    assert topics.get(TOPIC) == ["std_msgs/msg/String"], topics
    assert "/plumb/demo_out" not in topics
    info = rclpy_node.node.get_publishers_info_by_topic(TOPIC)
    assert [(i.node_name, i.node_namespace) for i in info] == [(NAME, NS)]
    # Rate is about 10 Hz.
    n0 = len(got)
    rclpy_node.spin_for(1.0)
    assert 5 <= len(got) - n0 <= 15, len(got) - n0
    assert "user args [\"user_arg\"]" in proc.output()


def test_parameter_services_list_get_set(launch, binary, rclpy_node):
    from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
    from rcl_interfaces.srv import ListParameters, SetParameters

    proc = start_demo(launch, binary, "-p", "value:=2")  # integer on the command line -> double
    wait_for_node(rclpy_node, proc)
    resp = rclpy_node.call(param_client(rclpy_node, ListParameters, "list_parameters"),
                           ListParameters.Request())
    assert resp is not None, "list_parameters timed out"
    assert {"value", "rate_hz", "use_sim_time"} <= set(resp.result.names), resp.result.names

    (v,) = get_params(rclpy_node, ["value"])
    assert v.type == ParameterType.PARAMETER_DOUBLE and v.double_value == 2.0

    got = subscribe_strings(rclpy_node)
    assert rclpy_node.spin_until(lambda: got, timeout=10)
    assert got[-1] == "value=2"

    r = set_double(rclpy_node, "value", 4.25)
    assert r.successful, r.reason
    assert rclpy_node.spin_until(lambda: got and got[-1] == "value=4.25", timeout=5), got[-5:]
    (v,) = get_params(rclpy_node, ["value"])
    assert v.double_value == 4.25

    # Wrong type and undeclared names are refused, value unchanged.
    bad_type = Parameter(name="value", value=ParameterValue(type=ParameterType.PARAMETER_STRING, string_value="x"))
    undeclared = Parameter(name="nope", value=ParameterValue(type=ParameterType.PARAMETER_DOUBLE, double_value=1.0))
    resp = rclpy_node.call(param_client(rclpy_node, SetParameters, "set_parameters"),
                           SetParameters.Request(parameters=[bad_type, undeclared]))
    assert resp is not None
    assert [r.successful for r in resp.results] == [False, False]
    (v,) = get_params(rclpy_node, ["value"])
    assert v.double_value == 4.25
    assert proc.popen.poll() is None, proc.output()


def test_rosout_gets_node_logs(launch, binary, rclpy_node):
    from rcl_interfaces.msg import Log

    logs = []
    from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
    qos = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL)
    rclpy_node.node.create_subscription(Log, "/rosout", logs.append, qos)
    proc = start_demo(launch, binary)
    wait_for_node(rclpy_node, proc)
    assert set_double(rclpy_node, "value", 9.5).successful
    mine = lambda: [m for m in logs if m.name == "plumb.demo_renamed" and "parameters changed" in m.msg]
    assert rclpy_node.spin_until(mine, timeout=5), [(m.name, m.msg) for m in logs]
    assert mine()[0].level == Log.INFO


def test_params_file_then_command_line(launch, binary, rclpy_node, tmp_path):
    f = tmp_path / "params.yaml"
    f.write_text(
        "/**:\n  ros__parameters:\n    rate_hz: 20.0\n    value: 1.0\n"
        f"{NS}/{NAME}:\n  ros__parameters:\n    value: 3.0\n"
        "other_node:\n  ros__parameters:\n    value: 99.0\n"
    )
    proc = start_demo(launch, binary, "--params-file", str(f))
    wait_for_node(rclpy_node, proc)
    v, r = get_params(rclpy_node, ["value", "rate_hz"])
    assert (v.double_value, r.double_value) == (3.0, 20.0)
    proc.signal(signal.SIGTERM)
    assert proc.wait(5) == 0
    # A later -p wins over an earlier file.
    proc = start_demo(launch, binary, "--params-file", str(f), "-p", "value:=5.5")
    rclpy_node.spin_until(lambda: not rclpy_node.node_present(NAME, NS), timeout=5)
    wait_for_node(rclpy_node, proc)
    (v,) = get_params(rclpy_node, ["value"])
    assert v.double_value == 5.5


def test_sigterm_exits_zero_and_leaves_graph(launch, binary, rclpy_node):
    proc = start_demo(launch, binary)
    wait_for_node(rclpy_node, proc)
    t0 = time.monotonic()
    proc.signal(signal.SIGTERM)
    assert proc.wait(5) == 0, proc.output()
    exit_s = time.monotonic() - t0
    gone = rclpy_node.spin_until(lambda: not rclpy_node.node_present(NAME, NS), timeout=5)
    leave_s = time.monotonic() - t0
    print(f"exit after {exit_s:.3f}s, gone from graph after {leave_s:.3f}s")
    assert gone, "node still in graph 5 s after exit (no goodbye announced?)"
    assert "SIGTERM" in proc.output()


def test_sigint_exits_zero(launch, binary, rclpy_node):
    proc = start_demo(launch, binary)
    wait_for_node(rclpy_node, proc)
    proc.signal(signal.SIGINT)
    assert proc.wait(5) == 0, proc.output()


@pytest.mark.parametrize(
    "env_over, args, needle",
    [
        ({"ROS_DOMAIN_ID": "999"}, [], "ROS_DOMAIN_ID"),
        ({"ROS_AUTOMATIC_DISCOVERY_RANGE": "PLANET"}, [], "ROS_AUTOMATIC_DISCOVERY_RANGE"),
        ({}, ["--ros-args", "-p", "value:=abc"], "value"),
        ({}, ["--ros-args", "--bogus"], "--bogus"),
        ({}, ["--ros-args", "-r", "__ns:=relative"], "__ns"),
        ({}, ["--ros-args", "--params-file", "/nonexistent/p.yaml"], "/nonexistent/p.yaml"),
    ],
)
def test_bad_input_is_a_clear_error(launch, binary, ros_env, env_over, args, needle):
    env = dict(ros_env, **env_over)
    proc = launch([binary("demo_node"), *args], env=env)
    try:
        code = proc.wait(10)
    except subprocess.TimeoutExpired:
        pytest.fail(f"demo_node did not exit on bad input: {proc.output()}")
    assert code == 1, proc.output()
    out = proc.output()
    assert needle in out, out
    assert "panicked" not in out, out


def _diag_values(msgs, status_name):
    for m in reversed(msgs):
        for s in m.status:
            if s.name == status_name:
                return s, {kv.key: kv.value for kv in s.values}
    return None, None


def test_diagnostics_and_sim_time(launch, binary, rclpy_node):
    from builtin_interfaces.msg import Time
    from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from rosgraph_msgs.msg import Clock

    diags = []
    rclpy_node.node.create_subscription(
        DiagnosticArray, "/diagnostics", diags.append, QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE))
    clock_pub = rclpy_node.node.create_publisher(
        Clock, "/clock", QoSProfile(depth=1, reliability=ReliabilityPolicy.BEST_EFFORT))
    proc = start_demo(launch, binary, "-p", "use_sim_time:=true", "-p", "value:=6.0")
    wait_for_node(rclpy_node, proc)
    name = f"{NAME}: demo"
    assert rclpy_node.spin_until(lambda: _diag_values(diags, name)[0], timeout=5), proc.output()
    status, values = _diag_values(diags, name)
    assert status.level == DiagnosticStatus.OK and status.hardware_id == f"{NS}/{NAME}"
    assert values["value"] == "6" and values["sim_time"] == "true"
    (v,) = get_params(rclpy_node, ["use_sim_time"])
    assert v.bool_value is True

    def sim_now_is(sec):
        clock_pub.publish(Clock(clock=Time(sec=sec, nanosec=500_000_000)))
        _, vals = _diag_values(diags, name)
        return vals is not None and vals["now"] == f"{sec}.500"

    assert rclpy_node.spin_until(lambda: sim_now_is(1234), timeout=5), _diag_values(diags, name)
    assert rclpy_node.spin_until(lambda: sim_now_is(1300), timeout=5), _diag_values(diags, name)
    # Latch summary status is present and OK.
    s, _ = _diag_values(diags, f"{NAME}: input")
    assert s is not None and s.level == DiagnosticStatus.OK


def test_wall_clock_without_sim_time(launch, binary, rclpy_node):
    from diagnostic_msgs.msg import DiagnosticArray
    from rclpy.qos import QoSProfile, ReliabilityPolicy

    diags = []
    rclpy_node.node.create_subscription(
        DiagnosticArray, "/diagnostics", diags.append, QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE))
    proc = start_demo(launch, binary)
    name = f"{NAME}: demo"
    assert rclpy_node.spin_until(lambda: _diag_values(diags, name)[0], timeout=10), proc.output()
    _, values = _diag_values(diags, name)
    assert values["sim_time"] == "false"
    assert abs(float(values["now"]) - time.time()) < 5.0


@pytest.mark.parametrize("range_, visible", [("LOCALHOST", True), ("OFF", False)])
def test_discovery_range(launch, binary, rclpy_node, ros_env, range_, visible):
    env = dict(ros_env, ROS_AUTOMATIC_DISCOVERY_RANGE=range_)
    proc = launch([binary("demo_node"), "--ros-args", "-r", f"__ns:={NS}", "-r", f"__node:={NAME}"], env=env)
    # Visible: within 20 s (discovery on a loaded 2-core machine took over 5 s once
    # in CI); not visible: still absent after 6 s, two SPDP announcement periods.
    seen = rclpy_node.spin_until(lambda: rclpy_node.node_present(NAME, NS), timeout=20 if visible else 6)
    assert bool(seen) == visible, proc.output()
    assert proc.popen.poll() is None, proc.output()
