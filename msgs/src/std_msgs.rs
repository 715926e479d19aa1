//! `std_msgs`: the header every stamped message carries, and colours.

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

crate::ros_type!("std_msgs": Header => "Header", ColorRGBA => "ColorRGBA");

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
