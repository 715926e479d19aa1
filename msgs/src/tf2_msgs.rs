//! `tf2_msgs`: the message on `/tf` and `/tf_static`.

use crate::geometry_msgs::TransformStamped;
use serde::{Deserialize, Serialize};

/// `tf2_msgs/TFMessage`: `geometry_msgs/TransformStamped[] transforms`.
#[derive(Serialize, Deserialize, Clone, Debug, PartialEq, Default)]
pub struct TFMessage {
    /// `geometry_msgs/TransformStamped[] transforms`.
    pub transforms: Vec<TransformStamped>,
}

crate::ros_type!("tf2_msgs": TFMessage => "TFMessage");
