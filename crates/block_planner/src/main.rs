//! `block_planner`: the upper level of HGQ-learning (paper 3.1) as a ROS 2 node.
//! Wiring only: topics <-> `hgq_core::mission::BlockPlannerCore`.
//!
//! Parameters: `scenario` (map geometry, blocks, goal, prior chart and the hgq
//! defaults), `exploration_s`, `replan_threshold`, `extent_share`, `a`, `b`, `gamma`, `alpha`
//! (set from the scenario unless given on the command line; a `ros2 param set`
//! takes effect at once by replanning), `publish_rate_hz`.
//!
//! Subscribes /auv/odom, /sonar/detections (base_link), /goal_pose (map),
//! hgq/goal (the goals path_selector took, latched) and hgq/odom_drift
//! (path_selector's drift estimate: a restarted node starts from it) and
//! hgq/held_obstacles (the obstacles path_selector holds, every one this node
//! published: a restarted node takes them back once); both only path_selector's
//! with `trusted_publishers`.
//! Publishes /hgq/obstacles, /hgq/block_route, /hgq/blocks, hgq/odom_drift (all
//! latched) and /diagnostics (status `block_planner`: phase, known_obstacles,
//! routes, reason).

use std::pin::pin;
use std::time::Duration;

use futures::StreamExt;
use hgq_core::blocks::Block;
use hgq_core::drift::DriftParams;
use hgq_core::mission::held::HeldUse;
use hgq_core::mission::trust::{fully_qualified, Gid, TrustGate};
use hgq_core::mission::{BlockPlannerCore, UpperConfig, UpperPhase};
use hgq_core::params::HgqParams;
use hgq_core::viz;
use hgq_core::world::Point;
use hgq_msgs::geometry_msgs::{PoseStamped, PoseWithCovarianceStamped};
use hgq_msgs::nav_msgs::{OccupancyGrid, Odometry, Path};
use hgq_msgs::sensor_msgs::PointCloud2;
use hgq_msgs::std_msgs::{ColorRGBA, Float64MultiArray, Header};
use hgq_msgs::visualization_msgs::MarkerArray;
use hgq_node::convert::{self, OdomState};
use hgq_node::frames::Frames;
use hgq_node::held;
use hgq_node::inputs::{self, InputError};
use hgq_node::journal::{self, peer_values, Input, Journal};
use hgq_node::odom_drift::{self, DriftPublisher};
use hgq_node::paths::{overridden_params, seed_param};
use hgq_node::planners::{self, GoalStamp, TimeJumps};
use hgq_node::trust::{ParticipantEntitiesInfo, Trust};
use hgq_node::{
    limits, qos, DiagLevel, Diagnostics, ErrorLatch, HgqNode, LogLevel, LogOnce, MessageInfo,
    NodeError, PoseBuffer, Publisher, ReadResult,
};

/// Poses kept for placing detections at their scan's stamp: 10 s at 20 Hz.
const POSE_HISTORY: usize = 200;
use hgq_site::Site;

const DEFAULT_SCENARIO: &str = "launch_scripts/scenarios/paper_2d.yaml";

/// The method's parameters exposed as ROS parameters (name, getter).
const HGQ_PARAMS: [&str; 4] = ["a", "b", "gamma", "alpha"];

fn hgq_from_node(node: &HgqNode, base: &HgqParams) -> Result<HgqParams, NodeError> {
    let mut p = base.clone();
    p.a = node.param_f64("a")?;
    p.b = node.param_f64("b")?;
    p.gamma = node.param_f64("gamma")?;
    p.alpha = node.param_f64("alpha")?;
    Ok(p)
}

fn upper_from_node(node: &HgqNode) -> Result<UpperConfig, NodeError> {
    let drift = DriftParams {
        enabled: node.param_bool("chart_drift")?,
        ..DriftParams::default()
    };
    Ok(UpperConfig {
        exploration_s: node.param_f64("exploration_s")?,
        replan_threshold: node.param_f64("replan_threshold")?,
        drift,
        extent_share: node.param_f64("extent_share")?,
    })
}

struct Outputs {
    obstacles: Publisher<PointCloud2>,
    route: Publisher<Path>,
    blocks: Publisher<MarkerArray>,
    /// The goal taken, latched on `hgq/goal` beside path_selector's: a restarted
    /// path_selector gets the mission's goal back from here (and this node from
    /// path_selector's).
    goal: Publisher<PoseStamped>,
    /// The drift estimate, latched on `hgq/odom_drift` for path_selector.
    drift: DriftPublisher,
    diagnostics: Diagnostics,
    /// The inputs the core took and when, one message per update
    /// ([`hgq_node::journal`]): `hgq replay` follows it.
    journal: Publisher<Float64MultiArray>,
}

/// With `trusted_publishers`: `hgq/odom_drift` and `hgq/held_obstacles` are
/// taken only from the namespace's path_selector ([`hgq_core::mission::trust`]).
struct Trusted {
    trust: Trust,
    drift: TrustGate<PoseWithCovarianceStamped>,
    held: TrustGate<PointCloud2>,
}

struct Planner {
    node: HgqNode,
    site: Site,
    core: BlockPlannerCore,
    out: Outputs,
    latch: ErrorLatch,
    /// What start-up order explains (a scan before the first odometry): info, once.
    startup: LogOnce,
    odom: Option<OdomState>,
    /// Recent poses by stamp: detections are placed with the pose of their scan.
    poses: PoseBuffer,
    published_obstacles: Option<Vec<hgq_core::ObstacleEstimate>>,
    params_dirty: bool,
    last_error: Option<String>,
    /// The frame names and the static transforms.
    frames: Frames,
    /// `/clock` going back.
    jumps: TimeJumps,
    /// The stamp of the goal held, for `hgq/goal`'s order ([`GoalStamp`]).
    goal_stamp: GoalStamp,
    /// The graph and the gate of `hgq/odom_drift`, with `trusted_publishers`.
    trust: Option<Trusted>,
    /// This node's own `hgq/odom_drift` writer: its samples come back on the
    /// reader and are skipped.
    own_drift: Gid,
    journal: Journal,
}

impl Planner {
    fn header(&self) -> Header {
        Header::new(&self.frames.global, self.node.clock().stamp())
    }

    /// Applies changed parameters: the core goes on with them, keeping what it
    /// has seen ([`BlockPlannerCore::with_params`]), and plans the route again.
    fn apply_params(&mut self) {
        self.params_dirty = false;
        let t = self.node.clock().now_secs();
        let journal = &mut self.journal;
        let next = hgq_from_node(&self.node, &self.site.hgq)
            .map_err(|e| e.to_string())
            .and_then(|p| {
                let cfg = upper_from_node(&self.node).map_err(|e| e.to_string())?;
                let values = journal::reconfigured_values(&p, &cfg);
                journal.record_values(Input::Reconfigured, t, Default::default(), &values);
                self.core.with_params(p, cfg).map_err(|e| e.to_string())
            });
        match next {
            Ok(core) => {
                self.core = core;
                self.node
                    .logger()
                    .info("parameters changed: replanning with the new values");
            }
            Err(e) => self
                .node
                .logger()
                .error(format!("parameters refused, keeping the old ones: {e}")),
        }
    }

    fn on_odometry(&mut self, m: &Odometry) {
        self.watch_time_jumps();
        let t = self.node.clock().now_secs();
        self.journal
            .record_message(Input::Odometry, t, m.header.stamp, m);
        match inputs::block_planner::odometry(&mut self.core, t, m, &self.frames) {
            Ok(s) => {
                self.latch.clear("odometry");
                self.odom = Some(s);
                self.poses.push(m.header.stamp.as_secs_f64(), s);
            }
            Err(e) => {
                self.latch
                    .report("odometry", format!("odometry ignored: {e}"));
            }
        }
    }

    fn on_detections(&mut self, m: &PointCloud2) {
        let t = self.node.clock().now_secs();
        self.journal
            .record_message(Input::Detections, t, m.header.stamp, m);
        let (confirmed, skipped) =
            match inputs::block_planner::scan(&mut self.core, m, &self.poses, &self.frames) {
                Ok(v) => v,
                Err(e @ InputError::NoPose) => {
                    self.startup.report(
                        "detections_before_odometry",
                        format!("sonar detections ignored: {e}"),
                    );
                    return;
                }
                Err(e) => {
                    self.latch.report(
                        &format!("detections_{}", e.key()),
                        format!("sonar detections ignored: {e}"),
                    );
                    return;
                }
            };
        if let Some(e) = skipped {
            self.latch
                .report("detections_values", format!("some detections skipped: {e}"));
        }
        if !confirmed.is_empty() {
            self.node.logger().info(format!(
                "{} new obstacle(s) confirmed, {} known",
                confirmed.len(),
                self.core.obstacles().len()
            ));
            self.publish_obstacles();
        }
    }

    fn on_goal(&mut self, m: &PoseStamped) -> bool {
        let t = self.node.clock().now_secs();
        self.journal
            .record_message(Input::Goal, t, m.header.stamp, m);
        match inputs::block_planner::goal(&mut self.core, m, &self.frames) {
            Ok(g) => {
                self.goal_stamp.set(self.node.clock().stamp());
                self.node
                    .logger()
                    .info(format!("new goal {:?}", coords(&g)));
                self.publish_goal();
                true
            }
            Err(e) => {
                self.node.logger().error(format!(
                    "goal refused: {e}; keeping goal {:?}",
                    coords(&self.core.goal())
                ));
                false
            }
        }
    }

    /// A `/clock` that went back (a restarted simulator) resets the time-based
    /// state: the core's clocks and position, and the pose buffer.
    fn watch_time_jumps(&mut self) {
        if self
            .jumps
            .check(&self.node, &mut self.poses, &mut self.odom)
        {
            let t = self.node.clock().now_secs();
            self.journal.record(Input::TimeJump, t, Default::default());
            self.core.on_time_jump();
            self.goal_stamp.reset();
        }
    }

    /// A `hgq/odom_drift` sample: not this node's own, through the trust gate
    /// when it is on.
    fn drift_sample(&mut self, m: PoseWithCovarianceStamped, info: &MessageInfo) {
        if hgq_node::trust::writer_of(info) == self.own_drift {
            return;
        }
        let m = match self.trust.as_mut() {
            None => Some(m),
            Some(t) => t.trust.admit(&mut t.drift, odom_drift::TOPIC, info, m),
        };
        if let Some(m) = m {
            self.on_peer_drift(&m);
        }
    }

    /// A `ros_discovery_info` sample (or the tick, `None`): the held
    /// `hgq/odom_drift` sample the graph now decides.
    fn on_graph(&mut self, sample: Option<ReadResult<(ParticipantEntitiesInfo, MessageInfo)>>) {
        let Some(t) = self.trust.as_mut() else {
            return;
        };
        if let Some(sample) = sample {
            t.trust.on_graph(sample, &self.latch);
        }
        let drift = t.trust.release(&mut t.drift, odom_drift::TOPIC);
        let held = t.trust.release(&mut t.held, held::TOPIC);
        if let Some(m) = drift {
            self.on_peer_drift(&m);
        }
        if let Some(m) = held {
            self.on_held(&m);
        }
    }

    /// A `hgq/held_obstacles` sample: through the trust gate when it is on.
    fn held_sample(&mut self, m: PointCloud2, info: &MessageInfo) {
        let m = match self.trust.as_mut() {
            None => Some(m),
            Some(t) => t.trust.admit(&mut t.held, held::TOPIC, info, m),
        };
        if let Some(m) = m {
            self.on_held(&m);
        }
    }

    /// The obstacles path_selector holds: taken back by a core that has not
    /// taken a set yet (this node just started), with the older sets of the old
    /// run that come late ([`BlockPlannerCore::take_held_obstacles`]); what is
    /// added is published and planned on.
    fn on_held(&mut self, m: &PointCloud2) {
        self.watch_time_jumps();
        let now = self.node.clock().now_secs();
        let jumped_at = self.jumps.at();
        let jumped = jumped_at.unwrap_or(f64::NAN);
        self.journal.record_values(
            Input::Held,
            now,
            m.header.stamp,
            &[jumped, journal::fingerprint(m)],
        );
        match inputs::block_planner::held_obstacles(&mut self.core, m, &self.frames, now, jumped_at)
        {
            Ok(HeldUse::Taken { added: 0, .. }) | Ok(HeldUse::Kept(_)) => {
                self.latch.clear("held_obstacles");
            }
            Ok(HeldUse::Taken { added, known }) => {
                self.latch.clear("held_obstacles");
                self.node.logger().info(format!(
                    "{added} obstacle(s) taken back from path_selector on {} ({known} known already), {} known",
                    held::TOPIC,
                    self.core.obstacles().len()
                ));
                self.publish_obstacles();
                self.update();
            }
            Err(e) => {
                self.latch.report(
                    "held_obstacles",
                    format!("{} from path_selector refused: {e}", held::TOPIC),
                );
            }
        }
    }

    /// path_selector's drift estimate: a fresh own estimate (this node just
    /// started, or the clock went back) becomes it
    /// ([`BlockPlannerCore::take_peer_drift`]).
    fn on_peer_drift(&mut self, m: &PoseWithCovarianceStamped) {
        self.watch_time_jumps();
        let now = self.node.clock().now_secs();
        let jumped_at = self.jumps.at();
        let core = &mut self.core;
        let journal = &mut self.journal;
        let taken = odom_drift::on_peer_sample(
            m,
            &self.frames,
            "path_selector",
            self.node.logger(),
            &self.latch,
            |p| {
                journal.record_values(
                    Input::PeerDrift,
                    now,
                    m.header.stamp,
                    &peer_values(p, jumped_at),
                );
                core.take_peer_drift(p, now, jumped_at)
            },
        );
        if taken.is_some() {
            self.publish_drift();
        }
    }

    /// The drift estimate on `hgq/odom_drift` (paced by [`DriftPublisher`]),
    /// after any clock jump is taken in.
    fn publish_drift(&mut self) {
        self.watch_time_jumps();
        let h = self.header();
        self.out.drift.publish(h, self.core.drift(), &self.latch);
    }

    /// The goal held, on `hgq/goal` (latched).
    fn publish_goal(&self) {
        planners::publish_goal(
            &self.out.goal,
            &self.node,
            &self.frames,
            &self.core.goal(),
            &self.goal_stamp,
            &self.latch,
        );
    }

    /// A goal path_selector took (`hgq/goal`): the same as one on `goal_pose`,
    /// except that the goal already held is no news (it is usually both).
    fn on_taken_goal(&mut self, m: &PoseStamped) -> bool {
        if !self.goal_stamp.is_newer(&m.header.stamp) {
            // This node's own sample, or a goal older than the one held.
            return false;
        }
        let t = self.node.clock().now_secs();
        self.journal
            .record_message(Input::TakenGoal, t, m.header.stamp, m);
        match inputs::block_planner::taken_goal(&mut self.core, m, &self.frames) {
            Ok(None) => {
                self.goal_stamp.set(m.header.stamp);
                false
            }
            Ok(Some(g)) => {
                self.goal_stamp.set(m.header.stamp);
                self.node.logger().info(format!(
                    "new goal {:?} (taken by path_selector)",
                    coords(&g)
                ));
                self.publish_goal();
                true
            }
            Err(e) => {
                self.node.logger().error(format!(
                    "hgq/goal refused: {e}; keeping goal {:?}",
                    coords(&self.core.goal())
                ));
                false
            }
        }
    }

    /// A new chart on `map_topic` replaces the old one
    /// ([`BlockPlannerCore::on_new_chart`]); a malformed one is refused and the
    /// last good chart kept. Returns whether it was taken.
    fn on_map(&mut self, m: &OccupancyGrid, rules: &hgq_site::ChartRules) -> bool {
        let next = hgq_node::chart::site(m, rules, &self.site.hgq)
            .map_err(|e| e.to_string())
            .and_then(|site| {
                let core = self
                    .core
                    .on_new_chart(site.world(), &site.blocks)
                    .map_err(|e| e.to_string())?;
                Ok((site, core))
            });
        match next {
            Ok((site, core)) => {
                let t = self.node.clock().now_secs();
                self.journal
                    .record_message(Input::Map, t, m.header.stamp, m);
                self.node.logger().info(format!(
                    "new chart: {} x {} cells of {} m, blocks {:?}; replanning",
                    m.info.width, m.info.height, m.info.resolution, site.blocks
                ));
                self.site = site;
                self.core = core;
                self.frames.origin = hgq_node::chart::origin(m);
                self.published_obstacles = None;
                self.latch.clear("map");
                self.publish_obstacles();
                true
            }
            Err(e) => {
                self.latch
                    .report("map", format!("map refused, keeping the last chart: {e}"));
                false
            }
        }
    }

    /// Plans when due and publishes a new route.
    fn update(&mut self) {
        if self.params_dirty {
            self.apply_params();
        }
        self.watch_time_jumps();
        let t = self.node.clock().now_secs();
        match self.core.update(t) {
            Ok(Some(route)) => {
                let blocks = route.blocks.clone();
                self.last_error = None;
                self.latch.clear("plan");
                self.node.logger().info(format!(
                    "block route {} (route {})",
                    fmt_route(&blocks),
                    self.core.routes_planned()
                ));
                self.publish_route(&blocks);
            }
            Ok(None) => {}
            Err(e) => {
                self.last_error = Some(e.to_string());
                self.latch.report("plan", format!("no block route: {e}"));
            }
        }
        let now = self.core.obstacles();
        if self.published_obstacles.as_ref() != Some(&now) {
            self.publish_obstacles();
        }
        if let Err(e) = self.out.journal.publish(self.journal.tick(t, &[])) {
            self.latch.report(
                "publish_journal",
                format!("publish {}: {e:?}", journal::PLANNER.topic),
            );
        }
    }

    fn publish_obstacles(&mut self) {
        let obstacles = self.core.obstacles();
        let global = convert::obstacles_to_global(&self.frames, &obstacles);
        let msg = convert::obstacles_to_cloud(self.header(), &global);
        if let Err(e) = self.out.obstacles.publish(msg) {
            self.latch.report(
                "publish_obstacles",
                format!("publish /hgq/obstacles: {e:?}"),
            );
        }
        self.published_obstacles = Some(obstacles);
    }

    fn publish_route(&self, route: &[Block]) {
        let bg = self.core.blocks();
        let h = self.header();
        let centres = self.frames.to_global_all(&viz::route_centres(bg, route));
        let path = convert::path_to_msg(h.clone(), &centres);
        if let Err(e) = self.out.route.publish(path) {
            self.latch
                .report("publish_route", format!("publish /hgq/block_route: {e:?}"));
        }
        self.publish_blocks(route);
    }

    fn publish_blocks(&self, route: &[Block]) {
        let bg = self.core.blocks();
        let h = self.header();
        let mut markers = vec![
            convert::delete_all_marker(&h),
            convert::line_list_marker(
                &h,
                "block_borders",
                0,
                &viz::block_border_segments(bg)
                    .iter()
                    .map(|(a, b)| (self.frames.to_global(a), self.frames.to_global(b)))
                    .collect::<Vec<_>>(),
                0.05,
                ColorRGBA::new(0.8, 0.8, 0.8, 1.0),
            ),
        ];
        for (i, b) in route.iter().enumerate() {
            let (c, s) = viz::block_box(bg, *b, 0.05);
            let c = self.frames.to_global(&c);
            markers.push(convert::cube_marker(
                &h,
                "block_route",
                i as i32,
                &c,
                &s,
                ColorRGBA::new(0.1, 0.8, 0.2, 0.2),
            ));
        }
        if let Err(e) = self.out.blocks.publish(MarkerArray { markers }) {
            self.latch
                .report("publish_blocks", format!("publish /hgq/blocks: {e:?}"));
        }
    }

    fn publish_diagnostics(&self) {
        let t = self.node.clock().now_secs();
        let (phase, remaining) = match self.core.phase(t) {
            UpperPhase::WaitingForPosition => ("waiting_for_position", 0.0),
            UpperPhase::Exploring { remaining_s } => ("exploring", remaining_s),
            UpperPhase::Routed => ("routed", 0.0),
        };
        let route = self
            .core
            .route()
            .map(|r| fmt_route(&r.blocks))
            .unwrap_or_default();
        let reason = self.last_error.clone().unwrap_or_default();
        let level = if self.last_error.is_some() {
            DiagLevel::Error
        } else if phase == "routed" {
            DiagLevel::Ok
        } else {
            DiagLevel::Warn
        };
        let values = [
            ("phase", phase.to_string()),
            ("known_obstacles", self.core.obstacles().len().to_string()),
            ("routes", self.core.routes_planned().to_string()),
            ("route", route),
            ("goal", format!("{:?}", coords(&self.core.goal()))),
            ("exploration_remaining_s", format!("{remaining:.1}")),
            ("odom_drift_m", odom_drift::fmt_bias(self.core.drift())),
            (
                "odom_drift_sd_m",
                format!("{:.3}", self.core.drift().variance().sqrt()),
            ),
            ("reason", reason.clone()),
        ];
        let message = if reason.is_empty() { phase } else { &reason };
        let mut main = self
            .out
            .diagnostics
            .status(level, "planner", message, values);
        main.name = self.node.name().to_string();
        let input = self.out.diagnostics.latch_status("input", &self.latch);
        if let Err(e) = self.out.diagnostics.publish(vec![main, input]) {
            self.latch.report("publish_diagnostics", e);
        }
    }
}

fn coords(p: &Point) -> [f64; 3] {
    [p.x, p.y, p.z]
}

fn fmt_route(route: &[Block]) -> String {
    let parts: Vec<String> = route
        .iter()
        .map(|b| format!("({},{},{})", b.x, b.y, b.z))
        .collect();
    parts.join(" ")
}

async fn run() -> Result<(), String> {
    let d = HgqParams::default();
    let cfg = UpperConfig::default();
    let node = hgq_node::frames::declare(hgq_node::chart::declare(HgqNode::builder("block_planner")))
        .args(std::env::args())
        .declare(
            "scenario",
            DEFAULT_SCENARIO,
            "Scenario file: map, blocks, goal, prior chart, hgq defaults (relative to the repo root or cwd); empty = the chart from map_topic",
        )
        .declare_range(
            "exploration_s",
            cfg.exploration_s,
            0.0,
            3600.0,
            "Exploration before the first route [s] (paper step 2); 0 = plan at once on the prior chart",
        )
        .declare_range(
            "replan_threshold",
            cfg.replan_threshold,
            0.0,
            10.0,
            "Replan when a block reward moves by more than this fraction of the largest [1]",
        )
        .declare_range(
            "extent_share",
            cfg.extent_share,
            0.0,
            1.0,
            "A confirmed obstacle's returns in another cell mark that cell too when they are this share of its returns [1]; 0 = off",
        )
        .declare_range("a", d.a, -1000.0, 1000.0, "Weight of h1 (sum of rewards in a block) in r = a*h1 + b*(h2+h3) [1]; default: the scenario's")
        .declare_range("b", d.b, -1000.0, 1000.0, "Weight of h2+h3 (obstacle position variances) in r [1/m^2]; default: the scenario's")
        .declare_range("gamma", d.gamma, 0.001, 0.999, "Discount factor (paper: 0.5); default: the scenario's")
        .declare_range("alpha", d.alpha, 0.001, 1.0, "Learning rate (paper: 0.7); default: the scenario's")
        .declare_range("publish_rate_hz", 2.0, 0.1, 100.0, "Planning / publishing rate [Hz]")
        .declare("chart_drift", true, "Correct the odometry's drift with sonar returns of charted cells (cell-centre returns)")
        .declare("trusted_publishers", true, "Take hgq/odom_drift and hgq/held_obstacles only from the path_selector of this namespace, by the writer's node in the ROS graph (read at start)")
        .build()
        .map_err(|e| e.to_string())?;
    let log = node.logger().clone();

    let mut frames = Frames::from_node(&node)?;
    // An empty scenario: the chart comes from map_topic (a real vehicle's site).
    let hgq_node::chart::Loaded {
        site: scenario,
        path: scenario_path,
        rules: chart_rules,
        maps: map_sub,
        first_map,
    } = hgq_node::chart::load(&node, &mut frames).await?;
    let overridden = overridden_params(&node).map_err(|e| e.to_string())?;
    let h = &scenario.hgq;
    for (name, v) in HGQ_PARAMS.iter().zip([h.a, h.b, h.gamma, h.alpha]) {
        seed_param(&node, &overridden, name, v).map_err(|e| e.to_string())?;
    }
    let params = hgq_from_node(&node, &scenario.hgq).map_err(|e| e.to_string())?;
    let cfg = upper_from_node(&node).map_err(|e| e.to_string())?;
    let core = BlockPlannerCore::new(scenario.world(), &scenario.blocks, params, cfg)
        .map_err(|e| format!("scenario {}: {e}", scenario_path.display()))?;
    // A chart from /map carries no goal: wait for one.
    let core = if map_sub.is_some() {
        core.without_goal()
    } else {
        core
    };

    let out = Outputs {
        obstacles: node
            .publisher("hgq/obstacles", qos::latched())
            .map_err(|e| e.to_string())?,
        route: node
            .publisher("hgq/block_route", qos::latched())
            .map_err(|e| e.to_string())?,
        blocks: node
            .publisher("hgq/blocks", qos::latched())
            .map_err(|e| e.to_string())?,
        goal: node
            .publisher("hgq/goal", qos::latched())
            .map_err(|e| e.to_string())?,
        drift: DriftPublisher::new(
            node.publisher(odom_drift::TOPIC, qos::latched())
                .map_err(|e| e.to_string())?,
        ),
        diagnostics: Diagnostics::new(&node).map_err(|e| e.to_string())?,
        // Latched and deep: a recorder that joins late still gets the first
        // updates (500 s at 2 Hz).
        journal: node
            .publisher(journal::PLANNER.topic, qos::latched_depth(journal::HISTORY))
            .map_err(|e| e.to_string())?,
    };
    let odom_sub = node
        .subscription::<Odometry>("auv/odom", qos::best_effort(5))
        .map_err(|e| e.to_string())?;
    let det_sub = node
        .subscription_limited::<PointCloud2>("sonar/detections", qos::best_effort(5), limits::SCAN)
        .map_err(|e| e.to_string())?;
    // path_selector republishes every goal it takes (from goal_pose or its
    // navigate_to_pose action) here, latched: a goal sent on the action, or
    // before this node started, reaches the upper level too.
    let taken_goal_sub = node
        .subscription::<PoseStamped>("hgq/goal", qos::latched())
        .map_err(|e| e.to_string())?;
    let goal_sub = node
        .subscription::<PoseStamped>("goal_pose", qos::reliable(1)) // the latest goal wins; RustDDS keeps 1 sample
        .map_err(|e| e.to_string())?;
    let tf_static_sub = planners::subscribe_tf_static(&node).map_err(|e| e.to_string())?;
    // path_selector's drift estimate, latched: a restarted node starts from it.
    // Depth 4: this node's own samples come on the same topic.
    let drift_sub = node
        .subscription::<PoseWithCovarianceStamped>(odom_drift::TOPIC, qos::latched_depth(4))
        .map_err(|e| e.to_string())?;
    // The obstacles path_selector holds, latched: a restarted node takes them back.
    let held_sub = node
        .subscription_limited::<PointCloud2>(
            held::TOPIC,
            qos::latched(),
            inputs::block_planner::held_limits(&core),
        )
        .map_err(|e| e.to_string())?;
    let trusted_publishers = node
        .param_bool("trusted_publishers")
        .map_err(|e| e.to_string())?;
    let graph_sub = if trusted_publishers {
        Some(hgq_node::trust::subscribe_graph(&node).map_err(|e| e.to_string())?)
    } else {
        None
    };
    let trusted = trusted_publishers.then(|| {
        let expected = fully_qualified(node.namespace(), "path_selector");
        log.info(format!(
            "hgq/odom_drift and hgq/held_obstacles are taken only from {expected} (trusted_publishers)"
        ));
        Trusted {
            trust: Trust::new(log.clone()),
            drift: TrustGate::new(expected.clone(), hgq_node::trust::HOLD_S),
            held: TrustGate::new(expected, hgq_node::trust::HOLD_S),
        }
    });

    log.info(format!(
        "{} on scenario {} ({}D, blocks {:?}, goal {:?})",
        node.fully_qualified_name(),
        scenario_path.display(),
        scenario.dims(),
        scenario.blocks,
        coords(&scenario.goal)
    ));
    let latch = ErrorLatch::new(log.clone()).with_level(LogLevel::Error);
    let startup = LogOnce::new(log.clone()).with_level(LogLevel::Info);
    let mut params_rx = node.params();
    params_rx.borrow_and_update();
    let rate = |hz: f64| Duration::from_secs_f64(1.0 / hz.clamp(0.1, 100.0));
    // On the node's clock (mission time under use_sim_time).
    let mut tick = node
        .clock()
        .rate(rate(node.param_f64("publish_rate_hz").unwrap_or(2.0)));

    let own_drift = out.drift.gid();
    let mut p = Planner {
        trust: trusted,
        own_drift,
        journal: Journal::new(journal::PLANNER),
        node,
        site: scenario,
        core,
        out,
        latch,
        startup,
        odom: None,
        poses: PoseBuffer::new(POSE_HISTORY),
        published_obstacles: None,
        params_dirty: false,
        last_error: None,
        frames,
        jumps: TimeJumps::new(),
        goal_stamp: GoalStamp::default(),
    };
    if let Some((stamp, fingerprint)) = first_map {
        let t = p.node.clock().now_secs();
        p.journal
            .record_values(Input::FirstMap, t, stamp, &[fingerprint]);
    }
    p.publish_obstacles();
    p.publish_blocks(&[]);

    // The streams borrow the subscriptions: they end with this block.
    let why = {
        let mut odom = pin!(odom_sub.async_stream());
        let mut dets = pin!(det_sub.async_stream());
        let mut goals = pin!(goal_sub.async_stream());
        let mut taken_goals = pin!(taken_goal_sub.async_stream());
        let mut tf_static = pin!(tf_static_sub.async_stream());
        let mut drifts = pin!(drift_sub.async_stream());
        let mut helds = pin!(held_sub.async_stream());
        let mut graph: std::pin::Pin<Box<dyn futures::Stream<Item = _> + Send + '_>> =
            match &graph_sub {
                Some(sub) => Box::pin(sub.async_stream()),
                None => Box::pin(futures::stream::pending()),
            };
        let mut maps = hgq_node::chart::updates(map_sub.as_ref());
        loop {
            tokio::select! {
                why = p.node.shutdown().wait() => break why,
                r = params_rx.changed() => {
                    if r.is_err() { break "parameter channel closed"; }
                    let v = params_rx.borrow_and_update().clone();
                    if let Ok(hz) = v.f64("publish_rate_hz") {
                        tick = p.node.clock().rate(rate(hz));
                    }
                    p.params_dirty = true;
                    p.update();
                }
                Some(m) = odom.next() => match m {
                    Ok((m, _)) => {
                        let first = p.odom.is_none();
                        p.on_odometry(&m);
                        if first && p.odom.is_some() { p.update(); }
                    }
                    Err(e) => { p.latch.report(&limits::read_key("odometry", &e), format!("/auv/odom: {}", limits::read_reason(&e))); }
                },
                Some(m) = dets.next() => match m {
                    Ok((m, _)) => p.on_detections(&m),
                    Err(e) => { p.latch.report(&limits::read_key("detections", &e), format!("/sonar/detections: {}", limits::read_reason(&e))); }
                },
                Some(m) = goals.next() => match m {
                    Ok((m, _)) => { if p.on_goal(&m) { p.update(); } }
                    Err(e) => { p.latch.report(&limits::read_key("goal", &e), format!("/goal_pose: {}", limits::read_reason(&e))); }
                },
                Some(m) = taken_goals.next() => match m {
                    Ok((m, _)) => { if p.on_taken_goal(&m) { p.update(); } }
                    Err(e) => { p.latch.report("goal_read", format!("hgq/goal: {e:?}")); }
                },
                Some(m) = tf_static.next() => {
                    if let Ok((m, _)) = &m {
                        let stamp = m.transforms.first().map(|x| x.header.stamp).unwrap_or_default();
                        p.journal.record_message(Input::TfStatic, p.node.clock().now_secs(), stamp, m);
                    }
                    planners::on_tf_static(&mut p.frames, m, &p.latch)
                }
                Some(m) = drifts.next() => match m {
                    Ok((m, info)) => p.drift_sample(m, &info),
                    Err(e) => { p.latch.report(&limits::read_key("odom_drift", &e), format!("hgq/odom_drift: {}", limits::read_reason(&e))); }
                },
                Some(m) = helds.next() => match m {
                    Ok((m, info)) => p.held_sample(m, &info),
                    Err(e) => { p.latch.report(&limits::read_key("held_obstacles", &e), format!("{}: {}", held::TOPIC, limits::read_reason(&e))); }
                },
                Some(m) = graph.next() => p.on_graph(Some(m)),
                Some(m) = maps.next() => match m {
                    Ok((m, _)) => { if p.on_map(&m, &chart_rules) { p.update(); } }
                    Err(e) => { p.latch.report("map_read", format!("map: {e:?}")); }
                },
                _ = tick.tick() => {
                    p.update();
                    p.on_graph(None);
                    p.publish_drift();
                    p.publish_diagnostics();
                }
            }
        }
    };
    log.info(format!("{why}: shutting down"));
    // Every endpoint before the node ([`HgqNode::close`]).
    drop((
        odom_sub,
        det_sub,
        goal_sub,
        taken_goal_sub,
        tf_static_sub,
        drift_sub,
        held_sub,
        graph_sub,
        map_sub,
    ));
    let Planner { node, out, .. } = p;
    drop(out);
    node.close().await;
    Ok(())
}

#[tokio::main]
async fn main() {
    if let Err(e) = run().await {
        eprintln!("block_planner: {e}");
        std::process::exit(1);
    }
}
