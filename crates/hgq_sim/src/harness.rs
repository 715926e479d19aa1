//! The steps of a one-process mission ([`crate::mission::run_mission`]): the
//! simulated vehicle and sonar in the [`TrueWorld`], collisions counted by the
//! [`CollisionMonitor`] and rates kept by [`Every`] (as in the `auv_sim` node), and
//! both planning levels fed exactly as the nodes feed them. The
//! [`MissionReport`] is filled in as the mission goes.

use crate::live::{CollisionMonitor, Every, TrueWorld};
use crate::mission::{Contact, MissionConfig, MissionReport, SelectorInput};
use crate::scenario::Scenario;
use crate::sonar::{base_link_to_map, Detection, Sonar, SonarParams};
use crate::vehicle::{Auv, Odometry, Twist, VehicleParams, VehicleState};
use hgq_core::guidance::distance_to_path;
use hgq_core::mission::{
    body_command, position_variance, BlockPlannerCore, MissionError, PathSelectorCore, Phase,
    RouteUse,
};
use hgq_core::planner::SwitchOutcome;
use hgq_core::smoothing::segment_box_distance;
use hgq_core::{Cell, Point};
use nalgebra::Matrix3;
use std::time::{Duration, Instant};

/// The reported minimum clearance looks this far, m (a bound on the per-step cost).
const CLEARANCE_HORIZON_M: f64 = 5.0;

/// A new obstacle's cells, with the mission time the sonar first saw one of them.
struct Watched {
    cells: Vec<Cell>,
    seen: Option<f64>,
}

/// A running one-process mission: the simulated world and vehicle, both planning
/// levels, the rates, and the report so far.
pub(crate) struct Harness<'a> {
    cfg: &'a MissionConfig,
    truth: TrueWorld,
    monitor: CollisionMonitor,
    auv: Auv,
    sonar: Sonar,
    upper: BlockPlannerCore,
    selector: PathSelectorCore,
    dims: usize,
    sonar_every: Every,
    control_every: Every,
    progress_every: Every,
    /// The body command applied until the next control tick.
    cmd: Twist,
    /// The path version the last control tick saw.
    seen_version: u64,
    /// New obstacles whose reaction latency is not known yet.
    watch_new: Vec<Watched>,
    t: f64,
    step: usize,
    last_pos: Point,
    report: MissionReport,
}

/// `scenario` as simulated: with `noise` false, a noise-free vehicle and sonar (the
/// sonar's geometry and rate kept).
fn simulated(scenario: &Scenario, noise: bool) -> Scenario {
    let mut sc = scenario.clone();
    if !noise {
        sc.vehicle = VehicleParams::noise_free();
        sc.sonar = SonarParams {
            range_m: sc.sonar.range_m,
            fov_deg: sc.sonar.fov_deg,
            vfov_deg: sc.sonar.vfov_deg,
            rate_hz: sc.sonar.rate_hz,
            ..SonarParams::noise_free()
        };
    }
    sc
}

/// A planning failure on a block route ends the mission with it, as before the
/// route's use became the core's decision.
fn planned(used: RouteUse) -> Result<(), MissionError> {
    match used {
        RouteUse::Failed(e) => Err(e),
        _ => Ok(()),
    }
}

/// Whether a lower-level outcome changed the followed path (a switch or relearn).
fn switched(o: &SwitchOutcome) -> bool {
    matches!(
        o,
        SwitchOutcome::Switched { .. } | SwitchOutcome::Relearned { .. }
    )
}

impl<'a> Harness<'a> {
    /// The mission at t = 0: the vehicle at the start, both levels on the chart.
    pub(crate) fn new(scenario: &Scenario, cfg: &'a MissionConfig) -> Result<Self, MissionError> {
        let sc = simulated(scenario, cfg.noise);
        let chart = sc.world();
        let site = &sc.site;
        let upper = BlockPlannerCore::new(
            chart.clone(),
            &site.blocks,
            site.hgq.clone(),
            cfg.upper.clone(),
        )?;
        let selector =
            PathSelectorCore::new(chart, &site.blocks, site.hgq.clone(), cfg.selector.clone())?;
        let auv = sc.auv(cfg.seed);
        let sonar = Sonar::new(sc.sonar.clone(), cfg.seed.wrapping_add(1));
        let last_pos = auv.truth().position;
        let mut report = MissionReport::new(&site.name, cfg.seed);
        report.trajectory.push(last_pos);
        Ok(Harness {
            cfg,
            truth: TrueWorld::new(&sc),
            monitor: CollisionMonitor::with_horizon(sc.vehicle.radius_m, CLEARANCE_HORIZON_M),
            sonar_every: Every::new(sonar.period_s()),
            control_every: Every::new(cfg.control_period_s),
            progress_every: Every::new(1.0),
            auv,
            sonar,
            upper,
            selector,
            dims: site.dims(),
            cmd: Twist::new(0.0, 0.0, 0.0, 0.0),
            seen_version: 0,
            watch_new: Vec::new(),
            t: 0.0,
            step: 0,
            last_pos,
            report,
        })
    }

    /// Whether the mission time is still within `max_time_s`.
    pub(crate) fn in_time(&self) -> bool {
        self.t <= self.cfg.max_time_s
    }

    /// One control cycle at the current time, before the vehicle moves: new
    /// obstacles appear, odometry and sonar reach both levels, the route and the
    /// obstacles reach the lower level, and the command is updated. True when the
    /// mission ended (goal reached or unreachable).
    pub(crate) fn sense_and_plan(&mut self) -> Result<bool, MissionError> {
        let truth = self.auv.truth();
        self.release(&truth.position);
        let version_before = self.selector.path_version();
        // Odometry -> both levels (the nodes' /auv/odom).
        let odo = self.auv.odometry();
        let cov = Matrix3::from_fn(|r, c| odo.cov_pose[r * 6 + c]);
        self.record(|t| SelectorInput::Odometry {
            t,
            position: odo.position,
            yaw: odo.yaw,
            cov,
        });
        planned(self.selector.on_odometry(self.t, odo.position, cov)?)?;
        self.upper.on_position(self.t, odo.position)?;
        let mut compute = Duration::ZERO;
        if self.sonar_every.due(self.t) {
            compute += self.scan(&truth, &odo, &cov);
        }
        self.route()?;
        compute += self.obstacles(&truth.position);
        self.after_plan_change(version_before, compute);
        Ok(self.control_every.due(self.t) && self.control(&odo))
    }

    /// Keeps the lower level's input `make(t)` when the mission records them
    /// ([`MissionConfig::record_inputs`]).
    fn record(&mut self, make: impl FnOnce(f64) -> SelectorInput) {
        if self.cfg.record_inputs {
            self.report.inputs.push(make(self.t));
        }
    }

    /// The scenario's new obstacles due now appear in the true world.
    fn release(&mut self, position: &Point) {
        for cells in self.truth.poll_obstacles(self.t, position) {
            if let Some(c) = cells.first() {
                let at = self.truth.world().grid.center(*c);
                self.report.new_obstacle_points.push(at);
            }
            self.report.new_obstacles += 1;
            self.watch_new.push(Watched { cells, seen: None });
        }
    }

    /// A sonar scan -> the belief of both levels (the nodes' /sonar/detections);
    /// returns the lower level's compute time.
    fn scan(&mut self, truth: &VehicleState, odo: &Odometry, cov: &Matrix3<f64>) -> Duration {
        let dets = self.sonar.scan(self.truth.world(), truth);
        self.note_seen(truth, &dets);
        let var = position_variance(cov, self.dims);
        let (_, skipped) = self.upper.on_detections(&odo.position, odo.yaw, var, &dets);
        if skipped.is_some() {
            self.report.detections_skipped += 1;
        }
        self.record(|t| SelectorInput::Scan {
            t,
            position: odo.position,
            yaw: odo.yaw,
            position_var: var,
            detections: dets.clone(),
        });
        let t0 = Instant::now();
        let scan = self
            .selector
            .on_scan(self.t, &odo.position, odo.yaw, var, &dets);
        let compute = t0.elapsed();
        self.note_switches(&scan.taken, truth.position);
        compute
    }

    /// Marks the new obstacles one of whose cells holds a return of `dets`.
    fn note_seen(&mut self, truth: &VehicleState, dets: &[Detection]) {
        let grid = &self.truth.world().grid;
        let t = self.t;
        for w in self.watch_new.iter_mut().filter(|w| w.seen.is_none()) {
            let hit = dets.iter().any(|d| {
                let p = base_link_to_map(&truth.position, truth.yaw, &d.point);
                grid.cell_of(&p).is_some_and(|c| w.cells.contains(&c))
            });
            if hit {
                w.seen = Some(t);
            }
        }
    }

    /// Records where the path switched, for each switch among `outcomes`.
    fn note_switches(&mut self, outcomes: &[SwitchOutcome], at: Point) {
        for _ in outcomes.iter().filter(|o| switched(o)) {
            self.report.switch_points.push(at);
        }
    }

    /// The upper level's route -> the lower level (the nodes' /hgq/block_route).
    fn route(&mut self) -> Result<(), MissionError> {
        if let Some(route) = self.upper.update(self.t)? {
            let blocks = route.blocks.clone();
            if self.report.route.is_empty() {
                self.report.route = blocks.clone();
            }
            self.record(|_| SelectorInput::Route(blocks.clone()));
            planned(self.selector.on_route(blocks)?)?;
        }
        Ok(())
    }

    /// The upper level's obstacles -> the lower level (the nodes' /hgq/obstacles);
    /// returns the lower level's compute time.
    fn obstacles(&mut self, at: &Point) -> Duration {
        let obstacles = self.upper.obstacles();
        self.record(|_| SelectorInput::Obstacles(obstacles.clone()));
        let t0 = Instant::now();
        let outcomes = self.selector.on_obstacles(&obstacles);
        let compute = t0.elapsed();
        self.note_switches(&outcomes, *at);
        compute
    }

    /// When the followed path changed this cycle: its compute time (after the first
    /// plan), and the reaction latency of each new obstacle seen before.
    fn after_plan_change(&mut self, version_before: u64, compute: Duration) {
        if self.selector.path_version() == version_before {
            return;
        }
        let report = &mut self.report;
        if version_before > 0 {
            report.plan_compute_ms.push(compute.as_secs_f64() * 1e3);
        }
        let t = self.t;
        self.watch_new.retain(|w| match w.seen {
            Some(t0) => {
                report.reaction_s.push(t - t0);
                false
            }
            None => true,
        });
    }

    /// A control tick: the lower level's velocity as a body command (the nodes'
    /// /auv/cmd_vel), and a new followed path recorded. True when the mission ended.
    fn control(&mut self, odo: &Odometry) -> bool {
        self.record(SelectorInput::Tick);
        let tick = self.selector.tick(self.t);
        let bc = body_command(
            &tick.velocity,
            &tick.look,
            odo.yaw,
            odo.yaw_rate,
            &self.cfg.selector,
        );
        self.cmd = Twist::new(bc.linear.x, bc.linear.y, bc.linear.z, bc.yaw_rate);
        if tick.path_version != self.seen_version {
            self.seen_version = tick.path_version;
            self.record_paths();
        }
        match tick.phase {
            Phase::Reached => {
                self.report.reached_goal = true;
                true
            }
            Phase::Unreachable(reason) => {
                self.report.reason = Some(reason);
                true
            }
            _ => false,
        }
    }

    /// Records the path now followed, and the first path set.
    fn record_paths(&mut self) {
        if let Some(p) = self.selector.current_path() {
            self.report.followed.push(p);
        }
        if self.report.path_set.is_empty() {
            self.report.path_set = self
                .selector
                .planner()
                .path_set()
                .paths()
                .iter()
                .map(|p| p.samples.to_vec())
                .collect();
        }
    }

    /// Moves the vehicle one step of `dt` under the command and measures the step:
    /// distance, collisions, clearance, estimate error, trajectory, progress.
    pub(crate) fn advance(&mut self, progress: &mut dyn FnMut(f64, f64)) {
        self.auv.step(&self.cmd, self.cfg.dt);
        self.t += self.cfg.dt;
        self.step += 1;
        let p = self.auv.truth().position;
        self.report.path_length += (p - self.last_pos).norm();
        self.last_pos = p;
        if self.monitor.update(self.truth.world(), &p) {
            self.report.collision_points.push(p);
            let contact = self.contact(p);
            self.report.contacts.push(contact);
        }
        if let Some((e, _, _)) = self.selector.estimate() {
            let r = &mut self.report;
            r.max_estimate_error_m = r.max_estimate_error_m.max((e - p).norm());
        }
        if self.step.is_multiple_of(self.cfg.record_every.max(1)) {
            self.report.trajectory.push(p);
        }
        if self.progress_every.due(self.t) {
            progress(self.t, (p - self.selector.goal()).norm());
        }
    }

    /// What a collision beginning with the vehicle at `p` looked like.
    fn contact(&mut self, p: Point) -> Contact {
        let cell = self.monitor.touched_cell(self.truth.world(), &p);
        let t = self.t;
        let since_appeared_s = self.truth.appeared_at(cell).map(|a| t - a);
        let line = self.selector.followed_line().to_vec();
        let known = self.selector.planner().world();
        let estimate = self.selector.estimate().map(|(e, _, _)| e);
        Contact {
            t,
            position: p,
            cell: [cell.x, cell.y, cell.z],
            known: known.grid.contains(cell) && known.is_obstacle(cell),
            since_appeared_s,
            estimate_error_m: estimate.map_or(f64::NAN, |e| (e - p).norm()),
            cross_track_m: distance_to_path(&line, &p),
            estimate_cross_track_m: estimate.map_or(f64::NAN, |e| distance_to_path(&line, &e)),
            line_clearance_m: line
                .windows(2)
                .map(|w| segment_box_distance(known, cell, &w[0], &w[1]))
                .fold(f64::INFINITY, f64::min),
            line_near: line
                .iter()
                .filter(|q| (*q - p).norm() <= 3.0)
                .copied()
                .collect(),
            known_near: known
                .obstacle_cells()
                .into_iter()
                .filter(|c| (known.grid.center(*c) - p).norm() <= 2.0)
                .map(|c| [c.x, c.y, c.z])
                .collect(),
        }
    }

    /// The report of the mission as it ended.
    pub(crate) fn finish(self) -> MissionReport {
        let (cfg, t, sel) = (self.cfg, self.t, &self.selector);
        let world = self.truth.world();
        let mut r = self.report;
        r.trajectory.push(self.last_pos);
        r.mission_s = t;
        r.phase = sel.phase().name().to_string();
        if r.reason.is_none() && !r.reached_goal && t > cfg.max_time_s {
            r.reason = Some(format!("timeout after {:.0} s", cfg.max_time_s));
        }
        r.collisions = u32::try_from(self.monitor.collisions()).unwrap_or(u32::MAX);
        r.min_clearance = self.monitor.min_clearance();
        r.switches = sel.switches();
        r.relearns = sel.relearns();
        r.reaction = sel.reaction();
        r.peer_expanded = sel.peer_expanded();
        r.known_obstacles = sel.known_obstacles().iter().map(|o| o.mean).collect();
        r.routes = self.upper.routes_planned();
        r.astar_length =
            hgq_core::astar::astar_length(world, world.start_cell(), world.goal_cell());
        r
    }
}
