//! `hgq replay FILE.mcap [--check] [--params FILE] [--scenario FILE]`: feeds a
//! recording's planner inputs through `BlockPlannerCore` and `PathSelectorCore`
//! offline, in recorded order, through the nodes' own input path
//! (`hgq_node::inputs`), and compares what they compute with what was recorded.
//! No DDS participant is opened.
//!
//! What it models (the nodes' loops, `crates/block_planner`, `crates/path_selector`):
//! the node clock is the last `/clock` (use_sim_time); block_planner updates on its
//! first odometry, on an accepted goal and on its `publish_rate_hz` timer;
//! path_selector takes `/auv/odom`, `/sonar/detections`, `/goal_pose` and the
//! *recorded* `/hgq/block_route` and `/hgq/obstacles` (its inputs), and ticks at
//! `control_rate_hz`; both timers follow `hgq_node::Rate` on sim time (fire when
//! `/clock` has advanced by a period, re-phase when late).
//!
//! When the recording holds path_selector's input journal
//! (`/hgq/selector_journal`), path_selector's side follows it instead of the
//! modelled schedule (`crate::replay_journal`): its inputs in the node's order at
//! the node's times. A live node's callbacks interleave with its timer in an
//! order nothing else records (tokio's `select!` picks among ready branches at
//! random, and each DDS reader gets samples on its own schedule), and every
//! command depends on it.
//!
//! Checked (`--check` fails on the first difference): the sequence of block routes
//! (`/hgq/block_route`, the block centres), the sequence of followed paths
//! (`/hgq/path`, every pose), the switch count against path_selector's last
//! `/diagnostics`, and, with the journal, every `/auv/cmd_vel` field bit for bit.
//! Without the journal the commands are reported only; see the README,
//! "Recording and replay".

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use byteorder::LittleEndian;
use clap::Args;
use hgq_core::drift::DriftParams;
use hgq_core::mission::{BlockPlannerCore, PathSelectorCore, SelectorConfig, UpperConfig};
use hgq_core::params::HgqParams;
use hgq_core::viz;
use hgq_core::world::Point;
use hgq_msgs::diagnostic_msgs::DiagnosticArray;
use hgq_msgs::geometry_msgs::{PoseStamped, Twist};
use hgq_msgs::nav_msgs::{Odometry, Path as PathMsg};
use hgq_msgs::rosgraph_msgs::Clock;
use hgq_msgs::sensor_msgs::PointCloud2;
use hgq_node::clock::SimSchedule;
use hgq_node::convert::{self, OdomState};
use hgq_node::inputs;
use hgq_node::paths::resolve_data_path;
use hgq_node::PoseBuffer;
use hgq_record::RecordedMessage;
use hgq_site::{ChartRules, Site};
use serde::de::DeserializeOwned;
use serde_yaml::Value;

use crate::common::{load_scenario, CliError, CliResult};

#[derive(Args, Debug, Clone)]
pub struct ReplayArgs {
    /// The recording (hgq_record / `sim.sh --record`).
    pub file: PathBuf,
    /// Exit 1 on the first difference, naming the message.
    #[arg(long)]
    pub check: bool,
    /// ROS params file the planners ran with (default launch_scripts/params/default.yaml);
    /// other values re-plan the mission with them.
    #[arg(long)]
    pub params: Option<PathBuf>,
    /// Scenario (default: the params file's `scenario`, else paper_2d).
    #[arg(long)]
    pub scenario: Option<PathBuf>,
    /// Output folder (created): replay.png, the recorded followed paths against
    /// the replayed ones on the chart, and replay.json, the counts and differences.
    #[arg(long)]
    pub out: Option<PathBuf>,
}

pub(crate) const POSE_HISTORY: usize = 200;

/// One recorded message decoded as `T` (little-endian CDR after the 4-byte header);
/// a failure names the topic, index and log time (exit status 1).
pub(crate) fn decode<T: DeserializeOwned>(m: &RecordedMessage) -> CliResult<T> {
    let bad = |why: String| {
        CliError::failure(format!(
            "{} message {} (log time {}): {why}",
            m.topic,
            m.index,
            fmt_time(m.log_time)
        ))
    };
    if m.data.len() < 4 || m.data[0] != 0 || m.data[1] != 1 {
        return Err(bad("not little-endian CDR".into()));
    }
    cdr_encoding::from_bytes::<T, LittleEndian>(&m.data[4..])
        .map(|(v, _)| v)
        .map_err(|e| bad(format!("cannot decode as {}: {e}", m.schema)))
}

fn fmt_time(ns: u64) -> String {
    format!("{}.{:09} s", ns / 1_000_000_000, ns % 1_000_000_000)
}

/// The planners' parameters, as the nodes read them from a params file.
#[derive(Debug, Clone)]
struct Config {
    scenario: Option<String>,
    upper: BTreeMap<String, Value>,
    selector: BTreeMap<String, Value>,
}

fn read_params(path: &Path) -> CliResult<Config> {
    let text = std::fs::read_to_string(path)
        .map_err(|e| CliError::usage(format!("{}: {e}", path.display())))?;
    let doc: Value = serde_yaml::from_str(&text)
        .map_err(|e| CliError::usage(format!("{}: {e}", path.display())))?;
    let mut cfg = Config {
        scenario: None,
        upper: BTreeMap::new(),
        selector: BTreeMap::new(),
    };
    let Some(map) = doc.as_mapping() else {
        return Err(CliError::usage(format!(
            "{}: not a ROS params file",
            path.display()
        )));
    };
    for (node, body) in map {
        let node = node.as_str().unwrap_or_default().trim_start_matches('/');
        let Some(params) = body.get("ros__parameters").and_then(|p| p.as_mapping()) else {
            continue;
        };
        for (k, v) in params {
            let k = k.as_str().unwrap_or_default().to_string();
            match node {
                "**" => {
                    if k == "scenario" {
                        cfg.scenario = v.as_str().map(str::to_string);
                    } else if k != "use_sim_time" {
                        // For every node: each planner takes what it declares.
                        let (u, s) = (
                            UPPER_KEYS.contains(&k.as_str()),
                            SELECTOR_KEYS.contains(&k.as_str()),
                        );
                        if !u && !s {
                            return Err(CliError::usage(format!(
                                "{}: parameter {k}: unknown to both planners",
                                path.display()
                            )));
                        }
                        if u {
                            cfg.upper.insert(k.clone(), v.clone());
                        }
                        if s {
                            cfg.selector.insert(k, v.clone());
                        }
                    }
                }
                "block_planner" | "path_selector" if k == "scenario" => {
                    cfg.scenario = v.as_str().map(str::to_string);
                }
                "block_planner" => {
                    cfg.upper.insert(k, v.clone());
                }
                "path_selector" => {
                    cfg.selector.insert(k, v.clone());
                }
                _ => {}
            }
        }
    }
    Ok(cfg)
}

fn f(map: &BTreeMap<String, Value>, k: &str, default: f64) -> CliResult<f64> {
    match map.get(k) {
        None => Ok(default),
        Some(v) => v
            .as_f64()
            .ok_or_else(|| CliError::usage(format!("parameter {k}: not a number: {v:?}"))),
    }
}

fn b(map: &BTreeMap<String, Value>, k: &str, default: bool) -> CliResult<bool> {
    match map.get(k) {
        None => Ok(default),
        Some(v) => v
            .as_bool()
            .ok_or_else(|| CliError::usage(format!("parameter {k}: not a bool: {v:?}"))),
    }
}

fn hgq(map: &BTreeMap<String, Value>, base: &HgqParams) -> CliResult<HgqParams> {
    let mut p = base.clone();
    p.a = f(map, "a", p.a)?;
    p.b = f(map, "b", p.b)?;
    p.gamma = f(map, "gamma", p.gamma)?;
    p.alpha = f(map, "alpha", p.alpha)?;
    p.sigma2 = f(map, "sigma2", p.sigma2)?;
    p.paths = f(map, "paths", p.paths as f64)?.max(0.0) as usize;
    Ok(p)
}

const UPPER_KEYS: &[&str] = &[
    "a",
    "b",
    "gamma",
    "alpha",
    "sigma2",
    "paths",
    "exploration_s",
    "replan_threshold",
    "extent_share",
    "publish_rate_hz",
    "chart_drift",
    "seed",
    "map_topic",
    "occupied_threshold",
    "unknown_is_obstacle",
    "blocks",
];
const SELECTOR_KEYS: &[&str] = &[
    "a",
    "b",
    "gamma",
    "alpha",
    "sigma2",
    "paths",
    "control_rate_hz",
    "max_speed",
    "lookahead_m",
    "goal_tolerance_m",
    "heading_gain",
    "max_yaw_rate",
    "vehicle_radius_m",
    "clearance_margin_m",
    "desired_clearance_m",
    "arrival_push_m",
    "chart_drift",
    "confirmed_landmarks",
    "aim_heading_mps",
    "cross_track_gain",
    "cross_track_damping",
    "safety",
    "safety_reaction_s",
    "safety_deceleration_mps2",
    "safety_stop_margin_m",
    "safety_return_radius_m",
    "safety_lag_guard",
    "safety_guard_margin_m",
    "tentative_obstacles",
    "landmark_look",
    "tentative_range_m",
    "seed",
    "map_topic",
    "occupied_threshold",
    "unknown_is_obstacle",
    "blocks",
];

fn check_keys(map: &BTreeMap<String, Value>, known: &[&str], node: &str) -> CliResult<()> {
    for k in map.keys() {
        if !known.contains(&k.as_str()) {
            return Err(CliError::usage(format!(
                "parameter {k} of {node}: unknown to hgq replay"
            )));
        }
    }
    Ok(())
}

fn selector_config(map: &BTreeMap<String, Value>) -> CliResult<SelectorConfig> {
    let read = |k: &str, want: &str, get: fn(&Value) -> bool| match map.get(k) {
        Some(v) if !get(v) => Err(format!("parameter {k}: not a {want}: {v:?}")),
        v => Ok(v.cloned()),
    };
    inputs::selector::config(
        |k| Ok(read(k, "number", Value::is_number)?.and_then(|v| v.as_f64())),
        |k| Ok(read(k, "bool", Value::is_bool)?.and_then(|v| v.as_bool())),
    )
    .map_err(CliError::usage)
}

/// The chart rules of a planner's parameters (`hgq_node::chart::rules`).
fn chart_rules(map: &BTreeMap<String, Value>) -> CliResult<ChartRules> {
    let d = ChartRules::default();
    let t = f(map, "occupied_threshold", d.occupied_threshold as f64)?;
    if !(0.0..=100.0).contains(&t) || t.fract() != 0.0 {
        return Err(CliError::usage(format!(
            "parameter occupied_threshold must be 0..=100, got {t}"
        )));
    }
    let blocks = match map.get("blocks") {
        None => d.blocks,
        Some(Value::Sequence(v)) if v.is_empty() => None,
        Some(Value::Sequence(v)) => Some(
            v.iter()
                .map(|b| b.as_u64().filter(|b| *b >= 1).map(|b| b as usize))
                .collect::<Option<Vec<_>>>()
                .ok_or_else(|| {
                    CliError::usage(format!("parameter blocks must be positive integers: {v:?}"))
                })?,
        ),
        Some(v) => {
            return Err(CliError::usage(format!(
                "parameter blocks: not an integer array: {v:?}"
            )))
        }
    };
    Ok(ChartRules {
        occupied_threshold: t as i8,
        unknown_is_obstacle: b(map, "unknown_is_obstacle", d.unknown_is_obstacle)?,
        blocks,
    })
}

/// `hgq_node::Rate` on sim time, polled at each `/clock`: the node's schedule at
/// its rate parameter (clamped as the node clamps it).
fn sim_rate(hz: f64, lo: f64, hi: f64) -> SimSchedule {
    SimSchedule::new(std::time::Duration::from_secs_f64(1.0 / hz.clamp(lo, hi)))
}

/// A computed output message, for the comparison.
#[derive(Debug, Clone)]
pub struct Output {
    /// Log time of the input after which it was computed.
    pub after: u64,
    /// The poses' positions.
    pub points: Vec<Point>,
}

/// What the replay computed and what the recording holds.
#[derive(Debug, Default)]
pub struct ReplayReport {
    pub inputs: BTreeMap<String, usize>,
    pub routes: (usize, usize),
    pub paths: (usize, usize),
    pub switches: (Option<u64>, u64),
    pub cmd_vel: (usize, usize),
    pub cmd_max_diff: f64,
    /// path_selector's journal: (ticks recorded, ticks followed, why it stopped).
    pub journal: Option<(usize, usize, Option<String>)>,
    /// block_planner's journal: (updates recorded, followed, why it stopped).
    pub upper_journal: Option<(usize, usize, Option<String>)>,
    /// `/hgq/obstacles`: (recorded, replayed), with block_planner's journal.
    pub obstacles: (usize, usize),
    /// The scenario the replay planned on.
    pub scenario: PathBuf,
    /// The followed paths: recorded, replayed (global frame).
    pub path_points: (Vec<Vec<Point>>, Vec<Vec<Point>>),
    /// The block routes the replay computed (block centres, global frame).
    pub replayed_routes: Vec<Vec<Point>>,
    /// The commands the replay computed, one per control tick.
    pub replayed_cmds: Vec<Twist>,
    /// The last recorded obstacle set's positions (global frame).
    pub last_obstacles: Vec<Point>,
    /// The last chart recorded on `/map`, when the planners took theirs from there.
    pub chart: Option<Site>,
    pub differences: Vec<String>,
    pub truncated: bool,
}

fn compare_points(
    what: &str,
    recorded: &[(&RecordedMessage, Vec<Point>)],
    computed: &[Output],
    diffs: &mut Vec<String>,
) {
    for (i, c) in computed.iter().enumerate() {
        let Some((m, r)) = recorded.get(i) else {
            diffs.push(format!(
                "{what} message {i}: replay computed one more (after input at log time {}), the recording has {}",
                fmt_time(c.after),
                recorded.len()
            ));
            return;
        };
        let at = format!(
            "{what} message {i} (index {}, log time {})",
            m.index,
            fmt_time(m.log_time)
        );
        if r.len() != c.points.len() {
            diffs.push(format!(
                "{at}: field poses: recorded {} poses, replayed {}",
                r.len(),
                c.points.len()
            ));
            return;
        }
        for (k, (a, bb)) in r.iter().zip(&c.points).enumerate() {
            for (axis, x, y) in [("x", a.x, bb.x), ("y", a.y, bb.y), ("z", a.z, bb.z)] {
                if x.to_bits() != y.to_bits() {
                    diffs.push(format!(
                        "{at}: field poses[{k}].pose.position.{axis}: recorded {x}, replayed {y}"
                    ));
                    return;
                }
            }
        }
    }
    if recorded.len() > computed.len() {
        let (m, _) = &recorded[computed.len()];
        diffs.push(format!(
            "{what} message {} (index {}, log time {}): recorded, but the replay computed only {}",
            computed.len(),
            m.index,
            fmt_time(m.log_time),
            computed.len()
        ));
    }
}

/// `/hgq/obstacles` (latched, depth 1: a reader may miss one published just
/// before the next): each recorded cloud's data must be the next replayed one
/// equal to it, in order, bit for bit.
fn compare_obstacles(
    recorded: &[(&RecordedMessage, Vec<u8>)],
    computed: &[Vec<u8>],
    diffs: &mut Vec<String>,
) {
    let mut next = 0;
    for (i, (m, data)) in recorded.iter().enumerate() {
        match computed[next..].iter().position(|c| c == data) {
            Some(k) => next += k + 1,
            None => {
                diffs.push(format!(
                    "/hgq/obstacles message {i} (index {}, log time {}): field data: recorded {} bytes, not one of the replayed clouds from {next} of {}",
                    m.index,
                    fmt_time(m.log_time),
                    data.len(),
                    computed.len()
                ));
                return;
            }
        }
    }
}

fn twist_fields(t: &Twist) -> [(&'static str, f64); 6] {
    [
        ("linear.x", t.linear.x),
        ("linear.y", t.linear.y),
        ("linear.z", t.linear.z),
        ("angular.x", t.angular.x),
        ("angular.y", t.angular.y),
        ("angular.z", t.angular.z),
    ]
}

/// The first field where `a` and `b` differ in any bit: (name, a's, b's).
fn twist_difference(a: &Twist, b: &Twist) -> Option<(&'static str, f64, f64)> {
    twist_fields(a)
        .into_iter()
        .zip(twist_fields(b))
        .find(|((_, x), (_, y))| x.to_bits() != y.to_bits())
        .map(|((f, x), (_, y))| (f, x, y))
}

/// The commands: each one the replay computed against the one path_selector's
/// journal says it published at that tick, bit for bit; and the recorded
/// `/auv/cmd_vel` messages against the journal's, from the tick the recorder's
/// first one matches (a recorder that joined late missed the first few; the
/// node adds one zero command as it shuts down).
fn compare_cmds(
    recorded: &[(&RecordedMessage, Twist)],
    published: &[(Twist, u64)],
    computed: &[Twist],
    diffs: &mut Vec<String>,
) {
    for (k, ((p, log_time), c)) in published.iter().zip(computed).enumerate() {
        if let Some((f, a, b)) = twist_difference(p, c) {
            diffs.push(format!(
                "/auv/cmd_vel of tick {k} (journal log time {}): field {f}: published {a}, replayed {b}",
                fmt_time(*log_time)
            ));
            break;
        }
    }
    if recorded.is_empty() || published.is_empty() {
        return;
    }
    // The recorded messages against the journal from tick `m`: how many agree.
    let agree = |m: usize| {
        recorded
            .iter()
            .zip(&published[m..])
            .take_while(|((_, r), (p, _))| twist_difference(r, p).is_none())
            .count()
    };
    let overlap = |m: usize| recorded.len().min(published.len() - m);
    let best = (0..published.len())
        .map(|m| (m, agree(m)))
        .find(|&(m, n)| n == overlap(m))
        .or_else(|| {
            (0..published.len())
                .map(|m| (m, agree(m)))
                .max_by_key(|&(_, n)| n)
        });
    let Some((m, n)) = best else { return };
    if n < overlap(m) {
        let (msg, r) = &recorded[n];
        let (p, _) = &published[m + n];
        let (f, a, b) = twist_difference(r, p).unwrap_or(("linear.x", r.linear.x, p.linear.x));
        diffs.push(format!(
            "/auv/cmd_vel message {n} (index {}, log time {}): field {f}: recorded {a}, path_selector's journal says tick {} published {b}",
            msg.index,
            fmt_time(msg.log_time),
            m + n
        ));
    }
}

/// Replays `file`; the report lists every difference found (one per compared stream).
pub fn replay(args: &ReplayArgs) -> CliResult<ReplayReport> {
    let params_path = args
        .params
        .clone()
        .unwrap_or_else(|| resolve_data_path("launch_scripts/params/default.yaml"));
    let cfg = read_params(&params_path)?;
    check_keys(&cfg.upper, UPPER_KEYS, "block_planner")?;
    check_keys(&cfg.selector, SELECTOR_KEYS, "path_selector")?;
    // An empty `scenario` (the chart from /map): the journals' first chart
    // replaces this one.
    let scenario_path = match (&args.scenario, &cfg.scenario) {
        (Some(p), _) => p.clone(),
        (None, Some(s)) if !s.is_empty() => resolve_data_path(s),
        _ => resolve_data_path("launch_scripts/scenarios/paper_2d.yaml"),
    };
    let scenario = load_scenario(&scenario_path)?;
    let (msgs, truncated) = hgq_record::read_messages(&args.file)
        .map_err(|e| CliError::usage(format!("{}: {e}", args.file.display())))?;
    if msgs.is_empty() {
        return Err(CliError::usage(format!(
            "{}: no messages",
            args.file.display()
        )));
    }

    // With path_selector's journal its side follows the journal
    // (`replay_journal`); without, the node's schedule is modelled on /clock.
    use crate::replay_journal::{self as rj, PLANNER_TOPIC, SELECTOR_TOPIC};
    let journal = rj::read(&msgs, SELECTOR_TOPIC, hgq_node::journal::SELECTOR)?;
    let upper_journal = rj::read(&msgs, PLANNER_TOPIC, hgq_node::journal::PLANNER)?;
    let emulate = journal.is_none();
    let upper_cfg = UpperConfig {
        exploration_s: f(
            &cfg.upper,
            "exploration_s",
            UpperConfig::default().exploration_s,
        )?,
        replan_threshold: f(
            &cfg.upper,
            "replan_threshold",
            UpperConfig::default().replan_threshold,
        )?,
        drift: DriftParams {
            enabled: b(&cfg.upper, "chart_drift", true)?,
            ..DriftParams::default()
        },
        extent_share: f(
            &cfg.upper,
            "extent_share",
            UpperConfig::default().extent_share,
        )?,
    };
    let upper_params = hgq(&cfg.upper, &scenario.site.hgq)?;
    let new_upper = || {
        BlockPlannerCore::new(
            scenario.world(),
            &scenario.site.blocks,
            upper_params.clone(),
            upper_cfg.clone(),
        )
        .map_err(|e| CliError::usage(format!("block_planner: {e}")))
    };
    let mut upper = new_upper()?;
    let sel_cfg = selector_config(&cfg.selector)?;
    let mut sel = PathSelectorCore::new(
        scenario.world(),
        &scenario.site.blocks,
        hgq(&cfg.selector, &scenario.site.hgq)?,
        sel_cfg.clone(),
    )
    .map_err(|e| CliError::usage(format!("path_selector: {e}")))?;
    let mut upper_rate = sim_rate(f(&cfg.upper, "publish_rate_hz", 2.0)?, 0.1, 100.0);
    let mut control_rate = sim_rate(f(&cfg.selector, "control_rate_hz", 10.0)?, 0.5, 200.0);

    let mut report = ReplayReport {
        truncated,
        ..Default::default()
    };
    let mut now_ns: i64 = 0;
    let mut upper_poses = PoseBuffer::new(POSE_HISTORY);
    // The planners' default frames; /tf_static in the recording fills the tree.
    let mut frames = hgq_node::frames::Frames::default();
    let mut upper_odom = false;
    let mut sel_poses = PoseBuffer::new(POSE_HISTORY);
    let mut sel_odom: Option<OdomState> = None;
    let mut published_version = Some(0u64);
    let mut routes: Vec<Output> = Vec::new();
    let mut paths: Vec<Output> = Vec::new();
    let mut cmds: Vec<Twist> = Vec::new();
    let mut rec_routes = Vec::new();
    let mut rec_obstacles: Vec<(&RecordedMessage, Vec<u8>)> = Vec::new();
    let mut rec_paths = Vec::new();
    let mut rec_cmds: Vec<(&RecordedMessage, Twist)> = Vec::new();
    let mut rec_switches = None;

    let t = |ns: i64| ns as f64 * 1e-9;
    let upper_update =
        |upper: &mut BlockPlannerCore, now: i64, after: u64, routes: &mut Vec<Output>| {
            if let Ok(Some(route)) = upper.update(t(now)) {
                let blocks = route.blocks.clone();
                let pts = viz::route_centres(upper.blocks(), &blocks);
                routes.push(Output { after, points: pts });
            }
        };
    let control = |sel: &mut PathSelectorCore,
                   now: i64,
                   after: u64,
                   odom: &Option<OdomState>,
                   published: &mut Option<u64>,
                   paths: &mut Vec<Output>,
                   cmds: &mut Vec<Twist>| {
        let tick = sel.tick(t(now));
        cmds.push(inputs::selector::command(&tick, *odom, &sel_cfg));
        if *published != Some(tick.path_version) {
            *published = Some(tick.path_version);
            paths.push(Output {
                after,
                points: sel.current_path().unwrap_or_default(),
            });
        }
    };
    // Both loops tick once as they start, before any /clock.
    let first = msgs[0].log_time;
    if upper_rate.due(now_ns) {
        upper_update(&mut upper, now_ns, first, &mut routes);
    }
    if emulate && control_rate.due(now_ns) {
        control(
            &mut sel,
            now_ns,
            first,
            &sel_odom,
            &mut published_version,
            &mut paths,
            &mut cmds,
        );
    }

    for m in &msgs {
        let lt = m.log_time;
        let counted = match m.topic.as_str() {
            "/clock" => {
                let c: Clock = decode(m)?;
                now_ns = c.clock.sec as i64 * 1_000_000_000 + c.clock.nanosec as i64;
                if upper_rate.due(now_ns) {
                    upper_update(&mut upper, now_ns, lt, &mut routes);
                }
                if emulate && control_rate.due(now_ns) {
                    control(
                        &mut sel,
                        now_ns,
                        lt,
                        &sel_odom,
                        &mut published_version,
                        &mut paths,
                        &mut cmds,
                    );
                }
                true
            }
            "/auv/odom" => {
                let o: Odometry = decode(m)?;
                if let Ok(s) = inputs::block_planner::odometry(&mut upper, t(now_ns), &o, &frames) {
                    upper_poses.push(o.header.stamp.as_secs_f64(), s);
                    if !upper_odom {
                        upper_odom = true;
                        upper_update(&mut upper, now_ns, lt, &mut routes);
                    }
                }
                if !emulate {
                } else if let Ok((s, _)) =
                    inputs::selector::odometry(&mut sel, t(now_ns), &o, &frames)
                {
                    sel_odom = Some(s);
                    sel_poses.push(o.header.stamp.as_secs_f64(), s);
                }
                true
            }
            "/sonar/detections" => {
                let c: PointCloud2 = decode(m)?;
                let _ = inputs::block_planner::scan(&mut upper, &c, &upper_poses, &frames);
                if emulate {
                    let _ = inputs::selector::scan(&mut sel, t(now_ns), &c, &sel_poses, &frames);
                }
                true
            }
            "/goal_pose" => {
                let g: PoseStamped = decode(m)?;
                if inputs::block_planner::goal(&mut upper, &g, &frames).is_ok() {
                    upper_update(&mut upper, now_ns, lt, &mut routes);
                }
                if emulate {
                    let _ = inputs::selector::goal(&mut sel, &g, &frames);
                }
                true
            }
            "/tf_static" => {
                let m: hgq_msgs::tf2_msgs::TFMessage = decode(m)?;
                frames.on_tf_static(&m);
                true
            }
            "/hgq/goal" => {
                // The goals path_selector took, also those of navigate_to_pose
                // (one from /goal_pose comes on both; the second is no news).
                let g: PoseStamped = decode(m)?;
                if let Ok(Some(_)) = inputs::block_planner::taken_goal(&mut upper, &g, &frames) {
                    upper_update(&mut upper, now_ns, lt, &mut routes);
                }
                if emulate {
                    let _ = inputs::selector::taken_goal(&mut sel, &g, &frames);
                }
                true
            }
            "/hgq/block_route" => {
                let p: PathMsg = decode(m)?;
                let pts = convert::path_points(&p).unwrap_or_default();
                rec_routes.push((m, pts));
                if emulate {
                    let _ = inputs::selector::route(&mut sel, &p, &frames);
                }
                true
            }
            "/hgq/obstacles" => {
                let c: PointCloud2 = decode(m)?;
                rec_obstacles.push((m, c.data.clone()));
                if emulate {
                    let _ = inputs::selector::obstacles(&mut sel, &c, &frames);
                }
                true
            }
            "/hgq/path" => {
                let p: PathMsg = decode(m)?;
                rec_paths.push((m, convert::path_points(&p).unwrap_or_default()));
                false
            }
            SELECTOR_TOPIC | PLANNER_TOPIC => false,
            "/auv/cmd_vel" => {
                rec_cmds.push((m, decode(m)?));
                false
            }
            "/diagnostics" => {
                let d: DiagnosticArray = decode(m)?;
                for s in &d.status {
                    if s.name.ends_with("path_selector") {
                        if let Some(kv) = s.values.iter().find(|kv| kv.key == "switches") {
                            rec_switches = kv.value.parse::<u64>().ok();
                        }
                    }
                }
                false
            }
            // The planners' drift estimates for each other: here both cores run
            // from the recording's start in one process, so neither starts
            // fresh mid-mission and the hand-over has nothing to do.
            // The same for the obstacles path_selector holds for a restarted
            // block_planner (`hgq/held_obstacles`).
            "/hgq/odom_drift" | "/hgq/held_obstacles" => false,
            _ => false,
        };
        if counted {
            *report.inputs.entry(m.topic.clone()).or_insert(0) += 1;
        }
    }

    let mut switches = sel.switches();
    let mut complete = true;
    let mut published: Vec<Twist> = Vec::new();
    let mut published_at: Vec<(Twist, u64)> = Vec::new();
    if let Some(j) = &journal {
        let make = |site: &Site| {
            PathSelectorCore::new(
                site.world(),
                &site.blocks,
                hgq(&cfg.selector, &site.hgq)?,
                sel_cfg.clone(),
            )
            .map_err(|e| CliError::usage(format!("path_selector on the chart: {e}")))
        };
        let rules = chart_rules(&cfg.selector)?;
        let f = rj::follow_selector(j, &msgs, sel, sel_cfg.clone(), rules, &make)?;
        report.journal = Some((f.ticks_recorded, f.ticks_followed, f.stopped.clone()));
        complete = f.stopped.is_none();
        paths = f.paths;
        cmds = f.cmds.clone();
        switches = f.switches;
        published = f.published.iter().map(|(c, _)| *c).collect();
        published_at = f.published;
    }
    let mut upper_complete = true;
    if let Some(j) = &upper_journal {
        let make = |site: &Site| {
            BlockPlannerCore::new(
                site.world(),
                &site.blocks,
                hgq(&cfg.upper, &site.hgq)?,
                upper_cfg.clone(),
            )
            .map_err(|e| CliError::usage(format!("block_planner on the chart: {e}")))
        };
        let rules = chart_rules(&cfg.upper)?;
        let f = rj::follow_planner(
            j,
            &msgs,
            new_upper()?,
            scenario.site.hgq.clone(),
            rules,
            &make,
        )?;
        report.upper_journal = Some((f.ticks_recorded, f.ticks_followed, f.stopped.clone()));
        upper_complete = f.stopped.is_none();
        routes = f.routes;
        report.obstacles = (rec_obstacles.len(), f.obstacles.len());
        // Followed part of the way: the clouds recorded up to there.
        let upto = if upper_complete {
            &rec_obstacles[..]
        } else {
            let n = rec_obstacles
                .iter()
                .take_while(|(m, _)| m.log_time <= f.followed_until)
                .count();
            &rec_obstacles[..n]
        };
        compare_obstacles(upto, &f.obstacles, &mut report.differences);
    }
    report.scenario = scenario_path.clone();
    if let Some(m) = msgs.iter().rev().find(|m| m.topic == "/map") {
        let grid: hgq_msgs::nav_msgs::OccupancyGrid = decode(m)?;
        let rules = chart_rules(&cfg.upper)?;
        report.chart = hgq_node::chart::site(&grid, &rules, &Default::default()).ok();
    }
    report.path_points = (
        rec_paths.iter().map(|(_, p)| p.clone()).collect(),
        paths.iter().map(|o| o.points.clone()).collect(),
    );
    if let Some((m, _)) = rec_obstacles.last() {
        let c: PointCloud2 = decode(m)?;
        if let Ok((o, _)) = convert::cloud_to_obstacles(&c) {
            report.last_obstacles = o.iter().map(|o| o.mean).collect();
        }
    }
    report.replayed_routes = routes.iter().map(|o| o.points.clone()).collect();
    report.replayed_cmds = cmds.clone();
    report.routes = (rec_routes.len(), routes.len());
    report.paths = (rec_paths.len(), paths.len());
    report.switches = (rec_switches, switches);
    report.cmd_vel = (rec_cmds.len(), cmds.len());
    // Commands: the largest difference. With the journal tick by tick against
    // what it says was published; without, the recorded ones by their order
    // from the end (the recorder may miss the first ones before discovery),
    // reported only.
    let pairs: Vec<(&Twist, &Twist)> = if journal.is_some() {
        published.iter().zip(&cmds).collect()
    } else {
        rec_cmds
            .iter()
            .rev()
            .map(|(_, a)| a)
            .zip(cmds.iter().rev())
            .collect()
    };
    report.cmd_max_diff = pairs
        .into_iter()
        .map(|(a, c)| {
            (a.linear.x - c.linear.x)
                .abs()
                .max((a.linear.y - c.linear.y).abs())
                .max((a.angular.z - c.angular.z).abs())
        })
        .fold(0.0, f64::max);
    let rec_routes = if upper_complete {
        &rec_routes[..]
    } else {
        &rec_routes[..rec_routes.len().min(routes.len())]
    };
    compare_points(
        "/hgq/block_route",
        rec_routes,
        &routes,
        &mut report.differences,
    );
    let rec_paths = if complete {
        &rec_paths[..]
    } else {
        // Followed part of the way: what the replay got to.
        &rec_paths[..rec_paths.len().min(paths.len())]
    };
    compare_points("/hgq/path", rec_paths, &paths, &mut report.differences);
    match rec_switches {
        Some(r) if complete && r != switches => {
            report.differences.push(format!(
                "switches: path_selector's last /diagnostics says {r}, the replay made {switches}"
            ));
        }
        _ => {}
    }
    // The commands last: a different route or path explains them.
    if journal.is_some() {
        compare_cmds(&rec_cmds, &published_at, &cmds, &mut report.differences);
    }
    // Sort the differences by the log time they name is not needed: each stream
    // reports its first one; the first listed is the earliest stream's.
    Ok(report)
}

/// `[[x, y, z], ...]` for JSON.
fn points(p: &[Point]) -> Vec<[f64; 3]> {
    p.iter().map(|q| [q.x, q.y, q.z]).collect()
}

/// `--out DIR`: replay.png and replay.json (with every output the replay
/// computed under `replayed`).
fn write_out(dir: &Path, args: &ReplayArgs, r: &ReplayReport, checked: &str) -> CliResult<()> {
    std::fs::create_dir_all(dir).map_err(|e| CliError::usage(format!("{}: {e}", dir.display())))?;
    let site = match &r.chart {
        Some(site) => site.clone(),
        None => load_scenario(&r.scenario)?.site,
    };
    let world = site.world();
    let d = crate::plots::Fig2Data {
        grid: world.grid.clone(),
        blocks: site.block_grid(),
        obstacles: world.obstacle_cells(),
        new_obstacles: r.last_obstacles.clone(),
        route: vec![],
        start: site.start,
        goal: site.goal,
        path_set: vec![],
        actual: vec![],
        followed: r.path_points.0.clone(),
        switches: vec![],
    };
    let title = format!(
        "{}: {} recorded and {} replayed followed paths{}",
        args.file
            .file_name()
            .map(|f| f.to_string_lossy().to_string())
            .unwrap_or_default(),
        r.path_points.0.len(),
        r.path_points.1.len(),
        if r.differences.is_empty() {
            ", identical".to_string()
        } else {
            format!(", {} difference(s)", r.differences.len())
        }
    );
    let map = crate::plots::ReplayMap {
        d,
        replayed: r.path_points.1.clone(),
        title,
    };
    let png = dir.join("replay.png");
    crate::plots::replay_paths(&png, &map).map_err(|e| CliError::failure(e.to_string()))?;
    let pair = |p: (usize, usize)| serde_json::json!({"recorded": p.0, "replayed": p.1});
    let journal = |j: &Option<(usize, usize, Option<String>)>| {
        j.as_ref().map(
            |(rec, fol, why)| serde_json::json!({"recorded": rec, "followed": fol, "stopped": why}),
        )
    };
    let summary = serde_json::json!({
        "file": args.file,
        "params": args.params,
        "scenario": r.scenario,
        "identical": r.differences.is_empty(),
        "checked": checked,
        "block_routes": pair(r.routes),
        "paths": pair(r.paths),
        "obstacles": pair(r.obstacles),
        "switches": {"recorded": r.switches.0, "replayed": r.switches.1},
        "cmd_vel": pair(r.cmd_vel),
        "cmd_max_difference": r.cmd_max_diff,
        "block_planner_journal": journal(&r.upper_journal),
        "path_selector_journal": journal(&r.journal),
        "differences": r.differences,
        "replayed": {
            "block_routes": r.replayed_routes.iter().map(|p| points(p)).collect::<Vec<_>>(),
            "paths": r.path_points.1.iter().map(|p| points(p)).collect::<Vec<_>>(),
            "cmd_vel": r.replayed_cmds.iter().map(|c| {
                [c.linear.x, c.linear.y, c.linear.z, c.angular.x, c.angular.y, c.angular.z]
            }).collect::<Vec<_>>(),
            "switches": r.switches.1,
        },
    });
    let json = dir.join("replay.json");
    std::fs::write(
        &json,
        serde_json::to_string_pretty(&summary).unwrap_or_default() + "\n",
    )
    .map_err(|e| CliError::usage(format!("{}: {e}", json.display())))?;
    println!("wrote {} and {}", png.display(), json.display());
    Ok(())
}

pub fn run(args: &ReplayArgs) -> CliResult<()> {
    let r = replay(args)?;
    let inputs: Vec<String> = r.inputs.iter().map(|(k, v)| format!("{k} {v}")).collect();
    println!(
        "replay {}: inputs {}{}",
        args.file.display(),
        inputs.join(", "),
        if r.truncated {
            " (file truncated: read up to its last complete chunk)"
        } else {
            ""
        }
    );
    println!(
        "/hgq/block_route: recorded {}, replayed {}",
        r.routes.0, r.routes.1
    );
    println!("/hgq/path: recorded {}, replayed {}", r.paths.0, r.paths.1);
    println!(
        "switches: recorded {}, replayed {}",
        r.switches
            .0
            .map(|s| s.to_string())
            .unwrap_or_else(|| "-".into()),
        r.switches.1
    );
    let upper = match &r.upper_journal {
        None => "block routes",
        Some((recorded, followed, stopped)) => {
            println!(
                "/hgq/obstacles: recorded {}, replayed {}",
                r.obstacles.0, r.obstacles.1
            );
            println!("block_planner journal: {followed} of {recorded} updates followed");
            match stopped {
                Some(why) => {
                    println!(
                        "block_planner journal: stopped: {why}; what came after is not compared"
                    );
                    "block routes and obstacles up to there"
                }
                None => "block routes, obstacles",
            }
        }
    };
    let lower = match &r.journal {
        None => {
            println!(
                "/auv/cmd_vel: recorded {}, replayed {}, largest difference {:.3} (not checked: no {} recorded)",
                r.cmd_vel.0,
                r.cmd_vel.1,
                r.cmd_max_diff,
                crate::replay_journal::SELECTOR_TOPIC
            );
            "paths, switches"
        }
        Some((recorded, followed, stopped)) => {
            println!(
                "/auv/cmd_vel: recorded {}, replayed {}, largest difference {}",
                r.cmd_vel.0, r.cmd_vel.1, r.cmd_max_diff
            );
            println!("path_selector journal: {followed} of {recorded} ticks followed");
            match stopped {
                Some(why) => {
                    println!(
                        "path_selector journal: stopped: {why}; what came after is not compared"
                    );
                    "paths and commands up to there"
                }
                None => "paths, commands, switches",
            }
        }
    };
    let checked = format!("{upper}; {lower}");
    if let Some(dir) = &args.out {
        write_out(dir, args, &r, &checked)?;
    }
    if r.differences.is_empty() {
        println!("replay: identical ({checked})");
        return Ok(());
    }
    for d in &r.differences {
        println!("difference: {d}");
    }
    if args.check {
        return Err(CliError::failure(format!(
            "replay differs from the recording: {}",
            r.differences[0]
        )));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn msg(topic: &str, index: usize) -> RecordedMessage {
        RecordedMessage {
            topic: topic.into(),
            schema: String::new(),
            index,
            log_time: index as u64,
            publish_time: 0,
            data: Vec::new(),
        }
    }

    fn cmd(x: f64) -> Twist {
        let mut t = Twist::default();
        t.linear.x = x;
        t
    }

    #[test]
    fn obstacles_recorded_are_the_replayed_ones_in_order_with_gaps() {
        let m: Vec<_> = (0..3).map(|i| msg("/hgq/obstacles", i)).collect();
        let computed = vec![vec![1u8], vec![2], vec![3], vec![4]];
        let mut d = Vec::new();
        // The recorder missed the second: fine.
        let rec = vec![(&m[0], vec![1u8]), (&m[1], vec![3]), (&m[2], vec![4])];
        compare_obstacles(&rec, &computed, &mut d);
        assert!(d.is_empty(), "{d:?}");
        // Out of order, or one the replay never made: named.
        let rec = vec![(&m[0], vec![3u8]), (&m[1], vec![1])];
        compare_obstacles(&rec, &computed, &mut d);
        assert_eq!(d.len(), 1);
        assert!(d[0].starts_with("/hgq/obstacles message 1 "), "{d:?}");
    }

    #[test]
    fn commands_align_with_a_recorder_that_joined_late() {
        let published: Vec<(Twist, u64)> = (0..6).map(|k| (cmd(k as f64 * 0.1), 0)).collect();
        let computed: Vec<Twist> = published.iter().map(|(c, _)| *c).collect();
        let m: Vec<_> = (0..4).map(|i| msg("/auv/cmd_vel", i)).collect();
        // Ticks 2..5, then the shutdown's zero command.
        let rec: Vec<_> = (0..3)
            .map(|i| (&m[i], cmd((i + 2) as f64 * 0.1)))
            .chain([(&m[3], Twist::default())])
            .collect();
        let mut d = Vec::new();
        compare_cmds(&rec[..3], &published, &computed, &mut d);
        assert!(d.is_empty(), "{d:?}");
        // A replayed command one bit off the published one is named with its tick.
        let mut off = computed.clone();
        off[4].angular.z = f64::from_bits(1);
        compare_cmds(&rec[..3], &published, &off, &mut d);
        assert_eq!(d.len(), 1);
        assert!(d[0].starts_with("/auv/cmd_vel of tick 4 "), "{d:?}");
        assert!(d[0].contains("field angular.z"), "{d:?}");
        // A recorded command that is not the journal's is named.
        let mut d = Vec::new();
        let bad = vec![(&m[0], cmd(0.2)), (&m[1], cmd(0.35))];
        compare_cmds(&bad, &published, &computed, &mut d);
        assert_eq!(d.len(), 1);
        assert!(d[0].starts_with("/auv/cmd_vel message 1 "), "{d:?}");
    }
}
