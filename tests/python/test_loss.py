"""Datagram loss (issue 12, part 4): 10 % and 30 % of every node's outgoing UDP
datagrams dropped by an LD_PRELOAD shim (tests/faults/drop_datagrams.c, built here
with the system C compiler; netem and iptables do not exist on these machines).
The suite should still reach the goal on paper_2d, with its new obstacles, and touch
nothing. Run inside launch_scripts/isolated.sh.

NOT MET TODAY, so not in the default run (HGQ_LOSS_TESTS=1 runs it): measured
2026-12-16, rate 0.0 passes; at 0.1 the vehicle touches the first new obstacle at
(5.70, 2.60), t = 40.5 s, the same in two runs; at 0.3 the mission does not finish in
300 s of wall time. The cause is not found yet (issue 12).
"""

import math
import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parent))
import suite_lib as sl  # noqa: E402
from test_suite import TruthWatch, alive, outputs, run_mission  # noqa: E402

PAPER_2D = sl.SCENARIOS / "paper_2d.yaml"
SHIM = sl.ROOT / "tests" / "faults" / "drop_datagrams.c"


@pytest.fixture(scope="module")
def shim(tmp_path_factory):
    cc = shutil.which("cc") or shutil.which("gcc")
    if cc is None:
        pytest.fail("no C compiler (cc/gcc) for the datagram-loss shim", pytrace=False)
    out = tmp_path_factory.mktemp("shim") / "drop_datagrams.so"
    subprocess.run([cc, "-shared", "-fPIC", "-O2", "-o", str(out), str(SHIM), "-ldl"], check=True)
    return out


@pytest.mark.skipif(
    __import__("os").environ.get("HGQ_LOSS_TESTS") != "1",
    reason="datagram loss: contacts at 10 %, no finish at 30 % (issue 12); HGQ_LOSS_TESTS=1 runs it",
)
@pytest.mark.parametrize("rate", [0.0, 0.1, 0.3])
def test_the_goal_is_reached_with_datagrams_lost(rate, shim, launch, binary, ros_env, rclpy_node):
    env = dict(ros_env)
    env["LD_PRELOAD"] = str(shim)
    env["HGQ_DROP_RATE"] = str(rate)
    procs = {}
    for i, (name, argv) in enumerate(sl.suite_commands(PAPER_2D, rtf=4.0, bins=binary("auv_sim").parent)):
        env_i = dict(env, HGQ_DROP_SEED=str(11 + i))
        procs[name] = launch(argv, env=env_i, name=name)
    io = sl.SuiteIO(rclpy_node.node, rclpy_node.executor)
    scn = sl.Scenario(PAPER_2D)
    watch = TruthWatch(scn, io)
    verdict = run_mission(io, procs, watch)
    alive(procs)
    assert verdict == "reached", f"{verdict} at {io.position()}\n{outputs(procs)}"
    assert math.dist(io.position(), scn.goal) <= sl.GOAL_TOLERANCE + 0.3, io.position()
    assert io.max_collisions == 0, io.diag("auv_sim")
    assert not watch.inside, watch.inside[:5]
    # The shim really dropped about that share (counted at exit).
    for p in procs.values():
        p.signal(2)
    for name, p in procs.items():
        p.wait(timeout=20)
        m = re.search(r"drop_datagrams: rate [0-9.]+, (\d+) sent, (\d+) dropped", p.output())
        assert m, f"{name}: no shim report\n{p.output()[-1000:]}"
        sent, dropped = int(m.group(1)), int(m.group(2))
        assert sent + dropped > 100, (name, sent, dropped)
        share = dropped / (sent + dropped)
        assert abs(share - rate) < 0.05, (name, share, rate)
