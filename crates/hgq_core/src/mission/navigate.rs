//! What a `navigate_to_pose` goal (Nav2's `nav2_msgs/action/NavigateToPose`) means
//! to the lower level: whether it is taken, the feedback while it runs, and how it
//! ends, with Nav2's error code. The node's action server only moves these values
//! to and from messages; `hgq sim` and the tests call the same functions.

use super::selector::{PathSelectorCore, Phase};
use super::MissionError;
use crate::world::Point;

/// Error codes of a failed navigation. Jazzy's `NavigateToPose` result defines only
/// `NONE` and passes through the code of the step that failed; these are the
/// planner's (`nav2_msgs/action/ComputePathToPose`, Jazzy), which is where a goal
/// fails in hgq.
pub mod code {
    pub const NONE: u16 = 0;
    pub const UNKNOWN: u16 = 200;
    pub const TF_ERROR: u16 = 202;
    pub const START_OUTSIDE_MAP: u16 = 203;
    pub const GOAL_OUTSIDE_MAP: u16 = 204;
    pub const GOAL_OCCUPIED: u16 = 206;
    pub const NO_VALID_PATH: u16 = 208;
}

/// Why a navigation ended without reaching its goal: Nav2's code and a message for
/// a person.
#[derive(Debug, Clone, PartialEq)]
pub struct NavFailure {
    pub code: u16,
    pub message: String,
}

impl NavFailure {
    fn new(code: u16, message: impl Into<String>) -> Self {
        NavFailure {
            code,
            message: message.into(),
        }
    }
}

/// The Nav2 error code of a refused goal or plan.
pub fn failure_of(e: &MissionError) -> NavFailure {
    let c = match e {
        MissionError::GoalFrame(_) | MissionError::GoalNoFrame => code::TF_ERROR,
        MissionError::GoalNotFinite(_) | MissionError::GoalOutsideMap { .. } => {
            code::GOAL_OUTSIDE_MAP
        }
        MissionError::GoalInObstacle(_) => code::GOAL_OCCUPIED,
        MissionError::StartRefused(_) => code::START_OUTSIDE_MAP,
        MissionError::Unreachable(_) => code::NO_VALID_PATH,
        _ => code::UNKNOWN,
    };
    NavFailure::new(c, e.to_string())
}

/// How a navigation stands.
#[derive(Debug, Clone, PartialEq)]
pub enum NavStatus {
    Active,
    Succeeded,
    Failed(NavFailure),
}

/// The action's feedback fields.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NavFeedback {
    /// Along the rest of the followed line, m ([`PathSelectorCore::distance_remaining`]).
    pub distance_remaining_m: f64,
    pub navigation_time_s: f64,
    /// The distance left at the cruise speed (`max_speed`), s.
    pub estimated_time_remaining_s: f64,
    /// Paths switched since this goal was taken (paper steps 8-11): Nav2's
    /// `number_of_recoveries`.
    pub recoveries: u64,
}

/// One `navigate_to_pose` goal being run by the lower level.
#[derive(Debug, Clone, PartialEq)]
pub struct Navigation {
    goal: Point,
    started_s: f64,
    switches_at_start: u64,
}

impl Navigation {
    /// Takes a goal at time `t`: it must be a goal the map allows ([`goal_in_map`](
    /// super::goal_in_map): frame, inside the map, not in a known obstacle) and,
    /// once the vehicle's position is known, reachable from it on the known map.
    /// Then it becomes the core's goal, as one from `/goal_pose` would.
    pub fn start(
        core: &mut PathSelectorCore,
        frame_id: &str,
        goal: Point,
        t: f64,
    ) -> Result<Navigation, NavFailure> {
        let g = super::goal_in_map(core.map(), frame_id, goal).map_err(|e| failure_of(&e))?;
        if let Some((pos, _, _)) = core.estimate() {
            if !core.goal_reachable(&pos, &g) {
                return Err(NavFailure::new(
                    code::NO_VALID_PATH,
                    format!(
                        "goal [{:.2}, {:.2}, {:.2}] cannot be reached on the known map",
                        g.x, g.y, g.z
                    ),
                ));
            }
        }
        core.set_goal(g).map_err(|e| failure_of(&e))?;
        Ok(Navigation {
            goal: g,
            started_s: t,
            switches_at_start: core.switches(),
        })
    }

    /// The goal, in `map`.
    pub fn goal(&self) -> Point {
        self.goal
    }

    /// Succeeded once the core has reached this goal; failed when it gave it up
    /// (unreachable after new obstacles) or another goal replaced it (a goal on
    /// `/goal_pose`).
    pub fn status(&self, core: &PathSelectorCore) -> NavStatus {
        if core.goal() != self.goal || *core.phase() == Phase::Stopped {
            return NavStatus::Failed(NavFailure::new(
                code::UNKNOWN,
                "preempted: the vehicle was given another goal or stopped",
            ));
        }
        match core.phase() {
            Phase::Reached => NavStatus::Succeeded,
            Phase::Unreachable(reason) => NavStatus::Failed(NavFailure::new(
                code::NO_VALID_PATH,
                format!("goal given up: {reason}"),
            )),
            _ => NavStatus::Active,
        }
    }

    /// The feedback at time `t`.
    pub fn feedback(&self, core: &mut PathSelectorCore, t: f64) -> NavFeedback {
        let d = core
            .distance_remaining()
            .unwrap_or_else(|| (self.goal - core.map().start).norm());
        let v = core.config().guidance.max_speed.max(1e-3);
        NavFeedback {
            distance_remaining_m: d,
            navigation_time_s: (t - self.started_s).max(0.0),
            estimated_time_remaining_s: d / v,
            recoveries: core.switches().saturating_sub(self.switches_at_start),
        }
    }
}
