"""Recording (hgq_record, `sim.sh --record`) and replay (`hgq replay --check`).

The recording is read back with the `mcap` and `mcap-ros2-support` PyPI packages and
every message decoded with `rclpy.serialization.deserialize_message` (tf2_msgs has no
PyPI wheel: /tf and /tf_static are decoded from the recorded schema text by
mcap_ros2 only).
"""

import importlib
import json
import re
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
import yaml

sys.path.insert(0, str(Path(__file__).resolve().parent))
import suite_lib as sl  # noqa: E402
from conftest import find_binary  # noqa: E402

ROOT = sl.ROOT
SIM_SH = ROOT / "launch_scripts" / "sim.sh"
SMALL_2D = Path(__file__).resolve().parent / "scenarios" / "small_2d.yaml"
MAIN_TOPICS = ["/auv/odom", "/auv/cmd_vel", "/clock", "/tf", "/sonar/detections",
               "/hgq/block_route", "/hgq/path", "/hgq/obstacles", "/diagnostics", "/rosout"]


def _env(tmp, name):
    if os.environ.get("HGQ_ISOLATED") != "1":
        pytest.fail("run inside launch_scripts/isolated.sh", pytrace=False)
    env = dict(os.environ)
    env["ROS_DOMAIN_ID"] = str(150 + os.getpid() % 50)
    env["HGQ_PREBUILT"] = "1"
    env["HGQ_TARGET_DIR"] = str(sl.target_dir())
    env["HGQ_LOG_DIR"] = str(tmp / f"log-{name}")
    env.pop("ROS_LOCALHOST_ONLY", None)
    return env


def _need(name):
    p = find_binary(name)
    if p is None:
        pytest.fail(f"{name} not built", pytrace=False)
    return p


@pytest.fixture(scope="module")
def recording(tmp_path_factory):
    """A small_2d mission run by sim.sh --record, under use_sim_time: the file."""
    for n in (*sl.NODES, "hgq_monitor", "hgq_record"):
        _need(n)
    tmp = tmp_path_factory.mktemp("rec")
    out = tmp / "sim.log"
    with open(out, "wb") as log:
        p = subprocess.run([str(SIM_SH), "--scenario", str(SMALL_2D), "--rtf", "5", "--timeout", "300",
                            "--record", str(tmp / "bags")], env=_env(tmp, "sim"), stdout=log,
                           stderr=subprocess.STDOUT, timeout=400)
    text = out.read_text(errors="replace")
    assert p.returncode == 0, text[-3000:]
    files = sorted((tmp / "bags").glob("*.mcap"))
    assert len(files) == 1, (files, text[-2000:])
    rec_log = (tmp / "log-sim" / "hgq_record.log").read_text(errors="replace")
    assert "wrote" in rec_log, rec_log  # finished on SIGTERM: summary written
    return files[0]


def _msg_class(schema_name):
    pkg, _, name = schema_name.split("/")
    try:
        return getattr(importlib.import_module(f"{pkg}.msg"), name)
    except ImportError:
        return None


def test_recording_is_a_ros2_mcap(recording):
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory
    from rclpy.serialization import deserialize_message

    with open(recording, "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        header = reader.get_header()
        assert header.profile == "ros2"
        summary = reader.get_summary()
        assert summary is not None, "no summary: the recorder did not finish the file"
        channels = {c.topic: c for c in summary.channels.values()}
        for t in MAIN_TOPICS + ["/tf_static", "/auv/ground_truth", "/hgq/estimate", "/goal_pose"]:
            assert t in channels, (t, sorted(channels))
        for c in channels.values():
            assert c.message_encoding == "cdr"
            s = summary.schemas[c.schema_id]
            assert s.encoding == "ros2msg"
            assert "/msg/" in s.name
            qos = yaml.safe_load(c.metadata["offered_qos_profiles"])
            assert isinstance(qos, list) and qos[0]["history"] == "keep_last", c.metadata
            assert qos[0]["reliability"] in ("reliable", "best_effort")
        assert summary.schemas[channels["/auv/odom"].schema_id].name == "nav_msgs/msg/Odometry"
        assert yaml.safe_load(channels["/hgq/path"].metadata["offered_qos_profiles"])[0]["durability"] \
            == "transient_local"
        assert yaml.safe_load(channels["/auv/odom"].metadata["offered_qos_profiles"])[0]["reliability"] \
            == "reliable"

        counts = {}
        last = 0
        decoded = 0
        for schema, channel, message, ros_msg in reader.iter_decoded_messages(log_time_order=False):
            counts[channel.topic] = counts.get(channel.topic, 0) + 1
            assert message.log_time >= last, (channel.topic, message.log_time, last)
            last = message.log_time
            assert message.publish_time > 0
            cls = _msg_class(schema.name)
            if cls is not None:
                m = deserialize_message(message.data, cls)
                decoded += 1
                if channel.topic == "/auv/odom":
                    assert m.header.frame_id in ("odom", "map"), m.header.frame_id
                    # mcap_ros2's decoding from the schema text agrees with rclpy's
                    assert ros_msg.pose.pose.position.x == m.pose.pose.position.x
                if channel.topic == "/hgq/path":
                    assert len(m.poses) > 0
            else:
                assert schema.name == "tf2_msgs/msg/TFMessage", schema.name
                assert ros_msg.transforms is not None
    print(counts)
    for t in MAIN_TOPICS:
        assert counts.get(t, 0) > 0, (t, counts)
    assert counts["/auv/odom"] > 50 and counts["/clock"] > 50, counts
    assert decoded > 100


def test_definitions_match_jazzy():
    """The definition constants equal what gen_defs.py makes from the Jazzy wheels' .msg files."""
    share = Path(sys.prefix) / "share"
    if not (share / "nav_msgs" / "msg" / "Odometry.msg").exists():
        pytest.fail(f"no .msg files under {share}", pytrace=False)
    gen = ROOT / "crates" / "hgq_record" / "tools" / "gen_defs.py"
    out = subprocess.run([sys.executable, str(gen), str(share)], capture_output=True, text=True, check=True)
    committed = (ROOT / "crates" / "hgq_record" / "src" / "defs.rs").read_text()
    assert out.stdout == committed, "crates/hgq_record/src/defs.rs is stale: regenerate it"


def test_sigkill_leaves_a_readable_file(tmp_path, launch, ros_env):
    from mcap.exceptions import McapError
    from mcap.stream_reader import StreamReader
    from mcap.records import Message

    rec = _need("hgq_record")
    out = tmp_path / "killed.mcap"
    r = launch([rec, "-o", out, "--flush-s", "0.5"], name="rec")
    time.sleep(1.0)
    sim = launch([sl.bin_dir() / "auv_sim", "--ros-args", "--params-file", sl.PARAMS,
                  "-p", f"scenario:={SMALL_2D}", "-p", "use_sim_time:=true"], name="sim")
    time.sleep(4.0)
    assert sim.popen.poll() is None, sim.output()[-2000:]
    os.kill(r.pid, signal.SIGKILL)
    r.wait(timeout=5)
    n = 0
    topics = set()
    try:
        with open(out, "rb") as f:
            for rec_ in StreamReader(f).records:
                if isinstance(rec_, Message):
                    n += 1
    except (McapError, EOFError, ValueError) as e:  # the unfinished end
        print("stopped at", type(e).__name__, e)
    assert n > 20, n
    # Our reader reads it too: hgq replay reports the truncation instead of failing.
    hgq = _need("hgq")
    p = subprocess.run([str(hgq), "replay", str(out)], capture_output=True, text=True, timeout=60)
    assert "truncated" in p.stdout or p.returncode == 0, p.stdout + p.stderr
    del topics


def _replay(file, *extra):
    hgq = _need("hgq")
    return subprocess.run([str(hgq), "replay", str(file), "--check", *extra], capture_output=True,
                          text=True, timeout=300, cwd=ROOT)


def _counts(stdout, topic):
    """(recorded, replayed) from hgq replay's `TOPIC: recorded N, replayed M` line."""
    m = re.search(re.escape(topic) + r": recorded (\d+), replayed (\d+)", stdout)
    assert m, stdout
    return int(m.group(1)), int(m.group(2))


def test_replay_check_passes_on_the_recording(recording):
    """Bit for bit under use_sim_time, both planners through their journals: block
    routes, obstacle sets, paths, switches and every command."""
    p = _replay(recording, "--scenario", str(SMALL_2D))
    print(p.stdout, p.stderr)
    assert p.returncode == 0, p.stdout + p.stderr
    assert "replay: identical (block routes, obstacles; paths, commands, switches)" in p.stdout, p.stdout
    m = re.search(r"block_planner journal: (\d+) of (\d+) updates followed", p.stdout)
    # block_planner updates at publish_rate_hz 2 over the 20 s mission.
    assert m and m.group(1) == m.group(2) and int(m.group(1)) >= 30, p.stdout
    m = re.search(r"path_selector journal: (\d+) of (\d+) ticks followed", p.stdout)
    assert m and m.group(1) == m.group(2), p.stdout
    ticks = int(m.group(1))
    # small_2d's 20 s mission at control_rate_hz 10, and one command per tick.
    assert ticks >= 150, p.stdout
    recorded, replayed = _counts(p.stdout, "/auv/cmd_vel")
    assert replayed == ticks
    # The recorder may miss the first few (it aligns by the journal) and gets the
    # shutdown's zero command.
    assert ticks - 5 <= recorded <= ticks + 1, p.stdout
    assert "largest difference 0\n" in p.stdout, p.stdout
    assert _counts(p.stdout, "/hgq/path")[0] >= 1


def _tampered(recording, out, topic, msg_type, change, index=0):
    """A copy of `recording` with message `index` of `topic` changed by `change`."""
    from mcap.reader import make_reader
    from mcap.writer import Writer
    from rclpy.serialization import deserialize_message, serialize_message

    with open(recording, "rb") as f, open(out, "wb") as g:
        reader = make_reader(f)
        summary = reader.get_summary()
        w = Writer(g)
        w.start(profile="ros2", library="test")
        ids = {}
        for sid, s in summary.schemas.items():
            ids[sid] = w.register_schema(s.name, s.encoding, s.data)
        chans = {}
        for cid, c in summary.channels.items():
            chans[cid] = w.register_channel(c.topic, c.message_encoding, ids[c.schema_id], c.metadata)
        seen = 0
        for schema, channel, message in reader.iter_messages(log_time_order=False):
            data = message.data
            if channel.topic == topic:
                if seen == index:
                    m = deserialize_message(data, msg_type)
                    change(m)
                    data = serialize_message(m)
                seen += 1
            w.add_message(chans[channel.id], message.log_time, data, message.publish_time, message.sequence)
        w.finish()
    assert seen > index, f"{topic}: {seen} messages"


def test_replay_check_names_a_tampered_message(recording, tmp_path):
    from nav_msgs.msg import Path as PathMsg

    def move(m):
        m.poses[len(m.poses) // 2].pose.position.x += 0.5

    out = tmp_path / "tampered.mcap"
    _tampered(recording, out, "/hgq/path", PathMsg, move)
    p = _replay(out, "--scenario", str(SMALL_2D))
    print(p.stdout, p.stderr)
    assert p.returncode == 1, p.stdout + p.stderr
    assert "/hgq/path message 0" in p.stderr and "position.x" in p.stderr, p.stderr


def test_replay_check_names_a_tampered_command(recording, tmp_path):
    """One recorded /auv/cmd_vel changed by 1e-9 m/s: named, exit 1."""
    from geometry_msgs.msg import Twist

    def nudge(m):
        m.linear.x += 1e-9

    out = tmp_path / "tampered_cmd.mcap"
    _tampered(recording, out, "/auv/cmd_vel", Twist, nudge, index=60)
    p = _replay(out, "--scenario", str(SMALL_2D))
    print(p.stdout, p.stderr)
    assert p.returncode == 1, p.stdout + p.stderr
    assert "/auv/cmd_vel message 60 " in p.stderr and "field linear.x" in p.stderr, p.stderr


def test_replay_check_fails_with_another_heading_gain(recording, tmp_path):
    """heading_gain moves no route or path, only the commands: --check names one."""
    params = yaml.safe_load(sl.PARAMS.read_text())
    params["path_selector"]["ros__parameters"]["heading_gain"] = 1.4
    f = tmp_path / "gain.yaml"
    f.write_text(yaml.safe_dump(params))
    p = _replay(recording, "--scenario", str(SMALL_2D), "--params", str(f))
    print(p.stdout, p.stderr)
    assert p.returncode == 1, p.stdout + p.stderr
    assert "/hgq/path: recorded" in p.stdout
    assert "difference: /hgq/path" not in p.stdout, p.stdout
    assert "/auv/cmd_vel of tick" in p.stderr and "published" in p.stderr, p.stderr


def test_replay_check_fails_with_other_params(recording, tmp_path):
    """Another gamma re-plans the mission: --check names the path, --out shows it."""
    params = yaml.safe_load(sl.PARAMS.read_text())
    # Another discount: another value field, another followed path.
    params["/**"]["ros__parameters"]["gamma"] = 0.95
    f = tmp_path / "other.yaml"
    f.write_text(yaml.safe_dump(params))
    out = tmp_path / "out"
    p = _replay(recording, "--scenario", str(SMALL_2D), "--params", str(f), "--out", str(out))
    print(p.stdout, p.stderr)
    assert p.returncode == 1, p.stdout + p.stderr
    assert "differs" in p.stderr and "/hgq/path message 0" in p.stderr, p.stderr
    s = json.loads((out / "replay.json").read_text())
    assert s["identical"] is False and s["params"] == str(f)
    assert s["differences"][0].startswith("/hgq/path message 0"), s
    assert s["paths"]["recorded"] >= 1 and s["paths"]["replayed"] >= 1, s
    # Every output the replay computed, re-planned with the other gamma.
    out_ = s["replayed"]
    assert len(out_["paths"]) == s["paths"]["replayed"] and len(out_["paths"][0]) >= 2
    assert len(out_["block_routes"]) == s["block_routes"]["replayed"]
    assert len(out_["cmd_vel"]) == s["cmd_vel"]["replayed"] and len(out_["cmd_vel"][0]) == 6
    assert out_["paths"][0][-1][:2] == pytest.approx([8.5, 8.5], abs=0.6)
    png = (out / "replay.png").read_bytes()
    assert png.startswith(b"\x89PNG") and len(png) > 20_000, len(png)
    # The same recording with its own parameters: identical, in the JSON too.
    p = _replay(recording, "--scenario", str(SMALL_2D), "--out", str(tmp_path / "same"))
    assert p.returncode == 0, p.stdout + p.stderr
    s = json.loads((tmp_path / "same" / "replay.json").read_text())
    assert s["identical"] is True and s["differences"] == [], s
    assert s["cmd_max_difference"] == 0, s


def test_report_on_the_recording(recording, tmp_path):
    """hgq report: two figures and a summary that agree with the recording."""
    from mcap.reader import make_reader
    from rclpy.serialization import deserialize_message
    from diagnostic_msgs.msg import DiagnosticArray
    from nav_msgs.msg import Path as PathMsg

    hgq = _need("hgq")
    out = tmp_path / "report"
    p = subprocess.run([str(hgq), "report", str(recording), "--out", str(out), "--scenario", str(SMALL_2D)],
                       capture_output=True, text=True, timeout=120, cwd=ROOT)
    print(p.stdout, p.stderr)
    assert p.returncode == 0, p.stdout + p.stderr
    for f in ("mission.png", "timeseries.png"):
        data = (out / f).read_bytes()
        assert data[:8] == b"\x89PNG\r\n\x1a\n" and 10_000 < len(data) < 2_000_000, (f, len(data))
    s = json.loads((out / "summary.json").read_text())
    counts, paths, switches = {}, [], None
    with open(recording, "rb") as f:
        msgs = list(make_reader(f).iter_messages(topics=["/hgq/path", "/diagnostics", "/hgq/estimate"],
                                                 log_time_order=True))
    for _, channel, message in msgs:
        counts[channel.topic] = counts.get(channel.topic, 0) + 1
        if channel.topic == "/hgq/path":
            m = deserialize_message(message.data, PathMsg)
            pts = [(q.pose.position.x, q.pose.position.y, q.pose.position.z) for q in m.poses]
            if pts and (not paths or paths[-1] != pts):
                paths.append(pts)
        elif channel.topic == "/diagnostics":
            for st in deserialize_message(message.data, DiagnosticArray).status:
                if st.name.endswith("path_selector"):
                    for kv in st.values:
                        if kv.key == "switches":
                            switches = int(kv.value)
    assert s["message_counts"]["/hgq/path"] == counts["/hgq/path"]
    assert s["message_counts"]["/hgq/estimate"] == counts["/hgq/estimate"]
    assert s["path_changes"] == len(paths) - 1, (s, len(paths))
    assert s["switches"] == switches
    assert s["ground_truth"] is True and s["time_base"] == "/clock"
    # small_2d: start (1.5, 1.5) to goal (8.5, 8.5) around a wall, no collision.
    assert s["distance_m"] > 9.8 and 0 < s["duration_s"] < 300, s
    assert 0 < s["min_clearance_m"] < 3 and 0 <= s["max_estimate_error_m"] < 2, s


def test_replay_bad_input_is_a_clear_error(tmp_path):
    bad = tmp_path / "bad.mcap"
    bad.write_bytes(b"\x89MCAP0\r\n garbage")
    for f in (bad, tmp_path / "missing.mcap"):
        p = _replay(f)
        assert p.returncode == 2, p.stdout + p.stderr
        assert "hgq: error:" in p.stderr and "internal error" not in p.stderr, p.stderr


def _navigate(rclpy_node, client, x, y, timeout=120.0):
    """Sends a navigate_to_pose goal in map and, with a timeout, waits for its
    result: the status."""
    from nav2_msgs.action import NavigateToPose

    g = NavigateToPose.Goal()
    g.pose.header.frame_id = "map"
    g.pose.pose.position.x, g.pose.pose.position.y = x, y
    g.pose.pose.orientation.w = 1.0
    fut = client.send_goal_async(g, feedback_callback=lambda _f: None)
    rclpy_node.executor.spin_until_future_complete(fut, timeout_sec=30.0)
    handle = fut.result()
    assert handle is not None and handle.accepted, handle
    res = handle.get_result_async()
    if timeout is None:
        return None
    rclpy_node.executor.spin_until_future_complete(res, timeout_sec=timeout)
    assert res.done(), f"navigate_to_pose ({x}, {y}): no result in {timeout} s"
    return res.result().status


def test_replay_follows_navigate_to_pose_goals(rclpy_node, domain_id, tmp_path):
    """Two goals on the action (feedback every 0.5 s wall while each runs) in a
    recorded small_2d run: the replay follows both journals to their end, every
    command bit for bit."""
    from action_msgs.msg import GoalStatus
    from nav2_msgs.action import NavigateToPose
    from rclpy.action import ActionClient

    for n in (*sl.NODES, "hgq_monitor", "hgq_record", "hgq"):
        _need(n)
    env = _env(tmp_path, "nav")
    env["ROS_DOMAIN_ID"] = str(domain_id)
    log = open(tmp_path / "sim.log", "wb")
    sim = subprocess.Popen([str(SIM_SH), "--scenario", str(SMALL_2D), "--rtf", "5", "--timeout", "300",
                            "--record", str(tmp_path / "bags")], env=env, stdout=log,
                           stderr=subprocess.STDOUT)
    try:
        client = ActionClient(rclpy_node.node, NavigateToPose, "/navigate_to_pose")
        assert client.wait_for_server(timeout_sec=60.0), "no navigate_to_pose server"
        # Below the wall (x 4-5, y 2-7), then the scenario's goal, where
        # hgq_monitor ends the run.
        assert _navigate(rclpy_node, client, 8.5, 1.5) == GoalStatus.STATUS_SUCCEEDED
        # hgq_monitor ends the suite as that goal is reached (its result may
        # not come out before path_selector stops).
        _navigate(rclpy_node, client, 8.5, 8.5, timeout=None)
        rclpy_node.spin_until(lambda: sim.poll() is not None, 120.0)
        assert sim.wait(timeout=5) == 0, (tmp_path / "sim.log").read_text(errors="replace")[-3000:]
    finally:
        if sim.poll() is None:
            sim.send_signal(signal.SIGINT)
            sim.wait(timeout=30)
        log.close()
    sel_log = (tmp_path / "log-nav" / "path_selector.log").read_text(errors="replace")
    assert "navigate_to_pose: goal [8.50, 1.50, 0.00] taken" in sel_log, sel_log[-2000:]
    files = sorted((tmp_path / "bags").glob("*.mcap"))
    assert len(files) == 1, files
    p = _replay(files[0], "--scenario", str(SMALL_2D))
    print(p.stdout, p.stderr)
    assert p.returncode == 0, p.stdout + p.stderr
    assert "replay: identical (block routes, obstacles; paths, commands, switches)" in p.stdout, p.stdout
    m = re.search(r"path_selector journal: (\d+) of (\d+) ticks followed", p.stdout)
    assert m and m.group(1) == m.group(2) and int(m.group(1)) >= 50, p.stdout
    # Both goals' paths were followed: more than the one path of the scenario's goal.
    assert _counts(p.stdout, "/hgq/path")[0] >= 2, p.stdout
