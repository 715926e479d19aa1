//! `hgq_monitor`: follows a mission on the ROS graph, prints a progress line about
//! once per second and exits with the mission's verdict (used by
//! `launch_scripts/sim.sh`).
//!
//! ```text
//! hgq_monitor [--timeout-s S] [--stall-s S] [--goal X,Y[,Z]] [--forever] [--period-s S]
//!             [--ros-args -p use_sim_time:=true ...]
//! ```
//!
//! Subscribes `/diagnostics` (reliable), `/auv/ground_truth` (best effort) and
//! `/hgq/path` (reliable, transient local).
//!
//! # The diagnostics contract
//!
//! Every node publishes `diagnostic_msgs/DiagnosticArray` on `/diagnostics`
//! (reliable, volatile, depth 10) at least once per second and at once when a
//! value below changes. Statuses are found by name: the exact name, or a
//! namespaced `/ns/name`, or diagnostic_updater's `name: task`. Values are
//! strings; numbers in plain decimal.
//!
//! | status name | key | value |
//! |---|---|---|
//! | `path_selector` | `phase` | one of `waiting` (no goal/route yet), `planning`, `following`, `switching`, `relearning`, `reached`, `unreachable` |
//! | `path_selector` | `switches` | paths switched so far (integer) |
//! | `path_selector` | `distance_to_goal_m` | from the estimated position (float, m) |
//! | `path_selector` | `reason` | why, when `phase` is `unreachable` (free text; may be empty otherwise) |
//! | `auv_sim` | `collisions` | collision events so far (integer) |
//! | `auv_sim` | `min_clearance_m` | smallest vehicle-centre-to-obstacle distance so far (float, m; capped at 10) |
//!
//! The monitor only interprets `reached` and `unreachable`; other phases are
//! printed as they come. `level` and `message` are for humans (rqt) and are not
//! read. auv_sim also sends `colliding`, `sim_time_s`, `pending_obstacles`,
//! `spawned_obstacles`, `bad_commands`.
//!
//! # Verdict and exit status
//!
//! | status | when |
//! |---|---|
//! | 0 | `phase == reached` |
//! | 1 | bad command line, or the node could not start |
//! | 2 | `phase == unreachable` (the `reason` is printed) |
//! | 3 | auv_sim reports `collisions > 0` (checked first) |
//! | 4 | mission time reached `--timeout-s` (default 600; 0 = never) |
//! | 5 | nothing on /diagnostics or /auv/ground_truth for `--stall-s` wall seconds (default 30; 0 = never) |
//! | 130 | SIGINT/SIGTERM before a verdict (0 after one with `--forever`) |
//!
//! Mission time is sim time (/clock, or the ground-truth stamp if later) when
//! `use_sim_time` is true, else wall time since the monitor started. With
//! `--forever` the monitor reports the verdict and keeps printing until
//! SIGINT/SIGTERM. The distance shown is from the true position to the goal (the
//! last pose of /hgq/path, or `--goal`) when ground truth is available, else
//! path_selector's `distance_to_goal_m`.

#[path = "hgq_monitor/state.rs"]
mod state;

use std::io::Write;
use std::time::{Duration, Instant};

use clap::Parser;
use futures::StreamExt;
use hgq_msgs::diagnostic_msgs::DiagnosticArray;
use hgq_msgs::nav_msgs::{Odometry, Path};
use hgq_node::{limits, parse_args, qos, HgqNode};
use state::{parse_goal, Mission, Verdict};

/// Follows an hgq mission and exits with its verdict (see the crate docs).
#[derive(Debug, Parser)]
#[command(name = "hgq_monitor", version)]
struct Cli {
    /// Give up after this much mission time (sim seconds with use_sim_time); 0 = never.
    #[arg(long, default_value_t = 600.0)]
    timeout_s: f64,
    /// Give up when nothing arrives on /diagnostics or /auv/ground_truth for this
    /// many wall seconds; 0 = never.
    #[arg(long, default_value_t = 30.0)]
    stall_s: f64,
    /// The goal for the distance shown, X,Y[,Z] in map (default: the path's last pose).
    #[arg(long, value_parser = parse_goal)]
    goal: Option<[f64; 3]>,
    /// Keep running after the verdict until SIGINT/SIGTERM.
    #[arg(long)]
    forever: bool,
    /// Seconds between progress lines (wall time).
    #[arg(long, default_value_t = 1.0)]
    period_s: f64,
}

fn say(line: &str) {
    let mut out = std::io::stdout().lock();
    let _ = writeln!(out, "[hgq_monitor] {line}");
    let _ = out.flush();
}

async fn run() -> Result<i32, Box<dyn std::error::Error>> {
    let argv: Vec<String> = std::env::args().collect();
    let (_, user) = parse_args(argv.clone())?;
    let cli = Cli::parse_from(user);
    if !(cli.period_s.is_finite() && cli.period_s > 0.0) {
        return Err(format!("--period-s must be > 0, got {}", cli.period_s).into());
    }

    let node = HgqNode::builder("hgq_monitor").args(argv).build()?;
    let diag_sub = node.subscription::<DiagnosticArray>("/diagnostics", qos::diagnostics())?;
    let truth_sub = node.subscription::<Odometry>("auv/ground_truth", qos::sensor_data())?;
    let path_sub = node.subscription_limited::<Path>(
        "hgq/path",
        qos::latched(),
        limits::path(limits::MAX_PATH_POSES),
    )?;
    let mut diags = Box::pin(diag_sub.async_stream());
    let mut truths = Box::pin(truth_sub.async_stream());
    let mut paths = Box::pin(path_sub.async_stream());

    let started = Instant::now();
    let mut last_heard = Instant::now();
    let mut mission = Mission::new(cli.goal).in_namespace(node.namespace());
    let mut verdict: Option<Verdict> = None;
    let mut tick = tokio::time::interval(Duration::from_secs_f64(cli.period_s));
    let clock = node.clock().clone();
    let mission_time = |m: &Mission| {
        if clock.is_sim() {
            clock.now_secs().max(m.truth_time.unwrap_or(0.0))
        } else {
            started.elapsed().as_secs_f64()
        }
    };
    say(&format!(
        "watching /diagnostics, /auv/ground_truth, /hgq/path (timeout {} s of {} time)",
        cli.timeout_s,
        if clock.is_sim() { "sim" } else { "wall" }
    ));

    let code = loop {
        tokio::select! {
            why = node.shutdown().wait() => {
                say(&format!("{why}: stopping"));
                break if verdict.is_some() && cli.forever { 0 } else { 130 };
            }
            Some(m) = diags.next() => if let Ok((m, _)) = m {
                last_heard = Instant::now();
                mission.on_diagnostics(&m);
            },
            Some(m) = truths.next() => if let Ok((m, _)) = m {
                last_heard = Instant::now();
                mission.on_truth(&m);
            },
            Some(m) = paths.next() => if let Ok((m, _)) = m {
                mission.on_path(&m);
            },
            _ = tick.tick() => {
                let t = mission_time(&mission);
                say(&mission.line(t));
                let v = mission.verdict(t, cli.timeout_s).or_else(|| {
                    let quiet = last_heard.elapsed().as_secs_f64();
                    (cli.stall_s > 0.0 && quiet >= cli.stall_s).then_some(Verdict::Stalled(cli.stall_s))
                });
                if let Some(v) = v {
                    if verdict.as_ref() != Some(&v) {
                        let (tag, code) = if v.code() == 0 { ("SUCCESS", 0) } else { ("FAILURE", v.code()) };
                        say(&format!("{tag} at t={t:.1}s: {} (exit {code})", v.describe()));
                        verdict = Some(v.clone());
                    }
                    if !cli.forever {
                        break v.code();
                    }
                }
            }
        }
    };
    drop(diags);
    drop(truths);
    drop(paths);
    drop((diag_sub, truth_sub, path_sub));
    node.close().await;
    Ok(code)
}

#[tokio::main]
async fn main() {
    match run().await {
        Ok(code) => std::process::exit(code),
        Err(e) => {
            eprintln!("hgq_monitor: {e}");
            std::process::exit(1);
        }
    }
}
