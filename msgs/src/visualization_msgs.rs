//! `visualization_msgs`: RViz markers (Jazzy layout, including textures and mesh files).

use crate::builtin_interfaces::Duration;
use crate::geometry_msgs::{Point, Pose, Vector3};
use crate::sensor_msgs::CompressedImage;
use crate::serde_helpers::bytes;
use crate::std_msgs::{ColorRGBA, Header};
use serde::{Deserialize, Serialize};

/// `visualization_msgs/UVCoordinate`: a texture coordinate.
#[derive(Serialize, Deserialize, Clone, Copy, Debug, PartialEq, Default)]
pub struct UVCoordinate {
    /// `float32 u`.
    pub u: f32,
    /// `float32 v`.
    pub v: f32,
}

/// `visualization_msgs/MeshFile`: a mesh sent inline instead of by resource URI.
#[derive(Serialize, Deserialize, Clone, Debug, PartialEq, Eq, Default, Hash)]
pub struct MeshFile {
    /// `string filename` (its extension tells the format).
    pub filename: String,
    /// `uint8[] data`: the file's contents.
    #[serde(with = "bytes")]
    pub data: Vec<u8>,
}

/// `visualization_msgs/Marker`, field for field as in ROS 2 Jazzy.
#[derive(Serialize, Deserialize, Clone, Debug, PartialEq, Default)]
pub struct Marker {
    /// `std_msgs/Header header`.
    pub header: Header,
    /// `string ns`: namespace; with `id` it names the marker.
    pub ns: String,
    /// `int32 id`.
    pub id: i32,
    /// `int32 type`: one of the shape constants ([`Marker::ARROW`] ...).
    #[serde(rename = "type")]
    pub marker_type: i32,
    /// `int32 action`: [`Marker::ADD`], [`Marker::DELETE`] or [`Marker::DELETEALL`].
    pub action: i32,
    /// `geometry_msgs/Pose pose`.
    pub pose: Pose,
    /// `geometry_msgs/Vector3 scale` (1 is 1 m).
    pub scale: Vector3,
    /// `std_msgs/ColorRGBA color`.
    pub color: ColorRGBA,
    /// `builtin_interfaces/Duration lifetime` (0 is forever).
    pub lifetime: Duration,
    /// `bool frame_locked`.
    pub frame_locked: bool,
    /// `geometry_msgs/Point[] points` (LINE_STRIP, LINE_LIST, *_LIST, POINTS, TRIANGLE_LIST).
    pub points: Vec<Point>,
    /// `std_msgs/ColorRGBA[] colors`: one per point, or empty.
    pub colors: Vec<ColorRGBA>,
    /// `string texture_resource`.
    pub texture_resource: String,
    /// `sensor_msgs/CompressedImage texture`.
    pub texture: CompressedImage,
    /// `UVCoordinate[] uv_coordinates`.
    pub uv_coordinates: Vec<UVCoordinate>,
    /// `string text` (TEXT_VIEW_FACING).
    pub text: String,
    /// `string mesh_resource` (MESH_RESOURCE).
    pub mesh_resource: String,
    /// `MeshFile mesh_file`.
    pub mesh_file: MeshFile,
    /// `bool mesh_use_embedded_materials`.
    pub mesh_use_embedded_materials: bool,
}

impl Marker {
    /// `int32 ARROW=0`.
    pub const ARROW: i32 = 0;
    /// `int32 CUBE=1`.
    pub const CUBE: i32 = 1;
    /// `int32 SPHERE=2`.
    pub const SPHERE: i32 = 2;
    /// `int32 CYLINDER=3`.
    pub const CYLINDER: i32 = 3;
    /// `int32 LINE_STRIP=4`.
    pub const LINE_STRIP: i32 = 4;
    /// `int32 LINE_LIST=5`.
    pub const LINE_LIST: i32 = 5;
    /// `int32 CUBE_LIST=6`.
    pub const CUBE_LIST: i32 = 6;
    /// `int32 SPHERE_LIST=7`.
    pub const SPHERE_LIST: i32 = 7;
    /// `int32 POINTS=8`.
    pub const POINTS: i32 = 8;
    /// `int32 TEXT_VIEW_FACING=9`.
    pub const TEXT_VIEW_FACING: i32 = 9;
    /// `int32 MESH_RESOURCE=10`.
    pub const MESH_RESOURCE: i32 = 10;
    /// `int32 TRIANGLE_LIST=11`.
    pub const TRIANGLE_LIST: i32 = 11;
    /// `int32 ARROW_STRIP=12`.
    pub const ARROW_STRIP: i32 = 12;
    /// `int32 ADD=0`.
    pub const ADD: i32 = 0;
    /// `int32 MODIFY=0`.
    pub const MODIFY: i32 = 0;
    /// `int32 DELETE=2`.
    pub const DELETE: i32 = 2;
    /// `int32 DELETEALL=3`.
    pub const DELETEALL: i32 = 3;
}

/// `visualization_msgs/MarkerArray`: markers published together.
#[derive(Serialize, Deserialize, Clone, Debug, PartialEq, Default)]
pub struct MarkerArray {
    /// `Marker[] markers`.
    pub markers: Vec<Marker>,
}

crate::ros_type!("visualization_msgs":
    UVCoordinate => "UVCoordinate",
    MeshFile => "MeshFile",
    Marker => "Marker",
    MarkerArray => "MarkerArray",
);
