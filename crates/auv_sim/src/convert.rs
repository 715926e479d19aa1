//! hgq_sim values <-> ROS messages for auv_sim (pure; unit tested).

use hgq_msgs::builtin_interfaces::Time;
use hgq_msgs::diagnostic_msgs::{DiagnosticArray, DiagnosticStatus, KeyValue};
use hgq_msgs::geometry_msgs::{
    Point as PointMsg, Pose, PoseWithCovariance, Quaternion, Transform, TransformStamped,
    Twist as TwistMsg, TwistWithCovariance, Vector3 as Vector3Msg,
};
use hgq_msgs::nav_msgs::Odometry as OdometryMsg;
use hgq_msgs::sensor_msgs::PointCloud2;
use hgq_msgs::std_msgs::Header;
use hgq_msgs::tf2_msgs::TFMessage;
use hgq_sim::vehicle::rotate_z;
use hgq_sim::world_changes::FIELDS;
use hgq_sim::{CollisionMonitor, CommandHold, Odometry, TrueWorld, Twist, VehicleState};

/// Frame names (REP-105; our odom frame coincides with map).
pub const MAP: &str = "map";
pub const ODOM: &str = "odom";
pub const BASE_LINK: &str = "base_link";

/// The status name of auv_sim on /diagnostics (see hgq_monitor's contract).
pub const DIAG_NAME: &str = "auv_sim";

fn point(p: &hgq_core::Point) -> PointMsg {
    PointMsg::new(p.x, p.y, p.z)
}

/// The true world's changes since t = 0 (`sim/world_changes`, frame `map`):
/// rows of [`FIELDS`] ([`hgq_sim::world_changes`]).
pub fn world_changes(w: &TrueWorld, stamp: Time) -> PointCloud2 {
    let rows = w.changes().to_rows(&w.world().grid, |i| {
        w.dynamic_cells(i).and_then(|c| c.first().copied())
    });
    PointCloud2::from_points(Header::new(MAP, stamp), &FIELDS, &rows)
        .expect("rows have one value per field")
}

/// The noisy odometry: frame `odom`, child `base_link`, twist in `base_link`,
/// covariances from the model.
pub fn odometry(o: &Odometry, stamp: Time) -> OdometryMsg {
    OdometryMsg {
        header: Header::new(ODOM, stamp),
        child_frame_id: BASE_LINK.into(),
        pose: PoseWithCovariance {
            pose: Pose {
                position: point(&o.position),
                orientation: Quaternion::from_yaw(o.yaw),
            },
            covariance: o.cov_pose,
        },
        twist: TwistWithCovariance {
            twist: TwistMsg {
                linear: Vector3Msg::new(o.velocity_body.x, o.velocity_body.y, o.velocity_body.z),
                angular: Vector3Msg::new(0.0, 0.0, o.yaw_rate),
            },
            covariance: o.cov_twist,
        },
    }
}

/// The true state: frame `map`, child `base_link`, twist (over ground) in
/// `base_link`, zero covariance.
pub fn ground_truth(s: &VehicleState, stamp: Time) -> OdometryMsg {
    let v = rotate_z(&s.velocity, -s.yaw);
    OdometryMsg {
        header: Header::new(MAP, stamp),
        child_frame_id: BASE_LINK.into(),
        pose: PoseWithCovariance {
            pose: Pose {
                position: point(&s.position),
                orientation: Quaternion::from_yaw(s.yaw),
            },
            covariance: [0.0; 36],
        },
        twist: TwistWithCovariance {
            twist: TwistMsg {
                linear: Vector3Msg::new(v.x, v.y, v.z),
                angular: Vector3Msg::new(0.0, 0.0, s.yaw_rate),
            },
            covariance: [0.0; 36],
        },
    }
}

/// `/tf`: odom -> base_link (the odometry pose). map -> odom is path_selector's
/// (REP-105: the localization publishes it).
pub fn tf(o: &Odometry, stamp: Time) -> TFMessage {
    TFMessage {
        transforms: vec![TransformStamped {
            header: Header::new(ODOM, stamp),
            child_frame_id: BASE_LINK.into(),
            transform: Transform {
                translation: Vector3Msg::new(o.position.x, o.position.y, o.position.z),
                rotation: Quaternion::from_yaw(o.yaw),
            },
        }],
    }
}

/// A body-frame command from `cmd_vel` (x forward, y left, z up, angular.z yaw
/// rate; roll and pitch rates are ignored: the vehicle has 4 DOF).
pub fn command(m: &TwistMsg) -> Twist {
    Twist::new(m.linear.x, m.linear.y, m.linear.z, m.angular.z)
}

/// The auv_sim status: level ERROR once a collision happened, key-values
/// `collisions`, `min_clearance_m`, `colliding`, `sim_time_s`, `pending_obstacles`,
/// `spawned_obstacles`, `bad_commands` (refused by `hold`), `cmd_timeouts` and
/// `max_cmd_gap_s` (the silences of `/auv/cmd_vel`, [`CommandHold`]); the hardware id is the node's fully
/// qualified name (`node`), which tells vehicles in one domain apart.
pub fn diagnostics(
    node: &str,
    monitor: &CollisionMonitor,
    sim_time: f64,
    pending: usize,
    spawned: u64,
    hold: &CommandHold,
    stamp: Time,
) -> DiagnosticArray {
    let n = monitor.collisions();
    let bad_commands = hold.refused();
    let (level, message) = if n > 0 {
        (DiagnosticStatus::ERROR, format!("{n} collision(s)"))
    } else if bad_commands > 0 {
        (
            DiagnosticStatus::WARN,
            format!("no collision; {bad_commands} non-finite command(s) ignored"),
        )
    } else {
        (DiagnosticStatus::OK, "no collision".to_string())
    };
    DiagnosticArray {
        header: Header::new("", stamp),
        status: vec![DiagnosticStatus {
            level,
            name: DIAG_NAME.into(),
            message,
            hardware_id: node.into(),
            values: vec![
                KeyValue::new("collisions", n.to_string()),
                KeyValue::new("min_clearance_m", format!("{:.3}", monitor.min_clearance())),
                KeyValue::new("colliding", monitor.colliding().to_string()),
                KeyValue::new("sim_time_s", format!("{sim_time:.3}")),
                KeyValue::new("pending_obstacles", pending.to_string()),
                KeyValue::new("spawned_obstacles", spawned.to_string()),
                KeyValue::new("bad_commands", bad_commands.to_string()),
                KeyValue::new("cmd_timeouts", hold.timeouts().to_string()),
                KeyValue::new("max_cmd_gap_s", format!("{:.3}", hold.max_gap_s())),
            ],
        }],
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use hgq_core::{Cell, Grid, Point, World};

    /// The value of `key` in a diagnostics status, if it is there.
    fn value_of(s: &DiagnosticStatus, key: &str) -> Option<String> {
        s.values
            .iter()
            .find(|v| v.key == key)
            .map(|v| v.value.clone())
    }

    fn odo() -> Odometry {
        let mut cov = [0.0; 36];
        cov[0] = 0.1;
        cov[35] = 0.02;
        Odometry {
            time: 1.0,
            position: Point::new(1.0, 2.0, 0.0),
            yaw: 0.5,
            velocity_body: Point::new(0.3, -0.1, 0.0),
            yaw_rate: 0.2,
            cov_pose: cov,
            cov_twist: cov,
        }
    }

    #[test]
    fn odometry_frames_and_covariance() {
        let m = odometry(&odo(), Time::new(1, 0));
        assert_eq!(m.header.frame_id, "odom");
        assert_eq!(m.child_frame_id, "base_link");
        assert_eq!(m.pose.covariance[0], 0.1);
        assert_eq!(m.twist.covariance[35], 0.02);
        assert!((m.pose.pose.orientation.yaw() - 0.5).abs() < 1e-12);
        assert_eq!(m.twist.twist.linear.x, 0.3);
        assert_eq!(m.twist.twist.angular.z, 0.2);
    }

    #[test]
    fn ground_truth_twist_is_in_base_link() {
        let s = VehicleState {
            position: Point::new(3.0, 4.0, 0.0),
            yaw: std::f64::consts::FRAC_PI_2,
            velocity: Point::new(0.0, 1.0, 0.0), // moving north = forward
            yaw_rate: 0.0,
        };
        let m = ground_truth(&s, Time::default());
        assert_eq!(m.header.frame_id, "map");
        assert!((m.twist.twist.linear.x - 1.0).abs() < 1e-12);
        assert!(m.twist.twist.linear.y.abs() < 1e-12);
        assert_eq!(m.pose.pose.position.x, 3.0);
    }

    #[test]
    fn tf_chain() {
        // REP-105: the odometry source publishes odom -> base_link; map -> odom
        // is the localization's (path_selector's drift estimate).
        let t = tf(&odo(), Time::new(2, 0));
        assert_eq!(t.transforms.len(), 1);
        assert_eq!(t.transforms[0].header.frame_id, "odom");
        assert_eq!(t.transforms[0].child_frame_id, "base_link");
        assert_eq!(t.transforms[0].transform.translation.y, 2.0);
    }

    #[test]
    fn diagnostics_keys() {
        let mut w = World::new(Grid::cells2(10, 10), Point::zeros(), Point::zeros());
        w.set_obstacle(Cell::new2(5, 5), true);
        let mut mon = CollisionMonitor::new(0.3);
        mon.update(&w, &Point::new(2.0, 5.5, 0.0));
        let d = diagnostics(
            "/auv_sim",
            &mon,
            3.0,
            2,
            0,
            &CommandHold::new(0.5),
            Time::default(),
        );
        let s = &d.status[0];
        assert_eq!(s.name, "auv_sim");
        assert_eq!(s.level, DiagnosticStatus::OK);
        let get = |k: &str| value_of(s, k);
        assert_eq!(get("collisions").as_deref(), Some("0"));
        assert_eq!(get("min_clearance_m").as_deref(), Some("3.000"));
        assert_eq!(get("cmd_timeouts").as_deref(), Some("0"));
        assert_eq!(get("max_cmd_gap_s").as_deref(), Some("0.000"));
        // A refused command is a warning; two silences past the timeout are counted.
        let mut hold = CommandHold::new(0.5);
        let fwd = Twist::new(0.5, 0.0, 0.0, 0.0);
        hold.set(fwd, 0.0);
        hold.set(fwd, 0.8);
        hold.set(Twist::new(f64::NAN, 0.0, 0.0, 0.0), 0.9);
        hold.set(fwd, 2.0);
        let d = diagnostics("/auv_sim", &mon, 3.0, 2, 0, &hold, Time::default());
        let s = &d.status[0];
        assert_eq!(s.level, DiagnosticStatus::WARN);
        let get = |k: &str| value_of(s, k);
        assert_eq!(get("bad_commands").as_deref(), Some("1"));
        assert_eq!(get("cmd_timeouts").as_deref(), Some("2"));
        assert_eq!(get("max_cmd_gap_s").as_deref(), Some("1.200"));
        mon.update(&w, &Point::new(5.5, 5.5, 0.0));
        let d = diagnostics("/auv_sim", &mon, 3.0, 2, 0, &hold, Time::default());
        assert_eq!(d.status[0].level, DiagnosticStatus::ERROR);
        assert_eq!(d.status[0].values[0].value, "1");
    }
}
