//! Where the sonar looks: a heading that keeps the way ahead in view and, when
//! the drift observer has gone without a landmark, turns the sonar towards
//! charted cells.
//!
//! The Kalman filter of step 12 follows the odometry, and the odometry drifts as
//! a random walk that only returns of charted cells show ([`crate::drift`]). The
//! bow, and with it a forward-looking sonar, points where the vehicle goes
//! ([`crate::mission::command::body_command`]). Heading into a corner of the map,
//! or climbing a shaft, the sonar then sees open water or the chart's edge and no
//! landmark for many seconds: on paper_3d_300 the vehicle went 16 s without one
//! while it climbed to the goal in the map's corner, and its estimate drifted
//! 0.2-0.3 m off, more than the 0.2 m a 0.3 m disc has in a one-cell shaft (most
//! of that map's contacts). A survey AUV that can sway is free to turn its bow
//! while it keeps its course; [`landmark_heading`] gives the heading that sees the
//! most charted cells among those that keep the direction of travel within
//! `max_offset_deg` of the bow (so a new obstacle ahead stays in the sonar's
//! view), or among all headings when the vehicle moves (almost) vertically.

use crate::frames::wrap_angle;
use crate::world::{Cell, Point, World};
use serde::{Deserialize, Serialize};

/// When the landmark look acts: never (the bow points where the vehicle goes),
/// on 3D maps (the default: there the sonar's vertical field of view leaves most
/// nearby cells unseen, measured in docs/reaction.md), or on every map.
pub use crate::acts_on::ActsOn as LookMode;

/// Settings of the landmark look.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct LookParams {
    /// When to turn the sonar towards landmarks. Needs a vehicle that can move
    /// sideways (sway); `off` for one that only moves where its bow points.
    /// Default `three_d`.
    pub mode: LookMode,
    /// The drift observer has matched no return for this long before the bow
    /// turns, s. Default 1.0 (five 5 Hz scans).
    pub after_s: f64,
    /// Farthest the bow turns away from the direction of travel, degrees.
    /// Default 40: with the sonar's 120°, the way ahead stays 20° inside its view.
    pub max_offset_deg: f64,
    /// The sonar's range, horizontal and vertical field of view (m, degrees).
    /// Defaults 8.0, 120.0 and 60.0 (hgq_sim's sonar).
    pub sonar_range_m: f64,
    pub sonar_fov_deg: f64,
    pub sonar_vfov_deg: f64,
}

impl Default for LookParams {
    fn default() -> Self {
        LookParams {
            mode: LookMode::ThreeD,
            after_s: 1.0,
            max_offset_deg: 40.0,
            sonar_range_m: 8.0,
            sonar_fov_deg: 120.0,
            sonar_vfov_deg: 60.0,
        }
    }
}

impl LookParams {
    /// Whether the look acts on a map of `dims` dimensions.
    pub fn acts(&self, dims: usize) -> bool {
        self.mode.acts(dims)
    }

    /// The first parameter out of range, by name.
    pub fn validate(&self) -> Result<(), String> {
        for (name, v, hi) in [
            ("look.after_s", self.after_s, f64::INFINITY),
            ("look.max_offset_deg", self.max_offset_deg, 180.0),
            ("look.sonar_range_m", self.sonar_range_m, 1000.0),
            ("look.sonar_fov_deg", self.sonar_fov_deg, 360.0),
            ("look.sonar_vfov_deg", self.sonar_vfov_deg, 180.0),
        ] {
            if !(v.is_finite() && (0.0..=hi).contains(&v)) {
                return Err(format!(
                    "{name} must be a finite number in [0, {hi}], got {v}"
                ));
            }
        }
        Ok(())
    }
}

/// Landmarks count only this far inside the sonar's fields of view, degrees.
const VIEW_MARGIN_DEG: f64 = 10.0;

/// Headings tried, one every this many degrees.
const STEP_DEG: f64 = 5.0;

/// The heading (rad, map frame) that sees the most charted cells of
/// `landmarks` from `position`, among headings within `max_offset_deg` of
/// `travel` (the direction the bow would point; `None` when the vehicle moves
/// vertically and any heading will do, then ties go to `previous`). A cell is
/// seen when its centre lies within the sonar's range and fields of view and the
/// straight line to it crosses no other obstacle cell. `None` when no heading
/// sees more than the travel heading does (the bow then stays where it goes).
pub fn landmark_heading(
    landmarks: &World,
    position: &Point,
    travel: Option<f64>,
    previous: Option<f64>,
    p: &LookParams,
) -> Option<f64> {
    if !p.acts(landmarks.grid.dims) || !position.iter().all(|v| v.is_finite()) {
        return None;
    }
    let seen = visible_bearings(landmarks, position, p);
    if seen.is_empty() {
        return None;
    }
    // Counted inside the fields of view less a margin, so the chosen heading
    // does not put the landmarks on the edge of the view, where a bow still
    // turning, or the estimate's error, loses them.
    let half_fov = (0.5 * p.sonar_fov_deg - VIEW_MARGIN_DEG)
        .max(0.0)
        .to_radians();
    let count = |yaw: f64| {
        seen.iter()
            .filter(|az| wrap_angle(**az - yaw).abs() <= half_fov)
            .count()
    };
    let (base, span) = match travel.filter(|t| t.is_finite()) {
        Some(t) => (t, p.max_offset_deg),
        None => (previous.filter(|v| v.is_finite()).unwrap_or(0.0), 180.0),
    };
    let n = (span / STEP_DEG).floor() as i32;
    let at_base = count(base);
    let mut best = (at_base, 0.0_f64);
    // Offsets in order of size, left before right: the first best is the nearest.
    for k in 1..=n {
        for sign in [1.0, -1.0] {
            let off = sign * f64::from(k) * STEP_DEG.to_radians();
            let c = count(base + off);
            if c > best.0 {
                best = (c, off);
            }
        }
    }
    match travel {
        Some(_) if best.0 <= at_base => None,
        _ if best.0 == 0 => None,
        _ => Some(wrap_angle(base + best.1)),
    }
}

/// The azimuths (rad, map frame) of the charted cells seen from `position`:
/// within range and the vertical field of view, with a clear line of sight.
fn visible_bearings(w: &World, position: &Point, p: &LookParams) -> Vec<f64> {
    let g = &w.grid;
    let Some(here) = g.cell_of(position) else {
        return Vec::new();
    };
    let r = (p.sonar_range_m / g.resolution).ceil() as i32;
    let half_vfov = (0.5 * p.sonar_vfov_deg - VIEW_MARGIN_DEG)
        .max(0.0)
        .to_radians();
    let rz = if g.dims == 3 { r } else { 0 };
    let mut out = Vec::new();
    for dz in -rz..=rz {
        for dy in -r..=r {
            for dx in -r..=r {
                let c = here.offset([dx, dy, dz]);
                if (dx, dy, dz) == (0, 0, 0) || !g.contains(c) || !w.is_obstacle(c) {
                    continue;
                }
                let mut d = g.center(c) - position;
                if g.dims == 2 {
                    d.z = 0.0;
                }
                let range = d.norm();
                if range > p.sonar_range_m || range < 1e-9 {
                    continue;
                }
                if g.dims == 3 && d.z.atan2(d.x.hypot(d.y)).abs() > half_vfov {
                    continue;
                }
                if line_of_sight(w, position, c, &d) {
                    out.push(d.y.atan2(d.x));
                }
            }
        }
    }
    out
}

/// No obstacle cell other than `target` on the segment from `from` along `d`.
fn line_of_sight(w: &World, from: &Point, target: Cell, d: &Point) -> bool {
    let g = &w.grid;
    let steps = (4.0 * d.norm() / g.resolution).ceil().max(1.0) as usize;
    (1..steps).all(|i| {
        let q = from + d * (i as f64 / steps as f64);
        match g.cell_of(&q) {
            Some(c) => c == target || !w.is_obstacle(c),
            None => true,
        }
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::world::Grid;
    use std::f64::consts::FRAC_PI_2;

    fn world2(cells: &[(i32, i32)]) -> World {
        let grid = Grid::cells2(20, 20);
        let mut w = World::new(grid, Point::new(0.5, 0.5, 0.0), Point::new(19.5, 19.5, 0.0));
        for &(x, y) in cells {
            w.set_obstacle(Cell { x, y, z: 0 }, true);
        }
        w
    }

    #[test]
    fn the_bow_turns_towards_landmarks_but_keeps_the_way_ahead_in_view() {
        // Travel east (0 rad) from (10.5, 10.5); the only charted cells lie due
        // north, 3 m away: east sees none of them (the fov's edge is 60° off).
        let w = world2(&[(10, 13), (11, 13), (9, 13)]);
        let pos = Point::new(10.5, 10.5, 0.0);
        let p = LookParams {
            mode: LookMode::Always,
            ..LookParams::default()
        };
        let yaw = landmark_heading(&w, &pos, Some(0.0), None, &p).expect("a turn");
        // The default acts in 3D only.
        assert_eq!(
            landmark_heading(&w, &pos, Some(0.0), None, &LookParams::default()),
            None
        );
        // Turns left, by no more than max_offset_deg, far enough to see them.
        assert!(
            yaw > 0.0 && yaw <= p.max_offset_deg.to_radians() + 1e-9,
            "{yaw}"
        );
        let half = 0.5 * p.sonar_fov_deg.to_radians();
        assert!(FRAC_PI_2 - yaw <= half + 1e-9);
        // Landmarks count 10° inside the 120° view, so within 50° of the bow: the
        // smallest turn that sees the most is 40° (the cells at 71.6° and 90°; the
        // third, at 108.4°, would take 58.4°); 35° sees only the first.
        assert!(
            (yaw - 40f64.to_radians()).abs() < 1e-9,
            "{}",
            yaw.to_degrees()
        );
    }

    #[test]
    fn no_turn_when_the_way_ahead_sees_as_many() {
        let w = world2(&[(14, 10), (10, 13)]);
        let pos = Point::new(10.5, 10.5, 0.0);
        let mut p = LookParams {
            mode: LookMode::Always,
            max_offset_deg: 20.0,
            ..LookParams::default()
        };
        // East sees (14, 10); no heading within 20° sees more.
        assert_eq!(landmark_heading(&w, &pos, Some(0.0), None, &p), None);
        // Nothing charted: no turn; disabled: no turn.
        assert_eq!(
            landmark_heading(&world2(&[]), &pos, Some(0.0), None, &p),
            None
        );
        let w = world2(&[(10, 13)]);
        p.mode = LookMode::Off;
        assert_eq!(landmark_heading(&w, &pos, Some(0.0), None, &p), None);
    }

    #[test]
    fn a_cell_behind_another_is_not_seen() {
        // (10, 12) hides (10, 14) from (10.5, 10.5); beyond range is not seen.
        let w = world2(&[(10, 12), (10, 14), (10, 19)]);
        let seen = visible_bearings(&w, &Point::new(10.5, 10.5, 0.0), &LookParams::default());
        assert_eq!(seen.len(), 1, "{seen:?}");
    }

    #[test]
    fn climbing_vertically_any_heading_will_do() {
        let grid = Grid::cells3(10, 10, 10);
        let mut w = World::new(grid, Point::new(0.5, 0.5, 0.5), Point::new(9.5, 9.5, 9.5));
        // Landmarks west of the shaft at the vehicle's depth, one far above (out
        // of the vertical fov).
        w.set_obstacle(Cell { x: 3, y: 5, z: 5 }, true);
        w.set_obstacle(Cell { x: 5, y: 5, z: 9 }, true);
        let pos = Point::new(5.5, 5.5, 5.5);
        let p = LookParams::default();
        let yaw = landmark_heading(&w, &pos, None, Some(0.0), &p).expect("a heading");
        assert!(wrap_angle(yaw - std::f64::consts::PI).abs() <= 0.5 * p.sonar_fov_deg.to_radians());
        assert!(p.validate().is_ok());
        let bad = LookParams {
            after_s: f64::NAN,
            ..p
        };
        assert!(bad.validate().unwrap_err().contains("look.after_s"));
    }
}
