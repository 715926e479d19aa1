//! ROS messages <-> hgq_sim values for obstacle_sensor (pure; unit tested).

use hgq_core::World;
use hgq_msgs::builtin_interfaces::Time;
use hgq_msgs::geometry_msgs::{
    Point as PointMsg, Pose, Quaternion, Transform, TransformStamped, Vector3,
    Vector3 as Vector3Msg,
};
use hgq_msgs::nav_msgs::Odometry as OdometryMsg;
use hgq_msgs::sensor_msgs::PointCloud2;
use hgq_msgs::std_msgs::{ColorRGBA, Header};
use hgq_msgs::tf2_msgs::TFMessage;
use hgq_msgs::visualization_msgs::{Marker, MarkerArray};
use hgq_node::convert;
use hgq_sim::vehicle::rotate_z;
use hgq_sim::{Detection, VehicleState};

/// The true state from `/auv/ground_truth` (frame map; twist in base_link), or why
/// it is unusable.
pub fn truth(m: &OdometryMsg) -> Result<VehicleState, String> {
    let o = convert::odometry_from_msg(m)
        .map_err(|e| format!("ground truth at {:?} unusable: {e}", m.header.stamp))?;
    Ok(VehicleState {
        position: o.position,
        yaw: o.yaw,
        velocity: rotate_z(&o.velocity_body, o.yaw),
        yaw_rate: o.yaw_rate,
    })
}

/// Where the sonar sits on the vehicle: its frame and its position in
/// `base_link` (no rotation), m.
#[derive(Debug, Clone, PartialEq)]
pub struct Mount {
    pub frame: String,
    pub offset: [f64; 3],
}

impl Mount {
    /// `/tf_static`: `base_link -> frame`.
    pub fn tf_static(&self, stamp: Time) -> TFMessage {
        TFMessage {
            transforms: vec![TransformStamped {
                header: Header::new("base_link", stamp),
                child_frame_id: self.frame.clone(),
                transform: Transform {
                    translation: Vector3::new(self.offset[0], self.offset[1], self.offset[2]),
                    rotation: Quaternion::IDENTITY,
                },
            }],
        }
    }
}

/// Detections (base_link) as a cloud with fields x y z sigma in the sonar's own
/// frame (`mount`): each point less the mount's offset.
pub fn detections(d: &[Detection], stamp: Time, mount: &Mount) -> PointCloud2 {
    let off = hgq_core::Point::new(mount.offset[0], mount.offset[1], mount.offset[2]);
    let in_sonar: Vec<Detection> = d
        .iter()
        .map(|x| Detection {
            point: x.point - off,
            sigma: x.sigma,
        })
        .collect();
    convert::detections_to_cloud(Header::new(&mount.frame, stamp), &in_sonar)
}

/// `/sim/obstacles`: one CUBE_LIST marker (ns `true_obstacles`, id 0, frame map) of
/// every true obstacle cell, cubes of the cell size.
pub fn obstacle_markers(world: &World, stamp: Time) -> MarkerArray {
    let g = &world.grid;
    let r = g.resolution;
    let points = world
        .obstacle_cells()
        .into_iter()
        .map(|c| {
            let p = g.center(c);
            PointMsg::new(p.x, p.y, p.z)
        })
        .collect();
    MarkerArray {
        markers: vec![Marker {
            header: Header::new("map", stamp),
            ns: "true_obstacles".into(),
            id: 0,
            marker_type: Marker::CUBE_LIST,
            action: Marker::ADD,
            pose: Pose::default(),
            scale: Vector3Msg::new(r, r, r),
            color: ColorRGBA::new(0.45, 0.3, 0.2, 0.9),
            points,
            ..Marker::default()
        }],
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use hgq_core::Point;
    use hgq_core::{Cell, Grid};

    #[test]
    fn truth_from_ground_truth() {
        let mut m = OdometryMsg::default();
        m.pose.pose.position = PointMsg::new(1.0, 2.0, 0.0);
        m.pose.pose.orientation = Quaternion::from_yaw(std::f64::consts::FRAC_PI_2);
        m.twist.twist.linear.x = 1.0; // forward = north
        let s = truth(&m).unwrap();
        assert!((s.yaw - std::f64::consts::FRAC_PI_2).abs() < 1e-12);
        assert!(s.velocity.x.abs() < 1e-12 && (s.velocity.y - 1.0).abs() < 1e-12);
        m.pose.pose.position.x = f64::NAN;
        assert!(truth(&m).is_err());
    }

    #[test]
    fn cloud_fields_and_frame() {
        let d = [Detection {
            point: Point::new(2.0, -0.5, 0.0),
            sigma: 0.14,
        }];
        let at_centre = Mount {
            frame: "base_link".into(),
            offset: [0.0; 3],
        };
        let c = detections(&d, Time::new(3, 0), &at_centre);
        assert_eq!(c.header.frame_id, "base_link");
        let names: Vec<_> = c.fields.iter().map(|f| f.name.as_str()).collect();
        assert_eq!(names, convert::DETECTION_FIELDS);
        let rows = c.decode(&convert::DETECTION_FIELDS).unwrap();
        assert_eq!(rows, vec![vec![2.0, -0.5, 0.0, 0.14]]);
        // Mounted 0.4 m forward: the same return is 0.4 m nearer in sonar_link, and
        // the static transform carries it back.
        let fwd = Mount {
            frame: "sonar_link".into(),
            offset: [0.4, 0.0, 0.0],
        };
        let c = detections(&d, Time::new(3, 0), &fwd);
        assert_eq!(c.header.frame_id, "sonar_link");
        let rows = c.decode(&convert::DETECTION_FIELDS).unwrap();
        assert!((rows[0][0] - 1.6).abs() < 1e-6, "{rows:?}");
        let tf = fwd.tf_static(Time::default());
        assert_eq!(tf.transforms[0].header.frame_id, "base_link");
        assert_eq!(tf.transforms[0].child_frame_id, "sonar_link");
        assert_eq!(tf.transforms[0].transform.translation.x, 0.4);
        let mut frames = hgq_node::frames::Frames::default();
        assert_eq!(frames.on_tf_static(&tf), 0);
        let back = convert::sonar_scan(&c, &frames).unwrap();
        assert!((back[0].point - Point::new(2.0, -0.5, 0.0)).norm() < 1e-6);
        let m = Mount {
            frame: "sonar_link".into(),
            offset: [0.4, 0.0, 0.0],
        };
        assert!(detections(&[], Time::default(), &m).is_empty());
    }

    #[test]
    fn one_cube_list_of_all_cells() {
        let mut w = World::new(Grid::cells2(5, 5), Point::zeros(), Point::zeros());
        w.set_obstacle(Cell::new2(1, 2), true);
        w.set_obstacle(Cell::new2(3, 3), true);
        let m = obstacle_markers(&w, Time::default());
        assert_eq!(m.markers.len(), 1);
        let k = &m.markers[0];
        assert_eq!(k.marker_type, Marker::CUBE_LIST);
        assert_eq!(k.header.frame_id, "map");
        assert_eq!(k.points.len(), 2);
        assert!(k.points.contains(&PointMsg::new(1.5, 2.5, 0.0)));
        assert_eq!(k.scale.x, 1.0);
    }
}
