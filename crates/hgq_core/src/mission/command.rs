//! The control law from a control tick's map-frame velocity to the body-frame
//! command (`geometry_msgs/Twist` on /auv/cmd_vel): the lag compensation of
//! [`crate::frames::velocity_to_body`] and a heading loop that points the bow (and a
//! forward-looking sonar) where the vehicle goes.

use super::selector::SelectorConfig;
use crate::frames::{velocity_to_body, wrap_angle};
use nalgebra::Vector3;

/// A body-frame velocity command (`geometry_msgs/Twist` on /auv/cmd_vel).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BodyCommand {
    /// x forward, y left, z up, m/s.
    pub linear: Vector3<f64>,
    /// About z, rad/s.
    pub yaw_rate: f64,
}

/// The map-frame velocity of a control [`Tick`] as the body-frame command the
/// vehicle takes: the linear part with [`velocity_to_body`]'s turning
/// compensation, and a yaw rate that turns the bow toward `look` (the tick's
/// [`Tick::look`]: the aim point's direction or the velocity;
/// `heading_gain * heading error`, clamped to `max_yaw_rate`; 0 when `look` is
/// under 5 cm long). `yaw` and `yaw_rate` are the vehicle's (odometry). The
/// `path_selector` node and `hgq sim` both call this.
pub fn body_command(
    v_map: &Vector3<f64>,
    look: &Vector3<f64>,
    yaw: f64,
    yaw_rate: f64,
    cfg: &SelectorConfig,
) -> BodyCommand {
    if !(yaw.is_finite()
        && yaw_rate.is_finite()
        && v_map.iter().all(|v| v.is_finite())
        && look.iter().all(|v| v.is_finite()))
    {
        return BodyCommand {
            linear: Vector3::zeros(),
            yaw_rate: 0.0,
        };
    }
    let linear = velocity_to_body(yaw, yaw_rate, cfg.guidance.vehicle_lag_s, v_map);
    let rate = heading_rate(yaw, look, cfg.heading_gain, cfg.max_yaw_rate, 0.05);
    BodyCommand {
        linear,
        yaw_rate: rate,
    }
}

/// Yaw rate that turns a vehicle at `yaw` towards the horizontal direction of
/// `velocity` (so a forward-looking sonar looks where the vehicle goes):
/// `gain * wrap(atan2(vy, vx) - yaw)`, clamped to `max_rate`. Zero when the
/// horizontal speed is below `min_speed` or anything is not finite.
pub fn heading_rate(
    yaw: f64,
    velocity: &Vector3<f64>,
    gain: f64,
    max_rate: f64,
    min_speed: f64,
) -> f64 {
    let speed = velocity.x.hypot(velocity.y);
    if !(speed.is_finite() && yaw.is_finite() && gain.is_finite()) || speed < min_speed {
        return 0.0;
    }
    let err = wrap_angle(velocity.y.atan2(velocity.x) - yaw);
    let m = max_rate.abs();
    (gain * err).clamp(-m, m)
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::PI;

    #[test]
    fn heading_rate_turns_toward_the_velocity() {
        let v = Vector3::new(0.0, 1.0, 0.0);
        assert!((heading_rate(0.0, &v, 1.0, 10.0, 0.01) - PI / 2.0).abs() < 1e-12);
        assert_eq!(heading_rate(0.0, &v, 1.0, 0.5, 0.01), 0.5);
        // Wrapping: from yaw 3.0 towards -3.0 is a short left turn.
        let v = Vector3::new((-3.0f64).cos(), (-3.0f64).sin(), 0.0);
        let r = heading_rate(3.0, &v, 1.0, 10.0, 0.01);
        assert!(r > 0.0 && r < 0.3, "{r}");
        assert_eq!(heading_rate(0.0, &Vector3::zeros(), 1.0, 1.0, 0.01), 0.0);
        assert_eq!(heading_rate(f64::NAN, &Vector3::x(), 1.0, 1.0, 0.01), 0.0);
    }

    #[test]
    fn the_bow_turns_toward_where_the_tick_looks_not_where_it_moves() {
        // Creeping east at 3 cm/s with the line turning north: the velocity
        // gives no heading (under 5 cm/s), the aim point does.
        let cfg = SelectorConfig::default();
        let v = Vector3::new(0.03, 0.0, 0.0);
        assert_eq!(body_command(&v, &v, 0.0, 0.0, &cfg).yaw_rate, 0.0);
        let aim = Vector3::new(0.3, 1.9, 0.0);
        let c = body_command(&v, &aim, 0.0, 0.0, &cfg);
        assert_eq!(c.yaw_rate, cfg.max_yaw_rate, "{c:?}");
        // The linear part is the velocity's, whatever the look.
        assert_eq!(c.linear, body_command(&v, &v, 0.0, 0.0, &cfg).linear);
        let bad = Vector3::new(f64::NAN, 0.0, 0.0);
        assert_eq!(body_command(&v, &bad, 0.0, 0.0, &cfg).yaw_rate, 0.0);
    }
}
