"""A clean stop logs no error (issue 12, "A clean stop logs errors").

A SIGTERM or SIGINT used to end every node with RustDDS errors such as
``Cannot remove Reader GUID {...} : TrySendError::Disconnected(..)``: readers
dropped after the DDS participant's event loop had stopped (the order of a
clean stop: ``HgqNode::close`` in crates/hgq_node/src/node.rs). Here each of the six binaries (auv_sim,
obstacle_sensor, block_planner, path_selector, hgq_record, hgq_monitor) is
stopped with the signal and must exit within 2 s with its usual status (0;
hgq_monitor's is 130, "a signal before a verdict", or 0 after one with
``--forever``). Its log (stdout and stderr) must hold no ``Cannot remove`` and
no hgq_node warning about endpoints still open at close, and nothing it wrote
from the signal on may contain ``ERROR``.

* ``test_an_idle_node_stops_cleanly``: each node alone on the domain.
* ``test_the_running_suite_stops_cleanly``: the whole suite on small_2d plus
  hgq_record and hgq_monitor, once it follows a path; two navigate_to_pose goals
  are sent (the second preempts the first, whose result then waits on a task
  of its own for a client that never asks), then each node is stopped in turn
  while the others still run.

Run inside launch_scripts/isolated.sh (conftest refuses otherwise).
"""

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

SMALL_2D = sl.TEST_SCENARIOS / "small_2d.yaml"
ALL = ("auv_sim", "obstacle_sensor", "block_planner", "path_selector", "hgq_record", "hgq_monitor")
# The order the running suite is stopped in: the planners first, while every
# peer still runs; auv_sim (the /clock) last.
STOP_ORDER = ("path_selector", "block_planner", "hgq_monitor", "hgq_record", "obstacle_sensor", "auv_sim")
STOP_S = 2.0  # wall seconds from the signal to the exit
IDLE_S = 3.0  # how long an idle node runs before the signal
RUN_S = 3.0  # how long the suite runs on after the goals
BAD = ("ERROR", "Cannot remove", "still open at close")
SIGNALS = [pytest.param(signal.SIGTERM, id="SIGTERM"), pytest.param(signal.SIGINT, id="SIGINT")]


def expected_rc(name, log):
    # hgq_monitor --forever: 130 on a signal before a verdict, 0 after one
    # (crates/hgq_node/src/bin/hgq_monitor.rs).
    if name == "hgq_monitor" and not any(v in log for v in ("SUCCESS at", "FAILURE at")):
        return 130
    return 0


def commands(binary, tmp_path, rtf):
    argv = dict(sl.suite_commands(SMALL_2D, rtf=rtf, bins=binary("auv_sim").parent))
    argv["hgq_record"] = [binary("hgq_record"), "-o", tmp_path / "run.mcap", "--ros-args", "-p", "use_sim_time:=true"]
    argv["hgq_monitor"] = [binary("hgq_monitor"), "--forever", "--ros-args", "-p", "use_sim_time:=true"]
    return argv


def stop(proc, sig):
    """Signal ``proc``: (exit status or None if still running after STOP_S,
    seconds to exit, how much of its log was written before the signal)."""
    before = len(proc.output())
    t0 = time.monotonic()
    proc.signal(sig)
    try:
        rc = proc.wait(timeout=STOP_S)
    except subprocess.TimeoutExpired:
        rc = None
    return rc, time.monotonic() - t0, before


def check_clean(name, proc, rc, took, before):
    log = proc.output()
    # The whole log for RustDDS's removal errors and hgq_node's warning; for
    # "ERROR" the part from the signal on (a start-up race of the suite may log
    # one, e.g. block_planner's "sonar detections ignored: no odometry yet").
    bad = [line for line in log.splitlines() if any(b in line for b in BAD[1:])]
    bad += [line for line in log[before:].splitlines() if BAD[0] in line and line not in bad]
    assert rc is not None, f"{name} still running {STOP_S} s after the signal\n{log[-3000:]}"
    want = expected_rc(name, log)
    assert rc == want, f"{name} exited {rc} (wanted {want})\n{log[-3000:]}"
    assert not bad, f"{name} logged on its way out:\n" + "\n".join(bad[:20])
    assert took < STOP_S, f"{name} took {took:.2f} s to stop"


@pytest.mark.parametrize("sig", SIGNALS)
def test_an_idle_node_stops_cleanly(sig, launch, binary, tmp_path):
    argv = commands(binary, tmp_path, rtf=4.0)
    failures = []
    for name in ALL:
        proc = launch(argv[name], name=f"{name}-idle")
        time.sleep(IDLE_S)
        assert proc.popen.poll() is None, f"{name} died idle\n{proc.output()[-3000:]}"
        rc, took, before = stop(proc, sig)
        try:
            check_clean(name, proc, rc, took, before)
        except AssertionError as e:
            failures.append(str(e))
        print(f"{name}: {sig.name} -> exit {rc} in {took:.2f} s")
    assert not failures, "\n\n".join(failures)


@pytest.mark.parametrize("sig", SIGNALS)
def test_the_running_suite_stops_cleanly(sig, launch, binary, rclpy_node, tmp_path):
    # Real time x2: the vehicle is still on its way when the nodes are stopped.
    argv = commands(binary, tmp_path, rtf=2.0)
    procs = {name: launch(argv[name], name=name) for name in ALL}
    io = sl.SuiteIO(rclpy_node.node, rclpy_node.executor)
    nav = Nav(rclpy_node)
    wait_ready(rclpy_node, io, procs, nav)
    # The first goal ends preempted; its result waits for a request that never comes.
    nav.send(8.5, 4.5)
    nav.send(8.5, 1.5)
    rclpy_node.spin_for(RUN_S)
    alive(procs)
    print(f"stopping at phase {io.phase()}, position {io.position()}")
    failures = []
    for name in STOP_ORDER:
        rc, took, before = stop(procs[name], sig)
        try:
            check_clean(name, procs[name], rc, took, before)
        except AssertionError as e:
            failures.append(str(e))
        print(f"{name}: {sig.name} -> exit {rc} in {took:.2f} s")
    assert not failures, "\n\n".join(failures) + "\n" + outputs(procs, tail=15)
