//! What the two planning nodes do with each message, as pure state machines, so
//! that `block_planner`, `path_selector` and the one-process `hgq sim` make the
//! same library calls and nothing is implemented twice.
//!
//! - [`block_planner`]: [`BlockPlannerCore`], the upper level's node: obstacle
//!   belief from sonar detections, the exploration phase (paper step 2), block
//!   statistics and the block route (step 3), replanned when the statistics change
//!   or the goal does.
//! - [`selector`]: [`PathSelectorCore`], the lower level's node: the Kalman filter
//!   (step 12), Gaussian Q-learning over the route and the path set (steps 4-7),
//!   following one path with line-of-sight guidance, switching on new obstacles
//!   (steps 8-11).
//! - [`messages`]: what an input means (goal, pose variance), one rule for both.
//! - [`command`]: the body-frame command from a tick's velocity.
//! - [`navigate`]: a `navigate_to_pose` goal: taken or refused, feedback, result.
//! - [`trust`]: whose samples an internal topic takes (the writer's node, named
//!   through the ROS 2 graph).

pub mod block_planner;
pub mod command;
pub mod held;
pub mod messages;
pub mod navigate;
pub mod selector;
#[cfg(test)]
mod tests;
pub mod trust;

pub use block_planner::{BlockPlannerCore, UpperConfig, UpperPhase};
pub use command::{body_command, heading_rate, BodyCommand};
pub use messages::{check_goal, goal_in_map, position_variance};
pub use navigate::{NavFailure, NavFeedback, NavStatus, Navigation};
pub use selector::{
    PathSelectorCore, PeerPlanner, Phase, ReactionStats, RouteUse, ScanOutcome, SelectorConfig,
    Tick, ROUTE_FOR_ANOTHER_GOAL,
};
// The frame transforms and the sensor type, where the nodes have always found them.
pub use crate::detection::Detection;
pub use crate::frames::{body_to_map, map_vector_to_body, velocity_to_body};

use crate::upper::PlanError;
use thiserror::Error;

/// Why a message was refused. Every variant names what was wrong, for a log line.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum MissionError {
    #[error("goal frame {0:?} is not map")]
    GoalFrame(String),
    #[error("goal has an empty frame_id; a goal must say it is in the global frame (header.frame_id \"map\")")]
    GoalNoFrame,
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
    #[error("no position estimate yet (no odometry)")]
    NoEstimate,
    #[error("start refused: {0}")]
    StartRefused(String),
    #[error("no way to the goal: {0}")]
    Unreachable(String),
}
