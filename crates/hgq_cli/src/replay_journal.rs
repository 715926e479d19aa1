//! `hgq replay` when the recording holds the planners' input journals
//! (`/hgq/selector_journal`, `/hgq/planner_journal`, [`hgq_node::journal`]): the
//! recorded inputs go through `PathSelectorCore` and `BlockPlannerCore` in the
//! order, and at the node clock times, each node took them, so every command,
//! path, switch, block route and obstacle set comes out as the node computed it.
//!
//! Each journal entry names its message by topic and header stamp; the first
//! recorded message of that topic and stamp not taken yet is the one. The
//! replay follows the journal from tick 0 until its end or the first input it
//! cannot feed: a message the recording does not hold (the recorder missed
//! it), a lost journal message (a gap in the tick numbers), or an input the
//! replay does not model (an overflow of the node's pending inputs). What it computed up to there is
//! compared; where it stopped, and why, is reported.

use std::collections::BTreeMap;

use hgq_core::mission::navigate::Navigation;
use hgq_core::mission::{BlockPlannerCore, PathSelectorCore, SelectorConfig};
use hgq_core::viz;
use hgq_msgs::builtin_interfaces::Time;
use hgq_msgs::geometry_msgs::{PoseStamped, Twist};
use hgq_msgs::nav_msgs::{OccupancyGrid, Odometry, Path as PathMsg};
use hgq_msgs::sensor_msgs::PointCloud2;
use hgq_msgs::std_msgs::Float64MultiArray;
use hgq_msgs::tf2_msgs::TFMessage;
use hgq_node::chart;
use hgq_node::convert::{self, OdomState};
use hgq_node::frames::Frames;
use hgq_node::inputs;
use hgq_node::journal::{self, Input, Spec, TickRecord};
use hgq_node::PoseBuffer;
use hgq_record::RecordedMessage;
use hgq_site::{ChartRules, Site};

use crate::cmd_replay::{decode, Output, POSE_HISTORY};
use crate::common::CliResult;

/// path_selector's journal as recorded (the root namespace).
pub const SELECTOR_TOPIC: &str = "/hgq/selector_journal";
/// block_planner's journal as recorded.
pub const PLANNER_TOPIC: &str = "/hgq/planner_journal";

/// What following the journal gave.
#[derive(Debug, Default)]
pub struct Followed {
    /// Journal messages recorded.
    pub ticks_recorded: usize,
    /// Ticks replayed (from tick 0, without a gap).
    pub ticks_followed: usize,
    /// Why the replay stopped before the journal's end, if it did.
    pub stopped: Option<String>,
    /// The followed paths computed.
    pub paths: Vec<Output>,
    /// The command of each tick followed, tick 0 first.
    pub cmds: Vec<Twist>,
    /// The command the journal says the node published at each tick recorded,
    /// with the journal message's log time, tick 0 first (up to the first gap).
    pub published: Vec<(Twist, u64)>,
    /// path_selector's switch count after the last tick followed.
    pub switches: u64,
}

/// The recording's journal of `spec` on `topic`, by tick, with each message's
/// log time; `None` when it holds none.
pub fn read(
    msgs: &[RecordedMessage],
    topic: &str,
    spec: Spec,
) -> CliResult<Option<Vec<(TickRecord, u64)>>> {
    let mut out = Vec::new();
    for m in msgs.iter().filter(|m| m.topic == topic) {
        let a: Float64MultiArray = decode(m)?;
        let r = journal::parse(spec, &a).map_err(|e| {
            crate::common::CliError::failure(format!("{topic} message {}: {e}", m.index))
        })?;
        out.push((r, m.log_time));
    }
    if out.is_empty() {
        return Ok(None);
    }
    out.sort_by_key(|(r, _)| r.tick);
    Ok(Some(out))
}

/// One recorded message a journal entry can name.
struct Named<'a> {
    stamp: Time,
    fingerprint: f64,
    msg: &'a RecordedMessage,
    used: bool,
}

/// The stamp and [`journal::fingerprint`] of a decoded message.
fn id<T: serde::Serialize>(stamp: Time, v: &T) -> (Time, f64) {
    (stamp, journal::fingerprint(v))
}

/// The recorded messages a journal entry can name, by topic, in log order.
struct Pool<'a> {
    by_topic: BTreeMap<&'static str, Vec<Named<'a>>>,
}

impl<'a> Pool<'a> {
    fn new(msgs: &'a [RecordedMessage]) -> CliResult<Self> {
        let mut by_topic: BTreeMap<&'static str, Vec<_>> = BTreeMap::new();
        for m in msgs {
            let (topic, (stamp, fingerprint)) = match m.topic.as_str() {
                "/auv/odom" => {
                    let v: Odometry = decode(m)?;
                    ("/auv/odom", id(v.header.stamp, &v))
                }
                "/sonar/detections" => {
                    let v: PointCloud2 = decode(m)?;
                    ("/sonar/detections", id(v.header.stamp, &v))
                }
                "/hgq/block_route" => {
                    let v: PathMsg = decode(m)?;
                    ("/hgq/block_route", id(v.header.stamp, &v))
                }
                "/hgq/obstacles" => {
                    let v: PointCloud2 = decode(m)?;
                    ("/hgq/obstacles", id(v.header.stamp, &v))
                }
                "/goal_pose" => {
                    let v: PoseStamped = decode(m)?;
                    ("/goal_pose", id(v.header.stamp, &v))
                }
                "/hgq/goal" => {
                    let v: PoseStamped = decode(m)?;
                    ("/hgq/goal", id(v.header.stamp, &v))
                }
                "/map" => {
                    let v: OccupancyGrid = decode(m)?;
                    ("/map", id(v.header.stamp, &v))
                }
                "/hgq/held_obstacles" => {
                    let v: PointCloud2 = decode(m)?;
                    ("/hgq/held_obstacles", id(v.header.stamp, &v))
                }
                "/tf_static" => {
                    let v: TFMessage = decode(m)?;
                    let stamp = v
                        .transforms
                        .first()
                        .map(|x| x.header.stamp)
                        .unwrap_or_default();
                    ("/tf_static", id(stamp, &v))
                }
                _ => continue,
            };
            by_topic.entry(topic).or_default().push(Named {
                stamp,
                fingerprint,
                msg: m,
                used: false,
            });
        }
        Ok(Self { by_topic })
    }

    /// The chart on `/map` entry `e` names (the node journals a chart only
    /// when it took it), and its site under `rules` and `hgq`.
    fn take_chart(
        &mut self,
        e: &journal::Entry,
        rules: &ChartRules,
        hgq: &hgq_core::params::HgqParams,
    ) -> Result<(OccupancyGrid, Site), String> {
        let m = named(self, e)?;
        let grid: OccupancyGrid = decode(m).map_err(|err| err.to_string())?;
        let site =
            chart::site(&grid, rules, hgq).map_err(|err| format!("the chart on /map: {err}"))?;
        Ok((grid, site))
    }

    /// The first message of `topic` stamped `stamp` (with `fingerprint`, when
    /// the entry carries one) not taken yet.
    fn take(
        &mut self,
        topic: &str,
        stamp: Time,
        fingerprint: Option<f64>,
    ) -> Option<&'a RecordedMessage> {
        let slot = self.by_topic.get_mut(topic)?.iter_mut().find(|n| {
            n.stamp == stamp && !n.used && fingerprint.is_none_or(|f| f == n.fingerprint)
        })?;
        slot.used = true;
        Some(slot.msg)
    }
}

/// A core built as the node builds it on `site` (its chart, blocks and hgq
/// defaults, with the parameters of the replay), before `without_goal`.
pub type MakeCore<'a, C> = &'a dyn Fn(&Site) -> CliResult<C>;

/// The selector's state outside its core, as the node keeps it.
struct Node<'m> {
    make: MakeCore<'m, PathSelectorCore>,
    rules: ChartRules,
    core: PathSelectorCore,
    cfg: SelectorConfig,
    frames: Frames,
    poses: PoseBuffer,
    odom: Option<OdomState>,
    published: Option<u64>,
}

impl Node<'_> {
    /// path_selector's `control`: tick, command, the path when it changed.
    fn control(&mut self, t: f64, after: u64, out: &mut Followed) {
        let tick = self.core.tick(t);
        out.cmds
            .push(inputs::selector::command(&tick, self.odom, &self.cfg));
        if self.published != Some(tick.path_version) {
            self.published = Some(tick.path_version);
            // Published in the global frame, as the node does.
            let points = self.core.current_path().unwrap_or_default();
            out.paths.push(Output {
                after,
                points: self.frames.to_global_all(&points),
            });
        }
    }

    /// One journal entry through the node's input path; `Err` says why the
    /// replay cannot go on.
    fn take(
        &mut self,
        e: &journal::Entry,
        pool: &mut Pool,
        after: u64,
        out: &mut Followed,
    ) -> Result<(), String> {
        let t = e.t;
        let mut message = |_: Input| named(pool, e);
        let bad = |e: crate::common::CliError| e.to_string();
        match e.input {
            Input::Tick => self.control(t, after, out),
            Input::Odometry => {
                let o: Odometry = decode(message(e.input)?).map_err(bad)?;
                if let Ok((s, _)) = inputs::selector::odometry(&mut self.core, t, &o, &self.frames)
                {
                    self.odom = Some(s);
                    self.poses.push(o.header.stamp.as_secs_f64(), s);
                }
            }
            Input::Detections => {
                let c: PointCloud2 = decode(message(e.input)?).map_err(bad)?;
                let _ = inputs::selector::scan(&mut self.core, t, &c, &self.poses, &self.frames);
            }
            Input::Route => {
                let p: PathMsg = decode(message(e.input)?).map_err(bad)?;
                let _ = inputs::selector::route(&mut self.core, &p, &self.frames);
            }
            Input::Obstacles => {
                let c: PointCloud2 = decode(message(e.input)?).map_err(bad)?;
                let _ = inputs::selector::obstacles(&mut self.core, &c, &self.frames);
            }
            Input::Goal => {
                let g: PoseStamped = decode(message(e.input)?).map_err(bad)?;
                let _ = inputs::selector::goal(&mut self.core, &g, &self.frames);
            }
            Input::TakenGoal => {
                let g: PoseStamped = decode(message(e.input)?).map_err(bad)?;
                let _ = inputs::selector::taken_goal(&mut self.core, &g, &self.frames);
            }
            Input::TfStatic => {
                let m: TFMessage = decode(message(e.input)?).map_err(bad)?;
                self.frames.on_tf_static(&m);
            }
            Input::PeerDrift => {
                let (p, jumped_at) =
                    journal::peer_from_values(&e.values).ok_or_else(|| bad_values(e, 6))?;
                let _ = self.core.take_peer_drift(&p, t, jumped_at);
            }
            Input::Params => {
                let [gain, max_rate] = e.values[..] else {
                    return Err(bad_values(e, 2));
                };
                self.cfg.heading_gain = gain;
                self.cfg.max_yaw_rate = max_rate;
            }
            Input::FirstMap => {
                // chart::load: the first good grid, with the default hgq values.
                let (m, site) = pool.take_chart(e, &self.rules, &Default::default())?;
                self.core = (self.make)(&site).map_err(bad)?.without_goal();
                self.frames.origin = chart::origin(&m);
            }
            Input::Map => {
                // path_selector's on_map, when the chart was taken.
                let params = self.core.planner().params().clone();
                let (m, site) = pool.take_chart(e, &self.rules, &params)?;
                self.core = self
                    .core
                    .on_new_chart(site.world(), &site.blocks)
                    .map_err(|err| format!("the chart: {err}"))?;
                self.frames.origin = chart::origin(&m);
                self.odom = None;
                self.published = None;
            }
            Input::NavigateGoal => {
                let (g, frame) =
                    journal::navigate_from_values(&e.values).ok_or_else(|| bad_values(e, 4))?;
                let _ = Navigation::start(&mut self.core, frame, g, t);
            }
            Input::NavigateCancel => self.core.stop(),
            Input::TimeJump => {
                // planners::TimeJumps::check, then the node's reset.
                self.poses.clear();
                self.odom = None;
                self.core.on_time_jump();
            }
            Input::NavigateFeedback => {
                let _ = self.core.distance_remaining();
            }
            _ => return Err(not_fed(e)),
        }
        Ok(())
    }
}

fn bad_values(e: &journal::Entry, want: usize) -> String {
    format!(
        "a {} entry with {} values, not {want}",
        e.input.name(),
        e.values.len()
    )
}

fn not_fed(e: &journal::Entry) -> String {
    format!(
        "a {} at t = {:.3} s, which hgq replay does not feed",
        e.input.name(),
        e.t
    )
}

/// The named message of entry `e`, or why there is none.
fn named<'a>(pool: &mut Pool<'a>, e: &journal::Entry) -> Result<&'a RecordedMessage, String> {
    let fingerprint = e.values.last().copied();
    pool.take(e.input.name(), e.stamp, fingerprint).ok_or_else(|| {
        format!(
            "the journal names a {} message stamped {}.{:09} s (fingerprint {}) that the recording does not hold",
            e.input.name(),
            e.stamp.sec,
            e.stamp.nanosec,
            fingerprint.map(|f| format!("{f:.0}")).unwrap_or_else(|| "-".into())
        )
    })
}

/// Follows path_selector's `journal` with `core` (fresh, built as the node
/// built it) over the recorded `msgs`.
pub fn follow_selector(
    journal: &[(TickRecord, u64)],
    msgs: &[RecordedMessage],
    core: PathSelectorCore,
    cfg: SelectorConfig,
    rules: ChartRules,
    make: MakeCore<PathSelectorCore>,
) -> CliResult<Followed> {
    let mut pool = Pool::new(msgs)?;
    let mut node = Node {
        make,
        rules,
        core,
        cfg,
        frames: Frames::default(),
        poses: PoseBuffer::new(POSE_HISTORY),
        odom: None,
        // Version 0 is "nothing planned yet", as in the node.
        published: Some(0),
    };
    let mut out = Followed {
        ticks_recorded: journal.len(),
        ..Default::default()
    };
    for (k, (rec, log_time)) in journal.iter().enumerate() {
        if rec.tick != k as u64 {
            break;
        }
        if let Some(v) = rec.entries.last().map(|e| &e.values) {
            let Ok([lx, ly, lz, ax, ay, az]) = <[f64; 6]>::try_from(&v[..]) else {
                out.stopped = Some(format!(
                    "tick {k}: the tick carries {} values, not 6",
                    v.len()
                ));
                break;
            };
            let mut c = Twist::default();
            (c.linear.x, c.linear.y, c.linear.z) = (lx, ly, lz);
            (c.angular.x, c.angular.y, c.angular.z) = (ax, ay, az);
            out.published.push((c, *log_time));
        }
    }
    'ticks: for (k, (rec, log_time)) in journal.iter().enumerate() {
        if out.stopped.is_some() {
            break;
        }
        if rec.tick != k as u64 {
            out.stopped = Some(gap(k, rec.tick));
            break;
        }
        for e in &rec.entries {
            if let Err(why) = node.take(e, &mut pool, *log_time, &mut out) {
                // The tick's command was not computed: drop its partial state.
                out.stopped = Some(format!("tick {k}: {why}"));
                break 'ticks;
            }
        }
        out.ticks_followed += 1;
    }
    out.switches = node.core.switches();
    Ok(out)
}

/// What following block_planner's journal gave.
#[derive(Debug, Default)]
pub struct PlannerFollowed {
    /// Journal messages recorded.
    pub ticks_recorded: usize,
    /// Updates replayed (from tick 0, without a gap).
    pub ticks_followed: usize,
    /// Why the replay stopped before the journal's end, if it did.
    pub stopped: Option<String>,
    /// The block routes computed (block centres).
    pub routes: Vec<Output>,
    /// Each `/hgq/obstacles` the node would have published: the cloud's data.
    pub obstacles: Vec<Vec<u8>>,
    /// The log time of the last journal message followed.
    pub followed_until: u64,
}

/// block_planner's state outside its core, as the node keeps it.
struct Planner<'m> {
    make: MakeCore<'m, BlockPlannerCore>,
    rules: ChartRules,
    /// The hgq defaults of the chart the node runs on (its `site.hgq`).
    site_hgq: hgq_core::params::HgqParams,
    core: BlockPlannerCore,
    frames: Frames,
    poses: PoseBuffer,
    published_obstacles: Option<Vec<hgq_core::ObstacleEstimate>>,
}

impl Planner<'_> {
    /// The node's `publish_obstacles`: the cloud's data, in the global frame.
    fn publish_obstacles(&mut self, out: &mut PlannerFollowed) {
        let obstacles = self.core.obstacles();
        let global = convert::obstacles_to_global(&self.frames, &obstacles);
        out.obstacles
            .push(convert::obstacles_to_cloud(Default::default(), &global).data);
        self.published_obstacles = Some(obstacles);
    }

    fn take(
        &mut self,
        e: &journal::Entry,
        pool: &mut Pool,
        after: u64,
        out: &mut PlannerFollowed,
    ) -> Result<(), String> {
        let t = e.t;
        let bad = |e: crate::common::CliError| e.to_string();
        match e.input {
            Input::Tick => {
                if let Ok(Some(route)) = self.core.update(t) {
                    let blocks = route.blocks.clone();
                    let centres = viz::route_centres(self.core.blocks(), &blocks);
                    let points = self.frames.to_global_all(&centres);
                    out.routes.push(Output { after, points });
                }
                if self.published_obstacles.as_ref() != Some(&self.core.obstacles()) {
                    self.publish_obstacles(out);
                }
            }
            Input::Odometry => {
                let o: Odometry = decode(named(pool, e)?).map_err(bad)?;
                if let Ok(s) = inputs::block_planner::odometry(&mut self.core, t, &o, &self.frames)
                {
                    self.poses.push(o.header.stamp.as_secs_f64(), s);
                }
            }
            Input::Detections => {
                let c: PointCloud2 = decode(named(pool, e)?).map_err(bad)?;
                let scan =
                    inputs::block_planner::scan(&mut self.core, &c, &self.poses, &self.frames);
                if matches!(&scan, Ok((confirmed, _)) if !confirmed.is_empty()) {
                    self.publish_obstacles(out);
                }
            }
            Input::Goal => {
                let g: PoseStamped = decode(named(pool, e)?).map_err(bad)?;
                let _ = inputs::block_planner::goal(&mut self.core, &g, &self.frames);
            }
            Input::TakenGoal => {
                let g: PoseStamped = decode(named(pool, e)?).map_err(bad)?;
                let _ = inputs::block_planner::taken_goal(&mut self.core, &g, &self.frames);
            }
            Input::TfStatic => {
                let m: TFMessage = decode(named(pool, e)?).map_err(bad)?;
                self.frames.on_tf_static(&m);
            }
            Input::PeerDrift => {
                let (p, jumped_at) =
                    journal::peer_from_values(&e.values).ok_or_else(|| bad_values(e, 6))?;
                let _ = self.core.take_peer_drift(&p, t, jumped_at);
            }
            Input::FirstMap => {
                let (m, site) = pool.take_chart(e, &self.rules, &Default::default())?;
                self.core = (self.make)(&site).map_err(bad)?.without_goal();
                self.site_hgq = site.hgq.clone();
                self.frames.origin = chart::origin(&m);
            }
            Input::Map => {
                // block_planner's on_map, when the chart was taken.
                let (m, site) = pool.take_chart(e, &self.rules, &self.site_hgq)?;
                self.core = self
                    .core
                    .on_new_chart(site.world(), &site.blocks)
                    .map_err(|err| format!("the chart: {err}"))?;
                self.site_hgq = site.hgq.clone();
                self.frames.origin = chart::origin(&m);
                self.published_obstacles = None;
                self.publish_obstacles(out);
            }
            Input::TimeJump => {
                self.poses.clear();
                self.core.on_time_jump();
            }
            Input::Reconfigured => {
                // block_planner's apply_params: the old core kept when refused.
                let (p, cfg) = journal::reconfigured_from_values(&e.values, &self.site_hgq)
                    .ok_or_else(|| bad_values(e, 8))?;
                if let Ok(core) = self.core.with_params(p, cfg) {
                    self.core = core;
                }
            }
            Input::Held => {
                let [jumped, _fingerprint] = e.values[..] else {
                    return Err(bad_values(e, 2));
                };
                let c: PointCloud2 = decode(named(pool, e)?).map_err(bad)?;
                let jumped_at = (!jumped.is_nan()).then_some(jumped);
                let held = inputs::block_planner::held_obstacles(
                    &mut self.core,
                    &c,
                    &self.frames,
                    t,
                    jumped_at,
                );
                if matches!(held, Ok(hgq_core::mission::held::HeldUse::Taken { added, .. }) if added > 0)
                {
                    self.publish_obstacles(out);
                }
            }
            _ => return Err(not_fed(e)),
        }
        Ok(())
    }
}

/// Follows block_planner's `journal` with `core` (fresh, built as the node
/// built it) over the recorded `msgs`.
pub fn follow_planner(
    journal: &[(TickRecord, u64)],
    msgs: &[RecordedMessage],
    core: BlockPlannerCore,
    site_hgq: hgq_core::params::HgqParams,
    rules: ChartRules,
    make: MakeCore<BlockPlannerCore>,
) -> CliResult<PlannerFollowed> {
    let mut pool = Pool::new(msgs)?;
    let mut node = Planner {
        make,
        rules,
        site_hgq,
        core,
        frames: Frames::default(),
        poses: PoseBuffer::new(POSE_HISTORY),
        published_obstacles: None,
    };
    let mut out = PlannerFollowed {
        ticks_recorded: journal.len(),
        ..Default::default()
    };
    // The node publishes its (empty) set once at start, after the chart.
    let first_map = journal
        .first()
        .and_then(|(r, _)| r.entries.first())
        .filter(|e| e.input == Input::FirstMap);
    if let (Some(e), Some((_, log_time))) = (first_map, journal.first()) {
        if let Err(why) = node.take(e, &mut pool, *log_time, &mut out) {
            out.stopped = Some(format!("update 0: {why}"));
            return Ok(out);
        }
    }
    node.publish_obstacles(&mut out);
    'ticks: for (k, (rec, log_time)) in journal.iter().enumerate() {
        if rec.tick != k as u64 {
            out.stopped = Some(gap(k, rec.tick));
            break;
        }
        // The start-up chart was taken before the first publish.
        let skip = usize::from(k == 0 && first_map.is_some());
        for e in &rec.entries[skip..] {
            if let Err(why) = node.take(e, &mut pool, *log_time, &mut out) {
                out.stopped = Some(format!("update {k}: {why}"));
                break 'ticks;
            }
        }
        out.ticks_followed += 1;
        out.followed_until = *log_time;
    }
    Ok(out)
}

/// Why the journal cannot be followed from message `k`, which is tick `tick`.
fn gap(k: usize, tick: u64) -> String {
    if k == 0 {
        format!("the journal starts at tick {tick} (the recorder started after the node)")
    } else {
        format!("journal message for tick {k} missing (next: tick {tick})")
    }
}
