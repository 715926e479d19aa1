//! A* on a [`World`]: the **optimum on a known map** (ARCHITECTURE "Baselines").
//!
//! It plans on the same grid, with the same connectivity and the same move costs
//! ([`World::free_neighbours`]: metres, no corner cutting) as every other planner here,
//! so its length is the lower bound every HGQ path length is compared against
//! (`results.json`: `paths_2d.astar_length`, `three_d[].astar_length`).
//!
//! The heuristic is the open-space distance ([`open_distance`]). The implementation
//! uses flat per-cell arrays indexed by [`Grid::index`] and a binary heap with lazy
//! deletion, so it allocates `O(cells)` once and never hashes. On a
//! 500 x 500 serpentine that expands 235 k of the 250 k cells it takes ~0.16 s in release
//! (~0.7 us per expansion, measured on the 2-core dev machine); open ground is far faster.

use std::cmp::Reverse;
use std::collections::BinaryHeap;

use crate::grid_search::{open_distance, OpenEntry, TotalF64};
use crate::world::{Cell, Grid, Point, World};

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

/// Open-list key: smallest `f` first; among equal `f`, largest `g` first (deeper
/// nodes, fewer expansions on open ground); then the smallest node
/// ([`OpenEntry`]).
type Key = (TotalF64, Reverse<TotalF64>);

fn entry(f: f64, g: f64, node: u32) -> OpenEntry<Key> {
    OpenEntry {
        key: (TotalF64(f), Reverse(TotalF64(g))),
        node,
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
    heap.push(entry(open_distance(conn, r, start, goal), 0.0, si as u32));
    let mut expanded = 0usize;
    while let Some(OpenEntry {
        key: (_, Reverse(TotalF64(gu))),
        node,
    }) = heap.pop()
    {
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
                heap.push(entry(gv + open_distance(conn, r, v, goal), gv, vi as u32));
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
    use crate::world::{Connectivity, Grid};

    #[test]
    fn astar_never_cuts_a_corner() {
        // Every step of every A* path passes beside free cells only, on dense maps
        // of each diagonal action set (a deterministic scatter, ~30 % blocked).
        for (conn, shape) in [
            (Connectivity::Eight, [12, 12, 1]),
            (Connectivity::Paper10, [8, 8, 8]),
            (Connectivity::TwentySix, [8, 8, 8]),
        ] {
            let g = if shape[2] == 1 {
                Grid::cells2(shape[0], shape[1])
            } else {
                Grid::cells3(shape[0], shape[1], shape[2])
            };
            let z = if shape[2] == 1 { 0.0 } else { 0.5 };
            let top = shape[0] as f64 - 0.5;
            let zt = if shape[2] == 1 { 0.0 } else { top };
            let mut w = World::new(g, Point::new(0.5, 0.5, z), Point::new(top, top, zt));
            w.connectivity = conn;
            let (s, t) = (w.start_cell(), w.goal_cell());
            let cells: Vec<Cell> = w.grid.cells().collect();
            let mut diagonal_steps = 0;
            let mut paths = 0;
            for seed in 0u64..20 {
                let mut w = w.clone();
                for (k, c) in cells.iter().enumerate() {
                    let h = (k as u64 + 1).wrapping_mul(0x9E37_79B9_7F4A_7C15)
                        ^ seed.wrapping_mul(0xBF58_476D_1CE4_E5B9);
                    let h = h ^ (h >> 29);
                    if *c != s && *c != t && h % 100 < 30 {
                        w.set_obstacle(*c, true);
                    }
                }
                let Some(p) = astar(&w, s, t) else { continue };
                paths += 1;
                for st in p.cells.windows(2) {
                    let o = [st[1].x - st[0].x, st[1].y - st[0].y, st[1].z - st[0].z];
                    for a in crate::world::corner_offsets(o) {
                        assert!(w.is_free(st[0].offset(a)), "{conn:?}: {st:?} cuts {a:?}");
                        diagonal_steps += 1;
                    }
                }
            }
            assert!(paths >= 5, "{conn:?}: {paths} maps with a path");
            assert!(diagonal_steps > 0, "{conn:?}: no diagonal step tested");
        }
    }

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
            assert!((open_distance(conn, 1.0, a, b) - len).abs() < 1e-9);
        }
    }
}
