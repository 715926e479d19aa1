//! `std_msgs`: the header every stamped message carries, colours, and the
//! `Float64MultiArray` of path_selector's input journal (`hgq_node::journal`).

use crate::builtin_interfaces::Time;
use serde::{Deserialize, Serialize};

/// `std_msgs/Header`: time stamp and coordinate frame of the data.
#[derive(Serialize, Deserialize, Clone, Debug, PartialEq, Eq, Default, Hash)]
pub struct Header {
    /// `builtin_interfaces/Time stamp`.
    pub stamp: Time,
    /// `string frame_id`.
    pub frame_id: String,
}

impl Header {
    /// A header for `frame` stamped at `stamp`.
    pub fn new(frame: impl Into<String>, stamp: Time) -> Self {
        Self {
            stamp,
            frame_id: frame.into(),
        }
    }
}

/// `std_msgs/ColorRGBA`: a colour with channels in `0..=1`.
#[derive(Serialize, Deserialize, Clone, Copy, Debug, PartialEq, Default)]
pub struct ColorRGBA {
    /// `float32 r`.
    pub r: f32,
    /// `float32 g`.
    pub g: f32,
    /// `float32 b`.
    pub b: f32,
    /// `float32 a` (opacity; 0 is invisible in RViz).
    pub a: f32,
}

impl ColorRGBA {
    /// A colour from its four channels.
    pub const fn new(r: f32, g: f32, b: f32, a: f32) -> Self {
        Self { r, g, b, a }
    }
}

/// `std_msgs/MultiArrayDimension`: one dimension of a multi-array.
#[derive(Serialize, Deserialize, Clone, Debug, PartialEq, Eq, Default)]
pub struct MultiArrayDimension {
    /// `string label`.
    pub label: String,
    /// `uint32 size`.
    pub size: u32,
    /// `uint32 stride`.
    pub stride: u32,
}

/// `std_msgs/MultiArrayLayout`: how `data` of a multi-array is laid out.
#[derive(Serialize, Deserialize, Clone, Debug, PartialEq, Eq, Default)]
pub struct MultiArrayLayout {
    /// `MultiArrayDimension[] dim`.
    pub dim: Vec<MultiArrayDimension>,
    /// `uint32 data_offset`.
    pub data_offset: u32,
}

/// `std_msgs/Float64MultiArray`.
#[derive(Serialize, Deserialize, Clone, Debug, PartialEq, Default)]
pub struct Float64MultiArray {
    /// `MultiArrayLayout layout`.
    pub layout: MultiArrayLayout,
    /// `float64[] data`.
    pub data: Vec<f64>,
}

crate::ros_type!("std_msgs": Header => "Header", ColorRGBA => "ColorRGBA",
    MultiArrayDimension => "MultiArrayDimension", MultiArrayLayout => "MultiArrayLayout",
    Float64MultiArray => "Float64MultiArray");

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn header_new() {
        let h = Header::new("map", Time::new(3, 4));
        assert_eq!(h.frame_id, "map");
        assert_eq!(h.stamp, Time::new(3, 4));
    }
}
