#!/usr/bin/env python3
"""Measurements of the running node suite (not a test: nothing is asserted).

    bench/run_node_bench.sh [--json FILE] [options]     (builds, runs under isolated.sh)

1. start to first /hgq/path: wall seconds from starting the four nodes (the same
   command lines as launch_scripts/sim.sh) to the first /hgq/path, median over
   --launches launches (each on a fresh ROS_DOMAIN_ID).
2. steady state: RSS (/proc/<pid>/status VmRSS) and CPU% ((utime+stime) delta of
   /proc/<pid>/stat over --window wall seconds) of each node while path_selector's
   phase is `following`, at --resource-rtf (default 1: real time, as deployed).
3. spawn-to-new-path latency: --spawns times, a /sim/spawn_obstacle on the current
   /hgq/path a few metres ahead of the vehicle, then the wall (and sim) time until a
   /hgq/path arrives with no pose within 0.5 m of the spawned cell's centre. The suite
   is restarted when the vehicle nears the goal, the mission ends or a spawn leaves
   no reply. p50/p95 over the spawns that got a reply; misses are counted.
4. first-return latency (issue 8, item 4): for the same spawns, from the first
   /sonar/detections scan (arrival wall time; header stamp in sim time) with a return
   inside the spawned cell (points placed in the map with the true pose at the scan's
   stamp and base_link -> sonar_link from /tf_static) to that new /hgq/path (arrival;
   header stamp).

Everything is bounded by --budget-s wall seconds; every process started is killed.
Must run inside launch_scripts/isolated.sh (HGQ_ISOLATED=1).
"""

import argparse
import atexit
import json
import math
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
sys.path.insert(0, str(ROOT / "tests" / "python"))
import suite_lib as sl  # noqa: E402

CLK_TCK = os.sysconf("SC_CLK_TCK")
_procs = []
_domain = [100 + os.getpid() % 50]


def log(msg):
    print(f"[{time.strftime('%H:%M:%S')}] {msg}", file=sys.stderr, flush=True)


# ---------------------------------------------------------------------------
# processes


def kill_all(procs=None):
    procs = _procs if procs is None else procs
    for p in procs:
        if p.poll() is None:
            try:
                os.killpg(p.pid, signal.SIGTERM)
            except ProcessLookupError:
                pass
    deadline = time.monotonic() + 5
    for p in procs:
        try:
            p.wait(timeout=max(0.1, deadline - time.monotonic()))
        except subprocess.TimeoutExpired:
            try:
                os.killpg(p.pid, signal.SIGKILL)
            except ProcessLookupError:
                pass
            p.wait(timeout=5)
    for p in list(procs):
        if p in _procs:
            _procs.remove(p)


atexit.register(kill_all)
signal.signal(signal.SIGTERM, lambda *a: sys.exit(143))


class Run:
    """One launch of the suite on a fresh domain, with its own rclpy context."""

    def __init__(self, scenario, rtf, logdir, tag):
        import rclpy
        from rclpy.executors import SingleThreadedExecutor

        _domain[0] = 1 + (_domain[0] + 7) % 200
        self.domain = _domain[0]
        env = dict(os.environ)
        env["ROS_DOMAIN_ID"] = str(self.domain)
        env.setdefault("RMW_IMPLEMENTATION", "rmw_fastrtps_cpp")
        env.pop("ROS_LOCALHOST_ONLY", None)
        env.pop("ROS_AUTOMATIC_DISCOVERY_RANGE", None)
        self.scn = sl.Scenario(scenario)
        self.rclpy = rclpy
        self.ctx = rclpy.Context()
        rclpy.init(context=self.ctx, domain_id=self.domain)
        self.node = rclpy.create_node(f"node_bench_{tag}", context=self.ctx)
        self.ex = SingleThreadedExecutor(context=self.ctx)
        self.ex.add_node(self.node)
        self.io = sl.SuiteIO(self.node, self.ex, dims=self.scn.dims)
        self.sonar = SonarLog(self.node)
        self.procs = {}
        self.t0 = time.monotonic()
        for name, argv in sl.suite_commands(scenario, rtf=rtf):
            f = open(Path(logdir) / f"{tag}-{name}.log", "wb")
            p = subprocess.Popen(argv, env=env, stdout=f, stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL,
                                 start_new_session=True)
            f.close()
            _procs.append(p)
            self.procs[name] = p

    def dead(self):
        return [n for n, p in self.procs.items() if p.poll() is not None]

    def close(self):
        kill_all(list(self.procs.values()))
        try:
            self.ex.remove_node(self.node)
            self.node.destroy_node()
            self.ex.shutdown(timeout_sec=1.0)
        finally:
            self.rclpy.shutdown(context=self.ctx)


class SonarLog:
    """The sonar's scans with the vehicle's true pose at each, to find the first scan
    that holds a return of a spawned obstacle (issue 8, item 4: the reaction latency is
    timed from there). Scans: (wall arrival, header stamp s, points in the map)."""

    def __init__(self, node):
        from nav_msgs.msg import Odometry
        from sensor_msgs.msg import PointCloud2
        from tf2_msgs.msg import TFMessage

        self.mount = None
        self.poses = []  # (stamp, x, y, yaw), true
        self.raw = []  # (wall, stamp, msg) until a pose and the mount are known
        self.scans = []  # (wall, stamp, [(x, y)] in the map)
        node.create_subscription(PointCloud2, "/sonar/detections", self._on_scan, sl.qos_best_effort(5))
        node.create_subscription(Odometry, "/auv/ground_truth", self._on_truth, sl.qos_best_effort(20))
        node.create_subscription(TFMessage, "/tf_static", self._on_tf, sl.qos_latched())

    @staticmethod
    def stamp(h):
        return h.stamp.sec + h.stamp.nanosec * 1e-9

    def _on_tf(self, m):
        for t in m.transforms:
            if t.header.frame_id == "base_link" and t.child_frame_id == "sonar_link":
                self.mount = (t.transform.translation.x, t.transform.translation.y)

    def _on_truth(self, m):
        p, q = m.pose.pose.position, m.pose.pose.orientation
        yaw = math.atan2(2.0 * (q.w * q.z + q.x * q.y), 1.0 - 2.0 * (q.y * q.y + q.z * q.z))
        self.poses.append((self.stamp(m.header), p.x, p.y, yaw))
        del self.poses[:-400]

    def _on_scan(self, m):
        self.raw.append((time.monotonic(), self.stamp(m.header), sl.cloud_xyz(m)))
        self.settle()

    def settle(self):
        """Places the scans whose stamp the true poses cover."""
        while self.raw and self.mount is not None and self.poses and self.poses[-1][0] >= self.raw[0][1]:
            w, t, pts = self.raw.pop(0)
            pose = min(self.poses, key=lambda p: abs(p[0] - t))
            if abs(pose[0] - t) > 0.2:
                continue  # no pose near the scan's time (a gap in the best-effort truth)
            self.scans.append((w, t, sl.sonar_to_map(pts, self.mount, pose[1:])))
            del self.scans[:-2000]

    def first_return(self, centre, res, since_wall):
        """The first scan received after `since_wall` with a return in the cell at `centre`."""
        self.settle()
        for w, t, pts in self.scans:
            if w >= since_wall and any(sl.in_cell(p, centre, res) for p in pts):
                return w, t
        return None


# ---------------------------------------------------------------------------
# /proc


def proc_sample(pid):
    stat = Path(f"/proc/{pid}/stat").read_text()
    fields = stat.rsplit(")", 1)[1].split()
    ticks = int(fields[11]) + int(fields[12])  # utime, stime (fields 14, 15)
    rss_kb = None
    for line in Path(f"/proc/{pid}/status").read_text().splitlines():
        if line.startswith("VmRSS:"):
            rss_kb = int(line.split()[1])
    return ticks, rss_kb


def machine():
    model = ""
    try:
        out = subprocess.run(["lscpu"], capture_output=True, text=True, timeout=10).stdout
        for line in out.splitlines():
            if line.startswith("Model name:"):
                model = line.split(":", 1)[1].strip()
    except (OSError, subprocess.SubprocessError):
        pass
    mem_kb = 0
    for line in Path("/proc/meminfo").read_text().splitlines():
        if line.startswith("MemTotal:"):
            mem_kb = int(line.split()[1])
    load = os.getloadavg()
    return {"nproc": os.cpu_count(), "cpu_model": model, "mem_total_gib": round(mem_kb / 1048576, 1),
            "kernel": platform.release(), "loadavg_1_5_15": [round(x, 2) for x in load]}


# ---------------------------------------------------------------------------
# measurements


def first_path(args, logdir):
    out = []
    for k in range(args.launches):
        run = Run(args.scenario, args.rtf, logdir, f"first{k}")
        try:
            ok = run.io.spin_until(lambda: run.io.paths or run.dead(), timeout=args.first_path_timeout_s)
            if run.io.paths and not run.dead():
                dt = run.io.paths[0][0] - run.t0
                out.append(dt)
                log(f"first /hgq/path: launch {k + 1}/{args.launches}: {dt:.2f} s")
            else:
                log(f"first /hgq/path: launch {k + 1}: none ({ok}, dead {run.dead()})")
        finally:
            run.close()
    return out


def resources(args, logdir):
    run = Run(args.scenario, args.resource_rtf, logdir, "resources")
    try:
        io = run.io
        if not io.spin_until(lambda: io.phase() == "following" or run.dead(), timeout=args.first_path_timeout_s) \
                or run.dead():
            log(f"resources: never following (dead {run.dead()})")
            return None
        io.spin_until(lambda: False, timeout=2.0)  # settle
        pids = {n: p.pid for n, p in run.procs.items()}
        a = {n: proc_sample(pid) for n, pid in pids.items()}
        w0 = time.monotonic()
        phases = set()
        rss_max = {n: a[n][1] for n in pids}
        while time.monotonic() - w0 < args.window_s:
            io.spin_until(lambda: False, timeout=0.5)
            phases.add(io.phase())
            for n, pid in pids.items():
                rss_max[n] = max(rss_max[n], proc_sample(pid)[1])
        b = {n: proc_sample(pid) for n, pid in pids.items()}
        wall = time.monotonic() - w0
        res = {}
        for n in pids:
            res[n] = {"rss_mib": round(b[n][1] / 1024, 1), "rss_max_mib": round(rss_max[n] / 1024, 1),
                      "cpu_percent": round(100.0 * (b[n][0] - a[n][0]) / CLK_TCK / wall, 1)}
        log(f"resources over {wall:.1f} s (phases {sorted(p for p in phases if p)}): {res}")
        return {"window_s": round(wall, 2), "rtf": args.resource_rtf, "phases": sorted(p for p in phases if p),
                "nodes": res}
    finally:
        run.close()


def spawns(args, logdir, deadline):
    lat_wall, lat_sim, misses, runs = [], [], 0, 0
    ret_wall, ret_sim = [], []  # first sonar return of the spawn -> new path
    while len(lat_wall) < args.spawns and time.monotonic() < deadline:
        runs += 1
        run = Run(args.scenario, args.rtf, logdir, f"spawn{runs}")
        io, scn = run.io, run.scn
        try:
            ok = io.spin_until(lambda: (io.phase() == "following" and io.truth and io.paths
                                        and io.sim_time is not None) or run.dead(),
                               timeout=args.first_path_timeout_s)
            if not ok or run.dead():
                log(f"spawn run {runs}: never following (dead {run.dead()})")
                continue
            while len(lat_wall) < args.spawns and time.monotonic() < deadline:
                if run.dead() or io.phase() != "following":
                    log(f"spawn run {runs}: phase {io.phase()}, dead {run.dead()}: restarting")
                    break
                veh = io.position()
                if math.dist(veh, scn.goal) < args.near_goal_m:
                    log(f"spawn run {runs}: near the goal: restarting")
                    break
                pts = io.latest_points()
                j = sl.pick_spawn(scn, pts, veh)
                if j is None:
                    io.spin_until(lambda: False, timeout=0.2)
                    continue
                centre = scn.centre(scn.cell_of(pts[j]))
                n = len(io.paths)
                w0, s0 = time.monotonic(), io.sim_time
                io.spawn(centre)

                def avoiding():
                    for w, s, m in io.paths[n:]:
                        if sl.clear_of(sl.path_points(m, scn.dims), centre, 0.5):
                            return (w, s, SonarLog.stamp(m.header))
                    return run.dead() or io.phase() in ("reached", "unreachable")

                got = io.spin_until(avoiding, timeout=args.reply_timeout_s, step=0.01)
                if isinstance(got, tuple):
                    lat_wall.append(got[0] - w0)
                    lat_sim.append(got[1] - s0 if got[1] is not None and s0 is not None else float("nan"))
                    first = run.sonar.first_return(centre, scn.res, w0)
                    if first is not None and first[0] <= got[0]:
                        ret_wall.append(got[0] - first[0])
                        ret_sim.append(got[2] - first[1])
                        seen = f"; first return to path {ret_wall[-1]:.3f} wall s, {ret_sim[-1]:.3f} sim s"
                    else:
                        seen = "; no return of it seen before the path"
                    log(f"spawn {len(lat_wall)}/{args.spawns} at {centre}: {lat_wall[-1]:.3f} wall s, "
                        f"{lat_sim[-1]:.3f} sim s{seen}")
                    io.spin_until(lambda: False, timeout=args.gap_s)
                else:
                    misses += 1
                    log(f"spawn at {centre}: no avoiding path (phase {io.phase()}, dead {run.dead()}): restarting")
                    break
        finally:
            run.close()
    return lat_wall, lat_sim, misses, runs, ret_wall, ret_sim


def pct(xs, q):
    if not xs:
        return None
    xs = sorted(xs)
    k = (len(xs) - 1) * q / 100.0
    lo, hi = math.floor(k), math.ceil(k)
    return xs[lo] + (xs[hi] - xs[lo]) * (k - lo)


def r3(x):
    return None if x is None or (isinstance(x, float) and math.isnan(x)) else round(x, 3)


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--scenario", default=str(sl.SCENARIOS / "paper_2d.yaml"))
    ap.add_argument("--rtf", type=float, default=4.0, help="auv_sim real_time_factor for launches and spawns")
    ap.add_argument("--resource-rtf", type=float, default=1.0, help="real_time_factor for the RSS/CPU window")
    ap.add_argument("--spawns", type=int, default=20)
    ap.add_argument("--launches", type=int, default=5)
    ap.add_argument("--window-s", type=float, default=10.0)
    ap.add_argument("--reply-timeout-s", type=float, default=30.0)
    ap.add_argument("--first-path-timeout-s", type=float, default=90.0)
    ap.add_argument("--near-goal-m", type=float, default=5.0)
    ap.add_argument("--gap-s", type=float, default=1.0, help="wall pause after a reply before the next spawn")
    ap.add_argument("--budget-s", type=float, default=1200.0, help="wall limit for the spawn series")
    ap.add_argument("--json", help="write the results here")
    args = ap.parse_args()
    if os.environ.get("HGQ_ISOLATED") != "1":
        sys.exit("node_bench: run inside launch_scripts/isolated.sh (HGQ_ISOLATED=1 not set)")
    for n in sl.NODES:
        if not (sl.bin_dir() / n).is_file():
            sys.exit(f"node_bench: {sl.bin_dir() / n} not built")
    logdir = tempfile.mkdtemp(prefix="node_bench-")
    log(f"logs in {logdir}; binaries from {sl.bin_dir()}")
    started = time.monotonic()
    mach = machine()

    fp = first_path(args, logdir)
    res = resources(args, logdir)
    lw, ls, misses, runs, rw, rs = spawns(args, logdir, time.monotonic() + args.budget_s)
    kill_all()

    result = {
        "scenario": Path(args.scenario).name, "rtf": args.rtf, "machine": mach,
        "first_path_s": {"median": r3(statistics.median(fp)) if fp else None, "samples": [r3(x) for x in fp],
                         "launches": args.launches},
        "resources": res,
        "spawn_latency": {"n": len(lw), "requested": args.spawns, "misses": misses, "suite_runs": runs,
                          "wall_s": {"p50": r3(pct(lw, 50)), "p95": r3(pct(lw, 95)), "max": r3(max(lw) if lw else None),
                                     "samples": [r3(x) for x in lw]},
                          "sim_s": {"p50": r3(pct([x for x in ls if not math.isnan(x)], 50)),
                                    "p95": r3(pct([x for x in ls if not math.isnan(x)], 95)),
                                    "samples": [r3(x) for x in ls]}},
        "first_return_latency": {"n": len(rw),
                                 "wall_s": {"p50": r3(pct(rw, 50)), "p95": r3(pct(rw, 95)),
                                            "max": r3(max(rw) if rw else None), "samples": [r3(x) for x in rw]},
                                 "sim_s": {"p50": r3(pct(rs, 50)), "p95": r3(pct(rs, 95)),
                                           "samples": [r3(x) for x in rs]}},
        "total_wall_s": round(time.monotonic() - started, 1),
        "command": "bench/run_node_bench.sh " + " ".join(sys.argv[1:]),
    }
    print(markdown(result))
    if args.json:
        Path(args.json).write_text(json.dumps(result, indent=2) + "\n")
        log(f"wrote {args.json}")


def markdown(r):
    f = lambda x, unit="": "n/a" if x is None else f"{x}{unit}"
    sl_ = r["spawn_latency"]
    fr = r["first_return_latency"]
    lines = [
        f"Scenario `{r['scenario']}`, real_time_factor {r['rtf']} "
        f"(RSS/CPU at {r['resources']['rtf'] if r['resources'] else 'n/a'}).",
        "",
        "| measurement | value |",
        "|---|---|",
        f"| start to first /hgq/path, median of {len(r['first_path_s']['samples'])} launches | "
        f"{f(r['first_path_s']['median'], ' s')} (samples {r['first_path_s']['samples']}) |",
        f"| spawn to new /hgq/path, p50 ({sl_['n']} spawns, {sl_['misses']} without reply, "
        f"{sl_['suite_runs']} suite runs) | {f(sl_['wall_s']['p50'], ' s')} wall / {f(sl_['sim_s']['p50'], ' s')} sim |",
        f"| spawn to new /hgq/path, p95 | {f(sl_['wall_s']['p95'], ' s')} wall / {f(sl_['sim_s']['p95'], ' s')} sim |",
        f"| first sonar return of the spawn to new /hgq/path, p50 ({fr['n']} spawns) | "
        f"{f(fr['wall_s']['p50'], ' s')} wall / {f(fr['sim_s']['p50'], ' s')} sim |",
        f"| first sonar return of the spawn to new /hgq/path, p95 | "
        f"{f(fr['wall_s']['p95'], ' s')} wall / {f(fr['sim_s']['p95'], ' s')} sim |",
        "",
    ]
    if r["resources"]:
        lines += [f"Steady state while following ({r['resources']['window_s']} s window):", "",
                  "| node | RSS (MiB) | max RSS (MiB) | CPU (% of one core) |", "|---|---|---|---|"]
        for n, v in r["resources"]["nodes"].items():
            lines.append(f"| {n} | {v['rss_mib']} | {v['rss_max_mib']} | {v['cpu_percent']} |")
    m = r["machine"]
    lines += ["", f"Machine: {m['nproc']} CPUs, {m['cpu_model']}, {m['mem_total_gib']} GiB, "
              f"load average {m['loadavg_1_5_15']} at the start."]
    return "\n".join(lines)


if __name__ == "__main__":
    main()
