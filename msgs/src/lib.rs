//! Serde mirrors of the ROS 2 Jazzy message types that hgq puts on the wire.
//!
//! Every struct mirrors one `.msg` definition of ROS 2 Jazzy field by field, in the
//! same order and with the same primitive types, because CDR (the DDS wire format
//! that ros2-client / RustDDS use) is positional: a struct is the concatenation of
//! its fields, aligned to their natural size. Serialising any of these types with
//! `cdr_encoding::to_vec::<_, LittleEndian>` (what `rustdds::serialization::
//! CDRSerializerAdapter` does) gives the payload that rclpy / rmw_fastrtps produce,
//! after the 4-byte encapsulation header `00 01 00 00` that RustDDS adds itself.
//! `tests/python/test_cdr.py` checks this byte for byte against real rclpy.
//!
//! Mapping of ROS primitive types: `bool` -> `bool`, `byte`/`uint8` -> `u8`,
//! `int8` -> `i8`, `int32` -> `i32`, `uint32` -> `u32`, `float32` -> `f32`,
//! `float64` -> `f64`, `string` -> `String`, `T[]` -> `Vec<T>`, `T[N]` -> `[T; N]`.
//! Field names follow the `.msg` files, except `visualization_msgs/Marker.type`,
//! which is `marker_type` in Rust (serialised under the name `type`).
//!
//! Each message type implements [`RosType`], which names its ROS package and type so a
//! node can build `ros2_client::MessageTypeName::new(T::PACKAGE, T::NAME)`.

#![warn(missing_docs)]

pub mod builtin_interfaces;
pub mod diagnostic_msgs;
pub mod geometry_msgs;
pub mod nav2_msgs;
pub mod nav_msgs;
pub mod rosgraph_msgs;
pub mod sensor_msgs;
mod serde_helpers;
pub mod std_msgs;
pub mod tf2_msgs;
pub mod visualization_msgs;

pub use sensor_msgs::CloudError;

/// The ROS 2 name of a message type, e.g. `("nav_msgs", "Path")`.
///
/// Use it to build ros2-client's type name:
/// `MessageTypeName::new(Path::PACKAGE, Path::NAME)`.
pub trait RosType {
    /// The ROS package, e.g. `"nav_msgs"`.
    const PACKAGE: &'static str;
    /// The message name inside the package's `msg` folder, e.g. `"Path"`.
    const NAME: &'static str;

    /// The canonical ROS 2 name, e.g. `"nav_msgs/msg/Path"`.
    fn ros_name() -> String {
        format!("{}/msg/{}", Self::PACKAGE, Self::NAME)
    }
}

/// Implements [`RosType`] for a list of `Type => "Name"` pairs of one package.
macro_rules! ros_type {
    ($pkg:literal: $($ty:ident => $name:literal),+ $(,)?) => {
        $(
            impl $crate::RosType for $ty {
                const PACKAGE: &'static str = $pkg;
                const NAME: &'static str = $name;
            }
            #[cfg(feature = "ros2")]
            impl ros2_client::Message for $ty {}
        )+
    };
}
pub(crate) use ros_type;

/// Marks service and action parts (which have no `.msg` of their own) as
/// `ros2_client::Message`s with feature `ros2`.
macro_rules! wire_part {
    ($($ty:ident),+ $(,)?) => {
        $(
            #[cfg(feature = "ros2")]
            impl ros2_client::Message for $ty {}
        )+
    };
}
pub(crate) use wire_part;

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ros_names() {
        assert_eq!(nav_msgs::Path::PACKAGE, "nav_msgs");
        assert_eq!(nav_msgs::Path::NAME, "Path");
        assert_eq!(nav_msgs::Path::ros_name(), "nav_msgs/msg/Path");
        assert_eq!(
            diagnostic_msgs::DiagnosticArray::ros_name(),
            "diagnostic_msgs/msg/DiagnosticArray"
        );
        assert_eq!(tf2_msgs::TFMessage::ros_name(), "tf2_msgs/msg/TFMessage");
    }
}
