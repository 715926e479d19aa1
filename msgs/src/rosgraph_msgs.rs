//! `rosgraph_msgs`: the simulated clock on `/clock`.

use crate::builtin_interfaces::Time;
use serde::{Deserialize, Serialize};

/// `rosgraph_msgs/Clock`: the current simulation time.
#[derive(Serialize, Deserialize, Clone, Copy, Debug, PartialEq, Eq, Default)]
pub struct Clock {
    /// `builtin_interfaces/Time clock`.
    pub clock: Time,
}

crate::ros_type!("rosgraph_msgs": Clock => "Clock");
