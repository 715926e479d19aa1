//! `path_selector`: the lower level of HGQ-learning (paper 3.2, steps 4-12) as a
//! ROS 2 node. Wiring only: topics <-> `hgq_core::mission::PathSelectorCore`.
//!
//! Parameters: `scenario`, `control_rate_hz`, the method's `a`, `b`, `gamma`,
//! `alpha`, `sigma2`, `paths` (from the scenario unless given on the command
//! line), guidance `max_speed`, `lookahead_m`, `goal_tolerance_m`, the
//! follower's `vehicle_radius_m`, `clearance_margin_m`, `desired_clearance_m`, and
//! the heading loop `heading_gain`, `max_yaw_rate` (these two apply at once; the
//! rest are read at start).
//!
//! Subscribes /auv/odom, /hgq/obstacles, /hgq/block_route, /goal_pose, and
//! /sonar/detections (returns of charted cells correct the odometry's drift),
//! and hgq/odom_drift (block_planner's drift estimate: a restarted node starts
//! from it).
//! Publishes /auv/cmd_vel (body frame), /hgq/path, /hgq/candidates,
//! /hgq/q_field (latched), /hgq/estimate, hgq/odom_drift (latched),
//! hgq/held_obstacles (latched: every obstacle block_planner published, the
//! latest estimate of each, for a restarted block_planner), map -> odom
//! on /tf and /diagnostics (status `path_selector`: phase, switches,
//! distance_to_goal_m, reason).

use std::pin::pin;
use std::time::Duration;

use futures::StreamExt;
use hgq_core::mission::trust::{fully_qualified, TrustGate};
use hgq_core::mission::ROUTE_FOR_ANOTHER_GOAL;
use hgq_core::mission::{
    map_vector_to_body, NavFailure, NavStatus, Navigation, PathSelectorCore, Phase, RouteUse,
    SelectorConfig,
};
use hgq_core::params::HgqParams;
use hgq_core::planner::SwitchOutcome;
use hgq_core::safety::Zone;
use hgq_core::viz;
use hgq_msgs::geometry_msgs::{
    Pose, PoseStamped, PoseWithCovarianceStamped, Quaternion, Transform, TransformStamped, Twist,
};
use hgq_msgs::nav2_msgs::NavigateToPoseGoal;
use hgq_msgs::nav_msgs::{GetPlanRequest, GetPlanResponse, OccupancyGrid, Odometry, Path};
use hgq_msgs::sensor_msgs::PointCloud2;
use hgq_msgs::std_msgs::{ColorRGBA, Float64MultiArray, Header};
use hgq_msgs::tf2_msgs::TFMessage;
use hgq_msgs::visualization_msgs::MarkerArray;
use hgq_node::convert::{self, OdomState};
use hgq_node::frames::Frames;
use hgq_node::held::{self, HeldPublisher};
use hgq_node::inputs::{self, InputError};
use hgq_node::journal::{self, Input, Journal};
use hgq_node::odom_drift::{self, DriftPublisher};
use hgq_node::paths::{overridden_params, seed_param};
use hgq_node::planners::{self, GoalStamp, TimeJumps};
use hgq_node::services::{
    self, CancelHandle, GoalEndStatus, NavEvent, NavHandle, NavigateServer, NewGoalHandle,
};
use hgq_node::trust::{ParticipantEntitiesInfo, Trust};
use hgq_node::{
    limits, qos, DiagLevel, Diagnostics, ErrorLatch, HgqNode, LogLevel, LogOnce, NodeError,
    PoseBuffer, Publisher,
};
use hgq_node::{MessageInfo, ReadResult};

/// Raw odometry poses kept for matching sonar scans: 10 s at 20 Hz.
const POSE_HISTORY: usize = 200;

const DEFAULT_SCENARIO: &str = "launch_scripts/scenarios/paper_2d.yaml";
/// Parameters the core is built from once, at start.
const READ_AT_START: [&str; 30] = [
    "scenario",
    "a",
    "b",
    "gamma",
    "alpha",
    "sigma2",
    "paths",
    "max_speed",
    "lookahead_m",
    "goal_tolerance_m",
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
    "trusted_publishers",
];

fn hgq_from_node(node: &HgqNode, base: &HgqParams) -> Result<HgqParams, NodeError> {
    let mut p = base.clone();
    p.a = node.param_f64("a")?;
    p.b = node.param_f64("b")?;
    p.gamma = node.param_f64("gamma")?;
    p.alpha = node.param_f64("alpha")?;
    p.sigma2 = node.param_f64("sigma2")?;
    p.paths = node.param_i64("paths")?.max(0) as usize;
    Ok(p)
}

fn selector_from_node(node: &HgqNode) -> Result<SelectorConfig, String> {
    inputs::selector::config(
        |name| node.param_f64(name).map(Some).map_err(|e| e.to_string()),
        |name| node.param_bool(name).map(Some).map_err(|e| e.to_string()),
    )
}

struct Outputs {
    cmd: Publisher<Twist>,
    path: Publisher<Path>,
    candidates: Publisher<MarkerArray>,
    q_field: Publisher<OccupancyGrid>,
    estimate: Publisher<Odometry>,
    /// Every goal taken (from `goal_pose` or the action), latched, for
    /// block_planner and for late joiners.
    goal: Publisher<PoseStamped>,
    /// `global_frame -> odom_frame`.
    tf: Publisher<TFMessage>,
    /// The drift estimate, latched on `hgq/odom_drift` for block_planner.
    drift: DriftPublisher,
    /// Every obstacle block_planner published, latched on
    /// `hgq/held_obstacles`: a restarted block_planner takes them back.
    held: HeldPublisher,
    diagnostics: Diagnostics,
    /// The inputs the core took and when, one message per tick
    /// ([`hgq_node::journal`]): `hgq replay` follows it.
    journal: Publisher<Float64MultiArray>,
}

struct Selector {
    node: HgqNode,
    core: PathSelectorCore,
    out: Outputs,
    latch: ErrorLatch,
    /// Warnings logged once per cause (a route for another goal).
    notes: ErrorLatch,
    /// What start-up order explains (a scan before the first odometry): info, once.
    startup: LogOnce,
    odom: Option<OdomState>,
    /// Recent raw odometry poses by stamp: a sonar scan is matched to the chart
    /// with the pose it was taken at.
    poses: PoseBuffer,
    published_version: Option<u64>,
    last_phase: &'static str,
    last_error: Option<String>,
    /// The command settings (heading loop), updated when its parameters change.
    cmd_cfg: SelectorConfig,
    navigate: NavigateServer,
    /// The `navigate_to_pose` goal being run.
    nav: Option<(NavHandle, Navigation)>,
    /// The frame names and the static transforms.
    frames: Frames,
    /// `/clock` going back.
    jumps: TimeJumps,
    /// The stamp of the goal held, for `hgq/goal`'s order ([`GoalStamp`]).
    goal_stamp: GoalStamp,
    /// With `trusted_publishers`: the graph and the gates of the topics
    /// block_planner publishes for this node.
    trust: Option<Trusted>,
    /// This node's own `hgq/odom_drift` writer: its samples come back on the
    /// reader and are skipped.
    own_drift: hgq_core::mission::trust::Gid,
    journal: Journal,
}

/// `m` of `topic` through its gate when the trust check is on, else as it is.
fn admit<T>(
    gate: Option<(&Trust, &mut TrustGate<T>)>,
    topic: &str,
    info: &MessageInfo,
    m: T,
) -> Option<T> {
    match gate {
        None => Some(m),
        Some((trust, gate)) => trust.admit(gate, topic, info, m),
    }
}

/// `hgq/block_route`, `hgq/obstacles` and `hgq/odom_drift` are taken only from
/// the namespace's block_planner ([`hgq_core::mission::trust`]).
struct Trusted {
    trust: Trust,
    routes: TrustGate<Path>,
    obstacles: TrustGate<PointCloud2>,
    drift: TrustGate<PoseWithCovarianceStamped>,
}

impl Selector {
    fn header(&self) -> Header {
        Header::new(&self.frames.global, self.node.clock().stamp())
    }

    /// REP-105: `global_frame -> odom_frame` on /tf carries the odometry drift the
    /// lower level estimates from the chart (map = odom - drift), as a
    /// localization node would publish it.
    fn publish_map_to_odom(&self) {
        let bias = self.core.drift().bias();
        let msg = TFMessage {
            transforms: vec![TransformStamped {
                header: self.header(),
                child_frame_id: self.frames.odom.clone(),
                transform: Transform {
                    translation: hgq_msgs::geometry_msgs::Vector3::new(-bias.x, -bias.y, -bias.z),
                    rotation: Quaternion::IDENTITY,
                },
            }],
        };
        if let Err(e) = self.out.tf.publish(msg) {
            self.latch
                .report("publish_tf", format!("publish /tf: {e:?}"));
        }
    }

    fn on_odometry(&mut self, m: &Odometry) {
        self.watch_time_jumps();
        let t = self.node.clock().now_secs();
        self.journal
            .record_message(Input::Odometry, t, m.header.stamp, m);
        match inputs::selector::odometry(&mut self.core, t, m, &self.frames) {
            Ok((s, used)) => {
                self.latch.clear("odometry");
                self.odom = Some(s);
                self.poses.push(m.header.stamp.as_secs_f64(), s);
                self.log_route(used);
            }
            Err(e) => {
                self.latch
                    .report("odometry", format!("odometry ignored: {e}"));
            }
        }
    }

    /// Sonar returns of charted cells show the odometry's drift
    /// (`hgq_core::drift`); unexplained ones feed the safety layer and the
    /// tentative obstacles.
    fn on_detections(&mut self, m: &PointCloud2) {
        let t = self.node.clock().now_secs();
        self.journal
            .record_message(Input::Detections, t, m.header.stamp, m);
        let scan = match inputs::selector::scan(&mut self.core, t, m, &self.poses, &self.frames) {
            Ok(scan) => scan,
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
        for o in &scan.taken {
            self.log_switch(o, "tentative obstacle (seen twice, not confirmed yet)");
        }
        if scan.dropped > 0 {
            self.node.logger().info(format!(
                "{} tentative obstacle(s) not seen again: dropped{} ({} false alarm switch(es) so far)",
                scan.dropped,
                if scan.replanned { ", replanned on the route" } else { "" },
                self.core.reaction().false_alarm_switches
            ));
        }
    }

    /// Logs what a new obstacle did to the followed path.
    fn log_switch(&self, o: &SwitchOutcome, what: &str) {
        match o {
            SwitchOutcome::Unaffected { .. } => {}
            SwitchOutcome::Switched { from_id, to_id, .. } => self.node.logger().info(format!(
                "{what} blocks path {from_id}: switched to stored path {to_id} (switch {})",
                self.core.switches()
            )),
            SwitchOutcome::Relearned { new_id, .. } => self.node.logger().info(format!(
                "{what} blocks every stored path: relearned, following path {new_id} (switch {})",
                self.core.switches()
            )),
            SwitchOutcome::Unreachable { reason, .. } => self
                .node
                .logger()
                .error(format!("goal unreachable after a {what}: {reason}")),
        }
    }

    /// A `hgq/block_route` sample: through the trust gate when it is on.
    fn route_sample(&mut self, m: Path, info: &MessageInfo) {
        let gate = self.trust.as_mut().map(|t| (&t.trust, &mut t.routes));
        if let Some(m) = admit(gate, "hgq/block_route", info, m) {
            self.on_route_msg(&m);
        }
    }

    /// A `hgq/obstacles` sample: through the trust gate when it is on.
    fn obstacles_sample(&mut self, m: PointCloud2, info: &MessageInfo) {
        let gate = self.trust.as_mut().map(|t| (&t.trust, &mut t.obstacles));
        if let Some(m) = admit(gate, "hgq/obstacles", info, m) {
            self.on_obstacles(&m);
        }
    }

    /// A `hgq/odom_drift` sample: not this node's own, through the trust gate
    /// when it is on.
    fn drift_sample(&mut self, m: PoseWithCovarianceStamped, info: &MessageInfo) {
        if hgq_node::trust::writer_of(info) == self.own_drift {
            return;
        }
        let gate = self.trust.as_mut().map(|t| (&t.trust, &mut t.drift));
        if let Some(m) = admit(gate, odom_drift::TOPIC, info, m) {
            self.on_peer_drift(&m);
        }
    }

    /// block_planner's drift estimate: a fresh own estimate (this node just
    /// started, or the clock went back) becomes it
    /// ([`PathSelectorCore::take_peer_drift`]).
    fn on_peer_drift(&mut self, m: &PoseWithCovarianceStamped) {
        self.watch_time_jumps();
        let now = self.node.clock().now_secs();
        let jumped_at = self.jumps.at();
        let core = &mut self.core;
        let journal = &mut self.journal;
        let taken = odom_drift::on_peer_sample(
            m,
            &self.frames,
            "block_planner",
            self.node.logger(),
            &self.latch,
            |p| {
                let values = journal::peer_values(p, jumped_at);
                journal.record_values(Input::PeerDrift, now, m.header.stamp, &values);
                core.take_peer_drift(p, now, jumped_at)
            },
        );
        if taken.is_some() {
            self.publish_map_to_odom();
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

    /// A `ros_discovery_info` sample (or the hold timer, `None`): the held
    /// samples the graph now decides.
    fn on_graph(&mut self, sample: Option<ReadResult<(ParticipantEntitiesInfo, MessageInfo)>>) {
        let Some(t) = self.trust.as_mut() else {
            return;
        };
        if let Some(sample) = sample {
            t.trust.on_graph(sample, &self.latch);
        }
        let route = t.trust.release(&mut t.routes, "hgq/block_route");
        let obstacles = t.trust.release(&mut t.obstacles, "hgq/obstacles");
        let drift = t.trust.release(&mut t.drift, odom_drift::TOPIC);
        if let Some(m) = route {
            self.on_route_msg(&m);
        }
        if let Some(m) = obstacles {
            self.on_obstacles(&m);
        }
        if let Some(m) = drift {
            self.on_peer_drift(&m);
        }
    }

    fn on_route_msg(&mut self, m: &Path) {
        let t = self.node.clock().now_secs();
        self.journal
            .record_message(Input::Route, t, m.header.stamp, m);
        match inputs::selector::route(&mut self.core, m, &self.frames) {
            Ok(RouteUse::Waiting(why)) if why == ROUTE_FOR_ANOTHER_GOAL => {
                self.latch.clear("route");
                // Also after a restart, when block_planner's latched route
                // comes before its goal: a warning, once until a route is taken.
                self.notes.report(
                    "route_goal",
                    "block route for another goal's block not followed: the current goal's route is kept, that one set aside for its goal",
                );
            }
            Ok(used) => {
                self.latch.clear("route");
                self.notes.clear("route_goal");
                self.log_route(used);
            }
            Err(e) => {
                self.latch
                    .report("route", format!("block route ignored: {e}"));
            }
        }
    }

    /// Logs what the core did with the block route (planned, or planning failed).
    fn log_route(&mut self, used: RouteUse) {
        match used {
            RouteUse::Planned { paths } => {
                self.last_error = None;
                self.latch.clear("plan");
                self.node.logger().info(format!(
                    "planned on the block route: {} ({paths} stored path(s))",
                    self.core.phase().name(),
                ));
            }
            RouteUse::Failed(e) => {
                self.last_error = Some(e.to_string());
                self.latch.report("plan", format!("planning failed: {e}"));
            }
            RouteUse::Kept | RouteUse::Waiting(_) => {}
        }
    }

    fn on_obstacles(&mut self, m: &PointCloud2) {
        let t = self.node.clock().now_secs();
        self.journal
            .record_message(Input::Obstacles, t, m.header.stamp, m);
        let (outcomes, dropped) = match inputs::selector::obstacles(&mut self.core, m, &self.frames)
        {
            Ok(v) => v,
            Err(e) => {
                self.latch.report(
                    &format!("obstacles_{}", e.key()),
                    format!("/hgq/obstacles ignored: {e}"),
                );
                return;
            }
        };
        if dropped > 0 {
            self.latch.report(
                "obstacles_values",
                format!("{dropped} obstacle(s) with non-finite values or negative sigma skipped"),
            );
        }
        for o in outcomes {
            self.log_switch(&o, "new obstacle");
        }
        self.publish_held();
    }

    fn on_goal(&mut self, m: &PoseStamped) {
        let old = self.core.goal();
        let t = self.node.clock().now_secs();
        self.journal
            .record_message(Input::Goal, t, m.header.stamp, m);
        match inputs::selector::goal(&mut self.core, m, &self.frames) {
            Ok(used) => {
                self.goal_stamp.set(self.node.clock().stamp());
                let g = self.core.goal();
                self.node.logger().info(format!(
                    "new goal [{:.2}, {:.2}, {:.2}]: waiting for its block route",
                    g.x, g.y, g.z
                ));
                self.publish_goal();
                self.log_route(used);
            }
            Err(why) => self.node.logger().error(format!(
                "goal refused: {why}; keeping goal [{:.2}, {:.2}, {:.2}]",
                old.x, old.y, old.z
            )),
        }
    }

    /// A new chart on `map_topic` replaces the old one ([`PathSelectorCore::on_new_chart`]);
    /// a malformed one is refused and the last good chart kept.
    fn on_map(&mut self, m: &OccupancyGrid, rules: &hgq_site::ChartRules) {
        let site = hgq_node::chart::site(m, rules, self.core.planner().params());
        match site.map_err(|e| e.to_string()).and_then(|site| {
            self.core
                .on_new_chart(site.world(), &site.blocks)
                .map_err(|e| e.to_string())
        }) {
            Ok(next) => {
                let t = self.node.clock().now_secs();
                self.journal
                    .record_message(Input::Map, t, m.header.stamp, m);
                self.core = next;
                self.frames.origin = hgq_node::chart::origin(m);
                // The old chart's obstacles are not this chart's.
                self.out.held.resend();
                self.publish_held();
                self.odom = None;
                self.published_version = None;
                self.latch.clear("map");
                self.node.logger().info(format!(
                    "new chart: {} x {} cells of {} m; replanning",
                    m.info.width, m.info.height, m.info.resolution
                ));
            }
            Err(e) => {
                self.latch
                    .report("map", format!("map refused, keeping the last chart: {e}"));
            }
        }
    }

    /// `hgq/goal` from block_planner: the mission's goal after a restart of this
    /// node (the goal held already is no news).
    fn on_taken_goal(&mut self, m: &PoseStamped) {
        if !self.goal_stamp.is_newer(&m.header.stamp) {
            // This node's own sample, or a goal older than the one held.
            return;
        }
        let t = self.node.clock().now_secs();
        self.journal
            .record_message(Input::TakenGoal, t, m.header.stamp, m);
        match inputs::selector::taken_goal(&mut self.core, m, &self.frames) {
            Ok(None) => self.goal_stamp.set(m.header.stamp),
            Ok(Some(used)) => {
                self.goal_stamp.set(m.header.stamp);
                let g = self.core.goal();
                self.node.logger().info(format!(
                    "goal [{:.2}, {:.2}, {:.2}] from hgq/goal (the mission's, kept by block_planner)",
                    g.x, g.y, g.z
                ));
                self.log_route(used);
            }
            Err(e) => {
                self.latch
                    .report("taken_goal", format!("hgq/goal refused: {e}"));
            }
        }
    }

    /// The goal taken, on `hgq/goal` (latched) for block_planner.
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

    /// A `navigate_to_pose` goal: taken (it preempts the one running) or ended at
    /// once with the core's error code and message.
    async fn on_navigate_goal(
        &mut self,
        h: NewGoalHandle<NavigateToPoseGoal>,
        g: NavigateToPoseGoal,
    ) {
        let t = self.node.clock().now_secs();
        let goal = convert::pose_position(&g.pose)
            .ok()
            .map(|p| self.frames.to_chart(&p));
        let frame = self.frames.core_frame(&g.pose.header.frame_id);
        let values = journal::navigate_values(goal, frame);
        self.journal
            .record_values(Input::NavigateGoal, t, g.pose.header.stamp, &values);
        let taken = inputs::selector::navigate(&mut self.core, t, &g, &self.frames);
        let exec = match self.navigate.start(h).await {
            Ok(x) => x,
            Err(e) => {
                self.latch
                    .report("navigate", format!("navigate_to_pose: {e}"));
                return;
            }
        };
        match taken {
            Ok(nav) => {
                if let Some((old, _)) = self.nav.take() {
                    let why = NavFailure {
                        code: hgq_core::mission::navigate::code::UNKNOWN,
                        message: "preempted by a new navigate_to_pose goal".into(),
                    };
                    self.navigate.finish(
                        old,
                        GoalEndStatus::Aborted,
                        inputs::selector::result(Some(&why)),
                    );
                }
                let p = nav.goal();
                self.node.logger().info(format!(
                    "navigate_to_pose: goal [{:.2}, {:.2}, {:.2}] taken",
                    p.x, p.y, p.z
                ));
                self.goal_stamp.set(self.node.clock().stamp());
                self.publish_goal();
                self.nav = Some((exec, nav));
            }
            Err(f) => {
                self.node.logger().error(format!(
                    "navigate_to_pose: goal refused (error {}): {}",
                    f.code, f.message
                ));
                self.navigate.finish(
                    exec,
                    GoalEndStatus::Aborted,
                    inputs::selector::result(Some(&f)),
                );
            }
        }
    }

    /// A cancel of the running goal stops the vehicle where it is (station
    /// keeping) and ends the goal as canceled.
    async fn on_navigate_cancel(&mut self, c: CancelHandle) {
        let running = self.nav.as_ref().map(|(h, _)| h);
        match self.navigate.cancel(&c, running).await {
            Ok(true) => {
                let t = self.node.clock().now_secs();
                self.journal
                    .record(Input::NavigateCancel, t, Default::default());
                self.core.stop();
                self.node
                    .logger()
                    .info("navigate_to_pose: goal canceled; holding station");
                if let Some((h, _)) = self.nav.take() {
                    self.navigate.finish(
                        h,
                        GoalEndStatus::Canceled,
                        inputs::selector::result(None),
                    );
                }
            }
            Ok(false) => {}
            Err(e) => {
                self.latch
                    .report("navigate", format!("navigate_to_pose cancel: {e}"));
            }
        }
    }

    /// Feedback for the running goal, or its end when the core says it ended.
    async fn navigate_progress(&mut self) {
        let Some((h, nav)) = self.nav.take() else {
            return;
        };
        match nav.status(&self.core) {
            NavStatus::Active => {
                let t = self.node.clock().now_secs();
                let pose = self.vehicle_pose();
                self.journal
                    .record(Input::NavigateFeedback, t, Default::default());
                let f = inputs::selector::feedback(&nav, &mut self.core, t, pose);
                if let Err(e) = self.navigate.feedback(h.clone(), f).await {
                    self.latch
                        .report("navigate", format!("navigate_to_pose feedback: {e}"));
                }
                self.nav = Some((h, nav));
            }
            NavStatus::Succeeded => {
                self.node.logger().info("navigate_to_pose: goal succeeded");
                self.navigate
                    .finish(h, GoalEndStatus::Succeeded, inputs::selector::result(None));
            }
            NavStatus::Failed(f) => {
                self.node
                    .logger()
                    .warn(format!("navigate_to_pose: goal aborted: {}", f.message));
                self.navigate.finish(
                    h,
                    GoalEndStatus::Aborted,
                    inputs::selector::result(Some(&f)),
                );
            }
        }
    }

    /// The vehicle's estimated pose, in `map`.
    fn vehicle_pose(&self) -> PoseStamped {
        let p = self.core.estimate().map(|(p, _, _)| p).unwrap_or_default();
        let yaw = self.odom.map(|o| o.yaw).unwrap_or(0.0);
        PoseStamped {
            header: self.header(),
            pose: Pose {
                position: convert::to_msg_point(&self.frames.to_global(&p)),
                orientation: Quaternion::from_yaw(yaw),
            },
        }
    }

    /// `hgq/get_plan`: the best path from start to goal, or an empty plan and a
    /// logged reason.
    fn get_plan(&self, req: &GetPlanRequest) -> GetPlanResponse {
        let points = match inputs::selector::get_plan(&self.core, req, &self.frames) {
            Ok(p) => p,
            Err(e) => {
                self.node
                    .logger()
                    .warn(format!("hgq/get_plan: no plan: {e}"));
                Vec::new()
            }
        };
        GetPlanResponse {
            plan: convert::path_to_msg(self.header(), &points),
        }
    }

    /// A `/clock` that went back (a restarted simulator) resets the time-based
    /// state: the core's filter and clocks ([`PathSelectorCore::on_time_jump`])
    /// and the pose buffer.
    fn watch_time_jumps(&mut self) {
        if self
            .jumps
            .check(&self.node, &mut self.poses, &mut self.odom)
        {
            let t = self.node.clock().now_secs();
            self.journal.record(Input::TimeJump, t, Default::default());
            self.core.on_time_jump();
            self.goal_stamp.reset();
            // The set is kept across the jump: sent again, stamped in the new run.
            self.out.held.resend();
            self.publish_held();
        }
    }

    /// The obstacles held for block_planner on `hgq/held_obstacles`, when they
    /// changed ([`HeldPublisher`]).
    fn publish_held(&mut self) {
        let h = self.header();
        self.out
            .held
            .publish(h, self.core.held_obstacles(), &self.frames, &self.latch);
    }

    fn control(&mut self) {
        self.watch_time_jumps();
        let t = self.node.clock().now_secs();
        let tick = self.core.tick(t);
        let yaw = self.odom.map(|o| o.yaw).unwrap_or(0.0);
        let cmd = inputs::selector::command(&tick, self.odom, &self.cmd_cfg);
        let (l, a) = (cmd.linear, cmd.angular);
        let journaled = [l.x, l.y, l.z, a.x, a.y, a.z];
        if let Err(e) = self.out.cmd.publish(cmd) {
            self.latch
                .report("publish_cmd", format!("publish /auv/cmd_vel: {e:?}"));
        }
        if let Err(e) = self.out.journal.publish(self.journal.tick(t, &journaled)) {
            self.latch.report(
                "publish_journal",
                format!("publish {}: {e:?}", journal::SELECTOR.topic),
            );
        }
        let phase = tick.phase.name();
        if phase != self.last_phase {
            match &tick.phase {
                Phase::Reached => {
                    let d = self.distance_to_goal();
                    let g = self.core.goal();
                    self.node.logger().info(format!(
                        "goal reached at [{:.2}, {:.2}, {:.2}] (distance {d:.2} m, {} switch(es))",
                        g.x,
                        g.y,
                        g.z,
                        self.core.switches()
                    ));
                }
                Phase::Unreachable(reason) => self
                    .node
                    .logger()
                    .error(format!("goal unreachable: {reason}")),
                _ => {}
            }
            self.last_phase = phase;
        }
        if self.published_version != Some(tick.path_version) {
            self.published_version = Some(tick.path_version);
            self.publish_plan();
        }
        self.publish_estimate(yaw);
    }

    fn distance_to_goal(&self) -> f64 {
        match self.core.estimate() {
            Some((p, _, _)) => (p - self.core.goal()).norm(),
            None => f64::NAN,
        }
    }

    fn publish_plan(&self) {
        let h = self.header();
        let samples = self.core.current_path().unwrap_or_default();
        if let Err(e) = self.out.path.publish(convert::path_to_msg(
            h.clone(),
            &self.frames.to_global_all(&samples),
        )) {
            self.latch
                .report("publish_path", format!("publish /hgq/path: {e:?}"));
        }
        let planner = self.core.planner();
        let current = planner.current().map(|c| c.id);
        let mut markers = vec![convert::delete_all_marker(&h)];
        for p in planner.path_set().paths() {
            let (w, color) = if Some(p.id) == current {
                (0.12, ColorRGBA::new(0.1, 0.9, 0.1, 1.0))
            } else {
                (0.05, ColorRGBA::new(0.3, 0.5, 1.0, 0.7))
            };
            markers.push(convert::line_strip_marker(
                &h,
                "candidates",
                p.id as i32,
                &self.frames.to_global_all(&p.samples),
                w,
                color,
            ));
        }
        if let Err(e) = self.out.candidates.publish(MarkerArray { markers }) {
            self.latch.report(
                "publish_candidates",
                format!("publish /hgq/candidates: {e:?}"),
            );
        }
        if planner.current().is_some() {
            let z = self.core.estimate().map(|(p, _, _)| p.z).unwrap_or(0.0);
            let slice = viz::field_slice(&planner.world().grid, z, |x| planner.q_value(x));
            let mut grid = convert::occupancy_grid(h.clone(), &slice, h.stamp);
            grid.info.origin.position.x += self.frames.origin.x;
            grid.info.origin.position.y += self.frames.origin.y;
            if let Err(e) = self.out.q_field.publish(grid) {
                self.latch
                    .report("publish_q_field", format!("publish /hgq/q_field: {e:?}"));
            }
        }
    }

    fn publish_estimate(&self, yaw: f64) {
        let Some((p, v, cov)) = self.core.estimate() else {
            return;
        };
        let s = OdomState {
            position: self.frames.to_global(&p),
            yaw,
            position_cov: cov,
            velocity_body: map_vector_to_body(yaw, &v),
            yaw_rate: self.odom.map(|o| o.yaw_rate).unwrap_or(0.0),
        };
        let msg = convert::odometry_to_msg(self.header(), &self.frames.base, &s);
        if let Err(e) = self.out.estimate.publish(msg) {
            self.latch
                .report("publish_estimate", format!("publish /hgq/estimate: {e:?}"));
        }
    }

    /// The safety layer and the reaction to new obstacles: WARN while the layer
    /// limits the speed, with the free distances and the counters.
    fn safety_status(&self) -> hgq_msgs::diagnostic_msgs::DiagnosticStatus {
        let l = self.core.safety();
        let r = self.core.reaction();
        let level = match l.zone {
            Zone::Clear => DiagLevel::Ok,
            Zone::Slowdown | Zone::Stop => DiagLevel::Warn,
        };
        let limit = if l.speed_limit_mps.is_finite() {
            format!("{:.3}", l.speed_limit_mps)
        } else {
            "none".to_string()
        };
        let values = [
            ("zone", l.zone.name().to_string()),
            ("speed_limit_mps", limit),
            ("free_path_m", format!("{:.2}", l.free_path_m)),
            ("free_heading_m", format!("{:.2}", l.free_heading_m)),
            ("slowdown_ticks", r.slowdown_ticks.to_string()),
            ("stop_ticks", r.stop_ticks.to_string()),
            ("tentative_taken", r.tentative_taken.to_string()),
            ("tentative_dropped", r.tentative_dropped.to_string()),
            ("false_alarm_switches", r.false_alarm_switches.to_string()),
            ("recoveries", r.recoveries.to_string()),
        ];
        let message = match l.zone {
            Zone::Clear => "clear".to_string(),
            z => format!("{}: speed limited to {} m/s", z.name(), values[1].1),
        };
        self.out
            .diagnostics
            .status(level, "safety", &message, values)
    }

    fn publish_diagnostics(&self) {
        let phase = self.core.phase();
        let reason = match phase {
            Phase::Unreachable(r) => r.clone(),
            _ => self.last_error.clone().unwrap_or_default(),
        };
        let level = match phase {
            Phase::Unreachable(_) => DiagLevel::Error,
            _ if self.last_error.is_some() => DiagLevel::Error,
            Phase::Following | Phase::Reached => DiagLevel::Ok,
            _ => DiagLevel::Warn,
        };
        let g = self.core.goal();
        let values = [
            ("phase", phase.name().to_string()),
            ("switches", self.core.switches().to_string()),
            ("relearns", self.core.relearns().to_string()),
            (
                "own_block_routes",
                self.core.planner().stats().own_routes.to_string(),
            ),
            (
                "distance_to_goal_m",
                format!("{:.3}", self.distance_to_goal()),
            ),
            ("path_version", self.core.path_version().to_string()),
            (
                "stored_paths",
                self.core.planner().path_set().len().to_string(),
            ),
            (
                "known_obstacles",
                self.core.known_obstacles().len().to_string(),
            ),
            ("goal", format!("[{:.2}, {:.2}, {:.2}]", g.x, g.y, g.z)),
            ("odom_drift_m", odom_drift::fmt_bias(self.core.drift())),
            (
                "odom_drift_sd_m",
                format!("{:.3}", self.core.drift().variance().sqrt()),
            ),
            ("reason", reason.clone()),
        ];
        let message = if reason.is_empty() {
            phase.name()
        } else {
            &reason
        };
        let mut main = self
            .out
            .diagnostics
            .status(level, "selector", message, values);
        main.name = self.node.name().to_string();
        let input = self.out.diagnostics.latch_status("input", &self.latch);
        let safety = self.safety_status();
        if let Err(e) = self.out.diagnostics.publish(vec![main, input, safety]) {
            self.latch.report("publish_diagnostics", e);
        }
    }
}

async fn run() -> Result<(), String> {
    let d = HgqParams::default();
    let sd = SelectorConfig::default();
    let gd = sd.guidance;
    let node = hgq_node::frames::declare(hgq_node::chart::declare(HgqNode::builder("path_selector")))
        .args(std::env::args())
        .declare(
            "scenario",
            DEFAULT_SCENARIO,
            "Scenario file: map, blocks, goal, prior chart, hgq defaults (relative to the repo root or cwd); empty = the chart from map_topic",
        )
        .declare_range("control_rate_hz", 10.0, 0.5, 200.0, "Control (cmd_vel) rate [Hz]")
        .declare_range("a", d.a, -1000.0, 1000.0, "Upper-level weight a (read at start); default: the scenario's")
        .declare_range("b", d.b, -1000.0, 1000.0, "Upper-level weight b (read at start); default: the scenario's")
        .declare_range("gamma", d.gamma, 0.001, 0.999, "Discount factor (paper: 0.5; read at start); default: the scenario's")
        .declare_range("alpha", d.alpha, 0.001, 1.0, "Learning rate (paper: 0.7; read at start); default: the scenario's")
        .declare_range("sigma2", d.sigma2, 1e-6, 100.0, "Gaussian variance sigma^2 [cells^2] (paper: 0.1; read at start); default: the scenario's")
        .declare_range("paths", d.paths as i64, 1.0, 100.0, "Stored paths K (paper: 10; read at start); default: the scenario's")
        .declare_range("max_speed", gd.max_speed, 0.01, 10.0, "Largest commanded speed [m/s] (read at start)")
        .declare_range("lookahead_m", gd.lookahead_m, 0.1, 100.0, "Line-of-sight lookahead [m] (read at start)")
        .declare_range("goal_tolerance_m", gd.goal_tolerance_m, 0.01, 100.0, "Goal reached within this distance [m] (read at start)")
        .declare_range("heading_gain", SelectorConfig::default().heading_gain, 0.0, 100.0, "Yaw rate per rad of heading error towards the aim point (or the velocity) [1/s]")
        .declare_range("aim_heading_mps", sd.aim_heading_mps, 0.0, 10.0, "The bow turns toward the velocity plus this speed towards the aim point on the line: the aim's direction when the vehicle crawls [m/s]; 0 = the velocity only (read at start)")
        .declare_range("cross_track_gain", gd.cross_track_gain, 0.0, 10.0, "The pull towards the followed line is at least gain * cross-track error + damping * its rate, from the Kalman velocity [1/s]; 0 with cross_track_damping 0 = LOS only (read at start)")
        .declare_range("cross_track_damping", gd.cross_track_damping, 0.0, 10.0, "Damping of that pull (dimensionless; read at start)")
        .declare_range("max_yaw_rate", SelectorConfig::default().max_yaw_rate, 0.01, 10.0, "Largest commanded yaw rate [rad/s]")
        .declare_range("vehicle_radius_m", sd.vehicle_radius_m, 0.0, 10.0, "The vehicle's radius [m] (read at start)")
        .declare_range("clearance_margin_m", sd.clearance_margin_m, 0.0, 10.0, "Clearance kept from known obstacles beyond the radius [m] (read at start)")
        .declare("chart_drift", true, "Correct the odometry's drift with sonar returns of charted cells (cell-centre returns; read at start)")
        .declare("confirmed_landmarks", sd.confirmed_landmarks, "The drift correction also uses returns of the obstacles block_planner confirmed (read at start)")
        .declare_range("desired_clearance_m", sd.desired_clearance_m, 0.0, 100.0, "The followed line is pushed out to this clearance where open water allows [m]; 0 = off (read at start)")
        .declare_range("arrival_push_m", sd.arrival_push_m, 0.0, 10.0, "The line's end (the goal's cell centre) moves up to this far away from known obstacles, at most 0.6 goal_tolerance_m; the vehicle arrives and holds station there [m]; 0 = off (read at start)")
        .declare("safety", sd.safety.enabled, "Reactive safety layer: limit the speed so the vehicle stops short of what the sonar and the map show (read at start)")
        .declare_range("safety_reaction_s", sd.safety.reaction_s, 0.0, 10.0, "Safety layer: time from an obstacle's first return to a changed command [s] (read at start)")
        .declare_range("safety_deceleration_mps2", sd.safety.deceleration_mps2, 0.0, 100.0, "Safety layer: the vehicle's deceleration limit [m/s^2]; 0 = its velocity lag only (read at start)")
        .declare_range("safety_stop_margin_m", sd.safety.stop_margin_m, 0.0, 10.0, "Safety layer: distance left between the disc and an obstacle once stopped [m] (read at start)")
        .declare_range("safety_return_radius_m", sd.safety.return_radius_m, 0.0, 10.0, "Safety layer: radius of the obstacle one sonar return stands for [m] (read at start)")
        .declare("safety_lag_guard", sd.safety.lag_guard, "Safety layer: check the vehicle's predicted track (its velocity lags the command) and slow or push the command away from a predicted contact or the chart's edge (read at start)")
        .declare_range("safety_guard_margin_m", sd.safety.guard_margin_m, 0.0, 10.0, "Safety layer: clearance the lag guard keeps on the predicted track [m] (read at start)")
        .declare("tentative_obstacles", sd.tentative.enabled, "Take returns near the path in as tentative obstacles before confirmation (read at start)")
        .declare("landmark_look", sd.look.mode != hgq_core::look::LookMode::Off, "On 3D maps, turn the bow (within 40 degrees of the way ahead) towards charted cells when the drift correction has seen none for 1 s; needs a vehicle that sways (read at start)")
        .declare("trusted_publishers", true, "Take hgq/block_route, hgq/obstacles and hgq/odom_drift only from the block_planner of this namespace, by the writer's node in the ROS graph (read at start)")
        .declare_range("tentative_range_m", sd.tentative.range_m, 0.0, 100.0, "Tentative obstacles are taken in within this distance of the vehicle [m] (read at start)")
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
    for (name, v) in ["a", "b", "gamma", "alpha", "sigma2"]
        .iter()
        .zip([h.a, h.b, h.gamma, h.alpha, h.sigma2])
    {
        seed_param(&node, &overridden, name, v).map_err(|e| e.to_string())?;
    }
    seed_param(&node, &overridden, "paths", h.paths as i64).map_err(|e| e.to_string())?;
    let params = hgq_from_node(&node, &scenario.hgq).map_err(|e| e.to_string())?;
    let cfg = selector_from_node(&node)?;
    let core = PathSelectorCore::new(scenario.world(), &scenario.blocks, params, cfg.clone())
        .map_err(|e| format!("scenario {}: {e}", scenario_path.display()))?;
    // A chart from /map carries no goal: wait for one.
    let core = if map_sub.is_some() {
        core.without_goal()
    } else {
        core
    };

    let out = Outputs {
        cmd: node
            .publisher("auv/cmd_vel", qos::reliable(1))
            .map_err(|e| e.to_string())?,
        path: node
            .publisher("hgq/path", qos::latched())
            .map_err(|e| e.to_string())?,
        candidates: node
            .publisher("hgq/candidates", qos::latched())
            .map_err(|e| e.to_string())?,
        q_field: node
            .publisher("hgq/q_field", qos::latched())
            .map_err(|e| e.to_string())?,
        estimate: node
            .publisher("hgq/estimate", qos::reliable(5))
            .map_err(|e| e.to_string())?,
        goal: node
            .publisher("hgq/goal", qos::latched())
            .map_err(|e| e.to_string())?,
        tf: node
            .publisher("/tf", qos::reliable(100))
            .map_err(|e| e.to_string())?,
        drift: DriftPublisher::new(
            node.publisher(odom_drift::TOPIC, qos::latched())
                .map_err(|e| e.to_string())?,
        ),
        held: HeldPublisher::new(
            node.publisher(held::TOPIC, qos::latched())
                .map_err(|e| e.to_string())?,
        ),
        diagnostics: Diagnostics::new(&node).map_err(|e| e.to_string())?,
        // Latched and deep: a recorder that joins late still gets the
        // first ticks (100 s at 10 Hz).
        journal: node
            .publisher(
                journal::SELECTOR.topic,
                qos::latched_depth(journal::HISTORY),
            )
            .map_err(|e| e.to_string())?,
    };
    let odom_sub = node
        .subscription::<Odometry>("auv/odom", qos::best_effort(5))
        .map_err(|e| e.to_string())?;
    let obstacles_sub = node
        .subscription_limited::<PointCloud2>(
            "hgq/obstacles",
            qos::latched(),
            inputs::selector::obstacle_limits(&core),
        )
        .map_err(|e| e.to_string())?;
    let route_sub = node
        .subscription_limited::<Path>(
            "hgq/block_route",
            qos::latched(),
            inputs::selector::route_limits(&core),
        )
        .map_err(|e| e.to_string())?;
    let goal_sub = node
        .subscription::<PoseStamped>("goal_pose", qos::reliable(1)) // the latest goal wins; RustDDS keeps 1 sample
        .map_err(|e| e.to_string())?;
    let det_sub = node
        .subscription_limited::<PointCloud2>("sonar/detections", qos::best_effort(5), limits::SCAN)
        .map_err(|e| e.to_string())?;
    let tf_static_sub = planners::subscribe_tf_static(&node).map_err(|e| e.to_string())?;
    // block_planner's latched goal: after a restart, the mission's goal comes
    // back from there (this node's own samples are the goal it holds: no news).
    let taken_goal_sub = node
        .subscription::<PoseStamped>("hgq/goal", qos::latched_depth(4))
        .map_err(|e| e.to_string())?;
    // block_planner's drift estimate, latched: a restarted node starts from it.
    // Depth 4: this node's own samples come on the same topic.
    let drift_sub = node
        .subscription::<PoseWithCovarianceStamped>(odom_drift::TOPIC, qos::latched_depth(4))
        .map_err(|e| e.to_string())?;
    // The graph first, so block_planner's announcement is there when its
    // latched samples come (they are held until it is, see hgq_node::trust).
    let trusted_publishers = node
        .param_bool("trusted_publishers")
        .map_err(|e| e.to_string())?;
    let graph_sub = if trusted_publishers {
        Some(hgq_node::trust::subscribe_graph(&node).map_err(|e| e.to_string())?)
    } else {
        None
    };
    let trusted = trusted_publishers.then(|| {
        let expected = fully_qualified(node.namespace(), "block_planner");
        log.info(format!(
            "hgq/block_route, hgq/obstacles and hgq/odom_drift are taken only from {expected} (trusted_publishers)"
        ));
        Trusted {
            trust: Trust::new(log.clone()),
            routes: TrustGate::new(expected.clone(), hgq_node::trust::HOLD_S),
            obstacles: TrustGate::new(expected.clone(), hgq_node::trust::HOLD_S),
            drift: TrustGate::new(expected, hgq_node::trust::HOLD_S),
        }
    });
    let navigate = NavigateServer::new(&node, "navigate_to_pose").map_err(|e| e.to_string())?;
    let plan_server = services::service_server::<GetPlanRequest, GetPlanResponse>(
        &node,
        "hgq/get_plan",
        "nav_msgs",
        "GetPlan",
    )
    .map_err(|e| e.to_string())?;
    log.info(format!(
        "{} on scenario {} ({}D, goal [{:.2}, {:.2}, {:.2}])",
        node.fully_qualified_name(),
        scenario_path.display(),
        scenario.dims(),
        scenario.goal.x,
        scenario.goal.y,
        scenario.goal.z
    ));
    let rate = |hz: f64| Duration::from_secs_f64(1.0 / hz.clamp(0.5, 200.0));
    // On the node's clock: under use_sim_time the loop runs at control_rate_hz
    // of mission time whatever auv_sim's real_time_factor.
    let mut control = node
        .clock()
        .rate(rate(node.param_f64("control_rate_hz").unwrap_or(10.0)));
    let mut diag_tick = tokio::time::interval(Duration::from_millis(500));
    let mut params_rx = node.params();
    params_rx.borrow_and_update();
    // Values the core was built with; changing them needs a restart.
    let read_at_start: Vec<(&str, String)> = READ_AT_START
        .iter()
        .map(|n| {
            (
                *n,
                node.param(n).map(|v| format!("{v:?}")).unwrap_or_default(),
            )
        })
        .collect();
    let mut restart_noted: Vec<String> = Vec::new();

    let own_drift = out.drift.gid();
    let mut s = Selector {
        own_drift,
        cmd_cfg: cfg,
        node,
        core,
        out,
        latch: ErrorLatch::new(log.clone()).with_level(LogLevel::Error),
        notes: ErrorLatch::new(log.clone()),
        startup: LogOnce::new(log.clone()).with_level(LogLevel::Info),
        odom: None,
        poses: PoseBuffer::new(POSE_HISTORY),
        // Version 0 is "nothing planned yet": no empty path before the first plan.
        published_version: Some(0),
        last_phase: "waiting_for_odometry",
        last_error: None,
        navigate,
        nav: None,
        frames,
        jumps: TimeJumps::new(),
        goal_stamp: GoalStamp::default(),
        trust: trusted,
        journal: Journal::new(journal::SELECTOR),
    };
    if let Some((stamp, fingerprint)) = first_map {
        let t = s.node.clock().now_secs();
        s.journal
            .record_values(Input::FirstMap, t, stamp, &[fingerprint]);
    }
    // The streams borrow the subscriptions: they end with this block.
    let why = {
        let mut odom = pin!(odom_sub.async_stream());
        let mut obstacles = pin!(obstacles_sub.async_stream());
        let mut routes = pin!(route_sub.async_stream());
        let mut goals = pin!(goal_sub.async_stream());
        let mut dets = pin!(det_sub.async_stream());
        let mut tf_static = pin!(tf_static_sub.async_stream());
        let mut taken_goals = pin!(taken_goal_sub.async_stream());
        let mut drifts = pin!(drift_sub.async_stream());
        let mut graph: std::pin::Pin<Box<dyn futures::Stream<Item = _> + Send + '_>> =
            match &graph_sub {
                Some(sub) => Box::pin(sub.async_stream()),
                None => Box::pin(futures::stream::pending()),
            };
        let mut maps = hgq_node::chart::updates(map_sub.as_ref());
        loop {
            tokio::select! {
                why = s.node.shutdown().wait() => break why,
                r = params_rx.changed() => {
                    if r.is_err() { break "parameter channel closed"; }
                    let v = params_rx.borrow_and_update().clone();
                    if let Ok(hz) = v.f64("control_rate_hz") {
                        control = s.node.clock().rate(rate(hz));
                    }
                    for (name, was) in &read_at_start {
                        let now = v.get(name).map(|x| format!("{x:?}")).unwrap_or_default();
                        let note = format!("{name}={now}");
                        if &now != was && !restart_noted.contains(&note) {
                            s.node.logger().warn(format!(
                                "parameter {name} changed to {now}: path_selector reads it at start; restart to apply"
                            ));
                            restart_noted.push(note);
                        }
                    }
                    if let Ok(g) = v.f64("heading_gain") { s.cmd_cfg.heading_gain = g; }
                    if let Ok(m) = v.f64("max_yaw_rate") { s.cmd_cfg.max_yaw_rate = m; }
                    let (t, c) = (s.node.clock().now_secs(), &s.cmd_cfg);
                    s.journal.record_values(Input::Params, t, Default::default(), &[c.heading_gain, c.max_yaw_rate]);
                }
                Some(m) = odom.next() => match m {
                    Ok((m, _)) => s.on_odometry(&m),
                    Err(e) => { s.latch.report(&limits::read_key("odometry", &e), format!("/auv/odom: {}", limits::read_reason(&e))); }
                },
                Some(m) = obstacles.next() => match m {
                    Ok((m, info)) => s.obstacles_sample(m, &info),
                    Err(e) => { s.latch.report(&limits::read_key("obstacles", &e), format!("/hgq/obstacles: {}", limits::read_reason(&e))); }
                },
                Some(m) = routes.next() => match m {
                    Ok((m, info)) => s.route_sample(m, &info),
                    Err(e) => { s.latch.report(&limits::read_key("route", &e), format!("/hgq/block_route: {}", limits::read_reason(&e))); }
                },
                Some(m) = goals.next() => match m {
                    Ok((m, _)) => s.on_goal(&m),
                    Err(e) => { s.latch.report(&limits::read_key("goal", &e), format!("/goal_pose: {}", limits::read_reason(&e))); }
                },
                Some(m) = dets.next() => match m {
                    Ok((m, _)) => s.on_detections(&m),
                    Err(e) => { s.latch.report(&limits::read_key("detections", &e), format!("/sonar/detections: {}", limits::read_reason(&e))); }
                },
                ev = s.navigate.next() => match ev {
                    Ok(NavEvent::Goal(h, g)) => s.on_navigate_goal(h, g).await,
                    Ok(NavEvent::Cancel(c)) => s.on_navigate_cancel(c).await,
                    Err(e) => { s.latch.report("navigate", format!("navigate_to_pose: {e}")); }
                },
                r = plan_server.async_receive_request() => match r {
                    Ok((id, req)) => {
                        let resp = s.get_plan(&req);
                        if let Err(e) = plan_server.async_send_response(id, resp).await {
                            s.latch.report("get_plan", format!("hgq/get_plan reply: {e:?}"));
                        }
                    }
                    Err(e) => { s.latch.report("get_plan", format!("hgq/get_plan: {e:?}")); }
                },
                Some(m) = taken_goals.next() => match m {
                    Ok((m, _)) => s.on_taken_goal(&m),
                    Err(e) => { s.latch.report("goal_read", format!("hgq/goal: {e:?}")); }
                },
                Some(m) = drifts.next() => match m {
                    Ok((m, info)) => s.drift_sample(m, &info),
                    Err(e) => { s.latch.report(&limits::read_key("odom_drift", &e), format!("hgq/odom_drift: {}", limits::read_reason(&e))); }
                },
                Some(m) = tf_static.next() => {
                    if let Ok((m, _)) = &m {
                        let stamp = m.transforms.first().map(|x| x.header.stamp).unwrap_or_default();
                        s.journal.record_message(Input::TfStatic, s.node.clock().now_secs(), stamp, m);
                    }
                    planners::on_tf_static(&mut s.frames, m, &s.latch)
                }
                Some(m) = maps.next() => match m {
                    Ok((m, _)) => s.on_map(&m, &chart_rules),
                    Err(e) => { s.latch.report("map_read", format!("map: {e:?}")); }
                },
                _ = control.tick() => s.control(),
                Some(m) = graph.next() => s.on_graph(Some(m)),
                _ = diag_tick.tick() => {
                    s.on_graph(None);
                    s.navigate_progress().await;
                    s.publish_map_to_odom();
                    s.publish_drift();
                    s.publish_diagnostics();
                }
            }
        }
    };
    log.info(format!("{why}: shutting down"));
    // Leave the vehicle stopped.
    let _ = s.out.cmd.publish(Twist::default());
    // Every endpoint before the node ([`HgqNode::close`]).
    drop((
        odom_sub,
        obstacles_sub,
        route_sub,
        goal_sub,
        det_sub,
        tf_static_sub,
        taken_goal_sub,
        drift_sub,
        graph_sub,
        map_sub,
    ));
    let Selector {
        node,
        out,
        navigate,
        ..
    } = s;
    navigate.close().await;
    drop(plan_server);
    drop(out);
    node.close().await;
    Ok(())
}

#[tokio::main]
async fn main() {
    if let Err(e) = run().await {
        eprintln!("path_selector: {e}");
        std::process::exit(1);
    }
}
