//! The lower level of the hierarchy (paper 3.2, eq. 2-9): Gaussian functions at
//! cluster centres, the Gaussian reward field, Gaussian Q-learning over the clusters
//! of a region, the continuous value field and the policy.
//!
//! # Model
//!
//! - Clusters (step 1): cells are grouped `cluster_cells` per axis; cluster `i` has
//!   centre `mu_i` (eq. 6), the mean of its cells' centres, and every Gaussian has
//!   `Sigma = sigma2 * I` (eq. 7) with `sigma2` in cells^2 (so distances are divided
//!   by the resolution). The learner below runs on clusters of one cell (the
//!   default, `cluster_cells = 1`), so a state is a cell and paths are cell
//!   sequences.
//! - Gaussians ([`Gaussian`], eq. 2, 3, 5): `amplitude * exp(-|x - mu|^2 / (2 sigma2))`,
//!   cut to exactly 0 beyond `gaussian_cutoff_sigmas` standard deviations (default 3,
//!   where the Gaussian is 1.1 % of its amplitude), so far obstacles add no noise.
//! - Reward field ([`RewardField`], eq. 3, step 4): `+goal_reward` at the goal's
//!   cluster centre, and one `obstacle_reward` Gaussian per obstacle at its cluster
//!   centre with variance `sigma2 + width_gain * var / resolution^2`, so uncertain
//!   obstacles are wider. Known obstacle cells are also forbidden states: a move into
//!   one has the fixed value `obstacle_reward` and is never taken.
//! - Gaussian Q-learning ([`GaussianQ`], eq. 8 with deterministic actions, eq. 4):
//!   `Q(mu_i, a) += alpha * (r(mu_i') + g(i, a) * max_a' Q(mu_i', a') - Q(mu_i, a))`,
//!   solved on a region by prioritised sweeping ([`GaussianQ::learn_tol`]): states
//!   are visited from a max-heap keyed by their candidate value (Dijkstra's order
//!   in the max-product semiring, from the targets outward), each visit applying
//!   eq. 8 in its closed form for `lower_repeats` -> infinity (`Q = target`), and a
//!   change of a predecessor's Q by more than `tolerance` (relative) queues it. Every
//!   learning call starts cold (Q = 0); on a 200 x 200 map with 20 % obstacles this
//!   is ~1 update per (state, action) instead of ~10 sweeps. The original
//!   exhaustive Gauss-Seidel sweeps ([`GaussianQ::learn_sweeps_tol`]) reach the same
//!   fixed point and are kept as the reference: sweep orders alternate in groups of
//!   [`RESORT_EVERY`]: three sweeps in the value order (states from the highest
//!   current value down; before the first learning by breadth-first distance from
//!   the targets), re-sorted at the start of each group, then one sweep in one of
//!   the `2^dims` axis orders, each visit applying eq. 8 `lower_repeats` times in
//!   closed form (see `HgqParams`), until the largest relative change of any Q in
//!   a sweep is below `tolerance` or `max_sweeps` sweeps ran (the prioritised
//!   solver stops after `max_sweeps` x states visits).
//! - Discount `g(i, a)`: `gamma^(len(a) * (1 + diversity_penalty * k(i')))`, where
//!   `len(a)` is the move's length in cells (1 for axis moves, sqrt 2 for diagonals)
//!   and `k(i')` is how many already drawn paths use the entered cell. This is a
//!   semi-Markov discount: an action lasting longer is discounted more. Without
//!   penalty it makes `Q` exactly `R * gamma^(path length in cells)`, so the greedy
//!   policy is the shortest path in metres also with diagonal moves; the penalty
//!   makes reused cells look `diversity_penalty` cells per cell longer (see
//!   [`crate::pathset`]).
//! - Terminal states: the learner's targets. A target `c` with bootstrap value
//!   `B(c)` ends the episode: `Q(i, a -> c) = r(c) + g * B(c)` (`B = 0` for the goal
//!   itself, whose reward is the goal Gaussian). The planner uses `B` to give the
//!   cells of the next block of the route a value (sub-goals, see
//!   [`crate::planner`]).
//! - Value field (eq. 5, [`value_field`]): `Q(x) = sum_i maxQ_i k(x - mu_i) / sum_i
//!   k(x - mu_i)` with the cut Gaussian kernel `k` of variance `sigma2`: a
//!   normalised (Nadaraya-Watson) mixture, so `Q(mu_i) = maxQ_i` when the
//!   neighbours lie beyond the cutoff (the default), and it interpolates between
//!   centres. Where no centre is within the cutoff it is the nearest centre's value.
//! - Policy (eq. 9, [`GaussianQ::policy`]): `pi(x) = argmax_a Q(mu(x), a)` for the
//!   Gaussian `mu(x)` nearest to `x` ([`assign_state`], eq. 2, steps 5 and 7).

use crate::obstacle::ObstacleEstimate;
use crate::params::HgqParams;
use crate::world::{Cell, Connectivity, Grid, Point, World};
use serde::{Deserialize, Serialize};

/// Sweeps of a learning call come in groups of this many: the value order
/// (re-sorted at the start of each group) and, last, one axis order.
pub const RESORT_EVERY: usize = 4;

/// "No state": a move out of the region or into a forbidden cell.
pub const NO_STATE: u32 = u32::MAX;

/// The factor on `HgqParams::clearance_penalty` in 3D (see [`clearance_scale`]).
pub const CLEARANCE_SCALE_3D: f64 = 0.35;

/// The factor on `HgqParams::clearance_penalty` in a world of `dims` dimensions
/// (beyond the paper; the penalty weighs against the step cost of eq. 8's
/// discount): 1 in 2D, [`CLEARANCE_SCALE_3D`] = 0.35 in 3D. The penalty acts like
/// a reward field around each known obstacle (eq. 3): every cell of the
/// obstacle's ring (Chebyshev distance 1) is charged `mu` per metre. The ring has
/// 8 cells in 2D but 26 in 3D, and at obstacle density `rho` a metre of path pays
/// `mu (1 - (1 - rho)^ring)` on average: at 10 % obstacles 93.5 % of the 3D cells
/// are near (57 % in 2D), the penalty is nearly a uniform factor 2 on the step
/// cost, and the penalised best path detoured to the few clear cells, 7 % longer
/// than A* on 50^3. The same mass per obstacle as in 2D gives 8 / 26 = 0.31; 0.35
/// is the measured value near it that keeps paper_3d_300's missions at or below
/// their contacts with 1.0 (the contacts there swing with the one map's planned
/// path: 13-36 runs in 300 for factors 0.25-0.5; docs/bench.md, "Where the excess
/// over A* came from"). 2D is unchanged (the factor is exactly 1).
pub fn clearance_scale(dims: usize) -> f64 {
    if dims == 3 {
        CLEARANCE_SCALE_3D
    } else {
        1.0
    }
}

/// Sorts `states` by `value[state]` descending (ties by state ascending), through
/// packed integer keys (the value's order-preserving bit pattern, truncated, above
/// the state's index) in `keys`: a direct integer sort instead of an indirect
/// float comparison. The truncation only lets values equal to ~1e-8 relative tie;
/// the order is a heuristic for the sweeps' speed, never for their result.
fn sort_by_value(states: &mut [u32], keys: &mut Vec<u64>, value: &[f64]) {
    let n = value.len().max(2) as u64;
    let bits = 64 - (n - 1).leading_zeros();
    let mask = (1u64 << bits) - 1;
    keys.clear();
    keys.extend(states.iter().map(|&s| {
        let b = value[s as usize].to_bits();
        // Monotone: larger value -> larger key; then inverted for descending order.
        let k = if b >> 63 == 0 { b | (1 << 63) } else { !b };
        ((!k) & !mask) | s as u64
    }));
    keys.sort_unstable();
    for (s, k) in states.iter_mut().zip(keys.iter()) {
        *s = (*k & mask) as u32;
    }
}

/// Values smaller than this are flushed to 0 (they carry no information and
/// subnormal arithmetic is slow).
const FLUSH: f64 = 1e-280;

/// One Gaussian function of the model (paper eq. 2, 3, 5).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Gaussian {
    /// Mean, m (a cluster centre, eq. 6).
    pub mu: Point,
    /// Variance in cells^2 (eq. 7: `Sigma = sigma2 * I`).
    pub sigma2: f64,
    /// Peak value: B_max, R_max or Q_max.
    pub amplitude: f64,
}

impl Gaussian {
    /// Paper eq. 2/3/5: `amplitude * exp(-|x - mu|^2 / (2 sigma2))`, distances in cells.
    pub fn eval(&self, x: &Point, resolution: f64) -> f64 {
        let d2 = (x - self.mu).norm_squared() / (resolution * resolution);
        self.amplitude * (-d2 / (2.0 * self.sigma2)).exp()
    }

    /// Radius in cells beyond which the Gaussian is cut to 0.
    pub fn cutoff_cells(&self, cutoff_sigmas: f64) -> f64 {
        cutoff_sigmas * self.sigma2.sqrt()
    }

    /// [`Gaussian::eval`] cut to 0 beyond `cutoff_sigmas` standard deviations.
    pub fn eval_cut(&self, x: &Point, resolution: f64, cutoff_sigmas: f64) -> f64 {
        let d2 = (x - self.mu).norm_squared() / (resolution * resolution);
        if d2 > cutoff_sigmas * cutoff_sigmas * self.sigma2 {
            0.0
        } else {
            self.amplitude * (-d2 / (2.0 * self.sigma2)).exp()
        }
    }
}

/// The cluster (step 1) that holds `cell`, as a cluster index triple.
pub fn cluster_of(cell: Cell, cluster_cells: usize) -> Cell {
    let k = cluster_cells.max(1) as i32;
    Cell::new(cell.x / k, cell.y / k, cell.z / k)
}

/// The centre `mu_i` of the cluster that holds `cell` (paper eq. 6): the mean of the
/// centres of the cluster's cells (clusters at the far edge may be smaller).
pub fn cluster_center(grid: &Grid, cluster_cells: usize, cell: Cell) -> Point {
    let k = cluster_cells.max(1) as i32;
    let cl = cluster_of(cell, cluster_cells);
    let lo = Cell::new(cl.x * k, cl.y * k, cl.z * k);
    let clip = |v: i32, ax: usize| v.min(grid.shape[ax] as i32 - 1);
    let hi = Cell::new(
        clip(lo.x + k - 1, 0),
        clip(lo.y + k - 1, 1),
        clip(lo.z + k - 1, 2),
    );
    (grid.center(lo) + grid.center(hi)) / 2.0
}

/// Paper eq. 2, steps 5 and 7: the continuous state `x` is assigned to the nearest
/// Gaussian; returns the cell (a cluster of one cell) whose centre is nearest, or
/// `None` when `x` is outside the map or not finite. With clusters of more cells it
/// returns the first cell of the nearest cluster.
pub fn assign_state(grid: &Grid, cluster_cells: usize, x: &Point) -> Option<Cell> {
    let c = grid.cell_of(x)?;
    if cluster_cells <= 1 {
        return Some(c);
    }
    let k = cluster_cells as i32;
    let cl = cluster_of(c, cluster_cells);
    let mut best: Option<(f64, Cell)> = None;
    let dz = if grid.dims == 3 { 1 } else { 0 };
    for z in -dz..=dz {
        for y in -1..=1 {
            for xx in -1..=1 {
                let first = Cell::new((cl.x + xx) * k, (cl.y + y) * k, (cl.z + z) * k);
                if !grid.contains(first) {
                    continue;
                }
                let d = (cluster_center(grid, cluster_cells, first) - x).norm_squared();
                if best.is_none_or(|(bd, _)| d < bd) {
                    best = Some((d, first));
                }
            }
        }
    }
    best.map(|(_, c)| c)
}

/// The goal's Gaussian (eq. 3): `+goal_reward` at the goal's cluster centre.
pub fn goal_gaussian(grid: &Grid, goal: &Point, p: &HgqParams) -> Option<Gaussian> {
    let c = grid.cell_of(goal)?;
    Some(Gaussian {
        mu: cluster_center(grid, p.cluster_cells, c),
        sigma2: p.sigma2,
        amplitude: p.goal_reward,
    })
}

/// An obstacle's Gaussian (eq. 3, step 4): `obstacle_reward` at the obstacle's
/// cluster centre with variance `sigma2 + width_gain * var / resolution^2` cells^2,
/// so its width grows with the estimate's uncertainty. `None` for an invalid
/// estimate or one outside the map.
pub fn obstacle_gaussian(grid: &Grid, o: &ObstacleEstimate, p: &HgqParams) -> Option<Gaussian> {
    if !o.is_valid() {
        return None;
    }
    let c = grid.cell_of(&o.mean)?;
    Some(Gaussian {
        mu: cluster_center(grid, p.cluster_cells, c),
        sigma2: p.sigma2 + p.width_gain * o.var / (grid.resolution * grid.resolution),
        amplitude: p.obstacle_reward,
    })
}

/// The Gaussian reward field (eq. 3) sampled at every cell centre: the sum of the
/// cut Gaussians added to it.
#[derive(Debug, Clone, PartialEq)]
pub struct RewardField {
    values: Vec<f64>,
    cutoff_sigmas: f64,
}

impl RewardField {
    /// An all-zero field ("0 elsewhere", section 4).
    pub fn new(grid: &Grid, cutoff_sigmas: f64) -> RewardField {
        RewardField {
            values: vec![0.0; grid.len()],
            cutoff_sigmas,
        }
    }

    /// Adds a Gaussian (eq. 3), cut at the field's cutoff, to every cell centre it
    /// reaches.
    pub fn add(&mut self, grid: &Grid, g: &Gaussian) {
        let rad = g.cutoff_cells(self.cutoff_sigmas).ceil() as i32 + 1;
        let Some(mc) = grid.cell_of(&g.mu) else {
            return;
        };
        let rz = if grid.dims == 3 { rad } else { 0 };
        for z in (mc.z - rz)..=(mc.z + rz) {
            for y in (mc.y - rad)..=(mc.y + rad) {
                for x in (mc.x - rad)..=(mc.x + rad) {
                    let c = Cell::new(x, y, z);
                    if grid.contains(c) {
                        let v = g.eval_cut(&grid.center(c), grid.resolution, self.cutoff_sigmas);
                        if v != 0.0 {
                            self.values[grid.index(c)] += v;
                        }
                    }
                }
            }
        }
    }

    /// The reward at a cell centre (flat index).
    pub fn at(&self, index: usize) -> f64 {
        self.values[index]
    }

    /// Every cell's reward in flat index order.
    pub fn values(&self) -> &[f64] {
        &self.values
    }
}

/// A set of cells on which the lower level learns (a route's blocks plus a
/// corridor, or the whole map), with its local state numbering and the `2^dims`
/// Gauss-Seidel sweep orders.
#[derive(Debug, Clone, PartialEq)]
pub struct Region {
    /// Flat grid index of each local state, ascending.
    cells: Vec<u32>,
    /// Local state of each grid cell, or [`NO_STATE`].
    local: Vec<u32>,
    /// Sweep orders (local states), one per combination of axis directions.
    orders: Vec<Vec<u32>>,
}

impl Region {
    /// The union of the inclusive cell boxes `boxes`, clipped to the grid.
    pub fn from_boxes(grid: &Grid, boxes: &[(Cell, Cell)]) -> Region {
        let mut mask = vec![false; grid.len()];
        let mut lo = [i32::MAX; 3];
        let mut hi = [i32::MIN; 3];
        for (a, b) in boxes {
            let l = [a.x.max(0), a.y.max(0), a.z.max(0)];
            let h = [
                b.x.min(grid.shape[0] as i32 - 1),
                b.y.min(grid.shape[1] as i32 - 1),
                b.z.min(grid.shape[2] as i32 - 1),
            ];
            if (0..3).any(|i| l[i] > h[i]) {
                continue;
            }
            for i in 0..3 {
                lo[i] = lo[i].min(l[i]);
                hi[i] = hi[i].max(h[i]);
            }
            for z in l[2]..=h[2] {
                for y in l[1]..=h[1] {
                    for x in l[0]..=h[0] {
                        mask[grid.index(Cell::new(x, y, z))] = true;
                    }
                }
            }
        }
        Region::from_mask(grid, &mask, lo, hi)
    }

    /// Every cell of the grid.
    pub fn whole(grid: &Grid) -> Region {
        let mask = vec![true; grid.len()];
        let hi = [
            grid.shape[0] as i32 - 1,
            grid.shape[1] as i32 - 1,
            grid.shape[2] as i32 - 1,
        ];
        Region::from_mask(grid, &mask, [0; 3], hi)
    }

    fn from_mask(grid: &Grid, mask: &[bool], lo: [i32; 3], hi: [i32; 3]) -> Region {
        let mut local = vec![NO_STATE; grid.len()];
        let mut cells = Vec::new();
        for (i, m) in mask.iter().enumerate() {
            if *m {
                local[i] = cells.len() as u32;
                cells.push(i as u32);
            }
        }
        let mut orders = Vec::new();
        if !cells.is_empty() {
            let flips = 1usize << grid.dims;
            for f in 0..flips {
                let mut o = Vec::with_capacity(cells.len());
                let axis = |ax: usize, k: i32| -> i32 {
                    if f & (1 << ax) != 0 {
                        hi[ax] - (k - lo[ax])
                    } else {
                        k
                    }
                };
                for z in lo[2]..=hi[2] {
                    for y in lo[1]..=hi[1] {
                        for x in lo[0]..=hi[0] {
                            let c = Cell::new(axis(0, x), axis(1, y), axis(2, z));
                            let l = local[grid.index(c)];
                            if l != NO_STATE {
                                o.push(l);
                            }
                        }
                    }
                }
                orders.push(o);
            }
        }
        Region {
            cells,
            local,
            orders,
        }
    }

    /// Number of cells.
    pub fn len(&self) -> usize {
        self.cells.len()
    }
    pub fn is_empty(&self) -> bool {
        self.cells.is_empty()
    }
    /// The local state of a grid cell (flat index), if it is in the region.
    pub fn local(&self, index: usize) -> Option<usize> {
        match self.local.get(index) {
            Some(&l) if l != NO_STATE => Some(l as usize),
            _ => None,
        }
    }
    /// The flat grid index of a local state.
    pub fn cell_index(&self, local: usize) -> usize {
        self.cells[local] as usize
    }
}

/// What one call of [`GaussianQ::learn`] did.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct LearnStats {
    /// Sweeps run.
    pub sweeps: usize,
    /// Single Q(s, a) updates (eq. 8) done.
    pub updates: u64,
    /// Whether the largest relative change fell below `tolerance`.
    pub converged: bool,
    /// The largest relative change of the last sweep.
    pub last_change: f64,
}

/// Gaussian Q-learning (paper eq. 8) on the clusters of a [`Region`] toward a set of
/// terminal targets; see the module documentation.
#[derive(Debug, Clone)]
pub struct GaussianQ {
    region: Region,
    na: usize,
    offsets: Vec<[i32; 3]>,
    /// Length class of each action and the class lengths in cells.
    class: Vec<usize>,
    class_len: Vec<f64>,
    /// `next[s * na + a]`: local state reached, or [`NO_STATE`].
    next: Vec<u32>,
    /// Bootstrap value of each local state if it is a target, NaN otherwise.
    terminal: Vec<f64>,
    forbidden: Vec<bool>,
    q: Vec<f64>,
    v: Vec<f64>,
    r: Vec<f64>,
    pen: Vec<u16>,
    /// Whether a local state's cell touches a known obstacle (Chebyshev distance 1):
    /// moves into it cost `1 + clearance_penalty * near_scale` times their length.
    near: Vec<bool>,
    /// [`clearance_scale`] of the world's dimension.
    near_scale: f64,
    obstacle_reward: f64,
    /// Whether [`GaussianQ::learn`] ran at least once.
    learned: bool,
    /// Scratch, reused across calls: states not updated (forbidden or target),
    /// per-state discount of entering it with each length class, the value order
    /// and its packed sort keys.
    skip: Vec<bool>,
    entry_disc: Vec<f64>,
    sorted: Vec<u32>,
    keys: Vec<u64>,
    /// Predecessors of each local state for the prioritised solver, as
    /// `(state, action)` pairs in CSR form: `preds[pred_start[s]..pred_start[s + 1]]`.
    pred_start: Vec<u32>,
    preds: Vec<(u32, u32)>,
    /// Prioritised solver scratch: the key of each state's pending heap entry
    /// (`queued`), and the heap.
    qkey: Vec<u64>,
    queued: Vec<bool>,
    heap: std::collections::BinaryHeap<(u64, u32)>,
}

/// Order-preserving map of a finite f64 to u64 (larger value, larger key).
#[inline]
fn value_key(x: f64) -> u64 {
    let b = x.to_bits();
    if b >> 63 == 0 {
        b | (1 << 63)
    } else {
        !b
    }
}

impl GaussianQ {
    /// A learner on `region` of `world` whose targets are `targets` (cell, bootstrap
    /// value). Targets outside the region or in obstacles are ignored. Q starts at 0
    /// (and at `obstacle_reward` for moves into forbidden cells).
    pub fn new(world: &World, region: Region, targets: &[(Cell, f64)], p: &HgqParams) -> GaussianQ {
        let offsets: Vec<[i32; 3]> = world.connectivity.offsets().to_vec();
        let na = offsets.len();
        let mut class_len: Vec<f64> = Vec::new();
        let class: Vec<usize> = offsets
            .iter()
            .map(|o| {
                let l = Connectivity::step_length(*o, 1.0);
                match class_len.iter().position(|c| (c - l).abs() < 1e-12) {
                    Some(i) => i,
                    None => {
                        class_len.push(l);
                        class_len.len() - 1
                    }
                }
            })
            .collect();
        let n = region.len();
        let mut terminal = vec![f64::NAN; n];
        for (c, b) in targets {
            if world.grid.contains(*c) && world.is_free(*c) {
                if let Some(l) = region.local(world.grid.index(*c)) {
                    terminal[l] = *b;
                }
            }
        }
        let mut g = GaussianQ {
            region,
            na,
            offsets,
            class,
            class_len,
            next: vec![NO_STATE; n * na],
            terminal,
            forbidden: vec![false; n],
            q: vec![0.0; n * na],
            v: vec![0.0; n],
            r: vec![0.0; n],
            pen: vec![0; n],
            near: vec![false; n],
            near_scale: clearance_scale(world.grid.dims),
            obstacle_reward: p.obstacle_reward,
            learned: false,
            skip: vec![false; n],
            entry_disc: Vec::new(),
            sorted: Vec::new(),
            keys: Vec::new(),
            pred_start: Vec::new(),
            preds: Vec::new(),
            qkey: vec![0; n],
            queued: vec![false; n],
            heap: std::collections::BinaryHeap::new(),
        };
        g.rebuild(world);
        g
    }

    /// Recomputes the transitions after the known obstacles changed (steps 8-11). Q
    /// is kept (warm start); moves that became impossible get `obstacle_reward`.
    pub fn rebuild(&mut self, world: &World) {
        let grid = &world.grid;
        for s in 0..self.region.len() {
            let c = grid.cell(self.region.cell_index(s));
            self.forbidden[s] = world.is_obstacle(c);
            if self.forbidden[s] {
                self.terminal[s] = f64::NAN;
            }
        }
        let d3 = if grid.dims == 3 { 1 } else { 0 };
        for s in 0..self.region.len() {
            let c = grid.cell(self.region.cell_index(s));
            let mut near = false;
            'n: for dz in -d3..=d3 {
                for dy in -1..=1 {
                    for dx in -1..=1 {
                        let n = c.offset([dx, dy, dz]);
                        if grid.contains(n) && world.is_obstacle(n) && n != c {
                            near = true;
                            break 'n;
                        }
                    }
                }
            }
            self.near[s] = near;
        }
        for s in 0..self.region.len() {
            let c = grid.cell(self.region.cell_index(s));
            for a in 0..self.na {
                let o = self.offsets[a];
                let n = c.offset(o);
                let ns = if self.forbidden[s]
                    || !grid.contains(n)
                    || world.is_obstacle(n)
                    || !world.corner_free(c, o)
                {
                    NO_STATE
                } else {
                    self.region
                        .local(grid.index(n))
                        .map(|l| l as u32)
                        .unwrap_or(NO_STATE)
                };
                self.next[s * self.na + a] = ns;
                if ns == NO_STATE {
                    self.q[s * self.na + a] = self.obstacle_reward;
                }
            }
        }
        for s in 0..self.region.len() {
            self.skip[s] = self.forbidden[s] || !self.terminal[s].is_nan();
            self.v[s] = if self.forbidden[s] {
                self.obstacle_reward
            } else if !self.terminal[s].is_nan() {
                self.terminal[s]
            } else {
                self.max_q(s)
            };
        }
        let n = self.region.len();
        let mut count = vec![0u32; n + 1];
        for &ns in &self.next {
            if ns != NO_STATE {
                count[ns as usize + 1] += 1;
            }
        }
        for i in 0..n {
            count[i + 1] += count[i];
        }
        self.preds.clear();
        self.preds.resize(count[n] as usize, (0, 0));
        let mut fill = count.clone();
        for (i, &ns) in self.next.iter().enumerate() {
            if ns != NO_STATE {
                let k = &mut fill[ns as usize];
                self.preds[*k as usize] = ((i / self.na) as u32, (i % self.na) as u32);
                *k += 1;
            }
        }
        self.pred_start = count;
    }

    fn max_q(&self, s: usize) -> f64 {
        let b = s * self.na;
        self.q[b..b + self.na]
            .iter()
            .fold(f64::NEG_INFINITY, |m, v| m.max(*v))
    }

    /// The region learned on.
    pub fn region(&self) -> &Region {
        &self.region
    }

    /// Paper eq. 8 by prioritised sweeping (see the module documentation and
    /// [`GaussianQ::learn_tol`]). `field` is the reward field (eq. 3);
    /// `penalty[i]` is the number of drawn paths using grid cell `i` (empty slice:
    /// none).
    pub fn learn(&mut self, field: &RewardField, penalty: &[u16], p: &HgqParams) -> LearnStats {
        self.learn_tol(field, penalty, p, p.tolerance)
    }

    /// [`GaussianQ::learn`] with the convergence tolerance `tol` instead of
    /// `p.tolerance` (the planner draws the 2nd..K-th paths with a looser one, see
    /// `HgqParams::draw_tolerance`).
    pub fn learn_tol(
        &mut self,
        field: &RewardField,
        penalty: &[u16],
        p: &HgqParams,
        tol: f64,
    ) -> LearnStats {
        self.prepare(field, penalty, p);
        self.solve_prioritized(tol, p.max_sweeps)
    }

    /// Loads the rewards and penalties of a call and fills `entry_disc`.
    fn prepare(&mut self, field: &RewardField, penalty: &[u16], p: &HgqParams) {
        let n = self.region.len();
        let mut maxk = 0usize;
        for s in 0..n {
            let gi = self.region.cell_index(s);
            self.r[s] = field.at(gi);
            self.pen[s] = penalty.get(gi).copied().unwrap_or(0);
            maxk = maxk.max(self.pen[s] as usize);
        }
        for s in 0..n {
            if !self.terminal[s].is_nan() {
                self.v[s] = self.terminal[s];
            }
        }
        // disc[(class * (maxk + 1) + k) * 2 + near] =
        //     gamma^(len * (1 + lambda * k + mu * near)), lambda the diversity penalty,
        //     mu the clearance penalty per cell of the ring (`clearance_scale`).
        let kk = maxk + 1;
        let mut disc = vec![0.0; self.class_len.len() * kk * 2];
        for (ci, l) in self.class_len.iter().enumerate() {
            for k in 0..kk {
                for near in 0..2 {
                    let cost = 1.0
                        + p.diversity_penalty * k as f64
                        + p.clearance_penalty * self.near_scale * near as f64;
                    disc[(ci * kk + k) * 2 + near] = p.gamma.powf(l * cost);
                }
            }
        }
        // The discount of entering each state with each length class, looked up once
        // per call instead of per update.
        let ncls = self.class_len.len();
        self.entry_disc.clear();
        self.entry_disc.resize(n * ncls, 0.0);
        for s in 0..n {
            let (k, nr) = (self.pen[s] as usize, self.near[s] as usize);
            for ci in 0..ncls {
                self.entry_disc[s * ncls + ci] = disc[(ci * kk + k) * 2 + nr];
            }
        }
    }

    /// [`GaussianQ::learn_tol`] by the original exhaustive Gauss-Seidel sweeps
    /// (see the module documentation), applying eq. 8 in the closed form of
    /// `lower_repeats` repetitions. Reaches the same fixed point as the prioritised
    /// solver within the tolerance; kept as the reference for tests and benchmarks.
    pub fn learn_sweeps_tol(
        &mut self,
        field: &RewardField,
        penalty: &[u16],
        p: &HgqParams,
        tol: f64,
    ) -> LearnStats {
        self.prepare(field, penalty, p);
        let max_sweeps = p.max_sweeps;
        let ncls = self.class_len.len();
        let na = self.na;
        let reps = p.lower_repeats.max(1);
        let step = 1.0 - (1.0 - p.alpha).powi(reps as i32);

        let mut stats = LearnStats::default();
        if self.region.orders.is_empty() {
            stats.converged = true;
            return stats;
        }
        // Sweep schedule: the value order (states from the highest current value
        // down; before the first learning, by breadth-first distance from the
        // targets), then each axis order in turn, then the value order again.
        self.value_order();
        let GaussianQ {
            region,
            class,
            next,
            q,
            v,
            r,
            skip,
            entry_disc,
            sorted,
            keys,
            ..
        } = self;
        let ed: &[f64] = entry_disc;
        let upd_per_visit = reps as u64;
        for sweep in 0..max_sweeps {
            // Every RESORT_EVERY-th sweep runs in an axis order and then the value
            // order is re-sorted by the current values.
            let order: &[u32] = if sweep % RESORT_EVERY == RESORT_EVERY - 1 {
                &region.orders[(sweep / RESORT_EVERY) % region.orders.len()]
            } else {
                if sweep % RESORT_EVERY == 0 && sweep > 0 {
                    sort_by_value(sorted, keys, v);
                }
                sorted
            };
            let mut max_rel = 0.0f64;
            let mut updates = 0u64;
            for &s in order {
                let s = s as usize;
                if skip[s] {
                    continue;
                }
                let base = s * na;
                let mut best = f64::NEG_INFINITY;
                let qs = &mut q[base..base + na];
                let nx = &next[base..base + na];
                for ((qa, &ns), &ca) in qs.iter_mut().zip(nx).zip(class.iter()) {
                    if ns == NO_STATE {
                        if *qa > best {
                            best = *qa;
                        }
                        continue;
                    }
                    let ns = ns as usize;
                    let target = r[ns] + ed[ns * ncls + ca] * v[ns];
                    let old = *qa;
                    let mut new = old + step * (target - old);
                    if new.abs() < FLUSH {
                        new = 0.0;
                    }
                    *qa = new;
                    let d = (new - old).abs();
                    let m = if new.abs() > old.abs() {
                        new.abs()
                    } else {
                        old.abs()
                    };
                    if d > tol * m && d > max_rel * m {
                        max_rel = d / m;
                    }
                    if new > best {
                        best = new;
                    }
                    updates += 1;
                }
                v[s] = best;
            }
            stats.updates += updates * upd_per_visit;
            stats.sweeps += 1;
            stats.last_change = max_rel;
            if max_rel < tol {
                stats.converged = true;
                break;
            }
        }
        self.learned = true;
        stats
    }

    /// Solves eq. 8's fixed point by prioritised sweeping (Moore & Atkeson) from
    /// a cold start: every Q(s, a) of a valid move is first set to its target
    /// from the initial values (0, targets their bootstrap value), then states are
    /// processed from a max-heap keyed by their candidate value, each visit applying
    /// eq. 8 in its limit form (`lower_repeats` -> infinity: Q(s, a) = target) to all
    /// of the state's actions; a state whose value changed by more than `tol`
    /// (relative) queues those predecessors whose value it can change. With
    /// non-positive rewards off the targets and non-negative values this is
    /// Dijkstra's order in the max-product semiring (every state processed about
    /// once); otherwise states are re-queued until the same tolerance as the sweeps
    /// holds (label correcting), so it reaches the sweeps' fixed point.
    fn solve_prioritized(&mut self, tol: f64, max_sweeps: usize) -> LearnStats {
        let n = self.region.len();
        let na = self.na;
        let ncls = self.class_len.len();
        let mut stats = LearnStats::default();
        let GaussianQ {
            class,
            next,
            q,
            v,
            r,
            skip,
            entry_disc,
            pred_start,
            preds,
            qkey,
            queued,
            heap,
            ..
        } = self;
        let ed: &[f64] = entry_disc;
        heap.clear();
        queued.iter_mut().for_each(|x| *x = false);
        // Initial values: 0 for the free non-target states (targets hold their
        // bootstrap value, forbidden cells the obstacle reward).
        for s in 0..n {
            if !skip[s] {
                v[s] = 0.0;
            }
        }

        let mut updates = 0u64;
        for s in 0..n {
            if skip[s] {
                continue;
            }
            let base = s * na;
            let mut best = f64::NEG_INFINITY;
            for a in 0..na {
                let ns = next[base + a];
                if ns != NO_STATE {
                    let ns = ns as usize;
                    let mut t = r[ns] + ed[ns * ncls + class[a]] * v[ns];
                    if t.abs() < FLUSH {
                        t = 0.0;
                    }
                    q[base + a] = t;
                    updates += 1;
                }
                if q[base + a] > best {
                    best = q[base + a];
                }
            }
            if best != v[s] {
                let k = value_key(best);
                qkey[s] = k;
                queued[s] = true;
                heap.push((k, s as u32));
            }
        }
        let max_pops = (max_sweeps as u64).saturating_mul(n as u64).max(1);
        let mut pops = 0u64;
        let mut converged = true;
        let mut last_change = 0.0f64;
        while let Some((k, s)) = heap.pop() {
            let s = s as usize;
            if !queued[s] || qkey[s] != k {
                continue;
            }
            queued[s] = false;
            pops += 1;
            if pops > max_pops {
                converged = false;
                break;
            }
            let base = s * na;
            let mut best = f64::NEG_INFINITY;
            for a in 0..na {
                let ns = next[base + a];
                if ns != NO_STATE {
                    let ns = ns as usize;
                    let mut t = r[ns] + ed[ns * ncls + class[a]] * v[ns];
                    if t.abs() < FLUSH {
                        t = 0.0;
                    }
                    q[base + a] = t;
                    updates += 1;
                }
                if q[base + a] > best {
                    best = q[base + a];
                }
            }
            let old = v[s];
            v[s] = best;
            if best == old {
                continue;
            }
            let m = best.abs().max(old.abs());
            last_change = last_change.max((best - old).abs() / m);
            let decreased = best < old;
            for &(pp, a) in &preds[pred_start[s] as usize..pred_start[s + 1] as usize] {
                let pp = pp as usize;
                if skip[pp] {
                    continue;
                }
                let mut cand = r[s] + ed[s * ncls + class[a as usize]] * best;
                if cand.abs() < FLUSH {
                    cand = 0.0;
                }
                let qa = q[pp * na + a as usize];
                // The sweeps' criterion: a change of the predecessor's Q below the
                // relative tolerance is not passed on (the stored Q stays, so such
                // changes cannot add up unseen).
                if (cand - qa).abs() <= tol * cand.abs().max(qa.abs()) {
                    continue;
                }
                // The move's Q is its target now; the predecessor needs a visit only
                // on an improvement, or a decrease of the move its value rests on.
                q[pp * na + a as usize] = cand;
                updates += 1;
                let relevant = if decreased { qa >= v[pp] } else { cand > v[pp] };
                if !relevant {
                    continue;
                }
                let key = value_key(cand.max(v[pp]));
                if queued[pp] && qkey[pp] >= key {
                    continue;
                }
                qkey[pp] = key;
                queued[pp] = true;
                heap.push((key, pp as u32));
            }
        }
        stats.updates = updates;
        stats.sweeps = (pops.div_ceil(n.max(1) as u64) as usize).max(1);
        stats.converged = converged;
        stats.last_change = last_change;
        self.learned = true;
        stats
    }

    /// Fills `self.sorted` with the free non-target states, from the highest current
    /// value down; before the first learning (all values 0) by breadth-first
    /// distance from the targets.
    fn value_order(&mut self) {
        let n = self.region.len();
        self.sorted.clear();
        self.sorted
            .extend((0..n as u32).filter(|s| !self.skip[*s as usize]));
        if self.learned {
            sort_by_value(&mut self.sorted, &mut self.keys, &self.v);
        } else {
            let mut dist = vec![u32::MAX; n];
            let mut q = std::collections::VecDeque::new();
            for (s, d) in dist.iter_mut().enumerate() {
                if !self.terminal[s].is_nan() {
                    *d = 0;
                    q.push_back(s);
                }
            }
            // Moves are symmetric, so the successors are also the predecessors.
            while let Some(s) = q.pop_front() {
                for a in 0..self.na {
                    let ns = self.next[s * self.na + a];
                    if ns != NO_STATE && dist[ns as usize] == u32::MAX {
                        dist[ns as usize] = dist[s] + 1;
                        q.push_back(ns as usize);
                    }
                }
            }
            let key: Vec<f64> = dist.iter().map(|d| -(*d as f64)).collect();
            sort_by_value(&mut self.sorted, &mut self.keys, &key);
        }
    }

    /// A copy of the learned Q and values, for [`GaussianQ::restore`].
    pub fn snapshot(&self) -> (Vec<f64>, Vec<f64>) {
        (self.q.clone(), self.v.clone())
    }

    /// Puts back a [`GaussianQ::snapshot`] taken on the same transitions (no
    /// [`GaussianQ::rebuild`] in between): the learner is then as it was when the
    /// snapshot was taken, without relearning.
    pub fn restore(&mut self, snap: &(Vec<f64>, Vec<f64>)) {
        if snap.0.len() == self.q.len() && snap.1.len() == self.v.len() {
            self.q.copy_from_slice(&snap.0);
            self.v.copy_from_slice(&snap.1);
        }
    }

    /// Whether [`GaussianQ::learn`] ran.
    pub fn is_learned(&self) -> bool {
        self.learned
    }

    /// `max_a Q(mu_i, a)` of a grid cell (flat index): the value shown by eq. 5.
    /// Targets show their reward plus bootstrap value, forbidden cells
    /// `obstacle_reward`; `None` outside the region.
    pub fn value(&self, index: usize) -> Option<f64> {
        let s = self.region.local(index)?;
        Some(if self.forbidden[s] {
            self.obstacle_reward
        } else if !self.terminal[s].is_nan() {
            self.r[s] + self.terminal[s]
        } else {
            self.v[s]
        })
    }

    /// `Q(mu_i, a)` of a grid cell (flat index) and action.
    pub fn q(&self, index: usize, a: usize) -> Option<f64> {
        let s = self.region.local(index)?;
        self.q.get(s * self.na + a).copied()
    }

    /// Whether the cell (flat index) is a target of this learner.
    pub fn is_target(&self, index: usize) -> bool {
        self.region
            .local(index)
            .is_some_and(|s| !self.terminal[s].is_nan())
    }

    /// Paper eq. 9: `pi = argmax_a Q(mu_i, a)` at a grid cell (flat index), among
    /// possible moves; ties go to the lower action index. `None` outside the region,
    /// at a target, in an obstacle or when no move is possible.
    pub fn policy(&self, index: usize) -> Option<usize> {
        let s = self.region.local(index)?;
        if self.forbidden[s] || !self.terminal[s].is_nan() {
            return None;
        }
        let b = s * self.na;
        (0..self.na).filter(|a| self.next[b + a] != NO_STATE).fold(
            None,
            |best: Option<usize>, a| match best {
                Some(x) if self.q[b + x] >= self.q[b + a] => Some(x),
                _ => Some(a),
            },
        )
    }

    /// The path of the greedy policy (eq. 9) from `start` until it enters a target,
    /// as cells including both ends. A visited set keeps it from looping: at each cell
    /// it takes the unvisited move of highest Q, and at a dead end it backtracks (a
    /// best-first search ordered by the learned Q), so it finds a target whenever one
    /// is reachable inside the region. `None` when none is, or `start` is not a free
    /// cell of the region.
    pub fn extract(&self, grid: &Grid, start: Cell) -> Option<Vec<Cell>> {
        if !grid.contains(start) {
            return None;
        }
        let s0 = self.region.local(grid.index(start))?;
        if self.forbidden[s0] {
            return None;
        }
        let mut seen = vec![false; self.region.len()];
        let mut stack = vec![s0];
        seen[s0] = true;
        while let Some(&s) = stack.last() {
            if !self.terminal[s].is_nan() {
                return Some(
                    stack
                        .iter()
                        .map(|l| grid.cell(self.region.cell_index(*l)))
                        .collect(),
                );
            }
            let b = s * self.na;
            let mut best: Option<(f64, usize)> = None;
            for a in 0..self.na {
                let ns = self.next[b + a];
                if ns == NO_STATE || seen[ns as usize] {
                    continue;
                }
                if best.is_none_or(|(q, _)| self.q[b + a] > q) {
                    best = Some((self.q[b + a], ns as usize));
                }
            }
            match best {
                Some((_, ns)) => {
                    seen[ns] = true;
                    stack.push(ns);
                }
                None => {
                    stack.pop();
                }
            }
        }
        None
    }
}

/// Paper eq. 5, the continuous value field: `Q(x) = sum_i V_i k(x - mu_i) / sum_i
/// k(x - mu_i)` over the cells `i` whose centre is within the cutoff of `x`, with
/// `k` the Gaussian of variance `sigma2` cells^2 and `V_i = value(i)` (cells where
/// `value` is `None` are skipped). Falls back to the value of the cell holding `x`
/// when no centre is within the cutoff. `None` outside the map or without values.
pub fn value_field(
    grid: &Grid,
    sigma2: f64,
    cutoff_sigmas: f64,
    x: &Point,
    value: impl Fn(usize) -> Option<f64>,
) -> Option<f64> {
    let c = grid.cell_of(x)?;
    let kern = Gaussian {
        mu: *x,
        sigma2,
        amplitude: 1.0,
    };
    let rad = kern.cutoff_cells(cutoff_sigmas).ceil() as i32 + 1;
    let rz = if grid.dims == 3 { rad } else { 0 };
    let (mut num, mut den) = (0.0, 0.0);
    for z in (c.z - rz)..=(c.z + rz) {
        for y in (c.y - rad)..=(c.y + rad) {
            for xx in (c.x - rad)..=(c.x + rad) {
                let n = Cell::new(xx, y, z);
                if !grid.contains(n) {
                    continue;
                }
                let i = grid.index(n);
                let Some(v) = value(i) else { continue };
                let w = kern.eval_cut(&grid.center(n), grid.resolution, cutoff_sigmas);
                if w > 0.0 {
                    num += w * v;
                    den += w;
                }
            }
        }
    }
    if den > 0.0 {
        Some(num / den)
    } else {
        value(grid.index(c))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn open(nx: usize, ny: usize) -> World {
        World::new(
            Grid::cells2(nx, ny),
            Point::new(0.5, 0.5, 0.0),
            Point::new(nx as f64 - 0.5, 0.5, 0.0),
        )
    }

    #[test]
    fn gaussian_values_follow_eq_2() {
        let g = Gaussian {
            mu: Point::new(1.0, 1.0, 0.0),
            sigma2: 0.5,
            amplitude: -100.0,
        };
        assert_eq!(g.eval(&Point::new(1.0, 1.0, 0.0), 1.0), -100.0);
        // |x - mu|^2 = 1 cell^2: exp(-1 / (2 * 0.5)) = e^-1.
        let v = g.eval(&Point::new(2.0, 1.0, 0.0), 1.0);
        assert!((v - (-100.0 * (-1.0f64).exp())).abs() < 1e-12);
        // At 0.5 m cells the same point is 2 cells away: exp(-4).
        let v = g.eval(&Point::new(2.0, 1.0, 0.0), 0.5);
        assert!((v - (-100.0 * (-4.0f64).exp())).abs() < 1e-12);
        // Cut beyond 3 sigma = 2.12 cells.
        assert!(g.eval_cut(&Point::new(3.0, 1.0, 0.0), 1.0, 3.0) != 0.0);
        assert_eq!(g.eval_cut(&Point::new(3.2, 1.0, 0.0), 1.0, 3.0), 0.0);
    }

    #[test]
    fn reward_field_signs_and_width_grows_with_variance() {
        let w = open(20, 20);
        let p = HgqParams::default();
        let mut f = RewardField::new(&w.grid, p.gaussian_cutoff_sigmas);
        let goal = goal_gaussian(&w.grid, &Point::new(15.5, 15.5, 0.0), &p).unwrap();
        f.add(&w.grid, &goal);
        let exact = ObstacleEstimate::exact(Point::new(5.2, 5.7, 0.0));
        let og = obstacle_gaussian(&w.grid, &exact, &p).unwrap();
        assert_eq!(og.mu, Point::new(5.5, 5.5, 0.0)); // its cluster centre
        assert!((og.sigma2 - 0.1).abs() < 1e-12);
        f.add(&w.grid, &og);
        let at = |f: &RewardField, x: i32, y: i32| f.at(w.grid.index(Cell::new2(x, y)));
        assert!((at(&f, 15, 15) - 100.0).abs() < 1e-12);
        assert!((at(&f, 5, 5) + 100.0).abs() < 1e-12);
        // sigma2 = 0.1 cut at 3 sigma (0.95 cells): neighbours untouched.
        assert_eq!(at(&f, 6, 5), 0.0);
        assert_eq!(at(&f, 14, 15), 0.0);
        // An uncertain obstacle (var 1 m^2): sigma2 = 1.1, reaches 3 cells.
        let unc = ObstacleEstimate {
            mean: Point::new(10.5, 5.5, 0.0),
            var: 1.0,
            hits: 3,
        };
        let ug = obstacle_gaussian(&w.grid, &unc, &p).unwrap();
        assert!((ug.sigma2 - 1.1).abs() < 1e-12);
        f.add(&w.grid, &ug);
        assert!((at(&f, 11, 5) - (-100.0 * (-1.0f64 / 2.2).exp())).abs() < 1e-9);
        assert!(at(&f, 13, 5) < 0.0 && at(&f, 13, 5) > at(&f, 11, 5));
        assert_eq!(at(&f, 14, 5), 0.0);
        // Wider when more uncertain.
        let wider = obstacle_gaussian(&w.grid, &ObstacleEstimate { var: 4.0, ..unc }, &p).unwrap();
        let x = Point::new(12.5, 5.5, 0.0);
        assert!(wider.eval(&x, 1.0) < ug.eval(&x, 1.0));
        // At 0.5 m resolution the same var is twice as many cells wide.
        let g5 = Grid::new(2, &[20.0, 20.0], 0.5).unwrap();
        let u5 = obstacle_gaussian(&g5, &unc, &p).unwrap();
        assert!((u5.sigma2 - 4.1).abs() < 1e-12);
        assert!(obstacle_gaussian(
            &w.grid,
            &ObstacleEstimate::exact(Point::new(50.0, 1.0, 0.0)),
            &p
        )
        .is_none());
    }

    /// A corridor along a wall, goal at its right end, in 2D (`n x 2`) and 3D
    /// (`n x 2 x 1`): every free cell touches the wall, so each move costs
    /// `1 + clearance_penalty * clearance_scale(dims)` and Q(d cells from the
    /// goal, right) = 100 * gamma^((d - 1) * that cost).
    #[test]
    fn clearance_penalty_is_scaled_by_the_ring_in_3d() {
        assert_eq!(clearance_scale(2), 1.0);
        assert_eq!(clearance_scale(3), 0.35);
        let n: usize = 8;
        for dims in [2usize, 3] {
            let size: Vec<f64> = if dims == 2 {
                vec![n as f64, 2.0]
            } else {
                vec![n as f64, 2.0, 1.0]
            };
            let mut w = World::new(
                Grid::new(dims, &size, 1.0).unwrap(),
                Point::new(0.5, 0.5, 0.5 * (dims - 2) as f64),
                Point::new(n as f64 - 0.5, 0.5, 0.5 * (dims - 2) as f64),
            );
            for x in 0..n as i32 {
                w.set_obstacle(Cell::new(x, 1, 0), true);
            }
            let p = HgqParams {
                clearance_penalty: 1.5,
                ..Default::default()
            };
            let goal = Cell::new(n as i32 - 1, 0, 0);
            let mut f = RewardField::new(&w.grid, p.gaussian_cutoff_sigmas);
            f.add(
                &w.grid,
                &goal_gaussian(&w.grid, &w.grid.center(goal), &p).unwrap(),
            );
            let mut q = GaussianQ::new(&w, Region::whole(&w.grid), &[(goal, 0.0)], &p);
            assert!(q.learn(&f, &[], &p).converged);
            let cost = if dims == 2 { 2.5 } else { 1.0 + 1.5 * 0.35 };
            for x in 0..n as i32 - 1 {
                let d = (n as i32 - 1 - x) as f64;
                let want = 100.0 * 0.5f64.powf((d - 1.0) * cost);
                let got = q.value(w.grid.index(Cell::new(x, 0, 0))).unwrap();
                assert!(
                    (got - want).abs() <= 1e-7 * want,
                    "{dims}D x={x}: {got} vs {want}"
                );
            }
        }
    }

    /// 1D corridor of `n` cells, goal at the right end: the fixed point of eq. 8 is
    /// Q(d cells from the goal, right) = 100 * gamma^(d - 1).
    #[test]
    fn corridor_fixed_point_is_100_gamma_d() {
        let n = 12;
        let w = open(n, 1);
        let p = HgqParams::default();
        let goal = Cell::new2(n as i32 - 1, 0);
        let mut f = RewardField::new(&w.grid, p.gaussian_cutoff_sigmas);
        f.add(
            &w.grid,
            &goal_gaussian(&w.grid, &w.grid.center(goal), &p).unwrap(),
        );
        let mut q = GaussianQ::new(&w, Region::whole(&w.grid), &[(goal, 0.0)], &p);
        let st = q.learn(&f, &[], &p);
        assert!(st.converged, "{st:?}");
        assert!(st.sweeps < 60, "{st:?}");
        let right = 0; // Connectivity::Four[0] = +x
        for x in 0..n as i32 - 1 {
            let d = (n as i32 - 1 - x) as f64;
            let want = 100.0 * 0.5f64.powf(d - 1.0);
            let got = q.q(w.grid.index(Cell::new2(x, 0)), right).unwrap();
            assert!((got - want).abs() <= 1e-7 * want, "x={x}: {got} vs {want}");
            assert_eq!(q.policy(w.grid.index(Cell::new2(x, 0))), Some(right));
        }
        // Left from cell 5 leads to cell 4: 100 * gamma^(d+1 - 1).
        let l = q.q(w.grid.index(Cell::new2(5, 0)), 1).unwrap();
        assert!((l - 100.0 * 0.5f64.powi(7)).abs() < 1e-9);
        // Warm start: relearning the same problem converges at once.
        let st2 = q.learn(&f, &[], &p);
        assert!(st2.converged && st2.sweeps == 1, "{st2:?}");
    }

    #[test]
    fn policy_points_toward_the_goal_and_around_obstacles() {
        let mut w = open(10, 10);
        for y in 0..8 {
            w.set_obstacle(Cell::new2(5, y), true);
        }
        // Shortest paths: no extra cost next to obstacles.
        let p = HgqParams {
            clearance_penalty: 0.0,
            ..Default::default()
        };
        let goal = Cell::new2(8, 1);
        let mut f = RewardField::new(&w.grid, p.gaussian_cutoff_sigmas);
        f.add(
            &w.grid,
            &goal_gaussian(&w.grid, &w.grid.center(goal), &p).unwrap(),
        );
        for c in w.obstacle_cells() {
            f.add(
                &w.grid,
                &obstacle_gaussian(&w.grid, &ObstacleEstimate::exact(w.grid.center(c)), &p)
                    .unwrap(),
            );
        }
        let mut q = GaussianQ::new(&w, Region::whole(&w.grid), &[(goal, 0.0)], &p);
        assert!(q.learn(&f, &[], &p).converged);
        // Right of the wall: straight toward the goal.
        assert_eq!(q.policy(w.grid.index(Cell::new2(8, 5))), Some(3)); // -y
        assert_eq!(q.policy(w.grid.index(Cell::new2(6, 1))), Some(0)); // +x
                                                                       // Next to the wall on its left: up, around its end.
        assert_eq!(q.policy(w.grid.index(Cell::new2(4, 2))), Some(2)); // +y
        let path = q.extract(&w.grid, Cell::new2(1, 1)).unwrap();
        assert_eq!(*path.last().unwrap(), goal);
        // Shortest: up 7 to y = 8, across 7 and down 7 -> 21 moves.
        assert_eq!(path.len() - 1, 21);
        assert!(path.iter().all(|c| w.is_free(*c)));
        for s in path.windows(2) {
            assert_eq!(s[0].chebyshev(s[1]), 1);
        }
        // Forbidden cells show the obstacle reward.
        assert_eq!(q.value(w.grid.index(Cell::new2(5, 3))), Some(-100.0));
        assert!(q.policy(w.grid.index(Cell::new2(5, 3))).is_none());
    }

    #[test]
    fn eight_connectivity_learns_metric_shortest_paths() {
        let mut w = open(10, 10);
        w.connectivity = Connectivity::Eight;
        let p = HgqParams::default();
        let goal = Cell::new2(9, 3);
        let f = RewardField::new(&w.grid, p.gaussian_cutoff_sigmas);
        let mut q = GaussianQ::new(&w, Region::whole(&w.grid), &[(goal, 100.0)], &p);
        q.learn(&f, &[], &p);
        let path = q.extract(&w.grid, Cell::new2(0, 0)).unwrap();
        let pts: Vec<Point> = path.iter().map(|c| w.grid.center(*c)).collect();
        let len = crate::world::polyline_length(&pts);
        // 3 diagonals + 6 straight.
        assert!((len - (3.0 * 2f64.sqrt() + 6.0)).abs() < 1e-9, "{len}");
    }

    #[test]
    fn unreachable_target_gives_none_and_regions_restrict() {
        let mut w = open(10, 3);
        for y in 0..3 {
            w.set_obstacle(Cell::new2(4, y), true);
        }
        let p = HgqParams::default();
        let f = RewardField::new(&w.grid, 3.0);
        let mut q = GaussianQ::new(&w, Region::whole(&w.grid), &[(Cell::new2(8, 1), 100.0)], &p);
        q.learn(&f, &[], &p);
        assert!(q.extract(&w.grid, Cell::new2(0, 0)).is_none());
        assert_eq!(q.value(w.grid.index(Cell::new2(0, 0))), Some(0.0));
        // Removing the wall and rebuilding: reachable, warm start.
        w.set_obstacle(Cell::new2(4, 1), false);
        q.rebuild(&w);
        q.learn(&f, &[], &p);
        let path = q.extract(&w.grid, Cell::new2(0, 0)).unwrap();
        assert_eq!(*path.last().unwrap(), Cell::new2(8, 1));
        // A region of two boxes.
        let r = Region::from_boxes(
            &w.grid,
            &[
                (Cell::new2(0, 0), Cell::new2(1, 2)),
                (Cell::new2(8, 0), Cell::new2(20, 0)),
            ],
        );
        assert_eq!(r.len(), 6 + 2);
        assert!(r.local(w.grid.index(Cell::new2(9, 0))).is_some());
        assert!(r.local(w.grid.index(Cell::new2(5, 0))).is_none());
    }

    #[test]
    fn diversity_penalty_lengthens_reused_cells() {
        // Two equal routes around a block; penalising one makes the other preferred.
        let mut w = open(5, 3);
        w.set_obstacle(Cell::new2(2, 1), true);
        let p = HgqParams::default();
        let f = RewardField::new(&w.grid, 3.0);
        let mut q = GaussianQ::new(&w, Region::whole(&w.grid), &[(Cell::new2(4, 1), 100.0)], &p);
        q.learn(&f, &[], &p);
        let a = q.extract(&w.grid, Cell::new2(0, 1)).unwrap();
        let mut pen = vec![0u16; w.grid.len()];
        for c in &a[1..a.len() - 1] {
            pen[w.grid.index(*c)] += 1;
        }
        q.learn(&f, &pen, &p);
        let b = q.extract(&w.grid, Cell::new2(0, 1)).unwrap();
        assert_eq!(a.len(), b.len());
        let inner = |p: &Vec<Cell>| p[1..p.len() - 1].to_vec();
        assert!(
            inner(&b).iter().all(|c| !inner(&a).contains(c)),
            "{a:?} {b:?}"
        );
    }

    /// The prioritised solver reaches the sweeps' fixed point: on random maps (4-,
    /// 8-connected, with uncertain obstacles' negative tails on free cells, a goal
    /// reward off the targets, sub-goal targets with bootstrap values and diversity
    /// penalties, cold and after a penalty change) every Q agrees within the
    /// tolerance (relative to the size of its terms) and both greedy paths reach a
    /// target.
    #[test]
    fn prioritized_matches_sweeps() {
        use rand::{Rng, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(11);
        for k in 0..24 {
            let (nx, ny) = (rng.gen_range(8..40), rng.gen_range(8..40));
            let mut w = open(nx, ny);
            if k % 2 == 1 {
                w.connectivity = Connectivity::Eight;
            }
            let density = [0.0, 0.1, 0.2, 0.3][k % 4];
            for c in w.grid.cells().collect::<Vec<_>>() {
                if rng.gen::<f64>() < density {
                    w.set_obstacle(c, true);
                }
            }
            let start = Cell::new2(0, 0);
            w.set_obstacle(start, false);
            let mut p = HgqParams::default();
            if k % 3 == 0 {
                p.clearance_penalty = 0.0;
            }
            let mut f = RewardField::new(&w.grid, p.gaussian_cutoff_sigmas);
            // Uncertain obstacles: negative rewards on free cells.
            for o in 0..3 {
                let c = Cell::new2(rng.gen_range(0..nx as i32), rng.gen_range(0..ny as i32));
                let est = ObstacleEstimate {
                    mean: w.grid.center(c),
                    var: 0.5 + o as f64,
                    hits: 2,
                };
                f.add(&w.grid, &obstacle_gaussian(&w.grid, &est, &p).unwrap());
            }
            let mut targets = Vec::new();
            if k % 4 < 2 {
                let g = Cell::new2(nx as i32 - 1, ny as i32 - 1);
                w.set_obstacle(g, false);
                f.add(
                    &w.grid,
                    &goal_gaussian(&w.grid, &w.grid.center(g), &p).unwrap(),
                );
                targets.push((g, 0.0));
            } else {
                // A sub-goal column with bootstrap values, and the goal's reward
                // inside the region but not a target.
                for y in 0..ny as i32 {
                    targets.push((Cell::new2(nx as i32 - 1, y), 50.0 + y as f64));
                }
                let g = Cell::new2(nx as i32 / 2, ny as i32 / 2);
                f.add(
                    &w.grid,
                    &goal_gaussian(&w.grid, &w.grid.center(g), &p).unwrap(),
                );
            }
            let mut a = GaussianQ::new(&w, Region::whole(&w.grid), &targets, &p);
            let mut b = a.clone();
            let mut pen = vec![0u16; w.grid.len()];
            for round in 0..3 {
                let tol = if round == 0 {
                    p.tolerance
                } else {
                    p.draw_tolerance
                };
                let sa = a.learn_tol(&f, &pen, &p, tol);
                let sb = b.learn_sweeps_tol(&f, &pen, &p, tol);
                assert!(sa.converged && sb.converged, "{k} {sa:?} {sb:?}");
                // Q = r + g V can cancel: compare against the size of its terms.
                for st in 0..a.region.len() {
                    for act in 0..a.na {
                        let (x, y) = (a.q[st * a.na + act], b.q[st * b.na + act]);
                        let ns = a.next[st * a.na + act];
                        let scale = if ns == NO_STATE {
                            x.abs()
                        } else {
                            let ns = ns as usize;
                            a.r[ns].abs() + a.v[ns].abs() + b.v[ns].abs()
                        };
                        assert!(
                            (x - y).abs() <= 1e-5 * x.abs().max(y.abs()).max(scale) + 1e-250,
                            "map {k} round {round} state {st} action {act}: {x} vs {y}"
                        );
                    }
                }
                let (pa, pb) = (a.extract(&w.grid, start), b.extract(&w.grid, start));
                assert_eq!(pa.is_some(), pb.is_some(), "map {k}");
                let (Some(pa), Some(pb)) = (pa, pb) else {
                    break;
                };
                // Both end in a target (equal-value ties may pick different cells).
                assert!(a.is_target(w.grid.index(*pa.last().unwrap())));
                assert!(b.is_target(w.grid.index(*pb.last().unwrap())));
                for c in &pa[1..pa.len() - 1] {
                    pen[w.grid.index(*c)] += 1;
                }
            }
        }
    }

    #[test]
    fn value_field_interpolates_and_assignment_is_nearest() {
        let g = Grid::cells2(4, 4);
        let vals = |i: usize| Some(i as f64);
        // At a centre: exactly that cell (neighbours beyond 3 sigma).
        let v = value_field(&g, 0.1, 3.0, &Point::new(1.5, 1.5, 0.0), vals).unwrap();
        assert_eq!(v, g.index(Cell::new2(1, 1)) as f64);
        // Halfway between (1,1) and (2,1): their mean.
        let v = value_field(&g, 0.1, 3.0, &Point::new(2.0, 1.5, 0.0), vals).unwrap();
        assert!((v - 5.5).abs() < 1e-12, "{v}");
        assert_eq!(
            value_field(&g, 0.1, 3.0, &Point::new(9.0, 1.0, 0.0), vals),
            None
        );
        assert_eq!(
            assign_state(&g, 1, &Point::new(2.2, 3.9, 0.0)),
            Some(Cell::new2(2, 3))
        );
        // Clusters of 2 cells: centres at 1, 3 m; 2.2 m is nearer 3.
        assert_eq!(
            assign_state(&g, 2, &Point::new(2.2, 0.4, 0.0)),
            Some(Cell::new2(2, 0))
        );
        assert_eq!(
            cluster_center(&g, 2, Cell::new2(3, 3)),
            Point::new(3.0, 3.0, 0.0)
        );
        assert_eq!(assign_state(&g, 1, &Point::new(f64::NAN, 0.0, 0.0)), None);
    }
}
