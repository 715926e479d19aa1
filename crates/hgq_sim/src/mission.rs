//! A closed-loop mission in one process: the simulated AUV and sonar against the
//! scenario's true world, and the two planning levels making exactly the library
//! calls the nodes make ([`BlockPlannerCore`], [`PathSelectorCore`]). This is
//! `hgq sim`, and the "actual path" of the paper's Fig. 2.c/e.

use crate::collision::{clearance_within, collides, nearest_obstacle_within};
use crate::scenario::Scenario;
use crate::sonar::{Sonar, SonarParams};
use crate::vehicle::{Twist, VehicleParams};
use hgq_core::mission::{
    body_command, position_variance, BlockPlannerCore, MissionError, PathSelectorCore, Phase,
    ReactionStats, SelectorConfig, UpperConfig,
};
use hgq_core::planner::SwitchOutcome;
use hgq_core::smoothing::segment_box_distance;
use hgq_core::{Block, Point, World};
use nalgebra::Matrix3;
use serde::{Deserialize, Serialize};

/// Settings of a one-process mission.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct MissionConfig {
    /// Seed of the vehicle's and the sonar's noise.
    pub seed: u64,
    /// Simulation step, s. Default 0.05 (the node's 20 Hz odometry).
    pub dt: f64,
    /// Control (cmd_vel) period, s. Default 0.1 (10 Hz).
    pub control_period_s: f64,
    /// Give up after this much simulated time, s. Default 600.
    pub max_time_s: f64,
    /// With `false`, vehicle and sonar are noise-free (no current, drift, misses).
    pub noise: bool,
    /// Keep a sample of the true trajectory every this many steps. Default 4.
    pub record_every: usize,
    pub upper: UpperConfig,
    pub selector: SelectorConfig,
}

impl Default for MissionConfig {
    fn default() -> Self {
        MissionConfig {
            seed: 1,
            dt: 0.05,
            control_period_s: 0.1,
            max_time_s: 600.0,
            noise: true,
            record_every: 4,
            upper: UpperConfig::default(),
            selector: SelectorConfig::default(),
        }
    }
}

/// What a mission did: the figures `hgq sim --json` writes.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct MissionReport {
    pub scenario: String,
    pub seed: u64,
    pub reached_goal: bool,
    /// The final phase (`reached`, `unreachable`, `following` on a timeout, ...).
    pub phase: String,
    pub reason: Option<String>,
    /// Entries into a true obstacle (within the vehicle's radius).
    pub collisions: u32,
    /// Path switches (steps 8-11), relearns included.
    pub switches: u64,
    pub relearns: u64,
    /// New obstacles that appeared during the mission.
    pub new_obstacles: usize,
    /// Distance travelled by the true vehicle, m.
    pub path_length: f64,
    /// Smallest distance from the vehicle's centre to a true obstacle cell, m.
    pub min_clearance: f64,
    /// Simulated time until the end, s.
    pub mission_s: f64,
    /// The A* optimum on the final true world from the start, m (None when
    /// unreachable).
    pub astar_length: Option<f64>,
    /// Block routes planned by the upper level.
    pub routes: u64,
    /// The true trajectory, decimated.
    pub trajectory: Vec<Point>,
    /// Each followed path, in order (the first plan, then one per switch).
    pub followed: Vec<Vec<Point>>,
    /// Where each switch happened (true position).
    pub switch_points: Vec<Point>,
    /// Where new obstacles appeared (centres of their first cell).
    pub new_obstacle_points: Vec<Point>,
    /// Where each collision began (true position).
    pub collision_points: Vec<Point>,
    /// What each collision looked like when it began: why the vehicle was there.
    pub contacts: Vec<Contact>,
    /// Largest |Kalman estimate - truth| over the mission, m (the odometry's
    /// drift as far as the chart does not correct it, plus filter error).
    pub max_estimate_error_m: f64,
    /// Means of the obstacles the lower level took in as new (belief estimates
    /// of uncharted obstacles, false ones included).
    pub known_obstacles: Vec<Point>,
    /// The first block route.
    pub route: Vec<Block>,
    /// The first path set.
    pub path_set: Vec<Vec<Point>>,
    /// Tentative obstacles, false alarms and the safety layer's ticks.
    pub reaction: ReactionStats,
    /// Per new obstacle that the sonar saw: mission time from the first scan
    /// holding a return of one of its cells to the next change of the followed
    /// path (the reaction latency, s). Obstacles that never changed the path
    /// (they did not block it) are left out.
    pub reaction_s: Vec<f64>,
    /// Wall time of each lower-level call that changed the followed path while
    /// following (a switch, a relearn, a peer's replan), ms. Not deterministic:
    /// the only wall-clock figure of a mission.
    pub plan_compute_ms: Vec<f64>,
    /// Cells expanded by a peer planner's searches (A*, D* Lite), 0 for HGQ.
    pub peer_expanded: u64,
}

/// The state of the mission when the vehicle's disc first touched a true obstacle
/// cell: enough to tell a tracking error from a planning one.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Contact {
    /// Mission time, s.
    pub t: f64,
    /// True position of the vehicle.
    pub position: Point,
    /// The true obstacle cell touched (its index).
    pub cell: [i32; 3],
    /// Whether the lower level's map held that cell as an obstacle (false: the
    /// belief had not confirmed it, or never saw it).
    pub known: bool,
    /// Mission time since that cell appeared (None: charted from the start).
    pub since_appeared_s: Option<f64>,
    /// |Kalman estimate - truth|, m.
    pub estimate_error_m: f64,
    /// Distance from the true position to the followed (string-pulled) line, m.
    pub cross_track_m: f64,
    /// Distance from the Kalman estimate to that line, m (the tracking error the
    /// follower sees; the rest of `cross_track_m` is the estimate's error).
    pub estimate_cross_track_m: f64,
    /// Clearance of that line from the touched cell, m (what the plan left).
    pub line_clearance_m: f64,
    /// The followed line's vertices within 3 m of the vehicle, in order.
    pub line_near: Vec<Point>,
    /// The lower level's known obstacle cells within 2 m of the vehicle.
    pub known_near: Vec<[i32; 3]>,
}

/// Runs one mission of `scenario`. `progress(t, distance_to_goal)` is called about
/// once per simulated second (for a progress bar); the loop always ends by
/// `max_time_s`.
pub fn run_mission(
    scenario: &Scenario,
    cfg: &MissionConfig,
    progress: &mut dyn FnMut(f64, f64),
) -> Result<MissionReport, MissionError> {
    if !(cfg.dt.is_finite() && cfg.dt > 0.0 && cfg.max_time_s.is_finite()) {
        return Err(MissionError::Setup(
            "dt and max_time_s must be positive".into(),
        ));
    }
    let mut sc = scenario.clone();
    if !cfg.noise {
        sc.vehicle = VehicleParams::noise_free();
        sc.sonar = SonarParams {
            range_m: sc.sonar.range_m,
            fov_deg: sc.sonar.fov_deg,
            vfov_deg: sc.sonar.vfov_deg,
            rate_hz: sc.sonar.rate_hz,
            ..SonarParams::noise_free()
        };
    }
    let chart: World = sc.world();
    let mut truth_world = chart.clone();
    let mut schedule = sc.schedule();
    let mut auv = sc.auv(cfg.seed);
    let mut sonar = Sonar::new(sc.sonar.clone(), cfg.seed.wrapping_add(1));
    let radius = sc.vehicle.radius_m;

    let mut upper = BlockPlannerCore::new(
        chart.clone(),
        &sc.site.blocks,
        sc.site.hgq.clone(),
        cfg.upper.clone(),
    )?;
    let mut selector = PathSelectorCore::new(
        chart.clone(),
        &sc.site.blocks,
        sc.site.hgq.clone(),
        cfg.selector.clone(),
    )?;

    let mut report = MissionReport {
        scenario: sc.site.name.clone(),
        seed: cfg.seed,
        reached_goal: false,
        phase: String::new(),
        reason: None,
        collisions: 0,
        switches: 0,
        relearns: 0,
        new_obstacles: 0,
        path_length: 0.0,
        min_clearance: f64::INFINITY,
        mission_s: 0.0,
        astar_length: None,
        routes: 0,
        trajectory: Vec::new(),
        followed: Vec::new(),
        switch_points: Vec::new(),
        new_obstacle_points: Vec::new(),
        collision_points: Vec::new(),
        contacts: Vec::new(),
        max_estimate_error_m: 0.0,
        known_obstacles: Vec::new(),
        route: Vec::new(),
        path_set: Vec::new(),
        reaction: ReactionStats::default(),
        reaction_s: Vec::new(),
        plan_compute_ms: Vec::new(),
        peer_expanded: 0,
    };
    // New obstacles' cells, with the time the sonar first saw one of them.
    let mut watch_new: Vec<(Vec<hgq_core::Cell>, Option<f64>)> = Vec::new();

    let sonar_period = sonar.period_s();
    let mut next_sonar = 0.0;
    let mut next_control = 0.0;
    let mut next_progress = 0.0;
    let mut cmd = Twist::new(0.0, 0.0, 0.0, 0.0);
    let mut in_collision = false;
    let mut seen_version = 0;
    let mut t = 0.0;
    let mut step = 0usize;
    let mut last_pos = auv.truth().position;
    report.trajectory.push(last_pos);
    let mut appeared: std::collections::HashMap<hgq_core::Cell, f64> = Default::default();

    while t <= cfg.max_time_s {
        let truth = auv.truth();
        // New obstacles of the scenario appear in the true world.
        for shape in schedule.poll(t, &truth.position) {
            let cells = truth_world.add_shape(&shape);
            for c in &cells {
                appeared.entry(*c).or_insert(t);
            }
            if let Some(c) = cells.first() {
                report.new_obstacle_points.push(truth_world.grid.center(*c));
            }
            report.new_obstacles += 1;
            watch_new.push((cells, None));
        }
        let version_before = selector.path_version();
        let mut compute = std::time::Duration::ZERO;
        // Odometry -> both levels (the nodes' /auv/odom).
        let odo = auv.odometry();
        let cov = Matrix3::from_fn(|r, c| odo.cov_pose[r * 6 + c]);
        selector.on_odometry(t, odo.position, cov)?;
        upper.on_position(t, odo.position)?;
        // Sonar scans -> the belief (the nodes' /sonar/detections).
        if t + 1e-9 >= next_sonar {
            next_sonar += sonar_period;
            let dets = sonar.scan(&truth_world, &truth);
            for (cells, seen) in watch_new.iter_mut().filter(|(_, s)| s.is_none()) {
                let hit = dets.iter().any(|d| {
                    let p = crate::sonar::base_link_to_map(&truth.position, truth.yaw, &d.point);
                    truth_world
                        .grid
                        .cell_of(&p)
                        .is_some_and(|c| cells.contains(&c))
                });
                if hit {
                    *seen = Some(t);
                }
            }
            let var = position_variance(&cov, chart.grid.dims);
            let _ = upper.on_detections(&odo.position, odo.yaw, var, &dets);
            let t0 = std::time::Instant::now();
            let scan = selector.on_scan(t, &odo.position, odo.yaw, var, &dets);
            compute += t0.elapsed();
            for o in &scan.taken {
                if matches!(
                    o,
                    SwitchOutcome::Switched { .. } | SwitchOutcome::Relearned { .. }
                ) {
                    report.switch_points.push(truth.position);
                }
            }
        }
        // Upper level route (the nodes' /hgq/block_route).
        if let Some(route) = upper.update(t)? {
            let blocks = route.blocks.clone();
            if report.route.is_empty() {
                report.route = blocks.clone();
            }
            selector.on_route(blocks)?;
        }
        // Obstacles -> the lower level (the nodes' /hgq/obstacles).
        let t0 = std::time::Instant::now();
        let outcomes = selector.on_obstacles(&upper.obstacles());
        compute += t0.elapsed();
        for o in outcomes {
            if matches!(
                o,
                SwitchOutcome::Switched { .. } | SwitchOutcome::Relearned { .. }
            ) {
                report.switch_points.push(truth.position);
            }
        }
        if selector.path_version() != version_before {
            if version_before > 0 {
                report.plan_compute_ms.push(compute.as_secs_f64() * 1e3);
            }
            watch_new.retain(|(_, seen)| match seen {
                Some(t0) => {
                    report.reaction_s.push(t - t0);
                    false
                }
                None => true,
            });
        }
        // Control.
        if t + 1e-9 >= next_control {
            next_control += cfg.control_period_s;
            let tick = selector.tick(t);
            let bc = body_command(&tick.velocity, odo.yaw, odo.yaw_rate, &cfg.selector);
            cmd = Twist::new(bc.linear.x, bc.linear.y, bc.linear.z, bc.yaw_rate);
            if tick.path_version != seen_version {
                seen_version = tick.path_version;
                if let Some(p) = selector.current_path() {
                    report.followed.push(p);
                }
                if report.path_set.is_empty() {
                    report.path_set = selector
                        .planner()
                        .path_set()
                        .paths()
                        .iter()
                        .map(|p| p.samples.clone())
                        .collect();
                }
            }
            match tick.phase {
                Phase::Reached => {
                    report.reached_goal = true;
                    break;
                }
                Phase::Unreachable(reason) => {
                    report.reason = Some(reason);
                    break;
                }
                _ => {}
            }
        }
        auv.step(&cmd, cfg.dt);
        t += cfg.dt;
        step += 1;
        let p = auv.truth().position;
        report.path_length += (p - last_pos).norm();
        last_pos = p;
        let hit = collides(&truth_world, &p, radius);
        if hit && !in_collision {
            report.collisions += 1;
            report.collision_points.push(p);
            // A contact with no cell in reach is the disc across the map's edge: the
            // cell index just outside the map it reaches into.
            let edge_cell = || {
                let g = &truth_world.grid;
                let mut q = p;
                for i in 0..g.dims {
                    if q[i] - radius < 0.0 {
                        q[i] = -0.5 * g.resolution;
                    } else if q[i] + radius > g.size[i] {
                        q[i] = g.size[i] + 0.5 * g.resolution;
                    }
                }
                let k = |i: usize| (q[i] / g.resolution).floor() as i32;
                hgq_core::Cell::new(k(0), k(1), if g.dims == 3 { k(2) } else { 0 })
            };
            let touched = nearest_obstacle_within(&truth_world, &p, radius + 1e-6)
                .map(|(c, _)| c)
                .unwrap_or_else(edge_cell);
            {
                let cell = touched;
                let line = selector.followed_line().to_vec();
                let known = selector.planner().world();
                let line_clearance_m = line
                    .windows(2)
                    .map(|w| segment_box_distance(known, cell, &w[0], &w[1]))
                    .fold(f64::INFINITY, f64::min);
                let estimate = selector.estimate().map(|(e, _, _)| e);
                report.contacts.push(Contact {
                    t,
                    position: p,
                    cell: [cell.x, cell.y, cell.z],
                    known: known.grid.contains(cell) && known.is_obstacle(cell),
                    since_appeared_s: appeared.get(&cell).map(|a| t - a),
                    estimate_error_m: estimate.map_or(f64::NAN, |e| (e - p).norm()),
                    cross_track_m: hgq_core::guidance::distance_to_path(&line, &p),
                    estimate_cross_track_m: estimate.map_or(f64::NAN, |e| {
                        hgq_core::guidance::distance_to_path(&line, &e)
                    }),
                    line_clearance_m,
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
                });
            }
        }
        in_collision = hit;
        report.min_clearance = report
            .min_clearance
            .min(clearance_within(&truth_world, &p, 5.0));
        if let Some((e, _, _)) = selector.estimate() {
            report.max_estimate_error_m = report.max_estimate_error_m.max((e - p).norm());
        }
        if step.is_multiple_of(cfg.record_every.max(1)) {
            report.trajectory.push(p);
        }
        if t >= next_progress {
            next_progress += 1.0;
            progress(t, (p - selector.goal()).norm());
        }
    }
    report.trajectory.push(last_pos);
    report.mission_s = t;
    report.phase = selector.phase().name().to_string();
    if report.reason.is_none() && !report.reached_goal && t > cfg.max_time_s {
        report.reason = Some(format!("timeout after {:.0} s", cfg.max_time_s));
    }
    report.switches = selector.switches();
    report.relearns = selector.relearns();
    report.reaction = selector.reaction();
    report.peer_expanded = selector.peer_expanded();
    report.known_obstacles = selector.known_obstacles().iter().map(|o| o.mean).collect();
    report.routes = upper.routes_planned();
    report.astar_length = hgq_core::astar::astar_length(
        &truth_world,
        truth_world.start_cell(),
        truth_world.goal_cell(),
    );
    Ok(report)
}

#[cfg(test)]
mod tests {
    use super::*;
    use hgq_core::mission::PeerPlanner;

    fn paper_2d() -> Scenario {
        let path = concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/../../launch_scripts/scenarios/paper_2d.yaml"
        );
        Scenario::load(path).unwrap()
    }

    #[test]
    fn noise_free_paper_2d_reaches_the_goal_and_switches() {
        let sc = paper_2d();
        let cfg = MissionConfig {
            noise: false,
            ..Default::default()
        };
        let r = run_mission(&sc, &cfg, &mut |_, _| {}).unwrap();
        eprintln!(
            "reached {} t {:.1} len {:.1} switches {} relearns {} collisions {} clearance {:.2} new {} reason {:?}",
            r.reached_goal, r.mission_s, r.path_length, r.switches, r.relearns, r.collisions,
            r.min_clearance, r.new_obstacles, r.reason
        );
        assert!(r.reached_goal, "{:?}", r.reason);
        assert_eq!(r.collisions, 0);
        assert_eq!(r.new_obstacles, 3);
        // Each of the three new obstacles lands on the followed path (Fig. 2.e);
        // an obstacle of several cells may be confirmed in parts and switch twice.
        assert!((3..=6).contains(&r.switches), "switches {}", r.switches);
        assert!(r.contacts.is_empty());
        assert!(r.min_clearance >= 0.4, "clearance {}", r.min_clearance);
        // Three detours, one per new obstacle on the route.
        assert!(r.mission_s < 75.0, "{} s", r.mission_s);
        assert!(!r.route.is_empty());
        assert_eq!(r.path_set.len(), 10);
        assert!(r.collision_points.is_empty());
        assert!(r.known_obstacles.len() >= 3);
    }

    #[test]
    fn noisy_paper_2d_seeds_reach_the_goal_without_collisions() {
        let sc = paper_2d();
        for seed in 1..=3 {
            let cfg = MissionConfig {
                seed,
                ..Default::default()
            };
            let r = run_mission(&sc, &cfg, &mut |_, _| {}).unwrap();
            assert!(r.reached_goal, "seed {seed}: {:?}", r.reason);
            assert_eq!(r.collisions, 0, "seed {seed}: at {:?}", r.collision_points);
            assert_eq!(r.new_obstacles, 3, "seed {seed}");
            // Each new obstacle lies across the route, so each causes a switch.
            assert!(r.switches >= 3, "seed {seed}: switches {}", r.switches);
            assert!(r.mission_s < 120.0, "seed {seed}: {} s", r.mission_s);
            assert!(r.min_clearance > 0.3, "seed {seed}: {}", r.min_clearance);
            // Seeds 1..20: worst 0.26 m (0.24 m before the line started at the
            // vehicle and the safety layer changed the tracks).
            assert!(
                r.max_estimate_error_m < 0.3,
                "seed {seed}: {}",
                r.max_estimate_error_m
            );
        }
    }

    #[test]
    fn the_peer_planners_drive_the_same_missions_and_replan_on_new_obstacles() {
        // `hgq sim --planner astar|dstar_lite`: the same vehicle, sonar, follower and
        // safety layer with A* replanning or D* Lite repairs in place of HGQ.
        let sc = paper_2d();
        for planner in [PeerPlanner::Astar, PeerPlanner::DstarLite] {
            let cfg = MissionConfig {
                noise: false,
                selector: SelectorConfig {
                    planner,
                    ..SelectorConfig::default()
                },
                ..Default::default()
            };
            let r = run_mission(&sc, &cfg, &mut |_, _| {}).unwrap();
            assert!(r.reached_goal, "{planner:?}: {:?}", r.reason);
            assert_eq!(r.new_obstacles, 3, "{planner:?}");
            assert!(r.switches >= 2, "{planner:?}: {} switches", r.switches);
            assert!(r.peer_expanded > 0, "{planner:?}");
            assert_eq!(r.path_set.len(), 1, "{planner:?}: one path, not a set");
            // The path followed first is a shortest one (A* on the chart).
            let first = &r.followed[0];
            let len: f64 = first.windows(2).map(|w| (w[1] - w[0]).norm()).sum();
            assert!((len - 28.0).abs() < 1e-9, "{planner:?}: {len}");
        }
    }

    #[test]
    fn obstacles_appearing_2_to_3_m_ahead_are_never_touched() {
        // Issue 8: paper_2d with its three new obstacles appearing 2.0, 2.5 and
        // 3.0 m ahead (the scenario's cells, only `near_m` changed). The figures
        // were tuned on seeds 5001-5300 and 1001-2000; these seeds were not used.
        let base = paper_2d();
        for near in [2.0, 2.5, 3.0] {
            let sc = base.with_near_m(near).unwrap();
            for seed in 1..=20 {
                let cfg = MissionConfig {
                    seed,
                    ..Default::default()
                };
                let r = run_mission(&sc, &cfg, &mut |_, _| {}).unwrap();
                assert!(r.reached_goal, "near {near}, seed {seed}: {:?}", r.reason);
                // A new obstacle appears only when the vehicle comes near it; a
                // route that went round it leaves it unseen.
                assert!(r.new_obstacles >= 2, "near {near}, seed {seed}");
                assert_eq!(
                    r.collisions, 0,
                    "near {near}, seed {seed}: contacts {:?}",
                    r.contacts
                );
                assert!(r.switches >= 2, "near {near}, seed {seed}: {}", r.switches);
            }
        }
        assert!(base.with_near_m(0.0).is_none());
        assert!(base.with_near_m(f64::NAN).is_none());
    }

    #[test]
    fn the_chart_in_the_sonar_keeps_the_estimate_nearer_the_truth() {
        // The follower blind to the chart's cells in the sonar: its estimate drifts
        // with the odometry (0.02 m/sqrt(s), 0.15 m per axis after a minute).
        let sc = paper_2d();
        let (mut with_chart, mut without_chart) = (0.0, 0.0);
        for seed in 1..=20 {
            let cfg = MissionConfig {
                seed,
                ..Default::default()
            };
            with_chart += run_mission(&sc, &cfg, &mut |_, _| {})
                .unwrap()
                .max_estimate_error_m;
            let mut blind = cfg.clone();
            blind.selector.drift.enabled = false;
            without_chart += run_mission(&sc, &blind, &mut |_, _| {})
                .unwrap()
                .max_estimate_error_m;
        }
        // Measured: 3.76 m with the chart, 5.25 m without.
        assert!(
            with_chart < 0.85 * without_chart,
            "largest estimate errors, summed over seeds 1..20: {with_chart} with the chart, {without_chart} without"
        );
    }

    #[test]
    fn every_contact_is_recorded_with_its_cell_and_errors() {
        // A follower that believes the vehicle is a point and follows raw cell
        // centres with no margin touches obstacles; each contact is explained.
        let sc = paper_2d();
        let mut total = 0;
        for seed in 1..=6 {
            let cfg = MissionConfig {
                seed,
                selector: SelectorConfig {
                    vehicle_radius_m: 0.0,
                    clearance_margin_m: 0.0,
                    desired_clearance_m: 0.0,
                    smooth_path: false,
                    ..Default::default()
                },
                ..Default::default()
            };
            let r = run_mission(&sc, &cfg, &mut |_, _| {}).unwrap();
            assert_eq!(r.contacts.len(), r.collisions as usize, "seed {seed}");
            let mut truth = sc.world();
            for d in &sc.dynamic_obstacles {
                truth.add_shape(&d.shape);
            }
            for c in &r.contacts {
                let cell = hgq_core::Cell::new(c.cell[0], c.cell[1], c.cell[2]);
                assert!(truth.is_obstacle(cell), "seed {seed}: {c:?}");
                let d = crate::collision::distance_to_cell(&truth, cell, &c.position);
                assert!(d <= sc.vehicle.radius_m + 1e-6, "seed {seed}: {d} {c:?}");
                assert!(c.t > 0.0 && c.t <= r.mission_s);
                assert!(c.cross_track_m.is_finite() && c.cross_track_m >= 0.0);
                assert!(c.estimate_error_m.is_finite() && c.estimate_error_m >= 0.0);
                assert!(c.line_clearance_m >= 0.0);
                if let Some(s) = c.since_appeared_s {
                    assert!(s >= 0.0 && s <= c.t);
                }
            }
            total += r.collisions;
        }
        assert!(total > 0, "the careless follower never touched anything");
    }
}
