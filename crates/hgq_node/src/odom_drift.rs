//! `hgq/odom_drift`: each planner's estimate of the odometry's drift, latched
//! for the other planner, so that a restarted one starts from the other's drift
//! instead of zero (the rule of when: `hgq_core::drift::ChartDrift::take_peer`).
//!
//! The message is a `geometry_msgs/PoseWithCovarianceStamped` in the global
//! frame: the pose of the odometry frame's origin there, which is the
//! translation of `global_frame -> odom_frame` that path_selector also puts on
//! /tf (`-bias`: map = odom - bias), with the identity rotation (the drift is a
//! translation), and the estimate's per-axis variance on the x, y and z
//! diagonal entries (the rotation's entries 0: not estimated). Both planners
//! publish on the one topic; each skips its own samples by writer gid.

use std::time::{Duration, Instant};

use crate::Publisher;
use hgq_core::drift::{ChartDrift, PeerDrift, PeerRefusal, PeerUse};
use hgq_msgs::geometry_msgs::{
    Point as PointMsg, Pose, PoseWithCovariance, PoseWithCovarianceStamped, Quaternion,
};
use hgq_msgs::std_msgs::Header;
use nalgebra::Vector3;

use crate::convert::ConvertError;
use crate::frames::Frames;
use crate::{ErrorLatch, Logger};

/// The topic, in the node's namespace.
pub const TOPIC: &str = "hgq/odom_drift";

/// The estimate is published at least this often (the latched sample keeps a
/// late joiner's view fresh), and at once when it moved by [`CHANGE_M`].
pub const PERIOD: Duration = Duration::from_secs(1);

/// A change of the estimate published before the period is up, m.
pub const CHANGE_M: f64 = 0.01;

/// The message for `drift`, stamped by `header`.
pub fn to_msg(header: Header, drift: &ChartDrift) -> PoseWithCovarianceStamped {
    let b = drift.bias();
    let v = drift.variance();
    let mut covariance = [0.0; 36];
    for i in 0..3 {
        covariance[i * 7] = v;
    }
    PoseWithCovarianceStamped {
        header,
        pose: PoseWithCovariance {
            pose: Pose {
                position: PointMsg {
                    x: -b.x,
                    y: -b.y,
                    z: -b.z,
                },
                orientation: Quaternion::IDENTITY,
            },
            covariance,
        },
    }
}

/// A peer's message as the core takes it: its frame must be the global frame
/// and its rotation the identity (anything else is not this topic's estimate);
/// the variance is the largest of the x, y, z diagonal entries. The numbers are
/// judged by the core ([`ChartDrift::take_peer`]: finite, a bound).
pub fn from_msg(m: &PoseWithCovarianceStamped, frames: &Frames) -> Result<PeerDrift, ConvertError> {
    let frame = m.header.frame_id.trim_start_matches('/');
    if frame != frames.global {
        return Err(ConvertError::Range(format!(
            "frame {:?} is not the global frame {:?}",
            m.header.frame_id, frames.global
        )));
    }
    let q = m.pose.pose.orientation;
    let identity = (q.w.abs() - 1.0).abs() < 1e-6 && q.x == 0.0 && q.y == 0.0 && q.z == 0.0;
    if !identity {
        return Err(ConvertError::Range(format!(
            "rotation [{}, {}, {}, {}] is not the identity",
            q.x, q.y, q.z, q.w
        )));
    }
    let p = m.pose.pose.position;
    let c = &m.pose.covariance;
    Ok(PeerDrift {
        bias: -Vector3::new(p.x, p.y, p.z),
        // NaN-propagating: a NaN entry is refused by the core.
        variance: [c[0], c[7], c[14]]
            .into_iter()
            .fold(f64::NEG_INFINITY, |a, b| {
                if a.is_nan() || b.is_nan() {
                    f64::NAN
                } else {
                    a.max(b)
                }
            }),
        stamp: m.header.stamp.as_secs_f64(),
    })
}

/// A peer's sample that passed the node's gates (not its own, the trusted
/// writer's): converted and offered to the core through `take` (its
/// `take_peer_drift`, with the time now and of the last clock jump). A
/// malformed sample is reported once (`odom_drift`); the first estimate taken
/// is logged; one followed is taken without a log line (returned, as the first);
/// one kept back is no news.
pub fn on_peer_sample(
    m: &PoseWithCovarianceStamped,
    frames: &Frames,
    peer: &str,
    log: &Logger,
    latch: &ErrorLatch,
    take: impl FnOnce(&PeerDrift) -> Result<PeerUse, PeerRefusal>,
) -> Option<PeerDrift> {
    let used = from_msg(m, frames)
        .map_err(|e| e.to_string())
        .and_then(|p| take(&p).map(|u| (p, u)).map_err(|e| e.to_string()));
    match used {
        Ok((p, used @ (PeerUse::Taken | PeerUse::Followed))) => {
            latch.clear("odom_drift");
            if used == PeerUse::Taken {
                log.info(format!(
                    "odometry drift [{:.3}, {:.3}, {:.3}] m (sd {:.3} m) taken from {peer} on {TOPIC}: \
                     this node's own estimate was fresh",
                    p.bias.x,
                    p.bias.y,
                    p.bias.z,
                    p.variance.sqrt()
                ));
            }
            Some(p)
        }
        Ok((_, PeerUse::Kept(_))) => {
            latch.clear("odom_drift");
            None
        }
        Err(e) => {
            latch.report("odom_drift", format!("{TOPIC} from {peer} refused: {e}"));
            None
        }
    }
}

/// The drift estimate for a diagnostics value: `[x, y, z]` in m.
pub fn fmt_bias(drift: &ChartDrift) -> String {
    let b = drift.bias();
    format!("[{:.3}, {:.3}, {:.3}]", b.x, b.y, b.z)
}

/// The publisher and its pace ([`PERIOD`], [`CHANGE_M`]).
pub struct DriftPublisher {
    publisher: Publisher<PoseWithCovarianceStamped>,
    last: Option<(Vector3<f64>, f64, Instant)>,
}

impl DriftPublisher {
    /// Publishes on `publisher` (latched, [`TOPIC`]).
    pub fn new(publisher: Publisher<PoseWithCovarianceStamped>) -> DriftPublisher {
        DriftPublisher {
            publisher,
            last: None,
        }
    }

    /// The writer's gid: the node's own samples, read back on its own reader.
    pub fn gid(&self) -> hgq_core::mission::trust::Gid {
        crate::trust::gid_bytes(&self.publisher.gid())
    }

    /// Publishes `drift` when it moved by [`CHANGE_M`] (or its variance by a
    /// tenth) or [`PERIOD`] has passed; an error is reported once.
    pub fn publish(&mut self, header: Header, drift: &ChartDrift, latch: &ErrorLatch) {
        let (b, v) = (drift.bias(), drift.variance());
        let due = match self.last {
            None => true,
            Some((lb, lv, at)) => {
                (b - lb).norm() >= CHANGE_M || (v - lv).abs() > 0.1 * lv || at.elapsed() >= PERIOD
            }
        };
        if !due {
            return;
        }
        match self.publisher.publish(to_msg(header, drift)) {
            Ok(()) => self.last = Some((b, v, Instant::now())),
            Err(e) => {
                latch.report("publish_odom_drift", format!("publish {TOPIC}: {e:?}"));
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use hgq_core::drift::DriftParams;
    use hgq_msgs::builtin_interfaces::Time;

    fn frames() -> Frames {
        Frames::for_tests(Vector3::new(10.0, 20.0, 0.0))
    }

    #[test]
    fn the_message_carries_map_to_odom_and_comes_back_as_the_bias() {
        let d = ChartDrift::new(DriftParams::default());
        let m = to_msg(
            Header::new(
                "map",
                Time {
                    sec: 12,
                    nanosec: 500_000_000,
                },
            ),
            &d,
        );
        assert_eq!(m.pose.covariance[0], 1.0);
        assert_eq!(m.pose.covariance[7], 1.0);
        assert_eq!(m.pose.covariance[14], 1.0);
        assert_eq!(m.pose.covariance[21], 0.0);
        let mut m = m;
        m.pose.pose.position.x = -0.4;
        m.pose.pose.position.y = 0.25;
        m.pose.covariance[0] = 1e-3;
        m.pose.covariance[7] = 2e-3;
        m.pose.covariance[14] = 1e-3;
        let p = from_msg(&m, &frames()).unwrap();
        assert_eq!(p.bias, Vector3::new(0.4, -0.25, 0.0));
        assert_eq!(p.variance, 2e-3, "the largest of x, y, z");
        assert_eq!(p.stamp, 12.5);
        m.header.frame_id = "/map".into();
        assert!(from_msg(&m, &frames()).is_ok());
    }

    #[test]
    fn another_frame_a_rotation_or_nan_is_not_an_estimate() {
        let d = ChartDrift::new(DriftParams::default());
        let mut m = to_msg(Header::new("odom", Time::default()), &d);
        assert!(from_msg(&m, &frames()).is_err());
        m.header.frame_id = "map".into();
        m.pose.pose.orientation = Quaternion::from_yaw(0.1);
        assert!(from_msg(&m, &frames()).is_err());
        m.pose.pose.orientation = Quaternion::IDENTITY;
        m.pose.covariance[0] = f64::NAN;
        assert!(from_msg(&m, &frames()).unwrap().variance.is_nan());
    }
}
