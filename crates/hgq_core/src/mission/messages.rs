//! What an input message means to the planners, one rule each for the nodes and
//! `hgq sim`: whether a goal is usable, the pose variance a sonar scan inherits,
//! where an odometry position lies on the map.

use super::MissionError;
use crate::world::{Point, World};
use nalgebra::Matrix3;

/// Checks a goal against the map and the known obstacles.
pub fn check_goal(map: &World, goal: &Point) -> Result<(), MissionError> {
    if !goal.iter().all(|v| v.is_finite()) {
        return Err(MissionError::GoalNotFinite([goal.x, goal.y, goal.z]));
    }
    match map.grid.cell_of(goal) {
        None => Err(MissionError::GoalOutsideMap {
            point: map.grid.coords(goal),
            size: map.grid.size[..map.grid.dims].to_vec(),
        }),
        Some(c) if map.is_obstacle(c) => Err(MissionError::GoalInObstacle(map.grid.coords(goal))),
        Some(_) => Ok(()),
    }
}

/// A goal from a message in frame `frame_id`: it must be given in `map`, the
/// global frame (an empty frame is refused: a zero-filled sample has one, and a
/// goal that does not say its frame is not known to be in `map`), z is 0 on a 2D
/// map, and it must pass [`check_goal`]. One rule for both planners and every
/// goal interface.
pub fn goal_in_map(map: &World, frame_id: &str, goal: Point) -> Result<Point, MissionError> {
    if frame_id.is_empty() {
        return Err(MissionError::GoalNoFrame);
    }
    if frame_id != "map" {
        return Err(MissionError::GoalFrame(frame_id.to_string()));
    }
    let mut g = goal;
    if map.grid.dims == 2 {
        g.z = 0.0;
    }
    check_goal(map, &g)?;
    Ok(g)
}

/// Odometry without a covariance (all zeros) is common from simple drivers, and
/// a Kalman filter cannot update on a zero covariance: every diagonal entry of an
/// odometry position covariance is taken as at least this, m^2.
pub const ODOMETRY_VARIANCE_FLOOR: f64 = 1e-4;

/// The position covariance the lower level's Kalman filter (paper step 12)
/// updates with: `cov` with its diagonal floored at [`ODOMETRY_VARIANCE_FLOOR`]
/// (a NaN diagonal entry too).
pub fn odometry_covariance(cov: &Matrix3<f64>) -> Matrix3<f64> {
    let mut c = *cov;
    for i in 0..3 {
        if c[(i, i)].is_nan() || c[(i, i)] < ODOMETRY_VARIANCE_FLOOR {
            c[(i, i)] = ODOMETRY_VARIANCE_FLOOR;
        }
    }
    c
}

/// The position variance a sonar scan's returns inherit from the vehicle's pose:
/// the mean of the position covariance's diagonal over the map's `dims` axes
/// (the trace over `dims`), m^2; 0 when it is not a usable number. One rule for
/// the nodes and `hgq sim`.
pub fn position_variance(cov: &Matrix3<f64>, dims: usize) -> f64 {
    let d = dims.clamp(1, 3);
    let v = (0..d).map(|i| cov[(i, i)]).sum::<f64>() / d as f64;
    if v.is_finite() && v >= 0.0 {
        v
    } else {
        0.0
    }
}

/// `p`, or when it lies in a known obstacle cell (drift, a closed passage, a new
/// obstacle on the vehicle) the centre of the nearest free cell.
pub(crate) fn free_start(map: &World, p: &Point) -> Point {
    let g = &map.grid;
    let Some(c) = g.cell_of(p) else { return *p };
    if !map.is_obstacle(c) {
        return *p;
    }
    let best = g.cells().filter(|n| !map.is_obstacle(*n)).min_by(|a, b| {
        (g.center(*a) - p)
            .norm_squared()
            .total_cmp(&(g.center(*b) - p).norm_squared())
    });
    best.map(|n| g.center(n)).unwrap_or(*p)
}

/// A point moved into the map (odometry noise can put it just outside).
pub(crate) fn clamp_into(map: &World, p: &Point) -> Point {
    let mut q = *p;
    for i in 0..map.grid.dims {
        q[i] = q[i].clamp(0.0, map.grid.size[i]);
    }
    q
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::world::{Cell, Grid};

    #[test]
    fn zero_and_nan_odometry_variances_are_floored() {
        let mut cov = Matrix3::zeros();
        cov[(1, 1)] = f64::NAN;
        cov[(2, 2)] = 0.5;
        let c = odometry_covariance(&cov);
        assert_eq!(c[(0, 0)], ODOMETRY_VARIANCE_FLOOR);
        assert_eq!(c[(1, 1)], ODOMETRY_VARIANCE_FLOOR);
        assert_eq!(c[(2, 2)], 0.5);
    }

    #[test]
    fn goal_rules_are_the_same_for_every_message() {
        let mut w = World::new(
            Grid::cells2(4, 4),
            Point::new(0.5, 0.5, 0.0),
            Point::new(3.5, 3.5, 0.0),
        );
        w.set_obstacle(Cell::new(2, 2, 0), true);
        assert_eq!(
            goal_in_map(&w, "map", Point::new(1.5, 1.5, 7.0)),
            Ok(Point::new(1.5, 1.5, 0.0))
        );
        // No frame (a zero-filled sample has none), and a zero goal with none.
        assert_eq!(
            goal_in_map(&w, "", Point::new(1.5, 1.5, 0.0)),
            Err(MissionError::GoalNoFrame)
        );
        assert_eq!(
            goal_in_map(&w, "", Point::zeros()),
            Err(MissionError::GoalNoFrame)
        );
        assert_eq!(
            goal_in_map(&w, "odom", Point::new(1.5, 1.5, 0.0)),
            Err(MissionError::GoalFrame("odom".into()))
        );
        assert!(matches!(
            goal_in_map(&w, "map", Point::new(2.5, 2.5, 0.0)),
            Err(MissionError::GoalInObstacle(_))
        ));
        assert!(matches!(
            goal_in_map(&w, "map", Point::new(9.0, 1.0, 0.0)),
            Err(MissionError::GoalOutsideMap { .. })
        ));
        assert!(matches!(
            goal_in_map(&w, "map", Point::new(f64::NAN, 1.0, 0.0)),
            Err(MissionError::GoalNotFinite(_))
        ));
    }
}
