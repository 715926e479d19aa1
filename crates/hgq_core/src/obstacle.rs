//! What the planners know of one obstacle: an estimate with uncertainty. Produced
//! by the obstacle belief from noisy detections; consumed by the upper level (block
//! statistics, paper 3.1) and the lower level (one negative Gaussian per obstacle,
//! paper step 4, whose width grows with `var`).

use crate::world::Point;
use serde::{Deserialize, Serialize};

/// One obstacle estimate in the `map` frame.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ObstacleEstimate {
    /// Mean position, m.
    pub mean: Point,
    /// Isotropic position variance, m^2 (0 for an obstacle known exactly, such as a
    /// cell of the prior map).
    pub var: f64,
    /// Detections merged into this estimate (1 for a prior obstacle).
    pub hits: u32,
}

impl ObstacleEstimate {
    /// An obstacle known exactly (prior map, ground truth).
    pub fn exact(mean: Point) -> Self {
        ObstacleEstimate {
            mean,
            var: 0.0,
            hits: 1,
        }
    }
    /// Whether every number is finite and the variance not negative.
    pub fn is_valid(&self) -> bool {
        self.mean.iter().all(|v| v.is_finite()) && self.var.is_finite() && self.var >= 0.0
    }
}
