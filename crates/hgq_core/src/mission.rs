//! What the two planning nodes do with each message, as pure state machines, so
//! that `block_planner`, `path_selector` and the one-process `hgq sim` make the
//! same library calls and nothing is implemented twice.
//!
//! - [`BlockPlannerCore`]: the upper level's node: obstacle belief from sonar
//!   detections, the exploration phase (paper step 2), block statistics and the
//!   block route (step 3), replanned when the statistics change or the goal does.
//! - [`PathSelectorCore`]: the lower level's node: the Kalman filter (step 12),
//!   Gaussian Q-learning over the route and the path set (steps 4-7), following one
//!   path with line-of-sight guidance, switching on new obstacles (steps 8-11).

use crate::belief::{BeliefEvent, ObstacleBelief};
use crate::blocks::{Block, BlockGrid};
use crate::drift::{charted_cell, ChartDrift, DriftParams};
use crate::guidance::{GuidanceParams, LosGuidance};
use crate::kalman::{KalmanFilter, KalmanParams};
use crate::obstacle::ObstacleEstimate;
use crate::params::HgqParams;
use crate::planner::{HgqPlanner, PlanOutcome, SwitchOutcome};
use crate::safety::{line_ahead, SafetyLimit, SafetyParams, SeenReturn, Surroundings, Zone};
use crate::smoothing::{
    close_narrow_passages, keep_clear, segment_clearance, segment_is_clear, string_pull,
    string_pull_keeping,
};
use crate::tentative::{TentativeObstacles, TentativeParams};
use crate::upper::{block_stats, learn_block_route, BlockRoute, BlockStats, PlanError};
use crate::world::{Point, World};
use nalgebra::{Matrix3, Rotation3, Vector3};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};
use thiserror::Error;

/// Why a message was refused. Every variant names what was wrong, for a log line.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum MissionError {
    #[error("goal {0:?} is not finite")]
    GoalNotFinite([f64; 3]),
    #[error("goal {point:?} is outside the map [0, {size:?}]")]
    GoalOutsideMap { point: Vec<f64>, size: Vec<f64> },
    #[error("goal {0:?} lies inside a known obstacle")]
    GoalInObstacle(Vec<f64>),
    #[error("odometry is not finite: {0}")]
    OdometryNotFinite(String),
    #[error("odometry covariance is unusable: {0}")]
    OdometryCovariance(String),
    #[error("detection is not finite: {0:?}")]
    DetectionNotFinite([f64; 3]),
    #[error("block route is unusable: {0}")]
    BadRoute(String),
    #[error(transparent)]
    Plan(#[from] PlanError),
    #[error("{0}")]
    Setup(String),
}

/// A frame transform of the vehicle's pose: `base_link` -> `map`
/// (REP-103: x forward, y left, z up; yaw about z).
pub fn body_to_map(position: &Point, yaw: f64, p_body: &Point) -> Point {
    position + Rotation3::from_axis_angle(&Vector3::z_axis(), yaw) * p_body
}

/// `map` -> `base_link` for a vector (no translation), e.g. a velocity command.
pub fn map_vector_to_body(yaw: f64, v_map: &Vector3<f64>) -> Vector3<f64> {
    Rotation3::from_axis_angle(&Vector3::z_axis(), -yaw) * v_map
}

/// The body-frame command (`cmd_vel`) that realises the velocity `v_map` on a vehicle
/// whose water-relative body velocity follows its command with a first-order lag
/// `lag_s` while it yaws at `yaw_rate` (rad/s, measured). The lag acts in the body
/// frame, so a yawing body carries its lagging velocity round with it: in `map`,
/// `v' = w x v + (R u - v) / lag`, and holding `v = v_map` needs
/// `R u = v_map - lag * (w x v_map)`. Without this the vehicle swings into every
/// turn by about `lag * yaw_rate * speed` (0.5 m/s at 1 m/s, 0.5 rad/s, 1 s lag), i.e.
/// it cuts corners whatever the guidance asks. The result keeps `v_map`'s speed
/// (the compensation only turns it), so `max_speed` still holds.
pub fn velocity_to_body(yaw: f64, yaw_rate: f64, lag_s: f64, v_map: &Vector3<f64>) -> Vector3<f64> {
    let w_x_v = Vector3::new(-yaw_rate * v_map.y, yaw_rate * v_map.x, 0.0);
    let mut u = v_map - lag_s.max(0.0) * w_x_v;
    let (n0, n1) = (v_map.xy().norm(), u.xy().norm());
    if n1 > n0 && n1 > 1e-12 {
        let k = n0 / n1;
        u.x *= k;
        u.y *= k;
    }
    if !u.iter().all(|c| c.is_finite()) {
        return map_vector_to_body(yaw, v_map);
    }
    map_vector_to_body(yaw, &u)
}

/// A body-frame velocity command (`geometry_msgs/Twist` on /auv/cmd_vel).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BodyCommand {
    /// x forward, y left, z up, m/s.
    pub linear: Vector3<f64>,
    /// About z, rad/s.
    pub yaw_rate: f64,
}

/// The map-frame velocity of a control [`Tick`] as the body-frame command the
/// vehicle takes: the linear part with [`velocity_to_body`]'s turning
/// compensation, and a yaw rate that turns the bow toward the velocity
/// (`heading_gain * heading error`, clamped to `max_yaw_rate`; 0 below 5 cm/s).
/// `yaw` and `yaw_rate` are the vehicle's (odometry). The `path_selector` node and
/// `hgq sim` both call this.
pub fn body_command(
    v_map: &Vector3<f64>,
    yaw: f64,
    yaw_rate: f64,
    cfg: &SelectorConfig,
) -> BodyCommand {
    if !(yaw.is_finite() && yaw_rate.is_finite() && v_map.iter().all(|v| v.is_finite())) {
        return BodyCommand {
            linear: Vector3::zeros(),
            yaw_rate: 0.0,
        };
    }
    let linear = velocity_to_body(yaw, yaw_rate, cfg.guidance.vehicle_lag_s, v_map);
    let rate = crate::viz::heading_rate(yaw, v_map, cfg.heading_gain, cfg.max_yaw_rate, 0.05);
    BodyCommand {
        linear,
        yaw_rate: rate,
    }
}

/// Checks a goal against the map and the known obstacles.
pub fn check_goal(map: &World, goal: &Point) -> Result<(), MissionError> {
    if !goal.iter().all(|v| v.is_finite()) {
        return Err(MissionError::GoalNotFinite([goal.x, goal.y, goal.z]));
    }
    match map.grid.cell_of(goal) {
        None => Err(MissionError::GoalOutsideMap {
            point: map.grid.coords(goal),
            size: map.grid.size[..map.grid.dims].to_vec(),
        }),
        Some(c) if map.is_obstacle(c) => Err(MissionError::GoalInObstacle(map.grid.coords(goal))),
        Some(_) => Ok(()),
    }
}

/// The position variance a sonar scan's returns inherit from the vehicle's pose:
/// the mean of the position covariance's diagonal over the map's `dims` axes
/// (the trace over `dims`), m^2; 0 when it is not a usable number. One rule for
/// the nodes and `hgq sim`.
pub fn position_variance(cov: &Matrix3<f64>, dims: usize) -> f64 {
    let d = dims.clamp(1, 3);
    let v = (0..d).map(|i| cov[(i, i)]).sum::<f64>() / d as f64;
    if v.is_finite() && v >= 0.0 {
        v
    } else {
        0.0
    }
}

/// One sonar detection (return) in the vehicle frame `base_link`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Detection {
    /// Position in `base_link` (x forward, y left, z up), m; z = 0 in 2D.
    pub point: Point,
    /// Standard deviation of the position per axis, m.
    pub sigma: f64,
}

/// Settings of the upper level's node that are not the method's parameters.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct UpperConfig {
    /// Exploration phase (paper step 2) before the first route, s. Default 0: with a
    /// prior chart the route can be planned at once; set it for an unknown map.
    pub exploration_s: f64,
    /// Replan the route when any block's reward changes by more than this fraction
    /// of the largest block reward magnitude (or by one obstacle's reward when all
    /// are 0). Default 0.25.
    pub replan_threshold: f64,
    /// Odometry drift seen against the chart ([`crate::drift`]); sonar returns are
    /// placed with the corrected pose.
    #[serde(default)]
    pub drift: DriftParams,
}

impl Default for UpperConfig {
    fn default() -> Self {
        UpperConfig {
            exploration_s: 0.0,
            replan_threshold: 0.25,
            drift: DriftParams::default(),
        }
    }
}

/// The upper level's phase.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub enum UpperPhase {
    /// No vehicle position yet.
    WaitingForPosition,
    /// Exploring (paper step 2) for this many more seconds.
    Exploring { remaining_s: f64 },
    /// A route is published.
    Routed,
}

/// The block_planner node's logic (paper 3.1, steps 2-3).
#[derive(Debug, Clone)]
pub struct BlockPlannerCore {
    map: World,
    blocks: BlockGrid,
    params: HgqParams,
    cfg: UpperConfig,
    belief: ObstacleBelief,
    goal: Point,
    position: Option<Point>,
    t_first: Option<f64>,
    route: Option<BlockRoute>,
    route_stats: Vec<BlockStats>,
    route_goal: Option<Point>,
    rng: ChaCha8Rng,
    routes_planned: u64,
    drift: ChartDrift,
}

impl BlockPlannerCore {
    /// `map` holds the prior chart (its obstacle cells) and the goal.
    pub fn new(
        map: World,
        block_counts: &[usize],
        params: HgqParams,
        cfg: UpperConfig,
    ) -> Result<Self, MissionError> {
        params.validate().map_err(PlanError::from)?;
        let blocks = BlockGrid::new(&map.grid, block_counts)
            .map_err(|e| MissionError::Setup(e.to_string()))?;
        let goal = map.goal;
        check_goal(&map, &goal)?;
        let drift = ChartDrift::new(cfg.drift);
        Ok(BlockPlannerCore {
            belief: ObstacleBelief::new(&params),
            rng: ChaCha8Rng::seed_from_u64(params.seed),
            map,
            blocks,
            params,
            cfg,
            goal,
            position: None,
            t_first: None,
            route: None,
            route_stats: Vec::new(),
            route_goal: None,
            routes_planned: 0,
            drift,
        })
    }

    /// The block split.
    pub fn blocks(&self) -> &BlockGrid {
        &self.blocks
    }
    /// The current goal.
    pub fn goal(&self) -> Point {
        self.goal
    }
    /// The current route, if planned.
    pub fn route(&self) -> Option<&BlockRoute> {
        self.route.as_ref()
    }
    /// Routes planned so far.
    pub fn routes_planned(&self) -> u64 {
        self.routes_planned
    }
    /// The obstacle belief.
    pub fn belief(&self) -> &ObstacleBelief {
        &self.belief
    }

    /// A new goal (RViz "2D Goal Pose"); refused when outside the map, not finite or
    /// inside a known obstacle, and then the mission carries on with the old goal.
    pub fn set_goal(&mut self, goal: Point) -> Result<(), MissionError> {
        check_goal(&self.map, &goal)?;
        self.goal = goal;
        Ok(())
    }

    /// The odometry drift observed so far (odometry = truth + drift).
    pub fn drift(&self) -> &ChartDrift {
        &self.drift
    }

    /// The vehicle's position from odometry (corrected by the observed drift).
    pub fn on_position(&mut self, t: f64, position: Point) -> Result<(), MissionError> {
        let position = self.drift.correct(&position);
        if !position.iter().all(|v| v.is_finite()) || !t.is_finite() {
            return Err(MissionError::OdometryNotFinite(format!(
                "t {t}, position {:?}",
                [position.x, position.y, position.z]
            )));
        }
        self.t_first.get_or_insert(t);
        self.position = Some(position);
        Ok(())
    }

    /// One sonar scan in `base_link`, taken at the vehicle pose (`position`, `yaw`)
    /// with `position_var` (m^2) of pose uncertainty. Detections are moved to `map`
    /// and merged into the belief (paper step 2). Returns the tracks confirmed by
    /// this scan that are new obstacles (not in a charted cell: returns from the
    /// chart's rocks confirm tracks too, but they are no news, as in
    /// [`BlockPlannerCore::obstacles`]). Non-finite detections are skipped and
    /// counted in the error, the rest are used.
    pub fn on_detections(
        &mut self,
        position: &Point,
        yaw: f64,
        position_var: f64,
        detections: &[Detection],
    ) -> (Vec<u64>, Option<MissionError>) {
        let mut confirmed = Vec::new();
        let mut error = None;
        if !position.iter().all(|v| v.is_finite()) || !yaw.is_finite() {
            return (
                confirmed,
                Some(MissionError::OdometryNotFinite(format!(
                    "pose {:?} yaw {yaw}",
                    [position.x, position.y, position.z]
                ))),
            );
        }
        let pv = if position_var.is_finite() && position_var >= 0.0 {
            position_var
        } else {
            0.0
        };
        // The chart's cells among the returns show the odometry's drift: observe it,
        // then place every return with the corrected pose.
        self.drift.observe(&self.map, position, yaw, detections);
        let position = &self.drift.correct(position);
        for d in detections {
            if !d.point.iter().all(|v| v.is_finite()) || !d.sigma.is_finite() {
                error = Some(MissionError::DetectionNotFinite([
                    d.point.x, d.point.y, d.point.z,
                ]));
                continue;
            }
            let p = body_to_map(position, yaw, &d.point);
            let mut var = d.sigma * d.sigma + pv;
            if self.map.grid.dims == 2 {
                var = var.max(1e-9);
            }
            let mut cov = Matrix3::identity() * var.max(1e-9);
            if self.map.grid.dims == 2 {
                cov[(2, 2)] = 1e-9;
            }
            let p = if self.map.grid.dims == 2 {
                Point::new(p.x, p.y, 0.0)
            } else {
                p
            };
            if !self.map.grid.contains_point(&p) {
                continue; // beyond the map: nothing to plan around
            }
            if let Ok(BeliefEvent::Confirmed { id }) = self.belief.observe(p, cov) {
                let charted = self
                    .belief
                    .track(id)
                    .is_some_and(|t| charted_cell(&self.map, &t.estimate().mean).is_some());
                if !charted {
                    confirmed.push(id);
                }
            }
        }
        self.belief.end_scan();
        (confirmed, error)
    }

    /// Confirmed obstacles of the belief that the prior chart does not already
    /// hold (a detection of a charted rock is no news to the planners).
    pub fn obstacles(&self) -> Vec<ObstacleEstimate> {
        self.belief
            .confirmed()
            .into_iter()
            .filter(|o| charted_cell(&self.map, &o.mean).is_none())
            .collect()
    }

    /// Every obstacle the upper level weighs: the chart's cells and the belief's.
    fn all_obstacles(&self) -> Vec<ObstacleEstimate> {
        let mut v: Vec<ObstacleEstimate> = self
            .map
            .obstacle_cells()
            .into_iter()
            .map(|c| ObstacleEstimate::exact(self.map.grid.center(c)))
            .collect();
        v.extend(self.obstacles());
        v
    }

    /// The phase at time `t`.
    pub fn phase(&self, t: f64) -> UpperPhase {
        match (self.position, self.t_first) {
            (Some(_), Some(t0)) if t - t0 < self.cfg.exploration_s => UpperPhase::Exploring {
                remaining_s: self.cfg.exploration_s - (t - t0),
            },
            (Some(_), Some(_)) if self.route.is_some() => UpperPhase::Routed,
            (Some(_), Some(_)) => UpperPhase::Exploring { remaining_s: 0.0 },
            _ => UpperPhase::WaitingForPosition,
        }
    }

    /// Plans the block route (paper step 3) when due: after exploration, on a new
    /// goal, or when block statistics changed past the threshold. Returns the new
    /// route when one was planned.
    pub fn update(&mut self, t: f64) -> Result<Option<&BlockRoute>, MissionError> {
        let Some(position) = self.position else {
            return Ok(None);
        };
        if matches!(self.phase(t), UpperPhase::Exploring { remaining_s } if remaining_s > 0.0) {
            return Ok(None);
        }
        let stats = block_stats(&self.blocks, &self.all_obstacles(), &self.params);
        let due = self.route.is_none()
            || self.route_goal != Some(self.goal)
            || stats_changed(
                &self.route_stats,
                &stats,
                self.cfg.replan_threshold,
                &self.params,
            );
        if !due {
            return Ok(None);
        }
        let start = self
            .blocks
            .block_of_point(&clamp_into(&self.map, &position))
            .ok_or_else(|| MissionError::Setup("vehicle outside the map".into()))?;
        let goal = self
            .blocks
            .block_of_point(&self.goal)
            .ok_or_else(|| MissionError::Setup("goal outside the map".into()))?;
        let route = learn_block_route(
            &self.blocks,
            &stats,
            start,
            goal,
            &self.params,
            &mut self.rng,
        )?;
        self.route = Some(route);
        self.route_stats = stats;
        self.route_goal = Some(self.goal);
        self.routes_planned += 1;
        Ok(self.route.as_ref())
    }
}

/// Whether any block reward moved by more than `threshold` of the scale.
fn stats_changed(old: &[BlockStats], new: &[BlockStats], threshold: f64, p: &HgqParams) -> bool {
    if old.len() != new.len() {
        return true;
    }
    let scale = old
        .iter()
        .chain(new)
        .map(|s| s.reward.abs())
        .fold(p.obstacle_reward.abs(), f64::max);
    old.iter()
        .zip(new)
        .any(|(a, b)| (a.reward - b.reward).abs() > threshold * scale)
}

/// `p`, or when it lies in a known obstacle cell (drift, a closed passage, a new
/// obstacle on the vehicle) the centre of the nearest free cell.
fn free_start(map: &World, p: &Point) -> Point {
    let g = &map.grid;
    let Some(c) = g.cell_of(p) else { return *p };
    if !map.is_obstacle(c) {
        return *p;
    }
    let best = g.cells().filter(|n| !map.is_obstacle(*n)).min_by(|a, b| {
        (g.center(*a) - p)
            .norm_squared()
            .total_cmp(&(g.center(*b) - p).norm_squared())
    });
    best.map(|n| g.center(n)).unwrap_or(*p)
}

/// A point moved into the map (odometry noise can put it just outside).
fn clamp_into(map: &World, p: &Point) -> Point {
    let mut q = *p;
    for i in 0..map.grid.dims {
        q[i] = q[i].clamp(0.0, map.grid.size[i]);
    }
    q
}

/// The path planner of the lower level. `Hgq` is the method; the others are the
/// peers it is compared with in the same missions (`hgq sim --planner`), with the
/// same vehicle, sonar, follower and safety layer.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum PeerPlanner {
    /// HGQ: the block route, the path set, switching (steps 3-11).
    #[default]
    Hgq,
    /// A* from the vehicle to the goal on the whole known map, again on every
    /// change of the map (as Nav2's planner server replans on a costmap update).
    Astar,
    /// D* Lite: one search, repaired on every change of the map.
    DstarLite,
}

/// Settings of the lower level's node that are not the method's parameters.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SelectorConfig {
    pub kalman: KalmanParams,
    pub guidance: GuidanceParams,
    /// The vehicle's radius, m. Default 0.3 (hgq_sim's vehicle).
    pub vehicle_radius_m: f64,
    /// Extra clearance kept from known obstacles beyond the radius, m. Default 0.2:
    /// the followed line then keeps `vehicle_radius_m + clearance_margin_m` = 0.5 m,
    /// exactly what a cell-centre path along a wall of the paper's 1 m grid has, so a
    /// shortcut never comes closer to an obstacle than the grid path itself, and the
    /// 0.2 m cover tracking error, lag and odometry drift.
    pub clearance_margin_m: f64,
    /// Follow the path string-pulled with that clearance (see
    /// [`crate::smoothing::string_pull`]) and keep the LOS aim point's chord clear
    /// of known obstacles. Default true; false follows the raw cell-centre samples
    /// with plain LOS (which cuts corners).
    pub smooth_path: bool,
    /// Extra clearance a shortcut of the string-pulling must keep beyond
    /// [`SelectorConfig::clearance_m`], m. Default 0.0: with 0.3 m (shortcuts only
    /// with 0.8 m of room) the vehicle kept more grid staircases, took longer and
    /// collided as often on paper_2d over 20 noisy seeds (the collisions were at
    /// one-cell passages, which `close_narrow_passages` deals with).
    pub shortcut_margin_m: f64,
    /// Clearance the followed line is pushed out to where open water allows
    /// ([`crate::smoothing::keep_clear`], then
    /// [`crate::smoothing::string_pull_keeping`]), m. Default 1.0. Most contacts on
    /// paper_2d come 0.2-0.4 m off a line that kept 0.5 m, where the INS had
    /// drifted 0.1-0.4 m (`hgq sim --json`'s `contacts`); over 500 noisy seeds
    /// the push took disc contacts from 99 to 84 (0.8 m: no change). 0, or
    /// anything up to `clearance_m`, turns it off.
    pub desired_clearance_m: f64,
    /// Farthest a path sample is pushed by `desired_clearance_m`, m. Default 0.5
    /// (half a cell of the paper's grid: the pushed line stays in the path's cells
    /// or on their edges).
    pub max_push_m: f64,
    /// Plan on the chart with its one-cell passages closed
    /// ([`crate::smoothing::close_narrow_passages`]) when the goal stays reachable:
    /// a 0.6 m vehicle in a 1 m gap has 0.2 m a side, less than odometry drift and
    /// tracking error need. Default true.
    pub close_narrow_passages: bool,
    /// Proximity speed regulation (as Nav2's regulated pure pursuit does): the
    /// guidance's speed is scaled by `(c - vehicle_radius_m) / proximity_slowdown_m`
    /// (within [0.15, 1]), `c` the clearance of the vehicle and of its line of sight
    /// to the aim point from the known obstacles. Default 0.0 (off): at 0.5 m it
    /// doubled the mission time on paper_2d and did not reduce collisions, because a
    /// slow vehicle is pushed off its line by the current and the observer's errors
    /// for longer; kept for vehicles without those.
    pub proximity_slowdown_m: f64,
    /// Time constant of the water-current observer, s: the current is estimated as
    /// the low-passed difference between the Kalman filter's velocity over ground and
    /// the commanded velocity passed through the vehicle's lag
    /// (`guidance.vehicle_lag_s`), and fed forward (subtracted from the command).
    /// Pure LOS with lookahead `Delta` at speed `U` leaves a cross-track offset of
    /// `Delta * current / U` (0.2 m for hgq_sim's 0.1 m/s cross current), which the
    /// guidance's slow integral removes only after ~20 s, i.e. never on a path that
    /// turns every few metres. Default 3.0 s (averages odometry noise, follows gusts
    /// of 10 s). 0 disables the feed-forward.
    pub current_observer_s: f64,
    /// Largest current estimate fed forward, m/s. Default 0.5.
    pub max_current_mps: f64,
    /// Yaw rate per radian of heading error toward the velocity command, 1/s, so a
    /// forward-looking sonar looks where the vehicle goes. Default 1.5.
    pub heading_gain: f64,
    /// Largest commanded yaw rate, rad/s. Default 0.8.
    pub max_yaw_rate: f64,
    /// Largest vertical speed the vehicle can make, m/s (3D). A command that asks
    /// for more is scaled down as a whole, keeping its direction, so the vehicle
    /// stays on the line instead of lagging behind in depth and cutting the next
    /// corner. Default 0.5 (hgq_sim's `max_heave_speed`).
    pub max_vertical_speed: f64,
    /// Station keeping once the goal is reached (the vehicle would otherwise drift
    /// off with the current): gain of the pull toward the goal, 1/s. Default 0.5.
    pub station_gain: f64,
    /// Largest station-keeping speed (before the current feed-forward), m/s.
    /// Default 0.3.
    pub station_max_speed: f64,
    /// No pull within this distance of the goal, m. Default 0.1.
    pub station_deadband_m: f64,
    /// Odometry drift seen against the chart ([`crate::drift`]): odometry is
    /// corrected by it before the Kalman filter.
    pub drift: DriftParams,
    /// Recovery from a stall (as Nav2's recoveries): when the length left on the
    /// followed line has not shrunk by `stall_progress_m` for this long while
    /// following, s, the lower level replans on the route from where the vehicle
    /// is. Default 20.0 (a 90 degree grid corner at 0.25 m/s takes a few
    /// seconds); 0 = never.
    pub stall_timeout_s: f64,
    /// Progress along the line that counts as not stalled, m. Default 0.5.
    pub stall_progress_m: f64,
    /// The path planner: HGQ, or a peer for comparison. Default `hgq`.
    pub planner: PeerPlanner,
    /// The reactive safety layer ([`crate::safety`]): speed that stops short of
    /// what the vehicle sees.
    pub safety: SafetyParams,
    /// Tentative obstacles ([`crate::tentative`]): the reaction on first sight.
    pub tentative: TentativeParams,
}

impl Default for SelectorConfig {
    fn default() -> Self {
        SelectorConfig {
            kalman: KalmanParams::default(),
            guidance: GuidanceParams::default(),
            vehicle_radius_m: 0.3,
            clearance_margin_m: 0.2,
            smooth_path: true,
            shortcut_margin_m: 0.0,
            desired_clearance_m: 1.0,
            max_push_m: 0.5,
            proximity_slowdown_m: 0.0,
            close_narrow_passages: true,
            current_observer_s: 3.0,
            max_current_mps: 0.5,
            heading_gain: 1.5,
            max_yaw_rate: 0.8,
            max_vertical_speed: 0.5,
            station_gain: 0.5,
            station_max_speed: 0.3,
            station_deadband_m: 0.1,
            drift: DriftParams::default(),
            planner: PeerPlanner::Hgq,
            stall_timeout_s: 20.0,
            stall_progress_m: 0.5,
            safety: SafetyParams::default(),
            tentative: TentativeParams::default(),
        }
    }
}

impl SelectorConfig {
    /// The clearance the followed line keeps from known obstacles, m.
    pub fn clearance_m(&self) -> f64 {
        (self.vehicle_radius_m + self.clearance_margin_m).max(0.0)
    }

    /// The first setting out of range, by name.
    pub fn validate(&self) -> Result<(), String> {
        for (name, v) in [
            ("vehicle_radius_m", self.vehicle_radius_m),
            ("clearance_margin_m", self.clearance_margin_m),
            ("desired_clearance_m", self.desired_clearance_m),
            ("guidance.max_speed", self.guidance.max_speed),
            ("guidance.lookahead_m", self.guidance.lookahead_m),
            ("guidance.goal_tolerance_m", self.guidance.goal_tolerance_m),
            ("stall_timeout_s", self.stall_timeout_s),
            ("stall_progress_m", self.stall_progress_m),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return Err(format!("{name} must be a finite number >= 0, got {v}"));
            }
        }
        self.safety.validate()?;
        self.tentative.validate()
    }
}

/// The lower level's phase, as /diagnostics reports it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub enum Phase {
    WaitingForOdometry,
    WaitingForRoute,
    Following,
    Reached,
    Unreachable(String),
}

impl Phase {
    /// A short name for logs and diagnostics.
    pub fn name(&self) -> &'static str {
        match self {
            Phase::WaitingForOdometry => "waiting_for_odometry",
            Phase::WaitingForRoute => "waiting_for_route",
            Phase::Following => "following",
            Phase::Reached => "reached",
            Phase::Unreachable(_) => "unreachable",
        }
    }
}

/// What one control tick decided.
#[derive(Debug, Clone, PartialEq)]
pub struct Tick {
    /// Velocity command in `map`, m/s.
    pub velocity: Vector3<f64>,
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
    /// Replans after a stall (no progress towards the goal for
    /// `stall_timeout_s`).
    pub recoveries: u64,
}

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
    known: Vec<ObstacleEstimate>,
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
        Ok(PathSelectorCore {
            guidance: LosGuidance::new(cfg.guidance),
            drift: ChartDrift::new(cfg.drift),
            planner,
            map,
            kalman: None,
            goal,
            route: None,
            known: Vec::new(),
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
            cfg,
        })
    }

    /// The planner (path set, route, Q field).
    pub fn planner(&self) -> &HgqPlanner {
        &self.planner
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
        self.planner.current().map(|p| p.samples.clone())
    }

    /// The line the guidance steers along: the current path's samples pushed out
    /// towards [`SelectorConfig::desired_clearance_m`] and string-pulled keeping
    /// at least [`SelectorConfig::clearance_m`] on the known map (the samples themselves
    /// when `smooth_path` is off). Empty when no path is followed.
    pub fn followed_line(&mut self) -> &[Point] {
        let key = (self.path_version, self.known.len());
        if key != self.followed_key {
            self.followed_key = key;
            let here = self.kalman.as_ref().map(|k| k.position());
            self.followed = match self.planner.current() {
                None => Vec::new(),
                Some(p) if self.cfg.smooth_path => {
                    let world = self.planner.world();
                    let c = self.cfg.clearance_m() + self.cfg.shortcut_margin_m.max(0.0);
                    let want = self.cfg.desired_clearance_m;
                    // A path starts at the centre of the cell the vehicle was in
                    // when it was made; the line starts at the vehicle, so that
                    // cell centre (half a cell from a rock, say) can be pushed
                    // clear like any other sample.
                    let mut samples = p.samples.clone();
                    let near = world.grid.resolution * 1.5;
                    if let (Some(h), Some(first)) = (here, samples.first()) {
                        let d = (h - first).norm();
                        if d > 1e-6 && d <= near && samples.len() >= 2 {
                            samples.insert(0, h);
                        }
                    }
                    if want > c && self.cfg.max_push_m > 0.0 {
                        let pushed = keep_clear(world, &samples, want, self.cfg.max_push_m);
                        string_pull_keeping(world, &pushed, want, c)
                    } else {
                        string_pull(world, &samples, c)
                    }
                }
                Some(p) => p.samples.clone(),
            };
        }
        &self.followed
    }

    /// One sonar scan in `base_link` taken at time `t` at the odometry pose
    /// (`position`, `yaw`) with `position_var` (m^2, [`position_variance`]) of pose
    /// uncertainty:
    /// - its returns of charted cells update the odometry drift estimate
    ///   ([`crate::drift::ChartDrift`]);
    /// - the returns that no known obstacle cell explains feed the safety layer
    ///   ([`crate::safety`]) and the tentative tracks ([`crate::tentative`]);
    /// - a tentative track within reach and near the rest of the followed line is
    ///   taken in as a new obstacle at once (steps 8-11 on first sight); a taken
    ///   one that is not seen again is removed, and when it had switched the path
    ///   the lower level replans on the route (the better path back).
    pub fn on_scan(
        &mut self,
        t: f64,
        position: &Point,
        yaw: f64,
        position_var: f64,
        detections: &[Detection],
    ) -> ScanOutcome {
        let mut out = ScanOutcome {
            drift_matched: self.drift.observe(&self.map, position, yaw, detections),
            ..ScanOutcome::default()
        };
        if !(t.is_finite() && yaw.is_finite() && position.iter().all(|v| v.is_finite())) {
            return out;
        }
        let pv = if position_var.is_finite() && position_var >= 0.0 {
            position_var
        } else {
            0.0
        };
        let pose = self.drift.correct(position);
        let world = self.planner.world();
        let mut unexplained = Vec::new();
        // Returns of a tentative obstacle taken in lie in its own (now known) cell:
        // they still count for its track, or it would never be confirmed.
        let mut of_tentative = Vec::new();
        let gate = self.gate_m;
        for d in detections {
            if !(d.point.iter().all(|v| v.is_finite()) && d.sigma.is_finite()) {
                continue;
            }
            let mut p = body_to_map(&pose, yaw, &d.point);
            if self.map.grid.dims == 2 {
                p.z = 0.0;
            }
            if !self.map.grid.contains_point(&p) {
                continue;
            }
            let var = d.sigma * d.sigma + pv;
            let lim = self.cfg.tentative.explained_m.min(2.0 * var.sqrt());
            let inside = world.grid.cell_of(&p).is_some_and(|c| world.is_obstacle(c));
            if inside || segment_clearance(world, &p, &p, lim + 1e-9) <= lim {
                let pending = self.tentative.taken().iter();
                if pending
                    .filter(|k| !k.certain)
                    .any(|k| (k.estimate.mean - p).norm() <= gate)
                {
                    of_tentative.push((p, var));
                }
                continue; // a known cell's return
            }
            unexplained.push((p, var));
        }
        let memory = self.cfg.safety.return_memory_s;
        self.returns.retain(|r| t - r.t <= memory && r.t <= t);
        self.returns
            .extend(unexplained.iter().map(|(p, _)| SeenReturn { t, point: *p }));
        if !self.cfg.tentative.enabled {
            return out;
        }
        // Drops first: a false alarm's path comes back before new ones are weighed.
        of_tentative.extend_from_slice(&unexplained);
        let (range, half_fov) = (
            self.cfg.tentative.sonar_range_m,
            0.5 * self.cfg.tentative.sonar_fov_deg.to_radians(),
        );
        let in_view = |q: &Point| {
            let b = map_vector_to_body(yaw, &(q - pose));
            b.norm() <= range && b.y.atan2(b.x).abs() <= half_fov
        };
        for taken in self.tentative.observe_scan(&of_tentative, &in_view) {
            out.dropped += 1;
            self.reaction.tentative_dropped += 1;
            self.known.retain(|k| *k != taken.estimate);
            self.planner.remove_obstacle(&taken.estimate);
            self.dstar = None; // a peer's repaired search holds the old cell
            self.followed_key = (u64::MAX, 0);
            if taken.switched {
                self.reaction.false_alarm_switches += 1;
                if matches!(self.phase, Phase::Following) && self.replan().is_ok() {
                    out.replanned = true;
                }
            }
        }
        let Some(here) = self
            .kalman
            .as_ref()
            .map(|k| clamp_into(&self.map, &k.position()))
        else {
            return out;
        };
        if !matches!(self.phase, Phase::Following) {
            return out;
        }
        let radius = self.planner.params().block_radius_m;
        for track in self.tentative.candidates(&here) {
            let line = self.followed_line().to_vec();
            let ahead = line_ahead(&line, &here);
            if crate::guidance::distance_to_path(&ahead, &track.mean) > radius {
                continue;
            }
            let est = track.estimate();
            self.known.push(est);
            let outcome = self.switch_for(est, here);
            let switched = matches!(
                outcome,
                SwitchOutcome::Switched { .. } | SwitchOutcome::Relearned { .. }
            );
            self.tentative.take(&track, est, switched);
            self.reaction.tentative_taken += 1;
            out.taken.push(outcome);
            if !matches!(self.phase, Phase::Following) {
                break;
            }
        }
        out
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

    /// Odometry (paper step 12): position with covariance at time `t`, corrected
    /// by the observed drift. The first message starts the filter; later ones
    /// predict with the last command and update.
    pub fn on_odometry(
        &mut self,
        t: f64,
        position: Point,
        cov: Matrix3<f64>,
    ) -> Result<(), MissionError> {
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
            }
            Some(k) => {
                let dt = (t - self.last_t.unwrap_or(t)).max(0.0);
                if dt > 0.0 {
                    k.predict(dt, Some(self.last_cmd))
                        .map_err(|e| MissionError::OdometryCovariance(e.to_string()))?;
                }
                self.last_t = Some(t);
                let mut c = cov;
                if self.map.grid.dims == 2 {
                    c[(2, 2)] = c[(2, 2)].max(1e-9);
                }
                k.update_position(position, c)
                    .map_err(|e| MissionError::OdometryCovariance(e.to_string()))?;
            }
        }
        Ok(())
    }

    /// A new block route from the upper level: plan the lower level on it (steps
    /// 4-6) from the current estimate.
    pub fn on_route(&mut self, route: Vec<Block>) -> Result<(), MissionError> {
        if route.is_empty() {
            return Err(MissionError::BadRoute("empty".into()));
        }
        let bg = self.planner.blocks();
        if let Some(b) = route.iter().find(|b| !bg.contains(**b)) {
            return Err(MissionError::BadRoute(format!(
                "block {b:?} is not on the map"
            )));
        }
        if route.windows(2).any(|w| !w[0].is_adjacent(w[1])) {
            return Err(MissionError::BadRoute("blocks are not adjacent".into()));
        }
        if self.route.as_ref() == Some(&route) && self.planned_version > 0 {
            return Ok(());
        }
        self.route = Some(route);
        self.replan()
    }

    /// A new goal; refused like [`check_goal`].
    pub fn set_goal(&mut self, goal: Point) -> Result<(), MissionError> {
        check_goal(&self.map, &goal)?;
        self.goal = goal;
        // The route for the old goal no longer applies; wait for the new one.
        self.route = None;
        self.guidance.reset();
        self.phase = if self.kalman.is_some() {
            Phase::WaitingForRoute
        } else {
            Phase::WaitingForOdometry
        };
        Ok(())
    }

    /// When the planner runs on the chart with its narrow passages closed, rebuilds
    /// it on the chart itself (with every obstacle taken in so far) and returns true;
    /// false when the passages were open already.
    fn reopen_passages(&mut self) -> Result<bool, MissionError> {
        if !self.passages_closed && self.planner.new_passages_closed() == 0 {
            return Ok(false);
        }
        self.passages_closed = false;
        let params = self.planner.params().clone();
        let counts = self.planner.blocks().counts;
        let mut planner = HgqPlanner::new(self.map.clone(), &counts[..self.map.grid.dims], params)?;
        for o in &self.known {
            planner.add_obstacle(*o);
        }
        self.planner = planner;
        Ok(true)
    }

    /// The peer planners' path from the vehicle to the goal on the known map
    /// (A* afresh, or D* Lite's repaired search), followed; `false` when the goal
    /// cannot be reached.
    fn peer_plan(&mut self, start: Point) -> Result<bool, MissionError> {
        let world = self.planner.world();
        let grid = &world.grid;
        let (Some(sc), Some(gc)) = (grid.cell_of(&start), grid.cell_of(&self.goal)) else {
            return Err(MissionError::Setup("start or goal outside the map".into()));
        };
        let path = match self.cfg.planner {
            PeerPlanner::Astar | PeerPlanner::Hgq => crate::astar::astar(world, sc, gc),
            PeerPlanner::DstarLite => {
                let d = self.dstar.get_or_insert_with(|| {
                    crate::dstar_lite::DStarLite::new(world.clone(), sc, gc)
                });
                if d.goal() != gc {
                    *d = crate::dstar_lite::DStarLite::new(world.clone(), sc, gc);
                }
                d.move_start(sc);
                d.compute()
            }
        };
        let Some(path) = path else {
            return Ok(false);
        };
        self.peer_expanded += path.expanded as u64;
        let goal = self.goal;
        self.planner.follow_cells(goal, path.cells);
        Ok(true)
    }

    /// Cells expanded by the peer planners' searches so far (0 for HGQ).
    pub fn peer_expanded(&self) -> u64 {
        self.peer_expanded
    }

    fn replan(&mut self) -> Result<(), MissionError> {
        if self.cfg.planner != PeerPlanner::Hgq {
            let Some(k) = &self.kalman else {
                return Ok(());
            };
            if self.route.is_none() {
                return Ok(());
            }
            let start = free_start(self.planner.world(), &clamp_into(&self.map, &k.position()));
            if self.peer_plan(start)? {
                self.phase = Phase::Following;
                self.guidance.reset();
            } else {
                self.phase =
                    Phase::Unreachable("the goal cannot be reached on the known map".into());
            }
            self.path_version += 1;
            self.planned_version = self.path_version;
            return Ok(());
        }
        let (Some(k), Some(route)) = (&self.kalman, &self.route) else {
            return Ok(());
        };
        let start = free_start(self.planner.world(), &clamp_into(&self.map, &k.position()));
        match self.planner.plan_on_route(start, self.goal, route)? {
            PlanOutcome::Reachable { .. } => {
                self.phase = Phase::Following;
                self.guidance.reset();
                self.path_version += 1;
                self.planned_version = self.path_version;
            }
            PlanOutcome::Unreachable { .. } if self.reopen_passages()? => {
                return self.replan();
            }
            PlanOutcome::Unreachable { reason } => {
                self.phase = Phase::Unreachable(reason);
                self.path_version += 1;
            }
        }
        Ok(())
    }

    /// The upper level's obstacle list: those not yet known are new obstacles
    /// (steps 8-11) and may switch the followed path. An obstacle is known when
    /// one taken in before (confirmed or tentative) lies within the merge gate in
    /// the same cell; a tentative one there becomes certain. Returns what each new
    /// one did.
    pub fn on_obstacles(&mut self, obstacles: &[ObstacleEstimate]) -> Vec<SwitchOutcome> {
        let mut out = Vec::new();
        for o in obstacles {
            if !o.is_valid() {
                continue;
            }
            let known_cell = charted_cell(&self.map, &o.mean).is_some();
            self.tentative.confirm_near(&o.mean);
            let grid = &self.map.grid;
            let cell = grid.cell_of(&o.mean);
            let seen = self
                .known
                .iter()
                .any(|k| (k.mean - o.mean).norm() <= self.gate_m && grid.cell_of(&k.mean) == cell);
            if known_cell || seen {
                continue;
            }
            self.known.push(*o);
            let position = self
                .kalman
                .as_ref()
                .map(|k| clamp_into(&self.map, &k.position()));
            let Some(position) = position else {
                self.planner.add_obstacle(*o);
                continue;
            };
            out.push(self.switch_for(*o, position));
        }
        out
    }

    /// A new obstacle for a peer planner: mark its cells; when the map changed,
    /// A* replans from the vehicle (D* Lite repairs its search) and the new path is
    /// followed if it differs (counted as a switch).
    fn peer_switch(&mut self, o: ObstacleEstimate, position: Point) -> SwitchOutcome {
        let vc = self.planner.world().grid.cell_of(&position);
        let changed = self.planner.mark_obstacle(o, vc);
        self.followed_key = (u64::MAX, 0);
        if changed.is_empty() || !matches!(self.phase, Phase::Following) {
            return SwitchOutcome::Unaffected { deleted: 0 };
        }
        let start = free_start(self.planner.world(), &position);
        if let Some(d) = &mut self.dstar {
            // The move first, then the changed edges (D* Lite's km follows the move).
            if let Some(sc) = self.planner.world().grid.cell_of(&start) {
                d.move_start(sc);
            }
            let ch: Vec<(crate::world::Cell, bool)> = changed.iter().map(|c| (*c, true)).collect();
            d.set_obstacles(&ch);
        }
        let before = self.planner.current().map(|p| p.cells.clone());
        match self.peer_plan(start) {
            Ok(true) => {
                let after = self.planner.current().map(|p| p.cells.clone());
                let id = self.planner.current().map(|p| p.id).unwrap_or(0);
                self.path_version += 1;
                if after != before {
                    self.switches += 1;
                    self.guidance.reset();
                }
                SwitchOutcome::Switched {
                    from_id: id,
                    to_id: id,
                    relearned_added: false,
                    deleted: 0,
                }
            }
            Ok(false) | Err(_) => {
                let reason = "the goal cannot be reached on the known map".to_string();
                self.phase = Phase::Unreachable(reason.clone());
                self.path_version += 1;
                SwitchOutcome::Unreachable { reason, deleted: 0 }
            }
        }
    }

    /// Steps 8-11 for one new obstacle `o` (already in `known`) with the vehicle
    /// at `position`: switch, relearn or give up, and count it.
    fn switch_for(&mut self, o: ObstacleEstimate, position: Point) -> SwitchOutcome {
        if self.cfg.planner != PeerPlanner::Hgq {
            return self.peer_switch(o, position);
        }
        if !matches!(self.phase, Phase::Following) {
            self.planner.add_obstacle(o);
            return SwitchOutcome::Unaffected { deleted: 0 };
        }
        let outcome = self.planner.new_obstacle(o, position);
        match &outcome {
            SwitchOutcome::Unaffected { .. } => {}
            SwitchOutcome::Switched { .. } => {
                self.switches += 1;
                self.path_version += 1;
                self.guidance.reset();
            }
            SwitchOutcome::Relearned { .. } => {
                self.relearns += 1;
                self.switches += 1;
                self.path_version += 1;
                self.guidance.reset();
            }
            SwitchOutcome::Unreachable { reason, .. } => match self.reopen_passages() {
                Ok(true) => {
                    // Without the closed passages the goal may still be reachable.
                    if let Err(e) = self.replan() {
                        self.phase = Phase::Unreachable(format!("replanning failed: {e}"));
                    }
                    self.switches += 1;
                    self.relearns += 1;
                }
                Ok(false) => {
                    self.phase = Phase::Unreachable(reason.clone());
                    self.path_version += 1;
                }
                Err(e) => {
                    self.phase = Phase::Unreachable(format!("{reason}; reopening passages: {e}"));
                    self.path_version += 1;
                }
            },
        }
        // The known map changed: the followed line is remade.
        self.followed_key = (u64::MAX, 0);
        outcome
    }

    /// The current observer's step over `dt` s (before this tick's command).
    fn observe_current(&mut self, dt: f64) {
        let (Some(k), true) = (&self.kalman, dt > 0.0) else {
            return;
        };
        let lag = self.cfg.guidance.vehicle_lag_s;
        let a = if lag > 0.0 {
            1.0 - (-dt / lag).exp()
        } else {
            1.0
        };
        self.lagged_cmd += (self.last_cmd - self.lagged_cmd) * a;
        let tc = self.cfg.current_observer_s;
        if !(tc > 0.0 && tc.is_finite()) {
            self.current = Vector3::zeros();
            return;
        }
        let residual = k.velocity() - self.lagged_cmd;
        if !residual.iter().all(|v| v.is_finite()) {
            return;
        }
        self.current += (residual - self.current) * (1.0 - (-dt / tc).exp());
        if self.map.grid.dims == 2 {
            self.current.z = 0.0;
        }
        let n = self.current.norm();
        let top = self.cfg.max_current_mps.max(0.0);
        if n > top {
            self.current *= top / n;
        }
    }

    /// At the goal the vehicle holds station instead of drifting off with the
    /// current: a proportional pull toward the goal (`station_gain`, at most
    /// `station_max_speed`) with the current estimate fed forward; zero inside
    /// `station_deadband_m` when there is no current to hold against.
    fn station_keeping(&self, pos: &Point) -> Vector3<f64> {
        let mut e = self.goal - pos;
        if self.map.grid.dims == 2 {
            e.z = 0.0;
        }
        let mut v = if e.norm() <= self.cfg.station_deadband_m {
            Vector3::zeros()
        } else {
            e * self.cfg.station_gain
        };
        let n = v.norm();
        if n > self.cfg.station_max_speed {
            v *= self.cfg.station_max_speed / n;
        }
        v - self.current
    }

    /// Replans on the route from where the vehicle is when it has made no
    /// progress along the followed line (its length left from the vehicle's foot
    /// point) for `stall_timeout_s` while following: a path the guidance cannot
    /// make headway on, a stop the safety layer holds. A recovery, counted in
    /// [`ReactionStats::recoveries`]; a new path starts the watch again.
    fn watch_stall(&mut self, t: f64) {
        let timeout = self.cfg.stall_timeout_s;
        let pos = self.kalman.as_ref().map(|k| k.position());
        let (Phase::Following, Some(pos), true) = (&self.phase, pos, timeout > 0.0) else {
            self.stall_since = None;
            return;
        };
        let version = self.path_version;
        let ahead = line_ahead(self.followed_line(), &pos);
        let left: f64 = ahead.windows(2).skip(1).map(|w| (w[1] - w[0]).norm()).sum();
        match self.stall_since {
            Some((v, _)) if v != version => {
                self.stall_best = left;
                self.stall_since = Some((version, t));
            }
            Some(_) if left < self.stall_best - self.cfg.stall_progress_m => {
                self.stall_best = left;
                self.stall_since = Some((version, t));
            }
            Some((_, since)) if t - since >= timeout => {
                self.reaction.recoveries += 1;
                if let Err(e) = self.replan() {
                    self.phase = Phase::Unreachable(format!("recovery replan failed: {e}"));
                }
                self.stall_since = None;
            }
            Some(_) => {}
            None => {
                self.stall_best = left;
                self.stall_since = Some((version, t));
            }
        }
    }

    /// One control tick at time `t`: the velocity command in `map` along the
    /// followed path (line-of-sight guidance) while following, station keeping at
    /// the goal once reached, zero otherwise.
    pub fn tick(&mut self, t: f64) -> Tick {
        let dt = match self.last_tick {
            Some(l) if t > l => (t - l).min(1.0),
            _ => 0.0,
        };
        self.last_tick = Some(t);
        self.observe_current(dt);
        let mut velocity = Vector3::zeros();
        let mut safety = SafetyLimit::clear(self.cfg.safety.range_m);
        if let (Phase::Following, Some(pos)) =
            (&self.phase, self.kalman.as_ref().map(|k| k.position()))
        {
            if self.planner.current().is_some() {
                let line = self.followed_line().to_vec();
                let world = self.planner.world();
                let clearance = self.cfg.clearance_m();
                let cmd = if self.cfg.smooth_path {
                    // Never aim closer to a known obstacle than the clearance or, when
                    // the vehicle is already nearer than that, than it is now.
                    let here = segment_clearance(world, &pos, &pos, clearance);
                    let need = clearance.min(here - 0.02).max(0.0);
                    let clear = |a: &Point, b: &Point| segment_is_clear(world, a, b, need);
                    self.guidance.command_with(&line, pos, dt.max(1e-3), &clear)
                } else {
                    self.guidance.command(&line, pos, dt.max(1e-3))
                };
                if cmd.done || (pos - self.goal).norm() <= self.cfg.guidance.goal_tolerance_m {
                    self.phase = Phase::Reached;
                } else {
                    let mut scale = 1.0;
                    let prox = self.cfg.proximity_slowdown_m;
                    if self.cfg.smooth_path && prox > 0.0 {
                        let look = (cmd.target - pos).norm().max(1e-6);
                        let reach: Point = pos
                            + (cmd.target - pos) * (look.min(self.cfg.guidance.lookahead_m) / look);
                        let c = segment_clearance(
                            world,
                            &pos,
                            &reach,
                            self.cfg.vehicle_radius_m + prox,
                        );
                        scale = ((c - self.cfg.vehicle_radius_m) / prox).clamp(0.15, 1.0);
                    }
                    let mut ground = cmd.velocity * scale;
                    let ahead = line_ahead(&line, &pos);
                    let returns: Vec<Point> = self
                        .returns
                        .iter()
                        .filter(|r| t - r.t <= self.cfg.safety.return_memory_s)
                        .map(|r| r.point)
                        .collect();
                    let around = Surroundings {
                        world,
                        returns: &returns,
                        vehicle_radius_m: self.cfg.vehicle_radius_m,
                    };
                    let lag = self.cfg.guidance.vehicle_lag_s;
                    let lim =
                        crate::safety::limit(&around, &pos, &ground, &ahead, lag, &self.cfg.safety);
                    let n = ground.norm();
                    if n > lim.speed_limit_mps {
                        ground *= lim.speed_limit_mps / n;
                    }
                    match lim.zone {
                        Zone::Clear => {}
                        Zone::Slowdown => self.reaction.slowdown_ticks += 1,
                        Zone::Stop => self.reaction.stop_ticks += 1,
                    }
                    safety = lim;
                    velocity = ground - self.current;
                    let top = self.cfg.guidance.max_speed;
                    let n = velocity.norm();
                    if n > top {
                        velocity *= top / n;
                    }
                    let vz = velocity.z.abs();
                    let vmax = self.cfg.max_vertical_speed;
                    if self.map.grid.dims == 3 && vmax > 0.0 && vz > vmax {
                        velocity *= vmax / vz;
                    }
                }
            }
        }
        if let (Phase::Reached, Some(pos)) =
            (&self.phase, self.kalman.as_ref().map(|k| k.position()))
        {
            velocity = self.station_keeping(&pos);
        }
        self.last_cmd = velocity;
        if self.map.grid.dims == 2 {
            self.last_cmd.z = 0.0;
        }
        self.watch_stall(t);
        self.safety = safety;
        Tick {
            velocity,
            phase: self.phase.clone(),
            path_version: self.path_version,
            safety,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::smoothing::segment_box_distance;
    use crate::world::{Cell, Grid};
    use std::f64::consts::FRAC_PI_2;

    /// 12 x 12 m, 1 m cells, start (0.5, 0.5), goal (10.5, 10.5), a charted wall
    /// x = 6, y = 2..7.
    fn map() -> World {
        let mut w = World::new(
            Grid::cells2(12, 12),
            Point::new(0.5, 0.5, 0.0),
            Point::new(10.5, 10.5, 0.0),
        );
        for y in 2..8 {
            w.set_obstacle(Cell::new(6, y, 0), true);
        }
        w
    }

    fn upper(cfg: UpperConfig) -> BlockPlannerCore {
        BlockPlannerCore::new(map(), &[2, 2], HgqParams::default(), cfg).unwrap()
    }

    fn det(x: f64, y: f64) -> Detection {
        Detection {
            point: Point::new(x, y, 0.0),
            sigma: 0.05,
        }
    }

    /// Feeds `n` identical scans from the pose.
    fn scans(u: &mut BlockPlannerCore, pos: Point, yaw: f64, d: &[Detection], n: usize) {
        for _ in 0..n {
            let (_, err) = u.on_detections(&pos, yaw, 0.0, d);
            assert!(err.is_none());
        }
    }

    #[test]
    fn returns_from_a_charted_cell_are_not_reported_as_new_obstacles() {
        // The chart's wall x = 6, y = 2..7: returns from (6.5, 3.5) confirm a track
        // but are no news; a return from open water at (4.5, 3.5) is.
        let mut u = upper(UpperConfig {
            drift: DriftParams {
                enabled: false,
                ..DriftParams::default()
            },
            ..UpperConfig::default()
        });
        let pos = Point::new(2.5, 3.5, 0.0);
        let mut reported = Vec::new();
        for _ in 0..3 {
            let (c, err) = u.on_detections(&pos, 0.0, 0.0, &[det(4.0, 0.0), det(2.0, 0.0)]);
            assert!(err.is_none());
            reported.extend(c);
        }
        assert_eq!(reported.len(), 1, "{reported:?}");
        let obs = u.obstacles();
        assert_eq!(obs.len(), 1, "{obs:?}");
        assert!((obs[0].mean - Point::new(4.5, 3.5, 0.0)).norm() < 1e-9);
    }

    #[test]
    fn detections_in_base_link_land_in_map_for_a_rotated_vehicle() {
        let mut u = upper(UpperConfig::default());
        // Facing +y (yaw 90 deg): 2 m ahead and 1 m to the left is (-1, +2) in map.
        let pos = Point::new(3.5, 3.5, 0.0);
        scans(&mut u, pos, FRAC_PI_2, &[det(2.0, 1.0)], 3);
        let obs = u.obstacles();
        assert_eq!(obs.len(), 1, "{obs:?}");
        assert!((obs[0].mean - Point::new(2.5, 5.5, 0.0)).norm() < 1e-9);
        assert_eq!(obs[0].hits, 3);
        // Two scans are not enough to confirm (confirm_hits 3).
        let mut u = upper(UpperConfig::default());
        scans(&mut u, pos, FRAC_PI_2, &[det(2.0, 1.0)], 2);
        assert!(u.obstacles().is_empty());
        // Non-finite detections are skipped and reported, the rest used.
        let bad = Detection {
            point: Point::new(f64::NAN, 0.0, 0.0),
            sigma: 0.1,
        };
        let (_, err) = u.on_detections(&pos, FRAC_PI_2, 0.0, &[bad, det(2.0, 1.0)]);
        assert!(matches!(err, Some(MissionError::DetectionNotFinite(_))));
        assert_eq!(u.obstacles().len(), 1);
        // A non-finite pose is refused.
        let (c, err) = u.on_detections(&pos, f64::NAN, 0.0, &[det(1.0, 0.0)]);
        assert!(c.is_empty() && matches!(err, Some(MissionError::OdometryNotFinite(_))));
    }

    #[test]
    fn charted_obstacles_are_not_reported_as_new() {
        let mut u = upper(UpperConfig::default());
        // The wall cell (6, 4) seen from (3.5, 4.5) facing +x: 3 m ahead.
        scans(&mut u, Point::new(3.5, 4.5, 0.0), 0.0, &[det(3.0, 0.0)], 5);
        assert_eq!(u.belief().confirmed().len(), 1);
        assert!(u.obstacles().is_empty());
    }

    #[test]
    fn route_after_exploration_and_replans_on_goal_and_stats_not_on_noise() {
        let mut u = upper(UpperConfig {
            exploration_s: 5.0,
            ..Default::default()
        });
        assert_eq!(u.phase(0.0), UpperPhase::WaitingForPosition);
        assert!(u.update(0.0).unwrap().is_none());
        u.on_position(0.0, Point::new(0.5, 0.5, 0.0)).unwrap();
        assert!(
            matches!(u.phase(1.0), UpperPhase::Exploring { remaining_s } if (remaining_s - 4.0).abs() < 1e-9)
        );
        assert!(u.update(1.0).unwrap().is_none());
        let route = u
            .update(5.0)
            .unwrap()
            .expect("route after exploration")
            .clone();
        assert_eq!(route.blocks.first(), Some(&Block::new(0, 0, 0)));
        assert_eq!(route.blocks.last(), Some(&Block::new(1, 1, 0)));
        assert_eq!(u.phase(5.0), UpperPhase::Routed);
        assert_eq!(u.routes_planned(), 1);
        // Nothing changed: no replan.
        assert!(u.update(6.0).unwrap().is_none());
        // Noise: one tentative detection (unconfirmed) changes no statistics.
        scans(&mut u, Point::new(0.5, 0.5, 0.0), 0.0, &[det(2.0, 8.0)], 1);
        assert!(u.update(7.0).unwrap().is_none());
        assert_eq!(u.routes_planned(), 1);
        // A new goal: replanned.
        u.set_goal(Point::new(10.5, 1.5, 0.0)).unwrap();
        let r = u
            .update(8.0)
            .unwrap()
            .expect("replanned on a new goal")
            .clone();
        assert_eq!(r.blocks.last(), Some(&Block::new(1, 0, 0)));
        assert_eq!(u.routes_planned(), 2);
        // A cluster of confirmed obstacles in block (0, 1) changes its reward past the
        // threshold: replanned.
        let dets: Vec<Detection> = (0..4)
            .flat_map(|i| (0..3).map(move |j| det(1.0 + i as f64, 6.0 + j as f64)))
            .collect();
        scans(&mut u, Point::new(0.5, 0.5, 0.0), 0.0, &dets, 3);
        assert!(u.obstacles().len() >= 10);
        assert!(u.update(9.0).unwrap().is_some());
        assert_eq!(u.routes_planned(), 3);
    }

    #[test]
    fn bad_goals_are_refused_and_the_old_goal_kept() {
        let mut u = upper(UpperConfig::default());
        let old = u.goal();
        assert!(matches!(
            u.set_goal(Point::new(f64::NAN, 1.0, 0.0)),
            Err(MissionError::GoalNotFinite(_))
        ));
        assert!(matches!(
            u.set_goal(Point::new(13.0, 1.0, 0.0)),
            Err(MissionError::GoalOutsideMap { .. })
        ));
        assert!(matches!(
            u.set_goal(Point::new(6.5, 3.5, 0.0)),
            Err(MissionError::GoalInObstacle(_))
        ));
        assert_eq!(u.goal(), old);
        let mut s = selector();
        assert!(s.set_goal(Point::new(6.5, 3.5, 0.0)).is_err());
        assert_eq!(s.goal(), old);
    }

    fn selector() -> PathSelectorCore {
        PathSelectorCore::new(
            map(),
            &[2, 2],
            HgqParams::default(),
            SelectorConfig::default(),
        )
        .unwrap()
    }

    fn route() -> Vec<Block> {
        vec![
            Block::new(0, 0, 0),
            Block::new(0, 1, 0),
            Block::new(1, 1, 0),
        ]
    }

    const COV: f64 = 1e-4;

    /// Drives a kinematic vehicle (velocity = command) for up to `steps` ticks of
    /// 0.1 s; returns the last tick and the positions.
    fn drive(s: &mut PathSelectorCore, p: &mut Point, t: &mut f64, steps: usize) -> Tick {
        let mut last = s.tick(*t);
        for _ in 0..steps {
            *p += last.velocity * 0.1;
            *t += 0.1;
            s.on_odometry(*t, *p, Matrix3::identity() * COV).unwrap();
            last = s.tick(*t);
            if last.phase != Phase::Following {
                break;
            }
        }
        last
    }

    #[test]
    fn waits_for_odometry_then_route_then_follows_to_the_goal() {
        let mut s = selector();
        let tick = s.tick(0.0);
        assert_eq!(tick.phase, Phase::WaitingForOdometry);
        assert_eq!(tick.velocity, Vector3::zeros());
        // A route before odometry is kept but not planned on.
        s.on_route(route()).unwrap();
        assert_eq!(s.path_version(), 0);
        let mut p = Point::new(0.5, 0.5, 0.0);
        s.on_odometry(0.0, p, Matrix3::identity() * COV).unwrap();
        assert_eq!(s.phase(), &Phase::WaitingForRoute);
        s.on_route(route()).unwrap();
        assert_eq!(s.phase(), &Phase::Following);
        assert_eq!(s.path_version(), 1);
        let path = s.current_path().unwrap();
        assert_eq!(path.first(), Some(&Point::new(0.5, 0.5, 0.0)));
        assert_eq!(path.last(), Some(&Point::new(10.5, 10.5, 0.0)));
        // The followed line is the path string-pulled: fewer points, same ends,
        // every segment clear of the wall by the clearance.
        let line = s.followed_line().to_vec();
        assert!(line.len() < path.len());
        assert_eq!(
            (line[0], line[line.len() - 1]),
            (path[0], path[path.len() - 1])
        );
        for w in line.windows(2) {
            assert!(segment_is_clear(s.planner().world(), &w[0], &w[1], 0.5));
        }
        // The same route again changes nothing.
        s.on_route(route()).unwrap();
        assert_eq!(s.path_version(), 1);
        let mut t = 0.0;
        let mut min_clear = f64::INFINITY;
        let mut last = s.tick(t);
        for _ in 0..600 {
            assert!(last.velocity.norm() <= 1.0 + 1e-9);
            p += last.velocity * 0.1;
            t += 0.1;
            min_clear = min_clear.min(segment_clearance(&map(), &p, &p, 5.0));
            s.on_odometry(t, p, Matrix3::identity() * COV).unwrap();
            last = s.tick(t);
            if last.phase == Phase::Reached {
                break;
            }
        }
        assert_eq!(last.phase, Phase::Reached, "at {p:?}");
        assert!((p - Point::new(10.5, 10.5, 0.0)).norm() <= 0.5 + 1e-9);
        assert!(min_clear >= 0.45, "clearance {min_clear}");
        // Reached stays reached and holds station: the command pulls toward the goal
        // (no current in this test), and within the deadband it is zero.
        let goal = Point::new(10.5, 10.5, 0.0);
        let hold = s.tick(t + 0.1);
        assert_eq!(hold.phase, Phase::Reached);
        assert!(hold.velocity.norm() <= 0.3 + 1e-9);
        if (goal - p).norm() > 0.1 {
            assert!(hold.velocity.dot(&(goal - p)) > 0.0, "{:?}", hold.velocity);
        }
        let mut q = p;
        for k in 0..200 {
            q += s.tick(t + 0.2 + 0.1 * k as f64).velocity * 0.1;
            s.on_odometry(t + 0.2 + 0.1 * k as f64, q, Matrix3::identity() * COV)
                .unwrap();
        }
        assert!((q - goal).norm() <= 0.2, "held at {q:?}");
        assert_eq!(s.phase(), &Phase::Reached);
        assert!(t < 40.0, "took {t} s");
    }

    /// The point `d` m ahead of `from` on the followed (string-pulled) line, within
    /// `block_radius_m` of the path's samples, so it blocks the path.
    fn ahead_on(s: &mut PathSelectorCore, from: &Point, d: f64) -> Point {
        let line = crate::safety::line_ahead(s.followed_line(), from);
        let mut left = d;
        let mut q = *line.last().unwrap();
        for w in line.windows(2).skip(1) {
            let l = (w[1] - w[0]).norm();
            if l >= left {
                q = w[0] + (w[1] - w[0]) * (left / l);
                break;
            }
            left -= l;
        }
        let path = s.current_path().unwrap();
        let near = path
            .iter()
            .map(|a| (a - q).norm())
            .fold(f64::INFINITY, f64::min);
        assert!(near <= 1.0, "{q:?} is {near} m from the path's samples");
        q
    }

    /// Starts `s` at the map's start on `route()` and drives it `ticks` control
    /// ticks along its path; returns the position and time reached.
    fn following(s: &mut PathSelectorCore, ticks: usize) -> (Point, f64) {
        let mut p = Point::new(0.5, 0.5, 0.0);
        let mut t = 0.0;
        s.on_odometry(t, p, Matrix3::identity() * COV).unwrap();
        s.on_route(route()).unwrap();
        drive(s, &mut p, &mut t, ticks);
        (p, t)
    }

    /// A selector that follows the path's samples themselves (no string-pulling),
    /// so "on the followed line" and "on the path" are the same in these tests.
    fn raw_selector(cfg: SelectorConfig) -> PathSelectorCore {
        let cfg = SelectorConfig {
            smooth_path: false,
            ..cfg
        };
        PathSelectorCore::new(map(), &[2, 2], HgqParams::default(), cfg).unwrap()
    }

    #[test]
    fn an_obstacle_seen_close_ahead_is_taken_in_before_confirmation_and_avoided() {
        let mut s = raw_selector(SelectorConfig::default());
        let (p, t) = following(&mut s, 30);
        let o = ahead_on(&mut s, &p, 2.5);
        let cell = s.planner().world().grid.cell_of(&o).unwrap();
        let ret = |p: &Point| [det(o.x - p.x, o.y - p.y)];
        let version = s.path_version();
        // First sight: not taken yet (min_hits 2), but the safety layer sees it.
        let first = s.on_scan(t, &p, 0.0, 0.0, &ret(&p));
        assert!(first.taken.is_empty());
        let tick = s.tick(t + 0.01);
        assert!(tick.safety.free_path_m < 2.5, "{:?}", tick.safety);
        // Second sight: a tentative obstacle, the path switches away from it.
        let second = s.on_scan(t + 0.2, &p, 0.0, 0.0, &ret(&p));
        assert_eq!(second.taken.len(), 1, "{second:?}");
        assert!(s.path_version() > version);
        assert!(s.switches() >= 1);
        assert!(s.planner().world().is_obstacle(cell));
        let new_line = s.followed_line().to_vec();
        for w in new_line.windows(2) {
            assert!(segment_box_distance(s.planner().world(), cell, &w[0], &w[1]) >= 0.45);
        }
        assert_eq!(s.reaction().tentative_taken, 1);
        // Seen again: confirmed by its own hits, never dropped.
        s.on_scan(t + 0.4, &p, 0.0, 0.0, &ret(&p));
        for k in 0..6 {
            let out = s.on_scan(t + 0.6 + 0.2 * k as f64, &p, 0.0, 0.0, &[]);
            assert_eq!(out.dropped, 0);
        }
        assert!(s.planner().world().is_obstacle(cell));
    }

    #[test]
    fn a_false_alarm_is_dropped_and_the_better_path_taken_back() {
        let mut s = raw_selector(SelectorConfig::default());
        let (mut p, mut t) = following(&mut s, 30);
        let o = ahead_on(&mut s, &p, 3.0);
        let cell = s.planner().world().grid.cell_of(&o).unwrap();
        let r = [det(o.x - p.x, o.y - p.y)];
        s.on_scan(t, &p, 0.0, 0.0, &r);
        let taken = s.on_scan(t + 0.2, &p, 0.0, 0.0, &r);
        assert_eq!(taken.taken.len(), 1);
        assert!(s.planner().world().is_obstacle(cell));
        let switched = s.path_version();
        // Not seen again for three scans: dropped, the cell is free, and the
        // lower level replans (the false alarm cost one switch).
        let mut dropped = 0;
        let mut replanned = false;
        for k in 0..4 {
            let out = s.on_scan(t + 0.4 + 0.2 * k as f64, &p, 0.0, 0.0, &[]);
            dropped += out.dropped;
            replanned |= out.replanned;
        }
        assert_eq!(dropped, 1);
        assert!(replanned);
        assert!(!s.planner().world().is_obstacle(cell));
        assert!(s.path_version() > switched);
        assert_eq!(s.reaction().false_alarm_switches, 1);
        assert!(s.known_obstacles().is_empty());
        // And the mission goes on to the goal.
        let last = drive(&mut s, &mut p, &mut t, 600);
        assert_eq!(last.phase, Phase::Reached, "at {p:?}");
    }

    #[test]
    fn the_safety_layer_stops_the_vehicle_short_of_a_return_on_its_way() {
        // Tentative obstacles off: only the safety layer acts on the return. The
        // test vehicle follows the command at once, so no current is fed forward.
        let cfg = SelectorConfig {
            current_observer_s: 0.0,
            tentative: TentativeParams {
                enabled: false,
                ..TentativeParams::default()
            },
            ..SelectorConfig::default()
        };
        let mut s = raw_selector(cfg);
        let (mut p, mut t) = following(&mut s, 20);
        let o = ahead_on(&mut s, &p, 2.0);
        // The return is seen in every scan; the vehicle (velocity = command) must
        // never bring its disc within the stop margin of the return's disc.
        let mut nearest = f64::INFINITY;
        let mut stopped = false;
        for k in 0..100 {
            if k % 2 == 0 {
                s.on_scan(t, &p, 0.0, 0.0, &[det(o.x - p.x, o.y - p.y)]);
            }
            let tick = s.tick(t);
            stopped |= tick.safety.zone == crate::safety::Zone::Stop;
            p += tick.velocity * 0.1;
            t += 0.1;
            s.on_odometry(t, p, Matrix3::identity() * COV).unwrap();
            nearest = nearest.min((p - o).norm());
        }
        assert!(stopped);
        assert!(
            nearest >= 0.3 + 0.5 + 0.1,
            "came within {nearest} m of the return"
        );
        assert!(s.reaction().stop_ticks > 0);
    }

    #[test]
    fn a_new_obstacle_on_the_path_switches_it() {
        let mut s = selector();
        let mut p = Point::new(0.5, 0.5, 0.0);
        let mut t = 0.0;
        s.on_odometry(t, p, Matrix3::identity() * COV).unwrap();
        s.on_route(route()).unwrap();
        drive(&mut s, &mut p, &mut t, 10);
        let v0 = s.path_version();
        // An obstacle on a sample 3 samples ahead of the vehicle.
        let path = s.current_path().unwrap();
        let k = path
            .iter()
            .position(|q| (q - p).norm() > 2.5)
            .expect("a sample ahead");
        let o = ObstacleEstimate::exact(path[k]);
        let out = s.on_obstacles(&[o]);
        assert_eq!(out.len(), 1);
        assert!(
            matches!(
                out[0],
                SwitchOutcome::Switched { .. } | SwitchOutcome::Relearned { .. }
            ),
            "{out:?}"
        );
        assert!(s.path_version() > v0);
        assert_eq!(s.switches(), 1);
        let cell = s.planner().world().grid.cell_of(&path[k]).unwrap();
        let new_path = s.current_path().unwrap();
        assert!(new_path
            .iter()
            .all(|q| s.planner().world().grid.cell_of(q) != Some(cell)));
        // The same obstacle again (within the merge gate) is no news.
        let again = ObstacleEstimate::exact(path[k] + Vector3::new(0.2, 0.0, 0.0));
        assert!(s.on_obstacles(&[again]).is_empty());
        assert_eq!(s.known_obstacles().len(), 1);
        // The vehicle still gets there.
        let last = drive(&mut s, &mut p, &mut t, 600);
        assert_eq!(last.phase, Phase::Reached);
    }

    #[test]
    fn drifted_odometry_is_corrected_by_returns_of_the_charted_wall() {
        // The odometry reads 0.3 m east and 0.2 m north of the truth. Returns of the
        // charted wall (x = 6, y = 2..7: cell centres (6.5, y + 0.5)) seen from the
        // true pose bring both levels' positions back onto the truth.
        let drift = Point::new(0.3, 0.2, 0.0);
        let truth = Point::new(3.5, 4.5, 0.0);
        let odom = truth + drift;
        let returns: Vec<Detection> = (2..8)
            .map(|y| det(6.5 - truth.x, y as f64 + 0.5 - truth.y))
            .collect();
        let mut s = selector();
        let mut u = upper(UpperConfig::default());
        s.on_odometry(0.0, odom, Matrix3::identity() * COV).unwrap();
        for k in 1..=60 {
            assert_eq!(
                s.on_scan(k as f64 * 0.2, &odom, 0.0, 0.0, &returns)
                    .drift_matched,
                6
            );
            let _ = u.on_detections(&odom, 0.0, 0.0, &returns);
            s.on_odometry(k as f64 * 0.05, odom, Matrix3::identity() * COV)
                .unwrap();
        }
        assert!(
            (s.drift().bias() - drift).norm() < 0.02,
            "{:?}",
            s.drift().bias()
        );
        assert!(
            (u.drift().bias() - drift).norm() < 0.02,
            "{:?}",
            u.drift().bias()
        );
        let (est, _, _) = s.estimate().unwrap();
        assert!((est - truth).norm() < 0.05, "estimate {est:?}");
        // Off: the estimate stays on the drifted odometry.
        let mut off = PathSelectorCore::new(
            map(),
            &[2, 2],
            HgqParams::default(),
            SelectorConfig {
                drift: DriftParams {
                    enabled: false,
                    ..Default::default()
                },
                ..Default::default()
            },
        )
        .unwrap();
        off.on_odometry(0.0, odom, Matrix3::identity() * COV)
            .unwrap();
        assert_eq!(off.on_scan(0.0, &odom, 0.0, 0.0, &returns).drift_matched, 0);
        let (est, _, _) = off.estimate().unwrap();
        assert!((est - odom).norm() < 1e-9);
    }

    #[test]
    fn nan_odometry_is_refused_without_poisoning_the_filter() {
        let mut s = selector();
        let p = Point::new(0.5, 0.5, 0.0);
        assert!(matches!(
            s.on_odometry(0.0, Point::new(f64::NAN, 0.0, 0.0), Matrix3::identity()),
            Err(MissionError::OdometryNotFinite(_))
        ));
        assert!(s.estimate().is_none());
        s.on_odometry(0.0, p, Matrix3::identity() * COV).unwrap();
        let before = s.estimate().unwrap();
        assert!(s
            .on_odometry(0.1, p, Matrix3::identity() * f64::NAN)
            .is_err());
        assert!(s
            .on_odometry(f64::NAN, p, Matrix3::identity() * COV)
            .is_err());
        let after = s.estimate().unwrap();
        assert!(after.0.iter().all(|v| v.is_finite()));
        assert!((after.0 - before.0).norm() < 1e-6);
        s.on_odometry(0.2, p, Matrix3::identity() * COV).unwrap();
        assert!(s.estimate().unwrap().0.iter().all(|v| v.is_finite()));
    }

    #[test]
    fn bad_routes_are_refused() {
        let mut s = selector();
        s.on_odometry(0.0, Point::new(0.5, 0.5, 0.0), Matrix3::identity() * COV)
            .unwrap();
        assert!(matches!(s.on_route(vec![]), Err(MissionError::BadRoute(_))));
        assert!(matches!(
            s.on_route(vec![Block::new(0, 0, 0), Block::new(0, 2, 0)]),
            Err(MissionError::BadRoute(_))
        ));
        assert!(matches!(
            s.on_route(vec![Block::new(0, 0, 0), Block::new(1, 1, 0)]),
            Err(MissionError::BadRoute(_))
        ));
        assert_eq!(s.phase(), &Phase::WaitingForRoute);
        assert_eq!(s.path_version(), 0);
    }

    #[test]
    fn body_command_compensates_the_yaw_rate() {
        let v = Vector3::new(1.0, 0.0, 0.0);
        // Not turning: a plain rotation into the body frame.
        let u = velocity_to_body(FRAC_PI_2, 0.0, 1.0, &v);
        assert!((u - Vector3::new(0.0, -1.0, 0.0)).norm() < 1e-12);
        // Turning left at 0.5 rad/s with a 1 s lag: aim right of the wanted
        // velocity, at the same speed.
        let u = velocity_to_body(0.0, 0.5, 1.0, &v);
        assert!(u.y < -0.3 && (u.norm() - 1.0).abs() < 1e-12, "{u:?}");
    }
}
