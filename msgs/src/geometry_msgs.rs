//! `geometry_msgs`: points, vectors, orientations, poses, velocities, transforms.

use crate::serde_helpers::fixed_array;
use crate::std_msgs::Header;
use nalgebra::UnitQuaternion;
use serde::{Deserialize, Serialize};

/// `geometry_msgs/Point`: a position in free space.
#[derive(Serialize, Deserialize, Clone, Copy, Debug, PartialEq, Default)]
pub struct Point {
    /// `float64 x`.
    pub x: f64,
    /// `float64 y`.
    pub y: f64,
    /// `float64 z`.
    pub z: f64,
}

impl Point {
    /// A point from its coordinates.
    pub const fn new(x: f64, y: f64, z: f64) -> Self {
        Self { x, y, z }
    }
}

/// `geometry_msgs/Vector3`: a direction / magnitude in free space.
#[derive(Serialize, Deserialize, Clone, Copy, Debug, PartialEq, Default)]
pub struct Vector3 {
    /// `float64 x`.
    pub x: f64,
    /// `float64 y`.
    pub y: f64,
    /// `float64 z`.
    pub z: f64,
}

impl Vector3 {
    /// A vector from its components.
    pub const fn new(x: f64, y: f64, z: f64) -> Self {
        Self { x, y, z }
    }
}

/// `geometry_msgs/Quaternion`: an orientation. The default is the identity
/// (`w = 1`), as in the `.msg` file's default values.
#[derive(Serialize, Deserialize, Clone, Copy, Debug, PartialEq)]
pub struct Quaternion {
    /// `float64 x 0`.
    pub x: f64,
    /// `float64 y 0`.
    pub y: f64,
    /// `float64 z 0`.
    pub z: f64,
    /// `float64 w 1`.
    pub w: f64,
}

impl Default for Quaternion {
    fn default() -> Self {
        Self::IDENTITY
    }
}

impl Quaternion {
    /// No rotation.
    pub const IDENTITY: Quaternion = Quaternion {
        x: 0.0,
        y: 0.0,
        z: 0.0,
        w: 1.0,
    };

    /// A rotation of `yaw` radians about z (counter-clockwise seen from above, REP-103).
    pub fn from_yaw(yaw: f64) -> Self {
        Self::from_rpy(0.0, 0.0, yaw)
    }

    /// From roll (about x), pitch (about y) and yaw (about z) in radians, applied as
    /// fixed-axis x, then y, then z: `q = q_z(yaw) * q_y(pitch) * q_x(roll)`, the
    /// convention of tf2's `Quaternion::setRPY` and of nalgebra's
    /// [`UnitQuaternion::from_euler_angles`].
    pub fn from_rpy(roll: f64, pitch: f64, yaw: f64) -> Self {
        Self::from(UnitQuaternion::from_euler_angles(roll, pitch, yaw))
    }

    /// The yaw (rotation about z, radians in `[-pi, pi]`) of this orientation: the
    /// third of nalgebra's Euler angles (roll, pitch, yaw). The quaternion is taken
    /// as it is, not normalised (a zero quaternion gives 0); at pitch +-pi/2, where
    /// yaw and roll are the same turn, the whole turn is reported as roll (yaw 0).
    pub fn yaw(&self) -> f64 {
        let q = nalgebra::Quaternion::new(self.w, self.x, self.y, self.z);
        UnitQuaternion::new_unchecked(q).euler_angles().2
    }
}

impl From<UnitQuaternion<f64>> for Quaternion {
    fn from(q: UnitQuaternion<f64>) -> Self {
        let c = &q.quaternion().coords;
        Self {
            x: c[0],
            y: c[1],
            z: c[2],
            w: c[3],
        }
    }
}

/// `geometry_msgs/Pose`: position and orientation.
#[derive(Serialize, Deserialize, Clone, Copy, Debug, PartialEq, Default)]
pub struct Pose {
    /// `Point position`.
    pub position: Point,
    /// `Quaternion orientation`.
    pub orientation: Quaternion,
}

/// `geometry_msgs/PoseStamped`: a pose with a header.
#[derive(Serialize, Deserialize, Clone, Debug, PartialEq, Default)]
pub struct PoseStamped {
    /// `std_msgs/Header header`.
    pub header: Header,
    /// `Pose pose`.
    pub pose: Pose,
}

/// `geometry_msgs/PointStamped`: a point with a header.
#[derive(Serialize, Deserialize, Clone, Debug, PartialEq, Default)]
pub struct PointStamped {
    /// `std_msgs/Header header`.
    pub header: Header,
    /// `Point point`.
    pub point: Point,
}

/// `geometry_msgs/Twist`: linear and angular velocity.
#[derive(Serialize, Deserialize, Clone, Copy, Debug, PartialEq, Default)]
pub struct Twist {
    /// `Vector3 linear` (m/s).
    pub linear: Vector3,
    /// `Vector3 angular` (rad/s).
    pub angular: Vector3,
}

/// `geometry_msgs/PoseWithCovariance`: a pose with a 6x6 row-major covariance over
/// (x, y, z, rot x, rot y, rot z).
#[derive(Serialize, Deserialize, Clone, Copy, Debug, PartialEq)]
pub struct PoseWithCovariance {
    /// `Pose pose`.
    pub pose: Pose,
    /// `float64[36] covariance`.
    #[serde(with = "fixed_array")]
    pub covariance: [f64; 36],
}

impl Default for PoseWithCovariance {
    fn default() -> Self {
        Self {
            pose: Pose::default(),
            covariance: [0.0; 36],
        }
    }
}

/// `geometry_msgs/PoseWithCovarianceStamped`: a pose with covariance and a header.
#[derive(Serialize, Deserialize, Clone, Debug, PartialEq, Default)]
pub struct PoseWithCovarianceStamped {
    /// `std_msgs/Header header`.
    pub header: Header,
    /// `PoseWithCovariance pose`.
    pub pose: PoseWithCovariance,
}

/// `geometry_msgs/TwistWithCovariance`: a twist with a 6x6 row-major covariance.
#[derive(Serialize, Deserialize, Clone, Copy, Debug, PartialEq)]
pub struct TwistWithCovariance {
    /// `Twist twist`.
    pub twist: Twist,
    /// `float64[36] covariance`.
    #[serde(with = "fixed_array")]
    pub covariance: [f64; 36],
}

impl Default for TwistWithCovariance {
    fn default() -> Self {
        Self {
            twist: Twist::default(),
            covariance: [0.0; 36],
        }
    }
}

/// `geometry_msgs/Transform`: translation and rotation from one frame to another.
#[derive(Serialize, Deserialize, Clone, Copy, Debug, PartialEq, Default)]
pub struct Transform {
    /// `Vector3 translation`.
    pub translation: Vector3,
    /// `Quaternion rotation`.
    pub rotation: Quaternion,
}

/// `geometry_msgs/TransformStamped`: the transform from `header.frame_id` to
/// `child_frame_id`.
#[derive(Serialize, Deserialize, Clone, Debug, PartialEq, Default)]
pub struct TransformStamped {
    /// `std_msgs/Header header`.
    pub header: Header,
    /// `string child_frame_id`.
    pub child_frame_id: String,
    /// `Transform transform`.
    pub transform: Transform,
}

crate::ros_type!("geometry_msgs":
    Point => "Point",
    Vector3 => "Vector3",
    Quaternion => "Quaternion",
    Pose => "Pose",
    PoseStamped => "PoseStamped",
    PointStamped => "PointStamped",
    Twist => "Twist",
    PoseWithCovariance => "PoseWithCovariance",
    PoseWithCovarianceStamped => "PoseWithCovarianceStamped",
    TwistWithCovariance => "TwistWithCovariance",
    Transform => "Transform",
    TransformStamped => "TransformStamped",
);

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::FRAC_PI_2;

    fn close(a: Quaternion, b: Quaternion) -> bool {
        [a.x - b.x, a.y - b.y, a.z - b.z, a.w - b.w]
            .iter()
            .all(|d| d.abs() < 1e-12)
    }

    #[test]
    fn defaults_follow_the_msg_file() {
        assert_eq!(Quaternion::default(), Quaternion::IDENTITY);
        assert_eq!(Pose::default().orientation.w, 1.0);
        assert_eq!(PoseWithCovariance::default().covariance, [0.0; 36]);
    }

    #[test]
    fn yaw_quaternion() {
        let q = Quaternion::from_yaw(FRAC_PI_2);
        let h = std::f64::consts::FRAC_1_SQRT_2;
        assert!(close(
            q,
            Quaternion {
                x: 0.0,
                y: 0.0,
                z: h,
                w: h
            }
        ));
        assert!((q.yaw() - FRAC_PI_2).abs() < 1e-12);
        assert!(close(Quaternion::from_yaw(0.0), Quaternion::IDENTITY));
        assert!((Quaternion::from_yaw(-3.0).yaw() + 3.0).abs() < 1e-12);
    }

    #[test]
    fn rpy_quaternion() {
        assert!(close(
            Quaternion::from_rpy(0.0, 0.0, 0.7),
            Quaternion::from_yaw(0.7)
        ));
        let h = std::f64::consts::FRAC_1_SQRT_2;
        let r = Quaternion::from_rpy(FRAC_PI_2, 0.0, 0.0);
        assert!(close(
            r,
            Quaternion {
                x: h,
                y: 0.0,
                z: 0.0,
                w: h
            }
        ));
        let p = Quaternion::from_rpy(0.0, FRAC_PI_2, 0.0);
        assert!(close(
            p,
            Quaternion {
                x: 0.0,
                y: h,
                z: 0.0,
                w: h
            }
        ));
        // q_z(0.3) * q_y(0.2) * q_x(0.1), multiplied out independently in Python.
        let q = Quaternion::from_rpy(0.1, 0.2, 0.3);
        let expect = Quaternion {
            x: 0.034_270_798_550_482_096,
            y: 0.106_020_511_061_795_62,
            z: 0.143_572_175_027_391_9,
            w: 0.983_347_443_256_355_8,
        };
        assert!(close(q, expect), "{q:?}");
        assert!((q.yaw() - 0.3).abs() < 1e-12);
    }

    /// nalgebra's conversions agree with the half-angle formulas written out by hand
    /// (`q = (0, 0, sin(yaw / 2), cos(yaw / 2))`, `yaw = atan2(2 (w z + x y),
    /// 1 - 2 (y^2 + z^2))`) within 1e-12, over a full turn and beyond, +-pi included.
    #[test]
    fn yaw_conversions_match_the_half_angle_formulas() {
        use std::f64::consts::PI;
        let mut yaws: Vec<f64> = (-2000..=2000).map(|k| k as f64 * 0.0025 * PI).collect();
        yaws.extend([
            PI,
            -PI,
            0.0,
            -0.0,
            PI - 1e-15,
            -PI + 1e-15,
            1e-300,
            7.0,
            -7.0,
        ]);
        for yaw in yaws {
            let q = Quaternion::from_yaw(yaw);
            let (s, c) = (yaw * 0.5).sin_cos();
            let by_hand = Quaternion {
                x: 0.0,
                y: 0.0,
                z: s,
                w: c,
            };
            assert!(close(q, by_hand), "{yaw}: {q:?}");
            let yaw_by_hand =
                (2.0 * (q.w * q.z + q.x * q.y)).atan2(1.0 - 2.0 * (q.y * q.y + q.z * q.z));
            assert!((q.yaw() - yaw_by_hand).abs() < 1e-12, "{yaw}");
        }
        let zero = Quaternion {
            x: 0.0,
            y: 0.0,
            z: 0.0,
            w: 0.0,
        };
        assert_eq!(zero.yaw(), 0.0);
    }
}
