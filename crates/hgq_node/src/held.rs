//! `hgq/held_obstacles`: the obstacles path_selector holds (every one
//! block_planner published on `/hgq/obstacles`), latched for block_planner, so
//! that a restarted block_planner gets back what it had confirmed instead of
//! confirming it again from zero (the rule of when:
//! `hgq_core::mission::BlockPlannerCore::take_held_obstacles`, the reasons:
//! `hgq_core::mission::held`).
//!
//! The message is `/hgq/obstacles`' own: a `sensor_msgs/PointCloud2` in the
//! global frame, fields x y z sigma hits ([`crate::convert::obstacles_to_cloud`]).
//! path_selector publishes it when its set grows, and again, stamped anew, after
//! its clock went back (the set is kept across a jump; a sample of the old run
//! is not taken).

use crate::convert::{self, ConvertError};
use crate::frames::Frames;
use crate::{ErrorLatch, Publisher};
use hgq_core::mission::held::{HeldObstacles, HeldSet};
use hgq_core::ObstacleEstimate;
use hgq_msgs::sensor_msgs::PointCloud2;
use hgq_msgs::std_msgs::Header;

/// The topic, in the node's namespace.
pub const TOPIC: &str = "hgq/held_obstacles";

/// `obstacles` (chart frame) as the message, stamped by `header`.
pub fn to_msg(header: Header, obstacles: &[ObstacleEstimate], frames: &Frames) -> PointCloud2 {
    let global: Vec<ObstacleEstimate> = obstacles
        .iter()
        .map(|o| ObstacleEstimate {
            mean: frames.to_global(&o.mean),
            ..*o
        })
        .collect();
    convert::obstacles_to_cloud(header, &global)
}

/// The message as the core takes it, within `max_points` points: its frame
/// must be the global frame, and a point that is not finite or has a negative
/// sigma or hit count refuses the whole set (it is not path_selector's). The
/// obstacles are judged by the core (inside the map).
pub fn from_msg(
    m: &PointCloud2,
    frames: &Frames,
    max_points: usize,
) -> Result<HeldObstacles, ConvertError> {
    let frame = m.header.frame_id.trim_start_matches('/');
    if frame != frames.global {
        return Err(ConvertError::Range(format!(
            "frame {:?} is not the global frame {:?}",
            m.header.frame_id, frames.global
        )));
    }
    convert::check_points(m, max_points)?;
    let (mut obstacles, dropped) = convert::cloud_to_obstacles(m)?;
    if dropped > 0 {
        return Err(ConvertError::Range(format!(
            "{dropped} point(s) not finite or with a negative sigma or hit count"
        )));
    }
    for o in &mut obstacles {
        o.mean = frames.to_chart(&o.mean);
    }
    Ok(HeldObstacles {
        obstacles,
        stamp: m.header.stamp.as_secs_f64(),
    })
}

/// path_selector's publisher: the set when it changed, or when told to re-send.
pub struct HeldPublisher {
    publisher: Publisher<PointCloud2>,
    /// The [`HeldSet::version`] last sent; `None`: send at the next call.
    sent: Option<u64>,
}

impl HeldPublisher {
    /// Publishes on `publisher` (latched, [`TOPIC`]).
    pub fn new(publisher: Publisher<PointCloud2>) -> HeldPublisher {
        HeldPublisher {
            publisher,
            sent: Some(0),
        }
    }

    /// The next [`HeldPublisher::publish`] sends the set whatever its size (a
    /// clock jump back: the same set, stamped in the new run; a new chart).
    pub fn resend(&mut self) {
        self.sent = None;
    }

    /// Publishes `set` (the core's, chart frame) when it changed since the
    /// last sample or a re-send is due (an empty set only on a re-send: there
    /// is nothing to hand back); an error is reported once.
    pub fn publish(&mut self, header: Header, set: &HeldSet, frames: &Frames, latch: &ErrorLatch) {
        if self.sent == Some(set.version()) {
            return;
        }
        match self
            .publisher
            .publish(to_msg(header, set.obstacles(), frames))
        {
            Ok(()) => {
                latch.clear("publish_held_obstacles");
                self.sent = Some(set.version());
            }
            Err(e) => {
                latch.report("publish_held_obstacles", format!("publish {TOPIC}: {e:?}"));
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use hgq_core::world::Point;
    use hgq_msgs::builtin_interfaces::Time;
    use nalgebra::Vector3;

    fn frames() -> Frames {
        Frames::for_tests(Vector3::new(10.0, 20.0, 0.0))
    }

    fn two() -> Vec<ObstacleEstimate> {
        vec![
            ObstacleEstimate {
                mean: Point::new(4.5, 3.5, 0.0),
                var: 0.0025,
                hits: 12,
            },
            ObstacleEstimate {
                mean: Point::new(1.25, 7.5, 0.0),
                var: 0.01,
                hits: 3,
            },
        ]
    }

    #[test]
    fn the_set_goes_out_in_the_global_frame_and_comes_back_in_the_chart() {
        let m = to_msg(
            Header::new("map", Time { sec: 7, nanosec: 0 }),
            &two(),
            &frames(),
        );
        let rows = m.decode(&convert::OBSTACLE_FIELDS).unwrap();
        assert_eq!(rows[0][0], 14.5, "map = chart + origin");
        let back = from_msg(&m, &frames(), 100).unwrap();
        assert_eq!(back.stamp, 7.0);
        assert_eq!(back.obstacles.len(), 2);
        for (a, b) in back.obstacles.iter().zip(two()) {
            assert!((a.mean - b.mean).norm() < 1e-5);
            assert!((a.var - b.var).abs() < 1e-8);
            assert_eq!(a.hits, b.hits);
        }
    }

    #[test]
    fn another_frame_too_many_points_or_a_bad_point_refuse_the_set() {
        let f = frames();
        let m = to_msg(Header::new("odom", Time::default()), &two(), &f);
        assert!(from_msg(&m, &f, 100).is_err());
        let m = to_msg(Header::new("map", Time::default()), &two(), &f);
        assert!(matches!(
            from_msg(&m, &f, 1),
            Err(ConvertError::TooManyPoints { .. })
        ));
        let mut bad = two();
        bad[1].mean.x = f64::NAN;
        let m = to_msg(Header::new("map", Time::default()), &bad, &f);
        assert!(from_msg(&m, &f, 100).is_err());
    }
}
