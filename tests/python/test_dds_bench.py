"""bench/dds_bench.py in a tiny mode: both main paths (ros2-client -> rclpy and
rclpy -> rclpy), 100 poses, both subscriber modes (transport: 20 samples,
decoded: 5 samples), a short flood. Checks that every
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
        "--sub-modes", "transport,decoded", "--decoded-samples", "5", "--decoded-warmup", "2",
        "--decoded-rate", "10",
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
    both = {(p, m) for p in ("rust-rclpy", "rclpy-rclpy") for m in ("transport", "decoded")}
    assert {(r["path"], r["sub_mode"]) for r in latency} == both
    assert {(r["path"], r["sub_mode"]) for r in flood} == both
    for r in latency:
        expected, samples = (25, 20) if r["sub_mode"] == "transport" else (7, 5)
        assert r["sent"] == r["expected"] == expected, r
        assert r["lost"] == 0 and r["unique"] == expected, r
        assert r["samples"] == samples, r
        for k in ("p50_ms", "p95_ms", "p99_ms", "min_ms", "max_ms"):
            assert math.isfinite(r[k]) and r[k] > 0, (k, r)
        assert r["p50_ms"] <= r["p95_ms"] <= r["max_ms"]
    for r in flood:
        # Keep-last history may drop under flooding, but the newest sample of a
        # reliable writer always arrives.
        assert r["sent"] == 30 and r["unique"] >= 1 and r["last_arrived"], r
        assert math.isfinite(r["received_per_s"]) and r["received_per_s"] > 0, r
    assert len(report["ratios"]) == 2
    for x in report["ratios"]:
        assert math.isfinite(x["p50_ratio"]) and x["p50_ratio"] > 0, x


def test_dds_bench_refuses_outside_isolation(tmp_path):
    env = {"PATH": "/usr/bin:/bin", "HGQ_ISOLATED": "0"}
    proc = subprocess.run(
        [sys.executable, str(ROOT / "bench" / "dds_bench.py"), "--paths", "rclpy-rclpy"],
        env=env, capture_output=True, text=True, timeout=60)
    assert proc.returncode == 2
    assert "isolated.sh" in proc.stderr
