//! What each planner's subscribed messages become in its core: the conversion
//! ([`crate::convert`]) and the core call, one function per topic. The planner
//! binaries call these and only log and publish what they return, so the tests
//! that drive a core through them run exactly the node's input path.

use hgq_core::drift::DriftParams;
use hgq_core::look::LookMode;
use hgq_core::mission::held::{HeldRefusal, HeldUse};
use hgq_core::mission::navigate;
use hgq_core::mission::{
    body_command, BlockPlannerCore, MissionError, NavFailure, Navigation, PathSelectorCore,
    RouteUse, ScanOutcome, SelectorConfig, Tick,
};
use hgq_core::planner::SwitchOutcome;
use hgq_core::upper::{route_from_points, RouteError};
use hgq_core::world::{Point, World};
use hgq_msgs::builtin_interfaces::Duration;
use hgq_msgs::geometry_msgs::{PoseStamped, Twist};
use hgq_msgs::nav2_msgs::{NavigateToPoseFeedback, NavigateToPoseGoal, NavigateToPoseResult};
use hgq_msgs::nav_msgs::{GetPlanRequest, Odometry, Path};
use hgq_msgs::sensor_msgs::PointCloud2;

use crate::convert::{self, ConvertError, OdomState};
use crate::frames::Frames;
use crate::limits::{self, Limits};
use crate::pose_buffer::PoseBuffer;

/// Why an input message was not used.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum InputError {
    /// The message could not be read.
    #[error(transparent)]
    Message(#[from] ConvertError),
    /// The block route's points are not a block route.
    #[error(transparent)]
    Route(#[from] RouteError),
    /// The core refused it.
    #[error(transparent)]
    Core(#[from] MissionError),
    /// A sensor message came before any odometry to place it with.
    #[error("no odometry yet")]
    NoPose,
    /// The held obstacles were malformed.
    #[error(transparent)]
    Held(#[from] HeldRefusal),
}

impl InputError {
    /// A short, stable key per cause, for [`crate::ErrorLatch`].
    pub fn key(&self) -> &'static str {
        match self {
            InputError::Message(e) => e.key(),
            InputError::Route(_) => "route",
            InputError::Core(_) => "values",
            InputError::NoPose => "before_odometry",
            InputError::Held(_) => "held",
        }
    }
}

/// A core that holds a goal and takes one from `hgq/goal`.
pub trait GoalCore {
    /// What taking a goal gives back.
    type Taken;
    /// The chart goals are checked against.
    fn goal_map(&self) -> &World;
    /// The goal held.
    fn held_goal(&self) -> Point;
    /// Takes `g` (already in the map).
    fn take_goal(&mut self, g: Point) -> Result<Self::Taken, MissionError>;
}

impl GoalCore for PathSelectorCore {
    /// What became of the block route.
    type Taken = RouteUse;
    fn goal_map(&self) -> &World {
        self.map()
    }
    fn held_goal(&self) -> Point {
        self.goal()
    }
    fn take_goal(&mut self, g: Point) -> Result<RouteUse, MissionError> {
        self.set_goal(g)
    }
}

impl GoalCore for BlockPlannerCore {
    /// The goal taken.
    type Taken = Point;
    fn goal_map(&self) -> &World {
        self.map()
    }
    fn held_goal(&self) -> Point {
        self.goal()
    }
    fn take_goal(&mut self, g: Point) -> Result<Point, MissionError> {
        self.set_goal(g)?;
        Ok(g)
    }
}

/// `hgq/goal` (the goal the other planner took, latched): like a goal on
/// `/goal_pose`, but `Ok(None)` when it is the goal held already.
pub fn taken_goal<C: GoalCore>(
    core: &mut C,
    m: &PoseStamped,
    frames: &Frames,
) -> Result<Option<C::Taken>, InputError> {
    let g = frames.to_chart(&convert::pose_position(m)?);
    let g =
        hgq_core::mission::goal_in_map(core.goal_map(), frames.core_frame(&m.header.frame_id), g)?;
    if g == core.held_goal() {
        return Ok(None);
    }
    Ok(Some(core.take_goal(g)?))
}

/// path_selector's inputs ([`PathSelectorCore`]).
pub mod selector {
    use super::*;

    /// path_selector's follower parameters, by node parameter name, as the core's
    /// [`SelectorConfig`], range-checked ([`SelectorConfig::validate`]). `f` and `b`
    /// read a number and a switch; `Ok(None)` keeps the core's default. One mapping
    /// for the node and for `hgq replay`.
    pub fn config(
        f: impl Fn(&str) -> Result<Option<f64>, String>,
        b: impl Fn(&str) -> Result<Option<bool>, String>,
    ) -> Result<SelectorConfig, String> {
        let mut c = SelectorConfig::default();
        let num = |v: &mut f64, name: &str| -> Result<(), String> {
            if let Some(x) = f(name)? {
                *v = x;
            }
            Ok(())
        };
        num(&mut c.guidance.max_speed, "max_speed")?;
        num(&mut c.guidance.lookahead_m, "lookahead_m")?;
        num(&mut c.guidance.goal_tolerance_m, "goal_tolerance_m")?;
        num(&mut c.heading_gain, "heading_gain")?;
        num(&mut c.max_yaw_rate, "max_yaw_rate")?;
        num(&mut c.vehicle_radius_m, "vehicle_radius_m")?;
        num(&mut c.clearance_margin_m, "clearance_margin_m")?;
        num(&mut c.desired_clearance_m, "desired_clearance_m")?;
        num(&mut c.arrival_push_m, "arrival_push_m")?;
        num(&mut c.aim_heading_mps, "aim_heading_mps")?;
        num(&mut c.guidance.cross_track_gain, "cross_track_gain")?;
        num(&mut c.guidance.cross_track_damping, "cross_track_damping")?;
        num(&mut c.safety.reaction_s, "safety_reaction_s")?;
        num(&mut c.safety.deceleration_mps2, "safety_deceleration_mps2")?;
        num(&mut c.safety.stop_margin_m, "safety_stop_margin_m")?;
        num(&mut c.safety.return_radius_m, "safety_return_radius_m")?;
        num(&mut c.safety.guard_margin_m, "safety_guard_margin_m")?;
        num(&mut c.tentative.range_m, "tentative_range_m")?;
        let switch = |v: &mut bool, name: &str| -> Result<(), String> {
            if let Some(x) = b(name)? {
                *v = x;
            }
            Ok(())
        };
        c.drift = DriftParams::default();
        switch(&mut c.drift.enabled, "chart_drift")?;
        switch(&mut c.confirmed_landmarks, "confirmed_landmarks")?;
        switch(&mut c.safety.enabled, "safety")?;
        switch(&mut c.safety.lag_guard, "safety_lag_guard")?;
        switch(&mut c.tentative.enabled, "tentative_obstacles")?;
        let mut look = c.look.mode != LookMode::Off;
        switch(&mut look, "landmark_look")?;
        if !look {
            c.look.mode = LookMode::Off;
        }
        c.validate().map_err(|e| format!("parameter {e}"))?;
        Ok(c)
    }

    /// The `/auv/cmd_vel` of a control tick: `body_command` from the tick's
    /// velocity and look with the vehicle's yaw and yaw rate (zero before any
    /// odometry) while the phase commands motion, else zero.
    pub fn command(tick: &Tick, odom: Option<OdomState>, cfg: &SelectorConfig) -> Twist {
        let (yaw, yaw_rate) = odom.map(|o| (o.yaw, o.yaw_rate)).unwrap_or((0.0, 0.0));
        // Following: along the path; reached: station keeping at the goal.
        if tick.phase.commands_motion() {
            let c = body_command(&tick.velocity, &tick.look, yaw, yaw_rate, cfg);
            convert::twist(&c.linear, c.yaw_rate)
        } else {
            convert::twist(&nalgebra::Vector3::zeros(), 0.0)
        }
    }

    /// `/auv/odom` at node time `t`: the pose to keep (for placing scans) and what
    /// became of a block route waiting for a position.
    pub fn odometry(
        core: &mut PathSelectorCore,
        t: f64,
        m: &Odometry,
        frames: &Frames,
    ) -> Result<(OdomState, RouteUse), InputError> {
        let mut s = convert::odometry_from_msg(m)?;
        s.position = frames.to_chart(&s.position);
        let used = core.on_odometry(t, s.position, s.position_cov)?;
        Ok((s, used))
    }

    /// `/sonar/detections` at node time `t`, carried into the base frame
    /// (`frames`) and placed with the pose at the scan's stamp from `poses`.
    pub fn scan(
        core: &mut PathSelectorCore,
        t: f64,
        m: &PointCloud2,
        poses: &PoseBuffer,
        frames: &Frames,
    ) -> Result<ScanOutcome, InputError> {
        let dets = convert::sonar_scan(m, frames)?;
        let pose = poses
            .at_stamp(m.header.stamp.as_secs_f64())
            .ok_or(InputError::NoPose)?;
        let var = pose.position_var(core.planner().world().grid.dims);
        Ok(core.on_scan(t, &pose.position, pose.yaw, var, &dets))
    }

    /// The largest `/hgq/block_route` the core can use: one pose per block.
    pub fn route_limits(core: &PathSelectorCore) -> Limits {
        limits::route(core.planner().blocks().len())
    }

    /// The largest `/hgq/obstacles` on the core's map ([`limits::obstacles`]).
    pub fn obstacle_limits(core: &PathSelectorCore) -> Limits {
        limits::obstacles(core.planner().world().grid.len())
    }

    /// `/hgq/block_route`: block centres back to blocks, then to the core.
    pub fn route(
        core: &mut PathSelectorCore,
        m: &Path,
        frames: &Frames,
    ) -> Result<RouteUse, InputError> {
        let pts: Vec<Point> = convert::path_points(m)?
            .iter()
            .map(|p| frames.to_chart(p))
            .collect();
        let route = route_from_points(core.planner().blocks(), &pts)?;
        Ok(core.on_route(route)?)
    }

    /// `/hgq/obstacles`: what each new obstacle did, and how many entries were
    /// skipped as unusable (non-finite, negative sigma).
    pub fn obstacles(
        core: &mut PathSelectorCore,
        m: &PointCloud2,
        frames: &Frames,
    ) -> Result<(Vec<SwitchOutcome>, usize), InputError> {
        convert::check_points(
            m,
            limits::obstacle_points(core.planner().world().grid.len()),
        )?;
        let (mut obstacles, dropped) = convert::cloud_to_obstacles(m)?;
        for o in &mut obstacles {
            o.mean = frames.to_chart(&o.mean);
        }
        Ok((core.on_obstacles(&obstacles), dropped))
    }

    /// `/goal_pose`: `Err` when the goal is refused (the old one is kept).
    pub fn goal(
        core: &mut PathSelectorCore,
        m: &PoseStamped,
        frames: &Frames,
    ) -> Result<RouteUse, InputError> {
        let g = frames.to_chart(&convert::pose_position(m)?);
        Ok(core.set_goal_pose(frames.core_frame(&m.header.frame_id), g)?)
    }

    /// `hgq/goal`: block_planner's latched goal after a restart, or as recorded
    /// for a replay ([`super::taken_goal`]; what the route became).
    pub use super::taken_goal;

    /// A `navigate_to_pose` goal at node time `t` ([`Navigation::start`]); a pose
    /// that is not a number is refused like a goal outside the map.
    pub fn navigate(
        core: &mut PathSelectorCore,
        t: f64,
        m: &NavigateToPoseGoal,
        frames: &Frames,
    ) -> Result<Navigation, NavFailure> {
        let g = convert::pose_position(&m.pose).map_err(|e| NavFailure {
            code: navigate::code::GOAL_OUTSIDE_MAP,
            message: format!("goal pose: {e}"),
        })?;
        let g = frames.to_chart(&g);
        Navigation::start(core, frames.core_frame(&m.pose.header.frame_id), g, t)
    }

    /// The feedback message of `nav` at node time `t`, with the vehicle's pose
    /// (`pose`, stamped with `header`).
    pub fn feedback(
        nav: &Navigation,
        core: &mut PathSelectorCore,
        t: f64,
        pose: PoseStamped,
    ) -> NavigateToPoseFeedback {
        let f = nav.feedback(core, t);
        NavigateToPoseFeedback {
            current_pose: pose,
            navigation_time: Duration::from_secs_f64(f.navigation_time_s),
            estimated_time_remaining: Duration::from_secs_f64(f.estimated_time_remaining_s),
            number_of_recoveries: f.recoveries.min(i16::MAX as u64) as i16,
            distance_remaining: f.distance_remaining_m as f32,
        }
    }

    /// The result message of a navigation that ended (`None` = succeeded).
    pub fn result(failure: Option<&NavFailure>) -> NavigateToPoseResult {
        match failure {
            None => NavigateToPoseResult {
                error_code: navigate::code::NONE,
                error_msg: String::new(),
            },
            Some(f) => NavigateToPoseResult {
                error_code: f.code,
                error_msg: f.message.clone(),
            },
        }
    }

    /// `hgq/get_plan`: the best HGQ path from the request's start (the vehicle's
    /// estimate when the start's frame is empty) to its goal, on the current chart
    /// and belief ([`PathSelectorCore::preview_plan`]). `Err` names why there is no
    /// plan; the service then answers an empty one.
    pub fn get_plan(
        core: &PathSelectorCore,
        m: &GetPlanRequest,
        frames: &Frames,
    ) -> Result<Vec<Point>, InputError> {
        let goal = frames.to_chart(&convert::pose_position(&m.goal)?);
        let start = if m.start.header.frame_id.is_empty() {
            None
        } else {
            if m.start.header.frame_id != m.goal.header.frame_id {
                return Err(InputError::Core(MissionError::StartRefused(format!(
                    "start frame {:?} is not the goal's frame {:?}",
                    m.start.header.frame_id, m.goal.header.frame_id
                ))));
            }
            Some(frames.to_chart(&convert::pose_position(&m.start)?))
        };
        let plan = core.preview_plan(frames.core_frame(&m.goal.header.frame_id), start, goal)?;
        Ok(frames.to_global_all(&plan))
    }
}

/// block_planner's inputs ([`BlockPlannerCore`]).
pub mod block_planner {
    use super::*;

    /// `/auv/odom` at node time `t`: the pose to keep.
    pub fn odometry(
        core: &mut BlockPlannerCore,
        t: f64,
        m: &Odometry,
        frames: &Frames,
    ) -> Result<OdomState, InputError> {
        let mut s = convert::odometry_from_msg(m)?;
        s.position = frames.to_chart(&s.position);
        core.on_position(t, s.position)?;
        Ok(s)
    }

    /// `/sonar/detections`, carried into the base frame (`frames`) and placed with
    /// the pose at the scan's stamp: the ids of the new obstacles it confirmed,
    /// and the first detection skipped as unusable.
    pub fn scan(
        core: &mut BlockPlannerCore,
        m: &PointCloud2,
        poses: &PoseBuffer,
        frames: &Frames,
    ) -> Result<(Vec<u64>, Option<MissionError>), InputError> {
        let dets = convert::sonar_scan(m, frames)?;
        let pose = poses
            .at_stamp(m.header.stamp.as_secs_f64())
            .ok_or(InputError::NoPose)?;
        let var = pose.position_var(core.blocks().grid.dims);
        Ok(core.on_detections(&pose.position, pose.yaw, var, &dets))
    }

    /// `hgq/goal` (a goal path_selector took; it usually came on `/goal_pose`
    /// too): [`super::taken_goal`], the goal taken.
    pub use super::taken_goal;

    /// `/goal_pose`: the goal taken, or `Err` when it is refused.
    pub fn goal(
        core: &mut BlockPlannerCore,
        m: &PoseStamped,
        frames: &Frames,
    ) -> Result<Point, InputError> {
        let g = frames.to_chart(&convert::pose_position(m)?);
        Ok(core.set_goal_pose(frames.core_frame(&m.header.frame_id), g)?)
    }

    /// The largest `hgq/held_obstacles` on the core's map ([`limits::obstacles`]).
    pub fn held_limits(core: &BlockPlannerCore) -> Limits {
        limits::obstacles(core.map().grid.len())
    }

    /// `hgq/held_obstacles` (path_selector's copy of the obstacles this node
    /// published, latched) at node time `now`, the clock last gone back at
    /// `jumped_at` ([`crate::held::from_msg`], then
    /// [`BlockPlannerCore::take_held_obstacles`]).
    pub fn held_obstacles(
        core: &mut BlockPlannerCore,
        m: &PointCloud2,
        frames: &Frames,
        now: f64,
        jumped_at: Option<f64>,
    ) -> Result<HeldUse, InputError> {
        let max = limits::obstacle_points(core.map().grid.len());
        let set = crate::held::from_msg(m, frames, max)?;
        Ok(core.take_held_obstacles(&set, now, jumped_at)?)
    }
}
