//! The path_selector node's input path and `hgq sim` drive the same core the same
//! way: a recorded `hgq sim` mission's lower-level inputs, each turned into the ROS
//! message the node receives ([`hgq_node::convert`]) and fed through the node's own
//! input functions ([`hgq_node::inputs`]), give the paths the mission followed, in
//! the same order, with the same switches.

use hgq_core::mission::PathSelectorCore;
use hgq_core::viz::route_centres;
use hgq_core::Point;
use hgq_msgs::builtin_interfaces::Time;
use hgq_msgs::std_msgs::Header;
use hgq_node::convert::{self, OdomState};
use hgq_node::{inputs, PoseBuffer};
use hgq_sim::mission::{run_mission, MissionConfig, MissionReport, SelectorInput};
use hgq_sim::scenario::Scenario;
use nalgebra::Vector3;

fn header(frame: &str, t: f64) -> Header {
    Header::new(frame, Time::from_secs_f64(t))
}

/// Replays `report.inputs` through the node's input path; returns the followed
/// paths (one per path version a control tick saw) and the switch count.
fn through_the_node(
    sc: &Scenario,
    cfg: &MissionConfig,
    report: &MissionReport,
) -> (Vec<Vec<Point>>, u64) {
    let site = &sc.site;
    let mut core = PathSelectorCore::new(
        sc.world(),
        &site.blocks,
        site.hgq.clone(),
        cfg.selector.clone(),
    )
    .expect("core");
    let mut poses = PoseBuffer::new(200);
    let mut followed = Vec::new();
    let mut seen_version = 0;
    for input in &report.inputs {
        match input {
            SelectorInput::Odometry {
                t,
                position,
                yaw,
                cov,
            } => {
                let s = OdomState {
                    position: *position,
                    yaw: *yaw,
                    position_cov: *cov,
                    velocity_body: Vector3::zeros(),
                    yaw_rate: 0.0,
                };
                let m = convert::odometry_to_msg(header("map", *t), "base_link", &s);
                let (got, _) = inputs::selector::odometry(&mut core, *t, &m).expect("odometry");
                poses.push(*t, got);
            }
            SelectorInput::Scan { t, detections, .. } => {
                let m = convert::detections_to_cloud(header("base_link", *t), detections);
                inputs::selector::scan(
                    &mut core,
                    *t,
                    &m,
                    &poses,
                    &hgq_node::frames::Frames::default(),
                )
                .expect("scan");
            }
            SelectorInput::Route(blocks) => {
                let pts = route_centres(core.planner().blocks(), blocks);
                let m = convert::path_to_msg(header("map", 0.0), &pts);
                inputs::selector::route(&mut core, &m).expect("route");
            }
            SelectorInput::Obstacles(list) => {
                let m = convert::obstacles_to_cloud(header("map", 0.0), list);
                inputs::selector::obstacles(&mut core, &m).expect("obstacles");
            }
            SelectorInput::Tick(t) => {
                let tick = core.tick(*t);
                if tick.path_version != seen_version {
                    seen_version = tick.path_version;
                    if let Some(p) = core.current_path() {
                        followed.push(p);
                    }
                }
            }
        }
    }
    (followed, core.switches())
}

#[test]
fn the_node_input_path_follows_the_paths_hgq_sim_followed() {
    let file = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../launch_scripts/scenarios/paper_2d.yaml"
    );
    let sc = Scenario::load(file).expect("paper_2d");
    for seed in [1, 2, 3] {
        let cfg = MissionConfig {
            seed,
            record_inputs: true,
            ..MissionConfig::default()
        };
        let report = run_mission(&sc, &cfg, &mut |_, _| {}).expect("mission");
        assert!(report.reached_goal, "seed {seed}");
        assert!(report.switches >= 1, "seed {seed}: the paths must change");
        let ticks = report
            .inputs
            .iter()
            .filter(|i| matches!(i, SelectorInput::Tick(_)))
            .count();
        assert!(ticks > 100, "seed {seed}: {ticks} ticks recorded");
        let (followed, switches) = through_the_node(&sc, &cfg, &report);
        assert_eq!(switches, report.switches, "seed {seed}: switches");
        assert_eq!(
            followed.len(),
            report.followed.len(),
            "seed {seed}: path changes"
        );
        for (i, (a, b)) in followed.iter().zip(&report.followed).enumerate() {
            assert_eq!(a.len(), b.len(), "seed {seed}: path {i}");
            let worst = a
                .iter()
                .zip(b)
                .map(|(p, q)| (p - q).norm())
                .fold(0.0, f64::max);
            assert!(worst < 1e-9, "seed {seed}: path {i} differs by {worst} m");
        }
    }
}
