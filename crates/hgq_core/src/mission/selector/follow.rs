//! The control tick of the lower level: the followed line (the path
//! string-pulled with clearance), line-of-sight guidance along it, the current
//! observer, station keeping, the stall watch and the safety layer's speed.

use super::*;
use crate::guidance::GuidanceCommand;

/// Below this horizontal speed a look gives no heading (as
/// [`crate::mission::command::body_command`]'s heading loop), m/s.
const LOOK_MIN_MPS: f64 = 0.05;
use crate::safety::{line_ahead, Surroundings, Zone};
use crate::smoothing::{
    clear_arrival, drop_back_turn, keep_clear, segment_clearance, segment_is_clear, string_pull,
    string_pull_keeping,
};

impl PathSelectorCore {
    /// The line the guidance steers along: the current path's samples pushed out
    /// towards [`SelectorConfig::desired_clearance_m`] and string-pulled keeping
    /// at least [`SelectorConfig::clearance_m`] on the known map (the samples themselves
    /// when `smooth_path` is off). Empty when no path is followed.
    pub fn followed_line(&mut self) -> &[Point] {
        let key = (self.path_version, self.known.len());
        if key != self.followed_key {
            self.followed_key = key;
            let here = self.kalman.as_ref().map(|k| k.position());
            self.followed = match self.planner.current() {
                None => Vec::new(),
                Some(p) if self.cfg.smooth_path => {
                    let world = self.planner.world();
                    let c = self.cfg.clearance_m() + self.cfg.shortcut_margin_m.max(0.0);
                    let want = self.cfg.desired_clearance_m;
                    // A path starts at the centre of the cell the vehicle was in
                    // when it was made; the line starts at the vehicle, so that
                    // cell centre (half a cell from a rock, say) can be pushed
                    // clear like any other sample.
                    let mut samples = p.samples.to_vec();
                    let near = world.grid.resolution * 1.5;
                    let mut from_vehicle = false;
                    if let (Some(h), Some(first)) = (here, samples.first()) {
                        let d = (h - first).norm();
                        if d > 1e-6 && d <= near && samples.len() >= 2 {
                            samples.insert(0, h);
                            from_vehicle = true;
                        }
                    }
                    if want > c && self.cfg.max_push_m > 0.0 {
                        let mut pushed = keep_clear(world, &samples, want, self.cfg.max_push_m);
                        if from_vehicle {
                            drop_back_turn(&mut pushed);
                        }
                        let reach = self.arrival_push();
                        if let Some(end) = clear_arrival(world, &pushed, want, reach) {
                            *pushed.last_mut().expect("a line of two samples or more") = end;
                        }
                        string_pull_keeping(world, &pushed, want, c)
                    } else {
                        string_pull(world, &samples, c)
                    }
                }
                Some(p) => p.samples.to_vec(),
            };
        }
        &self.followed
    }

    /// How far the line's end may move from the goal's cell centre
    /// ([`SelectorConfig::arrival_push_m`]), m: at most 0.6 of the goal tolerance,
    /// so the vehicle that reaches the moved end is within the tolerance of the
    /// cell centre.
    fn arrival_push(&self) -> f64 {
        self.cfg
            .arrival_push_m
            .min(0.6 * self.cfg.guidance.goal_tolerance_m)
            .max(0.0)
    }

    /// Whether the vehicle at `pos` has arrived: within the goal tolerance of the
    /// goal or of the path's end (the goal's cell centre). `done` is the
    /// guidance's own verdict on `line`, which counts when the line ends at the
    /// path's end; a line whose end was moved clear ([`clear_arrival`]) is done
    /// only at the cell centre's tolerance, and pulled towards its end until then.
    fn arrived(&self, pos: &Point, line: &[Point], done: bool) -> bool {
        let tol = self.cfg.guidance.goal_tolerance_m;
        if (pos - self.goal).norm() <= tol {
            return true;
        }
        let end = self
            .planner
            .current()
            .and_then(|p| p.samples.last().copied());
        match (end, line.last()) {
            (Some(e), Some(l)) if (e - l).norm() > 1e-9 => (pos - e).norm() <= tol,
            _ => done,
        }
    }

    /// The current observer's step over `dt` s (before this tick's command).
    fn observe_current(&mut self, dt: f64) {
        let (Some(k), true) = (&self.kalman, dt > 0.0) else {
            return;
        };
        let lag = self.cfg.guidance.vehicle_lag_s;
        let a = if lag > 0.0 {
            1.0 - (-dt / lag).exp()
        } else {
            1.0
        };
        self.lagged_cmd += (self.last_cmd - self.lagged_cmd) * a;
        let tc = self.cfg.current_observer_s;
        if !(tc > 0.0 && tc.is_finite()) {
            self.current = Vector3::zeros();
            return;
        }
        let residual = k.velocity() - self.lagged_cmd;
        if !residual.iter().all(|v| v.is_finite()) {
            return;
        }
        self.current += (residual - self.current) * (1.0 - (-dt / tc).exp());
        if self.map.grid.dims == 2 {
            self.current.z = 0.0;
        }
        let n = self.current.norm();
        let top = self.cfg.max_current_mps.max(0.0);
        if n > top {
            self.current *= top / n;
        }
    }

    /// At the goal (or where it stopped, [`Phase::Stopped`]) the vehicle holds
    /// station instead of drifting off with the current: a proportional pull
    /// toward `at` (`station_gain`, at most `station_max_speed`) with the current
    /// estimate fed forward; zero inside `station_deadband_m` when there is no
    /// current to hold against.
    fn station_keeping(&self, pos: &Point, at: &Point) -> Vector3<f64> {
        self.pull(pos, at) - self.current
    }

    /// The station keeping's pull over ground from `pos` towards `at`.
    fn pull(&self, pos: &Point, at: &Point) -> Vector3<f64> {
        let mut e = at - pos;
        if self.map.grid.dims == 2 {
            e.z = 0.0;
        }
        let mut v = if e.norm() <= self.cfg.station_deadband_m {
            Vector3::zeros()
        } else {
            e * self.cfg.station_gain
        };
        let n = v.norm();
        if n > self.cfg.station_max_speed {
            v *= self.cfg.station_max_speed / n;
        }
        v
    }

    /// Replans on the route from where the vehicle is when it has made no
    /// progress along the followed line (its length left from the vehicle's foot
    /// point) for `stall_timeout_s` while following: a path the guidance cannot
    /// make headway on, a stop the safety layer holds. A recovery, counted in
    /// [`ReactionStats::recoveries`]; a new path starts the watch again.
    fn watch_stall(&mut self, t: f64) {
        let timeout = self.cfg.stall_timeout_s;
        let pos = self.kalman.as_ref().map(|k| k.position());
        let (Phase::Following, Some(pos), true) = (&self.phase, pos, timeout > 0.0) else {
            self.stall_since = None;
            return;
        };
        let version = self.path_version;
        let ahead = line_ahead(self.followed_line(), &pos);
        let left: f64 = ahead.windows(2).skip(1).map(|w| (w[1] - w[0]).norm()).sum();
        match self.stall_since {
            Some((v, _)) if v != version => {
                self.stall_best = left;
                self.stall_since = Some((version, t));
            }
            Some(_) if left < self.stall_best - self.cfg.stall_progress_m => {
                self.stall_best = left;
                self.stall_since = Some((version, t));
            }
            Some((_, since)) if t - since >= timeout => {
                self.reaction.recoveries += 1;
                if let Err(e) = self.replan() {
                    self.phase = Phase::Unreachable(format!("recovery replan failed: {e}"));
                }
                self.stall_since = None;
            }
            Some(_) => {}
            None => {
                self.stall_best = left;
                self.stall_since = Some((version, t));
            }
        }
    }

    /// LOS guidance along `line` from `pos` over `dt` s. With `smooth_path`, the
    /// aim point's chord is kept clear of known obstacles: never closer than the
    /// clearance or, when the vehicle is nearer than that already, than it is now.
    /// The Kalman velocity feeds the pull towards the line where
    /// [`crate::guidance::GuidanceParams::cross_track_feedback`] acts (3D maps by
    /// default).
    fn steer(&mut self, line: &[Point], pos: Point, dt: f64) -> GuidanceCommand {
        let world = self.planner.world();
        let clearance = self.cfg.clearance_m();
        let feedback = self
            .cfg
            .guidance
            .cross_track_feedback
            .acts(self.map.grid.dims);
        let velocity = self
            .kalman
            .as_ref()
            .filter(|_| feedback)
            .map(|k| k.velocity());
        let dt = dt.max(1e-3);
        if self.cfg.smooth_path {
            let here = segment_clearance(world, &pos, &pos, clearance);
            let need = clearance.min(here - 0.02).max(0.0);
            let clear = |a: &Point, b: &Point| segment_is_clear(world, a, b, need);
            self.guidance.command_with(line, pos, velocity, dt, &clear)
        } else {
            let always = |_: &Point, _: &Point| true;
            self.guidance.command_with(line, pos, velocity, dt, &always)
        }
    }

    /// The proximity speed factor ([`SelectorConfig::proximity_slowdown_m`]; 1 when
    /// it is off) for the vehicle at `pos` aiming at `target`.
    fn proximity_scale(&self, pos: &Point, target: &Point) -> f64 {
        let prox = self.cfg.proximity_slowdown_m;
        if !(self.cfg.smooth_path && prox > 0.0) {
            return 1.0;
        }
        let look = (target - pos).norm().max(1e-6);
        let reach: Point = pos + (target - pos) * (look.min(self.cfg.guidance.lookahead_m) / look);
        let c = segment_clearance(
            self.planner.world(),
            pos,
            &reach,
            self.cfg.vehicle_radius_m + prox,
        );
        ((c - self.cfg.vehicle_radius_m) / prox).clamp(0.15, 1.0)
    }

    /// The safety layer ([`crate::safety::limit`]) on the ground velocity `ground`
    /// at time `t`: against the known map and the recent unexplained returns, along
    /// the rest of `line`. Returns the limited velocity and the verdict, counted in
    /// [`ReactionStats`].
    fn limit_speed(
        &mut self,
        t: f64,
        pos: &Point,
        mut ground: Vector3<f64>,
        line: &[Point],
    ) -> (Vector3<f64>, SafetyLimit) {
        let ahead = line_ahead(line, pos);
        let returns: Vec<Point> = self
            .returns
            .iter()
            .filter(|r| t - r.t <= self.cfg.safety.return_memory_s)
            .map(|r| r.point)
            .collect();
        let around = Surroundings {
            world: self.planner.world(),
            returns: &returns,
            vehicle_radius_m: self.cfg.vehicle_radius_m,
        };
        let lag = self.cfg.guidance.vehicle_lag_s;
        let mut lim = crate::safety::limit(&around, pos, &ground, &ahead, lag, &self.cfg.safety);
        let n = ground.norm();
        if n > lim.speed_limit_mps {
            ground *= lim.speed_limit_mps / n;
        }
        if let Some(v0) = self.kalman.as_ref().map(|k| k.velocity()) {
            let (guarded, changed) =
                crate::safety::guard(&around, pos, &v0, &ground, lag, &self.cfg.safety);
            if changed {
                ground = guarded;
                self.reaction.guard_ticks += 1;
                if lim.zone == Zone::Clear {
                    lim.zone = Zone::Slowdown;
                }
            }
        }
        match lim.zone {
            Zone::Clear => {}
            Zone::Slowdown => self.reaction.slowdown_ticks += 1,
            Zone::Stop => self.reaction.stop_ticks += 1,
        }
        (ground, lim)
    }

    /// The water-relative command for the ground velocity `ground`: the current
    /// estimate fed forward, then `max_speed` and (3D) `max_vertical_speed`.
    fn water_command(&self, ground: Vector3<f64>) -> Vector3<f64> {
        let mut velocity = ground - self.current;
        let top = self.cfg.guidance.max_speed;
        let n = velocity.norm();
        if n > top {
            velocity *= top / n;
        }
        let vz = velocity.z.abs();
        let vmax = self.cfg.max_vertical_speed;
        if self.map.grid.dims == 3 && vmax > 0.0 && vz > vmax {
            velocity *= vmax / vz;
        }
        velocity
    }

    /// The landmark look ([`crate::look`]): while following, once the drift
    /// observer has matched no return for `look.after_s`, the bow turns (within
    /// `look.max_offset_deg` of where it would look; any heading when that is
    /// vertical) to the heading that sees the most charted cells, so the
    /// odometry's drift stays observed (step 12's estimate keeps to the chart).
    /// Only `look`'s horizontal direction changes: the velocity command is the
    /// same.
    fn look_for_landmarks(&mut self, t: f64, look: &mut Vector3<f64>) {
        let p = self.cfg.look;
        let seen = *self.landmark_seen_t.get_or_insert(t);
        let pos = self.kalman.as_ref().map(|k| k.position());
        let acts = p.acts(self.map.grid.dims);
        let (Phase::Following, Some(pos), true) = (&self.phase, pos, acts) else {
            self.look_yaw = None;
            return;
        };
        if t - seen < p.after_s {
            self.look_yaw = None;
            return;
        }
        let h = look.x.hypot(look.y);
        let travel = (h >= LOOK_MIN_MPS).then(|| look.y.atan2(look.x));
        match crate::look::landmark_heading(&self.landmarks, &pos, travel, self.look_yaw, &p) {
            Some(yaw) => {
                let m = h.max(2.0 * LOOK_MIN_MPS);
                look.x = m * yaw.cos();
                look.y = m * yaw.sin();
                self.look_yaw = Some(yaw);
            }
            None => self.look_yaw = travel,
        }
    }

    /// One control tick at time `t`: the velocity command in `map` along the
    /// followed path (line-of-sight guidance) while following, station keeping at
    /// the goal once reached, zero otherwise.
    pub fn tick(&mut self, t: f64) -> Tick {
        let dt = match self.last_tick {
            Some(l) if t > l => (t - l).min(1.0),
            _ => 0.0,
        };
        self.last_tick = Some(t);
        self.observe_current(dt);
        let mut velocity = Vector3::zeros();
        let mut look = None;
        let mut safety = SafetyLimit::clear(self.cfg.safety.range_m);
        if let (Phase::Following, Some(pos)) =
            (&self.phase, self.kalman.as_ref().map(|k| k.position()))
        {
            if self.planner.current().is_some() {
                let line = self.followed_line().to_vec();
                let cmd = self.steer(&line, pos, dt);
                if self.arrived(&pos, &line, cmd.done) {
                    self.phase = Phase::Reached;
                    self.hold = line.last().copied();
                } else {
                    let ground = match (cmd.done, line.last()) {
                        (true, Some(end)) => self.pull(&pos, end),
                        _ => cmd.velocity * self.proximity_scale(&pos, &cmd.target),
                    };
                    let (ground, lim) = self.limit_speed(t, &pos, ground, &line);
                    safety = lim;
                    let aim = cmd.target - pos;
                    let w = self.cfg.aim_heading_mps;
                    if w > 0.0 && !cmd.done && aim.norm() > 1e-6 {
                        look = Some(ground + aim * (w / aim.norm()));
                    }
                    velocity = self.water_command(ground);
                }
            }
        }
        if let Some(pos) = self.kalman.as_ref().map(|k| k.position()) {
            match self.phase {
                Phase::Reached => {
                    let at = self.hold.unwrap_or(self.goal);
                    velocity = self.station_keeping(&pos, &at);
                }
                Phase::Stopped => {
                    let at = *self.hold.get_or_insert(pos);
                    velocity = self.station_keeping(&pos, &at);
                }
                _ => {}
            }
        }
        self.last_cmd = velocity;
        if self.map.grid.dims == 2 {
            self.last_cmd.z = 0.0;
        }
        self.watch_stall(t);
        self.safety = safety;
        let mut look = look.unwrap_or(velocity);
        if self.map.grid.dims == 2 {
            look.z = 0.0;
        }
        self.look_for_landmarks(t, &mut look);
        Tick {
            velocity,
            look,
            phase: self.phase.clone(),
            path_version: self.path_version,
            safety,
        }
    }
}
