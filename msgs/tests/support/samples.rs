//! One fixed, non-trivial sample value of every message type of hgq_msgs, and the
//! CDR encoding RustDDS (ros2-client's DDS layer) puts on the wire.
//!
//! `tests/python/test_cdr.py` builds the SAME values with rclpy; keep both in step.
//! Floats are chosen exactly representable where the field is float32.

use byteorder::LittleEndian;
use hgq_msgs::builtin_interfaces::{Duration, Time};
use hgq_msgs::diagnostic_msgs::{DiagnosticArray, DiagnosticStatus, KeyValue};
use hgq_msgs::geometry_msgs::*;
use hgq_msgs::nav_msgs::{MapMetaData, OccupancyGrid, Odometry, Path};
use hgq_msgs::rosgraph_msgs::Clock;
use hgq_msgs::sensor_msgs::{CompressedImage, PointCloud2, PointField};
use hgq_msgs::std_msgs::{
    ColorRGBA, Float64MultiArray, Header, MultiArrayDimension, MultiArrayLayout,
};
use hgq_msgs::tf2_msgs::TFMessage;
use hgq_msgs::visualization_msgs::{Marker, MarkerArray, MeshFile, UVCoordinate};
use hgq_msgs::RosType;
use serde::{de::DeserializeOwned, Serialize};
use std::fmt::Debug;

/// The encapsulation header RustDDS writes before a CDR little-endian payload
/// (representation identifier CDR_LE = 00 01, options 00 00), as rclpy does.
pub const CDR_LE_HEADER: [u8; 4] = [0x00, 0x01, 0x00, 0x00];

/// Header + `cdr_encoding::to_vec::<_, LittleEndian>`: what a RustDDS writer sends.
pub fn to_cdr<T: Serialize>(v: &T) -> Vec<u8> {
    let mut out = CDR_LE_HEADER.to_vec();
    out.extend(cdr_encoding::to_vec::<T, LittleEndian>(v).expect("CDR serialization"));
    out
}

/// Checks the header and decodes; returns the value and the payload bytes consumed.
pub fn from_cdr<T: DeserializeOwned>(bytes: &[u8]) -> Result<(T, usize), String> {
    if bytes.len() < 4 || bytes[..2] != CDR_LE_HEADER[..2] {
        return Err(format!(
            "not a CDR_LE payload: {:02x?}",
            &bytes[..bytes.len().min(4)]
        ));
    }
    cdr_encoding::from_bytes::<T, LittleEndian>(&bytes[4..]).map_err(|e| e.to_string())
}

/// What decoding foreign bytes as a sample's type gave.
pub struct Verdict {
    /// The decoded value equals the sample.
    pub equal: bool,
    /// Payload bytes (after the encapsulation header) the decoder read.
    pub consumed: usize,
    /// The decoded value as JSON.
    pub decoded: serde_json::Value,
}

/// Decodes foreign CDR bytes as a sample's type and compares with the sample.
pub type Checker = Box<dyn Fn(&[u8]) -> Result<Verdict, String>>;

/// One sample: its key (`package/Name`), its CDR bytes, and a checker that decodes
/// foreign bytes as the same type and compares with the sample.
pub struct Sample {
    /// `package/Name`, e.g. `nav_msgs/Path`.
    pub key: String,
    /// CDR bytes (with encapsulation header) of the sample value.
    pub cdr: Vec<u8>,
    /// The sample value as JSON (field names as in the .msg files).
    pub json: serde_json::Value,
    /// Decodes `bytes` as this type and compares with the sample.
    pub check: Checker,
    /// Round-trips the sample through CDR in Rust; returns whether it came back equal.
    pub round_trip: Box<dyn Fn() -> bool>,
}

fn sample<T>(v: T) -> Sample
where
    T: RosType + Serialize + DeserializeOwned + PartialEq + Debug + Clone + 'static,
{
    let key = format!("{}/{}", T::PACKAGE, T::NAME);
    let cdr = to_cdr(&v);
    let json = serde_json::to_value(&v).expect("json");
    let v2 = v.clone();
    let check = Box::new(move |bytes: &[u8]| {
        let (d, used) = from_cdr::<T>(bytes)?;
        Ok(Verdict {
            equal: d == v2,
            consumed: used,
            decoded: serde_json::to_value(&d).expect("json"),
        })
    });
    let v3 = v.clone();
    let round_trip = Box::new(move || {
        let bytes = to_cdr(&v3);
        match from_cdr::<T>(&bytes) {
            Ok((d, used)) => d == v3 && used == bytes.len() - 4,
            Err(_) => false,
        }
    });
    Sample {
        key,
        cdr,
        json,
        check,
        round_trip,
    }
}

pub fn time() -> Time {
    Time::new(1_700_000_123, 456_789_012)
}

pub fn duration() -> Duration {
    Duration::new(-3, 250_000_000)
}

pub fn header(frame: &str) -> Header {
    Header::new(frame, time())
}

pub fn color() -> ColorRGBA {
    ColorRGBA::new(0.25, -0.5, 1.0, 0.75)
}

pub fn point() -> Point {
    Point::new(1.5, -2.25, 0.1)
}

pub fn vector3() -> Vector3 {
    Vector3::new(-0.5, 3.75, -0.001)
}

pub fn quaternion() -> Quaternion {
    Quaternion {
        x: 0.1,
        y: -0.2,
        z: 0.3,
        w: 0.9,
    }
}

pub fn pose() -> Pose {
    Pose {
        position: point(),
        orientation: quaternion(),
    }
}

pub fn pose_stamped() -> PoseStamped {
    PoseStamped {
        header: header("map"),
        pose: pose(),
    }
}

pub fn point_stamped() -> PointStamped {
    PointStamped {
        header: header("base_link"),
        point: Point::new(-4.0, 5.5, -6.125),
    }
}

pub fn twist() -> Twist {
    Twist {
        linear: vector3(),
        angular: Vector3::new(0.0, 0.125, -2.5),
    }
}

/// covariance[i] = i * 0.25 - 4 + k
pub fn covariance(k: f64) -> [f64; 36] {
    std::array::from_fn(|i| i as f64 * 0.25 - 4.0 + k)
}

pub fn pose_with_covariance() -> PoseWithCovariance {
    PoseWithCovariance {
        pose: pose(),
        covariance: covariance(0.0),
    }
}

pub fn twist_with_covariance() -> TwistWithCovariance {
    TwistWithCovariance {
        twist: twist(),
        covariance: covariance(1.0),
    }
}

pub fn transform() -> Transform {
    Transform {
        translation: vector3(),
        rotation: quaternion(),
    }
}

pub fn transform_stamped() -> TransformStamped {
    TransformStamped {
        header: header("odom"),
        child_frame_id: "base_link".into(),
        transform: transform(),
    }
}

pub fn transform_stamped2() -> TransformStamped {
    TransformStamped {
        header: Header::new("map", Time::new(7, 8)),
        child_frame_id: "odom".into(),
        transform: Transform {
            translation: Vector3::new(10.0, -20.0, 30.0),
            rotation: Quaternion::IDENTITY,
        },
    }
}

pub fn path() -> Path {
    Path {
        header: header("map"),
        poses: vec![
            pose_stamped(),
            PoseStamped {
                header: Header::new("map", Time::new(1, 2)),
                pose: Pose {
                    position: Point::new(15.5, 15.5, -1.0),
                    orientation: Quaternion::IDENTITY,
                },
            },
        ],
    }
}

pub fn odometry() -> Odometry {
    Odometry {
        header: header("odom"),
        child_frame_id: "base_link".into(),
        pose: pose_with_covariance(),
        twist: twist_with_covariance(),
    }
}

pub fn map_meta_data() -> MapMetaData {
    MapMetaData {
        map_load_time: time(),
        resolution: 0.5,
        width: 3,
        height: 2,
        origin: pose(),
    }
}

pub fn occupancy_grid() -> OccupancyGrid {
    OccupancyGrid {
        header: header("map"),
        info: map_meta_data(),
        data: vec![-1, 0, 100, 50, -1, 7],
    }
}

pub fn point_field() -> PointField {
    PointField {
        name: "intensity".into(),
        offset: 12,
        datatype: PointField::FLOAT32,
        count: 1,
    }
}

pub fn point_cloud2() -> PointCloud2 {
    PointCloud2::from_points(
        header("base_link"),
        &["x", "y", "z", "sigma", "hits"],
        &[
            vec![1.0, 2.0, -3.0, 0.5, 4.0],
            vec![-0.25, 0.0, 8.0, 1.5, 1.0],
        ],
    )
    .expect("cloud")
}

pub fn compressed_image() -> CompressedImage {
    CompressedImage {
        header: header("camera"),
        format: "png".into(),
        data: vec![137, 80, 78, 71, 13],
    }
}

pub fn uv_coordinate() -> UVCoordinate {
    UVCoordinate { u: 0.25, v: 0.75 }
}

pub fn mesh_file() -> MeshFile {
    MeshFile {
        filename: "mesh.stl".into(),
        data: vec![1, 2, 3],
    }
}

pub fn marker() -> Marker {
    Marker {
        header: header("map"),
        ns: "hgq".into(),
        id: -7,
        marker_type: Marker::LINE_STRIP,
        action: Marker::ADD,
        pose: pose(),
        scale: Vector3::new(0.1, 0.2, 0.3),
        color: color(),
        lifetime: duration(),
        frame_locked: true,
        points: vec![point(), Point::new(-1.0, 0.0, 2.0)],
        colors: vec![color(), ColorRGBA::new(1.0, 0.0, 0.0, 1.0)],
        texture_resource: "package://hgq/tex.png".into(),
        texture: compressed_image(),
        uv_coordinates: vec![uv_coordinate(), UVCoordinate { u: 0.5, v: 0.125 }],
        text: "hello HGQ".into(),
        mesh_resource: "package://hgq/m.dae".into(),
        mesh_file: mesh_file(),
        mesh_use_embedded_materials: true,
    }
}

pub fn marker_array() -> MarkerArray {
    MarkerArray {
        markers: vec![
            marker(),
            Marker {
                ns: "b".into(),
                id: 3,
                action: Marker::DELETEALL,
                ..Default::default()
            },
        ],
    }
}

pub fn tf_message() -> TFMessage {
    TFMessage {
        transforms: vec![transform_stamped(), transform_stamped2()],
    }
}

pub fn clock() -> Clock {
    Clock { clock: time() }
}

pub fn key_value() -> KeyValue {
    KeyValue::new("switches", "3")
}

pub fn diagnostic_status() -> DiagnosticStatus {
    DiagnosticStatus {
        level: DiagnosticStatus::WARN,
        name: "path_selector".into(),
        message: "replanning".into(),
        hardware_id: "auv0".into(),
        values: vec![key_value(), KeyValue::new("phase", "FOLLOW")],
    }
}

pub fn diagnostic_array() -> DiagnosticArray {
    DiagnosticArray {
        header: header(""),
        status: vec![
            diagnostic_status(),
            DiagnosticStatus {
                level: DiagnosticStatus::OK,
                name: "block_planner".into(),
                ..Default::default()
            },
        ],
    }
}

pub fn multi_array_dimension() -> MultiArrayDimension {
    MultiArrayDimension {
        label: "event".into(),
        size: 3,
        stride: 12,
    }
}

pub fn multi_array_layout() -> MultiArrayLayout {
    MultiArrayLayout {
        dim: vec![
            multi_array_dimension(),
            MultiArrayDimension {
                label: "field".into(),
                size: 4,
                stride: 4,
            },
        ],
        data_offset: 1,
    }
}

pub fn float64_multi_array() -> Float64MultiArray {
    Float64MultiArray {
        layout: multi_array_layout(),
        data: vec![7.0, 0.0, 1.5, -2.25, 1e-9],
    }
}

/// Every sample, one per message type of hgq_msgs.
pub fn all() -> Vec<Sample> {
    vec![
        sample(time()),
        sample(duration()),
        sample(header("map")),
        sample(color()),
        sample(point()),
        sample(vector3()),
        sample(quaternion()),
        sample(pose()),
        sample(pose_stamped()),
        sample(point_stamped()),
        sample(twist()),
        sample(pose_with_covariance()),
        sample(twist_with_covariance()),
        sample(transform()),
        sample(transform_stamped()),
        sample(path()),
        sample(odometry()),
        sample(map_meta_data()),
        sample(occupancy_grid()),
        sample(point_field()),
        sample(point_cloud2()),
        sample(compressed_image()),
        sample(uv_coordinate()),
        sample(mesh_file()),
        sample(marker()),
        sample(marker_array()),
        sample(tf_message()),
        sample(clock()),
        sample(key_value()),
        sample(diagnostic_status()),
        sample(diagnostic_array()),
        sample(multi_array_dimension()),
        sample(multi_array_layout()),
        sample(float64_multi_array()),
    ]
}
