"""Two vehicles in one ROS domain (issue 10, part 4): `sim.sh --namespace /auv1`
and `sim.sh --namespace /auv2 --no-clock`, with different goals, on the one
/clock the first auv_sim publishes. Both reach their goals, and neither reads the
other's topics. Run inside launch_scripts/isolated.sh.
"""

import math
import signal
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
import suite_lib as sl  # noqa: E402
from test_suite import SIM_SH, sim_sh_env  # noqa: E402

SMALL_2D = sl.TEST_SCENARIOS / "small_2d.yaml"        # goal (8.5, 8.5)
SMALL_2D_EAST = sl.TEST_SCENARIOS / "small_2d_east.yaml"  # goal (8.5, 1.5)


def test_two_vehicles_share_a_domain_and_a_clock(launch, ros_env, tmp_path, binary, rclpy_node):
    from nav_msgs.msg import Path as PathMsg
    from rosgraph_msgs.msg import Clock

    binary("hgq_monitor")
    one = launch(
        [SIM_SH, "--scenario", SMALL_2D, "--namespace", "/auv1", "--rtf", "1",
         "--timeout", "0", "--forever"],
        env=sim_sh_env(ros_env, tmp_path, "auv1"), name="auv1",
    )
    assert one.wait_for_output("phase=", timeout=90), one.output()[-3000:]
    two = launch(
        [SIM_SH, "--scenario", SMALL_2D_EAST, "--namespace", "auv2", "--no-clock",
         "--timeout", "200"],
        env=sim_sh_env(ros_env, tmp_path, "auv2"), name="auv2",
    )
    paths = {"/auv1": [], "/auv2": []}
    clocks = []
    node = rclpy_node.node
    for ns, got in paths.items():
        node.create_subscription(PathMsg, f"{ns}/hgq/path", got.append, sl.qos_latched())
    node.create_subscription(Clock, "/clock", clocks.append, sl.qos_best_effort(1))
    try:
        # While both run: neither reads the other's topics. Every endpoint of a
        # vehicle's topic is a node of that vehicle (or this test).
        both = rclpy_node.spin_until(lambda: paths["/auv1"] and paths["/auv2"], timeout=90)
        assert both, (one.output()[-2000:], two.output()[-2000:])
        rclpy_node.spin_for(1.0)
        for ns in ("/auv1", "/auv2"):
            for topic in ("auv/odom", "auv/cmd_vel", "sonar/detections", "hgq/block_route", "hgq/path"):
                eps = node.get_publishers_info_by_topic(f"{ns}/{topic}")
                eps += node.get_subscriptions_info_by_topic(f"{ns}/{topic}")
                assert eps, f"{ns}/{topic} has no endpoints"
                foreign = [(e.node_namespace, e.node_name) for e in eps
                           if e.node_namespace != ns and e.node_name != node.get_name()]
                assert not foreign, (ns, topic, foreign)
        rc2 = None
        deadline = 240.0
        while rc2 is None and deadline > 0:
            rclpy_node.spin_for(0.5)
            deadline -= 0.5
            rc2 = two.popen.poll()
        assert rc2 == 0, f"auv2 did not reach its goal (rc {rc2})\n{two.output()[-3000:]}"
        assert "goal reached" in two.output()
        assert one.wait_for_output("SUCCESS", timeout=200), one.output()[-3000:]
        assert one.popen.poll() is None, "auv1's sim.sh ended early"
        # Each vehicle's path ends at its own goal.
        for ns, goal in (("/auv1", (8.5, 8.5)), ("/auv2", (8.5, 1.5))):
            assert paths[ns], f"nothing on {ns}/hgq/path"
            last = sl.path_points(paths[ns][-1], 2)[-1]
            assert math.dist(last, goal) <= sl.GOAL_TOLERANCE, (ns, last)
        # One clock for both: auv2's auv_sim follows it and says so.
        assert clocks
        pubs = node.get_publishers_info_by_topic("/clock")
        assert [(p.node_namespace, p.node_name) for p in pubs] == [("/auv1", "auv_sim")], pubs
        assert "following /clock" in (tmp_path / "log-auv2" / "auv_sim.log").read_text()
    finally:
        if one.popen.poll() is None:
            one.signal(signal.SIGTERM)
            one.wait(timeout=30)
