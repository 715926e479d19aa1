//! What the two planner nodes (block_planner, path_selector) do alike around
//! their cores: the reset on a `/clock` that went back, the latched goal on
//! `hgq/goal`, and `/tf_static`.

use hgq_core::world::Point;
use hgq_msgs::builtin_interfaces::Time;
use hgq_msgs::geometry_msgs::{Pose, PoseStamped, Quaternion};
use hgq_msgs::std_msgs::Header;
use hgq_msgs::tf2_msgs::TFMessage;
use ros2_client::{MessageInfo, ReadResult};

use crate::node::Publisher;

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
    at: Option<f64>,
}

impl TimeJumps {
    /// No jump seen yet.
    pub fn new() -> TimeJumps {
        TimeJumps::default()
    }

    /// When the last jump back was seen, s on the node's clock (after the
    /// jump): samples stamped before it are of the old timeline.
    pub fn at(&self) -> Option<f64> {
        self.at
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
        self.at = Some(node.clock().now_secs());
        poses.clear();
        *odom = None;
        node.logger()
            .warn("the clock went back: time-based state reset, replanning from the next position");
        true
    }
}

/// The stamp of the goal a planner holds, and the rule that keeps `hgq/goal`
/// from echoing: both planners latch the goal they hold there, and each takes
/// a goal from it only when its stamp is newer than the goal held. A goal keeps
/// the stamp it was given when it was taken (from `/goal_pose` or the action),
/// so a planner's own sample and the other planner's copy of it are no news,
/// and of two goals sent in quick succession both planners end on the later.
/// Without it, a planner that restarted as a new goal came re-published each
/// other's goals back and forth (about 1200 samples a second, in the soak).
#[derive(Debug, Default, Clone, Copy, PartialEq, Eq)]
pub struct GoalStamp {
    held: Option<Time>,
}

impl GoalStamp {
    /// Whether a goal stamped `stamp` on `hgq/goal` is newer than the goal held
    /// (any is, when none is held).
    pub fn is_newer(&self, stamp: &Time) -> bool {
        match self.held {
            None => true,
            Some(h) => (stamp.sec, stamp.nanosec) > (h.sec, h.nanosec),
        }
    }

    /// The goal held now carries `stamp`.
    pub fn set(&mut self, stamp: Time) {
        self.held = Some(stamp);
    }

    /// The held goal's stamp, if it has one.
    pub fn get(&self) -> Option<Time> {
        self.held
    }

    /// The clock went back: stamps from before the jump say nothing about order.
    pub fn reset(&mut self) {
        self.held = None;
    }
}

/// Publishes `goal` (chart coordinates) on `hgq/goal` (latched), in the global
/// frame, stamped with the goal's own stamp ([`GoalStamp`]; now when it has none);
/// an error is reported once (`publish_goal`).
pub fn publish_goal(
    publisher: &Publisher<PoseStamped>,
    node: &HgqNode,
    frames: &Frames,
    goal: &Point,
    stamp: &GoalStamp,
    latch: &ErrorLatch,
) {
    let stamp = stamp.get().unwrap_or_else(|| node.clock().stamp());
    let msg = PoseStamped {
        header: Header::new(&frames.global, stamp),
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

#[cfg(test)]
mod tests {
    use super::*;

    fn t(sec: i32, nanosec: u32) -> Time {
        Time { sec, nanosec }
    }

    #[test]
    fn a_goal_is_taken_from_hgq_goal_only_when_newer_than_the_one_held() {
        let mut g = GoalStamp::default();
        assert!(g.is_newer(&t(0, 0)), "nothing held: anything is news");
        g.set(t(10, 500));
        // The planner's own sample, and the other planner's copy of it: no news.
        assert!(!g.is_newer(&t(10, 500)));
        // An older goal (the other planner's, before this one came): no news.
        assert!(!g.is_newer(&t(10, 499)) && !g.is_newer(&t(9, 999_999_999)));
        assert!(g.is_newer(&t(10, 501)) && g.is_newer(&t(11, 0)));
        assert_eq!(g.get(), Some(t(10, 500)));
        // After a clock jump back, order starts again.
        g.reset();
        assert!(g.is_newer(&t(0, 1)));
        assert_eq!(g.get(), None);
    }
}
