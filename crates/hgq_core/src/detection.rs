//! The sonar's output as the planners read it: one return in the vehicle frame.

use crate::world::Point;
use serde::{Deserialize, Serialize};

/// One sonar detection (return) in the vehicle frame `base_link`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Detection {
    /// Position in `base_link` (x forward, y left, z up), m; z = 0 in 2D.
    pub point: Point,
    /// Standard deviation of the position per axis, m.
    pub sigma: f64,
}
