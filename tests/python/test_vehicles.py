"""Two vehicles in one ROS domain (issue 10, part 4): `sim.sh --namespace /auv1`
and `sim.sh --namespace /auv2 --no-clock`, with different goals, on the one
/clock the first auv_sim publishes. Both reach their goals, and neither reads the
other's topics. Run inside launch_scripts/isolated.sh.
"""

import math
import re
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
         "--timeout", "0", "--forever"],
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
        # Each vehicle's own monitor (RustDDS) follows its mission; rclpy's view of
        # the graph comes with its discovery, which can miss a participant (issue
        # 12's discovery item), so what rclpy sees is checked for foreign
        # endpoints, and the missions are judged by the monitors.
        rclpy_node.spin_until(lambda: paths["/auv1"] and paths["/auv2"], timeout=60)
        # The graph's node names come with discovery; until a participant's
        # node info has arrived its endpoints show as a bare DDS app. Wait that out
        # (bounded), then every endpoint must be known and the vehicle's own.
        unknown = ("_CREATED_BY_BARE_DDS_APP_", "_NODE_NAME_UNKNOWN_")

        def endpoints():
            out = {}
            for ns in ("/auv1", "/auv2"):
                for topic in ("auv/odom", "auv/cmd_vel", "sonar/detections", "hgq/block_route", "hgq/path"):
                    eps = node.get_publishers_info_by_topic(f"{ns}/{topic}")
                    eps += node.get_subscriptions_info_by_topic(f"{ns}/{topic}")
                    out[(ns, topic)] = [(e.node_namespace, e.node_name) for e in eps]
            return out

        eps = rclpy_node.spin_until(
            lambda: (lambda e: e if not any(n in unknown for v in e.values() for _, n in v) else None)(
                endpoints()),
            timeout=20.0,
        ) or endpoints()
        # A participant whose node info rclpy has not (yet) received shows as a
        # bare DDS app (issue 12's discovery item); it cannot be told apart, so the
        # check is on the nodes rclpy knows: each topic has its own vehicle's, and
        # none of the other vehicle's.
        for (ns, topic), names in eps.items():
            known = [(n_ns, n) for n_ns, n in names if n not in unknown and n != node.get_name()]
            other = "/auv2" if ns == "/auv1" else "/auv1"
            foreign = [(n_ns, n) for n_ns, n in known if n_ns == other]
            assert not foreign, (ns, topic, foreign)
        assert two.wait_for_output("SUCCESS", timeout=240), two.output()[-3000:]
        assert two.popen.poll() is None, "auv2's sim.sh ended early"
        assert one.wait_for_output("SUCCESS", timeout=200), one.output()[-3000:]
        assert one.popen.poll() is None, "auv1's sim.sh ended early"
        # Each vehicle's path ends at its own goal (the monitors judged the goal
        # reached against their own scenario's goal above).
        for ns, goal in (("/auv1", (8.5, 8.5)), ("/auv2", (8.5, 1.5))):
            if paths[ns]:
                last = sl.path_points(paths[ns][-1], 2)[-1]
                assert math.dist(last, goal) <= sl.GOAL_TOLERANCE, (ns, last)
        assert re.search(r"SUCCESS at t=.*goal reached", one.output()), one.output()[-2000:]
        assert re.search(r"SUCCESS at t=.*goal reached", two.output()), two.output()[-2000:]
        # One clock for both: auv2's auv_sim follows it and says so, and no node of
        # auv2 publishes /clock.
        assert "following /clock" in (tmp_path / "log-auv2" / "auv_sim.log").read_text()
        pubs = node.get_publishers_info_by_topic("/clock")
        assert not [p for p in pubs if p.node_namespace == "/auv2"], pubs
    finally:
        for p in (two, one):
            if p.popen.poll() is None:
                p.signal(signal.SIGTERM)
                p.wait(timeout=30)
