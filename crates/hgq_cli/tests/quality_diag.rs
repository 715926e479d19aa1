#![allow(clippy::needless_range_loop)]
//! Where the best HGQ path's excess over A* comes from (issue 13, item 4), on the
//! maps of `hgq bench`. Not a check: run by hand,
//!
//! ```sh
//! cargo test --release -p hgq_cli --test quality_diag -- --ignored --nocapture
//! HGQ_DIAG_MAPS=3:20:0.3,2:500:0.3 cargo test ...   # dims:side:density,...
//! ```
//!
//! For each map and seed (the bench's generator and seeds) it plans with the
//! planner's default blocks and compares, all as length / A*:
//!
//! - `corridor`: the shortest path inside the union of the legs' regions (the
//!   route's (sub-)blocks grown by `corridor_cells`, as the lower level sees them);
//!   what the block route itself costs.
//! - `chain`: the exact shortest path of each leg in turn, each leg ending at the
//!   cell of the next block that minimises steps + open-space distance to the goal
//!   (the leg's sub-goal values); what the hand-over points cost on top.
//! - `chain*`: the same with the next leg's exact cost-to-go as the sub-goal value
//!   (legs chained backwards).
//! - `hgq0` / `hgq`: the planner's best path with `clearance_penalty` 0 and 1.

use std::cmp::Reverse;
use std::collections::BinaryHeap;

use hgq_cli::bench::random_world;
use hgq_core::astar::astar;
use hgq_core::grid_search::{open_distance, reachable};
use hgq_core::{
    planner_counts, Block, BlockGrid, Cell, Connectivity, HgqParams, HgqPlanner, World,
};

/// Multi-source Dijkstra: `init` cells start with their cost; moves only between
/// `allowed` cells; cells in `stop` are not expanded (terminal). Distances per cell.
fn dijkstra(w: &World, init: &[(Cell, f64)], allowed: &[bool], stop: &[bool]) -> Vec<f64> {
    let g = &w.grid;
    let mut dist = vec![f64::INFINITY; g.len()];
    let mut heap = BinaryHeap::new();
    for (c, d) in init {
        let i = g.index(*c);
        if *d < dist[i] {
            dist[i] = *d;
            heap.push(Reverse(((*d * 1e9) as u64, i)));
        }
    }
    while let Some(Reverse((_, i))) = heap.pop() {
        let c = g.cell(i);
        let d = dist[i];
        if stop[i] && !init.iter().any(|(s, _)| *s == c) {
            continue;
        }
        for (n, l) in w.free_neighbours(c) {
            let j = g.index(n);
            if !allowed[j] {
                continue;
            }
            let nd = d + l;
            if nd + 1e-12 < dist[j] {
                dist[j] = nd;
                heap.push(Reverse(((nd * 1e9) as u64, j)));
            }
        }
    }
    dist
}

fn mask_of(g: &hgq_core::Grid, boxes: &[(Cell, Cell)]) -> Vec<bool> {
    let mut m = vec![false; g.len()];
    for c in g.cells() {
        if boxes.iter().any(|(lo, hi)| {
            c.x >= lo.x && c.x <= hi.x && c.y >= lo.y && c.y <= hi.y && c.z >= lo.z && c.z <= hi.z
        }) {
            m[g.index(c)] = true;
        }
    }
    m
}

fn grow(fine: &BlockGrid, b: Block, m: i32, dims: usize) -> (Cell, Cell) {
    let (lo, hi) = fine.cell_range(b);
    let mz = if dims == 3 { m } else { 0 };
    (
        Cell::new(lo.x - m, lo.y - m, lo.z - mz),
        Cell::new(hi.x + m, hi.y + m, hi.z + mz),
    )
}

struct Legs {
    /// Per leg: the cells it may move in, its target cells.
    regions: Vec<Vec<bool>>,
    targets: Vec<Vec<bool>>,
}

fn legs(w: &World, fine: &BlockGrid, route: &[Block], m: i32) -> Legs {
    legs_grouped(w, fine, route, m, 0)
}

/// Legs over groups of consecutive route blocks whose summed largest sides stay
/// within `budget` cells (0: one block per leg).
fn legs_grouped(w: &World, fine: &BlockGrid, route: &[Block], m: i32, budget: i32) -> Legs {
    let g = &w.grid;
    let side = |b: Block| {
        let (lo, hi) = fine.cell_range(b);
        (hi.x - lo.x).max(hi.y - lo.y).max(hi.z - lo.z) + 1
    };
    let mut groups: Vec<Vec<Block>> = Vec::new();
    let mut sum = 0;
    for b in route {
        let s = side(*b);
        match groups.last_mut() {
            Some(gr) if sum + s <= budget => {
                gr.push(*b);
                sum += s;
            }
            _ => {
                groups.push(vec![*b]);
                sum = s;
            }
        }
    }
    let n = groups.len();
    let mut regions = Vec::new();
    let mut targets = Vec::new();
    for j in 0..n {
        let mut boxes: Vec<(Cell, Cell)> = groups[j]
            .iter()
            .map(|b| grow(fine, *b, m, g.dims))
            .collect();
        if j + 1 < n {
            let next = groups[j + 1][0];
            boxes.push(fine.cell_range(next));
            regions.push(mask_of(g, &boxes));
            targets.push(mask_of(g, &[fine.cell_range(next)]));
        } else {
            regions.push(mask_of(g, &boxes));
            let mut t = vec![false; g.len()];
            t[g.index(w.goal_cell())] = true;
            targets.push(t);
        }
    }
    Legs { regions, targets }
}

/// Forward chain of legs from the start: each leg the exact shortest way to the target
/// minimising distance + `value(target)`; the leg's path ends there. Total length.
fn chain(w: &World, l: &Legs, value: &dyn Fn(usize, Cell) -> f64) -> Option<f64> {
    let g = &w.grid;
    let mut cur = w.start_cell();
    let mut total = 0.0;
    for j in 0..l.regions.len() {
        if cur == w.goal_cell() {
            break;
        }
        let d = dijkstra(w, &[(cur, 0.0)], &l.regions[j], &l.targets[j]);
        let mut best = (f64::INFINITY, cur, 0.0);
        for i in 0..g.len() {
            if l.targets[j][i] && d[i].is_finite() && w.is_free(g.cell(i)) {
                let c = g.cell(i);
                let v = d[i] + value(j, c);
                if v < best.0 {
                    best = (v, c, d[i]);
                }
            }
        }
        if !best.0.is_finite() {
            return None;
        }
        total += best.2;
        cur = best.1;
    }
    (cur == w.goal_cell()).then_some(total)
}

/// [`chain`] with the open-space hand-over every leg but the last is judged by (the
/// distance to the goal with no obstacles); NaN when a leg cannot reach its targets.
fn open_chain(w: &World, l: &Legs, conn: Connectivity, gc: Cell) -> f64 {
    let nl = l.regions.len();
    chain(w, l, &|j, c| {
        if j + 1 == nl {
            0.0
        } else {
            open_distance(conn, 1.0, c, gc)
        }
    })
    .unwrap_or(f64::NAN)
}

/// The next leg's exact cost-to-go, legs chained backwards: `ctg[j][cell]`.
fn backward_values(w: &World, l: &Legs) -> Vec<Vec<f64>> {
    let g = &w.grid;
    let n = l.regions.len();
    let mut out = vec![Vec::new(); n];
    let gc = w.goal_cell();
    out[n - 1] = dijkstra(w, &[(gc, 0.0)], &l.regions[n - 1], &vec![false; g.len()]);
    for j in (0..n - 1).rev() {
        let init: Vec<(Cell, f64)> = (0..g.len())
            .filter(|i| l.targets[j][*i] && out[j + 1][*i].is_finite())
            .map(|i| (g.cell(i), out[j + 1][i]))
            .collect();
        // Backwards from the targets; targets are not passed through in the leg.
        let mut allowed = l.regions[j].clone();
        for i in 0..g.len() {
            if l.targets[j][i] {
                allowed[i] = false;
            }
        }
        for (c, _) in &init {
            allowed[g.index(*c)] = true;
        }
        out[j] = dijkstra(w, &init, &allowed, &l.targets[j]);
    }
    out
}

fn best_ratio(w: &World, blocks: &[usize], p: HgqParams, opt: f64) -> Option<(HgqPlanner, f64)> {
    // HGQ_DIAG_JCC: the planner's joined_corridor_cells.
    let p = match std::env::var("HGQ_DIAG_JCC") {
        Ok(v) => HgqParams {
            joined_corridor_cells: v.parse().unwrap(),
            ..p
        },
        Err(_) => p,
    };
    let mut pl = HgqPlanner::new(w.clone(), blocks, p).ok()?;
    pl.plan(w.start, w.goal).ok()?;
    let b = pl.path_set().best()?.length / opt;
    Some((pl, b))
}

#[test]
#[ignore]
fn decompose_the_excess_over_astar() {
    let maps: Vec<(usize, usize, f64)> = match std::env::var("HGQ_DIAG_MAPS") {
        Ok(s) => s
            .split(',')
            .map(|m| {
                let v: Vec<&str> = m.split(':').collect();
                (
                    v[0].parse().unwrap(),
                    v[1].parse().unwrap(),
                    v[2].parse().unwrap(),
                )
            })
            .collect(),
        Err(_) => {
            let mut v = Vec::new();
            for s in [50, 100, 200, 500] {
                for d in [0.1, 0.2, 0.3] {
                    v.push((2, s, d));
                }
            }
            for s in [20, 50] {
                for d in [0.1, 0.2, 0.3] {
                    v.push((3, s, d));
                }
            }
            v
        }
    };
    let margins: Vec<i32> = std::env::var("HGQ_DIAG_MARGINS")
        .map(|s| s.split(',').map(|x| x.parse().unwrap()).collect())
        .unwrap_or_else(|_| vec![4, 8]);
    println!(
        "| map | obstacles | seeds | route blocks (min) | corridor | chain | chain* | hgq0 | hgq | {} |",
        margins
            .iter()
            .map(|m| format!("corridor +{m} | chain* +{m}"))
            .collect::<Vec<_>>()
            .join(" | ")
            + " | grouped chain | grouped chain +4"
    );
    for (dims, side, density) in maps {
        let cells = side.pow(dims as u32);
        let seeds = if cells > 100_000 { 5 } else { 20 };
        let blocks = planner_counts(&vec![side; dims]);
        let mut rows: Vec<Vec<f64>> = Vec::new();
        let mut seed = 0u64;
        while rows.len() < seeds && seed < 10 * seeds as u64 + 100 {
            let w = random_world(dims, side, density, seed);
            seed += 1;
            if !reachable(&w, w.start_cell(), w.goal_cell()) {
                continue;
            }
            let (sc, gc) = (w.start_cell(), w.goal_cell());
            let Some(a) = astar(&w, sc, gc) else { continue };
            let opt = a.length;
            let Some((pl, hgq)) = best_ratio(&w, &blocks, HgqParams::default(), opt) else {
                continue;
            };
            let nc = HgqParams {
                clearance_penalty: 0.0,
                ..Default::default()
            };
            let hgq0 = best_ratio(&w, &blocks, nc, opt).map_or(f64::NAN, |x| x.1);
            let (fine, route) = pl.leg_blocks();
            let m = pl.params().corridor_cells as i32;
            let conn = w.connectivity;
            let mut row = Vec::new();
            let bmin: i32 = {
                let (a, b) = (route[0], *route.last().unwrap());
                (a.x - b.x).abs() + (a.y - b.y).abs() + (a.z - b.z).abs() + 1
            };
            row.push(route.len() as f64);
            row.push(bmin as f64);
            let per_margin = |mm: i32, with_chain: bool| -> Vec<f64> {
                let l = legs(&w, fine, &route, mm);
                let mut union = vec![false; w.grid.len()];
                for r in &l.regions {
                    for (u, x) in union.iter_mut().zip(r) {
                        *u |= *x;
                    }
                }
                let d = dijkstra(&w, &[(sc, 0.0)], &union, &vec![false; w.grid.len()]);
                let corr = d[w.grid.index(gc)] / opt;
                let mut out = vec![corr];
                if with_chain {
                    out.push(open_chain(&w, &l, conn, gc) / opt);
                }
                let bv = backward_values(&w, &l);
                let chs = chain(&w, &l, &|j, c| {
                    bv.get(j + 1).map_or(0.0, |v| v[w.grid.index(c)])
                })
                .map_or(f64::NAN, |x| x / opt);
                out.push(chs);
                out
            };
            row.extend(per_margin(m, true));
            row.push(hgq0);
            row.push(hgq);
            for mm in &margins {
                row.extend(per_margin(*mm, false));
            }
            for mm in [m, 4] {
                let l = legs_grouped(&w, fine, &route, mm, 2 * pl.params().leg_max_cells as i32);
                row.push(open_chain(&w, &l, conn, gc) / opt);
            }
            rows.push(row);
        }
        let n = rows.len();
        let mean = |k: usize| {
            let v: Vec<f64> = rows
                .iter()
                .map(|r| r[k])
                .filter(|x| x.is_finite())
                .collect();
            let m = v.iter().sum::<f64>() / v.len() as f64;
            if v.len() < n {
                format!("{m:.3} ({} of {n})", v.len())
            } else {
                format!("{m:.3}")
            }
        };
        let name = if dims == 3 {
            format!("{side}^3")
        } else {
            format!("{side}x{side}")
        };
        let mut s = format!(
            "| {name} | {:.0}% | {n} | {} ({}) | {} | {} | {} | {} | {} |",
            density * 100.0,
            mean(0),
            mean(1),
            mean(2),
            mean(3),
            mean(4),
            mean(5),
            mean(6)
        );
        for k in 0..margins.len() {
            s += &format!(" {} | {} |", mean(7 + 2 * k), mean(8 + 2 * k));
        }
        let k0 = 7 + 2 * margins.len();
        s += &format!(" {} | {} |", mean(k0), mean(k0 + 1));
        println!("{s}");
    }
}
