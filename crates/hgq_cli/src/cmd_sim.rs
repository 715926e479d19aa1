//! `hgq sim --scenario FILE [--seed N] [--seeds N] [--no-noise] [--json FILE]`:
//! closed-loop missions in one process (`hgq_sim::mission::run_mission`: the
//! simulated AUV and sonar against the scenario's true world, the two planning
//! levels making the nodes' library calls).
//!
//! Prints a human summary on stdout. `--json FILE` (`-` for stdout) writes
//! `{"reached_goal", "collisions", "switches", "path_length", "min_clearance",
//! "mission_s", ...}`. With `--seeds N` (seeds `seed .. seed + N`) the top-level
//! keys summarise all runs (reached_goal: every run reached it; collisions: total;
//! switches, path_length, mission_s: medians; min_clearance: the smallest), with
//! `"aggregate"` and the per-seed `"runs"` beside them.

use crate::common::{
    bar, load_scenario, num, point_json, points_json, print_stdout, write_json, CliError, CliResult,
};
use clap::Args;
use hgq_core::mission::{PeerPlanner, SelectorConfig};
use hgq_core::stats::{median, percentile};
use hgq_core::Grid;
use hgq_sim::mission::{run_mission, MissionConfig, MissionReport};
use hgq_sim::Scenario;
use rayon::prelude::*;
use serde_json::{json, Value};
use std::path::PathBuf;

/// Arguments of `hgq sim`.
#[derive(Debug, Clone, Args)]
pub struct SimArgs {
    /// Scenario YAML (ARCHITECTURE "Files").
    #[arg(long, value_name = "FILE")]
    pub scenario: PathBuf,
    /// Seed of the vehicle's and the sonar's noise (the first seed with --seeds).
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Run this many missions, seeds `seed .. seed + N`, and aggregate them.
    #[arg(long, value_name = "N", value_parser = clap::value_parser!(u64).range(1..))]
    pub seeds: Option<u64>,
    /// Noise-free vehicle and sonar (no current, drift, misses, false positives).
    #[arg(long)]
    pub no_noise: bool,
    /// Give up after this much simulated time, s.
    #[arg(long, value_name = "S", default_value_t = 600.0)]
    pub max_time: f64,
    /// Write the results as JSON to FILE (`-`: stdout).
    #[arg(long, value_name = "FILE")]
    pub json: Option<PathBuf>,
    /// Leave the decimated trajectory and the followed paths out of the JSON.
    #[arg(long)]
    pub brief: bool,
    /// The path follower's settings (the fields of hgq_core's `SelectorConfig`, as
    /// YAML; those not given keep their defaults), e.g. `desired_clearance_m: 1.0`.
    #[arg(long, value_name = "FILE")]
    pub selector: Option<PathBuf>,
    /// Every new obstacle that appears when the vehicle comes near (`near_m` in the
    /// scenario) appears at this distance instead, m: the close-appearance
    /// variants of a scenario without editing it (e.g. `--near-m 2.0`).
    #[arg(long, value_name = "M")]
    pub near_m: Option<f64>,
    /// Missions run in parallel on this many threads (default: every core).
    /// Results do not depend on it: each mission is deterministic under its seed.
    #[arg(long, value_name = "N", value_parser = clap::value_parser!(u64).range(1..))]
    pub jobs: Option<u64>,
    /// The lower level's planner: `hgq` (the method), `astar` (A* replanning on
    /// every map change), `dstar_lite` (D* Lite repairs); several, comma-separated,
    /// run the same missions with each and print them side by side.
    #[arg(
        long,
        value_name = "P[,P...]",
        value_delimiter = ',',
        default_value = "hgq"
    )]
    pub planner: Vec<String>,
}

/// A `--planner` name.
fn peer_planner(name: &str) -> CliResult<PeerPlanner> {
    match name {
        "hgq" => Ok(PeerPlanner::Hgq),
        "astar" => Ok(PeerPlanner::Astar),
        "dstar_lite" => Ok(PeerPlanner::DstarLite),
        other => Err(CliError::usage(format!(
            "--planner: unknown planner {other:?} (hgq, astar, dstar_lite)"
        ))),
    }
}

/// Reads a `SelectorConfig` from YAML; an unknown key or a bad value names itself.
fn load_selector(path: &std::path::Path) -> CliResult<SelectorConfig> {
    let text = std::fs::read_to_string(path)
        .map_err(|e| CliError::usage(format!("--selector {}: {e}", path.display())))?;
    if text.trim().is_empty() {
        return Ok(SelectorConfig::default());
    }
    serde_yaml::from_str(&text)
        .map_err(|e| CliError::usage(format!("--selector {}: {e}", path.display())))
}

/// The mission settings of `hgq sim` for one seed.
pub fn mission_config(seed: u64, noise: bool, max_time_s: f64) -> MissionConfig {
    MissionConfig {
        seed,
        noise,
        max_time_s,
        ..MissionConfig::default()
    }
}

/// Runs one mission with a progress bar over simulated time.
pub fn run_one(sc: &Scenario, cfg: &MissionConfig, label: &str) -> CliResult<MissionReport> {
    let pb = bar(cfg.max_time_s.ceil().max(1.0) as u64, label);
    let r = run_mission(sc, cfg, &mut |t, d| {
        pb.set_position(t as u64);
        pb.set_message(format!("t {t:.0} s, {d:.1} m to goal"));
    });
    pb.finish_and_clear();
    r.map_err(|e| {
        CliError::failure(format!(
            "mission on {} (seed {}): {e}",
            sc.site.name, cfg.seed
        ))
    })
}

/// The JSON of one mission report: the summary keys, then the geometry unless
/// `brief`.
pub fn report_json(grid: &Grid, r: &MissionReport, brief: bool) -> Value {
    let mut v = json!({
        "scenario": r.scenario,
        "seed": r.seed,
        "reached_goal": r.reached_goal,
        "phase": r.phase,
        "reason": r.reason,
        "collisions": r.collisions,
        "switches": r.switches,
        "relearns": r.relearns,
        "new_obstacles": r.new_obstacles,
        "path_length": r.path_length,
        "min_clearance": num(r.min_clearance),
        "mission_s": r.mission_s,
        "astar_length": r.astar_length.map(num),
        "routes": r.routes,
        "max_estimate_error_m": num(r.max_estimate_error_m),
        "tentative_taken": r.reaction.tentative_taken,
        "tentative_dropped": r.reaction.tentative_dropped,
        "false_alarm_switches": r.reaction.false_alarm_switches,
        "slowdown_ticks": r.reaction.slowdown_ticks,
        "stop_ticks": r.reaction.stop_ticks,
        "guard_ticks": r.reaction.guard_ticks,
        "recoveries": r.reaction.recoveries,
        "reaction_s": r.reaction_s,
        "plan_compute_ms": r.plan_compute_ms,
        "peer_expanded": r.peer_expanded,
        "contacts": r.contacts.iter().map(|c| json!({
            "t": c.t,
            "position": point_json(grid, &c.position),
            "cell": &c.cell[..grid.dims],
            "known": c.known,
            "since_appeared_s": c.since_appeared_s,
            "estimate_error_m": num(c.estimate_error_m),
            "cross_track_m": num(c.cross_track_m),
            "estimate_cross_track_m": num(c.estimate_cross_track_m),
            "line_clearance_m": num(c.line_clearance_m),
            "line_near": points_json(grid, &c.line_near),
            "known_near": c.known_near.iter().map(|k| &k[..grid.dims]).collect::<Vec<_>>(),
        })).collect::<Vec<_>>(),
    });
    if !brief {
        let dims = grid.dims;
        v["route"] = r
            .route
            .iter()
            .map(|b| crate::common::block_json(dims, b))
            .collect();
        v["trajectory"] = points_json(grid, &r.trajectory);
        v["followed"] = r.followed.iter().map(|p| points_json(grid, p)).collect();
        v["switch_points"] = r
            .switch_points
            .iter()
            .map(|p| point_json(grid, p))
            .collect();
        v["new_obstacle_points"] = r
            .new_obstacle_points
            .iter()
            .map(|p| point_json(grid, p))
            .collect();
        v["path_set"] = r.path_set.iter().map(|p| points_json(grid, p)).collect();
    }
    v
}

/// The human summary of one mission.
pub fn summary_line(r: &MissionReport) -> String {
    format!(
        "seed {:>3}: {}  t {:.1} s  path {:.1} m  switches {}  collisions {}  min clearance {}{}",
        r.seed,
        if r.reached_goal {
            "reached goal"
        } else {
            "NOT reached "
        },
        r.mission_s,
        r.path_length,
        r.switches,
        r.collisions,
        if r.min_clearance.is_finite() {
            format!("{:.2} m", r.min_clearance)
        } else {
            "none in range".into()
        },
        r.reason
            .as_ref()
            .map(|s| format!("  ({s})"))
            .unwrap_or_default(),
    )
}

/// What the aggregate of several missions is made of, per mission: read from a
/// [`MissionReport`] (`hgq sim`) or from a run of an `hgq sim --json` file
/// (`hgq merge`), so both aggregate with one rule.
#[derive(Debug, Clone, PartialEq)]
pub struct RunSummary {
    pub scenario: String,
    pub seed: u64,
    pub reached_goal: bool,
    pub collisions: u64,
    pub switches: u64,
    pub path_length: f64,
    pub mission_s: f64,
    /// Infinite when nothing was measured (`null` in the JSON).
    pub min_clearance: f64,
    pub false_alarm_switches: u64,
    pub tentative_taken: u64,
    pub stop_ticks: u64,
    pub recoveries: u64,
    pub reaction_s: Vec<f64>,
    pub plan_compute_ms: Vec<f64>,
}

impl From<&MissionReport> for RunSummary {
    fn from(r: &MissionReport) -> Self {
        RunSummary {
            scenario: r.scenario.clone(),
            seed: r.seed,
            reached_goal: r.reached_goal,
            collisions: r.collisions as u64,
            switches: r.switches,
            path_length: r.path_length,
            mission_s: r.mission_s,
            min_clearance: r.min_clearance,
            false_alarm_switches: r.reaction.false_alarm_switches,
            tentative_taken: r.reaction.tentative_taken,
            stop_ticks: r.reaction.stop_ticks,
            recoveries: r.reaction.recoveries,
            reaction_s: r.reaction_s.clone(),
            plan_compute_ms: r.plan_compute_ms.clone(),
        }
    }
}

impl RunSummary {
    /// One run of an `hgq sim --json` file ([`report_json`]); `Err` names the
    /// missing or mistyped key.
    pub fn from_json(v: &Value) -> Result<RunSummary, String> {
        let u = |k: &str| {
            v[k].as_u64()
                .ok_or_else(|| format!("run key {k:?} is not a count"))
        };
        let f = |k: &str| {
            v[k].as_f64()
                .ok_or_else(|| format!("run key {k:?} is not a number"))
        };
        let list = |k: &str| -> Result<Vec<f64>, String> {
            v[k].as_array()
                .ok_or_else(|| format!("run key {k:?} is not a list"))?
                .iter()
                .map(|x| {
                    x.as_f64()
                        .ok_or_else(|| format!("run key {k:?} holds a non-number"))
                })
                .collect()
        };
        Ok(RunSummary {
            scenario: v["scenario"]
                .as_str()
                .ok_or("run key \"scenario\" is not a string")?
                .to_string(),
            seed: u("seed")?,
            reached_goal: v["reached_goal"]
                .as_bool()
                .ok_or("run key \"reached_goal\" is not a bool")?,
            collisions: u("collisions")?,
            switches: u("switches")?,
            path_length: f("path_length")?,
            mission_s: f("mission_s")?,
            min_clearance: if v["min_clearance"].is_null() {
                f64::INFINITY
            } else {
                f("min_clearance")?
            },
            false_alarm_switches: u("false_alarm_switches")?,
            tentative_taken: u("tentative_taken")?,
            stop_ticks: u("stop_ticks")?,
            recoveries: u("recoveries")?,
            reaction_s: list("reaction_s")?,
            plan_compute_ms: list("plan_compute_ms")?,
        })
    }
}

/// Aggregate over several missions.
pub fn aggregate_json(runs: &[RunSummary]) -> Value {
    let n = runs.len();
    let reached = runs.iter().filter(|r| r.reached_goal).count();
    let f = |get: fn(&RunSummary) -> f64| runs.iter().map(get).collect::<Vec<_>>();
    let switches = f(|r| r.switches as f64);
    let reactions: Vec<f64> = runs
        .iter()
        .flat_map(|r| r.reaction_s.iter().copied())
        .collect();
    let computes: Vec<f64> = runs
        .iter()
        .flat_map(|r| r.plan_compute_ms.iter().copied())
        .collect();
    let min_or_nan = |v: &[f64]| v.iter().copied().fold(f64::INFINITY, f64::min);
    let max_or_nan = |v: &[f64]| v.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    json!({
        "runs": n,
        "reached": reached,
        "success_rate": if n == 0 { 0.0 } else { reached as f64 / n as f64 },
        "collisions_total": runs.iter().map(|r| r.collisions).sum::<u64>(),
        "runs_with_collisions": runs.iter().filter(|r| r.collisions > 0).count(),
        "switches_min": num(min_or_nan(&switches)),
        "switches_median": num(median(&switches)),
        "switches_max": num(max_or_nan(&switches)),
        "path_length_median": num(median(&f(|r| r.path_length))),
        "mission_s_median": num(median(&f(|r| r.mission_s))),
        "min_clearance_min": num(min_or_nan(&f(|r| r.min_clearance))),
        "false_alarm_switches_total": runs.iter().map(|r| r.false_alarm_switches).sum::<u64>(),
        "false_alarm_switches_median": num(median(&f(|r| r.false_alarm_switches as f64))),
        "tentative_taken_total": runs.iter().map(|r| r.tentative_taken).sum::<u64>(),
        "stop_ticks_total": runs.iter().map(|r| r.stop_ticks).sum::<u64>(),
        "recoveries_total": runs.iter().map(|r| r.recoveries).sum::<u64>(),
        "reaction_s_p50": num(percentile(&reactions, 0.5)),
        "reaction_s_p95": num(percentile(&reactions, 0.95)),
        "reaction_s_max": num(max_or_nan(&reactions)),
        "reactions": reactions.len(),
        "plan_compute_ms_p50": num(percentile(&computes, 0.5)),
        "plan_compute_ms_p95": num(percentile(&computes, 0.95)),
        "path_length_mean": num(f(|r| r.path_length).iter().sum::<f64>() / n.max(1) as f64),
    })
}

/// [`aggregate_json`] of mission reports.
pub fn aggregate_reports(runs: &[MissionReport]) -> Value {
    aggregate_json(&runs.iter().map(RunSummary::from).collect::<Vec<_>>())
}

/// The top-level keys of a multi-run `hgq sim --json` file: every run reached the
/// goal, total collisions, medians of switches, path length and mission time, the
/// smallest clearance, and the aggregate.
pub fn summary_json(scenario: &str, noise: bool, runs: &[RunSummary]) -> Value {
    let agg = aggregate_json(runs);
    let f = |get: fn(&RunSummary) -> f64| runs.iter().map(get).collect::<Vec<_>>();
    json!({
        "scenario": scenario,
        "noise": noise,
        "reached_goal": runs.iter().all(|r| r.reached_goal),
        "collisions": runs.iter().map(|r| r.collisions).sum::<u64>(),
        "switches": num(median(&f(|r| r.switches as f64))),
        "path_length": num(median(&f(|r| r.path_length))),
        "min_clearance": agg["min_clearance_min"].clone(),
        "mission_s": num(median(&f(|r| r.mission_s))),
        "aggregate": agg,
    })
}

/// Missions for seeds `args.seed ..` (`args.seeds` of them) in parallel on
/// `args.jobs` threads (each is deterministic under its seed), in seed order.
fn run_seeds(
    args: &SimArgs,
    sc: &Scenario,
    cfg_for: &(dyn Fn(u64) -> MissionConfig + Sync),
) -> CliResult<Vec<MissionReport>> {
    let n = args.seeds.unwrap_or(1);
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(args.jobs.unwrap_or(0) as usize)
        .build()
        .map_err(|e| CliError::failure(format!("thread pool: {e}")))?;
    let outer = bar(n, "missions");
    let runs = pool.install(|| {
        (0..n)
            .into_par_iter()
            .map(|k| {
                let seed = args.seed.wrapping_add(k);
                let r = run_mission(sc, &cfg_for(seed), &mut |_, _| {}).map_err(|e| {
                    CliError::failure(format!("mission on {} (seed {seed}): {e}", sc.site.name))
                });
                outer.inc(1);
                r
            })
            .collect::<CliResult<Vec<_>>>()
    });
    outer.finish_and_clear();
    runs
}

/// The same missions with each planner in `planners`: one table row and one
/// aggregate each (`{"planners": {name: aggregate}}` with `--json`).
fn compare_planners(
    args: &SimArgs,
    sc: &Scenario,
    base: SelectorConfig,
    planners: &[PeerPlanner],
) -> CliResult<()> {
    let n = args.seeds.unwrap_or(1);
    let mut text = format!(
        "scenario {}, {} mission(s) per planner, seeds {}..{}\n\n| planner | reached | runs with a contact | median mission s | mean path m | switches median | plan compute per path change p50 / p95 ms | reaction p50 / p95 s |\n|---|---|---|---|---|---|---|---|\n",
        sc.site.name,
        n,
        args.seed,
        args.seed + n - 1
    );
    let mut all = serde_json::Map::new();
    for p in planners {
        let cfg_for = |seed: u64| {
            let mut cfg = mission_config(seed, !args.no_noise, args.max_time);
            cfg.selector = SelectorConfig {
                planner: *p,
                ..base.clone()
            };
            cfg
        };
        let runs = run_seeds(args, sc, &cfg_for)?;
        let a = aggregate_reports(&runs);
        let name = serde_json::to_value(p)
            .ok()
            .and_then(|v| v.as_str().map(str::to_string))
            .unwrap_or_default();
        let g = |k: &str| a[k].as_f64().unwrap_or(f64::NAN);
        text.push_str(&format!(
            "| {name} | {}/{} | {} | {:.1} | {:.1} | {} | {:.3} / {:.3} | {:.2} / {:.2} |\n",
            a["reached"],
            a["runs"],
            a["runs_with_collisions"],
            g("mission_s_median"),
            g("path_length_mean"),
            a["switches_median"],
            g("plan_compute_ms_p50"),
            g("plan_compute_ms_p95"),
            g("reaction_s_p50"),
            g("reaction_s_p95"),
        ));
        all.insert(name, a);
    }
    print_stdout(text.trim_end())?;
    if let Some(path) = &args.json {
        write_json(path, &json!({"scenario": sc.site.name, "planners": all}))?;
    }
    Ok(())
}

/// Runs `hgq sim`.
pub fn run(args: &SimArgs) -> CliResult<()> {
    if !(args.max_time.is_finite() && args.max_time > 0.0) {
        return Err(CliError::usage(format!(
            "--max-time must be a positive number of seconds, got {}",
            args.max_time
        )));
    }
    let sc = load_scenario(&args.scenario)?;
    let sc = match args.near_m {
        Some(d) => sc.with_near_m(d).ok_or_else(|| {
            CliError::usage(format!(
                "--near-m must be a positive distance in metres, got {d}"
            ))
        })?,
        None => sc,
    };
    let selector = args.selector.as_deref().map(load_selector).transpose()?;
    let planners = args
        .planner
        .iter()
        .map(|p| peer_planner(p.trim()))
        .collect::<CliResult<Vec<_>>>()?;
    if planners.len() > 1 {
        return compare_planners(args, &sc, selector.unwrap_or_default(), &planners);
    }
    let selector = Some(SelectorConfig {
        planner: planners.first().copied().unwrap_or_default(),
        ..selector.unwrap_or_default()
    });
    let noise = !args.no_noise;
    let n = args.seeds.unwrap_or(1);
    let cfg_for = |seed: u64| {
        let mut cfg = mission_config(seed, noise, args.max_time);
        if let Some(sel) = &selector {
            cfg.selector = sel.clone();
        }
        cfg
    };
    let runs: Vec<MissionReport> = if n == 1 {
        vec![run_one(
            &sc,
            &cfg_for(args.seed),
            &format!("{} seed {}", sc.site.name, args.seed),
        )?]
    } else {
        run_seeds(args, &sc, &cfg_for)?
    };
    let mut text = format!(
        "scenario {} ({}), {} noise, {} mission(s)\n",
        sc.site.name,
        args.scenario.display(),
        if noise { "with" } else { "without" },
        runs.len()
    );
    for r in &runs {
        text.push_str(&summary_line(r));
        text.push('\n');
    }
    let summaries: Vec<RunSummary> = runs.iter().map(RunSummary::from).collect();
    let agg = aggregate_json(&summaries);
    if runs.len() > 1 {
        text.push_str(&format!(
            "reached goal {}/{} ({:.0} %), collisions {} in total, switches min/median/max {}/{}/{}",
            agg["reached"],
            agg["runs"],
            100.0 * agg["success_rate"].as_f64().unwrap_or(0.0),
            agg["collisions_total"],
            agg["switches_min"],
            agg["switches_median"],
            agg["switches_max"],
        ));
    }
    print_stdout(text.trim_end())?;
    if let Some(path) = &args.json {
        let v = if runs.len() == 1 {
            report_json(&sc.site.grid, &runs[0], args.brief)
        } else {
            let mut v = summary_json(&sc.site.name, noise, &summaries);
            v["runs"] = runs
                .iter()
                .map(|r| report_json(&sc.site.grid, r, args.brief))
                .collect();
            v
        };
        write_json(path, &v)?;
    }
    Ok(())
}
