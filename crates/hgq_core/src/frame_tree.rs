//! The static transforms between the vehicle's frames (`/tf_static`: e.g.
//! `base_link` -> `sonar_link` for a sonar mounted off-centre), as a tree of rigid
//! transforms, and the lookup that carries a point from one frame into another
//! through it (REP-105; tf2's `lookupTransform(target, source)` for static frames).

use nalgebra::{Isometry3, Point3};
use std::collections::{HashMap, VecDeque};

/// Rigid transforms by (parent, child): `T` maps a point in `child` to `parent`.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct FrameTree {
    edges: HashMap<String, (String, Isometry3<f64>)>,
}

/// At most this many frames (a tree is a few frames; more is a hostile message).
pub const MAX_FRAMES: usize = 256;

fn key(frame: &str) -> &str {
    frame.trim_start_matches('/')
}

impl FrameTree {
    pub fn new() -> Self {
        FrameTree::default()
    }

    /// Sets `child`'s pose in `parent` (a later one for the same child replaces
    /// it, as tf2 does). Refused (`false`) when it is not finite, names an empty
    /// frame or its own parent, would close a loop, or the tree is full.
    pub fn insert(&mut self, parent: &str, child: &str, t: Isometry3<f64>) -> bool {
        let (p, c) = (key(parent), key(child));
        let finite = t.translation.vector.iter().all(|v| v.is_finite())
            && t.rotation.coords.iter().all(|v| v.is_finite());
        if p.is_empty() || c.is_empty() || p == c || !finite {
            return false;
        }
        if !self.edges.contains_key(c) && self.edges.len() >= MAX_FRAMES {
            return false;
        }
        // No loop: `parent` must not lie below `child`.
        let mut up = p;
        let mut steps = 0;
        while let Some((pp, _)) = self.edges.get(up) {
            if pp == c || steps > MAX_FRAMES {
                return false;
            }
            up = pp;
            steps += 1;
        }
        self.edges.insert(c.to_string(), (p.to_string(), t));
        true
    }

    /// The transform that maps points in `source` to `target`, through the tree;
    /// `None` when they are not connected. The same frame is the identity.
    pub fn lookup(&self, target: &str, source: &str) -> Option<Isometry3<f64>> {
        let (t, s) = (key(target), key(source));
        if t == s {
            return Some(Isometry3::identity());
        }
        // Breadth-first over the tree's edges both ways: each entry is a frame and
        // the transform from `source` to it.
        let mut seen: HashMap<&str, Isometry3<f64>> = HashMap::new();
        let mut queue = VecDeque::new();
        seen.insert(s, Isometry3::identity());
        queue.push_back(s);
        while let Some(f) = queue.pop_front() {
            let here = seen[f];
            let mut next: Vec<(&str, Isometry3<f64>)> = Vec::new();
            if let Some((p, tr)) = self.edges.get(f) {
                next.push((p.as_str(), tr * here));
            }
            for (c, (p, tr)) in &self.edges {
                if p == f {
                    next.push((c.as_str(), tr.inverse() * here));
                }
            }
            for (n, tr) in next {
                if seen.contains_key(n) {
                    continue;
                }
                if n == t {
                    return Some(tr);
                }
                seen.insert(n, tr);
                queue.push_back(n);
            }
        }
        None
    }

    /// `p` (in `source`) in `target`, when they are connected.
    pub fn transform_point(
        &self,
        target: &str,
        source: &str,
        p: &Point3<f64>,
    ) -> Option<Point3<f64>> {
        self.lookup(target, source).map(|t| t * p)
    }

    /// Number of frames with a parent.
    pub fn len(&self) -> usize {
        self.edges.len()
    }
    pub fn is_empty(&self) -> bool {
        self.edges.is_empty()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{Translation3, UnitQuaternion, Vector3};
    use std::f64::consts::FRAC_PI_2;

    fn iso(x: f64, y: f64, z: f64, yaw: f64) -> Isometry3<f64> {
        Isometry3::from_parts(
            Translation3::new(x, y, z),
            UnitQuaternion::from_axis_angle(&Vector3::z_axis(), yaw),
        )
    }

    #[test]
    fn a_point_seen_by_an_off_centre_sonar_lands_in_base_link() {
        let mut t = FrameTree::new();
        assert!(t.insert("base_link", "sonar_link", iso(0.4, 0.0, -0.1, 0.0)));
        let p = t
            .transform_point("base_link", "sonar_link", &Point3::new(2.0, 1.0, 0.0))
            .unwrap();
        assert!((p - Point3::new(2.4, 1.0, -0.1)).norm() < 1e-12);
        // And back.
        let q = t.transform_point("sonar_link", "base_link", &p).unwrap();
        assert!((q - Point3::new(2.0, 1.0, 0.0)).norm() < 1e-12);
        // A rotated mount, two levels down, and a sibling.
        assert!(t.insert("sonar_link", "sonar_head", iso(0.0, 0.0, 0.0, FRAC_PI_2)));
        assert!(t.insert("/base_link", "dvl_link", iso(-0.5, 0.0, 0.0, 0.0)));
        let p = t
            .transform_point("base_link", "sonar_head", &Point3::new(1.0, 0.0, 0.0))
            .unwrap();
        assert!((p - Point3::new(0.4, 1.0, -0.1)).norm() < 1e-12, "{p}");
        let d = t
            .transform_point("dvl_link", "sonar_head", &Point3::new(1.0, 0.0, 0.0))
            .unwrap();
        assert!((d - Point3::new(0.9, 1.0, -0.1)).norm() < 1e-12, "{d}");
        assert_eq!(t.lookup("base_link", "camera"), None);
        assert_eq!(t.lookup("x", "x"), Some(Isometry3::identity()));
    }

    #[test]
    fn loops_non_finite_and_empty_frames_are_refused() {
        let mut t = FrameTree::new();
        assert!(t.insert("a", "b", iso(1.0, 0.0, 0.0, 0.0)));
        assert!(t.insert("b", "c", iso(1.0, 0.0, 0.0, 0.0)));
        assert!(!t.insert("c", "a", iso(1.0, 0.0, 0.0, 0.0)), "a loop");
        assert!(!t.insert("a", "a", iso(1.0, 0.0, 0.0, 0.0)));
        assert!(!t.insert("", "d", iso(1.0, 0.0, 0.0, 0.0)));
        assert!(!t.insert("a", "d", iso(f64::NAN, 0.0, 0.0, 0.0)));
        // A new pose for a child replaces the old one.
        assert!(t.insert("a", "b", iso(2.0, 0.0, 0.0, 0.0)));
        let p = t.transform_point("a", "c", &Point3::origin()).unwrap();
        assert!((p.x - 3.0).abs() < 1e-12);
        for i in 0..MAX_FRAMES {
            t.insert("a", &format!("f{i}"), iso(0.0, 0.0, 0.0, 0.0));
        }
        assert_eq!(t.len(), MAX_FRAMES);
    }
}
