//! Figures of `run_mission` over many noisy seeds (not a test):
//!
//! ```text
//! cargo run --release -p hgq_sim --example missions -- [SCENARIO.yaml] [SEEDS] [--quiet]
//! ```
//!
//! Prints one line per seed and a summary: success rate, collisions, switches
//! min/median/max, mission time, path length against A*, min clearance.

use hgq_core::stats::median;
use hgq_sim::mission::{run_mission, MissionConfig};
use hgq_sim::scenario::Scenario;

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let quiet = args.iter().any(|a| a == "--quiet");
    let pos: Vec<&String> = args.iter().filter(|a| !a.starts_with("--")).collect();
    let path = pos.first().map(|s| s.to_string()).unwrap_or_else(|| {
        concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/../../launch_scripts/scenarios/paper_2d.yaml"
        )
        .to_string()
    });
    let seeds: u64 = pos.get(1).and_then(|s| s.parse().ok()).unwrap_or(20);
    let noise = !args.iter().any(|a| a == "--noise-free");
    let mut sc = Scenario::load(&path).expect("scenario");
    // Ablations for diagnosis: HGQ_NO_DRIFT=1 zeroes the odometry drift,
    // HGQ_NO_CURRENT=1 the current and gusts.
    if std::env::var("HGQ_NO_DRIFT").is_ok() {
        sc.vehicle.odom_drift_sigma = 0.0;
    }
    if std::env::var("HGQ_NO_CURRENT").is_ok() {
        sc.vehicle.current = vec![0.0; 3];
        sc.vehicle.gust_sigma = 0.0;
    }
    let (mut ok, mut coll, mut sw, mut t, mut ratio, mut clr) =
        (0, 0u32, vec![], vec![], vec![], vec![]);
    for seed in 1..=seeds {
        let mut cfg = MissionConfig {
            seed,
            noise,
            ..Default::default()
        };
        // HGQ_SELECTOR='{...}' (YAML/JSON) overrides the selector settings, for tuning.
        if let Ok(js) = std::env::var("HGQ_SELECTOR") {
            cfg.selector = serde_yaml::from_str(&js).expect("HGQ_SELECTOR");
        }
        let r = run_mission(&sc, &cfg, &mut |_, _| {}).expect("mission");
        if !quiet {
            println!(
                "seed {seed:2}: reached {} t {:6.1} s len {:5.1} m (A* {:5.1}) switches {} relearns {} collisions {} clearance {:.2} m new {} {:?}",
                r.reached_goal,
                r.mission_s,
                r.path_length,
                r.astar_length.unwrap_or(f64::NAN),
                r.switches,
                r.relearns,
                r.collisions,
                r.min_clearance,
                r.new_obstacles,
                r.reason
            );
        }
        ok += r.reached_goal as usize;
        coll += r.collisions;
        sw.push(r.switches as f64);
        if r.reached_goal {
            t.push(r.mission_s);
            if let Some(a) = r.astar_length {
                ratio.push(r.path_length / a);
            }
        }
        clr.push(r.min_clearance);
    }
    let (smin, smax) = (
        sw.iter().copied().fold(f64::INFINITY, f64::min),
        sw.iter().copied().fold(0.0, f64::max),
    );
    let at_least_3 = sw.iter().filter(|s| **s >= 3.0).count();
    let cmin = clr.iter().copied().fold(f64::INFINITY, f64::min);
    let tmax = t.iter().copied().fold(0.0, f64::max);
    println!(
        "{} seeds: reached {ok}/{seeds}, collisions {coll}, switches min/median/max {smin}/{}/{smax} (>= 3 on {at_least_3}), \
         mission_s median {:.1} max {tmax:.1}, path/A* median {:.2}, min clearance min {cmin:.2} median {:.2} m",
        seeds,
        median(&sw),
        median(&t),
        median(&ratio),
        median(&clr),
    );
}
