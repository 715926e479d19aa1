//! The reactive safety layer of the lower level: speed that fits what the vehicle
//! can see, whatever the planner is doing (as Nav2's collision monitor does beside
//! its planner; its "approach" behaviour is this one).
//!
//! The paper's switch (steps 8-11) reacts to a new obstacle once the belief knows
//! it. Between the first sonar return of an obstacle that appears close ahead and
//! the new path, the vehicle keeps moving, and its velocity lags the command. This
//! layer bounds the commanded speed so that the vehicle can always stop short of
//! what it sees:
//!
//! - **Free distance.** Along two lines from the vehicle, the distance to the first
//!   point where its disc (radius `vehicle_radius_m`) would come nearer than it is
//!   now to an obstacle: a known obstacle cell of the planner's map (the chart and
//!   every obstacle taken in), or a recent sonar return that no known cell explains
//!   (a disc of `return_radius_m`, half a cell: a return stands for a cell). The
//!   lines are the rest of the followed path and the ray along the commanded
//!   velocity (the way the vehicle goes now, e.g. while turning onto a new path).
//! - **Stopping distance.** A vehicle whose velocity follows the command with a
//!   first-order lag `lag_s` stops from `v` within `v * lag_s`, after the
//!   `reaction_s` it takes the command to change (one sonar period to see, one
//!   control period to act); a vehicle with a deceleration limit `a` needs
//!   `v^2 / (2 a)` more. The commanded speed is the largest `v` whose stopping
//!   distance fits the free distance less `stop_margin_m`.
//! - **Zones.** The result is reported as a zone: `clear` (no limit below the top
//!   speed), `slowdown` (limited) or `stop` (the free distance is within the
//!   margin: only station keeping against the current). The lower level shows it
//!   on /diagnostics.
//!
//! Pure geometry: no clock, the caller passes times.

use crate::smoothing::segment_clearance;
use crate::world::{Point, World};
use nalgebra::Vector3;
use serde::{Deserialize, Serialize};

/// Settings of the safety layer.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SafetyParams {
    /// Limit the speed at all. Default true.
    pub enabled: bool,
    /// Time from an obstacle's first return to a changed command, s: the scan
    /// that shows it and the next one that confirms it as a tentative obstacle
    /// (0.2 s each at 5 Hz), and one control period (0.1 s at 10 Hz). Default
    /// 0.5 (0.3 left 8 of 300 noisy paper_2d runs with obstacles appearing 2 m
    /// ahead with a contact, 0.5 none; seeds 5001-5300).
    pub reaction_s: f64,
    /// Deceleration limit of the vehicle, m/s^2; 0 = none beyond its velocity lag
    /// (hgq_sim's vehicle, and most thrust-controlled AUVs at these speeds).
    /// Default 0.
    pub deceleration_mps2: f64,
    /// Distance left between the vehicle's disc and an obstacle once stopped, m.
    /// Default 0.2.
    pub stop_margin_m: f64,
    /// Radius of the obstacle a sonar return stands for, m. Default 0.5: half a
    /// cell of the paper's 1 m grid (a return is a cell's centre, with noise).
    pub return_radius_m: f64,
    /// Returns older than this are forgotten, s. Default 0.5 (two to three sonar
    /// scans): long enough to bridge a missed scan, short enough that a false
    /// return does not hold the vehicle.
    pub return_memory_s: f64,
    /// How far ahead the free distance is looked for, m. Default 8.0 (the sonar's
    /// range).
    pub range_m: f64,
    /// Step of the walk along the lines, m. Default 0.1.
    pub step_m: f64,
    /// Check the vehicle's predicted track, not only the lines (the lag guard,
    /// [`guard`]): its velocity lags the command, so after a turn or a push by the
    /// current the disc keeps drifting where the lines do not go. Default true.
    pub lag_guard: bool,
    /// The lag guard keeps the predicted disc this far from obstacles, m: room for
    /// the estimate's error. Default 0.15 (noisy paper_2d, the shipped scenario and
    /// its 3.0 / 2.5 / 2.0 m variants, seeds 1001-3000 (tuning): 24 runs with a
    /// contact without the guard, 13 at 0.05, 9 at 0.15; 0.25 gave 9 on 1001-2000
    /// with missions 2 s longer).
    pub guard_margin_m: f64,
}

impl Default for SafetyParams {
    fn default() -> Self {
        SafetyParams {
            enabled: true,
            reaction_s: 0.5,
            deceleration_mps2: 0.0,
            stop_margin_m: 0.2,
            return_radius_m: 0.5,
            return_memory_s: 0.5,
            range_m: 8.0,
            step_m: 0.1,
            lag_guard: true,
            guard_margin_m: 0.15,
        }
    }
}

impl SafetyParams {
    /// The first parameter out of range, by name.
    pub fn validate(&self) -> Result<(), String> {
        let checks = [
            ("reaction_s", self.reaction_s, 0.0),
            ("deceleration_mps2", self.deceleration_mps2, 0.0),
            ("stop_margin_m", self.stop_margin_m, 0.0),
            ("return_radius_m", self.return_radius_m, 0.0),
            ("return_memory_s", self.return_memory_s, 0.0),
            ("range_m", self.range_m, 0.0),
            ("guard_margin_m", self.guard_margin_m, 0.0),
        ];
        for (name, v, lo) in checks {
            if !(v.is_finite() && v >= lo) {
                return Err(format!(
                    "safety.{name} must be a finite number >= {lo}, got {v}"
                ));
            }
        }
        if !(self.step_m.is_finite() && self.step_m > 0.0) {
            return Err(format!(
                "safety.step_m must be positive, got {}",
                self.step_m
            ));
        }
        Ok(())
    }

    /// The largest speed that stops within `free_m` less the margin, for a vehicle
    /// with velocity lag `lag_s`: the positive root of
    /// `v (reaction_s + lag_s) + v^2 / (2 a) = free_m - stop_margin_m`.
    pub fn stoppable_speed(&self, free_m: f64, lag_s: f64) -> f64 {
        let d = free_m - self.stop_margin_m;
        if d.is_nan() || d <= 0.0 {
            return 0.0;
        }
        let t = self.reaction_s + lag_s.max(0.0);
        if self.deceleration_mps2 > 0.0 {
            // v^2 / (2a) + t v - d = 0.
            let a = self.deceleration_mps2;
            let k = 1.0 / (2.0 * a);
            (-t + (t * t + 4.0 * k * d).sqrt()) / (2.0 * k)
        } else if t > 0.0 {
            d / t
        } else {
            f64::INFINITY
        }
    }
}

/// One sonar return in `map`, with the time it was taken.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct SeenReturn {
    pub t: f64,
    pub point: Point,
}

/// What the safety layer does to the speed.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum Zone {
    /// No limit below the top speed.
    Clear,
    /// The speed is limited.
    Slowdown,
    /// The vehicle is to stop (hold against the current).
    Stop,
}

impl Zone {
    /// A short name for logs and diagnostics.
    pub fn name(&self) -> &'static str {
        match self {
            Zone::Clear => "clear",
            Zone::Slowdown => "slowdown",
            Zone::Stop => "stop",
        }
    }
}

/// The safety layer's verdict for one control tick.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct SafetyLimit {
    /// Free distance along the followed path, m (`range_m` when nothing is seen).
    pub free_path_m: f64,
    /// Free distance along the commanded velocity, m.
    pub free_heading_m: f64,
    /// Largest speed commanded, m/s.
    pub speed_limit_mps: f64,
    pub zone: Zone,
}

impl SafetyLimit {
    /// No limit (the layer is off, or nothing to look at).
    pub fn clear(range_m: f64) -> SafetyLimit {
        SafetyLimit {
            free_path_m: range_m,
            free_heading_m: range_m,
            speed_limit_mps: f64::INFINITY,
            zone: Zone::Clear,
        }
    }
}

/// Obstacles the layer looks at: the known map and the unexplained returns.
pub struct Surroundings<'a> {
    pub world: &'a World,
    /// Returns that lie in no known obstacle cell, recent enough to count.
    pub returns: &'a [Point],
    pub vehicle_radius_m: f64,
}

impl Surroundings<'_> {
    /// Whether the vehicle's disc at `q` comes nearer to an obstacle than `limit`
    /// (per obstacle: its distance from the start of the walk, so an obstacle the
    /// vehicle is already too close to only blocks moving closer).
    fn blocked(&self, start: &Point, q: &Point, p: &SafetyParams) -> bool {
        let r = self.vehicle_radius_m;
        let look = r + 0.05;
        let c_q = segment_clearance(self.world, q, q, look);
        if c_q < r {
            let c_s = segment_clearance(self.world, start, start, look);
            if c_q < c_s - 0.05 {
                return true;
            }
        }
        let w = r + p.return_radius_m;
        self.returns.iter().any(|o| {
            let d = (q - o).norm();
            d < w && d < (start - o).norm() - 0.05
        })
    }

    /// Free distance along the polyline `line` (from its first point), m, at most
    /// `p.range_m`.
    pub fn free_along(&self, line: &[Point], p: &SafetyParams) -> f64 {
        let Some(start) = line.first() else {
            return p.range_m;
        };
        let mut walked = 0.0;
        for w in line.windows(2) {
            let seg = w[1] - w[0];
            let len = seg.norm();
            if len <= 1e-12 {
                continue;
            }
            let n = (len / p.step_m).ceil() as usize;
            for k in 1..=n {
                let s = len * k as f64 / n as f64;
                let q = w[0] + seg * (s / len);
                if self.blocked(start, &q, p) {
                    return (walked + s - p.step_m).max(0.0);
                }
                if walked + s >= p.range_m {
                    return p.range_m;
                }
            }
            walked += len;
        }
        if line.len() < 2 {
            p.range_m
        } else {
            walked.min(p.range_m)
        }
    }
}

/// The safety layer's limit for a vehicle at `position` commanded `velocity`
/// (ground velocity in `map`, before the current feed-forward) on the rest of the
/// followed line `ahead` (starting at the vehicle), with velocity lag `lag_s`.
pub fn limit(
    s: &Surroundings,
    position: &Point,
    velocity: &Vector3<f64>,
    ahead: &[Point],
    lag_s: f64,
    p: &SafetyParams,
) -> SafetyLimit {
    if !p.enabled {
        return SafetyLimit::clear(p.range_m);
    }
    // The path ahead ends at the goal: past it there is nothing to run into, so the
    // walk's end is not an obstacle.
    let free_path_m = if ahead.len() >= 2 {
        let f = s.free_along(ahead, p);
        let total: f64 = ahead.windows(2).map(|w| (w[1] - w[0]).norm()).sum();
        if f >= total - 1e-9 {
            p.range_m
        } else {
            f
        }
    } else {
        p.range_m
    };
    let speed = velocity.norm();
    let free_heading_m = if speed > 1e-9 {
        let ray = [*position, position + velocity * (p.range_m / speed)];
        s.free_along(&ray, p)
    } else {
        p.range_m
    };
    let free = free_path_m.min(free_heading_m);
    let speed_limit_mps = p.stoppable_speed(free, lag_s);
    let zone = if speed_limit_mps <= 1e-3 {
        Zone::Stop
    } else if speed_limit_mps < speed {
        Zone::Slowdown
    } else {
        Zone::Clear
    };
    SafetyLimit {
        free_path_m,
        free_heading_m,
        speed_limit_mps,
        zone,
    }
}

/// The vehicle's predicted position `t` s from now at `position` with ground
/// velocity `v0`, commanded the ground velocity `u`: the old velocity for the
/// `reaction_s` the command takes to act, then a first-order lag `lag_s` towards
/// `u` (exact: `u t' + (v0 - u) lag (1 - e^(-t'/lag))`).
pub fn predicted(
    position: &Point,
    v0: &Vector3<f64>,
    u: &Vector3<f64>,
    t: f64,
    reaction_s: f64,
    lag_s: f64,
) -> Point {
    let r = t.min(reaction_s).max(0.0);
    let tl = (t - reaction_s).max(0.0);
    let lagged = if lag_s > 0.0 {
        (v0 - u) * (lag_s * (1.0 - (-tl / lag_s).exp()))
    } else {
        Vector3::zeros()
    };
    position + v0 * r + u * tl + lagged
}

impl Surroundings<'_> {
    /// Distance from the vehicle's disc at `q` to the nearest obstacle (known cell,
    /// return disc, or the chart's edge: beyond it is uncharted water), m, looked
    /// for up to `look` m beyond the disc.
    fn clearance(&self, q: &Point, look: f64, p: &SafetyParams) -> f64 {
        let r = self.vehicle_radius_m;
        let mut c = segment_clearance(self.world, q, q, r + look) - r;
        c = c.min(self.world.grid.edge_distance(q) - r);
        for o in self.returns {
            c = c.min((q - o).norm() - p.return_radius_m - r);
        }
        c
    }

    /// The smallest clearance of the disc along the predicted track of command `u`
    /// (see [`predicted`]) over `reaction_s + 2 lag_s` (86 % of the lag settled),
    /// m, capped at `look`.
    fn predicted_clearance(
        &self,
        position: &Point,
        v0: &Vector3<f64>,
        u: &Vector3<f64>,
        lag_s: f64,
        look: f64,
        p: &SafetyParams,
    ) -> f64 {
        let horizon = p.reaction_s + 2.0 * lag_s.max(0.0);
        let n = (horizon / 0.1).ceil().max(1.0) as usize;
        let mut worst = look;
        for k in 1..=n {
            let t = horizon * k as f64 / n as f64;
            let q = predicted(position, v0, u, t, p.reaction_s, lag_s);
            worst = worst.min(self.clearance(&q, look, p));
        }
        worst
    }
}

/// The lag guard: the command `u` (ground velocity) kept, or changed, so that the
/// vehicle's predicted track from its velocity `v0` does not bring its disc within
/// `guard_margin_m` of an obstacle it is not already that near to. The safety
/// layer's lines ([`limit`]) are where the vehicle is told to go; this is where it
/// will go, given that its velocity lags the command (paper section 2.3: thrusters
/// that do not give accurate actions). A predicted contact is answered first by a
/// lower speed along `u`, then by adding a push away from the nearest obstacle
/// (the clearance's gradient), then, if nothing clears, by the candidate that keeps
/// the most clearance. Returns the command and whether it was changed.
pub fn guard(
    s: &Surroundings,
    position: &Point,
    v0: &Vector3<f64>,
    u: &Vector3<f64>,
    lag_s: f64,
    p: &SafetyParams,
) -> (Vector3<f64>, bool) {
    let finite = position
        .iter()
        .chain(v0.iter())
        .chain(u.iter())
        .all(|v| v.is_finite());
    if !(p.enabled && p.lag_guard && finite) {
        return (*u, false);
    }
    let look = p.guard_margin_m + 0.5;
    // An obstacle already nearer than the margin only forbids coming nearer.
    let here = s.clearance(position, look, p);
    let need = p.guard_margin_m.min(here - 0.02);
    let first = s.predicted_clearance(position, v0, u, lag_s, look, p);
    if first >= need {
        return (*u, false);
    }
    // The clearance's gradient at the vehicle: the way out.
    let h = 0.05;
    let mut away = Vector3::zeros();
    for i in 0..s.world.grid.dims.min(3) {
        let mut e = Vector3::zeros();
        e[i] = h;
        let (a, b) = (position + e, position - e);
        away[i] = (s.clearance(&a, look, p) - s.clearance(&b, look, p)) / (2.0 * h);
    }
    let away = if away.norm() > 1e-9 {
        away / away.norm()
    } else {
        -v0.try_normalize(1e-9).unwrap_or_else(Vector3::zeros)
    };
    let speed = u.norm().max(v0.norm()).max(0.2);
    let mut best = (first, *u);
    for push in [0.0, 0.25, 0.5] {
        for k in [0.75, 0.5, 0.25, 0.0] {
            let c = u * k + away * (push * speed);
            let m = s.predicted_clearance(position, v0, &c, lag_s, look, p);
            if m >= need {
                return (c, true);
            }
            if m > best.0 {
                best = (m, c);
            }
        }
    }
    (best.1, true)
}

/// The part of the polyline `line` from the point nearest to `position` on, with
/// `position` itself first.
pub fn line_ahead(line: &[Point], position: &Point) -> Vec<Point> {
    if line.len() < 2 {
        return line.to_vec();
    }
    let mut best = (f64::INFINITY, 0usize, *position);
    for (k, w) in line.windows(2).enumerate() {
        let ab = w[1] - w[0];
        let l2 = ab.norm_squared();
        let t = if l2 > 0.0 {
            ((position - w[0]).dot(&ab) / l2).clamp(0.0, 1.0)
        } else {
            0.0
        };
        let q = w[0] + ab * t;
        let d = (q - position).norm_squared();
        if d < best.0 {
            best = (d, k, q);
        }
    }
    let mut out = vec![*position, best.2];
    out.extend_from_slice(&line[best.1 + 1..]);
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::world::{Cell, Grid};

    fn open_world() -> World {
        World::new(
            Grid::cells2(20, 20),
            Point::new(0.5, 0.5, 0.0),
            Point::new(19.5, 19.5, 0.0),
        )
    }

    fn p2(x: f64, y: f64) -> Point {
        Point::new(x, y, 0.0)
    }

    #[test]
    fn the_stoppable_speed_solves_the_stopping_distance() {
        let p = SafetyParams::default();
        // Lag only: (d - margin) / (reaction + lag).
        let v = p.stoppable_speed(1.5, 1.0);
        assert!((v - 1.3 / 1.5).abs() < 1e-12, "{v}");
        assert_eq!(p.stoppable_speed(0.1, 1.0), 0.0);
        assert_eq!(p.stoppable_speed(f64::NAN, 1.0), 0.0);
        // With a deceleration limit the distance is v t + v^2 / (2 a).
        let q = SafetyParams {
            deceleration_mps2: 0.5,
            ..p
        };
        let v = q.stoppable_speed(2.2, 1.0);
        let dist = v * 1.5 + v * v / (2.0 * 0.5);
        assert!((dist - 2.0).abs() < 1e-9, "{v} stops in {dist}");
    }

    #[test]
    fn a_return_ahead_slows_then_stops_the_vehicle() {
        let w = open_world();
        let p = SafetyParams::default();
        let ahead = [p2(2.0, 5.0), p2(12.0, 5.0)];
        let v = Vector3::new(1.0, 0.0, 0.0);
        // A return 3 m ahead on the line: the disc meets it 3 - 0.8 = 2.2 m ahead.
        let returns = [p2(5.0, 5.0)];
        let s = Surroundings {
            world: &w,
            returns: &returns,
            vehicle_radius_m: 0.3,
        };
        let l = limit(&s, &p2(2.0, 5.0), &v, &ahead, 1.0, &p);
        assert!((l.free_path_m - 2.2).abs() <= 0.11, "{l:?}");
        assert!((l.free_heading_m - 2.2).abs() <= 0.11, "{l:?}");
        assert_eq!(l.zone, Zone::Clear, "{l:?}"); // (2.2 - 0.2) / 1.5 > 1 m/s
                                                  // 1.2 m ahead: slow down to what stops in time.
        let l = limit(
            &s,
            &p2(3.8, 5.0),
            &v,
            &[p2(3.8, 5.0), p2(12.0, 5.0)],
            1.0,
            &p,
        );
        assert_eq!(l.zone, Zone::Slowdown, "{l:?}");
        assert!(l.speed_limit_mps < 0.3 && l.speed_limit_mps > 0.0, "{l:?}");
        // Within the margin: stop.
        let l = limit(
            &s,
            &p2(4.15, 5.0),
            &v,
            &[p2(4.15, 5.0), p2(12.0, 5.0)],
            1.0,
            &p,
        );
        assert_eq!(l.zone, Zone::Stop, "{l:?}");
        assert_eq!(l.speed_limit_mps, 0.0);
    }

    #[test]
    fn a_return_beside_the_line_or_behind_does_not_limit() {
        let w = open_world();
        let p = SafetyParams::default();
        let v = Vector3::new(1.0, 0.0, 0.0);
        let ahead = [p2(2.0, 5.0), p2(12.0, 5.0)];
        // 1 m to the side (a charted wall's cell 0.5 m from the line) and 1 m behind.
        let returns = [p2(5.0, 6.0), p2(1.0, 5.0)];
        let s = Surroundings {
            world: &w,
            returns: &returns,
            vehicle_radius_m: 0.3,
        };
        let l = limit(&s, &p2(2.0, 5.0), &v, &ahead, 1.0, &p);
        assert_eq!(l.zone, Zone::Clear, "{l:?}");
        assert_eq!(l.free_path_m, p.range_m);
        assert_eq!(l.free_heading_m, p.range_m);
    }

    #[test]
    fn a_known_cell_on_the_heading_limits_but_one_the_vehicle_leaves_does_not() {
        let mut w = open_world();
        w.set_obstacle(Cell::new(6, 5, 0), true); // box x 6..7, y 5..6
        let p = SafetyParams::default();
        let s = Surroundings {
            world: &w,
            returns: &[],
            vehicle_radius_m: 0.3,
        };
        // Heading straight at it from (3.5, 5.5): the disc meets the box at x = 5.7.
        let l = limit(
            &s,
            &p2(3.5, 5.5),
            &Vector3::new(1.0, 0.0, 0.0),
            &[],
            1.0,
            &p,
        );
        assert!((l.free_heading_m - 2.2).abs() <= 0.11, "{l:?}");
        // Already 0.2 m from it and moving away: no limit.
        let l = limit(
            &s,
            &p2(5.8, 5.5),
            &Vector3::new(-1.0, 0.0, 0.0),
            &[],
            1.0,
            &p,
        );
        assert_eq!(l.zone, Zone::Clear, "{l:?}");
    }

    #[test]
    fn the_path_ahead_starts_at_the_vehicle() {
        let line = [p2(0.0, 0.0), p2(4.0, 0.0), p2(4.0, 4.0)];
        let a = line_ahead(&line, &p2(3.0, 0.5));
        assert_eq!(
            a,
            vec![p2(3.0, 0.5), p2(3.0, 0.0), p2(4.0, 0.0), p2(4.0, 4.0)]
        );
    }

    #[test]
    fn off_is_clear_and_bad_settings_are_named() {
        let w = open_world();
        let p = SafetyParams {
            enabled: false,
            ..SafetyParams::default()
        };
        let returns = [p2(2.5, 5.0)];
        let s = Surroundings {
            world: &w,
            returns: &returns,
            vehicle_radius_m: 0.3,
        };
        let l = limit(
            &s,
            &p2(2.0, 5.0),
            &Vector3::new(1.0, 0.0, 0.0),
            &[],
            1.0,
            &p,
        );
        assert_eq!(l.zone, Zone::Clear);
        let bad = SafetyParams {
            stop_margin_m: -1.0,
            ..SafetyParams::default()
        };
        assert!(bad.validate().unwrap_err().contains("safety.stop_margin_m"));
    }

    #[test]
    fn the_predicted_track_keeps_the_old_velocity_then_follows_the_lag() {
        let (v0, u) = (Vector3::new(0.0, 1.0, 0.0), Vector3::new(1.0, 0.0, 0.0));
        let o = p2(0.0, 0.0);
        // Within the reaction time the old velocity carries on.
        let q = predicted(&o, &v0, &u, 0.5, 0.5, 1.0);
        assert!((q - p2(0.0, 0.5)).norm() < 1e-12, "{q:?}");
        // Long after: the command's track plus the lag's lasting offset (v0 - u) lag.
        let q = predicted(&o, &v0, &u, 40.5, 0.5, 1.0);
        let want = p2(0.0, 0.5) + u * 40.0 + (v0 - u) * 1.0;
        assert!((q - want).norm() < 1e-9, "{q:?} vs {want:?}");
    }

    #[test]
    fn the_lag_guard_turns_a_drift_towards_a_rock_away_and_leaves_a_clean_run_alone() {
        let mut w = open_world();
        w.set_obstacle(Cell::new(6, 6, 0), true); // box x 6..7, y 6..7
        let p = SafetyParams::default();
        let s = Surroundings {
            world: &w,
            returns: &[],
            vehicle_radius_m: 0.3,
        };
        // Following a line along y = 5.5 (0.5 m below the rock) at 1 m/s: clean.
        let u = Vector3::new(1.0, 0.0, 0.0);
        let (c, changed) = guard(&s, &p2(4.5, 5.5), &u, &u, 1.0, &p);
        assert!(!changed && c == u, "{c:?}");
        // The same command while the vehicle still drifts up at 0.4 m/s (a turn
        // not finished, a gust): its lagged track would put the disc on the rock.
        let v0 = Vector3::new(0.8, 0.4, 0.0);
        let pos = p2(5.0, 5.2);
        let look = p.guard_margin_m + 0.5;
        assert!(s.predicted_clearance(&pos, &v0, &u, 1.0, look, &p) < 0.0);
        let (c, changed) = guard(&s, &pos, &v0, &u, 1.0, &p);
        assert!(changed);
        let kept = s.predicted_clearance(&pos, &v0, &c, 1.0, look, &p);
        assert!(kept >= p.guard_margin_m - 1e-9, "{c:?} keeps {kept}");
        // It slows or pushes down, away from the rock; it never speeds up.
        assert!(
            c.norm() <= u.norm().max(v0.norm()) + 1e-9 && c.y <= 0.0,
            "{c:?}"
        );
        // Off: untouched.
        let off = SafetyParams {
            lag_guard: false,
            ..p
        };
        assert_eq!(guard(&s, &pos, &v0, &u, 1.0, &off), (u, false));
        // NaN in: untouched, no panic.
        let nan = Vector3::new(f64::NAN, 0.0, 0.0);
        assert_eq!(guard(&s, &pos, &nan, &u, 1.0, &p), (u, false));
    }

    #[test]
    fn the_lag_guard_counts_the_charts_edge() {
        let w = open_world();
        let p = SafetyParams::default();
        let s = Surroundings {
            world: &w,
            returns: &[],
            vehicle_radius_m: 0.3,
        };
        // Along the first row (y = 0.5) but drifting south at 0.5 m/s: the disc
        // would leave the chart.
        let u = Vector3::new(1.0, 0.0, 0.0);
        let v0 = Vector3::new(1.0, -0.5, 0.0);
        let (c, changed) = guard(&s, &p2(5.5, 0.5), &v0, &u, 1.0, &p);
        assert!(changed && c.y > 0.0, "{c:?}");
    }
}
