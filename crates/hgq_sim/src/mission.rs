//! A closed-loop mission in one process: the simulated AUV and sonar against the
//! scenario's true world, and the two planning levels making exactly the library
//! calls the nodes make ([`hgq_core::mission::BlockPlannerCore`],
//! [`hgq_core::mission::PathSelectorCore`]). This is `hgq sim`, and the "actual
//! path" of the paper's Fig. 2.c/e. The steps of the loop are in
//! `crate::harness`, on the same [`crate::live`] pieces as the `auv_sim` node.

use crate::harness::Harness;
use crate::scenario::Scenario;
use hgq_core::detection::Detection;
use hgq_core::mission::{MissionError, ReactionStats, SelectorConfig, UpperConfig};
use hgq_core::{Block, ObstacleEstimate, Point};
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
    /// Keep every input the lower level is given, in order, in
    /// [`MissionReport::inputs`] (for replaying them through the nodes' input
    /// path). Default false.
    pub record_inputs: bool,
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
            record_inputs: false,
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
    /// Sonar scans of which the upper level skipped a detection as unusable.
    #[serde(skip_serializing_if = "is_zero")]
    pub detections_skipped: u64,
    /// The lower level's inputs in order, when [`MissionConfig::record_inputs`].
    #[serde(skip)]
    pub inputs: Vec<SelectorInput>,
}

fn is_zero(n: &u64) -> bool {
    *n == 0
}

/// One input of the lower level as `hgq sim` gives it, in the order given: what a
/// path_selector node receives as /auv/odom, /sonar/detections, /hgq/block_route,
/// /hgq/obstacles and its control timer.
#[derive(Debug, Clone, PartialEq)]
pub enum SelectorInput {
    Odometry {
        t: f64,
        position: Point,
        yaw: f64,
        cov: Matrix3<f64>,
    },
    Scan {
        t: f64,
        position: Point,
        yaw: f64,
        position_var: f64,
        detections: Vec<Detection>,
    },
    Route(Vec<Block>),
    Obstacles(Vec<ObstacleEstimate>),
    Tick(f64),
}

impl MissionReport {
    /// The report of a mission of scenario `scenario` with `seed` before it starts:
    /// nothing done, no clearance measured.
    pub fn new(scenario: &str, seed: u64) -> MissionReport {
        MissionReport {
            scenario: scenario.to_string(),
            seed,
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
            detections_skipped: 0,
            inputs: Vec::new(),
        }
    }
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
    let mut mission = Harness::new(scenario, cfg)?;
    while mission.in_time() {
        if mission.sense_and_plan()? {
            break;
        }
        mission.advance(progress);
    }
    Ok(mission.finish())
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
            // Seeds 1..20: worst 0.32 m (seed 1), 0.26 m before the lag guard
            // changed the tracks; over 1000 seeds (1001-2000, obstacles at 2 m)
            // the distribution did not move: median 0.19 m, p95 0.27 m, max
            // 0.36 m before and 0.34 m after.
            assert!(
                r.max_estimate_error_m < 0.35,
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
