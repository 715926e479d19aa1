//! Property tests of the baselines on random 2D grids up to 30 x 30: A* paths are valid
//! and optimal-consistent, `None` exactly when a flood fill says unreachable, and D* Lite
//! gives A*'s length after any sequence of obstacle changes and start moves.

use std::collections::VecDeque;

use hgq_core::astar::{astar, GridPath};
use hgq_core::dstar_lite::DStarLite;
use hgq_core::grid_search::open_distance;
use hgq_core::world::{Cell, Connectivity, Grid, Point, World};
use proptest::prelude::*;

#[derive(Debug, Clone)]
struct Case {
    nx: usize,
    ny: usize,
    nz: usize,
    conn: Connectivity,
    occupied: Vec<bool>,
    start: usize,
    goal: usize,
    /// (cell index, becomes obstacle, steps the vehicle moves along its path first)
    changes: Vec<(usize, bool, usize)>,
}

fn case() -> impl Strategy<Value = Case> {
    (2usize..=30, 2usize..=30, any::<bool>(), 0.0f64..0.45).prop_flat_map(|(nx, ny, eight, d)| {
        let n = nx * ny;
        (
            prop::collection::vec(prop::bool::weighted(d), n),
            0..n,
            0..n,
            prop::collection::vec((0..n, prop::bool::weighted(0.8), 0usize..4), 0..10),
        )
            .prop_map(move |(occupied, start, goal, changes)| Case {
                nx,
                ny,
                nz: 1,
                conn: if eight {
                    Connectivity::Eight
                } else {
                    Connectivity::Four
                },
                occupied,
                start,
                goal,
                changes,
            })
    })
}

/// 3D grids up to 8 x 8 x 8 under the three 3D connectivities.
fn case3() -> impl Strategy<Value = Case> {
    (2usize..=8, 2usize..=8, 2usize..=8, 0usize..3, 0.0f64..0.45).prop_flat_map(
        |(nx, ny, nz, k, d)| {
            let n = nx * ny * nz;
            (
                prop::collection::vec(prop::bool::weighted(d), n),
                0..n,
                0..n,
                prop::collection::vec((0..n, prop::bool::weighted(0.8), 0usize..4), 0..10),
            )
                .prop_map(move |(occupied, start, goal, changes)| Case {
                    nx,
                    ny,
                    nz,
                    conn: [
                        Connectivity::Six,
                        Connectivity::Paper10,
                        Connectivity::TwentySix,
                    ][k],
                    occupied,
                    start,
                    goal,
                    changes,
                })
        },
    )
}

fn build(c: &Case) -> (World, Cell, Cell) {
    let grid = if c.nz > 1 {
        Grid::cells3(c.nx, c.ny, c.nz)
    } else {
        Grid::cells2(c.nx, c.ny)
    };
    let (s, g) = (grid.cell(c.start), grid.cell(c.goal));
    let mut w = World::new(grid.clone(), grid.center(s), grid.center(g));
    w.connectivity = c.conn;
    for (i, o) in c.occupied.iter().enumerate() {
        w.set_obstacle(grid.cell(i), *o);
    }
    w.set_obstacle(s, false);
    w.set_obstacle(g, false);
    (w, s, g)
}

/// Breadth-first flood fill over the world's moves.
fn reachable(w: &World, s: Cell, g: Cell) -> bool {
    if w.is_obstacle(s) || w.is_obstacle(g) {
        return false;
    }
    let mut seen = vec![false; w.grid.len()];
    let mut q = VecDeque::from([s]);
    seen[w.grid.index(s)] = true;
    while let Some(u) = q.pop_front() {
        if u == g {
            return true;
        }
        for (v, _) in w.free_neighbours(u) {
            let i = w.grid.index(v);
            if !seen[i] {
                seen[i] = true;
                q.push_back(v);
            }
        }
    }
    false
}

/// Every step is one of the world's moves, every cell free, the length their sum.
fn check_path(w: &World, p: &GridPath, s: Cell, g: Cell) -> Result<(), TestCaseError> {
    prop_assert_eq!(p.cells[0], s);
    prop_assert_eq!(*p.cells.last().unwrap(), g);
    let mut len = 0.0;
    for c in &p.cells {
        prop_assert!(w.is_free(*c), "{:?} is an obstacle", c);
    }
    for pair in p.cells.windows(2) {
        let (a, b) = (pair[0], pair[1]);
        let o = [b.x - a.x, b.y - a.y, b.z - a.z];
        prop_assert!(
            w.connectivity.offsets().contains(&o),
            "{:?} -> {:?} is not a move",
            a,
            b
        );
        let step = w.free_neighbours(a).find(|(n, _)| *n == b);
        prop_assert!(step.is_some(), "{:?} -> {:?} not allowed (corner)", a, b);
        len += step.unwrap().1;
    }
    prop_assert!((len - p.length).abs() < 1e-9, "{} vs {}", len, p.length);
    // Never shorter than the obstacle-free optimum.
    prop_assert!(p.length + 1e-9 >= open_distance(w.connectivity, w.grid.resolution, s, g));
    Ok(())
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]

    #[test]
    fn astar_paths_are_valid_and_none_iff_unreachable(c in case()) {
        let (w, s, g) = build(&c);
        let p = astar(&w, s, g);
        prop_assert_eq!(p.is_some(), reachable(&w, s, g));
        if let Some(p) = p {
            check_path(&w, &p, s, g)?;
            prop_assert!(p.expanded >= p.cells.len().min(1));
            prop_assert!(p.expanded <= w.grid.len());
        }
    }

    #[test]
    fn dstar_lite_matches_astar_after_changes(c in case()) {
        dstar_matches_astar(&c)?;
    }

    #[test]
    fn three_d_astar_valid_and_dstar_lite_matches(c in case3()) {
        let (w, s, g) = build(&c);
        let p = astar(&w, s, g);
        prop_assert_eq!(p.is_some(), reachable(&w, s, g));
        if let Some(p) = p {
            check_path(&w, &p, s, g)?;
        }
        dstar_matches_astar(&c)?;
    }
}

fn dstar_matches_astar(c: &Case) -> Result<(), TestCaseError> {
    let (mut w, s0, g) = build(c);
    let mut d = DStarLite::new(w.clone(), s0, g);
    let mut s = s0;
    let first = d.compute();
    prop_assert_eq!(first.is_some(), reachable(&w, s, g));
    let mut path = first;
    for (i, on, steps) in &c.changes {
        // The vehicle advances along its current path, then the world changes.
        if let Some(p) = &path {
            s = p.cells[(*steps).min(p.cells.len() - 1)];
            d.move_start(s);
        }
        let cell = w.grid.cell(*i);
        w.set_obstacle(cell, *on);
        d.set_obstacle(cell, *on);
        prop_assert_eq!(d.world(), &w);
        let a = astar(&w, s, g);
        path = d.compute();
        prop_assert_eq!(path.is_some(), a.is_some(), "after {:?} -> {}", cell, on);
        if let (Some(p), Some(a)) = (&path, &a) {
            check_path(&w, p, s, g)?;
            prop_assert!(
                (p.length - a.length).abs() < 1e-9,
                "{} vs {}",
                p.length,
                a.length
            );
        }
    }
    Ok(())
}

#[test]
fn a_500_by_500_serpentine_expands_each_cell_at_most_once() {
    // A* with a consistent heuristic never expands a cell twice: on a 500 x 500
    // serpentine that needs nearly every cell, the expansions stay under the
    // cell count. (Its time is `hgq bench`'s figure, not a timed test's.)
    let n = 500;
    let grid = Grid::cells2(n, n);
    let mut w = World::new(
        grid.clone(),
        Point::new(0.5, 0.5, 0.0),
        Point::new(n as f64 - 0.5, n as f64 - 0.5, 0.0),
    );
    w.connectivity = Connectivity::Eight;
    // Walls with alternating gaps force a long serpentine.
    for k in (10..n - 10).step_by(20) {
        for y in 0..n {
            let gap = if (k / 20) % 2 == 0 { n - 3..n } else { 0..3 };
            if !gap.contains(&y) {
                w.set_obstacle(Cell::new2(k as i32, y as i32), true);
            }
        }
    }
    let t = std::time::Instant::now();
    let p = astar(&w, w.start_cell(), w.goal_cell()).expect("reachable");
    let dt = t.elapsed();
    eprintln!(
        "500x500: {:?}, {} expanded, {:.1} m",
        dt, p.expanded, p.length
    );
    assert!(p.length > 24.0 * 490.0);
    assert!(p.expanded <= n * n, "{} expanded", p.expanded);
}
