#!/usr/bin/env python3
"""DDS benchmark: nav_msgs/Path latency and throughput between ros2-client
(RustDDS, through hgq_node) and rclpy (rmw_fastrtps_cpp).

Paths measured (publisher -> subscriber, each a separate process):

* ``rust-rclpy``  crates/hgq_node/examples/path_pub.rs -> bench/rclpy_path_sub.py
* ``rclpy-rclpy`` bench/rclpy_path_pub.py              -> bench/rclpy_path_sub.py
* ``rust-rust``   crates/hgq_node/examples/path_pub.rs -> crates/hgq_node/examples/path_sub.rs

For each path and path size: a latency run (``--warmup`` discarded messages,
then ``--samples`` at ``--rate`` Hz; latency = receive time - header.stamp,
both CLOCK_REALTIME on this machine) and a throughput run (``--flood-count``
messages back to back; throughput = messages received / (last - first
receive)). QoS everywhere: reliable, volatile, keep last ``--depth``.

Two subscriber modes (``--sub-modes``):

* ``transport``: the rclpy subscriber takes the serialized message
  (``raw=True``) and reads only stamp and frame_id: the DDS path (publisher
  serialisation, RTPS, Fast DDS reception, rmw take, rclpy callback dispatch)
  without rclpy's Python message conversion. The Rust subscriber always
  deserialises (serde, microseconds).
* ``decoded``: the rclpy subscriber gets a ``nav_msgs.msg.Path`` as a normal
  callback does. rclpy's conversion costs ~10 ms per 100 and ~0.1 s per 1000
  poses on a busy 2-core machine, so these runs go at ``--decoded-rate`` Hz
  (``--decoded-samples`` samples) to stay below the subscriber's capacity.
  Only for paths that end in rclpy.

Must run inside launch_scripts/isolated.sh (HGQ_ISOLATED=1): no DDS packet may
leave the machine. bench/run_dds_bench.sh builds, sets up the venv and does
that. Prints a markdown table; ``--json FILE`` writes every figure.
"""

import argparse
import json
import os
import platform
import signal
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
BENCH = ROOT / "bench"

PATHS = {
    "rust-rclpy": ("rust", "rclpy"),
    "rclpy-rclpy": ("rclpy", "rclpy"),
    "rust-rust": ("rust", "rust"),
}
LABELS = {
    "rust-rclpy": "ros2-client -> rclpy",
    "rclpy-rclpy": "rclpy -> rclpy",
    "rust-rust": "ros2-client -> ros2-client",
}
BASELINE = "rclpy-rclpy"


def parse_args(argv=None):
    p = argparse.ArgumentParser(description="nav_msgs/Path DDS latency and throughput")
    p.add_argument("--paths", default="rust-rclpy,rclpy-rclpy,rust-rust",
                   help="comma-separated subset of " + ",".join(PATHS))
    p.add_argument("--poses", default="100,1000", help="comma-separated path sizes")
    p.add_argument("--samples", type=int, default=500, help="latency samples per run")
    p.add_argument("--warmup", type=int, default=50, help="messages discarded first")
    p.add_argument("--rate", type=float, default=50.0, help="latency run rate [Hz]")
    p.add_argument("--flood-count", type=int, default=1000,
                   help="messages per throughput run (0: no throughput runs)")
    p.add_argument("--depth", type=int, default=10, help="keep-last depth")
    p.add_argument("--sub-modes", default="transport,decoded",
                   help="comma-separated subset of transport,decoded")
    p.add_argument("--decoded-rate", type=float, default=5.0,
                   help="latency run rate with decoding rclpy subscribers [Hz]")
    p.add_argument("--decoded-samples", type=int, default=100)
    p.add_argument("--decoded-warmup", type=int, default=10)
    p.add_argument("--repeat", type=int, default=1, help="run the whole set N times")
    p.add_argument("--domain-id", type=int,
                   default=int(os.environ.get("ROS_DOMAIN_ID", "77")))
    p.add_argument("--bin-dir", default=None,
                   help="directory holding the path_pub/path_sub examples "
                        "(default: $HGQ_TARGET_DIR, $CARGO_TARGET_DIR or target, /release/examples)")
    p.add_argument("--python", default=sys.executable, help="interpreter for the rclpy side")
    p.add_argument("--logdir", default=None, help="keep child logs here (default: temp dir)")
    p.add_argument("--json", default=None, help="write results to this file")
    p.add_argument("--quiet", action="store_true", help="no progress lines")
    o = p.parse_args(argv)
    o.paths = [x.strip() for x in o.paths.split(",") if x.strip()]
    for x in o.paths:
        if x not in PATHS:
            p.error(f"unknown path {x!r}; choose from {', '.join(PATHS)}")
    o.poses = [int(x) for x in o.poses.split(",") if x.strip()]
    o.sub_modes = [x.strip() for x in o.sub_modes.split(",") if x.strip()]
    for x in o.sub_modes:
        if x not in ("transport", "decoded"):
            p.error(f"unknown subscriber mode {x!r}")
    return o


def find_bin_dir(explicit):
    if explicit:
        return Path(explicit)
    for var in ("HGQ_TARGET_DIR", "CARGO_TARGET_DIR"):
        if os.environ.get(var):
            d = Path(os.environ[var]) / "release" / "examples"
            if (d / "path_pub").is_file():
                return d
    return ROOT / "target" / "release" / "examples"


class Child:
    """A child process in its own session, output captured to a log file."""

    def __init__(self, name, cmd, env, logdir):
        self.name = name
        self.log_path = Path(logdir) / f"{name}.log"
        with open(self.log_path, "wb") as log:
            self.popen = subprocess.Popen(
                [str(c) for c in cmd], env=env, stdout=log, stderr=subprocess.STDOUT,
                stdin=subprocess.DEVNULL, start_new_session=True)

    def output(self):
        try:
            return self.log_path.read_text(errors="replace")
        except OSError:
            return ""

    def wait_for(self, text, timeout):
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            if text in self.output():
                return True
            if self.popen.poll() is not None:
                return text in self.output()
            time.sleep(0.02)
        return False

    def wait(self, timeout):
        try:
            return self.popen.wait(timeout=timeout)
        except subprocess.TimeoutExpired:
            return None

    def stop(self, grace=5.0):
        """SIGTERM the process group, SIGKILL after ``grace`` seconds."""
        if self.popen.poll() is None:
            self._kill(signal.SIGTERM)
            if self.wait(grace) is None:
                self._kill(signal.SIGKILL)
                self.wait(5.0)
        return self.popen.returncode

    def _kill(self, sig):
        try:
            os.killpg(self.popen.pid, sig)
        except ProcessLookupError:
            pass


def schedule(o, sub_mode, flood):
    """(rate Hz, warmup, samples) of one run."""
    if flood:
        return o.rate, 0, o.flood_count
    if sub_mode == "decoded":
        return o.decoded_rate, o.decoded_warmup, o.decoded_samples
    return o.rate, o.warmup, o.samples


def pub_cmd(kind, o, topic, poses, sched, flood, bin_dir):
    rate, warmup, count = sched
    args = ["--poses", poses, "--rate", rate, "--count", count, "--warmup", warmup,
            "--topic", topic, "--depth", o.depth]
    if flood:
        args.append("--flood")
    if kind == "rust":
        return [bin_dir / "path_pub", *args]
    return [o.python, BENCH / "rclpy_path_pub.py", *args]


def sub_cmd(kind, o, topic, expect, out, timeout_s, sub_mode, bin_dir):
    args = ["--topic", topic, "--expect", expect, "--depth", o.depth, "--idle-s", 5.0,
            "--timeout-s", timeout_s, "--out", out]
    if kind == "rust":
        return [bin_dir / "path_sub", *args]
    if sub_mode == "transport":
        args.append("--raw")
    return [o.python, BENCH / "rclpy_path_sub.py", *args]


def parse_done(text):
    """``path_pub: done sent=N seconds=S ...`` -> dict of numbers."""
    for line in text.splitlines():
        if "path_pub: done" in line:
            fields = dict(kv.split("=", 1) for kv in line.split("done", 1)[1].split())
            return {k: float(v) for k, v in fields.items()}
    return None


def percentile(sorted_values, q):
    """Linear-interpolated percentile (q in 0..100) of an ascending list."""
    if not sorted_values:
        return float("nan")
    if len(sorted_values) == 1:
        return sorted_values[0]
    pos = (len(sorted_values) - 1) * q / 100.0
    lo = int(pos)
    hi = min(lo + 1, len(sorted_values) - 1)
    return sorted_values[lo] + (sorted_values[hi] - sorted_values[lo]) * (pos - lo)


def run_one(o, path, poses, sub_mode, flood, run_index, env, bin_dir, logdir, children):
    """One publisher/subscriber pair; returns a result dict."""
    pub_kind, sub_kind = PATHS[path]
    mode = "throughput" if flood else "latency"
    sched = schedule(o, sub_mode, flood)
    rate, warmup, count = sched
    tag = f"r{run_index}_{path}_{poses}_{sub_mode}_{mode}".replace("-", "_")
    topic = f"/bench/{tag}"
    expect = warmup + count
    send_s = 0.0 if flood else expect / rate
    timeout_s = 30.0 + send_s + (expect * 0.2 if flood else 0.0)
    out = Path(logdir) / f"{tag}.json"

    sub = Child(f"{tag}_sub",
                sub_cmd(sub_kind, o, topic, expect, out, timeout_s, sub_mode, bin_dir),
                env, logdir)
    children.append(sub)
    if not sub.wait_for("path_sub: ready", 30.0):
        raise RuntimeError(f"{tag}: subscriber not ready:\n{sub.output()}")
    pub = Child(f"{tag}_pub", pub_cmd(pub_kind, o, topic, poses, sched, flood, bin_dir),
                env, logdir)
    children.append(pub)
    rc = sub.wait(timeout_s + 15.0)
    pub_rc = pub.stop()
    if rc is None:
        sub.stop()
        raise RuntimeError(f"{tag}: subscriber did not finish:\n{sub.output()}\n{pub.output()}")
    if rc != 0 or not out.is_file():
        raise RuntimeError(f"{tag}: subscriber failed (rc {rc}):\n{sub.output()}")
    done = parse_done(pub.output())
    if done is None:
        raise RuntimeError(f"{tag}: publisher did not finish (rc {pub_rc}):\n{pub.output()}")
    return analyse(json.loads(out.read_text()), done, path, poses, sub_mode, flood, sched,
                   run_index)


def analyse(data, done, path, poses, sub_mode, flood, sched, run_index):
    """Figures of one run from the subscriber's JSON and the publisher's done line."""
    mode = "throughput" if flood else "latency"
    rate, warmup, count = sched
    expect = warmup + count
    seqs = data["seq"]
    result = {
        "run": run_index, "path": path, "label": LABELS[path], "poses": poses,
        "sub_mode": sub_mode, "mode": mode, "rate_hz": None if flood else rate,
        "expected": expect, "sent": int(done["sent"]), "received": data["received"],
        "unique": data["unique"], "lost": expect - data["unique"],
        "duplicates": data["received"] - data["unique"], "bad": data["bad"],
        "publisher_would_block": int(done.get("would_block", 0)),
    }
    if flood:
        recv = data["recv_ns"]
        span = (max(recv) - min(recv)) * 1e-9 if len(recv) > 1 else float("nan")
        result.update({
            "receive_span_s": span,
            "received_per_s": (len(recv) - 1) / span if span > 0 else float("nan"),
            "publisher_seconds": done["seconds"],
            "sent_per_s": done["sent"] / done["seconds"] if done["seconds"] > 0 else float("nan"),
            "last_arrived": (expect - 1) in set(seqs),
        })
    else:
        lat = sorted(ns * 1e-6 for s, ns in zip(seqs, data["lat_ns"]) if s >= warmup)
        result.update({
            "samples": len(lat),
            "p50_ms": percentile(lat, 50), "p95_ms": percentile(lat, 95),
            "p99_ms": percentile(lat, 99),
            "mean_ms": statistics.fmean(lat) if lat else float("nan"),
            "min_ms": lat[0] if lat else float("nan"),
            "max_ms": lat[-1] if lat else float("nan"),
        })
    return result


def machine_info():
    info = {"nproc": os.cpu_count(), "kernel": platform.release(),
            "python": platform.python_version()}
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                info["cpu"] = line.split(":", 1)[1].strip()
                break
        for line in Path("/proc/meminfo").read_text().splitlines():
            if line.startswith("MemTotal"):
                info["memory_gib"] = round(int(line.split()[1]) / 2**20, 1)
                break
    except OSError:
        pass
    try:
        info["loadavg_at_start"] = Path("/proc/loadavg").read_text().split()[:3]
    except OSError:
        pass
    return info


def ratios(results):
    """(path)/(rclpy -> rclpy) latency ratios per run and size."""
    out = []
    base = {(r["run"], r["sub_mode"], r["poses"]): r for r in results
            if r["mode"] == "latency" and r["path"] == BASELINE}
    for r in results:
        b = base.get((r["run"], r["sub_mode"], r["poses"]))
        if r["mode"] != "latency" or r["path"] == BASELINE or b is None:
            continue
        out.append({"run": r["run"], "path": r["path"], "poses": r["poses"],
                    "sub_mode": r["sub_mode"],
                    "p50_ratio": r["p50_ms"] / b["p50_ms"],
                    "p95_ratio": r["p95_ms"] / b["p95_ms"]})
    return out


def _drop_run_column(lines):
    return ["|" + ln.split("|", 2)[2] for ln in lines]


def markdown(results, rats):
    """Two markdown tables: latency (with ratios) and throughput."""
    key_of = lambda r: (r["run"], r["sub_mode"], r["path"], r["poses"])  # noqa: E731
    rat = {key_of(x): x for x in rats}
    one_run = len({r["run"] for r in results}) == 1
    lat = [
        "| run | subscriber | path | poses | rate Hz | p50 ms | p95 ms | p99 ms "
        "| p50 / rclpy->rclpy | p95 / rclpy->rclpy | lost |",
        "|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    thr = [
        "| run | subscriber | path | poses | sent msg/s | received msg/s | received "
        "| first-to-last receive s |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for r in results:
        head = f"| {r['run']} | {r['sub_mode']} | {r['label']} | {r['poses']} |"
        if r["mode"] == "throughput":
            thr.append(f"{head} {r['sent_per_s']:.0f} | {r['received_per_s']:.1f} "
                       f"| {r['unique']}/{r['expected']} | {r['receive_span_s']:.3f} |")
            continue
        x = rat.get(key_of(r))
        base = "1" if r["path"] == BASELINE else "-"
        p50r = f"{x['p50_ratio']:.2f}" if x else base
        p95r = f"{x['p95_ratio']:.2f}" if x else base
        lat.append(f"{head} {r['rate_hz']:g} | {r['p50_ms']:.3f} | {r['p95_ms']:.3f} "
                   f"| {r['p99_ms']:.3f} | {p50r} | {p95r} | {r['lost']}/{r['expected']} |")
    if one_run:
        lat, thr = _drop_run_column(lat), _drop_run_column(thr)
    out = "\n".join(lat)
    if len(thr) > 2:
        out += "\n\n" + "\n".join(thr)
    return out


def progress(r):
    head = f"run {r['run']} {r['sub_mode']:9} {r['path']:11} {r['poses']:5}"
    if r["mode"] == "throughput":
        return f"{head} throughput {r['received_per_s']:9.1f} msg/s  lost {r['lost']}"
    return (f"{head} latency    p50 {r['p50_ms']:.3f} ms  p95 {r['p95_ms']:.3f} ms  "
            f"lost {r['lost']}")


def main(argv=None):
    o = parse_args(argv)
    if os.environ.get("HGQ_ISOLATED") != "1":
        print("dds_bench.py: run inside launch_scripts/isolated.sh (HGQ_ISOLATED=1 not set); "
              "refusing to open DDS participants", file=sys.stderr)
        return 2
    bin_dir = find_bin_dir(o.bin_dir)
    if any(PATHS[p][0] == "rust" or PATHS[p][1] == "rust" for p in o.paths):
        for b in ("path_pub", "path_sub"):
            if not (bin_dir / b).is_file():
                print(f"dds_bench.py: {bin_dir / b} missing; run "
                      "`cargo build --release -p hgq_node --examples`", file=sys.stderr)
                return 2
    env = dict(os.environ)
    env["ROS_DOMAIN_ID"] = str(o.domain_id)
    env.setdefault("RMW_IMPLEMENTATION", "rmw_fastrtps_cpp")
    env.pop("ROS_LOCALHOST_ONLY", None)
    env.pop("ROS_AUTOMATIC_DISCOVERY_RANGE", None)
    env["PYTHONUNBUFFERED"] = "1"

    if o.json:
        # Fail now, not after the whole benchmark.
        Path(o.json).parent.mkdir(parents=True, exist_ok=True)
        Path(o.json).touch()
    tmp = None
    if o.logdir:
        logdir = Path(o.logdir)
        logdir.mkdir(parents=True, exist_ok=True)
    else:
        tmp = tempfile.TemporaryDirectory(prefix="dds_bench_")
        logdir = Path(tmp.name)
    machine = machine_info()
    children = []
    results = []
    started = time.time()
    try:
        for run_index in range(1, o.repeat + 1):
            for sub_mode in o.sub_modes:
                for poses in o.poses:
                    for path in o.paths:
                        if sub_mode == "decoded" and PATHS[path][1] != "rclpy":
                            continue
                        modes = [False] + ([True] if o.flood_count > 0 else [])
                        for flood in modes:
                            r = run_one(o, path, poses, sub_mode, flood, run_index, env,
                                        bin_dir, logdir, children)
                            results.append(r)
                            if not o.quiet:
                                print(progress(r), flush=True)
    finally:
        for c in children:
            c.stop()
        if tmp is not None:
            tmp.cleanup()

    rats = ratios(results)
    table = markdown(results, rats)
    print()
    print(table)
    report = {
        "machine": machine,
        "qos": {"reliability": "reliable", "durability": "volatile",
                "history": f"keep_last({o.depth})", "same for publisher and subscriber": True},
        "config": {"paths": o.paths, "poses": o.poses, "samples": o.samples,
                   "warmup": o.warmup, "rate_hz": o.rate, "flood_count": o.flood_count,
                   "sub_modes": o.sub_modes, "decoded_rate_hz": o.decoded_rate,
                   "decoded_samples": o.decoded_samples, "decoded_warmup": o.decoded_warmup,
                   "repeat": o.repeat, "domain_id": o.domain_id,
                   "rmw": env["RMW_IMPLEMENTATION"], "clock": "CLOCK_REALTIME"},
        "started_unix": started,
        "duration_s": time.time() - started,
        "results": results,
        "ratios": rats,
        "table_markdown": table,
    }
    if o.json:
        Path(o.json).write_text(json.dumps(report, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
