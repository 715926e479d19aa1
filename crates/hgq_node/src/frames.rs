//! The frames a planner works in (REP-105): `global_frame` (map), `odom_frame`
//! (odom), `base_frame` (base_link), parameters of every planner, and the static
//! transforms from `/tf_static` that carry a sensor's frame (e.g. an off-centre
//! `sonar_link`) to `base_frame` ([`hgq_core::frame_tree::FrameTree`]).

use hgq_core::frame_tree::FrameTree;
use hgq_core::world::Point;
use hgq_msgs::geometry_msgs::Transform;
use hgq_msgs::tf2_msgs::TFMessage;
use nalgebra::{Isometry3, Quaternion, Translation3, UnitQuaternion, Vector3};

use crate::node::{HgqNode, HgqNodeBuilder};

/// A planner's frame names and its static transforms.
#[derive(Debug, Clone, PartialEq)]
pub struct Frames {
    /// `global_frame`: plans, goals and the chart.
    pub global: String,
    /// `odom_frame`: the odometry's.
    pub odom: String,
    /// `base_frame`: the vehicle's body.
    pub base: String,
    /// The static transforms from `/tf_static`.
    pub tree: FrameTree,
    /// Where the chart's corner (cell (0, 0)) lies in the global frame: a `/map`'s
    /// origin; zero for a scenario file. The cores work in chart coordinates;
    /// [`Frames::to_chart`] and [`Frames::to_global`] cross over.
    pub origin: Vector3<f64>,
}

impl Default for Frames {
    fn default() -> Self {
        Frames {
            global: "map".into(),
            odom: "odom".into(),
            base: "base_link".into(),
            tree: FrameTree::new(),
            origin: Vector3::zeros(),
        }
    }
}

/// The frame parameters every planner declares.
pub fn declare(b: HgqNodeBuilder) -> HgqNodeBuilder {
    b.declare("global_frame", "map", "The frame plans, goals and the chart are in (REP-105 map)")
        .declare("odom_frame", "odom", "The odometry's frame (REP-105 odom); path_selector publishes global_frame -> odom_frame on /tf")
        .declare("base_frame", "base_link", "The vehicle's body frame; sonar detections in another frame are carried here through /tf_static")
}

fn trimmed(s: String) -> String {
    s.trim_start_matches('/').to_string()
}

impl Frames {
    /// The REP-105 names (`map`, `odom`, `base_link`), no static tree, the chart's
    /// origin at `origin` in `map`: the frames the unit tests convert with.
    #[cfg(test)]
    pub(crate) fn for_tests(origin: nalgebra::Vector3<f64>) -> Frames {
        Frames {
            global: "map".into(),
            odom: "odom".into(),
            base: "base_link".into(),
            tree: Default::default(),
            origin,
        }
    }

    /// The frame names from the node's parameters; `Err` names an empty one.
    pub fn from_node(node: &HgqNode) -> Result<Frames, String> {
        let get = |n: &str| -> Result<String, String> {
            let v = trimmed(node.param_str(n).map_err(|e| e.to_string())?);
            if v.is_empty() {
                return Err(format!("parameter {n} must not be empty"));
            }
            Ok(v)
        };
        Ok(Frames {
            global: get("global_frame")?,
            odom: get("odom_frame")?,
            base: get("base_frame")?,
            tree: FrameTree::new(),
            origin: Vector3::zeros(),
        })
    }

    /// Whether `frame` (a message's `header.frame_id`) is `frame_name`, also when
    /// it carries a leading `/` or a tf prefix (`auv1/base_link`).
    pub fn is(frame: &str, frame_name: &str) -> bool {
        let f = frame.trim_start_matches('/');
        f == frame_name || f.ends_with(&format!("/{frame_name}"))
    }

    /// A point of the global frame in chart coordinates (what the cores take).
    pub fn to_chart(&self, p: &Point) -> Point {
        p - self.origin
    }

    /// A point of the cores (chart coordinates) in the global frame.
    pub fn to_global(&self, p: &Point) -> Point {
        p + self.origin
    }

    /// [`Frames::to_global`] for a polyline.
    pub fn to_global_all(&self, pts: &[Point]) -> Vec<Point> {
        pts.iter().map(|p| self.to_global(p)).collect()
    }

    /// A message's frame as the cores name it: the global frame is their `map`
    /// (the cores' rule for goals and plans); any other frame is passed on (and
    /// refused there).
    pub fn core_frame<'a>(&self, frame: &'a str) -> &'a str {
        if Frames::is(frame, &self.global) && frame.trim_start_matches('/') == self.global {
            "map"
        } else {
            frame
        }
    }

    /// Takes the transforms of a `/tf_static` message; returns how many were
    /// refused (not finite, a loop, a zero rotation).
    pub fn on_tf_static(&mut self, m: &TFMessage) -> usize {
        let mut refused = 0;
        for t in &m.transforms {
            match isometry(&t.transform) {
                Some(iso) if self.tree.insert(&t.header.frame_id, &t.child_frame_id, iso) => {}
                _ => refused += 1,
            }
        }
        refused
    }

    /// The transform that carries points in `frame` to the base frame.
    pub fn to_base(&self, frame: &str) -> Option<Isometry3<f64>> {
        if frame.is_empty() || Frames::is(frame, &self.base) {
            return Some(Isometry3::identity());
        }
        self.tree.lookup(&self.base, frame)
    }
}

/// A `geometry_msgs/Transform` as an isometry; `None` for a zero or non-finite
/// rotation or translation.
pub fn isometry(t: &Transform) -> Option<Isometry3<f64>> {
    let q = Quaternion::new(t.rotation.w, t.rotation.x, t.rotation.y, t.rotation.z);
    let v = [t.translation.x, t.translation.y, t.translation.z];
    if !(q.coords.iter().all(|c| c.is_finite()) && v.iter().all(|c| c.is_finite()))
        || q.norm() < 1e-9
    {
        return None;
    }
    Some(Isometry3::from_parts(
        Translation3::new(v[0], v[1], v[2]),
        UnitQuaternion::from_quaternion(q),
    ))
}

#[cfg(test)]
mod tests {
    use super::*;
    use hgq_msgs::geometry_msgs::{Quaternion as QMsg, TransformStamped, Vector3};
    use hgq_msgs::std_msgs::Header;

    fn stamped(parent: &str, child: &str, x: f64, q: QMsg) -> TransformStamped {
        TransformStamped {
            header: Header::new(parent, Default::default()),
            child_frame_id: child.into(),
            transform: Transform {
                translation: Vector3::new(x, 0.0, 0.0),
                rotation: q,
            },
        }
    }

    #[test]
    fn tf_static_carries_the_sonar_frame_to_base_link() {
        let mut f = Frames::default();
        let m = TFMessage {
            transforms: vec![
                stamped("base_link", "sonar_link", 0.4, QMsg::IDENTITY),
                stamped("base_link", "bad", f64::NAN, QMsg::IDENTITY),
                stamped(
                    "base_link",
                    "zero",
                    1.0,
                    QMsg {
                        x: 0.0,
                        y: 0.0,
                        z: 0.0,
                        w: 0.0,
                    },
                ),
            ],
        };
        assert_eq!(f.on_tf_static(&m), 2);
        let t = f.to_base("sonar_link").unwrap();
        assert!(((t * nalgebra::Point3::new(1.0, 0.0, 0.0)).x - 1.4).abs() < 1e-12);
        assert_eq!(f.to_base("base_link"), Some(Isometry3::identity()));
        assert_eq!(f.to_base("auv1/base_link"), Some(Isometry3::identity()));
        assert_eq!(f.to_base(""), Some(Isometry3::identity()));
        assert_eq!(f.to_base("camera"), None);
    }
}
