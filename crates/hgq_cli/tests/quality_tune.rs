//! Mean best HGQ path / A* per map over a range of seeds (issue 13, item 4). Not a
//! check: run by hand while tuning,
//!
//! ```sh
//! HGQ_TUNE_MAPS=3:50:0.1,2:500:0.3 HGQ_TUNE_SEEDS=100..110 \
//!   cargo test --release -p hgq_cli --test quality_tune -- --ignored --nocapture
//! ```
//!
//! The bench's generator (`hgq_cli::bench::random_world`), a seed whose goal cannot
//! be reached skipped; the planner's default blocks and parameters. The bench itself
//! takes the first reachable seeds from 0, so tune on seeds from 100 and check with
//! `hgq bench`.

use hgq_cli::bench::random_world;
use hgq_core::astar::astar;
use hgq_core::grid_search::reachable;
use hgq_core::{planner_counts, HgqParams, HgqPlanner};
use std::time::Instant;

#[test]
#[ignore]
fn best_over_astar_per_map() {
    let maps: Vec<(usize, usize, f64)> = std::env::var("HGQ_TUNE_MAPS")
        .unwrap_or_else(|_| "3:20:0.1,3:50:0.1".into())
        .split(',')
        .map(|m| {
            let v: Vec<&str> = m.split(':').collect();
            (
                v[0].parse().unwrap(),
                v[1].parse().unwrap(),
                v[2].parse().unwrap(),
            )
        })
        .collect();
    let seeds: Vec<u64> = {
        let s = std::env::var("HGQ_TUNE_SEEDS").unwrap_or_else(|_| "100..105".into());
        let (a, b) = s.split_once("..").expect("HGQ_TUNE_SEEDS: a..b");
        (a.parse().unwrap()..b.parse().unwrap()).collect()
    };
    for (dims, side, density) in maps {
        let blocks = planner_counts(&vec![side; dims]);
        let (mut sum, mut n, mut ms) = (0.0, 0usize, Vec::new());
        let mut per = Vec::new();
        for &seed in &seeds {
            let w = random_world(dims, side, density, seed);
            if !reachable(&w, w.start_cell(), w.goal_cell()) {
                continue;
            }
            let Some(a) = astar(&w, w.start_cell(), w.goal_cell()) else {
                continue;
            };
            let mut p = HgqParams::default();
            if let Ok(v) = std::env::var("HGQ_TUNE_CLEARANCE") {
                p.clearance_penalty = v.parse().unwrap();
            }
            let mut pl = HgqPlanner::new(w.clone(), &blocks, p).unwrap();
            let t = Instant::now();
            pl.plan(w.start, w.goal).unwrap();
            ms.push(t.elapsed().as_secs_f64() * 1e3);
            let r = pl.path_set().best().unwrap().length / a.length;
            per.push(format!("{seed}:{r:.3}"));
            sum += r;
            n += 1;
        }
        ms.sort_by(f64::total_cmp);
        println!(
            "dims {dims} side {side} density {density}: mean best/A* {:.4} over {n} seeds, median plan {:.1} ms [{}]",
            sum / n as f64,
            ms.get(ms.len() / 2).copied().unwrap_or(f64::NAN),
            per.join(" ")
        );
    }
}
