#!/usr/bin/env python3
"""A soak of the running node suite (issue 12, item 5). Not a test: nothing is asserted.

    bench/soak.sh [--minutes N] [--out DIR] [options]      (runs this under isolated.sh)

For --minutes wall minutes (default 30) the four nodes and hgq_monitor run on a
generated 2D map (bench/soak_2d.yaml, written by ``--write-map``; not paper_2d) at
--rtf (default 1: real time) while this driver

* sends missions back to back on the navigate_to_pose action: each goal a random free
  cell (all 8 neighbours free on the true map), at least --min-goal-m from the vehicle
  and reachable (4-connected) on the true map with every spawn so far;
* spawns an obstacle on /sim/spawn_obstacle every --spawn-every-s seconds (wall),
  alternately on the followed /hgq/path 4-7 m ahead of the vehicle and in a random
  free cell >= 4 m from it, never one that would cut the free space apart, wall in the
  goal or sit in the start's 3 x 3 (auv_sim restarts the vehicle there);
* kills with SIGKILL and restarts, 2 s later, block_planner, path_selector,
  obstacle_sensor and auv_sim, one each, at 30 / 45 / 60 / 75 % of the run. A
  restarted obstacle_sensor or auv_sim forgets the obstacles spawned on its volatile
  /sim/spawn_obstacle before it started, so every spawn so far is sent again after
  either restart (same cells: the other node adds none). A restarted auv_sim starts
  /clock at 0 and the vehicle at the start, and its collision count at 0 (the counts
  of every auv_sim instance are added). The goal whose action server (path_selector)
  died gets no result: such a mission is judged by path_selector's /diagnostics
  (phase `reached` within the goal tolerance of the goal, or `unreachable`);
* samples RSS (VmRSS) and CPU ((utime + stime) delta) of each node's process from
  /proc every --sample-s seconds.

Outputs in --out: soak.json (summary: missions started / completed / failed with the
reason, collisions with time, place and mission, restarts, spawns, RSS and CPU per node:
first vs last 5 minutes, least-squares RSS slope over the run and per process
instance), samples.csv, track.csv (the true and estimated position, phase and mission at
1 Hz), soak.png (RSS and CPU over time per node, the kills marked),
and one log per process. Every process it starts is stopped at exit. Must run inside
launch_scripts/isolated.sh (HGQ_ISOLATED=1).
"""

import argparse
import atexit
import collections
import csv
import json
import math
import os
import platform
import random
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests" / "python"))
import suite_lib as sl  # noqa: E402

CLK_TCK = os.sysconf("SC_CLK_TCK")
MAP = ROOT / "bench" / "soak_2d.yaml"
VICTIMS = ("block_planner", "path_selector", "obstacle_sensor", "auv_sim")
KILL_AT = (0.30, 0.45, 0.60, 0.75)
_procs = []


def log(msg):
    print(f"[{time.strftime('%H:%M:%S')}] {msg}", file=sys.stderr, flush=True)


# ---------------------------------------------------------------------------
# the map


def write_map(path, seed, size=30):
    """A random 2D map: boxes, circles and single rocks, free space one 4-connected
    component (closed pockets are filled), start (1.5, 1.5) and goal clear."""
    rng = random.Random(seed)
    start, goal = (1, 1), (size - 2, size - 2)
    keep = {(start[0] + dx, start[1] + dy) for dx in (-1, 0, 1) for dy in (-1, 0, 1)}
    keep |= {(goal[0] + dx, goal[1] + dy) for dx in (-1, 0, 1) for dy in (-1, 0, 1)}
    shapes = []

    def cells_of(shape):
        kind, a = shape
        if kind == "box":
            (x0, y0), (x1, y1) = a
            return {(x, y) for x in range(size) for y in range(size)
                    if x0 <= x + 0.5 <= x1 and y0 <= y + 0.5 <= y1}
        if kind == "circle":
            (cx, cy), r = a
            return {(x, y) for x in range(size) for y in range(size)
                    if (x + 0.5 - cx) ** 2 + (y + 0.5 - cy) ** 2 <= r * r}
        return {a}

    blocked = set()
    for kind, n in (("box", 10), ("circle", 6), ("cell", 45)):
        made = 0
        while made < n:
            if kind == "box":
                w, h = rng.randint(1, 3), rng.randint(2, 5)
                if rng.random() < 0.5:
                    w, h = h, w
                x0, y0 = rng.randint(0, size - w), rng.randint(0, size - h)
                shape = ("box", ((float(x0), float(y0)), (float(x0 + w), float(y0 + h))))
            elif kind == "circle":
                shape = ("circle", ((rng.randint(3, size - 3) + 0.0, rng.randint(3, size - 3) + 0.0),
                                    rng.choice([1.0, 1.2, 1.5])))
            else:
                shape = ("cell", (rng.randrange(size), rng.randrange(size)))
            cs = cells_of(shape)
            if not cs or cs & keep:
                continue
            shapes.append(shape)
            blocked |= cs
            made += 1
    free = {(x, y) for x in range(size) for y in range(size)} - blocked
    reach = flood(free, start)
    pockets = sorted(free - reach)
    for c in pockets:
        shapes.append(("cell", c))
    lines = [
        f"# Generated by `bench/soak.py --write-map {Path(path).name} --map-seed {seed}`: the map of",
        f"# bench/soak.sh. {size} x {size} m, 1 m cells, default blocks (3 x 3), 4-connected;",
        "# random boxes, circles and single rocks; closed pockets of free cells filled,",
        "# so every free cell is reachable from the start.",
        f"# {len(blocked | set(pockets))} obstacle cells of {size * size}.",
        "name: soak_2d",
        "dims: 2",
        f"size: [{size}.0, {size}.0]",
        "resolution: 1.0",
        f"start: [{start[0] + 0.5}, {start[1] + 0.5}]",
        f"goal: [{goal[0] + 0.5}, {goal[1] + 0.5}]",
        "obstacles:",
    ]
    for kind, a in shapes:
        if kind == "box":
            (x0, y0), (x1, y1) = a
            lines.append(f"  - box: {{min: [{x0}, {y0}], max: [{x1}, {y1}]}}")
        elif kind == "circle":
            (cx, cy), r = a
            lines.append(f"  - circle: {{center: [{cx}, {cy}], radius: {r}}}")
        else:
            lines.append(f"  - cell: [{a[0]}, {a[1]}]")
    lines += ["random_obstacles: {count: 0, seed: 1}", "vehicle: {}", "sonar: {}", "hgq: {}", ""]
    Path(path).write_text("\n".join(lines))
    return len(blocked | set(pockets))


def flood(free, start):
    if start not in free:
        return set()
    seen, todo = {start}, [start]
    while todo:
        x, y = todo.pop()
        for n in ((x + 1, y), (x - 1, y), (x, y + 1), (x, y - 1)):
            if n in free and n not in seen:
                seen.add(n)
                todo.append(n)
    return seen


# ---------------------------------------------------------------------------
# processes


class Node:
    """One node's process (restartable), with its log and /proc samples."""

    def __init__(self, name, argv, env, logdir):
        self.name, self.argv, self.env, self.logdir = name, argv, env, logdir
        self.popen = None
        self.instance = 0
        self.prev_ticks = None  # (wall, ticks)
        self.gone = False

    def start(self):
        self.instance += 1
        suffix = "" if self.instance == 1 else f"-{self.instance}"
        self.log_path = self.logdir / f"{self.name}{suffix}.log"
        f = open(self.log_path, "wb")
        self.popen = subprocess.Popen(self.argv, env=self.env, stdout=f, stderr=subprocess.STDOUT,
                                      stdin=subprocess.DEVNULL, start_new_session=True)
        f.close()
        _procs.append(self.popen)
        self.prev_ticks = None

    @property
    def pid(self):
        return self.popen.pid

    def alive(self):
        return self.popen is not None and self.popen.poll() is None

    def kill9(self):
        os.kill(self.popen.pid, signal.SIGKILL)
        self.popen.wait(timeout=10)

    def sample(self, now):
        """(rss MiB, cpu % of one core since the last sample or None); None if gone."""
        try:
            stat = Path(f"/proc/{self.pid}/stat").read_text()
            status = Path(f"/proc/{self.pid}/status").read_text()
        except OSError:
            return None
        f = stat.rsplit(")", 1)[1].split()
        ticks = int(f[11]) + int(f[12])
        rss = next((int(line.split()[1]) for line in status.splitlines() if line.startswith("VmRSS:")), 0)
        cpu = None
        if self.prev_ticks is not None and now > self.prev_ticks[0]:
            cpu = 100.0 * (ticks - self.prev_ticks[1]) / CLK_TCK / (now - self.prev_ticks[0])
        self.prev_ticks = (now, ticks)
        return rss / 1024.0, cpu


def stop_all():
    for p in _procs:
        if p.poll() is None:
            try:
                os.killpg(p.pid, signal.SIGTERM)
            except ProcessLookupError:
                pass
    deadline = time.monotonic() + 5
    for p in _procs:
        try:
            p.wait(timeout=max(0.1, deadline - time.monotonic()))
        except subprocess.TimeoutExpired:
            try:
                os.killpg(p.pid, signal.SIGKILL)
            except ProcessLookupError:
                pass
            p.wait(timeout=5)


atexit.register(stop_all)
signal.signal(signal.SIGTERM, lambda *a: sys.exit(143))


# ---------------------------------------------------------------------------
# statistics


def slope_per_hour(ts, ys):
    """Least-squares slope of ys over ts (s), per hour; None under 3 points."""
    n = len(ts)
    if n < 3:
        return None
    mt, my = sum(ts) / n, sum(ys) / n
    den = sum((t - mt) ** 2 for t in ts)
    if den == 0:
        return None
    return 3600.0 * sum((t - mt) * (y - my) for t, y in zip(ts, ys)) / den


def mean(xs):
    xs = [x for x in xs if x is not None]
    return sum(xs) / len(xs) if xs else None


def rnd(x, k=2):
    return None if x is None else round(x, k)


# ---------------------------------------------------------------------------
# the soak


class Soak:
    def __init__(self, a):
        import rclpy
        from rclpy.executors import SingleThreadedExecutor

        self.a = a
        self.rng = random.Random(a.seed)
        self.out = Path(a.out)
        self.out.mkdir(parents=True, exist_ok=True)
        self.scn = sl.Scenario(a.scenario)
        env = dict(os.environ)
        env["ROS_DOMAIN_ID"] = str(a.domain)
        env.setdefault("RMW_IMPLEMENTATION", "rmw_fastrtps_cpp")
        env.pop("ROS_LOCALHOST_ONLY", None)
        env.pop("ROS_AUTOMATIC_DISCOVERY_RANGE", None)
        self.nodes = {}
        for name, argv in sl.suite_commands(self.scn.path, rtf=a.rtf):
            self.nodes[name] = Node(name, argv, env, self.out)
        mon = [str(sl.bin_dir() / "hgq_monitor"), "--forever", "--timeout-s", "0", "--stall-s", "0",
               "--period-s", "10", "--ros-args", "-p", "use_sim_time:=true"]
        self.nodes["hgq_monitor"] = Node("hgq_monitor", mon, env, self.out)
        if a.record:
            rec = [str(sl.bin_dir() / "hgq_record"), "-o", str(self.out / "soak.mcap"), "--ros-args", "-p",
                   "use_sim_time:=true"]
            self.nodes["hgq_record"] = Node("hgq_record", rec, env, self.out)
        for n in self.nodes.values():
            n.start()
        self.rclpy = rclpy
        self.ctx = rclpy.Context()
        rclpy.init(context=self.ctx, domain_id=a.domain)
        self.node = rclpy.create_node("hgq_soak", context=self.ctx)
        self.ex = SingleThreadedExecutor(context=self.ctx)
        self.ex.add_node(self.node)
        self.io = sl.SuiteIO(self.node, self.ex, dims=2)
        from nav2_msgs.action import NavigateToPose
        from rclpy.action import ActionClient

        self.NavigateToPose = NavigateToPose
        from nav_msgs.msg import Odometry

        self.estimate = None
        self.node.create_subscription(Odometry, "/hgq/estimate", self._on_estimate, sl.qos_reliable(5))
        self.track = []  # (t, mission, truth x, y, estimate x, y, phase, switches)
        self.client = ActionClient(self.node, NavigateToPose, "/navigate_to_pose")
        all_cells = {tuple(c) for c in self.scn.all_cells()}
        self.free = all_cells - self.scn.static_cells
        self.start_cell = self.scn.cell_of(self.scn.start)
        self.spawns = []  # dicts
        self.missions = []  # dicts
        self.mission = None  # the active one
        self.events = []  # kills, restarts, deaths
        self.samples = []  # (t, node, instance, pid, rss, cpu)
        self.collisions = []  # dicts
        self.banked_collisions = 0  # of auv_sim instances that are gone
        self.seen_collisions = 0  # of the current auv_sim instance
        self.resend_at = None
        self.next_goal_at = 0.0
        self.t0 = time.monotonic()

    def _on_estimate(self, m):
        p = m.pose.pose.position
        self.estimate = (p.x, p.y)

    def track_sample(self):
        p, e = self.position(), self.estimate
        ps = self.io.diag("path_selector") or {}
        self.track.append((round(self.t(), 1), self.mission["id"] if self.mission else None,
                           *(round(v, 3) for v in (p or (math.nan, math.nan))),
                           *(round(v, 3) for v in (e or (math.nan, math.nan))), ps.get("phase"), ps.get("switches")))

    # -- helpers
    def t(self):
        return time.monotonic() - self.t0

    def spin(self, seconds):
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            self.ex.spin_once(timeout_sec=0.05)
            self.watch()

    def position(self):
        return self.io.position()

    def total_collisions(self):
        return self.banked_collisions + self.io.max_collisions

    def watch(self):
        """Collision counting, between every spin."""
        c = self.io.max_collisions
        if c > self.seen_collisions:
            for k in range(self.seen_collisions + 1, c + 1):
                d = self.io.diag("auv_sim") or {}
                ev = {"t_s": rnd(self.t(), 1), "auv_sim_instance": self.nodes["auv_sim"].instance, "count": k,
                      "position": [rnd(v) for v in (self.position() or ())],
                      "mission": self.mission["id"] if self.mission else None,
                      "min_clearance_m": d.get("min_clearance_m"), "sim_time_s": d.get("sim_time_s")}
                self.collisions.append(ev)
                log(f"COLLISION {ev}")
            self.seen_collisions = c

    # -- world
    def blocked(self):
        return self.scn.static_cells | {tuple(s["cell"]) for s in self.spawns}

    def free_now(self):
        return self.free - {tuple(s["cell"]) for s in self.spawns}

    def clear_around(self, c, cells):
        return all((c[0] + dx, c[1] + dy) not in cells for dx in (-1, 0, 1) for dy in (-1, 0, 1))

    # -- missions
    def pick_goal(self):
        p = self.position()
        if p is None:
            return None
        free = self.free_now()
        blocked = self.blocked()
        reach = flood(free, self.scn.cell_of(p))
        cands = [c for c in reach if self.clear_around(c, blocked)
                 and math.dist(self.scn.centre(c), p) >= self.a.min_goal_m]
        return self.scn.centre(self.rng.choice(sorted(cands))) if cands else None

    def send_goal(self, goal):
        g = self.NavigateToPose.Goal()
        g.pose.header.frame_id = "map"
        g.pose.pose.position.x, g.pose.pose.position.y = float(goal[0]), float(goal[1])
        g.pose.pose.orientation.w = 1.0
        g.behavior_tree = "soak"
        m = {"id": len(self.missions) + 1, "goal": list(goal), "start_t_s": rnd(self.t(), 1),
             "from": [rnd(v) for v in self.position()], "outcome": None, "reason": None,
             "restarts_during": [], "spawns_during": 0, "switches_at_start": None}
        m["_fut"] = self.client.send_goal_async(g)
        m["_handle"], m["_result"] = None, None
        m["_deadline"] = time.monotonic() + self.a.mission_timeout_s
        m["_t0"] = time.monotonic()
        ps = self.io.diag("path_selector") or {}
        m["switches_at_start"] = ps.get("switches")
        self.missions.append(m)
        self.mission = m
        log(f"mission {m['id']}: goal {goal} from {m['from']}")

    def finish(self, outcome, reason, status=None, code=None):
        m = self.mission
        ps = dict(self.io.diag("path_selector") or {})
        m.update(outcome=outcome, reason=reason, action_status=status, error_code=code,
                 end_t_s=rnd(self.t(), 1), duration_s=rnd(time.monotonic() - m["_t0"], 1),
                 end_position=[rnd(v) for v in (self.position() or ())],
                 path_selector=ps, auv_sim=dict(self.io.diag("auv_sim") or {}))
        try:
            m["switches"] = int(ps.get("switches", 0)) - int(m["switches_at_start"] or 0)
        except ValueError:
            m["switches"] = None
        # code 200 is a preemption (hgq/goal changed under the action), not a refusal
        m["refused_at_once"] = outcome == "failed" and m["duration_s"] < 2.0 and code != 200
        log(f"mission {m['id']}: {outcome} ({reason}) after {m['duration_s']} s, phase {ps.get('phase')}")
        self.mission = None
        # A goal refused at once (e.g. 208: no way there on the believed map) is not
        # retried at loop speed: the next goal waits --retry-s.
        self.next_goal_at = time.monotonic() + (self.a.retry_s if m["refused_at_once"] else 0.0)

    def at_goal(self):
        m = self.mission
        p = self.position()
        return p is not None and math.dist(p, m["goal"]) <= sl.GOAL_TOLERANCE + 0.2

    def step_mission(self):
        from action_msgs.msg import GoalStatus

        m = self.mission
        if m is None:
            if not self.client.server_is_ready() or time.monotonic() < self.next_goal_at:
                return
            goal = self.pick_goal()
            if goal is not None:
                self.send_goal(goal)
            return
        if m["_fut"] is not None and m["_fut"].done() and m["_handle"] is None:
            h = m["_fut"].result()
            if not h.accepted:
                return self.finish("failed", "goal not accepted")
            m["_handle"], m["_result"] = h, h.get_result_async()
        if m["_result"] is not None and m["_result"].done():
            r = m["_result"].result()
            if r.status == GoalStatus.STATUS_SUCCEEDED:
                return self.finish("completed", "action succeeded", r.status, r.result.error_code)
            return self.finish("failed", f"action status {r.status}: {r.result.error_code} {r.result.error_msg}",
                               r.status, r.result.error_code)
        if "path_selector" in m["restarts_during"]:
            # The action server that had the goal is gone: judge by the diagnostics.
            ph = self.io.phase()
            if ph == "reached" and self.at_goal():
                return self.finish("completed", "reached (path_selector restarted: no action result)")
            if ph == "unreachable":
                reason = (self.io.diag("path_selector") or {}).get("reason")
                return self.finish("failed", f"unreachable (path_selector restarted): {reason}")
        if time.monotonic() > m["_deadline"]:
            if m["_handle"] is not None and "path_selector" not in m["restarts_during"]:
                m["_handle"].cancel_goal_async()
            return self.finish("failed", f"timeout ({self.a.mission_timeout_s:.0f} s wall)")

    # -- spawns
    def connected_without(self, c):
        free = self.free_now()
        p = self.position()
        vc = self.scn.cell_of(p)
        before = flood(free, self.start_cell)
        after = flood(free - {c}, self.start_cell)
        if len(after) != len(before) - 1 or vc not in after:
            return False
        if self.mission is not None:
            gc = self.scn.cell_of(self.mission["goal"])
            if gc not in after:
                return False
        return True

    def spawn_ok(self, c, p):
        if c in self.blocked() or c == self.scn.cell_of(p):
            return False
        if max(abs(c[0] - self.start_cell[0]), abs(c[1] - self.start_cell[1])) <= 1:
            return False
        if math.dist(self.scn.centre(c), p) < 4.0:
            return False
        if self.mission is not None:
            g = self.scn.cell_of(self.mission["goal"])
            if max(abs(c[0] - g[0]), abs(c[1] - g[1])) <= 2:
                return False
        return self.connected_without(c)

    def step_spawn(self):
        p = self.position()
        if p is None or self.mission is None or len(self.spawns) >= self.a.max_spawns:
            return False
        kind = "ahead" if len(self.spawns) % 2 == 0 else "random"
        c = None
        if kind == "ahead":
            pts = self.io.latest_points()
            j = sl.pick_spawn(self.scn, pts, p) if pts else None
            if j is not None and self.spawn_ok(self.scn.cell_of(pts[j]), p):
                c = self.scn.cell_of(pts[j])
            else:
                kind = "random"
        if c is None:
            cands = sorted(self.free_now())
            self.rng.shuffle(cands)
            c = next((k for k in cands[:400] if self.spawn_ok(k, p)), None)
        if c is None:
            return False
        centre = self.scn.centre(c)
        self.io.spawn(centre)
        s = {"t_s": rnd(self.t(), 1), "cell": list(c), "kind": kind, "mission": self.mission["id"],
             "vehicle": [rnd(v) for v in p], "distance_m": rnd(math.dist(centre, p))}
        self.spawns.append(s)
        self.mission["spawns_during"] += 1
        log(f"spawn {len(self.spawns)} ({kind}) at {centre}, {s['distance_m']} m from the vehicle")
        return True

    def resend_spawns(self):
        for s in self.spawns:
            self.io.spawn(self.scn.centre(tuple(s["cell"])))
            self.ex.spin_once(timeout_sec=0.01)

    # -- kills
    def kill_restart(self, name):
        n = self.nodes[name]
        ev = {"t_s": rnd(self.t(), 1), "node": name, "old_pid": n.pid, "position": [rnd(v) for v in (self.position() or ())],
              "mission": self.mission["id"] if self.mission else None}
        n.kill9()
        log(f"killed {name} (pid {ev['old_pid']}) with SIGKILL")
        if name == "auv_sim":
            self.banked_collisions += self.io.max_collisions
            self.io.max_collisions = 0
            self.seen_collisions = 0
            self.io.status.pop("auv_sim", None)
        self.spin(2.0)
        n.start()
        ev["new_pid"], ev["restart_t_s"] = n.pid, rnd(self.t(), 1)
        if self.mission is not None:
            self.mission["restarts_during"].append(name)
        if name == "path_selector":
            self.io.status.pop("path_selector", None)
        if name in ("obstacle_sensor", "auv_sim"):
            # Its /sim/spawn_obstacle subscription is volatile: once the new node is up
            # (its start line), send every spawn again, and once more 10 s later (the
            # dead node's reader stays matched until its lease ends, so the match count
            # cannot tell when the new one is there; a spawn sent twice adds 0 cells).
            self.spin_until(lambda: "scenario" in n.log_path.read_text(errors="replace"), 20.0)
            self.spin(2.0)
            self.resend_spawns()
            self.resend_at = time.monotonic() + 10.0
            ev["spawns_resent"] = len(self.spawns)
        self.events.append(ev)
        log(f"restarted {name} (pid {n.pid})")

    def spin_until(self, pred, timeout):
        end = time.monotonic() + timeout
        while not pred() and time.monotonic() < end:
            self.ex.spin_once(timeout_sec=0.05)
            self.watch()
        return pred()

    # -- sampling
    def sample(self):
        now = time.monotonic()
        t = now - self.t0
        for name, n in self.nodes.items():
            if not n.alive():
                continue
            s = n.sample(now)
            if s is not None:
                self.samples.append((round(t, 1), name, n.instance, n.pid, round(s[0], 2),
                                     None if s[1] is None else round(s[1], 2)))

    # -- main loop
    def run(self):
        a = self.a
        total = a.minutes * 60.0
        ok = self.client.wait_for_server(timeout_sec=60.0)
        if not ok:
            raise SystemExit("navigate_to_pose server not found")
        self.spin_until(lambda: self.io.phase() == "following" and self.position() is not None, 90.0)
        log(f"suite up in {self.t():.1f} s (phase {self.io.phase()}); soaking {a.minutes} min")
        self.t0 = time.monotonic()  # the run's clock starts once the suite is up
        kills = [(f * total, v) for f, v in zip(KILL_AT, VICTIMS)] if not a.no_kills else []
        next_sample = next_track = 0.0
        next_spawn = a.spawn_every_s
        while self.t() < total:
            self.ex.spin_once(timeout_sec=0.05)
            self.watch()
            now = self.t()
            if now >= next_sample:
                self.sample()
                next_sample += a.sample_s
            if now >= next_track:
                self.track_sample()
                next_track += 1.0
            if kills and now >= kills[0][0]:
                self.kill_restart(kills.pop(0)[1])
                continue
            for name, n in self.nodes.items():
                if not n.alive() and not n.gone:
                    rc = n.popen.poll()
                    self.events.append({"t_s": rnd(now, 1), "node": name, "died": True, "rc": rc})
                    if name == "hgq_record":
                        log(f"hgq_record DIED (rc {rc}); not restarted (it would overwrite the recording)")
                        n.gone = True
                    else:
                        log(f"{name} DIED (rc {rc}); restarting it")
                        n.start()
            if self.resend_at is not None and time.monotonic() >= self.resend_at:
                self.resend_spawns()
                self.resend_at = None
            self.step_mission()
            if now >= next_spawn and self.mission is not None and time.monotonic() - self.mission["_t0"] > 3.0:
                if self.step_spawn():
                    next_spawn = now + a.spawn_every_s
                else:
                    next_spawn = now + 2.0
        if self.mission is not None:
            m = self.mission
            if m["_handle"] is not None and "path_selector" not in m["restarts_during"]:
                m["_handle"].cancel_goal_async()
                self.spin(0.5)
            self.finish("in_progress", "the soak ended")
        self.sample()

    def close(self):
        stop_all()
        try:
            self.ex.remove_node(self.node)
            self.node.destroy_node()
            self.ex.shutdown(timeout_sec=1.0)
        finally:
            self.rclpy.shutdown(context=self.ctx)

    # -- reporting
    def summary(self):
        a = self.a
        ms = [{k: v for k, v in m.items() if not k.startswith("_")} for m in self.missions]
        done = [m for m in ms if m["outcome"] == "completed"]
        failed = [m for m in ms if m["outcome"] == "failed"]
        reasons = collections.Counter(re.sub(r"\[[^\]]*\]", "[x, y, z]", m["reason"]) for m in failed)
        total = self.samples[-1][0] if self.samples else 0.0
        win = min(300.0, total / 3.0)
        per_node = {}
        for name in self.nodes:
            rows = [r for r in self.samples if r[1] == name]
            if not rows:
                continue
            first = [r for r in rows if r[0] <= win]
            last = [r for r in rows if r[0] >= total - win]
            inst = []
            for k in sorted({r[2] for r in rows}):
                rs = [r for r in rows if r[2] == k]
                inst.append({"instance": k, "pid": rs[0][3], "from_s": rs[0][0], "to_s": rs[-1][0],
                             "rss_mib_first": rs[0][4], "rss_mib_last": rs[-1][4],
                             "rss_mib_max": max(r[4] for r in rs),
                             "rss_slope_mib_per_h": rnd(slope_per_hour([r[0] for r in rs], [r[4] for r in rs]), 3),
                             "cpu_pct_mean": rnd(mean([r[5] for r in rs]))})
            per_node[name] = {
                "instances": len(inst),
                "rss_mib_first_window": rnd(mean([r[4] for r in first])),
                "rss_mib_last_window": rnd(mean([r[4] for r in last])),
                "rss_mib_max": max(r[4] for r in rows),
                "cpu_pct_first_window": rnd(mean([r[5] for r in first])),
                "cpu_pct_last_window": rnd(mean([r[5] for r in last])),
                "cpu_pct_mean": rnd(mean([r[5] for r in rows])),
                "cpu_pct_max": rnd(max((r[5] for r in rows if r[5] is not None), default=None)),
                "rss_slope_mib_per_h_run": rnd(slope_per_hour([r[0] for r in rows], [r[4] for r in rows]), 3),
                "per_instance": inst,
            }
        return {
            "command": " ".join(["bench/soak.sh", *sys.argv[1:]]),
            "scenario": str(self.scn.path.relative_to(ROOT)) if self.scn.path.is_relative_to(ROOT) else str(self.scn.path),
            "map": {"size": self.scn.size, "resolution": self.scn.res, "static_obstacle_cells": len(self.scn.static_cells),
                    "cells": len(self.free) + len(self.scn.static_cells)},
            "minutes": a.minutes, "rtf": a.rtf, "seed": a.seed, "sample_s": a.sample_s,
            "window_s": win, "run_s": total,
            "machine": {"platform": platform.platform(), "cpus": os.cpu_count(), "loadavg": os.getloadavg()},
            "missions": {"started": len(ms), "completed": len(done), "failed": len(failed),
                         "failed_refused_at_once": sum(bool(m.get("refused_at_once")) for m in failed),
                         "failed_after_start": sum(not m.get("refused_at_once") for m in failed),
                         "in_progress_at_end": sum(m["outcome"] == "in_progress" for m in ms),
                         "failure_reasons": dict(reasons),
                         "duration_s_median": rnd(sorted(m["duration_s"] for m in done)[len(done) // 2]) if done else None,
                         "switches_total": sum(m.get("switches") or 0 for m in ms)},
            "collisions": {"total": self.total_collisions(), "events": self.collisions},
            "spawns": {"total": len(self.spawns), "ahead": sum(s["kind"] == "ahead" for s in self.spawns),
                       "random": sum(s["kind"] == "random" for s in self.spawns)},
            "restarts": self.events,
            "nodes": per_node,
            "missions_list": ms,
            "spawns_list": self.spawns,
        }

    def scan_logs(self):
        """Counts of telling lines in every process log."""
        keys = {"collision": "COLLISION", "goal_from_hgq_goal": "from hgq/goal", "goal_taken_by_path_selector":
                "taken by path_selector", "clock_went_back": "the clock went back",
                "write_timed_out": "Write timed out", "relearned_or_switched": "switch ",
                "errors": "[ERROR]", "warnings": "[WARN]"}
        out = {}
        for f in sorted(self.out.glob("*.log")):
            text = f.read_text(errors="replace")
            out[f.stem] = {k: text.count(v) for k, v in keys.items()}
            out[f.stem]["lines"] = text.count("\n")
        return out

    def write(self):
        s = self.summary()
        s["logs"] = self.scan_logs()
        with open(self.out / "samples.csv", "w", newline="") as f:
            w = csv.writer(f)
            w.writerow(["t_s", "node", "instance", "pid", "rss_mib", "cpu_pct"])
            w.writerows(self.samples)
        with open(self.out / "track.csv", "w", newline="") as f:
            w = csv.writer(f)
            w.writerow(["t_s", "mission", "truth_x", "truth_y", "estimate_x", "estimate_y", "phase", "switches"])
            w.writerows(self.track)
        (self.out / "soak.json").write_text(json.dumps(s, indent=1, default=str) + "\n")
        if self.a.json:
            Path(self.a.json).write_text(json.dumps(s, indent=1, default=str) + "\n")
        try:
            plot(self.samples, self.events, self.out / "soak.png", s)
            if self.a.png:
                import shutil

                shutil.copy(self.out / "soak.png", self.a.png)
        except ImportError as e:
            log(f"no plot ({e}): samples.csv has the data")
        return s


def plot(samples, events, path, s):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (ax1, ax2) = plt.subplots(2, 1, figsize=(10, 7), sharex=True)
    names = list(dict.fromkeys(r[1] for r in samples))
    for name in names:
        rows = [r for r in samples if r[1] == name]
        # one line per process instance, same colour
        colour = None
        for k in sorted({r[2] for r in rows}):
            rs = [r for r in rows if r[2] == k]
            ln, = ax1.plot([r[0] / 60 for r in rs], [r[4] for r in rs], color=colour,
                           label=name if colour is None else None, lw=1.2)
            colour = ln.get_color()
            cs = [r for r in rs if r[5] is not None]
            ax2.plot([r[0] / 60 for r in cs], [r[5] for r in cs], color=colour, lw=0.8)
    for ev in events:
        for ax in (ax1, ax2):
            ax.axvline(ev["t_s"] / 60, color="grey", ls=":", lw=0.8)
        ax1.annotate(f"kill -9 {ev['node']}" if not ev.get("died") else f"{ev['node']} died",
                     (ev["t_s"] / 60, ax1.get_ylim()[1]), rotation=90, va="top", ha="right", fontsize=7)
    for c in s["collisions"]["events"]:
        for ax in (ax1, ax2):
            ax.axvline(c["t_s"] / 60, color="red", ls="--", lw=0.8)
        ax1.annotate("collision", (c["t_s"] / 60, ax1.get_ylim()[0]), rotation=90, va="bottom", ha="right",
                     fontsize=7, color="red")
    ax1.set_ylabel("RSS [MiB]")
    ax2.set_ylabel("CPU [% of one core]")
    ax2.set_xlabel("wall time [min]")
    ax1.legend(fontsize=8, loc="lower right")
    m = s["missions"]
    ax1.set_title(f"hgq soak on {Path(s['scenario']).name}: {s['minutes']} min, missions {m['started']} started, "
                  f"{m['completed']} completed, {m['failed']} failed; collisions {s['collisions']['total']}", fontsize=9)
    ax1.grid(alpha=0.3)
    ax2.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)


def table(path):
    """The RSS / CPU table of a soak.json, as Markdown."""
    s = json.loads(Path(path).read_text())
    w = s["window_s"] / 60
    out = [f"| node | instances | RSS MiB, first {w:.3g} min | RSS MiB, last {w:.3g} min | RSS max | "
           f"RSS slope over the run, MiB/h | slope per instance, MiB/h | CPU %, first {w:.3g} min | "
           f"CPU %, last {w:.3g} min | CPU % mean / max |",
           "|---|---|---|---|---|---|---|---|---|---|"]
    for name, d in s["nodes"].items():
        per = " / ".join(f"{i['rss_slope_mib_per_h']}" for i in d["per_instance"])
        out.append(f"| {name} | {d['instances']} | {d['rss_mib_first_window']} | {d['rss_mib_last_window']} | "
                   f"{d['rss_mib_max']} | {d['rss_slope_mib_per_h_run']} | {per} | {d['cpu_pct_first_window']} | "
                   f"{d['cpu_pct_last_window']} | {d['cpu_pct_mean']} / {d['cpu_pct_max']} |")
    return "\n".join(out)


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--minutes", type=float, default=30.0)
    ap.add_argument("--scenario", default=str(MAP))
    ap.add_argument("--rtf", type=float, default=1.0)
    ap.add_argument("--seed", type=int, default=1, help="goals and spawns")
    ap.add_argument("--out", default=None, help="folder for logs, samples.csv, soak.json, soak.png")
    ap.add_argument("--json", default=None, help="also write the summary here")
    ap.add_argument("--png", default=None, help="also copy the plot here")
    ap.add_argument("--sample-s", type=float, default=5.0)
    ap.add_argument("--spawn-every-s", type=float, default=30.0)
    ap.add_argument("--max-spawns", type=int, default=80)
    ap.add_argument("--min-goal-m", type=float, default=8.0)
    ap.add_argument("--mission-timeout-s", type=float, default=300.0, help="wall seconds")
    ap.add_argument("--retry-s", type=float, default=5.0, help="wait before the next goal after one refused at once")
    ap.add_argument("--no-kills", action="store_true")
    ap.add_argument("--record", action="store_true", help="also run hgq_record: every topic into OUT/soak.mcap")
    ap.add_argument("--domain", type=int, default=77)
    ap.add_argument("--write-map", default=None, help="write a generated map here and exit")
    ap.add_argument("--map-seed", type=int, default=12)
    ap.add_argument("--table", default=None, metavar="SOAK_JSON", help="print the RSS/CPU table of a summary and exit")
    a = ap.parse_args()
    if a.table:
        print(table(a.table))
        return 0
    if a.write_map:
        n = write_map(a.write_map, a.map_seed)
        print(f"{a.write_map}: {n} obstacle cells")
        return 0
    if os.environ.get("HGQ_ISOLATED") != "1":
        raise SystemExit("soak.py opens DDS participants: run it with bench/soak.sh (launch_scripts/isolated.sh)")
    a.out = a.out or f"/tmp/hgq-soak-{time.strftime('%Y%m%d-%H%M%S')}"
    a.mission_timeout_s /= 1.0
    log(f"soak: {a.minutes} min on {a.scenario}, logs in {a.out}")
    soak = Soak(a)
    try:
        soak.run()
    except KeyboardInterrupt:
        log("interrupted; writing what there is")
    finally:
        soak.close()
        s = soak.write()
    m = s["missions"]
    print(json.dumps({"missions": m, "collisions": s["collisions"]["total"], "spawns": s["spawns"]["total"],
                      "restarts": [e["node"] for e in s["restarts"]],
                      "nodes": {n: {k: v for k, v in d.items() if k != "per_instance"} for n, d in s["nodes"].items()},
                      "out": a.out}, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
