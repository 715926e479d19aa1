"""Helpers shared by tests/python/test_suite.py and bench/node_bench.py.

No pytest here: the benchmark imports this module too.

* ``Scenario``      -- a scenario YAML (ARCHITECTURE "Files") parsed in Python: the
  grid, start, goal and the TRUE obstacle cells (fixed + dynamic; random obstacles
  are drawn by the Rust RNG and cannot be reproduced here, see ``has_random``).
* ``suite_commands`` -- the four node command lines exactly as launch_scripts/sim.sh
  builds them (params file, scenario, use_sim_time, real_time_factor for auv_sim).
* ``SuiteIO``       -- the rclpy side: /hgq/path, /auv/ground_truth, /clock,
  /diagnostics subscriptions and the /sim/spawn_obstacle publisher.
"""

import math
import os
import time
from pathlib import Path

import yaml

ROOT = Path(__file__).resolve().parents[2]
PARAMS = ROOT / "launch_scripts" / "params" / "default.yaml"
SCENARIOS = ROOT / "launch_scripts" / "scenarios"
TEST_SCENARIOS = Path(__file__).resolve().parent / "scenarios"
NODES = ("auv_sim", "obstacle_sensor", "block_planner", "path_selector")
# path_selector's goal_tolerance_m default (crates/hgq_core/src/guidance.rs); the
# params file does not override it.
GOAL_TOLERANCE = 0.5


# ---------------------------------------------------------------------------
# scenario


class Scenario:
    def __init__(self, path):
        self.path = Path(path).resolve()
        raw = yaml.safe_load(self.path.read_text())
        self.raw = raw
        self.name = raw.get("name", self.path.stem)
        self.dims = int(raw["dims"])
        self.size = [float(v) for v in raw["size"]]
        self.res = float(raw["resolution"])
        self.shape = [int(round(s / self.res)) for s in self.size]
        self.start = tuple(float(v) for v in raw["start"])
        self.goal = tuple(float(v) for v in raw["goal"])
        rnd = raw.get("random_obstacles") or {}
        self.has_random = int(rnd.get("count", 0) or 0) > 0
        self.static_cells = set()
        for o in raw.get("obstacles") or []:
            self.static_cells |= self.shape_cells(o)
        self.dynamic = []  # (trigger dict, cells)
        for o in raw.get("dynamic_obstacles") or []:
            shape = {k: v for k, v in o.items() if k not in ("at_s", "near_m")}
            self.dynamic.append(({k: o[k] for k in ("at_s", "near_m") if k in o}, self.shape_cells(shape)))
        self.spawned = set()

    # cells are tuples of dims ints
    def cell_of(self, p):
        c = []
        for i in range(self.dims):
            k = int(math.floor(p[i] / self.res))
            c.append(min(max(k, 0), self.shape[i] - 1))
        return tuple(c)

    def centre(self, c):
        return tuple((c[i] + 0.5) * self.res for i in range(self.dims))

    def all_cells(self):
        import itertools

        return itertools.product(*(range(n) for n in self.shape))

    def shape_cells(self, o):
        """Cells whose centre lies inside the shape (boundary inside), as hgq_core does."""
        if "cell" in o:
            return {tuple(int(v) for v in o["cell"])}
        if "circle" in o:
            ctr = [float(v) for v in o["circle"]["center"]]
            r = float(o["circle"]["radius"])
            return {c for c in self.all_cells()
                    if sum((x - y) ** 2 for x, y in zip(self.centre(c), ctr)) <= r * r}
        if "box" in o:
            lo = [float(v) for v in o["box"]["min"]]
            hi = [float(v) for v in o["box"]["max"]]
            return {c for c in self.all_cells()
                    if all(lo[i] <= self.centre(c)[i] <= hi[i] for i in range(self.dims))}
        raise ValueError(f"unknown obstacle kind in {o}")

    def true_cells(self):
        """Every cell that is (or becomes) a true obstacle: fixed, dynamic, spawned.

        Dynamic obstacles are counted from t = 0. That is exact for this check: a
        `near_m` obstacle appears before the vehicle can reach it, and paper_2d's
        `at_s: 4` circle is 7 m from the start."""
        cells = set(self.static_cells) | self.spawned
        for _, cs in self.dynamic:
            cells |= cs
        return cells

    def spawn(self, p, radius=0.5):
        """Record an obstacle requested on /sim/spawn_obstacle (the point's cell at least)."""
        cells = {c for c in self.all_cells() if math.dist(self.centre(c), p[: self.dims]) <= radius}
        cells.add(self.cell_of(p))
        self.spawned |= cells
        return cells

    def inside_obstacle(self, p, cells=None):
        """Whether point p lies inside a true obstacle cell (a solid box of res metres)."""
        cells = self.true_cells() if cells is None else cells
        if not all(0.0 <= p[i] <= self.size[i] for i in range(self.dims)):
            return True  # outside the map counts as a collision
        # On a cell face the point touches both cells; count it inside either.
        cands = [[int(math.floor(p[i] / self.res))] for i in range(self.dims)]
        for i in range(self.dims):
            f = p[i] / self.res
            if abs(f - round(f)) < 1e-9:
                cands[i] = [int(round(f)) - 1, int(round(f))]
        import itertools

        return any(tuple(c) in cells for c in itertools.product(*cands))


# ---------------------------------------------------------------------------
# processes


def target_dir():
    for var in ("HGQ_TARGET_DIR", "CARGO_TARGET_DIR"):
        if os.environ.get(var):
            return Path(os.environ[var])
    return ROOT / "target"


def bin_dir():
    return target_dir() / "release"


def suite_commands(scenario, rtf=5.0, bins=None, params=PARAMS, extra=None):
    """[(name, argv)] for the four nodes, with the arguments launch_scripts/sim.sh uses."""
    bins = Path(bins or bin_dir())
    common = ["--ros-args", "--params-file", str(params), "-p", f"scenario:={Path(scenario).resolve()}",
              "-p", "use_sim_time:=true"]
    out = []
    for n in NODES:
        argv = [str(bins / n), *common]
        if n == "auv_sim":
            argv += ["-p", f"real_time_factor:={rtf}"]
        argv += list((extra or {}).get(n, []))
        out.append((n, argv))
    return out


# ---------------------------------------------------------------------------
# rclpy side


def qos_latched():
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

    return QoSProfile(depth=1, history=HistoryPolicy.KEEP_LAST, reliability=ReliabilityPolicy.RELIABLE,
                      durability=DurabilityPolicy.TRANSIENT_LOCAL)


def qos_reliable(depth=10):
    from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy

    return QoSProfile(depth=depth, history=HistoryPolicy.KEEP_LAST, reliability=ReliabilityPolicy.RELIABLE)


def qos_best_effort(depth=5):
    from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy

    return QoSProfile(depth=depth, history=HistoryPolicy.KEEP_LAST, reliability=ReliabilityPolicy.BEST_EFFORT)


def path_points(msg, dims=3):
    return [(p.pose.position.x, p.pose.position.y, p.pose.position.z)[:dims] for p in msg.poses]


class SuiteIO:
    """Subscriptions and publishers on the suite's topics, on an rclpy node.

    ``node`` and ``executor`` come from conftest's RclpyHelper (or the benchmark's
    own). Every callback stamps wall (time.monotonic) and sim (/clock) time."""

    def __init__(self, node, executor, dims=2):
        from diagnostic_msgs.msg import DiagnosticArray
        from geometry_msgs.msg import PointStamped
        from nav_msgs.msg import Odometry, Path as PathMsg
        from rosgraph_msgs.msg import Clock

        self.node, self.executor, self.dims = node, executor, dims
        self.paths = []  # (wall, sim, msg)
        self.truth = []  # (wall, sim, (x, y[, z]))
        self.sim_time = None
        self.status = {}  # status name -> dict of the latest values
        self.max_collisions = 0
        self.yaw = None
        node.create_subscription(PathMsg, "/hgq/path", self._on_path, qos_latched())
        node.create_subscription(Odometry, "/auv/ground_truth", self._on_truth, qos_best_effort(20))
        node.create_subscription(Clock, "/clock", self._on_clock, qos_best_effort(1))
        node.create_subscription(DiagnosticArray, "/diagnostics", self._on_diag, qos_reliable(50))
        self.spawn_pub = node.create_publisher(PointStamped, "/sim/spawn_obstacle", qos_reliable())

    def publishers_seen(self, topic):
        """The publishers of `topic` this reader's graph knows: `node (reliability,
        durability)` each, for a failure message (a reader that never matched a
        writer shows whether discovery saw it at all)."""
        try:
            infos = self.node.get_publishers_info_by_topic(topic)
        except Exception as e:  # noqa: BLE001 - diagnostics only
            return f"graph error {e!r}"
        return [f"{i.node_namespace.rstrip('/')}/{i.node_name} ({i.qos_profile.reliability.name}, "
                f"{i.qos_profile.durability.name})" for i in infos]
    def _on_clock(self, m):
        self.sim_time = m.clock.sec + m.clock.nanosec * 1e-9

    def _on_path(self, m):
        self.paths.append((time.monotonic(), self.sim_time, m))

    def _on_truth(self, m):
        p = m.pose.pose.position
        q = m.pose.pose.orientation
        t = m.header.stamp.sec + m.header.stamp.nanosec * 1e-9
        self.truth.append((time.monotonic(), t, (p.x, p.y, p.z)[: self.dims]))
        self.yaw = math.atan2(2.0 * (q.w * q.z + q.x * q.y), 1.0 - 2.0 * (q.y * q.y + q.z * q.z))

    def _on_diag(self, m):
        for s in m.status:
            vals = {kv.key: kv.value for kv in s.values}
            self.status[s.name] = vals
            if s.name == "auv_sim" and "collisions" in vals:
                try:
                    self.max_collisions = max(self.max_collisions, int(vals["collisions"]))
                except ValueError:
                    pass

    # -- queries
    def diag(self, name):
        return self.status.get(name)

    def phase(self):
        return (self.status.get("path_selector") or {}).get("phase")

    def position(self):
        return self.truth[-1][2] if self.truth else None

    def latest_path(self):
        return self.paths[-1][2] if self.paths else None

    def latest_points(self):
        m = self.latest_path()
        return path_points(m, self.dims) if m is not None else None

    # -- actions
    def spin_once(self, timeout=0.05):
        self.executor.spin_once(timeout_sec=timeout)

    def spin_until(self, pred, timeout, step=0.05):
        deadline = time.monotonic() + timeout
        while True:
            v = pred()
            if v or time.monotonic() >= deadline:
                return v
            self.executor.spin_once(timeout_sec=step)

    def spawn(self, p):
        from geometry_msgs.msg import PointStamped

        m = PointStamped()
        m.header.frame_id = "map"
        m.point.x, m.point.y = float(p[0]), float(p[1])
        m.point.z = float(p[2]) if len(p) > 2 else 0.0
        self.spawn_pub.publish(m)


def cloud_xyz(msg):
    """The x y z of every point of a PointCloud2 (float32 fields named x, y, z, either
    endianness), as tuples in the cloud's frame."""
    import struct

    off = {f.name: f.offset for f in msg.fields if f.name in ("x", "y", "z") and f.datatype == 7}
    if set(off) != {"x", "y", "z"}:
        return []
    fmt = (">" if msg.is_bigendian else "<") + "f"
    data, step = bytes(msg.data), msg.point_step
    n = msg.width * msg.height
    if step <= 0 or len(data) < n * step:
        return []
    return [tuple(struct.unpack_from(fmt, data, i * step + off[k])[0] for k in ("x", "y", "z"))
            for i in range(n)]


def sonar_to_map(points, mount, pose):
    """Sonar-frame points to the map, 2D: `mount` is base_link -> sonar frame (x, y,
    no rotation, as obstacle_sensor publishes on /tf_static), `pose` the vehicle's
    (x, y, yaw) in the map."""
    x0, y0, yaw = pose
    c, s = math.cos(yaw), math.sin(yaw)
    out = []
    for px, py, _ in points:
        bx, by = px + mount[0], py + mount[1]
        out.append((x0 + c * bx - s * by, y0 + s * bx + c * by))
    return out


def in_cell(p, centre, res=1.0):
    """Whether the 2D point `p` lies in the cell of side `res` centred at `centre`."""
    return abs(p[0] - centre[0]) <= 0.5 * res and abs(p[1] - centre[1]) <= 0.5 * res


def nearest_index(points, p):
    return min(range(len(points)), key=lambda i: math.dist(points[i], p))


def pick_spawn(scn, points, vehicle, min_ahead=4.0, max_ahead=7.0, min_vehicle=1.0):
    """A pose index on the path ahead of the vehicle's nearest pose, `min_ahead..max_ahead`
    metres along the path, not the last pose, not the goal cell, not within
    `min_vehicle` m (or the vehicle's cell) of the vehicle; None if there is none."""
    if not points or len(points) < 3:
        return None
    i0 = nearest_index(points, vehicle)
    goal_cell = scn.cell_of(scn.goal)
    veh_cell = scn.cell_of(vehicle)
    along = 0.0
    for j in range(i0 + 1, len(points) - 1):
        along += math.dist(points[j - 1], points[j])
        c = scn.cell_of(points[j])
        if c in (goal_cell, veh_cell):
            continue
        if math.dist(scn.centre(c), vehicle) <= min_vehicle + 0.5 * scn.res:
            continue
        if math.dist(scn.centre(c), scn.goal) <= 2.0 * scn.res:
            return None  # too close to the goal: it may wall it in
        if along >= min_ahead:
            return j if along <= max_ahead else None
    return None


def clear_of(points, centre, dist=0.5):
    return all(math.dist(p, centre) > dist for p in points)
