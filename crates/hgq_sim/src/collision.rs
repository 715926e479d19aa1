//! Collision checks against the true world.
//!
//! An obstacle cell is a solid axis-aligned box of `resolution` metres. The vehicle
//! is a disc (2D) or ball (3D) of radius `radius`. Both functions look only at the
//! cells near the vehicle (an expanding ring search that stops as soon as no
//! farther ring can hold a nearer cell), so they are cheap per step on a 200 x 200
//! map.

use hgq_core::{Cell, Point, World};

/// Distance from `p` to the box of cell `c` (0 inside), over the world's dims: the
/// planners' own measure ([`hgq_core::smoothing::point_box_distance`]), so the true
/// clearance and the planned one agree.
pub fn distance_to_cell(world: &World, c: Cell, p: &Point) -> f64 {
    hgq_core::smoothing::point_box_distance(world, c, p)
}

/// Visits the on-grid cells at Chebyshev index distance exactly `k` from `c`.
fn ring(world: &World, c: Cell, k: i32, mut f: impl FnMut(Cell)) {
    let g = &world.grid;
    let zr = if g.dims == 3 { k } else { 0 };
    for dz in -zr..=zr {
        for dy in -k..=k {
            let full = dz.abs() == k || dy.abs() == k;
            let mut visit = |dx: i32| {
                let n = Cell::new(c.x + dx, c.y + dy, c.z + dz);
                if g.contains(n) {
                    f(n);
                }
            };
            if full {
                for dx in -k..=k {
                    visit(dx);
                }
            } else {
                visit(-k);
                if k != 0 {
                    visit(k);
                }
            }
        }
    }
}

/// Distance from `p` to the nearest true obstacle cell's boundary (0 inside an
/// obstacle cell), looking no farther than `max_m`: returns `min(clearance, max_m)`
/// (and `max_m` when there is no obstacle that close). Points outside the map are
/// measured from their nearest in-map cell (the search starts there).
pub fn clearance_within(world: &World, p: &Point, max_m: f64) -> f64 {
    if !p.iter().all(|v| v.is_finite()) {
        return 0.0;
    }
    nearest_obstacle_within(world, p, max_m).map_or(max_m, |(_, d)| d)
}

/// The obstacle cell nearest to `p` and its distance, if one lies closer than
/// `max_m` (`None` also for a non-finite `p`).
pub fn nearest_obstacle_within(world: &World, p: &Point, max_m: f64) -> Option<(Cell, f64)> {
    let g = &world.grid;
    let r = g.resolution;
    if !p.iter().all(|v| v.is_finite()) {
        return None;
    }
    // The cell holding p, clamped onto the grid.
    let mut idx = [0i32; 3];
    for i in 0..g.dims {
        idx[i] = ((p[i] / r).floor() as i64).clamp(0, g.shape[i] as i64 - 1) as i32;
    }
    let c = Cell::new(idx[0], idx[1], idx[2]);
    let max_k = g.shape.iter().take(g.dims).copied().max().unwrap_or(1) as i32;
    let mut best: Option<(Cell, f64)> = None;
    let bound = |b: &Option<(Cell, f64)>| b.map_or(max_m, |(_, d)| d);
    for k in 0..=max_k {
        // Every cell of ring k lies at least (k - 1) * r from p (p may lie outside
        // its clamped cell, which only makes cells farther).
        if (k - 1).max(0) as f64 * r >= bound(&best) {
            break;
        }
        ring(world, c, k, |n| {
            if world.is_obstacle(n) {
                let d = distance_to_cell(world, n, p);
                if d < bound(&best) {
                    best = Some((n, d));
                }
            }
        });
    }
    best
}

/// Distance from `p` to the nearest true obstacle cell's boundary (0 inside one);
/// `f64::INFINITY` when the map has no obstacle. For a per-step minimum, prefer
/// [`clearance_within`] with a small horizon.
pub fn clearance(world: &World, p: &Point) -> f64 {
    clearance_within(world, p, f64::INFINITY)
}

/// Whether a vehicle of `radius` m centred at `position` collides with the true
/// world: its centre is outside the map, or an obstacle cell lies closer than
/// `radius` (touching counts as a collision). The map's edge is not a wall: a
/// vehicle whose centre is inside the map may overhang it.
pub fn collides(world: &World, position: &Point, radius: f64) -> bool {
    if !world.grid.contains_point(position) {
        return true;
    }
    clearance_within(world, position, radius.max(0.0) + 1e-9) <= radius.max(0.0)
}

#[cfg(test)]
mod tests {
    use super::*;
    use hgq_core::Grid;

    fn brute(world: &World, p: &Point) -> f64 {
        world
            .obstacle_cells()
            .into_iter()
            .map(|c| distance_to_cell(world, c, p))
            .fold(f64::INFINITY, f64::min)
    }

    #[test]
    fn clearance_to_a_cell() {
        let mut w = World::new(Grid::cells2(10, 10), Point::zeros(), Point::zeros());
        assert_eq!(clearance(&w, &Point::new(3.0, 3.0, 0.0)), f64::INFINITY);
        w.set_obstacle(Cell::new2(5, 5), true);
        assert!((clearance(&w, &Point::new(3.0, 5.5, 0.0)) - 2.0).abs() < 1e-12);
        assert!((clearance(&w, &Point::new(4.0, 4.0, 0.0)) - 2f64.sqrt()).abs() < 1e-12);
        assert_eq!(clearance(&w, &Point::new(5.5, 5.5, 0.0)), 0.0);
        assert_eq!(clearance_within(&w, &Point::new(0.5, 0.5, 0.0), 1.0), 1.0);
    }

    #[test]
    fn collides_with_radius_and_map() {
        let mut w = World::new(Grid::cells2(10, 10), Point::zeros(), Point::zeros());
        w.set_obstacle(Cell::new2(5, 5), true);
        assert!(!collides(&w, &Point::new(4.6, 5.5, 0.0), 0.3));
        assert!(collides(&w, &Point::new(4.8, 5.5, 0.0), 0.3));
        assert!(collides(&w, &Point::new(5.5, 5.5, 0.0), 0.3));
        assert!(collides(&w, &Point::new(-0.1, 5.5, 0.0), 0.3));
        assert!(!collides(&w, &Point::new(0.1, 0.1, 0.0), 0.3));
    }

    #[test]
    fn ring_search_matches_brute_force() {
        use rand::{Rng, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(4);
        for dims in [2usize, 3] {
            let g = if dims == 2 {
                Grid::new(2, &[30.0, 20.0], 0.5).unwrap()
            } else {
                Grid::cells3(8, 9, 7)
            };
            let mut w = World::new(g.clone(), Point::zeros(), Point::zeros());
            for _ in 0..15 {
                let i = rng.gen_range(0..g.len());
                w.set_obstacle(g.cell(i), true);
            }
            for _ in 0..300 {
                let p = Point::new(
                    rng.gen_range(-1.0..g.size[0] + 1.0),
                    rng.gen_range(-1.0..g.size[1] + 1.0),
                    if dims == 3 {
                        rng.gen_range(-1.0..g.size[2] + 1.0)
                    } else {
                        0.0
                    },
                );
                let a = clearance(&w, &p);
                let b = brute(&w, &p);
                assert!((a - b).abs() < 1e-12, "{p:?}: {a} vs {b}");
            }
        }
    }

    #[test]
    fn a_wall_far_off_is_clear_and_a_near_one_is_measured_on_a_200_by_200_map() {
        // A wall along y = 100 (cells (i, 100)): from y = 50 nothing lies within
        // 5 m, from y = 97.5 it is 2.5 m away. (The speed of these calls is
        // `hgq bench`'s business, not a timed test's.)
        let g = Grid::cells2(200, 200);
        let mut w = World::new(g, Point::zeros(), Point::zeros());
        for i in 0..200 {
            w.set_obstacle(Cell::new2(i, 100), true);
        }
        for i in 0..2000 {
            let x = 0.1 * i as f64 % 200.0;
            let far = Point::new(x, 50.0, 0.0);
            assert!(!collides(&w, &far, 0.3));
            assert_eq!(clearance_within(&w, &far, 5.0), 5.0);
            let near = Point::new(x, 97.5, 0.0);
            assert!(
                (clearance_within(&w, &near, 5.0) - 2.5).abs() < 1e-9,
                "{near:?}"
            );
            assert!(collides(&w, &Point::new(x, 99.8, 0.0), 0.3));
        }
    }
}
