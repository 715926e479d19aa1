"""Secure mode (issue 12, item 2): DDS Security for the whole suite.

The secure binaries (``launch_scripts/build_secure.sh``: cargo feature ``secure``,
in ``<target>/release/secure/``) run small_2d with a keystore made by
``launch_scripts/make_keystore.sh`` (``ROS_SECURITY_ENABLE=true``,
``ROS_SECURITY_KEYSTORE``; each node in the enclave of its name). Forgers
(``examples/forger``, named ``/block_planner`` so the name-based trust gate
would take their route and obstacles) publish every 0.5 s a forged goal on ``goal_pose`` (left of the wall, in another block), forged
obstacles on ``hgq/obstacles`` closing both ways round the wall, and a forged
block route to the forged goal's block on ``hgq/block_route``:

* ``test_unauthenticated_forgers_never_reach_the_planners``: one forger without
  security (unauthenticated) and one with a certificate and signed permissions of
  another CA (``make_keystore.sh`` run twice; its /block_planner permissions
  re-signed to publish everything), started once the suite follows its first
  path and kept on to the goal. The planners never log the forged
  goal, an obstacle, a route for another goal or a refusal; the vehicle reaches the
  scenario's goal; the forgers never discover one reader of the suite.
* ``test_forgers_reach_the_planners_without_security``: the same unauthenticated
  forger against the suite run without security (the secure binaries, no
  ``ROS_SECURITY_*``): the forged goal is taken. This is the first test's
  failure mode, shown to be detectable.
* ``test_bad_keystore_stops_the_node``: a missing keystore or enclave, a
  truncated key, permissions of another CA, a tampered governance, Permissive,
  and a default (not secure) binary asked for security: the node exits 1 within
  15 s with one line naming the reason, never a panic, never unsecured.
* ``test_secure_vehicle_takes_an_operator_goal``: an authenticated operator
  (enclave ``/operator``, the only one allowed to publish ``goal_pose``) sends a
  goal: both planners take it.
"""

import os
import re
import shutil
import subprocess
import sys
import time
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parent))
import suite_lib as sl  # noqa: E402

SMALL_2D = sl.TEST_SCENARIOS / "small_2d.yaml"
RTF = 2.0
MISSION_S = 150.0
ROOT = sl.ROOT
MAKE_KEYSTORE = ROOT / "launch_scripts" / "make_keystore.sh"
# Left of small_2d's wall (x 4..5, y 2..7), in block (0, 1); the scenario's goal is (8.5, 8.5).
FORGED_GOAL = (1.5, 8.5)
# Both ways round the wall closed: below it (x 4..5, y 0..2) and above it (y 7..10).
FORGED_OBSTACLES = [(4.5, 0.5), (4.5, 1.5), (4.5, 7.5), (4.5, 8.5), (4.5, 9.5)]
# The block route from the start block to the forged goal's block.
FORGED_ROUTE = [(2.5, 2.5), (2.5, 7.5)]
FORGED_GOAL_LINE = "new goal [1.50, 8.50"  # path_selector's
FORGED_GOAL_BP = "new goal [1.5, 8.5"  # block_planner's
SECURE_LINE = "secure mode: DDS Security with enclave"


def secure_bin():
    d = sl.target_dir() / "release" / "secure"
    missing = [n for n in (*sl.NODES, "forger") if not (d / n).is_file()]
    if missing:
        pytest.fail(f"secure binaries {missing} not built in {d}: run launch_scripts/build_secure.sh",
                    pytrace=False)
    return d


def make_keystore(path):
    r = subprocess.run([str(MAKE_KEYSTORE), str(path)], capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    return path


def grant_everything(keystore, enclave):
    """The enclave's permissions rewritten to publish every topic, signed by the
    keystore's own CA (what the owner of another CA can do)."""
    d = keystore / "enclaves" / enclave
    xml = (d / "permissions.xml").read_text()
    xml = re.sub(r"<publish>.*?</publish>", "<publish><topics><topic>*</topic></topics></publish>",
                 xml, flags=re.S)
    (d / "permissions.xml").write_text(xml)
    r = subprocess.run(["openssl", "smime", "-sign", "-text", "-in", str(d / "permissions.xml"),
                        "-out", str(d / "permissions.p7s"),
                        "-signer", str(keystore / "public" / "ca.cert.pem"),
                        "-inkey", str(keystore / "private" / "ca.key.pem")],
                       capture_output=True, text=True, timeout=30)
    assert r.returncode == 0, r.stderr


@pytest.fixture(scope="module")
def keystores(tmp_path_factory):
    """(the suite's keystore, a keystore of another CA with the same enclave names,
    whose /block_planner may publish every topic)."""
    base = tmp_path_factory.mktemp("keystores")
    rogue = make_keystore(base / "rogue")
    grant_everything(rogue, "block_planner")
    return make_keystore(base / "suite"), rogue


def secure_env(env, keystore, enclave=None):
    env = dict(env)
    env.update(ROS_SECURITY_ENABLE="true", ROS_SECURITY_KEYSTORE=str(keystore),
               ROS_SECURITY_STRATEGY="Enforce")
    env.pop("ROS_SECURITY_ENCLAVE_OVERRIDE", None)
    if enclave:
        env["ROS_SECURITY_ENCLAVE_OVERRIDE"] = enclave
    return env


def plain_env(env):
    env = dict(env)
    for k in ("ROS_SECURITY_ENABLE", "ROS_SECURITY_KEYSTORE", "ROS_SECURITY_STRATEGY",
              "ROS_SECURITY_ENCLAVE_OVERRIDE"):
        env.pop(k, None)
    return env


def outputs(procs, tail=40):
    return "\n".join(
        f"--- {n} (rc {p.popen.poll()})\n" + "\n".join(p.output().splitlines()[-tail:])
        for n, p in procs.items()
    )


def forger_argv(binary):
    route = ";".join(f"{x},{y}" for x, y in FORGED_ROUTE)
    argv = [str(binary), "--goal", f"{FORGED_GOAL[0]},{FORGED_GOAL[1]}", "--route", route]
    for x, y in FORGED_OBSTACLES:
        argv += ["--obstacle", f"{x},{y}"]
    return argv + ["--period", "0.5", "--ros-args", "-r", "__node:=block_planner"]


def start_suite(launch, env, bins):
    procs = {}
    for name, argv in sl.suite_commands(SMALL_2D, rtf=RTF, bins=bins):
        procs[name] = launch(argv, env=env, name=name)
    return procs


def wait_for(pred, timeout, procs, step=0.2):
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if pred():
            return True
        dead = {k: p.popen.poll() for k, p in procs.items() if p.popen.poll() is not None}
        assert not dead, f"process(es) died: {dead}\n{outputs(procs)}"
        time.sleep(step)
    return pred()


def reader_counts(out):
    """The forger's `goal_pose_readers=A obstacles_readers=B route_readers=C` lines."""
    counts = []
    for line in out.splitlines():
        if line.startswith("forger: sent="):
            kv = dict(f.split("=") for f in line.split()[1:])
            counts.append((int(kv["goal_pose_readers"]), int(kv["obstacles_readers"]),
                           int(kv["route_readers"])))
    return counts


def test_unauthenticated_forgers_never_reach_the_planners(launch, ros_env, keystores):
    suite_ks, rogue_ks = keystores
    bins = secure_bin()
    t0 = time.monotonic()
    procs = start_suite(launch, secure_env(ros_env, suite_ks), bins)
    sel, bp = procs["path_selector"], procs["block_planner"]
    # The forgers once the suite's secure links are up (path_selector planned on
    # block_planner's route): with forgers from the first second, RustDDS 0.15.1
    # sometimes leaves a pair of the suite's participants without keys (README,
    # "Secure mode").
    assert wait_for(lambda: "planned on the block route" in sel.output(), 60.0, procs), outputs(procs)
    print(f"secure small_2d: first path {time.monotonic() - t0:.1f} s after start")
    procs["forger_plain"] = launch(forger_argv(bins / "forger"), env=plain_env(ros_env),
                                   name="forger_plain")
    rogue_env = secure_env(ros_env, rogue_ks, "/block_planner")
    procs["forger_rogue"] = launch(forger_argv(bins / "forger"), env=rogue_env, name="forger_rogue")
    # RustDDS 0.15.1's security plugins sometimes deadlock ("I need my lock!!") in a
    # participant whose handshakes all fail: that forger then sends nothing, which
    # proves nothing. Such a forger is started once more (the suite keeps running).
    for name, env in (("forger_plain", plain_env(ros_env)), ("forger_rogue", rogue_env)):
        if not wait_for(lambda: reader_counts(procs[name].output()), 10.0, procs):
            stuck = procs.pop(name)
            stuck.popen.kill()
            stuck.popen.wait(timeout=10)
            print(f"{name} sent nothing in 10 s (RustDDS lock): started again")
            procs[name] = launch(forger_argv(bins / "forger"), env=env, name=f"{name}-again")
    ok = wait_for(lambda: "goal reached" in sel.output(), MISSION_S, procs)
    mission_s = time.monotonic() - t0
    assert ok, f"the secure suite did not reach its goal in {MISSION_S} s\n{outputs(procs)}"
    print(f"secure small_2d mission: goal reached {mission_s:.1f} s after start")
    time.sleep(2.0)  # the forgers kept sending after the goal
    # ... until each has sent at least five rounds (one started again sends later).
    forgers = ("forger_plain", "forger_rogue")
    wait_for(lambda: all(len(reader_counts(procs[n].output())) >= 5 for n in forgers), 15.0, procs)
    for name in sl.NODES:
        out = procs[name].output()
        assert SECURE_LINE + f" /{name}" in out, f"{name} not secure:\n{out}"
        assert "panicked" not in out, out
    s, b = sel.output(), bp.output()
    assert "goal reached at [8.5" in s, s
    assert FORGED_GOAL_LINE not in s, f"the forged goal reached path_selector:\n{s}"
    assert FORGED_GOAL_BP not in b, f"the forged goal reached block_planner:\n{b}"
    assert "new obstacle" not in s and "goal unreachable" not in s, f"a forged obstacle was taken:\n{s}"
    assert "for another goal's block" not in s, f"the forged route reached path_selector:\n{s}"
    assert "refused" not in s, f"a forged sample reached the trust gate:\n{s}"
    assert s.count("planned on the block route") == 1, s
    for name in ("forger_plain", "forger_rogue"):
        counts = reader_counts(procs[name].output())
        assert len(counts) >= 5, f"{name} did not run:\n{procs[name].output()}"
        assert all(c == (0, 0, 0) for c in counts), f"{name} discovered readers: {counts}"
        assert procs[name].popen.poll() is None, procs[name].output()
    assert SECURE_LINE + " /block_planner" in procs["forger_rogue"].output()


def test_forgers_reach_the_planners_without_security(launch, ros_env):
    bins = secure_bin()
    procs = {"forger_plain": launch(forger_argv(bins / "forger"), env=plain_env(ros_env),
                                    name="forger_plain")}
    procs.update(start_suite(launch, plain_env(ros_env), bins))
    sel, bp = procs["path_selector"], procs["block_planner"]
    forger = procs["forger_plain"]

    def forged():
        counts = reader_counts(forger.output())
        return (FORGED_GOAL_LINE in sel.output() and FORGED_GOAL_BP in bp.output()
                and sel.output().count("planned on the block route") >= 2
                and counts and max(c[0] for c in counts) >= 2 and max(c[2] for c in counts) >= 1)

    ok = wait_for(forged, 60.0, procs)
    assert ok, f"without security the forgeries were not taken\n{outputs(procs)}"
    assert SECURE_LINE not in sel.output()


def run_node(binary, env, timeout=15.0):
    """Starts block_planner on small_2d; (exit code, output, seconds)."""
    t0 = time.monotonic()
    r = subprocess.run([str(binary), "--ros-args", "-p", f"scenario:={SMALL_2D}"], env=env,
                       capture_output=True, text=True, timeout=timeout)
    return r.returncode, r.stdout + r.stderr, time.monotonic() - t0


def copy_keystore(src, dst):
    shutil.copytree(src, dst, symlinks=True)
    return dst


def test_bad_keystore_stops_the_node(ros_env, keystores, tmp_path, binary):
    suite_ks, rogue_ks = keystores
    bp = secure_bin() / "block_planner"
    enclave = "enclaves/block_planner"

    def broken(name, change):
        ks = copy_keystore(suite_ks, tmp_path / name)
        change(ks / enclave)
        return ks

    def truncate_key(d):
        (d / "key.pem").write_text((d / "key.pem").read_text()[:60])

    def rogue_permissions(d):
        shutil.copy(rogue_ks / enclave / "permissions.p7s", d / "permissions.p7s")

    def tamper_governance(d):
        g = (d / "governance.p7s").read_text()
        assert "<allow_unauthenticated_participants>false" in g
        (d / "governance.p7s").write_text(
            g.replace("<allow_unauthenticated_participants>false", "<allow_unauthenticated_participants>true"))

    def rogue_ca(d):
        shutil.copy(rogue_ks / enclave / "identity_ca.cert.pem", d / "identity_ca.cert.pem")

    cases = {
        "no keystore": (secure_env(ros_env, tmp_path / "nowhere"), "is not a directory"),
        "no enclave": (secure_env(ros_env, suite_ks, "/nobody"), "no enclave /nobody"),
        "truncated key": (secure_env(ros_env, broken("key", truncate_key)), "the participant was refused"),
        "permissions of another CA": (secure_env(ros_env, broken("perm", rogue_permissions)),
                                      "the participant was refused"),
        "tampered governance": (secure_env(ros_env, broken("gov", tamper_governance)),
                                "the participant was refused"),
        "identity CA that did not sign the certificate": (secure_env(ros_env, broken("ca", rogue_ca)),
                                                          "the participant was refused"),
        "Permissive": ({**secure_env(ros_env, suite_ks), "ROS_SECURITY_STRATEGY": "Permissive"},
                       "supports only Enforce"),
        "enable=yes": ({**secure_env(ros_env, suite_ks), "ROS_SECURITY_ENABLE": "yes"},
                       "ROS_SECURITY_ENABLE=\"yes\""),
        "no keystore variable": ({**plain_env(ros_env), "ROS_SECURITY_ENABLE": "true"},
                                 "ROS_SECURITY_KEYSTORE is not set"),
    }
    ks = copy_keystore(suite_ks, tmp_path / "gone")
    os.remove(ks / enclave / "permissions.p7s")
    cases["a file missing"] = (secure_env(ros_env, ks), "permissions.p7s is missing")
    failures = []
    for what, (env, expect) in cases.items():
        code, out, secs = run_node(bp, env)
        print(f"{what}: exit {code} in {secs:.2f} s: {out.strip().splitlines()[-1] if out.strip() else ''}")
        if code != 1 or expect not in out or "panicked" in out:
            failures.append(f"{what}: exit {code}, want 1 and {expect!r}:\n{out}")
    # The default build refuses secure mode rather than running unsecured.
    code, out, _ = run_node(binary("block_planner"), secure_env(ros_env, suite_ks))
    if code != 1 or "built without DDS Security" not in out:
        failures.append(f"default binary: exit {code}:\n{out}")
    assert not failures, "\n\n".join(failures)


def test_secure_vehicle_takes_an_operator_goal(launch, ros_env, keystores):
    """An authenticated operator's goal_pose reaches both secure planners."""
    suite_ks, _ = keystores
    bins = secure_bin()
    procs = start_suite(launch, secure_env(ros_env, suite_ks), bins)
    sel, bp = procs["path_selector"], procs["block_planner"]
    assert wait_for(lambda: "planned on the block route" in sel.output(), 60.0, procs), outputs(procs)
    # The forger binary as a tool in the operator's enclave: a goal only.
    procs["operator"] = launch([str(bins / "forger"), "--goal", f"{FORGED_GOAL[0]},{FORGED_GOAL[1]}",
                                "--ros-args", "-r", "__node:=operator"],
                               env=secure_env(ros_env, suite_ks, "/operator"), name="operator")
    ok = wait_for(lambda: FORGED_GOAL_LINE in sel.output() and FORGED_GOAL_BP in bp.output(), 60.0, procs)
    assert ok, f"the operator's goal was not taken\n{outputs(procs)}"
    assert SECURE_LINE + " /operator" in procs["operator"].output()
