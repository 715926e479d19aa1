//! What the planners know of one obstacle: an estimate with uncertainty. Produced
//! by the obstacle belief from noisy detections; consumed by the upper level (block
//! statistics, paper 3.1) and the lower level (one negative Gaussian per obstacle,
//! paper step 4, whose width grows with `var`).

use crate::world::{Cell, Grid, Point};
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
    /// The cells this estimate marks as obstacles on the known map: the cell of
    /// its mean and every cell whose box lies within `mark_radius_m` of the mean
    /// (none when the mean is off the grid or not finite). A sonar track of one
    /// cell's returns sits near that cell's centre and marks it alone; a track
    /// that merged the returns of two or four neighbouring cells of one obstacle
    /// sits on their shared face or corner and marks all of them, where the
    /// mean's cell alone would leave the others open to a shortcut.
    pub fn cells(&self, grid: &Grid, mark_radius_m: f64) -> Vec<Cell> {
        let Some(own) = grid.cell_of(&self.mean).filter(|_| self.is_valid()) else {
            return Vec::new();
        };
        let r = mark_radius_m.max(0.0);
        let reach = (r / grid.resolution).ceil() as i32;
        let zr = if grid.dims == 3 { reach } else { 0 };
        let mut out = vec![own];
        for dz in -zr..=zr {
            for dy in -reach..=reach {
                for dx in -reach..=reach {
                    let c = Cell::new(own.x + dx, own.y + dy, own.z + dz);
                    if c == own || !grid.contains(c) {
                        continue;
                    }
                    let mut d2 = 0.0;
                    for (i, v) in [c.x, c.y, c.z].into_iter().enumerate().take(grid.dims) {
                        let lo = v as f64 * grid.resolution;
                        let hi = lo + grid.resolution;
                        let e = (lo - self.mean[i]).max(self.mean[i] - hi).max(0.0);
                        d2 += e * e;
                    }
                    if d2 <= r * r {
                        out.push(c);
                    }
                }
            }
        }
        out
    }

    /// Whether every number is finite and the variance not negative.
    pub fn is_valid(&self) -> bool {
        self.mean.iter().all(|v| v.is_finite()) && self.var.is_finite() && self.var >= 0.0
    }
}

#[cfg(test)]
mod cell_tests {
    use super::*;

    #[test]
    fn an_estimate_marks_its_cell_and_the_cells_its_mean_touches() {
        let g = Grid::cells2(10, 10);
        let at = |x: f64, y: f64| {
            let mut c = ObstacleEstimate::exact(Point::new(x, y, 0.0)).cells(&g, 0.3);
            c.sort_by_key(|c| (c.x, c.y));
            c
        };
        // Near a cell's centre: that cell alone.
        assert_eq!(at(4.5, 2.5), vec![Cell::new2(4, 2)]);
        // On the face between (6, 7) and (7, 7): both.
        assert_eq!(at(7.05, 7.5), vec![Cell::new2(6, 7), Cell::new2(7, 7)]);
        // At the corner of four cells: all four.
        assert_eq!(
            at(7.1, 6.9),
            vec![
                Cell::new2(6, 6),
                Cell::new2(6, 7),
                Cell::new2(7, 6),
                Cell::new2(7, 7)
            ]
        );
        // Radius 0: the mean's cell; at the map's edge no cell off the grid.
        assert_eq!(
            ObstacleEstimate::exact(Point::new(7.05, 7.5, 0.0)).cells(&g, 0.0),
            vec![Cell::new2(7, 7)]
        );
        assert_eq!(at(0.1, 0.1), vec![Cell::new2(0, 0)]);
        assert!(ObstacleEstimate::exact(Point::new(f64::NAN, 1.0, 0.0))
            .cells(&g, 0.3)
            .is_empty());
        assert!(ObstacleEstimate::exact(Point::new(-3.0, 1.0, 0.0))
            .cells(&g, 0.3)
            .is_empty());
    }
}
