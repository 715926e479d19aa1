//! `hgq report FILE.mcap --out DIR [--scenario FILE]`: looks at a recorded run
//! offline (no DDS). Writes
//!
//! - `DIR/mission.png`: the mission like the paper's Fig. 2 (c): the chart (from
//!   the scenario, default paper_2d), the new obstacles (`/hgq/obstacles`) with the
//!   time each was first confirmed, the followed paths (`/hgq/path`) in order, the
//!   path changes at the vehicle's estimated position, the estimated track
//!   (`/hgq/estimate`) and, when recorded, the true track (`/auv/ground_truth`);
//! - `DIR/timeseries.png`: speed, cross-track error (estimate to the current
//!   `/hgq/path`), clearance (true position, else the estimate, to the nearest
//!   charted or confirmed obstacle cell) and estimate error (estimate vs ground
//!   truth) against mission time;
//! - `DIR/summary.json`: duration, path changes, switches (path_selector's last
//!   `/diagnostics`), distance travelled, min clearance, max estimate error,
//!   message counts per topic.
//!
//! Mission time is the recorded `/clock` (sim time) at each message's reception,
//! from the first `/clock`; without `/clock`, the log time from the first message.
//! A missing or corrupt file, a message that does not decode, or a recording
//! without `/hgq/estimate` or `/hgq/path` is an error with exit status 2.

use std::collections::{BTreeMap, BTreeSet};
use std::path::PathBuf;

use clap::Args;
use hgq_core::guidance::distance_to_path;
use hgq_core::smoothing::point_box_distance;
use hgq_core::world::{polyline_length, Point};
use hgq_core::Cell;
use hgq_msgs::diagnostic_msgs::DiagnosticArray;
use hgq_msgs::nav_msgs::{Odometry, Path as PathMsg};
use hgq_msgs::rosgraph_msgs::Clock;
use hgq_msgs::sensor_msgs::PointCloud2;
use hgq_node::convert;
use hgq_node::paths::resolve_data_path;
use hgq_record::RecordedMessage;
use serde::de::DeserializeOwned;
use serde_json::{json, Value};

use crate::common::{load_scenario, num, write_json, CliError, CliResult};
use crate::plots::{report_mission, report_series, Fig2Data, ReportMap, SeriesPanel};

#[derive(Args, Debug, Clone)]
pub struct ReportArgs {
    /// The recording (hgq_record / `sim.sh --record`).
    pub file: PathBuf,
    /// Output folder (created): mission.png, timeseries.png, summary.json.
    #[arg(long)]
    pub out: PathBuf,
    /// The scenario the run used, for the chart (default paper_2d).
    #[arg(long)]
    pub scenario: Option<PathBuf>,
}

/// [`cmd_replay::decode`](crate::cmd_replay::decode), a bad message being bad input
/// (exit status 2).
fn decode<T: DeserializeOwned>(m: &RecordedMessage) -> CliResult<T> {
    crate::cmd_replay::decode(m).map_err(|e| CliError::usage(e.message))
}

fn odom(m: &RecordedMessage) -> CliResult<convert::OdomState> {
    let o: Odometry = decode(m)?;
    convert::odometry_from_msg(&o)
        .map_err(|e| CliError::usage(format!("{} message {}: {e}", m.topic, m.index)))
}

/// Last value of `series` (time-sorted) at or before `t`.
fn at<T: Clone>(series: &[(f64, T)], t: f64) -> Option<T> {
    let i = series.partition_point(|(s, _)| *s <= t);
    (i > 0).then(|| series[i - 1].1.clone())
}

/// What the report computes (the figures and summary.json are drawn from it).
#[derive(Debug, Clone)]
pub struct Report {
    pub summary: Value,
}

pub fn run(args: &ReportArgs) -> CliResult<()> {
    let r = report(args)?;
    println!(
        "report: {} (mission.png, timeseries.png, summary.json)",
        args.out.display()
    );
    println!(
        "{}",
        serde_json::to_string_pretty(&r.summary).unwrap_or_default()
    );
    Ok(())
}

pub fn report(args: &ReportArgs) -> CliResult<Report> {
    let scenario_path = args
        .scenario
        .clone()
        .unwrap_or_else(|| resolve_data_path("launch_scripts/scenarios/paper_2d.yaml"));
    let sc = load_scenario(&scenario_path)?;
    let (msgs, truncated) = hgq_record::read_messages(&args.file)
        .map_err(|e| CliError::usage(format!("{}: {e}", args.file.display())))?;
    let mut counts: BTreeMap<String, u64> = BTreeMap::new();
    for m in &msgs {
        *counts.entry(m.topic.clone()).or_insert(0) += 1;
    }
    let missing: Vec<&str> = ["/hgq/estimate", "/hgq/path"]
        .into_iter()
        .filter(|t| !counts.contains_key(*t))
        .collect();
    if !missing.is_empty() {
        return Err(CliError::usage(format!(
            "{}: no {} messages: not a recording of the suite's planners",
            args.file.display(),
            missing.join(" or ")
        )));
    }
    let world = sc.world();
    let grid = world.grid.clone();
    let charted: Vec<Cell> = world.obstacle_cells();
    let charted_set: BTreeSet<Cell> = charted.iter().copied().collect();

    // Mission time of every message: the last /clock received before it.
    let has_clock = counts.contains_key("/clock");
    let t_log0 = msgs.first().map(|m| m.log_time).unwrap_or(0);
    let mut clock: Option<f64> = None;
    let mut clock0: Option<f64> = None;
    let mut estimate: Vec<(f64, convert::OdomState)> = vec![];
    let mut truth: Vec<(f64, convert::OdomState)> = vec![];
    let mut paths: Vec<(f64, Vec<Point>)> = vec![];
    let mut new_obstacles: Vec<(Point, f64)> = vec![];
    let mut new_cells: BTreeSet<Cell> = BTreeSet::new();
    let mut obstacle_times: Vec<(f64, Vec<Cell>)> = vec![];
    let mut switches_diag: Option<u64> = None;
    for m in &msgs {
        let t = if has_clock {
            match (clock, clock0) {
                (Some(c), Some(c0)) => c - c0,
                _ => 0.0,
            }
        } else {
            (m.log_time - t_log0) as f64 * 1e-9
        };
        match m.topic.as_str() {
            "/clock" => {
                let c: Clock = decode(m)?;
                let s = c.clock.sec as f64 + c.clock.nanosec as f64 * 1e-9;
                clock = Some(s);
                clock0.get_or_insert(s);
            }
            "/hgq/estimate" => estimate.push((t, odom(m)?)),
            "/auv/ground_truth" => truth.push((t, odom(m)?)),
            "/hgq/path" => {
                let p: PathMsg = decode(m)?;
                let pts = convert::path_points(&p)
                    .map_err(|e| CliError::usage(format!("/hgq/path message {}: {e}", m.index)))?;
                paths.push((t, pts));
            }
            "/hgq/obstacles" => {
                let c: PointCloud2 = decode(m)?;
                let (obs, _) = convert::cloud_to_obstacles(&c).map_err(|e| {
                    CliError::usage(format!("/hgq/obstacles message {}: {e}", m.index))
                })?;
                let mut cells = vec![];
                for o in obs {
                    let Some(cell) = grid.cell_of(&o.mean) else {
                        continue;
                    };
                    cells.push(cell);
                    if !charted_set.contains(&cell) && new_cells.insert(cell) {
                        new_obstacles.push((o.mean, t));
                    }
                }
                obstacle_times.push((t, cells));
            }
            "/diagnostics" => {
                let d: DiagnosticArray = decode(m)?;
                for s in &d.status {
                    if s.name.ends_with("path_selector") {
                        if let Some(kv) = s.values.iter().find(|kv| kv.key == "switches") {
                            switches_diag = kv.value.parse::<u64>().ok().or(switches_diag);
                        }
                    }
                }
            }
            _ => {}
        }
    }
    if estimate.is_empty() || paths.is_empty() {
        return Err(CliError::usage(format!(
            "{}: /hgq/estimate or /hgq/path has no usable message",
            args.file.display()
        )));
    }

    // The followed paths: a new one where the recorded path changed.
    let mut followed: Vec<(f64, Vec<Point>)> = vec![];
    for (t, p) in &paths {
        if p.is_empty() {
            continue;
        }
        if followed.last().map(|(_, q)| q != p).unwrap_or(true) {
            followed.push((*t, p.clone()));
        }
    }
    let est_pos: Vec<(f64, Point)> = estimate.iter().map(|(t, s)| (*t, s.position)).collect();
    let switch_points: Vec<Point> = followed
        .iter()
        .skip(1)
        .filter_map(|(t, _)| at(&est_pos, *t).or_else(|| est_pos.first().map(|e| e.1)))
        .collect();

    // Time series.
    let true_pos: Vec<(f64, Point)> = truth.iter().map(|(t, s)| (*t, s.position)).collect();
    let speed_est: Vec<(f64, f64)> = estimate
        .iter()
        .map(|(t, s)| (*t, s.velocity_body.norm()))
        .collect();
    let speed_true: Vec<(f64, f64)> = truth
        .iter()
        .map(|(t, s)| (*t, s.velocity_body.norm()))
        .collect();
    let cross_track: Vec<(f64, f64)> = est_pos
        .iter()
        .filter_map(|(t, p)| at(&followed, *t).map(|path| (*t, distance_to_path(&path, p))))
        .collect();
    let clearance_of = |t: f64, p: &Point| -> f64 {
        let confirmed = at(&obstacle_times, t).unwrap_or_default();
        charted
            .iter()
            .chain(confirmed.iter())
            .map(|c| point_box_distance(&world, *c, p))
            .fold(f64::INFINITY, f64::min)
    };
    let track: &[(f64, Point)] = if true_pos.is_empty() {
        &est_pos
    } else {
        &true_pos
    };
    let clearance: Vec<(f64, f64)> = track
        .iter()
        .map(|(t, p)| (*t, clearance_of(*t, p)))
        .filter(|(_, c)| c.is_finite())
        .collect();
    let est_error: Vec<(f64, f64)> = est_pos
        .iter()
        .filter_map(|(t, p)| at(&true_pos, *t).map(|q| (*t, (p - q).norm())))
        .collect();

    std::fs::create_dir_all(&args.out)
        .map_err(|e| CliError::failure(format!("creating {}: {e}", args.out.display())))?;
    let plot_err =
        |what: &str, e: crate::plots::PlotError| CliError::failure(format!("drawing {what}: {e}"));
    let est_track: Vec<Point> = est_pos.iter().map(|e| e.1).collect();
    let true_track: Vec<Point> = true_pos.iter().map(|e| e.1).collect();
    let duration = if has_clock {
        match (clock, clock0) {
            (Some(c), Some(c0)) => c - c0,
            _ => 0.0,
        }
    } else {
        (msgs.last().map(|m| m.log_time).unwrap_or(t_log0) - t_log0) as f64 * 1e-9
    };
    let map = ReportMap {
        d: Fig2Data {
            grid: grid.clone(),
            blocks: sc.block_grid(),
            obstacles: charted.clone(),
            new_obstacles: new_obstacles.iter().map(|o| o.0).collect(),
            route: vec![],
            start: sc.site.start,
            goal: sc.site.goal,
            path_set: vec![],
            actual: est_track.clone(),
            followed: followed.iter().map(|f| f.1.clone()).collect(),
            switches: switch_points.clone(),
        },
        confirmed_s: new_obstacles.iter().map(|o| o.1).collect(),
        truth: true_track.clone(),
        title: format!(
            "{}: {:.0} s, {} followed paths, {} new obstacles",
            sc.site.name,
            duration,
            followed.len(),
            new_obstacles.len()
        ),
    };
    report_mission(&args.out.join("mission.png"), &map).map_err(|e| plot_err("mission.png", e))?;
    let mut speed = vec![("estimate".to_string(), speed_est)];
    if !speed_true.is_empty() {
        speed.push(("true".to_string(), speed_true));
    }
    let panels = [
        SeriesPanel {
            title: "speed".into(),
            y_desc: "m/s".into(),
            curves: speed,
        },
        SeriesPanel {
            title: "cross-track error (estimate to the current /hgq/path)".into(),
            y_desc: "m".into(),
            curves: vec![("cross-track".into(), cross_track.clone())],
        },
        SeriesPanel {
            title: format!(
                "clearance ({} position to the nearest charted or confirmed obstacle cell)",
                if true_pos.is_empty() {
                    "estimated"
                } else {
                    "true"
                }
            ),
            y_desc: "m".into(),
            curves: vec![("clearance".into(), clearance.clone())],
        },
        SeriesPanel {
            title: if true_pos.is_empty() {
                "estimate error (no /auv/ground_truth recorded)".into()
            } else {
                "estimate error (|estimate - ground truth|)".into()
            },
            y_desc: "m".into(),
            curves: vec![("estimate error".into(), est_error.clone())],
        },
    ];
    report_series(&args.out.join("timeseries.png"), &panels)
        .map_err(|e| plot_err("timeseries.png", e))?;

    let max_of = |v: &[(f64, f64)]| v.iter().map(|x| x.1).fold(f64::NAN, f64::max);
    let min_of = |v: &[(f64, f64)]| v.iter().map(|x| x.1).fold(f64::NAN, f64::min);
    let summary = json!({
        "file": args.file.display().to_string(),
        "truncated": truncated,
        "scenario": sc.site.name,
        "time_base": if has_clock { "/clock" } else { "log time" },
        "duration_s": num(duration),
        "path_messages": paths.len(),
        "followed_paths": followed.len(),
        "path_changes": followed.len().saturating_sub(1),
        "path_change_times_s": followed.iter().skip(1).map(|f| num(f.0)).collect::<Vec<_>>(),
        "switches": switches_diag,
        "new_obstacles": new_obstacles.len(),
        "new_obstacle_confirmed_s": new_obstacles.iter().map(|o| num(o.1)).collect::<Vec<_>>(),
        "distance_m": num(polyline_length(if true_track.is_empty() { &est_track } else { &true_track })),
        "distance_from": if true_track.is_empty() { "/hgq/estimate" } else { "/auv/ground_truth" },
        "min_clearance_m": num(min_of(&clearance)),
        "max_cross_track_m": num(max_of(&cross_track)),
        "max_estimate_error_m": num(max_of(&est_error)),
        "ground_truth": !true_track.is_empty(),
        "message_counts": counts,
    });
    write_json(&args.out.join("summary.json"), &summary)?;
    Ok(Report { summary })
}
