"""Shared pytest fixtures for the rclpy tests.

* ``domain_id``  -- a ROS_DOMAIN_ID unique to this test (and exported to
  ``os.environ`` for the test's duration, so children and rclpy agree).
* ``ros_env``    -- environment for child processes (domain id, Fast DDS rmw).
* ``launch``     -- start a process; everything it started is killed at teardown.
* ``rclpy_node`` -- an rclpy node in its own context on the test's domain,
  with ``spin_until(predicate, timeout)`` and ``call(client, request)`` helpers.
* ``binary(name)`` -- path of a built binary or example (release first).

Tests that open DDS participants refuse to run outside
``launch_scripts/isolated.sh`` (env HGQ_ISOLATED=1): no DDS packet may
leave the machine.
"""

import itertools
import os
import re
import signal
import subprocess
import time
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
_counter = itertools.count()


def _require_isolation():
    if os.environ.get("HGQ_ISOLATED") != "1":
        pytest.fail(
            "DDS tests must run inside launch_scripts/isolated.sh "
            "(HGQ_ISOLATED=1 not set); refusing to open DDS participants",
            pytrace=False,
        )


@pytest.fixture
def domain_id(monkeypatch):
    """A ROS_DOMAIN_ID in 1..200 unique within this pytest run."""
    _require_isolation()
    # Inside the private netns only our processes exist, so pid-based spreading
    # only matters if several pytest runs share one namespace.
    did = 1 + (os.getpid() * 13 + next(_counter)) % 200
    monkeypatch.setenv("ROS_DOMAIN_ID", str(did))
    return did


@pytest.fixture
def ros_env(domain_id):
    """Environment for child processes (a copy; modify freely)."""
    env = dict(os.environ)
    env["ROS_DOMAIN_ID"] = str(domain_id)
    env.setdefault("RMW_IMPLEMENTATION", "rmw_fastrtps_cpp")
    env.setdefault("ROS_DISTRO", "jazzy")
    env.pop("ROS_LOCALHOST_ONLY", None)
    env.pop("ROS_AUTOMATIC_DISCOVERY_RANGE", None)
    return env


def _target_dirs():
    dirs = []
    for var in ("HGQ_TARGET_DIR", "CARGO_TARGET_DIR"):
        if os.environ.get(var):
            dirs.append(Path(os.environ[var]))
    dirs.append(ROOT / "target")
    return dirs


def find_binary(name):
    """A built binary (bin or example), release preferred; None if absent."""
    for d in _target_dirs():
        for profile in ("release", "debug"):
            for sub in ("", "examples"):
                p = d / profile / sub / name
                if p.is_file() and os.access(p, os.X_OK):
                    return p
    return None


@pytest.fixture
def binary():
    def get(name):
        p = find_binary(name)
        if p is None:
            pytest.fail(
                f"binary {name!r} not built (looked in {[str(d) for d in _target_dirs()]}); "
                "run `cargo build --release --workspace --bins --examples`",
                pytrace=False,
            )
        return p

    return get


class Proc:
    """A started process with its output captured to a file."""

    def __init__(self, popen, log_path):
        self.popen = popen
        self.log_path = log_path

    @property
    def pid(self):
        return self.popen.pid

    def output(self):
        try:
            return self.log_path.read_text(errors="replace")
        except OSError:
            return ""

    def wait_for_output(self, text, timeout=10.0):
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            if text in self.output():
                return True
            if self.popen.poll() is not None:
                return text in self.output()
            time.sleep(0.05)
        return False

    def signal(self, sig):
        if self.popen.poll() is None:
            self.popen.send_signal(sig)

    def wait(self, timeout):
        return self.popen.wait(timeout=timeout)


@pytest.fixture
def launch(ros_env, tmp_path):
    """``launch(cmd, env=None, name=None) -> Proc``; all killed at teardown."""
    procs = []

    def start(cmd, env=None, name=None):
        name = name or f"{Path(str(cmd[0])).name}-{len(procs)}"
        log_path = tmp_path / f"{name}.log"
        log = open(log_path, "wb")
        p = subprocess.Popen(
            [str(c) for c in cmd],
            env=env if env is not None else ros_env,
            stdout=log,
            stderr=subprocess.STDOUT,
            stdin=subprocess.DEVNULL,
            start_new_session=True,
        )
        log.close()
        proc = Proc(p, log_path)
        procs.append(proc)
        return proc

    yield start

    for proc in procs:
        if proc.popen.poll() is None:
            try:
                os.killpg(proc.popen.pid, signal.SIGTERM)
            except ProcessLookupError:
                pass
    for proc in procs:
        try:
            proc.popen.wait(timeout=5)
        except subprocess.TimeoutExpired:
            try:
                os.killpg(proc.popen.pid, signal.SIGKILL)
            except ProcessLookupError:
                pass
            proc.popen.wait(timeout=5)


class RclpyHelper:
    """An rclpy node in a private context, with bounded spin helpers."""

    def __init__(self, domain_id, name):
        import rclpy
        from rclpy.executors import SingleThreadedExecutor

        self.rclpy = rclpy
        self.context = rclpy.Context()
        rclpy.init(context=self.context, domain_id=domain_id)
        self.node = rclpy.create_node(name, context=self.context)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)

    def spin_until(self, predicate, timeout=10.0, step=0.05):
        """Spin until ``predicate()`` is truthy; returns its last value."""
        deadline = time.monotonic() + timeout
        while True:
            value = predicate()
            if value or time.monotonic() >= deadline:
                return value
            self.executor.spin_once(timeout_sec=step)

    def spin_for(self, seconds):
        deadline = time.monotonic() + seconds
        while time.monotonic() < deadline:
            self.executor.spin_once(timeout_sec=0.05)

    def call(self, client, request, timeout=10.0):
        """Call a service (waiting for it first); None on timeout."""
        if not client.wait_for_service(timeout_sec=timeout):
            return None
        future = client.call_async(request)
        self.executor.spin_until_future_complete(future, timeout_sec=timeout)
        return future.result() if future.done() else None

    def node_present(self, name, namespace):
        return (name, namespace) in self.node.get_node_names_and_namespaces()

    def close(self):
        self.executor.remove_node(self.node)
        self.node.destroy_node()
        self.executor.shutdown(timeout_sec=1.0)
        self.rclpy.shutdown(context=self.context)


@pytest.fixture
def rclpy_node(domain_id, request):
    name = "pytest_" + re.sub(r"[^A-Za-z0-9_]", "_", request.node.name)[:40]
    helper = RclpyHelper(domain_id, re.sub(r"_+", "_", name))
    yield helper
    helper.close()
