//! The path_selector node's logic as a pure state machine (paper 3.2, steps
//! 4-12): the Kalman filter, Gaussian Q-learning over the route and the path set,
//! following one path, switching on new obstacles.
//!
//! - this file: the state, its inputs (odometry, route, goal) and what it reports;
//! - [`config`]: its settings;
//! - `react`: a new obstacle or a sonar scan, the switch (steps 8-11);
//! - `follow`: the control tick, the followed line, the safety layer's speed;
//! - `query`: what it answers without moving (distance left, reachability, a
//!   plan preview).

mod config;
mod follow;
mod query;
mod react;

pub use config::{PeerPlanner, SelectorConfig};

use super::held::HeldSet;
use super::messages::{check_goal, goal_in_map, odometry_covariance};
use super::MissionError;
use crate::blocks::Block;
use crate::drift::{ChartDrift, PeerDrift, PeerRefusal, PeerUse};
use crate::guidance::LosGuidance;
use crate::kalman::KalmanFilter;
use crate::obstacle::ObstacleEstimate;
use crate::params::HgqParams;
use crate::planner::{HgqPlanner, SwitchOutcome};
use crate::safety::{SafetyLimit, SeenReturn};
use crate::smoothing::close_narrow_passages;
use crate::tentative::TentativeObstacles;
use crate::upper::{check_route, route_ends_at};
use crate::world::{Point, World};
use nalgebra::{Matrix3, Vector3};
use serde::{Deserialize, Serialize};

/// The lower level's phase, as /diagnostics reports it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub enum Phase {
    /// No goal given yet (a chart from `/map` comes without one): no command.
    WaitingForGoal,
    WaitingForOdometry,
    WaitingForRoute,
    Following,
    Reached,
    Unreachable(String),
    /// The goal was withdrawn (an action's cancel): the vehicle holds station
    /// where it was when it stopped, until a new goal comes.
    Stopped,
}

impl Phase {
    /// Whether the tick's velocity is sent to the vehicle: while following, and
    /// while holding station (at the goal, or stopped); otherwise the command is
    /// zero.
    pub fn commands_motion(&self) -> bool {
        matches!(self, Phase::Following | Phase::Reached | Phase::Stopped)
    }

    /// A short name for logs and diagnostics.
    pub fn name(&self) -> &'static str {
        match self {
            Phase::WaitingForGoal => "waiting_for_goal",
            Phase::WaitingForOdometry => "waiting_for_odometry",
            Phase::WaitingForRoute => "waiting_for_route",
            Phase::Following => "following",
            Phase::Reached => "reached",
            Phase::Unreachable(_) => "unreachable",
            Phase::Stopped => "stopped",
        }
    }
}

/// What one control tick decided.
#[derive(Debug, Clone, PartialEq)]
pub struct Tick {
    /// Velocity command in `map`, m/s.
    pub velocity: Vector3<f64>,
    /// Where the bow (and a forward-looking sonar) should point, in `map`: the
    /// velocity over ground plus [`SelectorConfig::aim_heading_mps`] towards the
    /// guidance's aim point while following, the velocity otherwise.
    pub look: Vector3<f64>,
    pub phase: Phase,
    /// Increases every time the followed path changes (plan, switch, relearn).
    pub path_version: u64,
    /// What the safety layer did to this tick's speed.
    pub safety: SafetyLimit,
}

/// What one sonar scan did in the lower level.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct ScanOutcome {
    /// Returns of charted cells matched for the drift estimate.
    pub drift_matched: usize,
    /// Tentative obstacles taken in, and what each did (steps 8-11).
    pub taken: Vec<SwitchOutcome>,
    /// Tentative obstacles dropped (not seen again).
    pub dropped: usize,
    /// Whether a drop made the lower level replan (the better path back).
    pub replanned: bool,
}

/// Counters of the reaction to new obstacles, for reports and /diagnostics.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct ReactionStats {
    /// Tentative obstacles taken in on first sight.
    pub tentative_taken: u64,
    /// Of those, dropped as not seen again (false alarms).
    pub tentative_dropped: u64,
    /// Switches caused by tentative obstacles that were later dropped.
    pub false_alarm_switches: u64,
    /// Control ticks the safety layer limited the speed, and stopped.
    pub slowdown_ticks: u64,
    pub stop_ticks: u64,
    /// Control ticks the lag guard changed the command ([`crate::safety::guard`]).
    pub guard_ticks: u64,
    /// Replans after a stall (no progress towards the goal for
    /// `stall_timeout_s`).
    pub recoveries: u64,
}

/// What became of a block route handed to the lower level (or of the route
/// waiting when odometry or a goal arrived).
#[derive(Debug, Clone, PartialEq)]
pub enum RouteUse {
    /// The lower level planned on it: the path set has this many paths.
    Planned { paths: usize },
    /// It is the route followed already.
    Kept,
    /// Not planned on (yet), and why.
    Waiting(&'static str),
    /// Planning on it failed; it is not tried again for this goal.
    Failed(MissionError),
}

/// [`RouteUse::Waiting`]'s reason for a route that does not lead to the
/// current goal's block.
pub const ROUTE_FOR_ANOTHER_GOAL: &str = "the route leads to another goal";

/// The path_selector node's logic (paper 3.2, steps 4-12).
#[derive(Debug, Clone)]
pub struct PathSelectorCore {
    planner: HgqPlanner,
    map: World,
    cfg: SelectorConfig,
    kalman: Option<KalmanFilter>,
    guidance: LosGuidance,
    goal: Point,
    route: Option<Vec<Block>>,
    /// The last block route received for the current goal (or before any
    /// goal), the last one received for another goal (kept for when that goal
    /// comes: block_planner may route a `/goal_pose` goal before this node takes
    /// it), and the (route, goal) last planned on, so a failing one is not
    /// retried.
    received_route: Option<Vec<Block>>,
    other_route: Option<Vec<Block>>,
    tried_route: Option<(Vec<Block>, Point)>,
    known: Vec<ObstacleEstimate>,
    /// Every obstacle the upper level published, the latest estimate of each:
    /// handed back to a restarted upper level ([`crate::mission::held`]).
    held: HeldSet,
    /// The chart with the cells of the upper level's confirmed obstacles: the
    /// landmarks of the drift observer ([`SelectorConfig::confirmed_landmarks`]).
    landmarks: World,
    gate_m: f64,
    phase: Phase,
    last_t: Option<f64>,
    last_tick: Option<f64>,
    last_cmd: Vector3<f64>,
    path_version: u64,
    planned_version: u64,
    switches: u64,
    relearns: u64,
    /// The line the guidance follows: the current path string-pulled on the known
    /// map, with the path version and the known-obstacle count it was made for.
    followed: Vec<Point>,
    followed_key: (u64, usize),
    /// The commanded velocity through the vehicle's lag (what the water-relative
    /// velocity should be) and the current estimate, m/s, `map`.
    lagged_cmd: Vector3<f64>,
    current: Vector3<f64>,
    /// Whether the planner's map has the chart's narrow passages closed.
    passages_closed: bool,
    drift: ChartDrift,
    tentative: TentativeObstacles,
    /// Recent sonar returns that no known obstacle cell explains (safety layer).
    returns: Vec<SeenReturn>,
    safety: SafetyLimit,
    reaction: ReactionStats,
    /// D* Lite's search, kept between map changes (`PeerPlanner::DstarLite`).
    dstar: Option<crate::dstar_lite::DStarLite>,
    /// Cells expanded by the peer planners' searches so far.
    peer_expanded: u64,
    /// Stall watch: the least length left on the followed line since
    /// `stall_since` (path version, s).
    stall_best: f64,
    stall_since: Option<(u64, f64)>,
    /// Where the vehicle holds station in [`Phase::Stopped`], and in
    /// [`Phase::Reached`] the end of the line it arrived on (the goal when none).
    hold: Option<Point>,
    /// Landmark look ([`crate::look`]): when the drift observer last matched a
    /// return (or the first tick, before any), s; the heading the bow was last
    /// turned to for landmarks.
    landmark_seen_t: Option<f64>,
    look_yaw: Option<f64>,
}

impl PathSelectorCore {
    /// `map` holds the prior chart and the goal; `block_counts` the upper split.
    pub fn new(
        map: World,
        block_counts: &[usize],
        params: HgqParams,
        cfg: SelectorConfig,
    ) -> Result<Self, MissionError> {
        let gate_m = params.merge_gate_m;
        let plan_map = if cfg.close_narrow_passages {
            close_narrow_passages(&map)
        } else {
            map.clone()
        };
        let passages_closed = plan_map.occupancy() != map.occupancy();
        cfg.validate().map_err(MissionError::Setup)?;
        let tentative = TentativeObstacles::new(&params, cfg.tentative);
        let mut planner = HgqPlanner::new(plan_map, block_counts, params)?;
        planner.set_close_new_passages(cfg.close_narrow_passages);
        let goal = map.goal;
        check_goal(&map, &goal)?;
        let landmarks = map.clone();
        Ok(PathSelectorCore {
            guidance: LosGuidance::new(cfg.guidance),
            drift: ChartDrift::new(cfg.drift),
            planner,
            map,
            kalman: None,
            goal,
            route: None,
            received_route: None,
            other_route: None,
            tried_route: None,
            known: Vec::new(),
            held: HeldSet::new(),
            landmarks,
            gate_m,
            phase: Phase::WaitingForOdometry,
            last_t: None,
            last_tick: None,
            last_cmd: Vector3::zeros(),
            path_version: 0,
            planned_version: 0,
            switches: 0,
            relearns: 0,
            followed: Vec::new(),
            followed_key: (u64::MAX, 0),
            lagged_cmd: Vector3::zeros(),
            current: Vector3::zeros(),
            passages_closed,
            tentative,
            returns: Vec::new(),
            safety: SafetyLimit::clear(cfg.safety.range_m),
            reaction: ReactionStats::default(),
            stall_best: f64::INFINITY,
            stall_since: None,
            dstar: None,
            peer_expanded: 0,
            hold: None,
            landmark_seen_t: None,
            look_yaw: None,
            cfg,
        })
    }

    /// The planner (path set, route, Q field).
    pub fn planner(&self) -> &HgqPlanner {
        &self.planner
    }
    /// The prior chart (with the goal and start it was made with).
    pub fn map(&self) -> &World {
        &self.map
    }
    /// The settings it was built with.
    pub fn config(&self) -> &SelectorConfig {
        &self.cfg
    }
    pub fn phase(&self) -> &Phase {
        &self.phase
    }
    pub fn goal(&self) -> Point {
        self.goal
    }
    pub fn switches(&self) -> u64 {
        self.switches
    }
    pub fn relearns(&self) -> u64 {
        self.relearns
    }
    pub fn path_version(&self) -> u64 {
        self.path_version
    }
    /// Obstacles taken in as new so far.
    pub fn known_obstacles(&self) -> &[ObstacleEstimate] {
        &self.known
    }
    /// Every obstacle the upper level published, the latest estimate of each
    /// ([`HeldSet`]), for `hgq/held_obstacles`.
    pub fn held_obstacles(&self) -> &HeldSet {
        &self.held
    }
    /// The Kalman estimate (position, velocity) once odometry has arrived.
    pub fn estimate(&self) -> Option<(Point, Vector3<f64>, Matrix3<f64>)> {
        self.kalman
            .as_ref()
            .map(|k| (k.position(), k.velocity(), k.position_covariance()))
    }
    /// The water current estimated by the observer, m/s, `map` (see
    /// [`SelectorConfig::current_observer_s`]).
    pub fn current_estimate(&self) -> Vector3<f64> {
        self.current
    }

    /// The samples of the followed path.
    pub fn current_path(&self) -> Option<Vec<Point>> {
        self.planner.current().map(|p| p.samples.to_vec())
    }

    /// Counters of the reaction to new obstacles.
    pub fn reaction(&self) -> ReactionStats {
        self.reaction
    }

    /// The safety layer's verdict at the last control tick.
    pub fn safety(&self) -> SafetyLimit {
        self.safety
    }

    /// The odometry drift observed so far (odometry = truth + drift).
    pub fn drift(&self) -> &ChartDrift {
        &self.drift
    }

    /// block_planner's drift estimate (`hgq/odom_drift`) at time `now`, the
    /// clock last gone back at `jumped_at`: a fresh estimate (this node started
    /// again) becomes block_planner's and follows it until settled
    /// ([`ChartDrift::take_peer`]), and the
    /// filter's position moves with the correction, as if its odometry had been
    /// corrected by the new estimate all along.
    pub fn take_peer_drift(
        &mut self,
        peer: &PeerDrift,
        now: f64,
        jumped_at: Option<f64>,
    ) -> Result<PeerUse, PeerRefusal> {
        let before = self.drift.bias();
        let used = self.drift.take_peer(peer, now, jumped_at)?;
        if let (PeerUse::Taken | PeerUse::Followed, Some(k)) = (used, self.kalman.as_mut()) {
            k.shift(&(before - self.drift.bias()));
        }
        Ok(used)
    }

    /// Odometry (paper step 12): position with covariance at time `t`, corrected
    /// by the observed drift. The first message starts the filter; later ones
    /// predict with the last command and update.
    pub fn on_odometry(
        &mut self,
        t: f64,
        position: Point,
        cov: Matrix3<f64>,
    ) -> Result<RouteUse, MissionError> {
        if !t.is_finite() || !position.iter().all(|v| v.is_finite()) {
            return Err(MissionError::OdometryNotFinite(format!(
                "t {t}, position {:?}",
                [position.x, position.y, position.z]
            )));
        }
        let position = self.drift.correct(&position);
        let position = if self.map.grid.dims == 2 {
            Point::new(position.x, position.y, 0.0)
        } else {
            position
        };
        match &mut self.kalman {
            None => {
                let k = KalmanFilter::new(self.map.grid.dims, position, self.cfg.kalman)
                    .map_err(|e| MissionError::Setup(e.to_string()))?;
                self.kalman = Some(k);
                self.last_t = Some(t);
                if self.phase == Phase::WaitingForOdometry {
                    self.phase = Phase::WaitingForRoute;
                }
                return Ok(self.try_route());
            }
            Some(k) => {
                let dt = (t - self.last_t.unwrap_or(t)).max(0.0);
                if dt > 0.0 {
                    k.predict(dt, Some(self.last_cmd))
                        .map_err(|e| MissionError::OdometryCovariance(e.to_string()))?;
                }
                self.last_t = Some(t);
                let mut c = odometry_covariance(&cov);
                if self.map.grid.dims == 2 {
                    c[(2, 2)] = c[(2, 2)].max(1e-9);
                }
                k.update_position(position, c)
                    .map_err(|e| MissionError::OdometryCovariance(e.to_string()))?;
            }
        }
        Ok(RouteUse::Waiting("odometry only"))
    }

    /// A block route from the upper level (`/hgq/block_route`). It is checked
    /// ([`check_route`]: not empty, on the map, consecutive blocks adjacent) and
    /// kept as the last route received, then planned on (steps 4-6) from the
    /// current estimate when it can be: at once, or when the first odometry
    /// arrives (see `try_route`). `Err` only when the route is malformed (it is
    /// then not kept). A route that does not lead to the current goal's block is
    /// not taken for it ([`ROUTE_FOR_ANOTHER_GOAL`]): the current goal's route
    /// is kept, and the other is set aside for when its goal comes.
    pub fn on_route(&mut self, route: Vec<Block>) -> Result<RouteUse, MissionError> {
        check_route(self.planner.blocks(), &route)
            .map_err(|e| MissionError::BadRoute(e.to_string()))?;
        if self.phase != Phase::WaitingForGoal
            && !route_ends_at(self.planner.blocks(), &route, &self.goal)
        {
            self.other_route = Some(route);
            return Ok(RouteUse::Waiting(ROUTE_FOR_ANOTHER_GOAL));
        }
        self.received_route = Some(route);
        Ok(self.try_route())
    }

    /// Plans on the last route received when it applies: the core has a position,
    /// the route leads to the current goal's block (one planned for another goal
    /// waits for that goal's route), and this route was not tried for this goal
    /// before (a failing route is not retried until a new route or goal comes).
    /// The route being followed already is kept as it is.
    fn try_route(&mut self) -> RouteUse {
        let Some(route) = self.received_route.clone() else {
            return RouteUse::Waiting("no block route yet");
        };
        if self.kalman.is_none() {
            return RouteUse::Waiting("no odometry yet");
        }
        if self.phase == Phase::Stopped {
            return RouteUse::Waiting("stopped: no goal");
        }
        if self.phase == Phase::WaitingForGoal {
            return RouteUse::Waiting("no goal yet");
        }
        if !route_ends_at(self.planner.blocks(), &route, &self.goal) {
            return RouteUse::Waiting(ROUTE_FOR_ANOTHER_GOAL);
        }
        if self.route.as_ref() == Some(&route) && self.planned_version > 0 {
            return RouteUse::Kept;
        }
        let attempt = (route.clone(), self.goal);
        if self.tried_route.as_ref() == Some(&attempt) {
            return RouteUse::Waiting("this route failed for this goal");
        }
        self.tried_route = Some(attempt);
        self.route = Some(route);
        match self.replan() {
            Ok(()) => RouteUse::Planned {
                paths: self.planner.path_set().len(),
            },
            Err(e) => RouteUse::Failed(e),
        }
    }

    /// A new goal; refused like [`check_goal`]. The route for the old goal no
    /// longer applies: the last route received is planned on when it leads to the
    /// new goal's block, else the core waits for the new goal's route.
    pub fn set_goal(&mut self, goal: Point) -> Result<RouteUse, MissionError> {
        check_goal(&self.map, &goal)?;
        self.goal = goal;
        let blocks = self.planner.blocks();
        let leads = |r: &Option<Vec<Block>>| {
            r.as_ref()
                .is_some_and(|r| route_ends_at(blocks, r, &self.goal))
        };
        if !leads(&self.received_route) && leads(&self.other_route) {
            std::mem::swap(&mut self.received_route, &mut self.other_route);
        }
        self.route = None;
        self.tried_route = None;
        self.hold = None;
        self.guidance.reset();
        self.phase = if self.kalman.is_some() {
            Phase::WaitingForRoute
        } else {
            Phase::WaitingForOdometry
        };
        Ok(self.try_route())
    }

    /// The same core with no goal yet ([`Phase::WaitingForGoal`]): it tracks the
    /// vehicle but plans and commands nothing until a goal comes. For a chart
    /// that carries no goal (`/map`).
    pub fn without_goal(mut self) -> Self {
        self.phase = Phase::WaitingForGoal;
        self
    }

    /// The same lower level on a new chart `map` split into `block_counts` (a new
    /// `/map`): parameters and settings kept, and the goal when one was given and
    /// the new chart allows it; the filter starts again at the next odometry and
    /// the path set is planned anew when the new route comes.
    pub fn on_new_chart(&self, map: World, block_counts: &[usize]) -> Result<Self, MissionError> {
        let next = PathSelectorCore::new(
            map,
            block_counts,
            self.planner.params().clone(),
            self.cfg.clone(),
        )?
        .without_goal();
        let mut next = next;
        if self.phase != Phase::WaitingForGoal && self.phase != Phase::Stopped {
            let _ = next.set_goal(self.goal);
        }
        Ok(next)
    }

    /// The clock went back (a restarted simulator; rclcpp's time-jump handler):
    /// the time-based state starts again. The filter restarts at the next
    /// odometry, the tick, stall and current clocks and the recent sonar returns
    /// are cleared, and a mission under way is planned anew from where the vehicle
    /// then is (the last route received is planned on again). The drift estimate
    /// starts again at zero. The chart, the obstacles taken in and the goal are
    /// kept.
    pub fn on_time_jump(&mut self) {
        self.kalman = None;
        // A clock that starts again is a simulator (or an INS) that started again:
        // its odometry has not drifted yet.
        self.drift = ChartDrift::new(self.cfg.drift);
        self.last_t = None;
        self.last_tick = None;
        self.landmark_seen_t = None;
        self.look_yaw = None;
        self.stall_since = None;
        self.stall_best = f64::INFINITY;
        self.returns.clear();
        self.last_cmd = Vector3::zeros();
        self.lagged_cmd = Vector3::zeros();
        self.guidance.reset();
        match self.phase {
            Phase::WaitingForGoal => {}
            Phase::Stopped => self.hold = None,
            _ => {
                self.route = None;
                self.tried_route = None;
                self.phase = Phase::WaitingForOdometry;
            }
        }
    }

    /// The goal is withdrawn (a `navigate_to_pose` cancel): the vehicle holds
    /// station where it is ([`Phase::Stopped`]) and plans nothing until a new goal.
    pub fn stop(&mut self) {
        self.phase = Phase::Stopped;
        self.hold = self.kalman.as_ref().map(|k| k.position());
        self.guidance.reset();
    }

    /// A goal as a message gives it (`/goal_pose`, RViz's "2D Goal Pose"), in
    /// frame `frame_id`: see [`goal_in_map`].
    pub fn set_goal_pose(&mut self, frame_id: &str, goal: Point) -> Result<RouteUse, MissionError> {
        let g = goal_in_map(&self.map, frame_id, goal)?;
        self.set_goal(g)
    }

    /// Cells expanded by the peer planners' searches so far (0 for HGQ).
    pub fn peer_expanded(&self) -> u64 {
        self.peer_expanded
    }
}
