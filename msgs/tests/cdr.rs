//! CDR round trips of every hgq_msgs type, and exact bytes against fixtures that were
//! produced once by rclpy (`rclpy.serialization.serialize_message`, ROS 2 Jazzy,
//! rmw_fastrtps_cpp). The live comparison of every type is `tests/python/test_cdr.py`.

mod support;

use hgq_msgs::diagnostic_msgs::DiagnosticStatus;
use hgq_msgs::geometry_msgs::Point;
use hgq_msgs::std_msgs::Header;
use support::samples::{self, from_cdr, to_cdr};

fn unhex(s: &str) -> Vec<u8> {
    (0..s.len())
        .step_by(2)
        .map(|i| u8::from_str_radix(&s[i..i + 2], 16).unwrap())
        .collect()
}

#[test]
fn every_type_round_trips() {
    let all = samples::all();
    assert_eq!(all.len(), 34);
    for s in &all {
        assert!((s.round_trip)(), "{} does not round-trip", s.key);
        let v = (s.check)(&s.cdr).unwrap();
        assert!(v.equal, "{}", s.key);
        assert_eq!(v.consumed, s.cdr.len() - 4, "{}", s.key);
        assert_eq!(v.decoded, s.json, "{}", s.key);
    }
    let marker = all
        .iter()
        .find(|s| s.key == "visualization_msgs/Marker")
        .unwrap();
    // JSON uses the .msg field names (Rust's `marker_type` is `type`).
    assert_eq!(marker.json["type"], 4);
    assert_eq!(marker.json["mesh_file"]["filename"], "mesh.stl");
    let mut keys: Vec<_> = all.iter().map(|s| s.key.as_str()).collect();
    keys.sort();
    keys.dedup();
    assert_eq!(keys.len(), all.len(), "duplicate sample keys");
}

#[test]
fn point_matches_rclpy_fixture() {
    // serialize_message(Point(x=1.0, y=2.0, z=-3.0))
    let rclpy = unhex("00010000000000000000f03f000000000000004000000000000008c0");
    assert_eq!(to_cdr(&Point::new(1.0, 2.0, -3.0)), rclpy);
    let (p, used): (Point, usize) = from_cdr(&rclpy).unwrap();
    assert_eq!((p, used), (Point::new(1.0, 2.0, -3.0), 24));
}

#[test]
fn header_matches_rclpy_fixture() {
    // serialize_message(Header(frame_id='ab'))
    let rclpy = unhex("00010000000000000000000003000000616200");
    let h = Header::new("ab", Default::default());
    assert_eq!(to_cdr(&h), rclpy);
    assert_eq!(from_cdr::<Header>(&rclpy).unwrap(), (h, 15));
}

#[test]
fn diagnostic_status_ignores_foreign_padding() {
    // serialize_message(DiagnosticStatus(level=b'\x02', name='n')): Fast CDR left a
    // 0x55 in the padding after `level`; CDR padding content is unspecified.
    let rclpy = unhex("0001000002550000020000006e0000000100000000000000010000000000000000000000");
    let d = DiagnosticStatus {
        level: DiagnosticStatus::ERROR,
        name: "n".into(),
        ..Default::default()
    };
    let ours = to_cdr(&d);
    assert_eq!(ours.len(), rclpy.len());
    assert_eq!(ours[5], 0x00);
    let mut masked = rclpy.clone();
    masked[5] = 0x00;
    assert_eq!(ours, masked);
    assert_eq!(from_cdr::<DiagnosticStatus>(&rclpy).unwrap(), (d, 32));
}

#[test]
fn rejects_non_cdr_le_header() {
    let mut b = to_cdr(&Point::new(1.0, 2.0, 3.0));
    b[1] = 0x00; // CDR_BE
    assert!(from_cdr::<Point>(&b).is_err());
}
