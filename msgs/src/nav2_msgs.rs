//! `nav2_msgs/action/NavigateToPose` as ROS 2 Jazzy's navigation2 defines it
//! (jazzy branch, `nav2_msgs/action/NavigateToPose.action`): the goal, result and
//! feedback parts, which ros2-client wraps in the action's service and topic types.

use crate::builtin_interfaces::Duration;
use crate::geometry_msgs::PoseStamped;
use serde::{Deserialize, Serialize};

/// The action's ROS package and name.
pub const NAVIGATE_TO_POSE: (&str, &str) = ("nav2_msgs", "NavigateToPose");

/// `NavigateToPose` goal.
#[derive(Serialize, Deserialize, Clone, Debug, PartialEq, Default)]
pub struct NavigateToPoseGoal {
    /// `geometry_msgs/PoseStamped pose`.
    pub pose: PoseStamped,
    /// `string behavior_tree` (Nav2's BT file; hgq ignores it).
    pub behavior_tree: String,
}

/// `NavigateToPose` result. Jazzy defines only `NONE = 0`; a failure carries the
/// code of the step that failed.
#[derive(Serialize, Deserialize, Clone, Debug, PartialEq, Default)]
pub struct NavigateToPoseResult {
    /// `uint16 error_code`.
    pub error_code: u16,
    /// `string error_msg`.
    pub error_msg: String,
}

/// `NavigateToPose` feedback.
#[derive(Serialize, Deserialize, Clone, Debug, PartialEq, Default)]
pub struct NavigateToPoseFeedback {
    /// `geometry_msgs/PoseStamped current_pose`.
    pub current_pose: PoseStamped,
    /// `builtin_interfaces/Duration navigation_time`.
    pub navigation_time: Duration,
    /// `builtin_interfaces/Duration estimated_time_remaining`.
    pub estimated_time_remaining: Duration,
    /// `int16 number_of_recoveries`.
    pub number_of_recoveries: i16,
    /// `float32 distance_remaining` (m).
    pub distance_remaining: f32,
}

crate::wire_part!(
    NavigateToPoseGoal,
    NavigateToPoseResult,
    NavigateToPoseFeedback
);
