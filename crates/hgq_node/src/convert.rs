//! Conversions between the ROS messages of hgq_msgs and the plain types of
//! hgq_core (points are `nalgebra::Vector3<f64>` in metres, ENU, REP-103/105):
//! Odometry (both ways), Path <-> points, PointCloud2 <-> sonar detections and
//! obstacle estimates, Twist, and the RViz markers / occupancy grid the
//! planners publish. Decoding never panics: malformed input is an error that
//! names what was wrong.

use hgq_core::obstacle::ObstacleEstimate;
use hgq_core::viz::FieldSlice;
use hgq_core::world::Point;
use hgq_msgs::builtin_interfaces::Time;
use hgq_msgs::geometry_msgs::{self as gm, Pose, PoseStamped, Quaternion, Twist};
use hgq_msgs::nav_msgs::{MapMetaData, OccupancyGrid, Odometry, Path};
use hgq_msgs::sensor_msgs::PointCloud2;
use hgq_msgs::std_msgs::{ColorRGBA, Header};
use hgq_msgs::visualization_msgs::Marker;
use hgq_msgs::CloudError;
use nalgebra::{Matrix3, Vector3};

/// Fields of a sonar detection cloud (`/sonar/detections`, frame `base_link`).
pub const DETECTION_FIELDS: [&str; 4] = ["x", "y", "z", "sigma"];
/// Fields of an obstacle cloud (`/hgq/obstacles`, frame `map`).
pub const OBSTACLE_FIELDS: [&str; 5] = ["x", "y", "z", "sigma", "hits"];

/// Why a message could not be turned into hgq_core types.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ConvertError {
    /// Some number is NaN or infinite.
    #[error("{what} is not finite: {values:?}")]
    NotFinite {
        /// Which part of the message.
        what: &'static str,
        /// The offending values.
        values: Vec<f64>,
    },
    /// The point cloud is malformed.
    #[error("point cloud: {0}")]
    Cloud(#[from] CloudError),
    /// The point cloud declares no fields at all (e.g. a default-constructed
    /// message).
    #[error("point cloud has no fields (expected {0})")]
    NoFields(&'static str),
    /// A value is out of its range (e.g. a negative variance).
    #[error("{0}")]
    Range(String),
    /// A point cloud with more points than its topic can hold
    /// ([`crate::limits`]).
    #[error("point cloud of {points} points, more than the {max} this topic takes")]
    TooManyPoints {
        /// `width * height`.
        points: u64,
        /// The topic's limit.
        max: usize,
    },
    /// No static transform from the message's frame to the one hgq needs.
    #[error("no /tf_static transform from frame {from:?} to {to:?}")]
    NoTransform {
        /// The message's `header.frame_id`.
        from: String,
        /// The frame it is needed in.
        to: String,
    },
    /// The message is in a frame hgq does not take it in.
    #[error("frame {got:?} is not {expected}")]
    Frame {
        /// The frame hgq takes it in.
        expected: &'static str,
        /// The message's `header.frame_id`.
        got: String,
    },
}

impl ConvertError {
    /// A short, stable key per cause, for [`crate::ErrorLatch`] (one log line
    /// per cause, not per message).
    pub fn key(&self) -> &'static str {
        match self {
            ConvertError::NotFinite { what, .. } => what,
            ConvertError::Range(_) => "range",
            ConvertError::Frame { .. } => "frame",
            ConvertError::NoTransform { .. } => "no_transform",
            ConvertError::NoFields(_) => "cloud_no_fields",
            ConvertError::TooManyPoints { .. } => "cloud_too_many_points",
            ConvertError::Cloud(c) => match c {
                CloudError::MissingField(_) => "cloud_missing_field",
                CloudError::UnsupportedDatatype { .. } => "cloud_datatype",
                CloudError::UnsupportedCount { .. } => "cloud_count",
                CloudError::BigEndian => "cloud_big_endian",
                CloudError::FieldOutOfPoint { .. } => "cloud_field_out_of_point",
                CloudError::ZeroPointStep(_) => "cloud_zero_point_step",
                CloudError::RowStep { .. } => "cloud_row_step",
                CloudError::DataTooShort { .. } => "cloud_data_too_short",
                CloudError::RowLength { .. } => "cloud_row_length",
                CloudError::TooLarge => "cloud_too_large",
            },
        }
    }
}

/// hgq_core point -> `geometry_msgs/Point`.
pub fn to_msg_point(p: &Point) -> gm::Point {
    gm::Point::new(p.x, p.y, p.z)
}

/// `geometry_msgs/Point` -> hgq_core point.
pub fn from_msg_point(p: &gm::Point) -> Point {
    Point::new(p.x, p.y, p.z)
}

/// A vector -> `geometry_msgs/Vector3`.
pub fn to_msg_vector(v: &Vector3<f64>) -> gm::Vector3 {
    gm::Vector3::new(v.x, v.y, v.z)
}

/// `geometry_msgs/Vector3` -> a vector.
pub fn from_msg_vector(v: &gm::Vector3) -> Vector3<f64> {
    Vector3::new(v.x, v.y, v.z)
}

// ---------------------------------------------------------------------------
// Odometry

/// What hgq uses of `nav_msgs/Odometry`: the pose in `header.frame_id`
/// (normally `map`/`odom`) and the velocity in `child_frame_id` (`base_link`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OdomState {
    /// Position, m.
    pub position: Point,
    /// Yaw about z, rad.
    pub yaw: f64,
    /// Position covariance (x, y, z block of the pose covariance), m^2.
    pub position_cov: Matrix3<f64>,
    /// Linear velocity in the body frame, m/s.
    pub velocity_body: Vector3<f64>,
    /// Yaw rate, rad/s.
    pub yaw_rate: f64,
}

impl OdomState {
    /// The position variance a sonar scan taken at this pose inherits
    /// ([`hgq_core::mission::position_variance`]: the trace over `dims`), m^2.
    pub fn position_var(&self, dims: usize) -> f64 {
        hgq_core::mission::position_variance(&self.position_cov, dims)
    }
}

/// `nav_msgs/Odometry` -> [`OdomState`]. Errors when the position, orientation
/// or velocity is not finite, the quaternion is zero, or the position
/// covariance is not finite.
pub fn odometry_from_msg(m: &Odometry) -> Result<OdomState, ConvertError> {
    let p = &m.pose.pose.position;
    let q = &m.pose.pose.orientation;
    let pv = [p.x, p.y, p.z];
    if !pv.iter().all(|v| v.is_finite()) {
        return Err(ConvertError::NotFinite {
            what: "odometry_position",
            values: pv.to_vec(),
        });
    }
    let qv = [q.x, q.y, q.z, q.w];
    if !qv.iter().all(|v| v.is_finite()) || qv.iter().all(|v| *v == 0.0) {
        return Err(ConvertError::NotFinite {
            what: "odometry_orientation",
            values: qv.to_vec(),
        });
    }
    let mut cov = Matrix3::zeros();
    for r in 0..3 {
        for c in 0..3 {
            cov[(r, c)] = m.pose.covariance[r * 6 + c];
        }
    }
    if !cov.iter().all(|v| v.is_finite()) {
        return Err(ConvertError::NotFinite {
            what: "odometry_covariance",
            values: cov.iter().copied().collect(),
        });
    }
    let l = &m.twist.twist.linear;
    let wz = m.twist.twist.angular.z;
    let tv = [l.x, l.y, l.z, wz];
    if !tv.iter().all(|v| v.is_finite()) {
        return Err(ConvertError::NotFinite {
            what: "odometry_twist",
            values: tv.to_vec(),
        });
    }
    Ok(OdomState {
        position: from_msg_point(p),
        yaw: q.yaw(),
        position_cov: cov,
        velocity_body: from_msg_vector(l),
        yaw_rate: wz,
    })
}

/// [`OdomState`] -> `nav_msgs/Odometry` (pose in `header.frame_id`, twist in
/// `child_frame_id`). Only the position block of the pose covariance and nothing
/// of the twist covariance is filled.
pub fn odometry_to_msg(header: Header, child_frame_id: &str, s: &OdomState) -> Odometry {
    let mut m = Odometry {
        header,
        child_frame_id: child_frame_id.to_string(),
        ..Default::default()
    };
    m.pose.pose.position = to_msg_point(&s.position);
    m.pose.pose.orientation = Quaternion::from_yaw(s.yaw);
    for r in 0..3 {
        for c in 0..3 {
            m.pose.covariance[r * 6 + c] = s.position_cov[(r, c)];
        }
    }
    m.twist.twist.linear = to_msg_vector(&s.velocity_body);
    m.twist.twist.angular.z = s.yaw_rate;
    m
}

// ---------------------------------------------------------------------------
// Path

/// Points -> `nav_msgs/Path`; each pose is stamped with the header and oriented
/// along the segment leaving it (the last along the one reaching it).
pub fn path_to_msg(header: Header, points: &[Point]) -> Path {
    let n = points.len();
    let poses = points
        .iter()
        .enumerate()
        .map(|(i, p)| {
            let d = if i + 1 < n {
                points[i + 1] - p
            } else if i > 0 {
                p - points[i - 1]
            } else {
                Vector3::zeros()
            };
            let yaw = if d.x == 0.0 && d.y == 0.0 {
                0.0
            } else {
                d.y.atan2(d.x)
            };
            PoseStamped {
                header: header.clone(),
                pose: Pose {
                    position: to_msg_point(p),
                    orientation: Quaternion::from_yaw(yaw),
                },
            }
        })
        .collect();
    Path { header, poses }
}

/// `nav_msgs/Path` -> its positions (orientations dropped). Errors on a
/// non-finite position.
pub fn path_points(path: &Path) -> Result<Vec<Point>, ConvertError> {
    path.poses
        .iter()
        .map(|ps| {
            let p = &ps.pose.position;
            if [p.x, p.y, p.z].iter().all(|v| v.is_finite()) {
                Ok(from_msg_point(p))
            } else {
                Err(ConvertError::NotFinite {
                    what: "path_position",
                    values: vec![p.x, p.y, p.z],
                })
            }
        })
        .collect()
}

/// `geometry_msgs/PoseStamped` -> its position (a goal); errors when not finite.
pub fn pose_position(p: &PoseStamped) -> Result<Point, ConvertError> {
    let q = &p.pose.position;
    if [q.x, q.y, q.z].iter().all(|v| v.is_finite()) {
        Ok(from_msg_point(q))
    } else {
        Err(ConvertError::NotFinite {
            what: "pose_position",
            values: vec![q.x, q.y, q.z],
        })
    }
}

// ---------------------------------------------------------------------------
// Point clouds

pub use hgq_core::mission::Detection;

/// Detections -> `sensor_msgs/PointCloud2` with fields x y z sigma (FLOAT32).
pub fn detections_to_cloud(header: Header, detections: &[Detection]) -> PointCloud2 {
    let rows: Vec<Vec<f32>> = detections
        .iter()
        .map(|d| {
            let p = &d.point;
            vec![p.x as f32, p.y as f32, p.z as f32, d.sigma as f32]
        })
        .collect();
    PointCloud2::from_points(header, &DETECTION_FIELDS, &rows)
        .expect("rows have one value per field")
}

/// Refuses a cloud of more than `max` points (`width * height`) before any is
/// decoded: the byte limit of a subscription bounds the data, this bounds the
/// per-point work and memory (points may overlap in a hostile layout).
pub fn check_points(cloud: &PointCloud2, max: usize) -> Result<(), ConvertError> {
    let points = cloud.width as u64 * cloud.height as u64;
    if points > max as u64 {
        return Err(ConvertError::TooManyPoints { points, max });
    }
    Ok(())
}

/// A sonar scan as both planners take it (`/sonar/detections`): in the base frame
/// (or empty), or in a frame `/tf_static` connects to it (an off-centre
/// `sonar_link`), whose points are carried into the base frame; then
/// [`cloud_to_detections`]. At most [`crate::limits::MAX_SCAN_POINTS`] points.
pub fn sonar_scan(
    cloud: &PointCloud2,
    frames: &crate::frames::Frames,
) -> Result<Vec<Detection>, ConvertError> {
    check_points(cloud, crate::limits::MAX_SCAN_POINTS)?;
    let frame = cloud.header.frame_id.as_str();
    let Some(to_base) = frames.to_base(frame) else {
        return Err(ConvertError::NoTransform {
            from: frame.to_string(),
            to: frames.base.clone(),
        });
    };
    let mut d = cloud_to_detections(cloud)?;
    if to_base != nalgebra::Isometry3::identity() {
        for x in &mut d {
            x.point = (to_base * nalgebra::Point3::from(x.point)).coords;
        }
    }
    Ok(d)
}

/// `sensor_msgs/PointCloud2` with fields x y z sigma (any order, FLOAT32 or
/// FLOAT64, other fields ignored) -> detections. Malformed clouds (missing
/// fields, truncated data, ...) are errors; points with non-finite values are
/// KEPT (the planner counts and skips them).
pub fn cloud_to_detections(cloud: &PointCloud2) -> Result<Vec<Detection>, ConvertError> {
    if cloud.fields.is_empty() {
        return Err(ConvertError::NoFields("x y z sigma"));
    }
    let rows = cloud.decode(&DETECTION_FIELDS)?;
    Ok(rows
        .into_iter()
        .map(|r| Detection {
            point: Point::new(r[0] as f64, r[1] as f64, r[2] as f64),
            sigma: r[3] as f64,
        })
        .collect())
}

/// Obstacle estimates of the chart's frame moved into the global frame
/// (`frames`), as block_planner publishes them.
pub fn obstacles_to_global(
    frames: &crate::frames::Frames,
    obstacles: &[ObstacleEstimate],
) -> Vec<ObstacleEstimate> {
    obstacles
        .iter()
        .map(|o| {
            let mut g = *o;
            g.mean = frames.to_global(&o.mean);
            g
        })
        .collect()
}

/// Obstacle estimates -> `sensor_msgs/PointCloud2` with fields x y z sigma hits
/// (sigma = sqrt(var), FLOAT32).
pub fn obstacles_to_cloud(header: Header, obstacles: &[ObstacleEstimate]) -> PointCloud2 {
    let rows: Vec<Vec<f32>> = obstacles
        .iter()
        .map(|o| {
            vec![
                o.mean.x as f32,
                o.mean.y as f32,
                o.mean.z as f32,
                o.var.max(0.0).sqrt() as f32,
                o.hits as f32,
            ]
        })
        .collect();
    PointCloud2::from_points(header, &OBSTACLE_FIELDS, &rows)
        .expect("rows have one value per field")
}

/// `sensor_msgs/PointCloud2` with fields x y z sigma hits -> obstacle estimates
/// (var = sigma^2). Malformed clouds are errors; points that are not finite or
/// have a negative sigma are dropped and reported in the second value.
pub fn cloud_to_obstacles(
    cloud: &PointCloud2,
) -> Result<(Vec<ObstacleEstimate>, usize), ConvertError> {
    if cloud.fields.is_empty() {
        return Err(ConvertError::NoFields("x y z sigma hits"));
    }
    let rows = cloud.decode(&OBSTACLE_FIELDS)?;
    let mut dropped = 0;
    let mut out = Vec::with_capacity(rows.len());
    for r in rows {
        if !r.iter().all(|v| v.is_finite()) || r[3] < 0.0 || r[4] < 0.0 {
            dropped += 1;
            continue;
        }
        out.push(ObstacleEstimate {
            mean: Point::new(r[0] as f64, r[1] as f64, r[2] as f64),
            var: (r[3] as f64).powi(2),
            hits: r[4].round().min(u32::MAX as f32) as u32,
        });
    }
    Ok((out, dropped))
}

// ---------------------------------------------------------------------------
// Twist

/// A body-frame velocity command -> `geometry_msgs/Twist`.
pub fn twist(linear_body: &Vector3<f64>, yaw_rate: f64) -> Twist {
    let mut t = Twist {
        linear: to_msg_vector(linear_body),
        ..Default::default()
    };
    t.angular.z = yaw_rate;
    t
}

/// `geometry_msgs/Twist` -> (linear, angular) in its frame; errors when not finite.
pub fn from_twist(t: &Twist) -> Result<(Vector3<f64>, Vector3<f64>), ConvertError> {
    let l = from_msg_vector(&t.linear);
    let a = from_msg_vector(&t.angular);
    if l.iter().chain(a.iter()).all(|v| v.is_finite()) {
        Ok((l, a))
    } else {
        Err(ConvertError::NotFinite {
            what: "twist",
            values: l.iter().chain(a.iter()).copied().collect(),
        })
    }
}

// ---------------------------------------------------------------------------
// Markers and grids

fn marker(header: &Header, ns: &str, id: i32, marker_type: i32, color: ColorRGBA) -> Marker {
    Marker {
        header: header.clone(),
        ns: ns.to_string(),
        id,
        marker_type,
        action: Marker::ADD,
        pose: Pose::default(),
        color,
        ..Default::default()
    }
}

/// A marker that clears every marker of the display (put it first in an array
/// that replaces the previous one).
pub fn delete_all_marker(header: &Header) -> Marker {
    Marker {
        header: header.clone(),
        action: Marker::DELETEALL,
        ..Default::default()
    }
}

/// A LINE_LIST of `segments`, `width` m wide.
pub fn line_list_marker(
    header: &Header,
    ns: &str,
    id: i32,
    segments: &[(Point, Point)],
    width: f64,
    color: ColorRGBA,
) -> Marker {
    let mut m = marker(header, ns, id, Marker::LINE_LIST, color);
    m.scale.x = width;
    m.points = segments
        .iter()
        .flat_map(|(a, b)| [to_msg_point(a), to_msg_point(b)])
        .collect();
    m
}

/// A LINE_STRIP through `points`, `width` m wide.
pub fn line_strip_marker(
    header: &Header,
    ns: &str,
    id: i32,
    points: &[Point],
    width: f64,
    color: ColorRGBA,
) -> Marker {
    let mut m = marker(header, ns, id, Marker::LINE_STRIP, color);
    m.scale.x = width;
    m.points = points.iter().map(to_msg_point).collect();
    m
}

/// A CUBE centred at `center` with edge lengths `size`.
pub fn cube_marker(
    header: &Header,
    ns: &str,
    id: i32,
    center: &Point,
    size: &Vector3<f64>,
    color: ColorRGBA,
) -> Marker {
    let mut m = marker(header, ns, id, Marker::CUBE, color);
    m.pose.position = to_msg_point(center);
    m.scale = to_msg_vector(size);
    m
}

/// A [`FieldSlice`] -> `nav_msgs/OccupancyGrid` with its origin at (0, 0, z).
pub fn occupancy_grid(header: Header, slice: &FieldSlice, load_time: Time) -> OccupancyGrid {
    OccupancyGrid {
        header,
        info: MapMetaData {
            map_load_time: load_time,
            resolution: slice.resolution as f32,
            width: slice.width as u32,
            height: slice.height as u32,
            origin: Pose {
                position: gm::Point::new(0.0, 0.0, slice.z),
                orientation: Quaternion::IDENTITY,
            },
        },
        data: slice.data.clone(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use hgq_msgs::sensor_msgs::PointField;

    fn h(frame: &str) -> Header {
        Header::new(frame, Time::new(1, 2))
    }

    #[test]
    fn odometry_round_trip() {
        let s = OdomState {
            position: Point::new(1.0, 2.0, -3.0),
            yaw: 0.7,
            position_cov: Matrix3::new(0.1, 0.01, 0.0, 0.01, 0.2, 0.0, 0.0, 0.0, 0.3),
            velocity_body: Vector3::new(0.5, -0.1, 0.0),
            yaw_rate: 0.2,
        };
        let m = odometry_to_msg(h("map"), "base_link", &s);
        assert_eq!(m.header.frame_id, "map");
        assert_eq!(m.child_frame_id, "base_link");
        assert_eq!(m.pose.covariance[7], 0.2);
        assert_eq!(m.pose.covariance[1], 0.01);
        let back = odometry_from_msg(&m).unwrap();
        assert_eq!(back.position, s.position);
        assert!((back.yaw - 0.7).abs() < 1e-12);
        assert_eq!(back.position_cov, s.position_cov);
        assert_eq!(back.velocity_body, s.velocity_body);
        assert_eq!(back.yaw_rate, 0.2);
        assert!((back.position_var(2) - 0.15).abs() < 1e-12);
        assert!((back.position_var(3) - 0.2).abs() < 1e-12);
    }

    #[test]
    fn odometry_refuses_nan_and_floors_zero_covariance() {
        let mut m = Odometry::default();
        let ok = odometry_from_msg(&m).unwrap();
        assert_eq!(
            hgq_core::mission::messages::odometry_covariance(&ok.position_cov)[(0, 0)],
            1e-4
        );
        assert_eq!(ok.position_var(2), 0.0);
        m.pose.pose.position.x = f64::NAN;
        let e = odometry_from_msg(&m).unwrap_err();
        assert_eq!(e.key(), "odometry_position");
        let mut m = Odometry::default();
        m.pose.pose.orientation = Quaternion {
            x: 0.0,
            y: 0.0,
            z: 0.0,
            w: 0.0,
        };
        assert_eq!(
            odometry_from_msg(&m).unwrap_err().key(),
            "odometry_orientation"
        );
        let mut m = Odometry::default();
        m.pose.covariance[0] = f64::INFINITY;
        assert_eq!(
            odometry_from_msg(&m).unwrap_err().key(),
            "odometry_covariance"
        );
        let mut m = Odometry::default();
        m.twist.twist.linear.y = f64::NAN;
        assert_eq!(odometry_from_msg(&m).unwrap_err().key(), "odometry_twist");
    }

    #[test]
    fn path_round_trip_and_orientation() {
        let pts = vec![
            Point::new(0.5, 0.5, 0.0),
            Point::new(1.5, 0.5, 0.0),
            Point::new(1.5, 1.5, 0.0),
        ];
        let m = path_to_msg(h("map"), &pts);
        assert_eq!(m.poses.len(), 3);
        assert_eq!(m.poses[1].header.frame_id, "map");
        assert!((m.poses[0].pose.orientation.yaw()).abs() < 1e-12);
        assert!((m.poses[1].pose.orientation.yaw() - std::f64::consts::FRAC_PI_2).abs() < 1e-12);
        assert!((m.poses[2].pose.orientation.yaw() - std::f64::consts::FRAC_PI_2).abs() < 1e-12);
        assert_eq!(path_points(&m).unwrap(), pts);
        assert!(path_to_msg(h("map"), &[]).poses.is_empty());
        let mut bad = m.clone();
        bad.poses[2].pose.position.y = f64::NAN;
        assert!(path_points(&bad).is_err());
        assert!(pose_position(&bad.poses[2]).is_err());
        assert_eq!(pose_position(&m.poses[0]).unwrap(), pts[0]);
    }

    #[test]
    fn detections_round_trip_and_errors() {
        let det = |x, y, z, sigma| Detection {
            point: Point::new(x, y, z),
            sigma,
        };
        let d = vec![det(1.0, -2.0, 0.5, 0.25), det(3.0, 0.0, 0.0, 0.1)];
        let c = detections_to_cloud(h("base_link"), &d);
        assert_eq!(c.width, 2);
        let back = cloud_to_detections(&c).unwrap();
        assert_eq!(back.len(), 2);
        assert!((back[0].point - d[0].point).norm() < 1e-6 && (back[1].sigma - 0.1).abs() < 1e-6);
        // Empty but well-formed: a scan with nothing seen.
        let empty = detections_to_cloud(h("base_link"), &[]);
        assert!(cloud_to_detections(&empty).unwrap().is_empty());
        // No fields at all (a default message).
        let e = cloud_to_detections(&PointCloud2::default()).unwrap_err();
        assert_eq!(e.key(), "cloud_no_fields");
        // Wrong fields.
        let wrong =
            PointCloud2::from_points(h("base_link"), &["a", "b"], &[vec![1.0, 2.0]]).unwrap();
        assert_eq!(
            cloud_to_detections(&wrong).unwrap_err().key(),
            "cloud_missing_field"
        );
        // Truncated data.
        let mut short = c.clone();
        short.data.truncate(5);
        assert_eq!(
            cloud_to_detections(&short).unwrap_err().key(),
            "cloud_data_too_short"
        );
        // Integer field.
        let mut int = c.clone();
        int.fields[3].datatype = PointField::UINT8;
        assert_eq!(
            cloud_to_detections(&int).unwrap_err().key(),
            "cloud_datatype"
        );
        // More points than a scan takes: refused before decoding.
        let mut big = c.clone();
        big.width = crate::limits::MAX_SCAN_POINTS as u32 + 1;
        assert_eq!(
            sonar_scan(&big, &crate::frames::Frames::default())
                .unwrap_err()
                .key(),
            "cloud_too_many_points"
        );
        assert!(check_points(&c, 2).is_ok() && check_points(&c, 1).is_err());
        // NaN points are kept for the planner to count.
        let nan = detections_to_cloud(h("base_link"), &[det(f64::NAN, 0.0, 0.0, 0.1)]);
        assert!(cloud_to_detections(&nan).unwrap()[0].point.x.is_nan());
    }

    #[test]
    fn obstacles_round_trip() {
        let o = vec![
            ObstacleEstimate {
                mean: Point::new(5.0, 6.0, 0.0),
                var: 0.04,
                hits: 7,
            },
            ObstacleEstimate::exact(Point::new(1.0, 1.0, 0.0)),
        ];
        let c = obstacles_to_cloud(h("map"), &o);
        let names: Vec<&str> = c.fields.iter().map(|f| f.name.as_str()).collect();
        assert_eq!(names, OBSTACLE_FIELDS);
        let (back, dropped) = cloud_to_obstacles(&c).unwrap();
        assert_eq!(dropped, 0);
        assert_eq!(back.len(), 2);
        assert!((back[0].var - 0.04).abs() < 1e-7 && back[0].hits == 7);
        assert_eq!(back[1].var, 0.0);
        let bad = PointCloud2::from_points(
            h("map"),
            &OBSTACLE_FIELDS,
            &[
                vec![f32::NAN, 0.0, 0.0, 0.1, 1.0],
                vec![1.0, 1.0, 0.0, -1.0, 1.0],
            ],
        )
        .unwrap();
        assert_eq!(cloud_to_obstacles(&bad).unwrap(), (vec![], 2));
        assert!(cloud_to_obstacles(&detections_to_cloud(h("map"), &[])).is_err());
    }

    #[test]
    fn twist_round_trip() {
        let t = twist(&Vector3::new(0.5, 0.1, -0.2), 0.3);
        assert_eq!(t.angular.z, 0.3);
        let (l, a) = from_twist(&t).unwrap();
        assert_eq!(l, Vector3::new(0.5, 0.1, -0.2));
        assert_eq!(a, Vector3::new(0.0, 0.0, 0.3));
        let mut bad = t;
        bad.angular.x = f64::NAN;
        assert!(from_twist(&bad).is_err());
    }

    #[test]
    fn markers_and_grid() {
        let hd = h("map");
        let c = ColorRGBA::new(1.0, 0.0, 0.0, 1.0);
        let segs = [(Point::new(0.0, 0.0, 0.0), Point::new(1.0, 0.0, 0.0))];
        let m = line_list_marker(&hd, "blocks", 0, &segs, 0.05, c);
        assert_eq!(
            (m.marker_type, m.points.len(), m.scale.x),
            (Marker::LINE_LIST, 2, 0.05)
        );
        let s = line_strip_marker(
            &hd,
            "p",
            3,
            &[Point::zeros(), Point::x(), Point::y()],
            0.1,
            c,
        );
        assert_eq!(
            (s.marker_type, s.id, s.points.len()),
            (Marker::LINE_STRIP, 3, 3)
        );
        let q = cube_marker(
            &hd,
            "r",
            1,
            &Point::new(1.0, 2.0, 0.0),
            &Vector3::new(3.0, 3.0, 0.1),
            c,
        );
        assert_eq!(q.marker_type, Marker::CUBE);
        assert_eq!(q.pose.position.y, 2.0);
        assert_eq!(q.pose.orientation.w, 1.0);
        assert_eq!(delete_all_marker(&hd).action, Marker::DELETEALL);
        let slice = FieldSlice {
            width: 2,
            height: 1,
            resolution: 0.5,
            z: 1.5,
            min: 0.0,
            max: 1.0,
            data: vec![0, 100],
        };
        let g = occupancy_grid(hd, &slice, Time::default());
        assert_eq!(
            (g.info.width, g.info.height, g.info.resolution),
            (2, 1, 0.5)
        );
        assert_eq!(g.info.origin.position.z, 1.5);
        assert_eq!(g.data, vec![0, 100]);
    }
}
