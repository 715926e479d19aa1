//! `nav_msgs`: paths, odometry and occupancy grids.

use crate::builtin_interfaces::Time;
use crate::geometry_msgs::{Pose, PoseStamped, PoseWithCovariance, TwistWithCovariance};
use crate::std_msgs::Header;
use serde::{Deserialize, Serialize};

/// `nav_msgs/Path`: a sequence of poses for a robot to follow.
#[derive(Serialize, Deserialize, Clone, Debug, PartialEq, Default)]
pub struct Path {
    /// `std_msgs/Header header`.
    pub header: Header,
    /// `geometry_msgs/PoseStamped[] poses`.
    pub poses: Vec<PoseStamped>,
}

/// `nav_msgs/Odometry`: an estimate of pose (in `header.frame_id`) and velocity (in
/// `child_frame_id`).
#[derive(Serialize, Deserialize, Clone, Debug, PartialEq, Default)]
pub struct Odometry {
    /// `std_msgs/Header header`.
    pub header: Header,
    /// `string child_frame_id`.
    pub child_frame_id: String,
    /// `geometry_msgs/PoseWithCovariance pose`.
    pub pose: PoseWithCovariance,
    /// `geometry_msgs/TwistWithCovariance twist`.
    pub twist: TwistWithCovariance,
}

/// `nav_msgs/MapMetaData`: size, resolution and placement of an occupancy grid.
#[derive(Serialize, Deserialize, Clone, Copy, Debug, PartialEq, Default)]
pub struct MapMetaData {
    /// `builtin_interfaces/Time map_load_time`.
    pub map_load_time: Time,
    /// `float32 resolution` (m/cell).
    pub resolution: f32,
    /// `uint32 width` (cells along x).
    pub width: u32,
    /// `uint32 height` (cells along y).
    pub height: u32,
    /// `geometry_msgs/Pose origin`: the pose of cell (0, 0)'s corner in the map frame.
    pub origin: Pose,
}

/// `nav_msgs/OccupancyGrid`: a 2D grid, row-major from (0, 0), values 0..=100 or -1
/// (unknown).
#[derive(Serialize, Deserialize, Clone, Debug, PartialEq, Default)]
pub struct OccupancyGrid {
    /// `std_msgs/Header header`.
    pub header: Header,
    /// `MapMetaData info`.
    pub info: MapMetaData,
    /// `int8[] data`.
    pub data: Vec<i8>,
}

/// `nav_msgs/srv/GetPlan` request: a plan from `start` to `goal`; an empty
/// `start` frame means "from where the robot is".
#[derive(Serialize, Deserialize, Clone, Debug, PartialEq, Default)]
pub struct GetPlanRequest {
    /// `geometry_msgs/PoseStamped start`.
    pub start: PoseStamped,
    /// `geometry_msgs/PoseStamped goal`.
    pub goal: PoseStamped,
    /// `float32 tolerance` (m): how far from the goal the plan may end.
    pub tolerance: f32,
}

/// `nav_msgs/srv/GetPlan` response.
#[derive(Serialize, Deserialize, Clone, Debug, PartialEq, Default)]
pub struct GetPlanResponse {
    /// `nav_msgs/Path plan`; empty when there is none.
    pub plan: Path,
}

crate::wire_part!(GetPlanRequest, GetPlanResponse);

crate::ros_type!("nav_msgs":
    Path => "Path",
    Odometry => "Odometry",
    MapMetaData => "MapMetaData",
    OccupancyGrid => "OccupancyGrid",
);
