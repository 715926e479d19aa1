"""Datagram loss (issue 12, part 4): 10 % and 30 % of every node's outgoing UDP
datagrams dropped by an LD_PRELOAD shim (tests/faults/drop_datagrams.c, built here
with the system C compiler; netem and iptables do not exist on these machines).
The suite reaches the goal on paper_2d, with its new obstacles, and touches nothing
(auv_sim's collision count 0, the centre never in a true obstacle cell). Run inside
launch_scripts/isolated.sh.

The shim drops UDP datagrams only (test_the_shim_drops_udp_only). Until 2026-12-17 it
dropped every SOCK_DGRAM send, netlink included: RustDDS lists the interfaces over
netlink (netdev) for the participant and for each endpoint it creates (78 requests
at path_selector's start), and netdev answers a lost request with a 2 s timeout and
no interface at all. So at 10 % the nodes came up 6-18 s of wall time late (24-72 s
of mission time at rtf 4) while auv_sim's current carried the idle vehicle to
(5.70, 2.60), next to the charted cell (6, 2), which it touched within 0.5 s of the
first command; at 30 % endpoints were announced without locators and the mission
did not finish.
"""

import math
import os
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


# Run under the shim at HGQ_DROP_RATE=1: every UDP datagram is dropped, nothing else.
SHIM_PROBE = r"""
import socket, struct, sys
out = {}
# UDP on loopback: sendto reports success, nothing arrives.
rx = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
rx.bind(("127.0.0.1", 0))
rx.settimeout(0.5)
tx = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
out["udp_sent"] = tx.sendto(b"x" * 100, rx.getsockname())
try:
    rx.recv(200)
    out["udp_received"] = True
except socket.timeout:
    out["udp_received"] = False
# A Unix datagram pair passes.
a, b = socket.socketpair(socket.AF_UNIX, socket.SOCK_DGRAM)
a.sendmsg([b"unix"])
b.settimeout(0.5)
out["unix"] = b.recv(10).decode()
# Netlink (RTM_GETLINK dump, what RustDDS's netdev sends) gets its answer.
nl = socket.socket(socket.AF_NETLINK, socket.SOCK_DGRAM, socket.NETLINK_ROUTE)
nl.bind((0, 0))
nl.settimeout(1.0)
req = struct.pack("=LHHLL", 32, 18, 0x301, 1, 0) + struct.pack("=BxHiII", 0, 0, 0, 0, 0)
nl.sendto(req, (0, 0))
try:
    out["netlink_reply_bytes"] = len(nl.recv(65536))
except socket.timeout:
    out["netlink_reply_bytes"] = 0
print(repr(out))
"""


def test_the_shim_drops_udp_only(shim):
    env = dict(os.environ, LD_PRELOAD=str(shim), HGQ_DROP_RATE="1", HGQ_DROP_SEED="3")
    r = subprocess.run([sys.executable, "-c", SHIM_PROBE], env=env, capture_output=True,
                       text=True, timeout=30)
    assert r.returncode == 0, r.stderr
    out = eval(r.stdout.strip().splitlines()[-1])
    assert out["udp_sent"] == 100, out
    assert out["udp_received"] is False, out
    assert out["unix"] == "unix", out
    assert out["netlink_reply_bytes"] > 16, out
    m = re.search(r"drop_datagrams: rate 1.000, (\d+) sent, (\d+) dropped", r.stderr)
    assert m, r.stderr
    assert (int(m.group(1)), int(m.group(2))) == (0, 1), m.group(0)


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
    # One more auv_sim diagnostics period, then its collision count (vehicle disc
    # against the true cells) must be 0, as must every count seen on the way.
    io.spin_until(lambda: False, timeout=1.5)
    watch()
    auv = io.diag("auv_sim")
    assert auv is not None, "no auv_sim diagnostics"
    assert int(auv["collisions"]) == 0, auv
    assert io.max_collisions == 0, auv
    # auv_sim reads /auv/cmd_vel best effort (newest wins): measured 1-8 silences past
    # its 0.5 s cmd_timeout_s per mission at 30 % loss (15 runs); a reliable reader, which
    # withholds newer commands until a lost one is repaired, had 29-30 at 30 % (up to
    # 1.6 s). A starved machine adds some at any rate (auv_sim catches up to 1 s of sim
    # time in one wake-up, with no command read in between): 7 at 10 % at load 7.
    print(f"rate {rate}: cmd_vel silences past the timeout {auv['cmd_timeouts']}, "
          f"longest {auv['max_cmd_gap_s']} s")
    assert int(auv["cmd_timeouts"]) <= 20, auv
    assert not watch.inside, watch.inside[:5]
    assert math.dist(io.position(), scn.goal) <= sl.GOAL_TOLERANCE + 0.3, io.position()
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
