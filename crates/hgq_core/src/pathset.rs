//! The set of K diverse paths (paper steps 6 and 9): each path stored as samples
//! (cell centres in metres, from the start to the goal), so the vehicle can switch
//! to another one without computing anything new when an obstacle appears (step 8).
//!
//! # How the K paths are drawn ([`draw_paths`])
//!
//! Path 1 is the greedy policy (eq. 9) of the learned Q. Path k+1 is the greedy
//! policy after relearning (warm start from the previous Q) with every cell used by
//! the paths so far made "longer": entering a cell used by `n` drawn paths is
//! discounted by `gamma^(len * (1 + diversity_penalty * n))` instead of
//! `gamma^len` (see [`crate::gaussian`]). Q is `R * gamma^(path cost)`, so this
//! is a penalised shortest path: each reused cell costs `diversity_penalty` extra
//! cells. With the default 0.5 a path shares a stretch of `m` cells with an earlier
//! one only when avoiding it costs more than `m / 2` extra cells; on open ground the
//! next path runs beside the previous ones at (almost) no extra length, around an
//! obstacle it takes the other side. The start and the goal cell are never
//! penalised (every path has them). The penalty is the weak negative term the
//! method suggests, but in the discount rather than as an additive Gaussian, so its
//! effect does not depend on how far the goal is (an additive term is compared with
//! values that shrink like gamma^distance).
//!
//! A drawn path that repeats a stored one is dropped, as is one longer than
//! `max_length_ratio` times the shortest stored path; its cells are penalised all
//! the same, so the next attempt differs. At most `3 * K` attempts are made.
//!
//! # Diversity ([`PathSet::diversity`])
//!
//! The distance between two paths is the symmetric mean distance
//! `(mean_{a in A} d(a, B) + mean_{b in B} d(b, A)) / 2`, `d(x, P)` the distance from
//! a sample to the nearest sample of `P`, in metres; the diversity of the set is the
//! mean over all pairs (0 with fewer than two paths).

use crate::front_vec::FrontVec;
use crate::params::HgqParams;
use crate::path_index::{JoinedPath, PathIndex};
use crate::world::{polyline_length, Cell, Grid, Point, World};
use serde::{Deserialize, Serialize};

/// One stored path (step 9).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CandidatePath {
    /// Unique within its set, never reused.
    pub id: usize,
    /// Cells from the start (or the point it was joined from) to the goal.
    pub cells: FrontVec<Cell>,
    /// The cells' centres, m.
    pub samples: FrontVec<Point>,
    /// Length of the polyline through the samples, m.
    pub length: f64,
}

impl CandidatePath {
    /// A path with the given id through `cells`.
    pub fn new(id: usize, grid: &Grid, cells: Vec<Cell>) -> CandidatePath {
        let samples: Vec<Point> = cells.iter().map(|c| grid.center(*c)).collect();
        let length = polyline_length(&samples);
        CandidatePath {
            id,
            cells: cells.into(),
            samples: samples.into(),
            length,
        }
    }

    /// Index of the sample nearest to `x`.
    pub fn nearest_sample(&self, x: &Point) -> usize {
        let mut best = (f64::INFINITY, 0);
        for (i, s) in self.samples.iter().enumerate() {
            let d = (s - x).norm_squared();
            if d < best.0 {
                best = (d, i);
            }
        }
        best.1
    }

    /// Smallest distance (m) from `x` to the samples from index `from` on.
    pub fn min_distance_from(&self, x: &Point, from: usize) -> f64 {
        self.samples
            .iter()
            .skip(from)
            .map(|s| (s - x).norm_squared())
            .fold(f64::INFINITY, f64::min)
            .sqrt()
    }
}

/// Symmetric mean distance between two paths (see the module documentation).
pub fn path_distance(a: &CandidatePath, b: &CandidatePath) -> f64 {
    fn one_way(a: &[Point], b: &[Point]) -> f64 {
        if a.is_empty() || b.is_empty() {
            return 0.0;
        }
        let s: f64 = a
            .iter()
            .map(|x| {
                b.iter()
                    .map(|y| (x - y).norm_squared())
                    .fold(f64::INFINITY, f64::min)
                    .sqrt()
            })
            .sum();
        s / a.len() as f64
    }
    0.5 * (one_way(&a.samples, &b.samples) + one_way(&b.samples, &a.samples))
}

/// The stored paths (steps 6, 9, 10), with their index for the switch
/// (`path_index`): every addition, deletion and rewrite goes through this
/// type, so the index always describes exactly the stored paths. The index is not
/// serialised; it is rebuilt when first needed.
#[derive(Debug, Default, Serialize, Deserialize)]
pub struct PathSet {
    paths: Vec<CandidatePath>,
    next_id: usize,
    #[serde(skip)]
    index: PathIndex,
    /// Paths deleted by [`PathSet::retire`], freed at the next insertion.
    #[serde(skip)]
    retired: Vec<CandidatePath>,
}

impl Clone for PathSet {
    /// A copy whose `retired` list has room for every stored path, so the first
    /// switch on a clone (step 8 deletes blocked paths) does not allocate it.
    fn clone(&self) -> Self {
        let mut retired = Vec::with_capacity(self.retired.len() + self.paths.len());
        retired.extend(self.retired.iter().cloned());
        PathSet {
            paths: self.paths.clone(),
            next_id: self.next_id,
            index: self.index.clone(),
            retired,
        }
    }
}

impl PartialEq for PathSet {
    /// The stored paths and the id counter (the index is derived from them).
    fn eq(&self, other: &Self) -> bool {
        self.paths == other.paths && self.next_id == other.next_id
    }
}

impl PathSet {
    /// An empty set.
    pub fn new() -> PathSet {
        PathSet::default()
    }
    /// Number of stored paths.
    pub fn len(&self) -> usize {
        self.paths.len()
    }
    pub fn is_empty(&self) -> bool {
        self.paths.is_empty()
    }
    /// The stored paths in the order they were added.
    pub fn paths(&self) -> &[CandidatePath] {
        &self.paths
    }
    /// The path with this id.
    pub fn get(&self, id: usize) -> Option<&CandidatePath> {
        self.paths.iter().find(|p| p.id == id)
    }
    /// The position of the path with this id in [`PathSet::paths`].
    pub(crate) fn position(&self, id: usize) -> Option<usize> {
        self.paths.iter().position(|p| p.id == id)
    }
    /// The shortest stored path.
    pub fn best(&self) -> Option<&CandidatePath> {
        self.paths
            .iter()
            .min_by(|a, b| a.length.total_cmp(&b.length))
    }
    /// Whether a stored path has exactly these cells.
    pub fn contains_cells(&self, cells: &[Cell]) -> bool {
        self.paths.iter().any(|p| p.cells.as_slice() == cells)
    }
    /// Builds the index for `grid` when it does not describe the stored paths
    /// (first use, another grid, or after deserialisation).
    pub(crate) fn ensure_index(&mut self, grid: &Grid) {
        if !self.index.is_built_for(grid, self.paths.len()) {
            self.index.rebuild(
                grid,
                self.paths
                    .iter()
                    .map(|p| (p.cells.as_slice(), p.samples.as_slice())),
            );
        }
    }
    /// The index of the stored paths, built for `grid` (see [`PathSet::ensure_index`]),
    /// with the paths in the order it numbers them.
    pub(crate) fn indexed(&mut self, grid: &Grid) -> (&PathIndex, &[CandidatePath]) {
        self.ensure_index(grid);
        (&self.index, &self.paths)
    }
    /// Stores a path through `cells`; returns its id.
    pub fn push(&mut self, grid: &Grid, cells: Vec<Cell>) -> usize {
        let id = self.next_id;
        self.next_id += 1;
        self.retired.clear();
        self.ensure_index(grid);
        let p = CandidatePath::new(id, grid, cells);
        self.index.insert_on(grid, &p.cells, &p.samples);
        self.paths.push(p);
        id
    }
    /// Deletes a path (step 8); returns it.
    pub fn remove(&mut self, id: usize) -> Option<CandidatePath> {
        let i = self.position(id)?;
        if self.index.is_built_for_len(self.paths.len()) {
            self.index.remove(i);
        }
        Some(self.paths.remove(i))
    }
    /// Deletes a path (step 8) the switch found blocked, keeping its memory until
    /// the next insertion (a relearned path, step 11) so the switch does not spend
    /// its time freeing it. Returns whether it was stored.
    pub(crate) fn retire(&mut self, id: usize) -> bool {
        match self.remove(id) {
            Some(p) => {
                self.retired.push(p);
                true
            }
            None => false,
        }
    }
    /// Step 8, the switch's join: the path `id` becomes `head` (from the vehicle's
    /// cell through free cells of `world` to its cell `i`) followed by its cells
    /// after `i`, loop-free. Returns `false` and changes nothing when that sequence
    /// would visit a cell twice (the caller cuts the loop and calls
    /// [`PathSet::replace`]).
    pub(crate) fn join(&mut self, world: &World, id: usize, i: usize, head: &[Cell]) -> bool {
        let Some(pos) = self.position(id) else {
            return false;
        };
        self.ensure_index(&world.grid);
        let p = &mut self.paths[pos];
        let path = JoinedPath {
            cells: &mut p.cells,
            samples: &mut p.samples,
            length: &mut p.length,
        };
        self.index.join(pos, world, path, i, head)
    }
    /// Replaces the cells of path `id` (same id, same place in the order).
    pub(crate) fn replace(&mut self, grid: &Grid, id: usize, cells: Vec<Cell>) {
        let Some(pos) = self.position(id) else { return };
        self.ensure_index(grid);
        let p = CandidatePath::new(id, grid, cells);
        self.index.replace(pos, &p.cells, &p.samples);
        self.paths[pos] = p;
    }
    /// Brings the index's obstacle samples up to date with the known map (`gen`: its
    /// generation, which changes whenever its occupancy does).
    pub(crate) fn sync_obstacles(&mut self, world: &World, gen: u64) {
        self.ensure_index(&world.grid);
        self.index.sync_obstacles(world, gen);
    }
    /// Records that `cells` just became obstacles of the known map (now at
    /// generation `gen`; cells that already were may be listed too); call
    /// [`PathSet::sync_obstacles`] before changing it.
    pub(crate) fn mark_obstacles(&mut self, cells: impl Iterator<Item = Cell>, gen: u64) {
        self.index.mark_obstacles(cells, gen);
    }
    /// Test support: the index describes exactly the stored paths (and, when its
    /// obstacle samples were synced with the known map `world` at generation `gen`,
    /// that map).
    #[cfg(test)]
    pub(crate) fn check_index(&self, world: Option<(&World, u64)>) -> Result<(), String> {
        self.index.check(
            world,
            self.paths
                .iter()
                .map(|p| (p.cells.as_slice(), p.samples.as_slice())),
        )
    }
    /// Deletes every path.
    pub fn clear(&mut self) {
        self.paths.clear();
        self.retired.clear();
        self.index.clear();
    }
    /// Mean pairwise [`path_distance`], m (0 with fewer than two paths).
    pub fn diversity(&self) -> f64 {
        let n = self.paths.len();
        if n < 2 {
            return 0.0;
        }
        let mut s = 0.0;
        for i in 0..n {
            for j in i + 1..n {
                s += path_distance(&self.paths[i], &self.paths[j]);
            }
        }
        s / (n * (n - 1) / 2) as f64
    }
}

/// What [`draw_paths`] did.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct DrawStats {
    /// Calls of the relearn-and-extract function.
    pub attempts: usize,
    /// Drawn paths dropped as repeats of stored ones.
    pub duplicates: usize,
    /// Drawn paths dropped as longer than `max_length_ratio` times the best.
    pub too_long: usize,
}

/// Steps 6 and 9: draws up to `p.paths` diverse paths into `set` (see the module
/// documentation). `draw(penalty)` relearns with `penalty[i]` = number of drawn paths
/// using grid cell `i` (warm start) and returns the greedy path's cells from the
/// start to the goal, or `None` when there is none. Stops at `p.paths` stored paths,
/// after `3 * p.paths` attempts, or when `draw` returns `None`.
pub fn draw_paths(
    grid: &Grid,
    set: &mut PathSet,
    p: &HgqParams,
    mut draw: impl FnMut(&[u16]) -> Option<Vec<Cell>>,
) -> DrawStats {
    let mut pen = vec![0u16; grid.len()];
    let mut st = DrawStats::default();
    let target = set.len() + p.paths;
    while set.len() < target && st.attempts < 3 * p.paths {
        st.attempts += 1;
        let Some(cells) = draw(&pen) else { break };
        if cells.len() > 2 {
            for c in &cells[1..cells.len() - 1] {
                let i = grid.index(*c);
                pen[i] = pen[i].saturating_add(1);
            }
        }
        if set.contains_cells(&cells) {
            st.duplicates += 1;
            continue;
        }
        let cand = CandidatePath::new(0, grid, cells);
        if let Some(b) = set.best() {
            if cand.length > p.max_length_ratio * b.length + 1e-9 {
                st.too_long += 1;
                continue;
            }
        }
        set.push(grid, cand.cells.into());
    }
    st
}

#[cfg(test)]
mod tests {
    use super::*;

    fn line(y: i32, n: i32) -> Vec<Cell> {
        (0..n).map(|x| Cell::new2(x, y)).collect()
    }

    #[test]
    fn distances_and_diversity() {
        let g = Grid::cells2(10, 10);
        let mut s = PathSet::new();
        assert_eq!(s.diversity(), 0.0);
        let a = s.push(&g, line(0, 5));
        let b = s.push(&g, line(2, 5));
        assert_eq!((a, b), (0, 1));
        assert!((s.get(a).unwrap().length - 4.0).abs() < 1e-12);
        assert!((s.diversity() - 2.0).abs() < 1e-12);
        assert_eq!(path_distance(s.get(a).unwrap(), s.get(a).unwrap()), 0.0);
        s.push(&g, line(3, 5));
        // Pairs: 2, 3, 1.
        assert!((s.diversity() - 2.0).abs() < 1e-12);
        assert!(s.contains_cells(&line(2, 5)));
        assert!(s.remove(b).is_some());
        assert!(s.get(b).is_none());
        // Ids are never reused.
        assert_eq!(s.push(&g, line(5, 5)), 3);
        let p = s.get(0).unwrap();
        assert_eq!(p.nearest_sample(&Point::new(3.4, 0.2, 0.0)), 3);
        assert!(
            (p.min_distance_from(&Point::new(0.5, 2.5, 0.0), 2) - (4.0f64 + 4.0).sqrt()).abs()
                < 1e-12
        );
    }

    #[test]
    fn draw_drops_repeats_and_long_paths() {
        let g = Grid::cells2(10, 10);
        let p = HgqParams {
            paths: 3,
            max_length_ratio: 1.5,
            ..Default::default()
        };
        let mut set = PathSet::new();
        let mut calls = 0;
        let st = draw_paths(&g, &mut set, &p, |pen| {
            calls += 1;
            match calls {
                1 => Some(line(0, 5)),
                2 => {
                    // The first path's inner cells are penalised, not its ends.
                    assert_eq!(pen[g.index(Cell::new2(2, 0))], 1);
                    assert_eq!(pen[g.index(Cell::new2(0, 0))], 0);
                    Some(line(0, 5))
                }
                3 => Some(line(1, 9)),
                4 => Some(line(2, 5)),
                _ => None,
            }
        });
        assert_eq!(set.len(), 2);
        assert_eq!(st.attempts, 5);
        assert_eq!((st.duplicates, st.too_long), (1, 1));
        assert!(set.diversity() > 0.0);
    }

    /// The index against brute force over random sequences of insertions,
    /// deletions, joins, rewrites and new obstacles, with paths long enough for
    /// several chunk and super-chunk boxes, loops and ties.
    mod index_props {
        use super::*;
        use crate::world::World;
        use proptest::prelude::*;

        #[derive(Debug, Clone)]
        enum Op {
            Push(u32, Vec<u8>, bool),
            Remove(usize),
            Join(usize, f64, Vec<u8>),
            Replace(usize, u32, Vec<u8>, bool),
            Obstacles(Vec<u32>),
            ClearObstacles,
            Query([f64; 3], [u8; 3], f64, usize, f64),
        }

        fn op() -> impl Strategy<Value = Op> {
            let walk = || prop::collection::vec(any::<u8>(), 0..300);
            prop_oneof![
                3 => (any::<u32>(), walk(), any::<bool>()).prop_map(|(a, w, s)| Op::Push(a, w, s)),
                1 => any::<usize>().prop_map(Op::Remove),
                3 => (any::<usize>(), 0.0f64..1.0, prop::collection::vec(any::<u8>(), 0..12))
                    .prop_map(|(k, at, w)| Op::Join(k, at, w)),
                1 => (any::<usize>(), any::<u32>(), walk(), any::<bool>())
                    .prop_map(|(k, a, w, s)| Op::Replace(k, a, w, s)),
                1 => prop::collection::vec(any::<u32>(), 1..8).prop_map(Op::Obstacles),
                1 => Just(Op::ClearObstacles),
                4 => (
                    (0.0f64..1.0, 0.0f64..1.0, 0.0f64..1.0),
                    (0u8..4, 0u8..4, 0u8..4),
                    0.0f64..3.0,
                    any::<usize>(),
                    -1.0f64..30.0
                )
                    .prop_map(|(x, f, r, i, fl)| Op::Query([x.0, x.1, x.2], [f.0, f.1, f.2], r, i, fl)),
            ]
        }

        fn grid_of(three: bool, res: f64) -> Grid {
            if three {
                Grid::new(3, &[10.0 * res, 9.0 * res, 8.0 * res], res).unwrap()
            } else {
                Grid::new(2, &[40.0 * res, 35.0 * res], res).unwrap()
            }
        }

        /// A random walk of neighbour moves from cell `a` (flat index), staying on the
        /// grid; loops cut when `simple`.
        fn walk(g: &Grid, a: u32, moves: &[u8], simple: bool) -> Vec<Cell> {
            let mut c = g.cell(a as usize % g.len());
            let mut out = vec![c];
            for m in moves {
                let m = *m as i32 % 27;
                let o = [
                    m % 3 - 1,
                    (m / 3) % 3 - 1,
                    if g.dims == 3 { m / 9 - 1 } else { 0 },
                ];
                let n = c.offset(o);
                if n != c && g.contains(n) {
                    c = n;
                    out.push(c);
                }
            }
            if simple {
                cut(out)
            } else {
                out
            }
        }

        fn cut(cells: Vec<Cell>) -> Vec<Cell> {
            let mut out: Vec<Cell> = Vec::new();
            for c in cells {
                if let Some(k) = out.iter().position(|x| *x == c) {
                    out.truncate(k + 1);
                } else {
                    out.push(c);
                }
            }
            out
        }

        fn check_queries(
            set: &mut PathSet,
            world: &World,
            x: &Point,
            r: f64,
            i: usize,
            floor: f64,
        ) -> Result<(), TestCaseError> {
            let g = world.grid.clone();
            let (index, paths) = set.indexed(&g);
            let ocs: Vec<Cell> = g.cell_of(x).into_iter().collect();
            let mut last = vec![Some(7usize); paths.len()];
            index.last_near(x, r * r, &ocs, |p| paths[p].samples.as_slice(), &mut last);
            for (pos, p) in paths.iter().enumerate() {
                let n = p.samples.len();
                // Nearest sample, the first of equal distances.
                let mut best = (f64::INFINITY, 0usize);
                for (j, s) in p.samples.iter().enumerate() {
                    let d = (s - x).norm_squared();
                    if d < best.0 {
                        best = (d, j);
                    }
                }
                prop_assert_eq!(index.nearest(pos, &p.samples, x), best.1);
                prop_assert_eq!(p.nearest_sample(x), best.1);
                let j = i % n;
                prop_assert_eq!(index.ahead(pos, &p.samples, x, j), best.1 <= j);
                let min_after = p.samples[j + 1..]
                    .iter()
                    .map(|s| (s - x).norm_squared())
                    .fold(f64::INFINITY, f64::min);
                prop_assert_eq!(
                    index.min_d2_after(pos, &p.samples, x, j, f64::NEG_INFINITY),
                    min_after
                );
                let fl = floor * floor;
                prop_assert_eq!(
                    index.any_nearer_after(pos, &p.samples, x, j, fl),
                    min_after < fl
                );
                let got = index.min_d2_after(pos, &p.samples, x, j, fl);
                if min_after < fl {
                    prop_assert!(got < fl, "{} {} {}", got, fl, min_after);
                } else {
                    prop_assert_eq!(got, min_after);
                }
                let near = (0..n).rev().find(|k| {
                    (p.samples[*k] - x).norm_squared() <= r * r || ocs.contains(&p.cells[*k])
                });
                prop_assert_eq!(last[pos], near);
                let ahead = p.cells[j + 1..].iter().any(|c| world.is_obstacle(*c));
                prop_assert_eq!(index.obstacle_after(pos, j), ahead);
                let mut rest = 0.0;
                let step = [
                    0.0,
                    g.resolution,
                    2f64.sqrt() * g.resolution,
                    3f64.sqrt() * g.resolution,
                ];
                for k in (j..n - 1).rev() {
                    let (a, b) = (p.cells[k], p.cells[k + 1]);
                    rest += step[usize::from(a.x != b.x)
                        + usize::from(a.y != b.y)
                        + usize::from(a.z != b.z)];
                }
                prop_assert_eq!(index.rest(pos, j), rest);
            }
            if let Some(c) = g.cell_of(x) {
                let mut got = Vec::new();
                index.for_each_in(g.index(c), |p, k| got.push((p, k)));
                got.sort();
                let mut want = Vec::new();
                for (pos, p) in paths.iter().enumerate() {
                    for (k, pc) in p.cells.iter().enumerate() {
                        if *pc == c {
                            want.push((pos, k));
                        }
                    }
                }
                prop_assert_eq!(got, want);
            }
            Ok(())
        }

        proptest! {
            #![proptest_config(ProptestConfig::with_cases(64))]

            #[test]
            fn index_matches_brute_force(
                three in any::<bool>(),
                res in prop::sample::select(vec![1.0, 0.5, 0.3]),
                ops in prop::collection::vec(op(), 1..40),
            ) {
                let g = grid_of(three, res);
                let mut world = World::new(g.clone(), Point::zeros(), Point::zeros());
                let mut gen = 1u64;
                let mut set = PathSet::new();
                for op in ops {
                    match op {
                        Op::Push(a, w, simple) => {
                            set.push(&g, walk(&g, a, &w, simple));
                        }
                        Op::Remove(k) => {
                            if !set.is_empty() {
                                let id = set.paths()[k % set.len()].id;
                                prop_assert!(set.remove(id).is_some());
                            }
                        }
                        Op::Join(k, at, w) => {
                            if set.is_empty() {
                                continue;
                            }
                            let p = set.paths()[k % set.len()].clone();
                            let i = ((at * p.cells.len() as f64) as usize).min(p.cells.len() - 1);
                            if world.is_obstacle(p.cells[i]) {
                                continue;
                            }
                            // A self-avoiding walk over free cells ending in cells[i].
                            let mut head = vec![p.cells[i]];
                            for m in &w {
                                let m = *m as i32 % 27;
                                let o = [m % 3 - 1, (m / 3) % 3 - 1, if three { m / 9 - 1 } else { 0 }];
                                let n = head.last().unwrap().offset(o);
                                if world.is_free(n) && !head.contains(&n) {
                                    head.push(n);
                                }
                            }
                            head.reverse();
                            let mut want = head.clone();
                            want.extend_from_slice(&p.cells[i + 1..]);
                            let want = cut(want);
                            set.sync_obstacles(&world, gen);
                            if !set.join(&world, p.id, i, &head) {
                                set.replace(&g, p.id, want.clone());
                            }
                            let q = set.get(p.id).unwrap();
                            prop_assert_eq!(&q.cells, &want);
                            prop_assert_eq!(q, &CandidatePath::new(p.id, &g, want));
                        }
                        Op::Replace(k, a, w, simple) => {
                            if !set.is_empty() {
                                let id = set.paths()[k % set.len()].id;
                                set.replace(&g, id, walk(&g, a, &w, simple));
                            }
                        }
                        Op::Obstacles(cs) => {
                            set.sync_obstacles(&world, gen);
                            let cells: Vec<Cell> =
                                cs.iter().map(|c| g.cell(*c as usize % g.len())).collect();
                            for c in &cells {
                                if world.set_obstacle(*c, true) {
                                    gen += 1;
                                }
                            }
                            set.mark_obstacles(cells.into_iter(), gen);
                        }
                        Op::ClearObstacles => {
                            world = World::new(g.clone(), Point::zeros(), Point::zeros());
                            gen += 1;
                        }
                        Op::Query(x, f, r, i, floor) => {
                            // Cell centres, faces and corners give ties.
                            let p = Point::new(
                                ((x[0] * g.shape[0] as f64).floor() + f[0] as f64 * 0.25) * res,
                                ((x[1] * g.shape[1] as f64).floor() + f[1] as f64 * 0.25) * res,
                                if three {
                                    ((x[2] * g.shape[2] as f64).floor() + f[2] as f64 * 0.25) * res
                                } else {
                                    0.0
                                },
                            );
                            set.sync_obstacles(&world, gen);
                            check_queries(&mut set, &world, &p, r * res, i, floor * res)?;
                        }
                    }
                    let ok = set.check_index(Some((&world, gen)));
                    prop_assert!(ok.is_ok(), "{:?}", ok);
                }
            }
        }
    }
}
