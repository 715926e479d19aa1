//! Line-of-sight path following with integral action (integral LOS, after Børhaug,
//! Pavlov & Pettersen 2008 and Fossen's "Handbook of Marine Craft Hydrodynamics"), in 2D
//! and 3D: turns the path being followed (`/hgq/path`, a polyline of points) and the
//! estimated position (the Kalman filter of [`crate::kalman`], paper step 12) into a
//! velocity command (`/auv/cmd_vel`).
//!
//! The paper's vehicle "has continuous actions" (step 7) under action uncertainty: water
//! currents and thrusters that "don't always give accurate actions" (section 2.3). Pure
//! LOS steering leaves a steady cross-track offset under such a constant disturbance; the
//! integral term removes it.
//!
//! Geometry, for the current segment `a -> b` with unit tangent `t`: the vehicle at `p`
//! has along-track distance `s = (p - a) . t` and cross-track vector `e = (p - a) - s t`
//! (perpendicular to `t`; in 3D it includes depth). The LOS part points at the lookahead
//! point `lookahead` metres further along the path (`Delta t - e` on a straight segment)
//! at the path speed. The integral part is a velocity bias `-k_i * integral(e) dt`
//! perpendicular to the path. It acts on velocity rather than as the usual ILOS
//! offset of the aim point, because the command here is a velocity: a bias in m/s cancels
//! a constant current at any speed, so it still holds when the speed ramps down near the
//! end of the path, where an aim-point offset in metres would lose its effect. The same
//! vector formula serves 2D (z = 0 everywhere) and 3D, so z follows the path too.
//!
//! Velocity feedback ([`CrossTrackFeedback`]): LOS pulls back to the
//! line at `U e / sqrt(Delta^2 + e^2)`, a stiffness of `max_speed / lookahead_m`
//! (0.5/s), which the vehicle's 1 s lag does not let grow on its own. With the
//! measured velocity (the Kalman filter's) a proportional-derivative pull
//! `k e - k_d de/dt` can be four times stiffer at the same damping, so a
//! disturbance the feed-forward misses leaves a quarter of the offset.
//!
//! Anti-windup: the integration rate is scaled by `Delta^2 / (Delta^2 + |e|^2)` (as in
//! Børhaug et al.'s ILOS), so far from the path (joining it, switching paths) the
//! integrator barely moves, and the bias is clamped to `max_integral_speed`.

use nalgebra::Vector3;

use crate::world::Point;

/// On which maps [`LosGuidance`] uses the measured velocity for its pull towards
/// the line ([`GuidanceParams::cross_track_gain`]): never (LOS's own pull with the
/// full-speed top-up), on 3D maps only, or always (the default: in 3D one-cell
/// shafts leave 0.2 m between the disc and the rock while the vehicle climbs
/// slowly across the current; in 2D one-cell gaps and rock corners leave the same,
/// docs/reaction.md).
pub use crate::acts_on::ActsOn as CrossTrackFeedback;

/// Velocity feedback is off while the LOS aim's direction has a cosine under this
/// with the way back to the line (more than 120° apart: the aim lies across it).
const AIM_ACROSS_COS: f64 = -0.5;

/// Tunables of [`LosGuidance`]. Defaults suit the paper's 1 m cells and a vehicle of
/// about 1 m/s.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct GuidanceParams {
    /// Lookahead distance `Delta` along the path, m. Default 2.0: with the vehicle's
    /// 1 s velocity lag the linearised cross-track loop `tau e'' + e' + (U / Delta) e = 0`
    /// has a damping ratio of 0.71 at U = Delta / (2 tau) = 1 m/s, the top speed (a
    /// shorter lookahead at that speed oscillates, a longer one drifts off under a
    /// current: the steady LOS offset is `Delta * cross current / U`); LOS practice is
    /// 1.5-2.5 vehicle lengths. Corners next to obstacles are not cut because the
    /// caller's visibility test ([`LosGuidance::command_with`]) shortens it there, and
    /// the speed follows the shortened lookahead.
    pub lookahead_m: f64,
    /// Keep full-speed LOS's pull towards the path at every speed. LOS steers by
    /// pointing the velocity, so its pull towards the line is
    /// `U * e / sqrt(Delta^2 + e^2)`. That pull shrinks with the speed `U`. When the
    /// speed drops (at corners, near the end, behind a shortened lookahead), it falls
    /// below what a disturbance the feed-forward misses can push. For example, a
    /// 0.1 m/s error in the current estimate, from thrust gain or heading bias,
    /// against 0.15 m/s at a slow corner. With `true` the pull towards the line is
    /// topped up to `max_speed * e / sqrt(lookahead_m^2 + e^2)`, the pull at full
    /// speed. The along-track speed stays as slow as computed. The cross-track loop
    /// keeps the stiffness `max_speed / lookahead_m`, 0.5/s at the defaults, for a
    /// damping ratio of 0.71 with the 1 s lag. Default `true`. On paper_2d with noise,
    /// seeds 1001-2000, runs with a contact went from 56 to 27.
    pub full_speed_cross_track: bool,
    /// Largest commanded speed, m/s. Default 1.0 (the scenario's vehicle speed).
    pub max_speed: f64,
    /// Speed never commanded below while not done, m/s. Default 0.1: enough to make
    /// progress against small disturbances near the goal without overshooting it.
    pub min_speed: f64,
    /// The speed ramps down linearly over this remaining distance to the path's end, m.
    /// Default 2.0 (one lookahead): the vehicle arrives slowly instead of overshooting.
    pub slowdown_distance_m: f64,
    /// Integral gain `k_i` on the cross-track error, (m/s) per (m s) = 1/s^2. Default 0.1:
    /// the linearised cross-track loop is `e'' + (g U / Delta) e' + g k_i e = 0` for a thrust
    /// gain `g`; with U = 1 m/s, Delta = 2 m its damping ratio is 0.79 at g = 1 and 0.71
    /// at g = 0.8 (a weak thruster), settling in about 20 s. 0 disables integral action.
    pub integral_gain: f64,
    /// Anti-windup clamp on the integral velocity bias, m/s. Default 0.7: cancels a cross
    /// disturbance up to 70 % of the top speed (e.g. a 0.3 m/s current with 20 % thrust loss
    /// and a 10 degree heading bias needs ~0.55) while at least ~70 % of the top speed
    /// remains for progress along the path.
    pub max_integral_speed: f64,
    /// The path counts as done within this distance of its last point, m. Default 0.5:
    /// half a cell of the paper's 1 m grid.
    pub goal_tolerance_m: f64,
    /// The vehicle's velocity time constant, s (how long it takes to follow a change
    /// of the command), used by the turn-aware speed. Default 1.0: hgq_sim's vehicle.
    pub vehicle_lag_s: f64,
    /// Turn-aware speed: the lateral overshoot allowed at a corner of the path, m.
    /// A first-order vehicle that meets a turn of angle `theta` at speed `v` keeps
    /// drifting sideways by about `v * lag * sin(theta)` (for `theta` <= 90 degrees;
    /// the full `v * lag` beyond), so the speed at a corner is limited to
    /// `corner_tolerance_m / (lag * sin(min(theta, 90 deg)))` (within
    /// [`min_speed`, `max_speed`]) and ramps up linearly from there over
    /// `slowdown_distance_m` before the corner (ending `vehicle_lag_s * max_speed`
    /// before it, where the lagging vehicle still answers earlier commands) and over
    /// `lookahead_m` after it.
    /// Default 0.25 m: with a 0.3 m vehicle on cell-centre paths 0.5 m from a cell's
    /// face, a 90 degree grid corner is taken at 0.25 m/s, a 45 degree one at
    /// 0.35 m/s, a 15 degree kink at full speed. 0 disables the limit.
    pub corner_tolerance_m: f64,
    /// Where the measured velocity feeds the pull towards the line. Default
    /// `always`.
    pub cross_track_feedback: CrossTrackFeedback,
    /// Velocity feedback's stiffness `k`, 1/s: the pull towards the line is at
    /// least `min(max_cross_track_speed, k e - k_d de/dt)`, with `de/dt` the rate
    /// at which the measured velocity takes the vehicle away from the line. With
    /// the vehicle's lag `tau` the linearised loop is
    /// `tau e'' + (1 + k_d) e' + k e = 0`: damping ratio
    /// `(1 + k_d) / (2 sqrt(k tau))`, 0.71 at the defaults (k 2.0, k_d 1.0,
    /// tau 1 s), and a steady offset `d / k` under a disturbance `d` the current
    /// estimate misses (LOS alone: `d lookahead / max_speed`, four times more).
    /// Default 2.0. On the generated 20³ maps (seeds 9001-9100) runs with a
    /// contact went from 24 / 22 / 28 to 0 / 5 / 14 at 10 / 20 / 30 % obstacles.
    pub cross_track_gain: f64,
    /// Velocity feedback's damping `k_d` (dimensionless). Default 1.0.
    pub cross_track_damping: f64,
    /// Largest pull towards the line velocity feedback asks for, m/s. Default 0.5.
    pub max_cross_track_speed: f64,
    /// Velocity feedback keeps the vehicle on the line it follows; it does not
    /// join a line far off (after a switch), which LOS does along a clear chord.
    /// It acts fully within this cross-track distance, fades out linearly to
    /// twice it, and is off beyond, m. Default 0.3: the 0.2 m a 0.3 m disc has
    /// beside a line 0.5 m from a cell, with margin. 0 turns the feedback off.
    pub cross_track_band_m: f64,
}

impl Default for GuidanceParams {
    fn default() -> Self {
        GuidanceParams {
            lookahead_m: 2.0,
            full_speed_cross_track: true,
            max_speed: 1.0,
            min_speed: 0.1,
            slowdown_distance_m: 2.0,
            integral_gain: 0.1,
            max_integral_speed: 0.7,
            goal_tolerance_m: 0.5,
            vehicle_lag_s: 1.0,
            corner_tolerance_m: 0.25,
            cross_track_feedback: CrossTrackFeedback::Always,
            cross_track_gain: 2.0,
            cross_track_damping: 1.0,
            max_cross_track_speed: 0.5,
            cross_track_band_m: 0.3,
        }
    }
}

/// One guidance output.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GuidanceCommand {
    /// Commanded velocity in the `map` frame, m/s (z = 0 for a 2D path). Zero when done.
    pub velocity: Vector3<f64>,
    /// Index `k` of the segment `path[k] -> path[k + 1]` being followed (0 for a path of
    /// fewer than two points). Never decreases while the same path is followed.
    pub progress_index: usize,
    /// Distance from the vehicle to the current segment's line, m (always >= 0).
    pub cross_track_error: f64,
    /// Whether the vehicle is within `goal_tolerance_m` of the path's last point.
    pub done: bool,
    /// The LOS aim point, `map` (the position itself when done or on bad input).
    pub target: Point,
}

/// Integral line-of-sight guidance. Keeps the progress along the path and the integral
/// state between calls; a different path resets the progress but keeps the integral,
/// since the disturbance it estimates (current, thrust bias) belongs to the water and the
/// vehicle, not to the path.
#[derive(Debug, Clone)]
pub struct LosGuidance {
    params: GuidanceParams,
    path: Vec<Point>,
    progress: usize,
    /// The integral velocity bias `-k_i * integral(e) dt`, m/s, world frame,
    /// perpendicular to the current tangent.
    bias: Vector3<f64>,
}

impl LosGuidance {
    /// A guidance law with `params` (see [`GuidanceParams`] for the defaults).
    pub fn new(params: GuidanceParams) -> Self {
        LosGuidance {
            params,
            path: Vec::new(),
            progress: 0,
            bias: Vector3::zeros(),
        }
    }

    /// The parameters in use.
    pub fn params(&self) -> &GuidanceParams {
        &self.params
    }

    /// The current integral velocity bias `-k_i * integral(e) dt`, m/s.
    pub fn integral_bias(&self) -> Vector3<f64> {
        self.bias
    }

    /// Forgets progress and integral state.
    pub fn reset(&mut self) {
        self.path.clear();
        self.progress = 0;
        self.bias = Vector3::zeros();
    }

    /// The velocity command for a vehicle at `position` following `path`, `dt` seconds
    /// after the previous call (used for the integral; a non-positive or non-finite `dt`
    /// freezes it). A NaN/inf `position` yields a zero command and changes no state. An
    /// empty path yields a zero command with `done == true`.
    pub fn command(&mut self, path: &[Point], position: Point, dt: f64) -> GuidanceCommand {
        self.command_with(path, position, None, dt, &|_: &Point, _: &Point| true)
    }

    /// [`LosGuidance::command`] with a visibility test for the aim point: `clear(from,
    /// to)` says whether the straight line from the vehicle's `position` to the LOS
    /// target keeps the clearance the caller wants (e.g. from the known obstacles, see
    /// [`crate::smoothing`]). When it does not, the lookahead is shortened (bisection,
    /// down to 5 % of `lookahead_m`) to the farthest target whose line is clear, and
    /// when even that is not, the vehicle aims at its foot point on the path (the path
    /// itself keeps the clearance): at a corner next to an obstacle it turns late
    /// instead of cutting the corner. A shortened lookahead also lowers the speed (see
    /// [`GuidanceParams::vehicle_lag_s`]). `velocity` is the vehicle's measured
    /// velocity over ground: given (where the caller's
    /// [`GuidanceParams::cross_track_feedback`] acts), it stiffens the pull towards
    /// the line ([`GuidanceParams::cross_track_gain`]); `None` leaves plain ILOS.
    /// Stays pure: the caller owns the map.
    pub fn command_with(
        &mut self,
        path: &[Point],
        position: Point,
        velocity: Option<Vector3<f64>>,
        dt: f64,
        clear: &dyn Fn(&Point, &Point) -> bool,
    ) -> GuidanceCommand {
        let zero = Vector3::zeros();
        if path.is_empty() {
            return GuidanceCommand {
                velocity: zero,
                progress_index: 0,
                cross_track_error: 0.0,
                done: true,
                target: position,
            };
        }
        if !position.iter().all(|v| v.is_finite()) || !path.iter().flatten().all(|v| v.is_finite())
        {
            return GuidanceCommand {
                velocity: zero,
                progress_index: self.progress,
                cross_track_error: f64::NAN,
                done: false,
                target: position,
            };
        }
        if self.path.as_slice() != path {
            self.path = path.to_vec();
            self.progress = nearest_segment(path, &position);
        }
        let end = path[path.len() - 1];
        let to_end = (end - position).norm();
        let nseg = path.len().saturating_sub(1);

        // Advance along the path: never backwards.
        while self.progress + 1 < nseg {
            let (a, b) = (path[self.progress], path[self.progress + 1]);
            let len = (b - a).norm();
            let s = if len > 0.0 {
                (position - a).dot(&((b - a) / len))
            } else {
                0.0
            };
            // Past the segment's end, or nearer the next segment than this one (a
            // turn of more than 90 degrees is rounded without ever passing the end's
            // perpendicular; staying on the old segment there would wind up the
            // integral against the turn).
            let next = point_segment_distance(&position, &b, &path[self.progress + 2]);
            if s >= len || next < point_segment_distance(&position, &a, &b) {
                self.progress += 1;
            } else {
                break;
            }
        }

        // Along/cross-track on the current segment (a single point: straight at it).
        let (a, b) = if nseg == 0 {
            (position, end)
        } else {
            (path[self.progress], path[self.progress + 1])
        };
        let seg = b - a;
        let len = seg.norm();
        let (s, e_vec, tangent) = if len > 0.0 {
            let t = seg / len;
            let s = (position - a).dot(&t);
            (s, (position - a) - s * t, Some(t))
        } else {
            (0.0, zero, None)
        };
        let e = e_vec.norm();

        if to_end <= self.params.goal_tolerance_m {
            return GuidanceCommand {
                velocity: zero,
                progress_index: self.progress,
                cross_track_error: e,
                done: true,
                target: end,
            };
        }

        // Integral with anti-windup (rate scaling and clamping).
        let p = &self.params;
        if let Some(t) = tangent {
            // Keep only the part perpendicular to this segment (the frame turns at corners).
            self.bias -= self.bias.dot(&t) * t;
            if p.integral_gain > 0.0 && dt.is_finite() && dt > 0.0 {
                let d2 = p.lookahead_m * p.lookahead_m;
                self.bias -= p.integral_gain * e_vec * dt * d2 / (d2 + e * e);
            }
            let m = self.bias.norm();
            if m > p.max_integral_speed {
                self.bias *= p.max_integral_speed / m;
            }
        }

        // LOS: towards the point `lookahead` beyond the projection, clamped at the end,
        // pulled back while the chord from the foot point to it is not clear.
        let s_foot = s.clamp(0.0, len);
        let foot = point_along(path, self.progress, s_foot);
        let mut target = point_along(path, self.progress, s + p.lookahead_m);
        let mut look = p.lookahead_m;
        if nseg > 0 && !clear(&position, &target) {
            let (mut lo, mut hi) = (0.05 * p.lookahead_m, p.lookahead_m);
            let lo_target = point_along(path, self.progress, s_foot + lo);
            if clear(&position, &lo_target) {
                for _ in 0..10 {
                    let mid = 0.5 * (lo + hi);
                    if clear(&position, &point_along(path, self.progress, s_foot + mid)) {
                        lo = mid;
                    } else {
                        hi = mid;
                    }
                }
                target = point_along(path, self.progress, s_foot + lo);
            } else {
                target = foot;
            }
            look = lo;
        }
        let dir = target - position;
        // Speed: ramps down over the remaining distance (along the path from the
        // projection, at least the straight line to the end), and before and after
        // corners (turn-aware speed).
        let remaining = remaining_length(path, self.progress, s).max(to_end);
        let ramp = p.max_speed * remaining / p.slowdown_distance_m;
        // A shortened lookahead stiffens the cross-track loop; with the vehicle's lag
        // `tau` the linearised loop `tau e'' + e' + (U / Delta) e = 0` keeps a damping
        // ratio of at least 0.7 for U <= Delta / (2 tau), so the speed follows the
        // lookahead actually used (at the defaults, 2 m / (2 * 1 s) = 1 m/s, the top
        // speed).
        let damping = if p.vehicle_lag_s > 0.0 {
            look / (2.0 * p.vehicle_lag_s)
        } else {
            f64::INFINITY
        };
        let mut speed = ramp
            .min(corner_speed_limit(path, self.progress, s_foot, p))
            .min(damping)
            .clamp(p.min_speed, p.max_speed);
        let n = dir.norm();
        let los = if n > 1e-12 { dir / n } else { zero };
        // Cross-track pull that does not shrink with the speed (see
        // `GuidanceParams::full_speed_cross_track`): topped up to full-speed LOS's.
        let mut b = self.bias;
        if tangent.is_some() && e > 1e-9 && p.full_speed_cross_track {
            let toward = -e_vec / e;
            let mut want = p.max_speed * e / (p.lookahead_m * p.lookahead_m + e * e).sqrt();
            if let Some(v) = velocity.filter(|v| v.iter().all(|c| c.is_finite())) {
                // de/dt: how fast the measured velocity takes the vehicle off the line.
                let e_rate = -v.dot(&toward);
                let pd = (p.cross_track_gain * e + p.cross_track_damping * e_rate)
                    .min(p.max_cross_track_speed);
                // Tracking, not joining: full within the band, none beyond twice it;
                // and none while the aim lies more than 120° from the way back to
                // the line (rounding a sharp corner from inside it, the aim point
                // is on the next leg and a pull back to this one held the vehicle
                // still inside the turn: noisy paper_2d seed 3453 at 2.0 m, 200 s;
                // at 90° the feedback also left the rock corners it keeps clear).
                let band = p.cross_track_band_m;
                let fade = if band > 0.0 && los.dot(&toward) >= AIM_ACROSS_COS {
                    ((2.0 * band - e) / band).clamp(0.0, 1.0)
                } else {
                    0.0
                };
                want += fade * (pd - want).max(0.0);
            }
            let have = speed * los.dot(&toward);
            if have < want {
                b += toward * (want - have.max(0.0));
            }
        }
        // The bias has priority; the LOS speed gets what is left under max_speed:
        // |speed * los + bias| <= max_speed.
        let m = b.norm();
        if m > p.max_speed {
            b *= p.max_speed / m;
        }
        let ub = los.dot(&b);
        let room = (ub * ub - b.norm_squared() + p.max_speed * p.max_speed).max(0.0);
        speed = speed.min((-ub + room.sqrt()).max(0.0));
        let velocity = los * speed + b;
        GuidanceCommand {
            velocity,
            progress_index: self.progress,
            cross_track_error: e,
            done: false,
            target,
        }
    }
}

/// The turn angle at vertex `k` (between segments `k - 1` and `k`), radians in
/// [0, pi]; 0 for an end point or a zero-length neighbour segment.
fn turn_angle(path: &[Point], k: usize) -> f64 {
    if k == 0 || k + 1 >= path.len() {
        return 0.0;
    }
    let (u, v) = (path[k] - path[k - 1], path[k + 1] - path[k]);
    let (nu, nv) = (u.norm(), v.norm());
    if nu < 1e-12 || nv < 1e-12 {
        return 0.0;
    }
    (u.dot(&v) / (nu * nv)).clamp(-1.0, 1.0).acos()
}

/// The speed allowed at a corner of turn angle `theta` (see
/// [`GuidanceParams::corner_tolerance_m`]).
fn corner_speed(theta: f64, p: &GuidanceParams) -> f64 {
    let lateral = p.vehicle_lag_s * theta.min(std::f64::consts::FRAC_PI_2).sin();
    if p.corner_tolerance_m <= 0.0 || lateral <= 1e-9 {
        return p.max_speed;
    }
    (p.corner_tolerance_m / lateral).clamp(p.min_speed, p.max_speed)
}

/// The turn-aware speed limit at along-track `s` on segment `k`: for the corner
/// behind (at the segment's start, `s` metres back) and every corner ahead within
/// `slowdown_distance_m`, the corner's speed plus a linear ramp in the distance to
/// it (over `lookahead_m` after, `slowdown_distance_m` before it).
fn corner_speed_limit(path: &[Point], k: usize, s: f64, p: &GuidanceParams) -> f64 {
    let mut limit = p.max_speed;
    if path.len() < 3 || p.corner_tolerance_m <= 0.0 {
        return limit;
    }
    let ramp = |vc: f64, d: f64, over: f64| {
        if over <= 0.0 {
            p.max_speed
        } else {
            vc + (p.max_speed - vc) * (d.max(0.0) / over).min(1.0)
        }
    };
    // The corner just passed.
    let behind = corner_speed(turn_angle(path, k), p);
    limit = limit.min(ramp(behind, s, p.lookahead_m));
    // Corners ahead. The vehicle answers a command `lag` seconds late, i.e. about
    // `lag * max_speed` metres further on, so the ramp ends that much before the
    // corner.
    let lead = p.vehicle_lag_s.max(0.0) * p.max_speed;
    let mut d = (path[k + 1] - path[k]).norm() - s;
    let mut i = k + 1;
    while i + 1 < path.len() && d < p.slowdown_distance_m + lead {
        let vc = corner_speed(turn_angle(path, i), p);
        limit = limit.min(ramp(vc, d - lead, p.slowdown_distance_m));
        d += (path[i + 1] - path[i]).norm();
        i += 1;
    }
    limit
}

/// Distance from `p` to the line segment `a -> b`.
fn point_segment_distance(p: &Point, a: &Point, b: &Point) -> f64 {
    let ab = b - a;
    let l2 = ab.norm_squared();
    let u = if l2 > 0.0 {
        ((p - a).dot(&ab) / l2).clamp(0.0, 1.0)
    } else {
        0.0
    };
    (a + u * ab - p).norm()
}

/// Cross-track distance: from `p` to the nearest point of the polyline `path`
/// (to its only point for one sample; infinite for none).
pub fn distance_to_path(path: &[Point], p: &Point) -> f64 {
    match path {
        [] => f64::INFINITY,
        [a] => (a - p).norm(),
        _ => {
            let k = nearest_segment(path, p);
            point_segment_distance(p, &path[k], &path[k + 1])
        }
    }
}

/// The segment whose line segment is closest to `p` (first on ties).
fn nearest_segment(path: &[Point], p: &Point) -> usize {
    let mut best = (f64::INFINITY, 0usize);
    for k in 0..path.len().saturating_sub(1) {
        let d = point_segment_distance(p, &path[k], &path[k + 1]);
        if d < best.0 {
            best = (d, k);
        }
    }
    best.1
}

/// The point `dist` metres along the path from `path[k]` (clamped to the end; a negative
/// `dist` extrapolates backwards along segment `k`).
fn point_along(path: &[Point], k: usize, mut dist: f64) -> Point {
    let last = path[path.len() - 1];
    let mut i = k;
    while i + 1 < path.len() {
        let (a, b) = (path[i], path[i + 1]);
        let len = (b - a).norm();
        if dist <= len || i + 2 == path.len() {
            if len == 0.0 {
                return b;
            }
            return a + (b - a) * (dist.min(len) / len);
        }
        dist -= len;
        i += 1;
    }
    last
}

/// Path length from along-track `s` on segment `k` to the end.
fn remaining_length(path: &[Point], k: usize, s: f64) -> f64 {
    if path.len() < 2 {
        return 0.0;
    }
    let seg = (path[k + 1] - path[k]).norm();
    let rest: f64 = path[k + 1..].windows(2).map(|w| (w[1] - w[0]).norm()).sum();
    (seg - s).max(0.0) + rest
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn straight_line_on_the_path_goes_along_it_at_max_speed() {
        let mut g = LosGuidance::new(GuidanceParams::default());
        let path = [Point::new(0.0, 0.0, 0.0), Point::new(10.0, 0.0, 0.0)];
        let c = g.command(&path, Point::new(1.0, 0.0, 0.0), 0.1);
        assert!((c.velocity - Vector3::new(1.0, 0.0, 0.0)).norm() < 1e-12);
        assert_eq!(c.cross_track_error, 0.0);
        assert!(!c.done);
        // 1 m to the left (+y): steer back at atan(1/2) with full speed.
        let c = g.command(&path, Point::new(3.0, 1.0, 0.0), 0.1);
        assert!((c.cross_track_error - 1.0).abs() < 1e-12);
        assert!((c.velocity.norm() - 1.0).abs() < 1e-12);
        // LOS part: unit (2, -1) at the remaining speed; integral part:
        // -0.1 * 1 m * 0.1 s * 4 / (4 + 1) = -0.008 m/s in y.
        let b = Vector3::new(0.0, -0.008, 0.0);
        assert!((g.integral_bias() - b).norm() < 1e-12);
        let los = Vector3::new(2.0, -1.0, 0.0) / 5f64.sqrt();
        let along = c.velocity - b;
        assert!((along.normalize() - los).norm() < 1e-9);
    }

    #[test]
    fn slows_near_the_end_and_reports_done() {
        let mut g = LosGuidance::new(GuidanceParams::default());
        let path = [Point::new(0.0, 0.0, 0.0), Point::new(10.0, 0.0, 0.0)];
        let c = g.command(&path, Point::new(9.0, 0.0, 0.0), 0.1);
        assert!((c.velocity.norm() - 0.5).abs() < 1e-12); // 1 m left of a 2 m ramp
        let c = g.command(&path, Point::new(9.45, 0.0, 0.0), 0.1);
        assert!((c.velocity.norm() - 0.275).abs() < 1e-12);
        let c = g.command(&path, Point::new(9.6, 0.2, 0.0), 0.1);
        assert!(c.done);
        assert_eq!(c.velocity, Vector3::zeros());
        // The floor: a long ramp would ask for less than min_speed.
        let mut g = LosGuidance::new(GuidanceParams {
            slowdown_distance_m: 20.0,
            ..GuidanceParams::default()
        });
        let c = g.command(&path, Point::new(9.45, 0.0, 0.0), 0.1);
        assert!((c.velocity.norm() - 0.1).abs() < 1e-12);
    }

    #[test]
    fn progress_never_goes_backwards() {
        let mut g = LosGuidance::new(GuidanceParams::default());
        let path = [
            Point::new(0.0, 0.0, 0.0),
            Point::new(5.0, 0.0, 0.0),
            Point::new(5.0, 5.0, 0.0),
            Point::new(0.0, 5.0, 0.0),
        ];
        assert_eq!(
            g.command(&path, Point::new(1.0, 0.0, 0.0), 0.1)
                .progress_index,
            0
        );
        assert_eq!(
            g.command(&path, Point::new(5.2, 1.0, 0.0), 0.1)
                .progress_index,
            1
        );
        assert_eq!(
            g.command(&path, Point::new(4.0, 5.1, 0.0), 0.1)
                .progress_index,
            2
        );
        // Back near the first segment: progress is kept.
        assert_eq!(
            g.command(&path, Point::new(1.0, 0.2, 0.0), 0.1)
                .progress_index,
            2
        );
        // A new path restarts from its nearest segment.
        let other = [Point::new(0.0, 0.0, 0.0), Point::new(0.0, 9.0, 0.0)];
        assert_eq!(
            g.command(&other, Point::new(0.2, 3.0, 0.0), 0.1)
                .progress_index,
            0
        );
    }

    #[test]
    fn distance_to_path_is_the_cross_track_distance() {
        let path = [
            Point::new(0.0, 0.0, 0.0),
            Point::new(4.0, 0.0, 0.0),
            Point::new(4.0, 4.0, 0.0),
        ];
        assert!((distance_to_path(&path, &Point::new(2.0, 0.3, 0.0)) - 0.3).abs() < 1e-12);
        assert!((distance_to_path(&path, &Point::new(4.5, 2.0, 0.0)) - 0.5).abs() < 1e-12);
        // Past the end: the distance to the last sample.
        assert!((distance_to_path(&path, &Point::new(4.0, 7.0, 0.0)) - 3.0).abs() < 1e-12);
        assert_eq!(
            distance_to_path(&path[..1], &Point::new(3.0, 4.0, 0.0)),
            5.0
        );
        assert_eq!(distance_to_path(&[], &Point::zeros()), f64::INFINITY);
    }

    #[test]
    fn degenerate_inputs() {
        let mut g = LosGuidance::new(GuidanceParams::default());
        let c = g.command(&[], Point::zeros(), 0.1);
        assert!(c.done && c.velocity == Vector3::zeros());
        // A single point: go straight at it.
        let c = g.command(&[Point::new(3.0, 4.0, 0.0)], Point::zeros(), 0.1);
        assert!((c.velocity - Vector3::new(0.6, 0.8, 0.0)).norm() < 1e-12);
        assert!(!c.done);
        // NaN position: zero command, no state change.
        let path = [Point::new(0.0, 0.0, 0.0), Point::new(10.0, 0.0, 0.0)];
        g.command(&path, Point::new(2.0, 1.0, 0.0), 0.1);
        let off = g.integral_bias();
        let c = g.command(&path, Point::new(f64::NAN, 1.0, 0.0), 0.1);
        assert_eq!(c.velocity, Vector3::zeros());
        assert!(!c.done);
        assert_eq!(g.integral_bias(), off);
        // Duplicate points are harmless.
        let dup = [Point::zeros(), Point::zeros(), Point::new(4.0, 0.0, 0.0)];
        let c = g.command(&dup, Point::new(0.5, 0.0, 0.0), 0.1);
        assert!(c.velocity.x > 0.9 && c.velocity.iter().all(|v| v.is_finite()));
    }

    #[test]
    fn integral_is_rate_limited_far_away_clamped_and_saturation_safe() {
        let p = GuidanceParams::default();
        let mut g = LosGuidance::new(p);
        let path = [Point::new(0.0, 0.0, 0.0), Point::new(100.0, 0.0, 0.0)];
        // 20 m off the path: rate scaled by 4 / 404.
        g.command(&path, Point::new(5.0, 20.0, 0.0), 1.0);
        let far = g.integral_bias().norm();
        assert!((far - 0.1 * 20.0 * 4.0 / 404.0).abs() < 1e-12, "{far}");
        // Near the path for a long time: clamped, and the command still within max_speed
        // with the bias intact.
        for _ in 0..10_000 {
            g.command(&path, Point::new(5.0, 1.0, 0.0), 0.1);
        }
        assert!((g.integral_bias().norm() - p.max_integral_speed).abs() < 1e-12);
        let c = g.command(&path, Point::new(5.0, 1.0, 0.0), 0.1);
        assert!((c.velocity.norm() - p.max_speed).abs() < 1e-9);
        assert!((c.velocity.y + p.max_integral_speed).abs() < 0.4); // mostly the bias
        assert!(c.velocity.x > 0.3);
        // A bias along the new tangent is dropped at a corner (only cross-track counts).
        let turn = [Point::new(5.0, 1.0, 0.0), Point::new(5.0, 50.0, 0.0)];
        g.command(&turn, Point::new(5.0, 2.0, 0.0), 0.0);
        assert!(g.integral_bias().y.abs() < 1e-12);
    }

    #[test]
    fn slows_before_and_after_a_corner() {
        let p = GuidanceParams::default();
        let path = [
            Point::new(0.0, 0.0, 0.0),
            Point::new(10.0, 0.0, 0.0),
            Point::new(10.0, 10.0, 0.0),
        ];
        let speed = |x: f64, y: f64| {
            let mut g = LosGuidance::new(p);
            g.command(&path, Point::new(x, y, 0.0), 0.0).velocity.norm()
        };
        // Far from the corner: full speed; at it: corner_tolerance / (lag * sin 90).
        assert!((speed(2.0, 0.0) - 1.0).abs() < 1e-12);
        assert!((speed(9.9, 0.0) - 0.25).abs() < 1e-9, "{}", speed(9.9, 0.0));
        // The ramp starts lag * max_speed + slowdown = 3 m before the corner.
        assert!((speed(7.0, 0.0) - 1.0).abs() < 1e-12);
        assert!((speed(8.0, 0.0) - (0.25 + 0.75 * 0.5)).abs() < 1e-9);
        // After the corner it ramps up over the lookahead.
        assert!((speed(10.0, 1.0) - (0.25 + 0.75 * 0.5)).abs() < 1e-9);
        assert!((speed(10.0, 3.0) - 1.0).abs() < 1e-12);
        // A gentle kink is taken at full speed; 0 tolerance disables the limit.
        let kink = [
            Point::new(0.0, 0.0, 0.0),
            Point::new(10.0, 0.0, 0.0),
            Point::new(20.0, 1.0, 0.0),
        ];
        let mut g = LosGuidance::new(p);
        let v = g
            .command(&kink, Point::new(9.9, 0.0, 0.0), 0.0)
            .velocity
            .norm();
        assert!((v - 1.0).abs() < 1e-9, "{v}");
        let mut g = LosGuidance::new(GuidanceParams {
            corner_tolerance_m: 0.0,
            ..p
        });
        let v = g
            .command(&path, Point::new(9.9, 0.0, 0.0), 0.0)
            .velocity
            .norm();
        assert!((v - 1.0).abs() < 1e-12);
    }

    #[test]
    fn a_blocked_line_of_sight_shortens_the_lookahead_and_the_speed() {
        let p = GuidanceParams {
            corner_tolerance_m: 0.0,
            ..GuidanceParams::default()
        };
        let path = [
            Point::new(0.0, 0.0, 0.0),
            Point::new(10.0, 0.0, 0.0),
            Point::new(10.0, 10.0, 0.0),
        ];
        // Inside corner at (10, 0): only targets on the first segment are "clear".
        let clear = |_: &Point, b: &Point| b.y <= 1e-9;
        let mut g = LosGuidance::new(p);
        let c = g.command_with(&path, Point::new(9.5, 0.0, 0.0), None, 0.0, &clear);
        // Aim at (10, 0): 0.5 m ahead, speed 0.5 m / (2 * 1 s) = 0.25 m/s, no cut.
        assert!(
            (c.target - Point::new(10.0, 0.0, 0.0)).norm() < 3e-3,
            "{:?}",
            c.target
        );
        assert!((c.velocity.norm() - 0.25).abs() < 2e-3);
        assert!(c.velocity.y.abs() < 1e-9);
        // Nothing clear at all: aim at the foot point on the path.
        let never = |_: &Point, _: &Point| false;
        let mut g = LosGuidance::new(p);
        let c = g.command_with(&path, Point::new(5.0, 0.5, 0.0), None, 0.0, &never);
        assert!((c.target - Point::new(5.0, 0.0, 0.0)).norm() < 1e-12);
        assert!(c.velocity.y < 0.0 && c.velocity.x.abs() < 1e-9);
        // The plain command is command_with an always-clear test.
        let mut a = LosGuidance::new(p);
        let mut b = LosGuidance::new(p);
        let always = |_: &Point, _: &Point| true;
        assert_eq!(
            a.command(&path, Point::new(3.0, 0.4, 0.0), 0.1),
            b.command_with(&path, Point::new(3.0, 0.4, 0.0), None, 0.1, &always)
        );
    }

    #[test]
    fn progress_advances_on_a_rounded_sharp_turn() {
        // A 135 degree turn: the vehicle rounding it never passes the first
        // segment's end perpendicular, but is nearer the second segment.
        let path = [
            Point::new(0.0, 0.0, 0.0),
            Point::new(5.0, 0.0, 0.0),
            Point::new(1.0, 4.0, 0.0),
        ];
        let mut g = LosGuidance::new(GuidanceParams::default());
        assert_eq!(
            g.command(&path, Point::new(3.0, 0.0, 0.0), 0.1)
                .progress_index,
            0
        );
        assert_eq!(
            g.command(&path, Point::new(4.2, 1.0, 0.0), 0.1)
                .progress_index,
            1
        );
    }
}

#[cfg(test)]
mod cross_track_tests {
    use super::*;

    /// Follows a straight line at the slow speed of a blocked line of sight (the
    /// aim point pulled back to 0.2 m: 0.1 m/s) with a first-order vehicle (1 s
    /// lag) pushed sideways by 0.12 m/s the command does not know about. Returns the
    /// cross-track error after 20 s.
    fn error_under_a_side_push(full_speed_cross_track: bool) -> f64 {
        side_push(full_speed_cross_track, false).0
    }

    /// [`error_under_a_side_push`] with the measured velocity fed back or not:
    /// the cross-track error after 20 s and the largest one on the way.
    fn side_push(full_speed_cross_track: bool, feedback: bool) -> (f64, f64) {
        let p = GuidanceParams {
            full_speed_cross_track,
            integral_gain: 0.0,
            ..GuidanceParams::default()
        };
        let path = [Point::new(0.0, 0.0, 0.0), Point::new(100.0, 0.0, 0.0)];
        let near = |a: &Point, b: &Point| (b - a).norm() <= 0.2;
        let mut g = LosGuidance::new(p);
        let (mut pos, mut vel) = (Point::new(1.0, 0.0, 0.0), Vector3::zeros());
        let push = Vector3::new(0.0, 0.12, 0.0);
        let dt = 0.05;
        let mut worst: f64 = 0.0;
        for _ in 0..400 {
            let measured = feedback.then_some(vel + push);
            let c = g.command_with(&path, pos, measured, dt, &near);
            vel += (c.velocity - vel) * (1.0 - (-dt / p.vehicle_lag_s).exp());
            pos += (vel + push) * dt;
            worst = worst.max(pos.y.abs());
        }
        (pos.y, worst)
    }

    #[test]
    fn velocity_feedback_quarters_the_offset_without_overshoot() {
        // k = 2/s: the steady offset is push / k = 0.06 m, a quarter of LOS's
        // 0.24 m; with the damping (0.71) the peak on the way stays within 25 %.
        let (los, los_worst) = side_push(true, false);
        let (pd, worst) = side_push(true, true);
        assert!((pd - 0.06).abs() < 0.005, "{pd}");
        assert!(worst < 1.25 * pd, "{worst}");
        assert!(los > 3.5 * pd && los_worst > 3.5 * worst, "{los} {pd}");
        // A NaN velocity is ignored (plain LOS), never a NaN command.
        let mut g = LosGuidance::new(GuidanceParams::default());
        let path = [Point::new(0.0, 0.0, 0.0), Point::new(10.0, 0.0, 0.0)];
        let always = |_: &Point, _: &Point| true;
        let nan = Some(Vector3::new(f64::NAN, 0.0, 0.0));
        let c = g.command_with(&path, Point::new(1.0, 0.3, 0.0), nan, 0.1, &always);
        assert!(c.velocity.iter().all(|v| v.is_finite()), "{:?}", c.velocity);
    }

    #[test]
    fn velocity_feedback_does_not_pull_against_an_aim_across_the_line() {
        // A V: south along x = 0, then back west-north-west. The vehicle 0.1 m
        // inside the turn, still on the first leg, its aim point on the second leg
        // beyond, west: a pull back east to the first leg would oppose the aim
        // (noisy paper_2d seed 3453 at 2.0 m stood 200 s inside such a turn), so
        // the command is plain LOS's there. On the first leg's straight part, the
        // aim ahead on it, the feedback acts.
        let p = GuidanceParams::default();
        let path = [
            Point::new(0.0, 6.0, 0.0),
            Point::new(0.0, 0.0, 0.0),
            Point::new(-3.0, 1.8, 0.0),
        ];
        let always = |_: &Point, _: &Point| true;
        let vel = Some(Vector3::new(-0.05, -0.3, 0.0));
        let cmd = |pos: Point, v: Option<Vector3<f64>>| {
            LosGuidance::new(p)
                .command_with(&path, pos, v, 0.1, &always)
                .velocity
        };
        let inside = Point::new(-0.1, 0.7, 0.0);
        assert_eq!(cmd(inside, vel), cmd(inside, None));
        assert!(
            cmd(inside, vel).x < 0.0,
            "towards the aim: {:?}",
            cmd(inside, vel)
        );
        let straight = Point::new(-0.1, 5.0, 0.0);
        let (with, without) = (cmd(straight, vel), cmd(straight, None));
        assert!(with.x > without.x + 0.1, "{with:?} against {without:?}");
    }

    #[test]
    fn velocity_feedback_does_not_join_a_far_line() {
        // 2 m off the line (a new path after a switch): LOS alone, the same
        // command with the velocity or without it.
        let path = [Point::new(0.0, 0.0, 0.0), Point::new(10.0, 0.0, 0.0)];
        let always = |_: &Point, _: &Point| true;
        let at = Point::new(1.0, 2.0, 0.0);
        let v = Some(Vector3::new(0.0, 0.3, 0.0));
        let p = GuidanceParams::default();
        let with = LosGuidance::new(p).command_with(&path, at, v, 0.1, &always);
        let without = LosGuidance::new(p).command_with(&path, at, None, 0.1, &always);
        assert_eq!(with.velocity, without.velocity);
        // 0.1 m off and drifting away at 0.3 m/s: the pull is the capped PD's.
        let at = Point::new(1.0, 0.1, 0.0);
        let c = LosGuidance::new(p).command_with(&path, at, v, 0.1, &always);
        let pull = -c.velocity.y;
        assert!(
            pull > 0.45 && pull <= p.max_cross_track_speed + 1e-9,
            "{:?}",
            c.velocity
        );
    }

    #[test]
    fn velocity_feedback_acts_where_it_is_set() {
        assert!(!CrossTrackFeedback::Off.acts(2) && !CrossTrackFeedback::Off.acts(3));
        assert!(!CrossTrackFeedback::ThreeD.acts(2) && CrossTrackFeedback::ThreeD.acts(3));
        assert!(CrossTrackFeedback::Always.acts(2) && CrossTrackFeedback::Always.acts(3));
    }

    #[test]
    fn the_pull_towards_the_path_does_not_shrink_with_the_speed() {
        // LOS alone at 0.1 m/s cannot hold against 0.12 m/s: it is carried off
        // (0.02 m/s net once it aims at the foot point).
        let off = error_under_a_side_push(false);
        assert!(off > 0.5, "{off}");
        // With the full-speed pull, the stiffness 0.5/s holds it near
        // 0.12 / 0.5 = 0.24 m.
        let on = error_under_a_side_push(true);
        assert!(on > 0.15 && on < 0.35, "{on}");
    }

    #[test]
    fn the_top_up_is_perpendicular_and_never_exceeds_the_top_speed() {
        let p = GuidanceParams::default();
        let path = [Point::new(0.0, 0.0, 0.0), Point::new(10.0, 0.0, 0.0)];
        let near = |a: &Point, b: &Point| (b - a).norm() <= 0.31;
        let c =
            LosGuidance::new(p).command_with(&path, Point::new(3.0, 0.3, 0.0), None, 0.0, &near);
        // The pull towards the line is full-speed LOS's: 1 * 0.3 / sqrt(4 + 0.09).
        let want = 0.3 / (4.09f64).sqrt();
        assert!((-c.velocity.y - want).abs() < 1e-9, "{:?}", c.velocity);
        // The along-track part stays the slow speed of the short lookahead.
        let plain = LosGuidance::new(GuidanceParams {
            full_speed_cross_track: false,
            ..p
        })
        .command_with(&path, Point::new(3.0, 0.3, 0.0), None, 0.0, &near);
        assert!((c.velocity.x - plain.velocity.x).abs() < 1e-12);
        assert!(-plain.velocity.y < want);
        // Far off the line the pull is capped so |v| stays within max_speed.
        let c =
            LosGuidance::new(p).command_with(&path, Point::new(3.0, 30.0, 0.0), None, 0.0, &near);
        assert!(c.velocity.norm() <= p.max_speed + 1e-12);
        assert!(c.velocity.y < -0.9);
    }
}
