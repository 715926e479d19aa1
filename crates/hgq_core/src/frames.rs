//! Frame transforms of the vehicle's pose (REP-103: x forward, y left, z up;
//! yaw about z): `base_link` <-> `map` for points and vectors, and the body-frame
//! velocity that realises a map-frame one on a lagging, yawing vehicle.

use crate::world::Point;
use nalgebra::{Rotation3, Vector3};

/// A frame transform of the vehicle's pose: `base_link` -> `map`
/// (REP-103: x forward, y left, z up; yaw about z).
pub fn body_to_map(position: &Point, yaw: f64, p_body: &Point) -> Point {
    position + Rotation3::from_axis_angle(&Vector3::z_axis(), yaw) * p_body
}

/// `map` -> `base_link` for a vector (no translation), e.g. a velocity command.
pub fn map_vector_to_body(yaw: f64, v_map: &Vector3<f64>) -> Vector3<f64> {
    Rotation3::from_axis_angle(&Vector3::z_axis(), -yaw) * v_map
}

/// The body-frame command (`cmd_vel`) that realises the velocity `v_map` on a vehicle
/// whose water-relative body velocity follows its command with a first-order lag
/// `lag_s` while it yaws at `yaw_rate` (rad/s, measured). The lag acts in the body
/// frame, so a yawing body carries its lagging velocity round with it: in `map`,
/// `v' = w x v + (R u - v) / lag`, and holding `v = v_map` needs
/// `R u = v_map - lag * (w x v_map)`. Without this the vehicle swings into every
/// turn by about `lag * yaw_rate * speed` (0.5 m/s at 1 m/s, 0.5 rad/s, 1 s lag), i.e.
/// it cuts corners whatever the guidance asks. The result keeps `v_map`'s speed
/// (the compensation only turns it), so `max_speed` still holds.
pub fn velocity_to_body(yaw: f64, yaw_rate: f64, lag_s: f64, v_map: &Vector3<f64>) -> Vector3<f64> {
    let w_x_v = Vector3::new(-yaw_rate * v_map.y, yaw_rate * v_map.x, 0.0);
    let mut u = v_map - lag_s.max(0.0) * w_x_v;
    let (n0, n1) = (v_map.xy().norm(), u.xy().norm());
    if n1 > n0 && n1 > 1e-12 {
        let k = n0 / n1;
        u.x *= k;
        u.y *= k;
    }
    if !u.iter().all(|c| c.is_finite()) {
        return map_vector_to_body(yaw, v_map);
    }
    map_vector_to_body(yaw, &u)
}

/// An angle wrapped into (-pi, pi].
pub fn wrap_angle(a: f64) -> f64 {
    let two_pi = std::f64::consts::TAU;
    let mut r = a.rem_euclid(two_pi);
    if r > std::f64::consts::PI {
        r -= two_pi;
    }
    r
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::PI;

    #[test]
    fn angles_wrap_into_minus_pi_pi() {
        assert!((wrap_angle(3.0 * PI) - PI).abs() < 1e-12);
        assert!((wrap_angle(-PI / 2.0 - 2.0 * PI) + PI / 2.0).abs() < 1e-12);
    }

    #[test]
    fn body_and_map_are_inverse() {
        let p = Point::new(1.0, 2.0, 0.5);
        let b = Point::new(3.0, -1.0, 0.2);
        let m = body_to_map(&p, 0.7, &b);
        let back = map_vector_to_body(0.7, &(m - p));
        assert!((back - b).norm() < 1e-12);
    }
}
