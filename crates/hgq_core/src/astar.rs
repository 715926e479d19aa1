//! A* on a [`World`]: the **optimum on a known map** (ARCHITECTURE "Baselines").
//!
//! It plans on the same grid, with the same connectivity and the same move costs
//! ([`World::free_neighbours`]: metres, no corner cutting) as every other planner here,
//! so its length is the lower bound every HGQ path length is compared against
//! (`results.json`: `paths_2d.astar_length`, `three_d[].astar_length`).
//!
//! The implementation uses flat per-cell arrays indexed by [`Grid::index`] and a binary
//! heap with lazy deletion, so it allocates `O(cells)` once and never hashes. On a
//! 500 x 500 serpentine that expands 235 k of the 250 k cells it takes ~0.16 s in release
//! (~0.7 us per expansion, measured on the 2-core dev machine); open ground is far faster.

use std::cmp::Ordering;
use std::collections::BinaryHeap;

use crate::world::{Cell, Connectivity, Grid, Point, World};

/// A path on the grid.
#[derive(Debug, Clone, PartialEq)]
pub struct GridPath {
    /// From the start cell to the goal cell, both included; consecutive cells are
    /// neighbours under the world's connectivity.
    pub cells: Vec<Cell>,
    /// Length in metres (sum of the move costs).
    pub length: f64,
    /// Nodes expanded by the search that produced this path (a measure of effort).
    pub expanded: usize,
}

impl GridPath {
    /// The cell centres in metres (`map` frame), ready for a `nav_msgs/Path`.
    pub fn points(&self, grid: &Grid) -> Vec<Point> {
        self.cells.iter().map(|c| grid.center(*c)).collect()
    }
}

/// The admissible and consistent heuristic for `conn`: the length in metres of the
/// shortest path from `a` to `b` on the same grid without obstacles.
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
pub fn heuristic(conn: Connectivity, resolution: f64, a: Cell, b: Cell) -> f64 {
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

/// Heap entry: smallest `f` first; among equal `f`, largest `g` first (deeper nodes,
/// fewer expansions on open ground).
#[derive(Debug, Clone, Copy)]
struct Entry {
    f: f64,
    g: f64,
    node: u32,
}

impl PartialEq for Entry {
    fn eq(&self, other: &Self) -> bool {
        self.cmp(other) == Ordering::Equal
    }
}
impl Eq for Entry {}
impl PartialOrd for Entry {
    fn partial_cmp(&self, other: &Self) -> Option<Ordering> {
        Some(self.cmp(other))
    }
}
impl Ord for Entry {
    fn cmp(&self, other: &Self) -> Ordering {
        // BinaryHeap is a max-heap: invert f, keep g.
        other
            .f
            .total_cmp(&self.f)
            .then_with(|| self.g.total_cmp(&other.g))
            .then_with(|| other.node.cmp(&self.node))
    }
}

const NO_PARENT: u32 = u32::MAX;

/// Shortest path from `start` to `goal` on `world` (its connectivity, its move costs).
///
/// Baseline: the optimum on a known map, the lower bound for every path length
/// (ARCHITECTURE "Baselines"). Returns `None` when the goal cannot be reached, or when
/// `start` or `goal` is off the grid or an obstacle. `start == goal` (free) gives a
/// one-cell path of length 0.
pub fn astar(world: &World, start: Cell, goal: Cell) -> Option<GridPath> {
    if world.is_obstacle(start) || world.is_obstacle(goal) {
        return None;
    }
    let grid = &world.grid;
    let n = grid.len();
    // Flat indices must fit the parent array's u32 (MAX_CELLS is far below u32::MAX).
    debug_assert!(n < NO_PARENT as usize);
    let conn = world.connectivity;
    let r = grid.resolution;
    let mut g = vec![f64::INFINITY; n];
    let mut parent = vec![NO_PARENT; n];
    let mut closed = vec![false; n];
    let mut heap = BinaryHeap::new();
    let si = grid.index(start);
    let gi = grid.index(goal);
    g[si] = 0.0;
    heap.push(Entry {
        f: heuristic(conn, r, start, goal),
        g: 0.0,
        node: si as u32,
    });
    let mut expanded = 0usize;
    while let Some(Entry { g: gu, node, .. }) = heap.pop() {
        let ui = node as usize;
        if closed[ui] || gu > g[ui] {
            continue; // stale entry
        }
        closed[ui] = true;
        expanded += 1;
        if ui == gi {
            break;
        }
        let u = grid.cell(ui);
        for (v, cost) in world.free_neighbours(u) {
            let vi = grid.index(v);
            if closed[vi] {
                continue;
            }
            let gv = gu + cost;
            if gv < g[vi] {
                g[vi] = gv;
                parent[vi] = node;
                heap.push(Entry {
                    f: gv + heuristic(conn, r, v, goal),
                    g: gv,
                    node: vi as u32,
                });
            }
        }
    }
    if !closed[gi] {
        return None;
    }
    let mut cells = vec![goal];
    let mut i = gi;
    while i != si {
        i = parent[i] as usize;
        cells.push(grid.cell(i));
    }
    cells.reverse();
    Some(GridPath {
        cells,
        length: g[gi],
        expanded,
    })
}

/// Length in metres of the shortest path, or `None` when unreachable (see [`astar`]).
/// The number reported as `astar_length` in `hgq plan` and `results.json`.
pub fn astar_length(world: &World, start: Cell, goal: Cell) -> Option<f64> {
    astar(world, start, goal).map(|p| p.length)
}

/// [`astar`] between the world's own start and goal cells.
pub fn astar_world(world: &World) -> Option<GridPath> {
    astar(world, world.start_cell(), world.goal_cell())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::world::Grid;

    const SQRT2: f64 = std::f64::consts::SQRT_2;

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
    fn open_grid_lengths_match_the_heuristic() {
        let w = world2(10, 7, Connectivity::Four);
        let p = astar(&w, Cell::new2(0, 0), Cell::new2(9, 6)).unwrap();
        assert_eq!(p.length, 15.0);
        assert_eq!(p.cells.len(), 16);
        assert_eq!(p.cells[0], Cell::new2(0, 0));
        assert_eq!(*p.cells.last().unwrap(), Cell::new2(9, 6));

        let w = world2(10, 7, Connectivity::Eight);
        let p = astar(&w, Cell::new2(0, 0), Cell::new2(9, 6)).unwrap();
        assert!((p.length - (3.0 + 6.0 * SQRT2)).abs() < 1e-9);
        assert_eq!(p.cells.len(), 10);
        // With the consistent heuristic and deep-first ties, open ground expands only
        // the path itself.
        assert_eq!(p.expanded, 10);
    }

    #[test]
    fn resolution_scales_lengths() {
        let mut w = World::new(
            Grid::new(2, &[5.0, 5.0], 0.5).unwrap(),
            Point::new(0.25, 0.25, 0.0),
            Point::new(4.75, 0.25, 0.0),
        );
        w.connectivity = Connectivity::Four;
        assert_eq!(astar_world(&w).unwrap().length, 4.5);
    }

    #[test]
    fn wall_forces_detour() {
        // 7 x 7, wall x = 3 for y = 0..=5; the gap is at y = 6.
        let mut w = world2(7, 7, Connectivity::Four);
        for y in 0..6 {
            w.set_obstacle(Cell::new2(3, y), true);
        }
        let p = astar(&w, Cell::new2(0, 0), Cell::new2(6, 0)).unwrap();
        assert_eq!(p.length, 6.0 + 12.0);
        assert!(p.cells.iter().all(|c| w.is_free(*c)));
        assert!(p.cells.contains(&Cell::new2(3, 6)));
        // Close the gap: unreachable.
        w.set_obstacle(Cell::new2(3, 6), true);
        assert_eq!(astar(&w, Cell::new2(0, 0), Cell::new2(6, 0)), None);
        assert_eq!(astar_length(&w, Cell::new2(0, 0), Cell::new2(6, 0)), None);
    }

    #[test]
    fn no_corner_cutting_with_eight() {
        let mut w = world2(2, 2, Connectivity::Eight);
        w.set_obstacle(Cell::new2(1, 0), true);
        let p = astar(&w, Cell::new2(0, 0), Cell::new2(1, 1)).unwrap();
        assert_eq!(p.length, 2.0);
        assert_eq!(
            p.cells,
            vec![Cell::new2(0, 0), Cell::new2(0, 1), Cell::new2(1, 1)]
        );
    }

    #[test]
    fn degenerate_endpoints() {
        let mut w = world2(4, 4, Connectivity::Four);
        let p = astar(&w, Cell::new2(2, 2), Cell::new2(2, 2)).unwrap();
        assert_eq!((p.cells.len(), p.length, p.expanded), (1, 0.0, 1));
        assert_eq!(astar(&w, Cell::new2(-1, 0), Cell::new2(2, 2)), None);
        assert_eq!(astar(&w, Cell::new2(0, 0), Cell::new2(4, 0)), None);
        w.set_obstacle(Cell::new2(3, 3), true);
        assert_eq!(astar(&w, Cell::new2(0, 0), Cell::new2(3, 3)), None);
    }

    #[test]
    fn three_d_connectivities() {
        let mut w = World::new(
            Grid::cells3(6, 6, 6),
            Point::new(0.5, 0.5, 0.5),
            Point::new(5.5, 5.5, 5.5),
        );
        let (a, b) = (Cell::new(0, 0, 0), Cell::new(5, 3, 2));
        let expect = [
            (Connectivity::Six, 10.0),
            (Connectivity::Paper10, 2.0 + 3.0 * SQRT2 + 2.0),
            (
                Connectivity::TwentySix,
                2.0 * 3f64.sqrt() + SQRT2 + 2.0, // d = (5, 3, 2)
            ),
        ];
        for (conn, len) in expect {
            w.connectivity = conn;
            let p = astar(&w, a, b).unwrap();
            assert!((p.length - len).abs() < 1e-9, "{conn:?}: {}", p.length);
            assert!((heuristic(conn, 1.0, a, b) - len).abs() < 1e-9);
        }
    }

    #[test]
    fn heuristic_is_consistent_for_every_move() {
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
                            let lhs = heuristic(conn, 1.0, a, t);
                            let rhs = c + heuristic(conn, 1.0, n, t);
                            assert!(lhs <= rhs + 1e-12, "{conn:?} {a:?}->{n:?} to {t:?}");
                        }
                    }
                }
            }
        }
    }
}
