"""bench/dds_bench.py in a tiny mode: both main paths (ros2-client -> rclpy and
rclpy -> rclpy), 100 poses, 20 samples, a short flood. Checks that every
latency message arrived and that latencies are finite and positive; no timed
assertions on the values (the machine may be busy)."""

import json
import math
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]


def test_dds_bench_tiny(ros_env, domain_id, tmp_path, binary):
    bin_dir = binary("path_pub").parent
    binary("path_sub")
    out = tmp_path / "bench.json"
    cmd = [
        sys.executable, str(ROOT / "bench" / "dds_bench.py"),
        "--paths", "rust-rclpy,rclpy-rclpy", "--poses", "100",
        "--samples", "20", "--warmup", "5", "--rate", "50", "--flood-count", "30",
        "--domain-id", str(domain_id), "--bin-dir", str(bin_dir),
        "--python", sys.executable, "--logdir", str(tmp_path / "logs"),
        "--json", str(out), "--quiet",
    ]
    proc = subprocess.run(cmd, env=ros_env, capture_output=True, text=True, timeout=240)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert "| ros2-client -> rclpy | 100 |" in proc.stdout

    report = json.loads(out.read_text())
    results = report["results"]
    latency = [r for r in results if r["mode"] == "latency"]
    flood = [r for r in results if r["mode"] == "throughput"]
    assert {r["path"] for r in latency} == {"rust-rclpy", "rclpy-rclpy"}
    assert {r["path"] for r in flood} == {"rust-rclpy", "rclpy-rclpy"}
    for r in latency:
        assert r["sent"] == r["expected"] == 25, r
        assert r["lost"] == 0 and r["unique"] == 25, r
        assert r["samples"] == 20, r
        for k in ("p50_ms", "p95_ms", "p99_ms", "min_ms", "max_ms"):
            assert math.isfinite(r[k]) and r[k] > 0, (k, r)
        assert r["p50_ms"] <= r["p95_ms"] <= r["max_ms"]
    for r in flood:
        # Keep-last history may drop under flooding, but the newest sample of a
        # reliable writer always arrives.
        assert r["sent"] == 30 and r["unique"] >= 1 and r["last_arrived"], r
        assert math.isfinite(r["received_per_s"]) and r["received_per_s"] > 0, r
    assert len(report["ratios"]) == 1
    assert math.isfinite(report["ratios"][0]["p50_ratio"]) and report["ratios"][0]["p50_ratio"] > 0


def test_dds_bench_refuses_outside_isolation(tmp_path):
    env = {"PATH": "/usr/bin:/bin", "HGQ_ISOLATED": "0"}
    proc = subprocess.run(
        [sys.executable, str(ROOT / "bench" / "dds_bench.py"), "--paths", "rclpy-rclpy"],
        env=env, capture_output=True, text=True, timeout=60)
    assert proc.returncode == 2
    assert "isolated.sh" in proc.stderr
