//! Generic search on the known grid, shared by the HGQ pipeline, the clearance
//! geometry and the baselines: reachability (the "goal cannot be reached on the
//! known map" test of paper step 3 and of every replan), the breadth-first window
//! search the switch joins a stored path with (paper step 9), loop cutting of cell
//! sequences, the open-space distance (the A* heuristic and the sub-goal bootstrap's
//! `h`), and the open-list entry of the best-first searches (A*, D* Lite).
//!
//! Nothing here knows about Gaussians, blocks or stored paths.

use crate::world::{corner_offsets, Cell, Connectivity, Grid, World};
use std::cmp::Ordering;
use std::collections::VecDeque;

/// Reachability on the known map (a flood fill on the occupancy array).
///
/// Every action set contains all axis moves, and a diagonal move is allowed only
/// when every cell it passes beside is free ([`World::corner_free`]), so it can be
/// replaced by axis moves through free cells: the reachable set is that of the axis
/// moves, which is what this fills (flat indices, no per-move corner checks).
/// `TwentySix` keeps its move-by-move search (it is the same set; cross-checked in
/// the tests).
pub fn reachable(world: &World, from: Cell, to: Cell) -> bool {
    let g = &world.grid;
    if !g.contains(to) || world.is_obstacle(to) || !g.contains(from) {
        return false;
    }
    if from == to {
        return true;
    }
    if world.connectivity == Connectivity::TwentySix {
        return reachable_by_moves(world, from, to);
    }
    let occ = world.occupancy();
    let [nx, ny, nz] = g.shape;
    let plane = nx * ny;
    let t = g.index(to);
    let mut seen = vec![false; g.len()];
    let mut stack: Vec<u32> = Vec::with_capacity(1024);
    let s = g.index(from);
    seen[s] = true;
    stack.push(s as u32);
    while let Some(i) = stack.pop() {
        let i = i as usize;
        let x = i % nx;
        let y = (i / nx) % ny;
        let z = i / plane;
        let mut nb = [usize::MAX; 6];
        if x > 0 {
            nb[0] = i - 1;
        }
        if x + 1 < nx {
            nb[1] = i + 1;
        }
        if y > 0 {
            nb[2] = i - nx;
        }
        if y + 1 < ny {
            nb[3] = i + nx;
        }
        if z > 0 {
            nb[4] = i - plane;
        }
        if z + 1 < nz {
            nb[5] = i + plane;
        }
        for n in nb {
            if n != usize::MAX && !seen[n] && !occ[n] {
                if n == t {
                    return true;
                }
                seen[n] = true;
                stack.push(n as u32);
            }
        }
    }
    false
}

/// Breadth-first reachability over the world's own moves.
fn reachable_by_moves(world: &World, from: Cell, to: Cell) -> bool {
    let g = &world.grid;
    let mut seen = vec![false; g.len()];
    let mut q = VecDeque::new();
    seen[g.index(from)] = true;
    q.push_back(from);
    while let Some(c) = q.pop_front() {
        for (n, _) in world.free_neighbours(c) {
            let i = g.index(n);
            if !seen[i] {
                if n == to {
                    return true;
                }
                seen[i] = true;
                q.push_back(n);
            }
        }
    }
    false
}

/// Removes loops from a cell sequence (a cell seen again cuts what lies between).
/// `pos` is a scratch array of `u32::MAX` per grid cell (grown on first use), left
/// as it was found, so no grid-sized array is allocated per call.
pub(crate) fn cut_loops(grid: &Grid, cells: Vec<Cell>, pos: &mut Vec<u32>) -> Vec<Cell> {
    if pos.len() != grid.len() {
        *pos = vec![u32::MAX; grid.len()];
    }
    let mut out: Vec<Cell> = Vec::with_capacity(cells.len());
    for c in cells {
        let i = grid.index(c);
        if pos[i] != u32::MAX {
            let keep = pos[i] as usize + 1;
            for r in out.drain(keep..) {
                pos[grid.index(r)] = u32::MAX;
            }
        } else {
            pos[i] = out.len() as u32;
            out.push(c);
        }
    }
    for c in &out {
        pos[grid.index(*c)] = u32::MAX;
    }
    out
}

/// Breadth-first search in a window of `rad` cells around a cell (the short free
/// connection the switch uses to join a stored path, paper step 9).
#[derive(Debug, Clone)]
pub(crate) struct LocalBfs {
    lo: Cell,
    side: [i32; 3],
    /// Moves from the centre; [`UNREACHED`] for a free cell not reached, [`BLOCKED`]
    /// for an obstacle or a cell off the grid or outside the window.
    dist: Vec<u32>,
    parent: Vec<u32>,
    /// The reached cells in the order found, `(window index, flat grid index)`:
    /// the first `n_reached` of a vector as long as the window (so a clone keeps
    /// its room).
    reached: Vec<(u32, u32)>,
    n_reached: usize,
    /// Per window index, its offset from `lo` (for windows of side `coords_side`;
    /// computed when the window's shape changes, not per search).
    coords: Vec<[u16; 3]>,
    coords_side: [i32; 3],
}

impl LocalBfs {
    /// An empty search with its vectors sized for a window of `rad` cells on `grid`.
    pub(crate) fn sized(grid: &Grid, rad: i32) -> LocalBfs {
        let pz = if grid.dims == 3 { 2 * rad + 3 } else { 1 };
        let n = ((2 * rad + 3) * (2 * rad + 3) * pz) as usize;
        let mut b = LocalBfs {
            lo: Cell::new(0, 0, 0),
            side: [0; 3],
            dist: vec![BLOCKED; n],
            parent: vec![u32::MAX; n],
            reached: vec![(0, 0); n + 1],
            n_reached: 0,
            coords: Vec::new(),
            coords_side: [0; 3],
        };
        b.fill_coords([2 * rad + 3, 2 * rad + 3, pz]);
        b
    }

    /// Fills `coords` for a window of shape `side`, unless it already is.
    fn fill_coords(&mut self, side: [i32; 3]) {
        if self.coords_side == side || side.iter().any(|v| *v > i32::from(u16::MAX)) {
            return;
        }
        self.coords.clear();
        for z in 0..side[2] {
            for y in 0..side[1] {
                for x in 0..side[0] {
                    self.coords.push([x as u16, y as u16, z as u16]);
                }
            }
        }
        self.coords_side = side;
    }
}

const UNREACHED: u32 = u32::MAX;
const BLOCKED: u32 = u32::MAX - 1;

/// One move of the window search: the offset, window and grid index steps, and the
/// window steps to the axis-aligned cells a diagonal passes between.
#[derive(Clone, Copy)]
struct WinMove {
    o: [i32; 3],
    w: i32,
    g: i64,
    corners: [i32; 6],
    n_corners: usize,
}

impl LocalBfs {
    /// The search from `from` over the world's moves (each with its corner rule), in
    /// the order of [`World::free_neighbours`]: the window's occupancy is copied
    /// into `dist` with a border of one blocked cell (none across z in 2D), so a
    /// move never leaves the array and needs no bounds or grid checks. Reuses the
    /// vectors of the previous search.
    pub(crate) fn search(&mut self, world: &World, from: Cell, rad: i32) {
        let grid = &world.grid;
        let three = grid.dims == 3;
        let (rz, pz) = if three { (rad, 1) } else { (0, 0) };
        let lo = Cell::new(from.x - rad - 1, from.y - rad - 1, from.z - rz - pz);
        let side = [2 * rad + 3, 2 * rad + 3, 2 * (rz + pz) + 1];
        let n = (side[0] * side[1] * side[2]) as usize;
        let b = self;
        b.lo = lo;
        b.side = side;
        b.dist.clear();
        b.dist.resize(n, BLOCKED);
        b.parent.clear();
        b.parent.resize(n, u32::MAX);
        b.reached.resize((n + 1).max(b.reached.len()), (0, 0));
        b.fill_coords(side);
        let occ = world.occupancy();
        let [gx, gy, gz] = grid.shape.map(|v| v as i32);
        let (xa, xb) = ((-lo.x).max(1), (gx - lo.x).min(side[0] - 1));
        for z in pz..side[2] - pz {
            let cz = lo.z + z;
            if cz < 0 || cz >= gz {
                continue;
            }
            for y in 1..side[1] - 1 {
                let cy = lo.y + y;
                if cy < 0 || cy >= gy {
                    continue;
                }
                let row = gx as i64 * (cy as i64 + gy as i64 * cz as i64) + lo.x as i64;
                let w0 = (side[0] * (y + side[1] * z)) as usize;
                // Without a branch on the occupancy, so the rows' loads overlap.
                let src = &occ[(row + xa as i64) as usize..(row + xb as i64) as usize];
                let dst = &mut b.dist[w0 + xa as usize..w0 + xb as usize];
                for (d, o) in dst.iter_mut().zip(src) {
                    *d = UNREACHED - u32::from(*o);
                }
            }
        }
        let (sx, sxy) = (side[0], side[0] * side[1]);
        let (gsx, gsxy) = (gx as i64, gx as i64 * gy as i64);
        let offsets = world.connectivity.offsets();
        let mut moves = [WinMove {
            o: [0; 3],
            w: 0,
            g: 0,
            corners: [0; 6],
            n_corners: 0,
        }; 26];
        for (m, o) in moves.iter_mut().zip(offsets) {
            m.o = *o;
            m.w = o[0] + sx * o[1] + sxy * o[2];
            m.g = o[0] as i64 + gsx * o[1] as i64 + gsxy * o[2] as i64;
            // The cells the move passes beside (World::corner_free).
            for a in corner_offsets(*o) {
                m.corners[m.n_corners] = a[0] + sx * a[1] + sxy * a[2];
                m.n_corners += 1;
            }
        }
        let moves = &moves[..offsets.len()];
        let s = b.idx(from).expect("the window's centre");
        // The start counts as an obstacle for the corner rule when it is one.
        let s_blocked = world.is_obstacle(from);
        b.dist[s] = 0;
        b.reached[0] = (s as u32, grid.index(from) as u32);
        let len = if moves.iter().all(|m| m.n_corners == 0) {
            b.expand::<false>(moves, s, s_blocked)
        } else {
            b.expand::<true>(moves, s, s_blocked)
        };
        b.n_reached = len;
    }

    /// The breadth-first loop of [`LocalBfs::search`] from window index `s`
    /// (`DIAGONAL`: some moves have corner cells to check); returns the number of
    /// cells reached.
    fn expand<const DIAGONAL: bool>(
        &mut self,
        moves: &[WinMove],
        s: usize,
        s_blocked: bool,
    ) -> usize {
        let mut len = 1;
        let mut head = 0;
        while head < len {
            let (ci, gi) = self.reached[head];
            head += 1;
            let dc = self.dist[ci as usize] + 1;
            for m in moves {
                let ni = (ci as i32 + m.w) as usize;
                if self.dist[ni] != UNREACHED {
                    continue;
                }
                if DIAGONAL
                    && m.corners[..m.n_corners].iter().any(|d| {
                        let k = (ci as i32 + d) as usize;
                        self.dist[k] == BLOCKED || (k == s && s_blocked)
                    })
                {
                    continue;
                }
                self.dist[ni] = dc;
                self.parent[ni] = ci;
                self.reached[len] = (ni as u32, (gi as i64 + m.g) as u32);
                len += 1;
            }
        }
        len
    }

    /// The reached cells in the order found, `(window index, flat grid index)`.
    pub(crate) fn reached(&self) -> &[(u32, u32)] {
        &self.reached[..self.n_reached]
    }

    /// Moves from the window's centre to the reached window index `i`.
    pub(crate) fn moves(&self, i: usize) -> u32 {
        self.dist[i]
    }

    /// The window index the search came to `i` from (`None` for the centre).
    pub(crate) fn parent(&self, i: usize) -> Option<usize> {
        (self.parent[i] != u32::MAX).then_some(self.parent[i] as usize)
    }

    /// The cell of window index `i`, reached by the search.
    pub(crate) fn reached_cell(&self, i: usize) -> Cell {
        match self.coords.get(i) {
            Some(o) if self.coords_side == self.side => Cell::new(
                self.lo.x + i32::from(o[0]),
                self.lo.y + i32::from(o[1]),
                self.lo.z + i32::from(o[2]),
            ),
            _ => self.cell(i),
        }
    }

    /// The search as it was written first (cells, `free_neighbours`): the
    /// reference of [`LocalBfs::search`].
    #[cfg(test)]
    pub(crate) fn new_reference(world: &World, from: Cell, rad: i32) -> LocalBfs {
        let rz = if world.grid.dims == 3 { rad } else { 0 };
        let lo = Cell::new(from.x - rad, from.y - rad, from.z - rz);
        let side = [2 * rad + 1, 2 * rad + 1, 2 * rz + 1];
        let n = (side[0] * side[1] * side[2]) as usize;
        let mut b = LocalBfs {
            lo,
            side,
            dist: vec![u32::MAX; n],
            parent: vec![u32::MAX; n],
            reached: Vec::new(),
            n_reached: 0,
            coords: Vec::new(),
            coords_side: [0; 3],
        };
        let Some(s) = b.idx(from) else { return b };
        b.dist[s] = 0;
        let mut q = VecDeque::new();
        q.push_back(from);
        while let Some(c) = q.pop_front() {
            let dc = b.dist[b.idx(c).unwrap()];
            for (nb, _) in world.free_neighbours(c) {
                if let Some(i) = b.idx(nb) {
                    if b.dist[i] == u32::MAX {
                        b.dist[i] = dc + 1;
                        b.parent[i] = b.idx(c).unwrap() as u32;
                        q.push_back(nb);
                    }
                }
            }
        }
        b
    }
    /// The window index of `c`, `None` outside the window.
    pub(crate) fn idx(&self, c: Cell) -> Option<usize> {
        let x = c.x - self.lo.x;
        let y = c.y - self.lo.y;
        let z = c.z - self.lo.z;
        if x < 0 || y < 0 || z < 0 || x >= self.side[0] || y >= self.side[1] || z >= self.side[2] {
            return None;
        }
        Some((x + self.side[0] * (y + self.side[1] * z)) as usize)
    }
    fn cell(&self, i: usize) -> Cell {
        let i = i as i32;
        let x = i % self.side[0];
        let y = (i / self.side[0]) % self.side[1];
        let z = i / (self.side[0] * self.side[1]);
        Cell::new(self.lo.x + x, self.lo.y + y, self.lo.z + z)
    }
    /// Moves from the window's centre to `c`, if reached.
    #[cfg(test)]
    pub(crate) fn dist(&self, c: Cell) -> Option<f64> {
        let d = self.dist[self.idx(c)?];
        (d < BLOCKED).then_some(d as f64)
    }
    /// Number of cells from the window's centre to `c` (inclusive); `c` must be
    /// reached.
    pub(crate) fn path_len(&self, c: Cell) -> usize {
        self.dist[self.idx(c).unwrap()] as usize + 1
    }

    /// Writes the cells from the window's centre to `c` (inclusive, `c` reached)
    /// into `out`, of [`LocalBfs::path_len`] cells: [`LocalBfs::path_to`] without
    /// allocating.
    pub(crate) fn path_into(&self, c: Cell, out: &mut [Cell]) {
        let mut i = self.idx(c).unwrap();
        let mut k = out.len() - 1;
        out[k] = c;
        while self.parent[i] != u32::MAX {
            i = self.parent[i] as usize;
            k -= 1;
            out[k] = self.reached_cell(i);
        }
        debug_assert_eq!(k, 0);
    }

    /// Cells from the window's centre to `c` (inclusive); `c` must be reached.
    #[cfg(test)]
    pub(crate) fn path_to(&self, c: Cell) -> Vec<Cell> {
        let mut i = self.idx(c).unwrap();
        let mut out = Vec::with_capacity(self.dist[i].min(BLOCKED - 1) as usize + 1);
        out.push(c);
        while self.parent[i] != u32::MAX {
            i = self.parent[i] as usize;
            out.push(self.reached_cell(i));
        }
        out.reverse();
        out
    }
}

/// The open-space distance: the length in metres of the shortest path from `a` to
/// `b` under `conn` on the same grid without obstacles (with `resolution` 1, in
/// cells). It is A*'s admissible and consistent heuristic and the sub-goal
/// bootstrap's `h` (the planner's sub-goal legs).
///
/// - `Four`, `Six`: Manhattan distance.
/// - `Eight`: octile distance, `max + (sqrt 2 - 1) min` of the axis differences.
/// - `Paper10`: octile in the horizontal plane plus `|dz|` (the paper's 10 actions never
///   move vertically and horizontally at once).
/// - `TwentySix`: the 3D octile distance, `sqrt 3 d3 + sqrt 2 (d2 - d3) + (d1 - d2)` with
///   `d1 >= d2 >= d3`.
///
/// It is a metric (it satisfies the triangle inequality), which D* Lite's key modifier
/// `km` relies on.
pub fn open_distance(conn: Connectivity, resolution: f64, a: Cell, b: Cell) -> f64 {
    let dx = (a.x - b.x).unsigned_abs() as f64;
    let dy = (a.y - b.y).unsigned_abs() as f64;
    let dz = (a.z - b.z).unsigned_abs() as f64;
    let octile2 = |p: f64, q: f64| {
        let (hi, lo) = if p >= q { (p, q) } else { (q, p) };
        hi + (std::f64::consts::SQRT_2 - 1.0) * lo
    };
    let d = match conn {
        Connectivity::Four | Connectivity::Six => dx + dy + dz,
        Connectivity::Eight => octile2(dx, dy),
        Connectivity::Paper10 => octile2(dx, dy) + dz,
        Connectivity::TwentySix => {
            let mut v = [dx, dy, dz];
            v.sort_by(|p, q| q.total_cmp(p));
            let sqrt3 = 3f64.sqrt();
            sqrt3 * v[2] + std::f64::consts::SQRT_2 * (v[1] - v[2]) + (v[0] - v[1])
        }
    };
    d * resolution
}

/// An `f64` ordered by [`f64::total_cmp`], so that it can be (part of) an open-list key.
#[derive(Debug, Clone, Copy)]
pub struct TotalF64(pub f64);

impl PartialEq for TotalF64 {
    fn eq(&self, other: &Self) -> bool {
        self.cmp(other) == Ordering::Equal
    }
}
impl Eq for TotalF64 {}
impl PartialOrd for TotalF64 {
    fn partial_cmp(&self, other: &Self) -> Option<Ordering> {
        Some(self.cmp(other))
    }
}
impl Ord for TotalF64 {
    fn cmp(&self, other: &Self) -> Ordering {
        self.0.total_cmp(&other.0)
    }
}

/// An entry of a best-first search's open list on a [`std::collections::BinaryHeap`]
/// (a max-heap, so the order is inverted here): the smallest `key` pops first and,
/// among equal keys, the smallest `node` (a flat cell index). The searches drop stale
/// entries when they pop them (lazy deletion).
#[derive(Debug, Clone, Copy)]
pub struct OpenEntry<K> {
    pub key: K,
    pub node: u32,
}

impl<K: Ord> PartialEq for OpenEntry<K> {
    fn eq(&self, other: &Self) -> bool {
        self.cmp(other) == Ordering::Equal
    }
}
impl<K: Ord> Eq for OpenEntry<K> {}
impl<K: Ord> PartialOrd for OpenEntry<K> {
    fn partial_cmp(&self, other: &Self) -> Option<Ordering> {
        Some(self.cmp(other))
    }
}
impl<K: Ord> Ord for OpenEntry<K> {
    fn cmp(&self, other: &Self) -> Ordering {
        other
            .key
            .cmp(&self.key)
            .then_with(|| other.node.cmp(&self.node))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::astar::astar;
    use crate::world::Point;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;
    use std::collections::BinaryHeap;

    /// The axis-move flood fill agrees with a search over the world's own moves
    /// (diagonals with their corner rule), in 2D and 3D.
    #[test]
    fn reachable_matches_the_worlds_moves() {
        use rand::Rng;
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        for k in 0..200 {
            let three = k % 2 == 1;
            let mut w = if three {
                let mut w = World::new(
                    Grid::cells3(7, 6, 5),
                    Point::new(0.5, 0.5, 0.5),
                    Point::new(6.5, 5.5, 4.5),
                );
                w.connectivity = if k % 4 == 1 {
                    Connectivity::Paper10
                } else {
                    Connectivity::TwentySix
                };
                w
            } else {
                let mut w = World::new(
                    Grid::cells2(9, 8),
                    Point::new(0.5, 0.5, 0.0),
                    Point::new(8.5, 7.5, 0.0),
                );
                w.connectivity = Connectivity::Eight;
                w
            };
            let density = rng.gen_range(0.2..0.5);
            for c in w.grid.cells().collect::<Vec<_>>() {
                if rng.gen::<f64>() < density {
                    w.set_obstacle(c, true);
                }
            }
            let (s, g) = (w.start_cell(), w.goal_cell());
            w.set_obstacle(s, false);
            w.set_obstacle(g, false);
            assert_eq!(reachable(&w, s, g), astar(&w, s, g).is_some(), "case {k}");
        }
    }

    #[test]
    fn cut_loops_drops_what_lies_between_a_repeated_cell() {
        let grid = Grid::cells2(5, 5);
        let c = |x, y| Cell::new2(x, y);
        let cells = vec![
            c(0, 0),
            c(1, 0),
            c(1, 1),
            c(0, 1),
            c(0, 0),
            c(0, 1),
            c(0, 2),
        ];
        let mut pos = Vec::new();
        let out = cut_loops(&grid, cells, &mut pos);
        assert_eq!(out, vec![c(0, 0), c(0, 1), c(0, 2)]);
        assert!(
            pos.iter().all(|p| *p == u32::MAX),
            "the scratch is left as found"
        );
    }

    #[test]
    fn open_entries_pop_smallest_key_then_smallest_node() {
        let mut h = BinaryHeap::new();
        for (k, node) in [(2.0, 0), (1.0, 5), (1.0, 3), (f64::INFINITY, 1), (0.5, 9)] {
            h.push(OpenEntry {
                key: TotalF64(k),
                node,
            });
        }
        let order: Vec<u32> = std::iter::from_fn(|| h.pop().map(|e| e.node)).collect();
        assert_eq!(order, vec![9, 3, 5, 0, 1]);
    }

    #[test]
    fn open_distance_is_consistent_for_every_move() {
        // h(a, goal) <= cost(a -> a + o) + h(a + o, goal) for every move and target.
        for conn in [
            Connectivity::Four,
            Connectivity::Eight,
            Connectivity::Six,
            Connectivity::Paper10,
            Connectivity::TwentySix,
        ] {
            let a = Cell::new(3, 3, if conn.fits(3) { 3 } else { 0 });
            for o in conn.offsets() {
                let n = a.offset(*o);
                let c = Connectivity::step_length(*o, 1.0);
                for x in 0..7 {
                    for y in 0..7 {
                        let zs = if conn.fits(3) { 0..7 } else { 0..1 };
                        for z in zs {
                            let t = Cell::new(x, y, z);
                            let lhs = open_distance(conn, 1.0, a, t);
                            let rhs = c + open_distance(conn, 1.0, n, t);
                            assert!(lhs <= rhs + 1e-12, "{conn:?} {a:?}->{n:?} to {t:?}");
                        }
                    }
                }
            }
        }
    }
}
