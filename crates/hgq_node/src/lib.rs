//! What every hgq node shares on top of ros2-client: the ROS environment and
//! command line, parameters through ros2-client's parameter services, name
//! remapping, QoS profiles, logging to stdout and `/rosout`, sim time and
//! clean shutdown.
//!
//! ```no_run
//! use hgq_node::{qos, HgqNode};
//!
//! #[tokio::main]
//! async fn main() -> Result<(), Box<dyn std::error::Error>> {
//!     let node = HgqNode::builder("my_node")
//!         .declare("gain", 1.0, "Gain applied to the error [1]; 1 = paper default")
//!         .build()?;
//!     let publisher = node.publisher_with_type::<String>("out", "std_msgs/msg/String", qos::latched())?;
//!     let mut params = node.params();
//!     let mut tick = tokio::time::interval(std::time::Duration::from_millis(100));
//!     loop {
//!         tokio::select! {
//!             why = node.shutdown().wait() => { node.logger().info(format!("{why}: bye")); break; }
//!             _ = params.changed() => node.logger().info("parameters changed"),
//!             _ = tick.tick() => {
//!                 let gain = node.param_f64("gain")?;
//!                 let _ = publisher.publish(format!("gain={gain}"));
//!             }
//!         }
//!     }
//!     drop(publisher);
//!     node.close().await;
//!     Ok(())
//! }
//! ```
#![warn(missing_docs)]

pub mod args;
pub mod chart;
pub mod clock;
pub mod convert;
pub mod diagnostics;
pub mod env;
pub mod frames;
pub mod held;
pub mod inputs;
pub mod journal;
pub mod limits;
pub mod logging;
pub mod memory;
pub mod names;
mod node;
pub mod odom_drift;
pub mod params;
pub mod paths;
pub mod planners;
pub mod pose_buffer;
pub mod qos;
pub mod security;
pub mod services;
pub mod shutdown;
pub mod trust;

pub use args::{parse_args, RosArgs};
pub use clock::Rate;
pub use diagnostics::{DiagLevel, Diagnostics};
pub use env::{DiscoveryRange, RosEnv};
pub use limits::{FixedLimits, Limits};
pub use logging::{ErrorLatch, LogOnce, Logger};
pub use node::{
    parse_type_name, BoundedSubscription, Clock, HgqNode, HgqNodeBuilder, IntoParameterValue, Kept,
    NodeError, ParamSpec, Params, Publisher,
};
pub use pose_buffer::PoseBuffer;
pub use ros2_client::{
    ros2::LogLevel, MessageInfo, ParameterValue, QosProfile, ROSTime, ReadResult, Subscription,
};
pub use shutdown::Shutdown;
