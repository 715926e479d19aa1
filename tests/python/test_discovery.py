"""Discovery under a crowd (issue 12, item 4): the whole suite and five rclpy (Fast DDS)
readers started at the same moment, ten times; every reader must receive every topic it
subscribed to, best-effort ones included, and see path_selector's navigate_to_pose
action server ready, within its time limit. A reader that never
matches a writer (the lost best-effort match seen in 2 of 38 launches) fails the test
with the topics it missed and the nodes its graph saw.
Run inside launch_scripts/isolated.sh.
"""

import json
import subprocess
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
import suite_lib as sl  # noqa: E402
from test_suite import outputs  # noqa: E402

HERE = Path(__file__).resolve().parent
SMALL_2D = sl.TEST_SCENARIOS / "small_2d.yaml"
ROUNDS = 10
READERS = 5
READER_TIMEOUT_S = 40.0


def test_five_readers_started_with_the_suite_receive_every_topic(launch, binary, ros_env):
    failures = []
    for r in range(ROUNDS):
        env = dict(ros_env)
        # A fresh domain each round, so no participant of the last round (gone, but
        # still within its lease) is matched.
        env["ROS_DOMAIN_ID"] = str(1 + (int(ros_env["ROS_DOMAIN_ID"]) + 17 * (r + 1)) % 200)
        readers = [subprocess.Popen([sys.executable, str(HERE / "discovery_reader.py"),
                                     "--timeout-s", str(READER_TIMEOUT_S), "--name", f"reader_{r}_{i}"],
                                    env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
                   for i in range(READERS)]
        procs = {name: launch(argv, env=env, name=f"r{r}-{name}")
                 for name, argv in sl.suite_commands(SMALL_2D, rtf=2.0, bins=binary("auv_sim").parent)}
        try:
            for i, p in enumerate(readers):
                out, err = p.communicate(timeout=READER_TIMEOUT_S + 30)
                assert p.returncode == 0, f"round {r} reader {i} exited {p.returncode}: {err[-2000:]}"
                res = json.loads(out.strip().splitlines()[-1])
                missing = [t for t, n in res["counts"].items() if n == 0]
                if missing:
                    failures.append(f"round {r} reader {i}: nothing on {missing}; its graph: {res['nodes']}")
                if res["action_s"] is None:
                    failures.append(f"round {r} reader {i}: navigate_to_pose server never ready; "
                                    f"its graph: {res['nodes']}")
        finally:
            for p in readers:
                if p.poll() is None:
                    p.kill()
                    p.wait(timeout=5)
            for proc in procs.values():
                proc.signal(15)
            deadline = time.monotonic() + 10
            for proc in procs.values():
                try:
                    proc.wait(timeout=max(0.1, deadline - time.monotonic()))
                except subprocess.TimeoutExpired:
                    pass  # the launch fixture kills it at teardown
        if failures and r == 0:
            break
    assert not failures, "\n".join(failures) + "\n" + outputs(procs)
