//! Profiling harness for `HgqPlanner::switch_path` in `hgq bench`'s geometry (200 x 200,
//! the bench's worlds and seeds, the obstacle on the followed path at 1/3, the vehicle
//! 3 cells before it). Under callgrind:
//! `valgrind --tool=callgrind --toggle-collect='*HgqPlanner::switch_path' \
//!   target/release/examples/switch_profile [SEEDS] [CALLS]`
//! Prints the median wall time of the warm call per density (calls on fresh clones,
//! the second of two per clone, as `hgq bench`).
use hgq_cli::bench::random_world;
use hgq_core::blocks::planner_counts;
use hgq_core::grid_search::reachable;
use hgq_core::{HgqParams, HgqPlanner, ObstacleEstimate, PlanOutcome};
use std::time::Instant;

fn main() {
    let args: Vec<usize> = std::env::args()
        .skip(1)
        .filter_map(|a| a.parse().ok())
        .collect();
    let seeds = args.first().copied().unwrap_or(4);
    let calls = args.get(1).copied().unwrap_or(1);
    let side = args.get(2).copied().unwrap_or(200);
    for density in [0.1, 0.2, 0.3] {
        let mut warm = Vec::new();
        let mut cold = Vec::new();
        let mut got = 0;
        let mut seed = 0u64;
        while got < seeds && seed < 100 {
            let w = random_world(2, side, density, seed);
            seed += 1;
            if !reachable(&w, w.start_cell(), w.goal_cell()) {
                continue;
            }
            let blocks = planner_counts(&[side, side]);
            let mut pl = HgqPlanner::new(w.clone(), &blocks, HgqParams::default()).unwrap();
            let Ok(PlanOutcome::Reachable { .. }) = pl.plan(w.start, w.goal) else {
                continue;
            };
            let cur = pl.current().unwrap().clone();
            let oi = cur.cells.len() / 3;
            if cur.cells.len() < 8 || oi < 4 {
                continue;
            }
            let (oc, vi) = (cur.cells[oi], oi - 3);
            if oc == w.goal_cell() || oc == w.start_cell() {
                continue;
            }
            got += 1;
            let pos = cur.samples[vi];
            let ob = ObstacleEstimate::exact(cur.samples[oi]);
            let mut ws = Vec::new();
            let mut cs = Vec::new();
            for _ in 0..calls {
                let mut p1 = pl.clone();
                let mut p2 = pl.clone();
                let t = Instant::now();
                let a = p1.switch_path(&ob, &pos);
                cs.push(t.elapsed().as_secs_f64() * 1e6);
                let t = Instant::now();
                let b = p2.switch_path(&ob, &pos);
                ws.push(t.elapsed().as_secs_f64() * 1e6);
                assert_eq!(a, b);
            }
            warm.push(hgq_core::stats::median(&ws));
            cold.push(hgq_core::stats::median(&cs));
        }
        println!(
            "{side}x{side} {:.0}%: warm {:.2} us, after a clone {:.2} us ({got} seeds)",
            density * 100.0,
            hgq_core::stats::median(&warm),
            hgq_core::stats::median(&cold)
        );
    }
}
