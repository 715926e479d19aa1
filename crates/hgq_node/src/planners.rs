//! What the two planner nodes (block_planner, path_selector) do alike around
//! their cores: the reset on a `/clock` that went back, the latched goal on
//! `hgq/goal`, and `/tf_static`.

use hgq_core::world::Point;
use hgq_msgs::geometry_msgs::{Pose, PoseStamped, Quaternion};
use hgq_msgs::std_msgs::Header;
use hgq_msgs::tf2_msgs::TFMessage;
use ros2_client::{MessageInfo, Publisher, ReadResult};

use crate::convert::{self, OdomState};
use crate::frames::Frames;
use crate::node::{BoundedSubscription, HgqNode, NodeError};
use crate::pose_buffer::PoseBuffer;
use crate::{qos, ErrorLatch};

/// Watches [`crate::Clock::jumps`]: a `/clock` that went back (a restarted
/// simulator) resets the node's time-based state, as rclcpp's jump handlers
/// would.
#[derive(Debug, Default)]
pub struct TimeJumps {
    seen: u64,
}

impl TimeJumps {
    /// No jump seen yet.
    pub fn new() -> TimeJumps {
        TimeJumps::default()
    }

    /// Whether the clock went back since the last call. On a jump the pose
    /// buffer is emptied, the last odometry forgotten and
    /// the reset logged; the caller resets its core (`on_time_jump`).
    pub fn check(
        &mut self,
        node: &HgqNode,
        poses: &mut PoseBuffer,
        odom: &mut Option<OdomState>,
    ) -> bool {
        let jumps = node.clock().jumps();
        if jumps == self.seen {
            return false;
        }
        self.seen = jumps;
        poses.clear();
        *odom = None;
        node.logger()
            .warn("the clock went back: time-based state reset, replanning from the next position");
        true
    }
}

/// Publishes `goal` (chart coordinates) on `hgq/goal` (latched), in the global
/// frame, stamped with `header`; an error is reported once (`publish_goal`).
pub fn publish_goal(
    publisher: &Publisher<PoseStamped>,
    header: Header,
    frames: &Frames,
    goal: &Point,
    latch: &ErrorLatch,
) {
    let msg = PoseStamped {
        header,
        pose: Pose {
            position: convert::to_msg_point(&frames.to_global(goal)),
            orientation: Quaternion::IDENTITY,
        },
    };
    if let Err(e) = publisher.publish(msg) {
        latch.report("publish_goal", format!("publish hgq/goal: {e:?}"));
    }
}

/// The `/tf_static` subscription (latched, depth 100).
pub fn subscribe_tf_static(node: &HgqNode) -> Result<BoundedSubscription<TFMessage>, NodeError> {
    node.subscription::<TFMessage>("/tf_static", qos::latched_depth(100))
}

/// One `/tf_static` sample: its transforms into `frames`; refused transforms
/// and unreadable samples are reported once per cause.
pub fn on_tf_static(
    frames: &mut Frames,
    sample: ReadResult<(TFMessage, MessageInfo)>,
    latch: &ErrorLatch,
) {
    match sample {
        Ok((m, _)) => {
            let refused = frames.on_tf_static(&m);
            if refused > 0 {
                latch.report(
                    "tf_static",
                    format!("/tf_static: {refused} transform(s) refused (not finite, a loop or a zero rotation)"),
                );
            }
        }
        Err(e) => {
            latch.report("tf_static_read", format!("/tf_static: {e:?}"));
        }
    }
}
