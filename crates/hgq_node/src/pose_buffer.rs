//! The vehicle's recent poses by stamp, so a sensor message is placed with the
//! pose it was taken at (what a tf2 buffer does for `map -> base_link` at a
//! message's stamp), not with the latest odometry.
//!
//! Why: a sonar scan reaches the planner tens of milliseconds after it was
//! taken; at auv_sim's real-time factor 5 that is up to half a second of mission
//! time, in which a vehicle turning at 0.8 rad/s turns 0.4 rad. Placed with the
//! latest pose, a return 2 m ahead lands 0.8 m to the side, in the wrong cell.

use std::collections::VecDeque;

use crate::convert::OdomState;

/// Poses by stamp (seconds), oldest first, at most `capacity` of them.
#[derive(Debug, Clone)]
pub struct PoseBuffer {
    poses: VecDeque<(f64, OdomState)>,
    capacity: usize,
}

impl PoseBuffer {
    /// An empty buffer keeping the latest `capacity` poses (at least 2).
    pub fn new(capacity: usize) -> PoseBuffer {
        PoseBuffer {
            poses: VecDeque::new(),
            capacity: capacity.max(2),
        }
    }

    /// Forgets every pose (a clock that went back), keeping the capacity.
    pub fn clear(&mut self) {
        self.poses.clear();
    }

    /// Adds the pose stamped `t`. A stamp older than the newest one (time went
    /// back: a restarted simulator) starts the buffer again; a non-finite stamp
    /// is ignored.
    pub fn push(&mut self, t: f64, pose: OdomState) {
        if !t.is_finite() {
            return;
        }
        if self.poses.back().is_some_and(|(last, _)| t < *last) {
            self.poses.clear();
        }
        if self.poses.len() == self.capacity {
            self.poses.pop_front();
        }
        self.poses.push_back((t, pose));
    }

    /// The latest pose.
    pub fn latest(&self) -> Option<&OdomState> {
        self.poses.back().map(|(_, p)| p)
    }

    /// The pose at stamp `t`: interpolated between the two poses around it
    /// (position linearly, yaw along the shorter arc, the rest from the nearer
    /// one); the oldest or the latest pose when `t` lies outside the buffer or is
    /// not finite (a stamp of zero from a sensor without a clock, for example).
    pub fn at(&self, t: f64) -> Option<OdomState> {
        let (t_last, last) = self.poses.back()?;
        if !t.is_finite() || t >= *t_last {
            return Some(*last);
        }
        let (t_first, first) = self.poses.front()?;
        if t <= *t_first {
            return Some(*first);
        }
        // First pose stamped after t (exists: t < t_last).
        let k = self.poses.partition_point(|(s, _)| *s <= t);
        let (t0, a) = &self.poses[k - 1];
        let (t1, b) = &self.poses[k];
        let u = if t1 > t0 { (t - t0) / (t1 - t0) } else { 1.0 };
        let mut out = if u < 0.5 { *a } else { *b };
        out.position = a.position + (b.position - a.position) * u;
        let dyaw = (b.yaw - a.yaw + std::f64::consts::PI).rem_euclid(std::f64::consts::TAU)
            - std::f64::consts::PI;
        out.yaw = a.yaw + dyaw * u;
        Some(out)
    }

    /// The pose for a message stamped `stamp` (seconds): [`PoseBuffer::at`], or
    /// the latest pose for an unset stamp (zero or negative: a sensor without a
    /// clock).
    pub fn at_stamp(&self, stamp: f64) -> Option<OdomState> {
        if stamp > 0.0 {
            self.at(stamp)
        } else {
            self.latest().copied()
        }
    }

    /// Number of poses held.
    pub fn len(&self) -> usize {
        self.poses.len()
    }

    /// Whether no pose is held.
    pub fn is_empty(&self) -> bool {
        self.poses.is_empty()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{Matrix3, Vector3};

    fn pose(x: f64, yaw: f64) -> OdomState {
        OdomState {
            position: Vector3::new(x, 2.0 * x, 0.0),
            yaw,
            position_cov: Matrix3::identity() * x,
            velocity_body: Vector3::zeros(),
            yaw_rate: 0.0,
        }
    }

    #[test]
    fn interpolates_between_stamps_and_clamps_outside() {
        let mut b = PoseBuffer::new(10);
        assert!(b.at(1.0).is_none());
        b.push(1.0, pose(0.0, 0.0));
        b.push(2.0, pose(1.0, 0.4));
        b.push(3.0, pose(3.0, 0.8));
        let p = b.at(1.25).unwrap();
        assert!((p.position.x - 0.25).abs() < 1e-12 && (p.position.y - 0.5).abs() < 1e-12);
        assert!((p.yaw - 0.1).abs() < 1e-12);
        let p = b.at(2.5).unwrap();
        assert!((p.position.x - 2.0).abs() < 1e-12);
        assert!((p.yaw - 0.6).abs() < 1e-12);
        // The covariance comes from the nearer pose.
        assert_eq!(b.at(2.9).unwrap().position_cov, Matrix3::identity() * 3.0);
        assert_eq!(b.at(0.0).unwrap().position.x, 0.0);
        assert_eq!(b.at(9.0).unwrap().position.x, 3.0);
        assert_eq!(b.at(f64::NAN).unwrap().position.x, 3.0);
        assert_eq!(b.at(2.0).unwrap().position.x, 1.0);
    }

    #[test]
    fn an_unset_stamp_takes_the_latest_pose() {
        let mut b = PoseBuffer::new(4);
        assert!(b.at_stamp(0.0).is_none());
        b.push(1.0, pose(0.0, 0.0));
        b.push(2.0, pose(1.0, 0.0));
        assert_eq!(b.at_stamp(0.0).unwrap().position.x, 1.0);
        assert_eq!(b.at_stamp(1.5).unwrap().position.x, 0.5);
    }

    #[test]
    fn yaw_takes_the_short_way_round() {
        let mut b = PoseBuffer::new(4);
        b.push(0.0, pose(0.0, 3.0));
        b.push(1.0, pose(0.0, -3.0)); // 0.28 rad further, across +-pi
        let y = b.at(0.5).unwrap().yaw;
        let want = 3.0 + (std::f64::consts::TAU - 6.0) / 2.0;
        assert!((y - want).abs() < 1e-12, "{y} vs {want}");
    }

    #[test]
    fn keeps_capacity_and_restarts_when_time_goes_back() {
        let mut b = PoseBuffer::new(3);
        for i in 0..5 {
            b.push(i as f64, pose(i as f64, 0.0));
        }
        assert_eq!(b.len(), 3);
        assert_eq!(b.at(0.0).unwrap().position.x, 2.0); // the oldest kept
        b.push(f64::INFINITY, pose(9.0, 0.0));
        assert_eq!(b.len(), 3);
        b.push(0.5, pose(7.0, 0.0));
        assert_eq!(b.len(), 1);
        assert_eq!(b.latest().unwrap().position.x, 7.0);
    }
}
