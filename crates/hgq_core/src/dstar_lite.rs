//! D* Lite (Koenig & Likhachev 2002, the optimized version of their Fig. 4): **what an
//! engineer would use for replanning when obstacles appear** (ARCHITECTURE "Baselines").
//!
//! It searches backwards from the goal, keeps `g` and `rhs` per cell and, when cells
//! become blocked or free, repairs only the part of the search the change affects. The
//! vehicle may move between replans ([`DStarLite::move_start`]); the key modifier `km`
//! keeps the queue valid without re-sorting it. After any sequence of changes the path it
//! returns has the same length as [`astar`](crate::astar::astar) on the changed world (a
//! property test checks this); the comparison HGQ's path switching (paper steps 8-11) is
//! measured against is the number of expansions ([`GridPath::expanded`]).
//!
//! Same world, same moves and costs as every planner here ([`World::free_neighbours`]:
//! metres, no corner cutting). Edges are treated as directed (in 3D with `TwentySix` the
//! corner rule is not symmetric), so predecessors are enumerated explicitly. Flat
//! per-cell arrays, a binary heap with lazy deletion, no hashing.

use std::cmp::Ordering;
use std::collections::BinaryHeap;

use crate::astar::GridPath;
use crate::grid_search::{open_distance, OpenEntry};
use crate::world::{Cell, Connectivity, World};

const INF: f64 = f64::INFINITY;

/// A D* Lite priority `[k1, k2]`, ordered lexicographically.
///
/// `k1` is kept as an integer number of [`KEY_QUANTUM`]s (times the resolution). Keys tie
/// in `k1` all the time on a grid (sums of 1, sqrt 2, sqrt 3), and the algorithm's
/// correctness rests on the stored key being a lower bound of the current one and on the
/// `k2` tie-break; a stored `k1` rounded one ulp above an equal current `k1` breaks both
/// (the search stops early and the path runs through a stale cell). Quantising makes
/// equal sums compare equal.
///
/// The queue's order ([`Ord`]) is `k1`, then `k2` by [`f64::total_cmp`]; `==` (a
/// queued entry is live when its key equals the cell's current key) is `f64`
/// equality. The two agree on every key the search makes (no NaN, no `-0`).
#[derive(Debug, Clone, Copy, PartialEq)]
struct Key(i64, f64);

/// The `k1` quantum in units of the grid resolution: far below any difference between
/// two distinct path lengths on grids of practical size, far above rounding error.
pub const KEY_QUANTUM: f64 = 1e-7;

impl Eq for Key {}
impl PartialOrd for Key {
    fn partial_cmp(&self, other: &Self) -> Option<Ordering> {
        Some(self.cmp(other))
    }
}
impl Ord for Key {
    fn cmp(&self, o: &Self) -> Ordering {
        self.0.cmp(&o.0).then_with(|| self.1.total_cmp(&o.1))
    }
}

/// The open list's entry: smallest key first, then the smallest node.
type Entry = OpenEntry<Key>;

/// Incremental shortest-path planner on a [`World`] (D* Lite, optimized version).
#[derive(Debug, Clone)]
pub struct DStarLite {
    world: World,
    start: Cell,
    goal: Cell,
    /// `s_last` of the paper: the start when `km` was last updated.
    last: Cell,
    km: f64,
    g: Vec<f64>,
    rhs: Vec<f64>,
    /// The key a cell is queued with; meaningful only while `queued`.
    key: Vec<Key>,
    queued: Vec<bool>,
    heap: BinaryHeap<Entry>,
    expanded_total: usize,
}

impl DStarLite {
    /// A planner on its own copy of `world` from `start` to `goal` (the paper's
    /// `Initialize()`: every `g = rhs = inf`, `rhs(goal) = 0`, the goal queued). Nothing
    /// is searched until [`compute`](Self::compute).
    pub fn new(world: World, start: Cell, goal: Cell) -> DStarLite {
        let n = world.grid.len();
        let mut d = DStarLite {
            world,
            start,
            goal,
            last: start,
            km: 0.0,
            g: vec![INF; n],
            rhs: vec![INF; n],
            key: vec![Key(i64::MAX, INF); n],
            queued: vec![false; n],
            heap: BinaryHeap::new(),
            expanded_total: 0,
        };
        if d.world.grid.contains(goal) {
            let gi = d.world.grid.index(goal);
            d.rhs[gi] = 0.0;
            let k = d.calculate_key(gi);
            d.push(gi, k);
        }
        d
    }

    /// The planner's current world (after every change applied to it).
    pub fn world(&self) -> &World {
        &self.world
    }
    /// The current start (the vehicle's cell).
    pub fn start(&self) -> Cell {
        self.start
    }
    /// The goal.
    pub fn goal(&self) -> Cell {
        self.goal
    }
    /// Nodes expanded since construction, over every [`compute`](Self::compute).
    pub fn expanded_total(&self) -> usize {
        self.expanded_total
    }

    /// The vehicle is now at `cell` (paper: `s_start = argmin ...`, "move to s_start").
    /// Takes effect in the next [`compute`](Self::compute); `km` is updated lazily when
    /// the next change arrives, as in the paper.
    pub fn move_start(&mut self, cell: Cell) {
        self.start = cell;
    }

    /// Sets one cell's obstacle flag and repairs `rhs` of every cell whose outgoing edge
    /// costs changed (the paper's "for all directed edges (u, v) with changed costs").
    /// Returns whether the cell changed. Call [`compute`](Self::compute) for the new path.
    pub fn set_obstacle(&mut self, cell: Cell, on: bool) -> bool {
        self.apply_changes(&[(cell, on)]) > 0
    }

    /// Copies the obstacle flags of `changed` from `new_world` (same grid) into the
    /// planner's world and repairs the search as [`set_obstacle`](Self::set_obstacle)
    /// does, in one batch. Returns how many cells actually changed. Call
    /// [`compute`](Self::compute) for the new path.
    pub fn update_cells(&mut self, changed: &[Cell], new_world: &World) -> usize {
        let changes: Vec<(Cell, bool)> = changed
            .iter()
            .filter(|c| self.world.grid.contains(**c))
            .map(|c| (*c, new_world.is_obstacle(*c)))
            .collect();
        self.apply_changes(&changes)
    }

    /// Sets several cells' obstacle flags in one batch (see
    /// [`set_obstacle`](Self::set_obstacle)); returns how many changed.
    pub fn set_obstacles(&mut self, changes: &[(Cell, bool)]) -> usize {
        self.apply_changes(changes)
    }

    /// Replans (the paper's `ComputeShortestPath()`) and returns the shortest path from
    /// the current start to the goal, or `None` when the goal cannot be reached (or start
    /// or goal is off the grid or an obstacle). `expanded` counts the nodes expanded by
    /// this call only, which is what makes D* Lite cheap: a replan after a local change
    /// expands a small fraction of what a fresh A* would.
    pub fn compute(&mut self) -> Option<GridPath> {
        let grid = &self.world.grid;
        if !grid.contains(self.start) || !grid.contains(self.goal) {
            return None;
        }
        let si = grid.index(self.start);
        let expanded = self.compute_shortest_path(si);
        self.expanded_total += expanded;
        // The optimized version stops with rhs(start), not necessarily g(start), equal to
        // the start's distance (its loop condition is `rhs(s_start) > g(s_start)`).
        if !self.rhs[si].is_finite() || self.world.is_obstacle(self.start) {
            return None;
        }
        self.extract_path(expanded)
    }

    // ---- internals -------------------------------------------------------------

    fn h(&self, a: Cell, b: Cell) -> f64 {
        open_distance(self.world.connectivity, self.world.grid.resolution, a, b)
    }

    fn calculate_key(&self, i: usize) -> Key {
        let m = self.g[i].min(self.rhs[i]);
        if !m.is_finite() {
            return Key(i64::MAX, INF);
        }
        let s = self.world.grid.cell(i);
        let k1 = (m + self.h(self.start, s) + self.km) / (KEY_QUANTUM * self.world.grid.resolution);
        Key(k1.round() as i64, m)
    }

    fn push(&mut self, i: usize, k: Key) {
        self.key[i] = k;
        self.queued[i] = true;
        self.heap.push(Entry {
            key: k,
            node: i as u32,
        });
    }

    fn remove(&mut self, i: usize) {
        self.queued[i] = false; // the heap entry goes stale
    }

    /// Drops stale entries and returns the live top.
    fn top(&mut self) -> Option<Entry> {
        while let Some(e) = self.heap.peek() {
            let i = e.node as usize;
            if self.queued[i] && self.key[i] == e.key {
                return Some(*e);
            }
            self.heap.pop();
        }
        None
    }

    fn update_vertex(&mut self, i: usize) {
        let inconsistent = self.g[i] != self.rhs[i];
        if inconsistent {
            let k = self.calculate_key(i);
            if !(self.queued[i] && self.key[i] == k) {
                self.push(i, k);
            }
        } else if self.queued[i] {
            self.remove(i);
        }
    }

    /// Cost of the directed move `u -> u + o`, `inf` when blocked.
    fn cost(world: &World, u: Cell, o: [i32; 3]) -> f64 {
        let v = u.offset(o);
        if world.is_free(u) && world.is_free(v) && world.corner_free(u, o) {
            Connectivity::step_length(o, world.grid.resolution)
        } else {
            INF
        }
    }

    /// `min over successors s' of c(u, s') + g(s')`.
    fn best_successor(&self, u: Cell) -> f64 {
        let mut best = INF;
        for o in self.world.connectivity.offsets() {
            let c = Self::cost(&self.world, u, *o);
            if c.is_finite() {
                let v = self.world.grid.index(u.offset(*o));
                best = best.min(c + self.g[v]);
            }
        }
        best
    }

    fn compute_shortest_path(&mut self, si: usize) -> usize {
        let offsets = self.world.connectivity.offsets();
        let mut expanded = 0usize;
        while let Some(top) = self.top() {
            let k_start = self.calculate_key(si);
            if !(top.key < k_start || self.rhs[si] > self.g[si]) {
                break;
            }
            let ui = top.node as usize;
            let k_old = top.key;
            let k_new = self.calculate_key(ui);
            let u = self.world.grid.cell(ui);
            if k_old < k_new {
                self.push(ui, k_new);
            } else if self.g[ui] > self.rhs[ui] {
                expanded += 1;
                self.g[ui] = self.rhs[ui];
                self.remove(ui);
                let gu = self.g[ui];
                // Predecessors s of u: s + o == u.
                for o in offsets {
                    let s = Cell::new(u.x - o[0], u.y - o[1], u.z - o[2]);
                    if !self.world.grid.contains(s) || s == self.goal {
                        continue;
                    }
                    let c = Self::cost(&self.world, s, *o);
                    if c.is_finite() {
                        let sidx = self.world.grid.index(s);
                        if c + gu < self.rhs[sidx] {
                            self.rhs[sidx] = c + gu;
                            self.update_vertex(sidx);
                        }
                    }
                }
            } else {
                expanded += 1;
                let g_old = self.g[ui];
                self.g[ui] = INF;
                for o in offsets {
                    let s = Cell::new(u.x - o[0], u.y - o[1], u.z - o[2]);
                    if !self.world.grid.contains(s) || s == self.goal {
                        continue;
                    }
                    let c = Self::cost(&self.world, s, *o);
                    let sidx = self.world.grid.index(s);
                    if c.is_finite() && self.rhs[sidx] == c + g_old {
                        self.rhs[sidx] = self.best_successor(s);
                        self.update_vertex(sidx);
                    }
                }
                if u != self.goal && self.rhs[ui] == g_old {
                    self.rhs[ui] = self.best_successor(u);
                }
                self.update_vertex(ui);
            }
        }
        expanded
    }

    fn apply_changes(&mut self, changes: &[(Cell, bool)]) -> usize {
        let grid = self.world.grid.clone();
        let changes: Vec<(Cell, bool)> = changes
            .iter()
            .copied()
            .filter(|(c, on)| grid.contains(*c) && self.world.is_obstacle(*c) != *on)
            .collect();
        if changes.is_empty() {
            return 0;
        }
        // Paper: km = km + h(s_last, s_start); s_last = s_start.
        self.km += self.h(self.last, self.start);
        self.last = self.start;

        // Every edge whose cost can change starts within Chebyshev distance 1 of a changed
        // cell (its target, or a corner it passes). Record those edges' old costs.
        let mut sources: Vec<Cell> = Vec::new();
        for (c, _) in &changes {
            for dz in -1..=1 {
                for dy in -1..=1 {
                    for dx in -1..=1 {
                        let s = c.offset([dx, dy, dz]);
                        if grid.contains(s) {
                            sources.push(s);
                        }
                    }
                }
            }
        }
        sources.sort();
        sources.dedup();
        let offsets = self.world.connectivity.offsets();
        let old: Vec<f64> = sources
            .iter()
            .flat_map(|s| offsets.iter().map(|o| Self::cost(&self.world, *s, *o)))
            .collect();
        for (c, on) in &changes {
            self.world.set_obstacle(*c, *on);
        }
        for (si, s) in sources.iter().enumerate() {
            if *s == self.goal {
                continue;
            }
            let ui = grid.index(*s);
            let mut touched = false;
            for (oi, o) in offsets.iter().enumerate() {
                let c_old = old[si * offsets.len() + oi];
                let c_new = Self::cost(&self.world, *s, *o);
                if c_old == c_new {
                    continue;
                }
                let v = s.offset(*o);
                let gv = if grid.contains(v) {
                    self.g[grid.index(v)]
                } else {
                    INF
                };
                if c_old > c_new {
                    if c_new + gv < self.rhs[ui] {
                        self.rhs[ui] = c_new + gv;
                        touched = true;
                    }
                } else if self.rhs[ui] == c_old + gv {
                    self.rhs[ui] = self.best_successor(*s);
                    touched = true;
                }
            }
            if touched {
                self.update_vertex(ui);
            }
        }
        changes.len()
    }

    fn extract_path(&self, expanded: usize) -> Option<GridPath> {
        let grid = &self.world.grid;
        let mut cells = vec![self.start];
        let mut length = 0.0;
        let mut u = self.start;
        // g strictly decreases along the path, so it cannot be longer than the grid.
        for _ in 0..grid.len() {
            if u == self.goal {
                return Some(GridPath {
                    cells,
                    length,
                    expanded,
                });
            }
            let mut best: Option<(f64, f64, Cell)> = None;
            for o in self.world.connectivity.offsets() {
                let c = Self::cost(&self.world, u, *o);
                if !c.is_finite() {
                    continue;
                }
                let v = u.offset(*o);
                let total = c + self.g[grid.index(v)];
                if total.is_finite() && best.is_none_or(|(b, _, _)| total < b) {
                    best = Some((total, c, v));
                }
            }
            let (_, c, v) = best?;
            length += c;
            cells.push(v);
            u = v;
        }
        None
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::astar::astar;
    use crate::world::{Grid, Point};

    fn world2(nx: usize, ny: usize, conn: Connectivity) -> World {
        let mut w = World::new(
            Grid::cells2(nx, ny),
            Point::new(0.5, 0.5, 0.0),
            Point::new(nx as f64 - 0.5, ny as f64 - 0.5, 0.0),
        );
        w.connectivity = conn;
        w
    }

    #[test]
    fn first_plan_equals_astar() {
        let mut w = world2(12, 9, Connectivity::Eight);
        for y in 0..7 {
            w.set_obstacle(Cell::new2(5, y), true);
        }
        let (s, g) = (Cell::new2(0, 0), Cell::new2(11, 0));
        let mut d = DStarLite::new(w.clone(), s, g);
        let p = d.compute().unwrap();
        let a = astar(&w, s, g).unwrap();
        assert!((p.length - a.length).abs() < 1e-9);
        assert_eq!(p.cells[0], s);
        assert_eq!(*p.cells.last().unwrap(), g);
        assert!(p.expanded > 0);
        // A second compute with nothing changed expands nothing.
        let again = d.compute().unwrap();
        assert_eq!(again.expanded, 0);
        assert!((again.length - a.length).abs() < 1e-9);
    }

    #[test]
    fn replans_after_blocking_and_unblocking() {
        let w = world2(10, 10, Connectivity::Four);
        let (s, g) = (Cell::new2(0, 0), Cell::new2(9, 0));
        let mut d = DStarLite::new(w.clone(), s, g);
        assert_eq!(d.compute().unwrap().length, 9.0);
        // Wall x = 5, y = 0..=3: detour over y = 4 adds 8 m.
        for y in 0..4 {
            assert!(d.set_obstacle(Cell::new2(5, y), true));
        }
        assert!(!d.set_obstacle(Cell::new2(5, 0), true)); // no change
        let p = d.compute().unwrap();
        assert_eq!(p.length, 17.0);
        assert!(p.cells.iter().all(|c| d.world().is_free(*c)));
        // Block completely, then reopen one gap.
        let mut w2 = d.world().clone();
        let wall: Vec<Cell> = (4..10).map(|y| Cell::new2(5, y)).collect();
        for c in &wall {
            w2.set_obstacle(*c, true);
        }
        assert_eq!(d.update_cells(&wall, &w2), 6);
        assert_eq!(d.compute(), None);
        assert!(d.set_obstacle(Cell::new2(5, 9), false));
        let p = d.compute().unwrap();
        assert_eq!(p.length, 9.0 + 18.0);
        assert_eq!(d.world().obstacle_count(), 9);
    }

    #[test]
    fn moving_start_then_change_matches_astar_and_saves_work() {
        let mut w = world2(40, 40, Connectivity::Eight);
        for x in 5..35 {
            w.set_obstacle(Cell::new2(x, 20), true);
        }
        let (s, g) = (Cell::new2(2, 2), Cell::new2(37, 37));
        let mut d = DStarLite::new(w.clone(), s, g);
        let first = d.compute().unwrap();
        // Walk 6 steps along the path, then an obstacle appears on it.
        let here = first.cells[6];
        d.move_start(here);
        let block = first.cells[first.cells.len() / 2];
        d.set_obstacle(block, true);
        w.set_obstacle(block, true);
        let p = d.compute().unwrap();
        let a = astar(&w, here, g).unwrap();
        assert!(
            (p.length - a.length).abs() < 1e-9,
            "{} vs {}",
            p.length,
            a.length
        );
        assert!(!p.cells.contains(&block));
        assert!(
            p.expanded < first.expanded,
            "{} vs {}",
            p.expanded,
            first.expanded
        );
        assert_eq!(d.expanded_total(), first.expanded + p.expanded);
    }

    #[test]
    fn blocked_start_or_goal() {
        let w = world2(5, 5, Connectivity::Four);
        let mut d = DStarLite::new(w, Cell::new2(0, 0), Cell::new2(4, 4));
        assert_eq!(d.compute().unwrap().length, 8.0);
        d.set_obstacle(Cell::new2(4, 4), true);
        assert_eq!(d.compute(), None);
        d.set_obstacle(Cell::new2(4, 4), false);
        assert_eq!(d.compute().unwrap().length, 8.0);
        d.move_start(Cell::new2(9, 9));
        assert_eq!(d.compute(), None);
        d.move_start(Cell::new2(4, 4));
        assert_eq!(d.compute().unwrap().length, 0.0);
    }

    #[test]
    fn three_d_twenty_six_replans_like_astar() {
        let mut w = World::new(
            Grid::cells3(8, 8, 8),
            Point::new(0.5, 0.5, 0.5),
            Point::new(7.5, 7.5, 7.5),
        );
        w.connectivity = Connectivity::TwentySix;
        let (s, g) = (Cell::new(0, 0, 0), Cell::new(7, 7, 7));
        let mut d = DStarLite::new(w.clone(), s, g);
        d.compute().unwrap();
        for (i, c) in [(3, 3, 3), (4, 4, 4), (2, 2, 2), (5, 5, 5), (3, 4, 3)]
            .into_iter()
            .enumerate()
        {
            let c = Cell::new(c.0, c.1, c.2);
            d.set_obstacle(c, true);
            w.set_obstacle(c, true);
            let p = d.compute().unwrap();
            let a = astar(&w, s, g).unwrap();
            assert!((p.length - a.length).abs() < 1e-9, "change {i}");
        }
    }
}
