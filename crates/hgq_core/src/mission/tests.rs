//! The two node cores driven through whole missions on small maps.

use super::*;
use crate::blocks::Block;
use crate::drift::DriftParams;
use crate::obstacle::ObstacleEstimate;
use crate::params::HgqParams;
use crate::planner::SwitchOutcome;
use crate::smoothing::{segment_box_distance, segment_clearance, segment_is_clear};
use crate::tentative::TentativeParams;
use crate::world::{Cell, Grid};
use crate::world::{Point, World};
use nalgebra::{Matrix3, Vector3};
use std::f64::consts::FRAC_PI_2;

/// 12 x 12 m, 1 m cells, start (0.5, 0.5), goal (10.5, 10.5), a charted wall
/// x = 6, y = 2..7.
fn map() -> World {
    let mut w = World::new(
        Grid::cells2(12, 12),
        Point::new(0.5, 0.5, 0.0),
        Point::new(10.5, 10.5, 0.0),
    );
    for y in 2..8 {
        w.set_obstacle(Cell::new(6, y, 0), true);
    }
    w
}

fn upper(cfg: UpperConfig) -> BlockPlannerCore {
    BlockPlannerCore::new(map(), &[2, 2], HgqParams::default(), cfg).unwrap()
}

fn det(x: f64, y: f64) -> Detection {
    Detection {
        point: Point::new(x, y, 0.0),
        sigma: 0.05,
    }
}

/// Feeds `n` identical scans from the pose.
fn scans(u: &mut BlockPlannerCore, pos: Point, yaw: f64, d: &[Detection], n: usize) {
    for _ in 0..n {
        let (_, err) = u.on_detections(&pos, yaw, 0.0, d);
        assert!(err.is_none());
    }
}

#[test]
fn returns_from_a_charted_cell_are_not_reported_as_new_obstacles() {
    // The chart's wall x = 6, y = 2..7: returns from (6.5, 3.5) confirm a track
    // but are no news; a return from open water at (4.5, 3.5) is.
    let mut u = upper(UpperConfig {
        drift: DriftParams {
            enabled: false,
            ..DriftParams::default()
        },
        ..UpperConfig::default()
    });
    let pos = Point::new(2.5, 3.5, 0.0);
    let mut reported = Vec::new();
    for _ in 0..3 {
        let (c, err) = u.on_detections(&pos, 0.0, 0.0, &[det(4.0, 0.0), det(2.0, 0.0)]);
        assert!(err.is_none());
        reported.extend(c);
    }
    assert_eq!(reported.len(), 1, "{reported:?}");
    let obs = u.obstacles();
    assert_eq!(obs.len(), 1, "{obs:?}");
    assert!((obs[0].mean - Point::new(4.5, 3.5, 0.0)).norm() < 1e-9);
}

#[test]
fn an_obstacle_of_two_cells_whose_returns_merge_into_one_track_is_marked_whole() {
    // A new obstacle in cells (3, 9) and (4, 9) (north of the chart's wall): the
    // first returns of the two cells land 0.4 m apart and merge into one track,
    // and from then on both cells' returns (0.35 m either side of the cells'
    // border, where its mean stays) fall into it. Each cell holds half its returns, so both
    // are reported; with `extent_share` 0 only the cell of the mean is.
    let pos = Point::new(1.5, 9.5, 0.0);
    let a = det(3.8 - pos.x, 0.0); // (3, 9)
    let b = det(4.2 - pos.x, 0.0); // (4, 9)
    let (ca, cb) = (det(3.65 - pos.x, 0.0), det(4.35 - pos.x, 0.0));
    for share in [0.25, 0.0] {
        let mut u = upper(UpperConfig {
            drift: DriftParams {
                enabled: false,
                ..DriftParams::default()
            },
            extent_share: share,
            ..UpperConfig::default()
        });
        scans(&mut u, pos, 0.0, &[a, b], 1);
        scans(&mut u, pos, 0.0, &[ca, cb], 10);
        assert_eq!(u.belief().tracks().len(), 1, "{:?}", u.belief().tracks());
        let cells: Vec<Cell> = u
            .obstacles()
            .iter()
            .filter_map(|o| u.map().grid.cell_of(&o.mean))
            .collect();
        if share > 0.0 {
            assert!(cells.contains(&Cell::new(3, 9, 0)), "{cells:?}");
            assert!(cells.contains(&Cell::new(4, 9, 0)), "{cells:?}");
            assert_eq!(cells.len(), 2, "{cells:?}");
        } else {
            assert_eq!(cells.len(), 1, "{cells:?}");
        }
    }
    // One cell whose returns spill into a neighbour now and then (1 in 12)
    // marks that cell only.
    let mut u = upper(UpperConfig::default());
    let (centre, spill) = (det(3.5 - pos.x, 0.0), det(4.05 - pos.x, 0.0));
    for k in 0..24 {
        let d = if k % 12 == 5 { spill } else { centre };
        scans(&mut u, pos, 0.0, &[d], 1);
    }
    let cells: Vec<Cell> = u
        .obstacles()
        .iter()
        .filter_map(|o| u.map().grid.cell_of(&o.mean))
        .collect();
    assert_eq!(cells, vec![Cell::new(3, 9, 0)]);
}

#[test]
fn detections_in_base_link_land_in_map_for_a_rotated_vehicle() {
    let mut u = upper(UpperConfig::default());
    // Facing +y (yaw 90 deg): 2 m ahead and 1 m to the left is (-1, +2) in map.
    let pos = Point::new(3.5, 3.5, 0.0);
    scans(&mut u, pos, FRAC_PI_2, &[det(2.0, 1.0)], 3);
    let obs = u.obstacles();
    assert_eq!(obs.len(), 1, "{obs:?}");
    assert!((obs[0].mean - Point::new(2.5, 5.5, 0.0)).norm() < 1e-9);
    assert_eq!(obs[0].hits, 3);
    // Two scans are not enough to confirm (confirm_hits 3).
    let mut u = upper(UpperConfig::default());
    scans(&mut u, pos, FRAC_PI_2, &[det(2.0, 1.0)], 2);
    assert!(u.obstacles().is_empty());
    // Non-finite detections are skipped and reported, the rest used.
    let bad = Detection {
        point: Point::new(f64::NAN, 0.0, 0.0),
        sigma: 0.1,
    };
    let (_, err) = u.on_detections(&pos, FRAC_PI_2, 0.0, &[bad, det(2.0, 1.0)]);
    assert!(matches!(err, Some(MissionError::DetectionNotFinite(_))));
    assert_eq!(u.obstacles().len(), 1);
    // A non-finite pose is refused.
    let (c, err) = u.on_detections(&pos, f64::NAN, 0.0, &[det(1.0, 0.0)]);
    assert!(c.is_empty() && matches!(err, Some(MissionError::OdometryNotFinite(_))));
}

#[test]
fn charted_obstacles_are_not_reported_as_new() {
    let mut u = upper(UpperConfig::default());
    // The wall cell (6, 4) seen from (3.5, 4.5) facing +x: 3 m ahead.
    scans(&mut u, Point::new(3.5, 4.5, 0.0), 0.0, &[det(3.0, 0.0)], 5);
    assert_eq!(u.belief().confirmed().len(), 1);
    assert!(u.obstacles().is_empty());
}

#[test]
fn route_after_exploration_and_replans_on_goal_and_stats_not_on_noise() {
    let mut u = upper(UpperConfig {
        exploration_s: 5.0,
        ..Default::default()
    });
    assert_eq!(u.phase(0.0), UpperPhase::WaitingForPosition);
    assert!(u.update(0.0).unwrap().is_none());
    u.on_position(0.0, Point::new(0.5, 0.5, 0.0)).unwrap();
    assert!(
        matches!(u.phase(1.0), UpperPhase::Exploring { remaining_s } if (remaining_s - 4.0).abs() < 1e-9)
    );
    assert!(u.update(1.0).unwrap().is_none());
    let route = u
        .update(5.0)
        .unwrap()
        .expect("route after exploration")
        .clone();
    assert_eq!(route.blocks.first(), Some(&Block::new(0, 0, 0)));
    assert_eq!(route.blocks.last(), Some(&Block::new(1, 1, 0)));
    assert_eq!(u.phase(5.0), UpperPhase::Routed);
    assert_eq!(u.routes_planned(), 1);
    // Nothing changed: no replan.
    assert!(u.update(6.0).unwrap().is_none());
    // Noise: one tentative detection (unconfirmed) changes no statistics.
    scans(&mut u, Point::new(0.5, 0.5, 0.0), 0.0, &[det(2.0, 8.0)], 1);
    assert!(u.update(7.0).unwrap().is_none());
    assert_eq!(u.routes_planned(), 1);
    // A new goal: replanned.
    u.set_goal(Point::new(10.5, 1.5, 0.0)).unwrap();
    let r = u
        .update(8.0)
        .unwrap()
        .expect("replanned on a new goal")
        .clone();
    assert_eq!(r.blocks.last(), Some(&Block::new(1, 0, 0)));
    assert_eq!(u.routes_planned(), 2);
    // A cluster of confirmed obstacles in block (0, 1) changes its reward past the
    // threshold: replanned.
    let dets: Vec<Detection> = (0..4)
        .flat_map(|i| (0..3).map(move |j| det(1.0 + i as f64, 6.0 + j as f64)))
        .collect();
    scans(&mut u, Point::new(0.5, 0.5, 0.0), 0.0, &dets, 3);
    assert!(u.obstacles().len() >= 10);
    assert!(u.update(9.0).unwrap().is_some());
    assert_eq!(u.routes_planned(), 3);
}

#[test]
fn bad_goals_are_refused_and_the_old_goal_kept() {
    let mut u = upper(UpperConfig::default());
    let old = u.goal();
    assert!(matches!(
        u.set_goal(Point::new(f64::NAN, 1.0, 0.0)),
        Err(MissionError::GoalNotFinite(_))
    ));
    assert!(matches!(
        u.set_goal(Point::new(13.0, 1.0, 0.0)),
        Err(MissionError::GoalOutsideMap { .. })
    ));
    assert!(matches!(
        u.set_goal(Point::new(6.5, 3.5, 0.0)),
        Err(MissionError::GoalInObstacle(_))
    ));
    assert_eq!(u.goal(), old);
    let mut s = selector();
    assert!(s.set_goal(Point::new(6.5, 3.5, 0.0)).is_err());
    assert_eq!(s.goal(), old);
}

fn selector() -> PathSelectorCore {
    PathSelectorCore::new(
        map(),
        &[2, 2],
        HgqParams::default(),
        SelectorConfig::default(),
    )
    .unwrap()
}

fn route() -> Vec<Block> {
    vec![
        Block::new(0, 0, 0),
        Block::new(0, 1, 0),
        Block::new(1, 1, 0),
    ]
}

const COV: f64 = 1e-4;

/// Drives a kinematic vehicle (velocity = command) for up to `steps` ticks of
/// 0.1 s; returns the last tick and the positions.
fn drive(s: &mut PathSelectorCore, p: &mut Point, t: &mut f64, steps: usize) -> Tick {
    let mut last = s.tick(*t);
    for _ in 0..steps {
        *p += last.velocity * 0.1;
        *t += 0.1;
        s.on_odometry(*t, *p, Matrix3::identity() * COV).unwrap();
        last = s.tick(*t);
        if last.phase != Phase::Following {
            break;
        }
    }
    last
}

#[test]
fn waits_for_odometry_then_route_then_follows_to_the_goal() {
    let mut s = selector();
    let tick = s.tick(0.0);
    assert_eq!(tick.phase, Phase::WaitingForOdometry);
    assert_eq!(tick.velocity, Vector3::zeros());
    // A route before odometry is kept but not planned on...
    assert_eq!(
        s.on_route(route()).unwrap(),
        RouteUse::Waiting("no odometry yet")
    );
    assert_eq!(s.path_version(), 0);
    // ... until the first odometry gives a position to plan from.
    let mut p = Point::new(0.5, 0.5, 0.0);
    let used = s.on_odometry(0.0, p, Matrix3::identity() * COV).unwrap();
    assert!(
        matches!(used, RouteUse::Planned { paths } if paths >= 1),
        "{used:?}"
    );
    assert_eq!(s.phase(), &Phase::Following);
    assert_eq!(s.path_version(), 1);
    // The same route again changes nothing.
    assert_eq!(s.on_route(route()).unwrap(), RouteUse::Kept);
    assert_eq!(s.path_version(), 1);
    let path = s.current_path().unwrap();
    assert_eq!(path.first(), Some(&Point::new(0.5, 0.5, 0.0)));
    assert_eq!(path.last(), Some(&Point::new(10.5, 10.5, 0.0)));
    // The followed line is the path string-pulled: fewer points, same ends,
    // every segment clear of the wall by the clearance.
    let line = s.followed_line().to_vec();
    assert!(line.len() < path.len());
    assert_eq!(
        (line[0], line[line.len() - 1]),
        (path[0], path[path.len() - 1])
    );
    for w in line.windows(2) {
        assert!(segment_is_clear(s.planner().world(), &w[0], &w[1], 0.5));
    }
    // The same route again changes nothing.
    s.on_route(route()).unwrap();
    assert_eq!(s.path_version(), 1);
    let mut t = 0.0;
    let mut min_clear = f64::INFINITY;
    let mut last = s.tick(t);
    for _ in 0..600 {
        assert!(last.velocity.norm() <= 1.0 + 1e-9);
        p += last.velocity * 0.1;
        t += 0.1;
        min_clear = min_clear.min(segment_clearance(&map(), &p, &p, 5.0));
        s.on_odometry(t, p, Matrix3::identity() * COV).unwrap();
        last = s.tick(t);
        if last.phase == Phase::Reached {
            break;
        }
    }
    assert_eq!(last.phase, Phase::Reached, "at {p:?}");
    assert!((p - Point::new(10.5, 10.5, 0.0)).norm() <= 0.5 + 1e-9);
    assert!(min_clear >= 0.45, "clearance {min_clear}");
    // Reached stays reached and holds station: the command pulls toward the goal
    // (no current in this test), and within the deadband it is zero.
    let goal = Point::new(10.5, 10.5, 0.0);
    let hold = s.tick(t + 0.1);
    assert_eq!(hold.phase, Phase::Reached);
    assert!(hold.velocity.norm() <= 0.3 + 1e-9);
    if (goal - p).norm() > 0.1 {
        assert!(hold.velocity.dot(&(goal - p)) > 0.0, "{:?}", hold.velocity);
    }
    let mut q = p;
    for k in 0..200 {
        q += s.tick(t + 0.2 + 0.1 * k as f64).velocity * 0.1;
        s.on_odometry(t + 0.2 + 0.1 * k as f64, q, Matrix3::identity() * COV)
            .unwrap();
    }
    assert!((q - goal).norm() <= 0.2, "held at {q:?}");
    assert_eq!(s.phase(), &Phase::Reached);
    assert!(t < 40.0, "took {t} s");
}

/// The point `d` m ahead of `from` on the followed (string-pulled) line, within
/// `block_radius_m` of the path's samples, so it blocks the path.
fn ahead_on(s: &mut PathSelectorCore, from: &Point, d: f64) -> Point {
    let line = crate::safety::line_ahead(s.followed_line(), from);
    let mut left = d;
    let mut q = *line.last().unwrap();
    for w in line.windows(2).skip(1) {
        let l = (w[1] - w[0]).norm();
        if l >= left {
            q = w[0] + (w[1] - w[0]) * (left / l);
            break;
        }
        left -= l;
    }
    let path = s.current_path().unwrap();
    let near = path
        .iter()
        .map(|a| (a - q).norm())
        .fold(f64::INFINITY, f64::min);
    assert!(near <= 1.0, "{q:?} is {near} m from the path's samples");
    q
}

/// Starts `s` at the map's start on `route()` and drives it `ticks` control
/// ticks along its path; returns the position and time reached.
fn following(s: &mut PathSelectorCore, ticks: usize) -> (Point, f64) {
    let mut p = Point::new(0.5, 0.5, 0.0);
    let mut t = 0.0;
    s.on_odometry(t, p, Matrix3::identity() * COV).unwrap();
    s.on_route(route()).unwrap();
    drive(s, &mut p, &mut t, ticks);
    (p, t)
}

/// A selector that follows the path's samples themselves (no string-pulling),
/// so "on the followed line" and "on the path" are the same in these tests.
fn raw_selector(cfg: SelectorConfig) -> PathSelectorCore {
    let cfg = SelectorConfig {
        smooth_path: false,
        ..cfg
    };
    PathSelectorCore::new(map(), &[2, 2], HgqParams::default(), cfg).unwrap()
}

#[test]
fn an_obstacle_seen_close_ahead_is_taken_in_before_confirmation_and_avoided() {
    let mut s = raw_selector(SelectorConfig::default());
    let (p, t) = following(&mut s, 30);
    let o = ahead_on(&mut s, &p, 2.5);
    let cell = s.planner().world().grid.cell_of(&o).unwrap();
    let ret = |p: &Point| [det(o.x - p.x, o.y - p.y)];
    let version = s.path_version();
    // First sight: not taken yet (min_hits 2), but the safety layer sees it.
    let first = s.on_scan(t, &p, 0.0, 0.0, &ret(&p));
    assert!(first.taken.is_empty());
    let tick = s.tick(t + 0.01);
    assert!(tick.safety.free_path_m < 2.5, "{:?}", tick.safety);
    // Second sight: a tentative obstacle, the path switches away from it.
    let second = s.on_scan(t + 0.2, &p, 0.0, 0.0, &ret(&p));
    assert_eq!(second.taken.len(), 1, "{second:?}");
    assert!(s.path_version() > version);
    assert!(s.switches() >= 1);
    assert!(s.planner().world().is_obstacle(cell));
    let new_line = s.followed_line().to_vec();
    for w in new_line.windows(2) {
        assert!(segment_box_distance(s.planner().world(), cell, &w[0], &w[1]) >= 0.45);
    }
    assert_eq!(s.reaction().tentative_taken, 1);
    // Seen again: confirmed by its own hits, never dropped.
    s.on_scan(t + 0.4, &p, 0.0, 0.0, &ret(&p));
    for k in 0..6 {
        let out = s.on_scan(t + 0.6 + 0.2 * k as f64, &p, 0.0, 0.0, &[]);
        assert_eq!(out.dropped, 0);
    }
    assert!(s.planner().world().is_obstacle(cell));
}

#[test]
fn a_false_alarm_is_dropped_and_the_better_path_taken_back() {
    let mut s = raw_selector(SelectorConfig::default());
    let (mut p, mut t) = following(&mut s, 30);
    let o = ahead_on(&mut s, &p, 3.0);
    let cell = s.planner().world().grid.cell_of(&o).unwrap();
    let r = [det(o.x - p.x, o.y - p.y)];
    s.on_scan(t, &p, 0.0, 0.0, &r);
    let taken = s.on_scan(t + 0.2, &p, 0.0, 0.0, &r);
    assert_eq!(taken.taken.len(), 1);
    assert!(s.planner().world().is_obstacle(cell));
    let switched = s.path_version();
    // Not seen again for three scans: dropped, the cell is free, and the
    // lower level replans (the false alarm cost one switch).
    let mut dropped = 0;
    let mut replanned = false;
    for k in 0..4 {
        let out = s.on_scan(t + 0.4 + 0.2 * k as f64, &p, 0.0, 0.0, &[]);
        dropped += out.dropped;
        replanned |= out.replanned;
    }
    assert_eq!(dropped, 1);
    assert!(replanned);
    assert!(!s.planner().world().is_obstacle(cell));
    assert!(s.path_version() > switched);
    assert_eq!(s.reaction().false_alarm_switches, 1);
    assert!(s.known_obstacles().is_empty());
    // And the mission goes on to the goal.
    let last = drive(&mut s, &mut p, &mut t, 600);
    assert_eq!(last.phase, Phase::Reached, "at {p:?}");
}

#[test]
fn the_safety_layer_stops_the_vehicle_short_of_a_return_on_its_way() {
    // Tentative obstacles off: only the safety layer acts on the return. The
    // test vehicle follows the command at once, so no current is fed forward.
    let cfg = SelectorConfig {
        current_observer_s: 0.0,
        tentative: TentativeParams {
            enabled: false,
            ..TentativeParams::default()
        },
        ..SelectorConfig::default()
    };
    let mut s = raw_selector(cfg);
    let (mut p, mut t) = following(&mut s, 20);
    let o = ahead_on(&mut s, &p, 2.0);
    // The return is seen in every scan; the vehicle (velocity = command) must
    // never bring its disc within the stop margin of the return's disc.
    let mut nearest = f64::INFINITY;
    let mut stopped = false;
    for k in 0..100 {
        if k % 2 == 0 {
            s.on_scan(t, &p, 0.0, 0.0, &[det(o.x - p.x, o.y - p.y)]);
        }
        let tick = s.tick(t);
        stopped |= tick.safety.zone == crate::safety::Zone::Stop;
        p += tick.velocity * 0.1;
        t += 0.1;
        s.on_odometry(t, p, Matrix3::identity() * COV).unwrap();
        nearest = nearest.min((p - o).norm());
    }
    assert!(stopped);
    assert!(
        nearest >= 0.3 + 0.5 + 0.1,
        "came within {nearest} m of the return"
    );
    assert!(s.reaction().stop_ticks > 0);
}

#[test]
fn a_new_obstacle_on_the_path_switches_it() {
    let mut s = selector();
    let mut p = Point::new(0.5, 0.5, 0.0);
    let mut t = 0.0;
    s.on_odometry(t, p, Matrix3::identity() * COV).unwrap();
    s.on_route(route()).unwrap();
    drive(&mut s, &mut p, &mut t, 10);
    let v0 = s.path_version();
    // An obstacle on a sample 3 samples ahead of the vehicle.
    let path = s.current_path().unwrap();
    let k = path
        .iter()
        .position(|q| (q - p).norm() > 2.5)
        .expect("a sample ahead");
    let o = ObstacleEstimate::exact(path[k]);
    let out = s.on_obstacles(&[o]);
    assert_eq!(out.len(), 1);
    assert!(
        matches!(
            out[0],
            SwitchOutcome::Switched { .. } | SwitchOutcome::Relearned { .. }
        ),
        "{out:?}"
    );
    assert!(s.path_version() > v0);
    assert_eq!(s.switches(), 1);
    let cell = s.planner().world().grid.cell_of(&path[k]).unwrap();
    let new_path = s.current_path().unwrap();
    assert!(new_path
        .iter()
        .all(|q| s.planner().world().grid.cell_of(q) != Some(cell)));
    // The same obstacle again (within the merge gate) is no news.
    let again = ObstacleEstimate::exact(path[k] + Vector3::new(0.2, 0.0, 0.0));
    assert!(s.on_obstacles(&[again]).is_empty());
    assert_eq!(s.known_obstacles().len(), 1);
    // The vehicle still gets there.
    let last = drive(&mut s, &mut p, &mut t, 600);
    assert_eq!(last.phase, Phase::Reached);
}

#[test]
fn drifted_odometry_is_corrected_by_returns_of_the_charted_wall() {
    // The odometry reads 0.3 m east and 0.2 m north of the truth. Returns of the
    // charted wall (x = 6, y = 2..7: cell centres (6.5, y + 0.5)) seen from the
    // true pose bring both levels' positions back onto the truth.
    let drift = Point::new(0.3, 0.2, 0.0);
    let truth = Point::new(3.5, 4.5, 0.0);
    let odom = truth + drift;
    let returns: Vec<Detection> = (2..8)
        .map(|y| det(6.5 - truth.x, y as f64 + 0.5 - truth.y))
        .collect();
    let mut s = selector();
    let mut u = upper(UpperConfig::default());
    s.on_odometry(0.0, odom, Matrix3::identity() * COV).unwrap();
    for k in 1..=60 {
        assert_eq!(
            s.on_scan(k as f64 * 0.2, &odom, 0.0, 0.0, &returns)
                .drift_matched,
            6
        );
        let _ = u.on_detections(&odom, 0.0, 0.0, &returns);
        s.on_odometry(k as f64 * 0.05, odom, Matrix3::identity() * COV)
            .unwrap();
    }
    assert!(
        (s.drift().bias() - drift).norm() < 0.02,
        "{:?}",
        s.drift().bias()
    );
    assert!(
        (u.drift().bias() - drift).norm() < 0.02,
        "{:?}",
        u.drift().bias()
    );
    let (est, _, _) = s.estimate().unwrap();
    assert!((est - truth).norm() < 0.05, "estimate {est:?}");
    // Off: the estimate stays on the drifted odometry.
    let mut off = PathSelectorCore::new(
        map(),
        &[2, 2],
        HgqParams::default(),
        SelectorConfig {
            drift: DriftParams {
                enabled: false,
                ..Default::default()
            },
            ..Default::default()
        },
    )
    .unwrap();
    off.on_odometry(0.0, odom, Matrix3::identity() * COV)
        .unwrap();
    assert_eq!(off.on_scan(0.0, &odom, 0.0, 0.0, &returns).drift_matched, 0);
    let (est, _, _) = off.estimate().unwrap();
    assert!((est - odom).norm() < 1e-9);
}

#[test]
fn returns_of_a_confirmed_obstacle_correct_the_drift_where_no_charted_cell_is_seen() {
    // The odometry reads 0.3 m east and 0.2 m north of the truth, in the north
    // of the map where the chart has nothing. A new obstacle in cell (5, 9),
    // confirmed by the upper level, is a landmark once confirmed: its returns
    // correct the drift. Before that (and with `confirmed_landmarks` off) they
    // are only unexplained returns.
    let drift = Point::new(0.3, 0.2, 0.0);
    let truth = Point::new(3.5, 9.5, 0.0);
    let odom = truth + drift;
    let returns = [det(5.5 - truth.x, 9.5 - truth.y)];
    let confirmed = [ObstacleEstimate {
        mean: Point::new(5.5, 9.5, 0.0),
        var: 0.01,
        hits: 3,
    }];
    for landmarks in [true, false] {
        let mut s = PathSelectorCore::new(
            map(),
            &[2, 2],
            HgqParams::default(),
            SelectorConfig {
                confirmed_landmarks: landmarks,
                ..Default::default()
            },
        )
        .unwrap();
        s.on_odometry(0.0, odom, Matrix3::identity() * COV).unwrap();
        assert_eq!(s.on_scan(0.1, &odom, 0.0, 0.0, &returns).drift_matched, 0);
        s.on_obstacles(&confirmed);
        let mut matched = 0;
        for k in 1..=200 {
            matched += s
                .on_scan(0.1 + k as f64 * 0.2, &odom, 0.0, 0.0, &returns)
                .drift_matched;
        }
        if landmarks {
            assert_eq!(matched, 200);
            assert!(
                (s.drift().bias() - drift).norm() < 0.02,
                "{:?}",
                s.drift().bias()
            );
        } else {
            assert_eq!(matched, 0);
            assert_eq!(s.drift().bias(), Vector3::zeros());
        }
    }
}

#[test]
fn a_goal_beside_an_obstacle_is_reached_on_its_clear_side() {
    // The goal (10.5, 10.5) half a cell above a rock in cell (10, 9): the line
    // ends 0.3 m from the goal, on the side away from the rock, and the vehicle
    // arrives and holds station there, within the goal tolerance of the goal.
    for push in [0.3, 0.0] {
        let mut w = map();
        w.set_obstacle(Cell::new(10, 9, 0), true);
        let mut s = PathSelectorCore::new(
            w.clone(),
            &[2, 2],
            HgqParams::default(),
            SelectorConfig {
                arrival_push_m: push,
                ..Default::default()
            },
        )
        .unwrap();
        let mut p = Point::new(0.5, 0.5, 0.0);
        s.on_odometry(0.0, p, Matrix3::identity() * COV).unwrap();
        s.on_route(route()).unwrap();
        let goal = Point::new(10.5, 10.5, 0.0);
        let end = *s.followed_line().last().unwrap();
        let rock = |q: &Point| segment_clearance(&w, q, q, 5.0);
        assert!(((end - goal).norm() - push).abs() < 0.05, "{push}: {end:?}");
        assert!(rock(&end) >= 0.5 + push - 0.05, "{push}: {end:?}");
        let mut t = 0.0;
        let last = drive(&mut s, &mut p, &mut t, 600);
        assert_eq!(last.phase, Phase::Reached, "{push}: at {p:?}");
        assert!((p - goal).norm() <= 0.5 + 1e-9, "{push}: {p:?}");
        for k in 0..300 {
            let tk = t + 0.1 * (k + 1) as f64;
            p += s.tick(tk).velocity * 0.1;
            s.on_odometry(tk, p, Matrix3::identity() * COV).unwrap();
        }
        assert_eq!(s.phase(), &Phase::Reached);
        assert!(
            (p - end).norm() <= 0.15,
            "{push}: held at {p:?}, end {end:?}"
        );
        assert!((p - goal).norm() <= 0.5, "{push}: held at {p:?}");
        assert!(
            rock(&p) >= 0.4 + push,
            "{push}: {} m from the rock",
            rock(&p)
        );
    }
}

#[test]
fn nan_odometry_is_refused_without_poisoning_the_filter() {
    let mut s = selector();
    let p = Point::new(0.5, 0.5, 0.0);
    assert!(matches!(
        s.on_odometry(0.0, Point::new(f64::NAN, 0.0, 0.0), Matrix3::identity()),
        Err(MissionError::OdometryNotFinite(_))
    ));
    assert!(s.estimate().is_none());
    s.on_odometry(0.0, p, Matrix3::identity() * COV).unwrap();
    let before = s.estimate().unwrap();
    assert!(s
        .on_odometry(0.1, p, Matrix3::identity() * f64::NAN)
        .is_err());
    assert!(s
        .on_odometry(f64::NAN, p, Matrix3::identity() * COV)
        .is_err());
    let after = s.estimate().unwrap();
    assert!(after.0.iter().all(|v| v.is_finite()));
    assert!((after.0 - before.0).norm() < 1e-6);
    s.on_odometry(0.2, p, Matrix3::identity() * COV).unwrap();
    assert!(s.estimate().unwrap().0.iter().all(|v| v.is_finite()));
}

#[test]
fn bad_routes_are_refused() {
    let mut s = selector();
    s.on_odometry(0.0, Point::new(0.5, 0.5, 0.0), Matrix3::identity() * COV)
        .unwrap();
    assert!(matches!(s.on_route(vec![]), Err(MissionError::BadRoute(_))));
    assert!(matches!(
        s.on_route(vec![Block::new(0, 0, 0), Block::new(0, 2, 0)]),
        Err(MissionError::BadRoute(_))
    ));
    assert!(matches!(
        s.on_route(vec![Block::new(0, 0, 0), Block::new(1, 1, 0)]),
        Err(MissionError::BadRoute(_))
    ));
    assert_eq!(s.phase(), &Phase::WaitingForRoute);
    assert_eq!(s.path_version(), 0);
}

#[test]
fn body_command_compensates_the_yaw_rate() {
    let v = Vector3::new(1.0, 0.0, 0.0);
    // Not turning: a plain rotation into the body frame.
    let u = velocity_to_body(FRAC_PI_2, 0.0, 1.0, &v);
    assert!((u - Vector3::new(0.0, -1.0, 0.0)).norm() < 1e-12);
    // Turning left at 0.5 rad/s with a 1 s lag: aim right of the wanted
    // velocity, at the same speed.
    let u = velocity_to_body(0.0, 0.5, 1.0, &v);
    assert!(u.y < -0.3 && (u.norm() - 1.0).abs() < 1e-12, "{u:?}");
}

#[test]
fn a_route_for_another_goal_does_not_displace_the_current_goals_route() {
    let mut s = selector();
    s.on_odometry(0.0, Point::new(0.5, 0.5, 0.0), Matrix3::identity() * COV)
        .unwrap();
    let used = s.on_route(route()).unwrap();
    assert!(matches!(used, RouteUse::Planned { .. }), "{used:?}");
    let version = s.path_version();
    // A well-formed route to block (1, 0), not the goal's (1, 1): not taken.
    let other = vec![Block::new(0, 0, 0), Block::new(1, 0, 0)];
    assert_eq!(
        s.on_route(other).unwrap(),
        RouteUse::Waiting(ROUTE_FOR_ANOTHER_GOAL)
    );
    assert_eq!(s.path_version(), version, "the path followed is unchanged");
    assert_eq!(s.phase(), &Phase::Following);
    // Another goal in the same block: planned at once on the route kept for
    // the goal's block, not on the other one.
    let used = s.set_goal(Point::new(9.5, 10.5, 0.0)).unwrap();
    assert!(matches!(used, RouteUse::Planned { .. }), "{used:?}");
    // A goal in block (1, 0): the route set aside for it is planned on.
    let used = s.set_goal(Point::new(10.5, 1.5, 0.0)).unwrap();
    assert!(matches!(used, RouteUse::Planned { .. }), "{used:?}");
    // Off the map or not adjacent: refused, the route kept.
    assert!(matches!(
        s.on_route(vec![Block::new(0, 0, 0), Block::new(1, 1, 0)]),
        Err(MissionError::BadRoute(_))
    ));
    assert!(matches!(
        s.on_route(vec![Block::new(0, 0, 0), Block::new(2, 0, 0)]),
        Err(MissionError::BadRoute(_))
    ));
    assert_eq!(s.phase(), &Phase::Following);
}

#[test]
fn a_route_for_another_goal_waits_for_it_and_a_goal_pose_must_be_in_map() {
    let mut s = selector();
    s.on_odometry(0.0, Point::new(0.5, 0.5, 0.0), Matrix3::identity() * COV)
        .unwrap();
    // The route ends in block (1, 1); a goal in block (0, 1) does not take it.
    assert!(s.set_goal(Point::new(2.5, 10.5, 0.0)).is_ok());
    assert_eq!(
        s.on_route(route()).unwrap(),
        RouteUse::Waiting("the route leads to another goal")
    );
    assert_eq!(s.phase(), &Phase::WaitingForRoute);
    // Back to a goal in (1, 1): the route kept is planned on at once.
    let used = s.set_goal_pose("map", Point::new(10.5, 10.5, 3.0)).unwrap();
    assert!(matches!(used, RouteUse::Planned { .. }), "{used:?}");
    assert_eq!(s.goal(), Point::new(10.5, 10.5, 0.0), "z is 0 in 2D");
    assert_eq!(s.phase(), &Phase::Following);
    // A goal in another frame is refused and the old one kept.
    assert_eq!(
        s.set_goal_pose("odom", Point::new(2.5, 10.5, 0.0)),
        Err(MissionError::GoalFrame("odom".into()))
    );
    assert_eq!(s.goal(), Point::new(10.5, 10.5, 0.0));
    let mut u = upper(UpperConfig::default());
    assert_eq!(
        u.set_goal_pose("map", Point::new(2.5, 10.5, 1.0)).unwrap(),
        Point::new(2.5, 10.5, 0.0)
    );
    // No frame: refused, the goal kept.
    assert_eq!(
        u.set_goal_pose("", Point::new(5.5, 5.5, 0.0)),
        Err(MissionError::GoalNoFrame)
    );
    assert_eq!(u.goal(), Point::new(2.5, 10.5, 0.0));
    assert!(u
        .set_goal_pose("base_link", Point::new(2.5, 10.5, 0.0))
        .is_err());
}

#[test]
fn a_route_that_failed_for_a_goal_is_not_tried_again() {
    // Wall the goal (10.5, 10.5) in: cells around (10, 10) blocked in the chart.
    let mut m = map();
    for (x, y) in [(9, 9), (10, 9), (11, 9), (9, 10), (9, 11)] {
        m.set_obstacle(Cell::new(x, y, 0), true);
    }
    let mut s =
        PathSelectorCore::new(m, &[2, 2], HgqParams::default(), SelectorConfig::default()).unwrap();
    s.on_odometry(0.0, Point::new(0.5, 0.5, 0.0), Matrix3::identity() * COV)
        .unwrap();
    let first = s.on_route(route());
    assert!(
        matches!(first, Ok(RouteUse::Failed(_))) || matches!(s.phase(), Phase::Unreachable(_)),
        "{first:?} {:?}",
        s.phase()
    );
    let v = s.path_version();
    assert_eq!(
        s.on_route(route()).unwrap(),
        RouteUse::Waiting("this route failed for this goal")
    );
    assert_eq!(s.path_version(), v, "not planned again");
}

#[test]
fn new_parameters_keep_what_the_upper_level_has_seen() {
    let mut u = upper(UpperConfig::default());
    let pos = Point::new(2.5, 3.5, 0.0);
    u.on_position(1.0, pos).unwrap();
    scans(&mut u, pos, 0.0, &[det(2.0, 0.0)], 3);
    assert_eq!(u.obstacles().len(), 1);
    u.update(1.0).unwrap().expect("a route");
    let p = HgqParams {
        confirm_hits: 5,
        ..HgqParams::default()
    };
    let next = u.with_params(p, UpperConfig::default()).unwrap();
    assert_eq!(next.obstacles(), u.obstacles(), "the belief is kept");
    assert_eq!(next.goal(), u.goal());
    assert_eq!(next.routes_planned(), 1);
    assert!(next.route().is_none(), "planned again with the new values");
    let mut next = next;
    assert!(next.update(1.5).unwrap().is_some());
    assert_eq!(next.routes_planned(), 2);
    // Refused parameters leave nothing half-changed.
    let bad = HgqParams {
        gamma: 2.0,
        ..HgqParams::default()
    };
    assert!(u.with_params(bad, UpperConfig::default()).is_err());
}

#[test]
fn a_navigation_goal_runs_to_success_with_feedback_and_its_switch_count() {
    let mut s = raw_selector(SelectorConfig::default());
    let mut p = Point::new(0.5, 0.5, 0.0);
    s.on_odometry(0.0, p, Matrix3::identity() * COV).unwrap();
    let nav = Navigation::start(&mut s, "map", Point::new(10.5, 10.5, 0.0), 3.0).unwrap();
    assert_eq!(s.goal(), Point::new(10.5, 10.5, 0.0));
    assert_eq!(nav.status(&s), NavStatus::Active);
    // Before a route: straight to the goal, at the cruise speed.
    let f = nav.feedback(&mut s, 5.0);
    assert!((f.distance_remaining_m - (10.0f64 * 2.0f64.sqrt())).abs() < 1e-9);
    assert_eq!(f.navigation_time_s, 2.0);
    assert!((f.estimated_time_remaining_s - f.distance_remaining_m / 1.0).abs() < 1e-9);
    assert_eq!(f.recoveries, 0);
    s.on_route(route()).unwrap();
    assert_eq!(s.phase(), &Phase::Following);
    // Following: the rest of the followed line, which goes round the wall, so it
    // is longer than the straight line and shrinks as the vehicle goes.
    let along = nav.feedback(&mut s, 5.0).distance_remaining_m;
    assert!(along > 10.0 * 2.0f64.sqrt(), "{along}");
    // A new obstacle on the way switches the path: one recovery.
    let ahead = ahead_on(&mut s, &p, 2.0);
    let out = s.on_obstacles(&[ObstacleEstimate::exact(ahead)]);
    assert_eq!(out.len(), 1);
    assert_eq!(nav.feedback(&mut s, 6.0).recoveries, s.switches());
    let mut t = 6.0;
    let last = drive(&mut s, &mut p, &mut t, 800);
    assert_eq!(last.phase, Phase::Reached, "at {p:?}");
    assert_eq!(nav.status(&s), NavStatus::Succeeded);
    assert_eq!(nav.feedback(&mut s, t).distance_remaining_m, 0.0);
}

#[test]
fn navigation_goals_outside_the_map_in_an_obstacle_or_cut_off_fail_with_nav2_codes() {
    use crate::mission::navigate::code;
    let mut s = selector();
    s.on_odometry(0.0, Point::new(0.5, 0.5, 0.0), Matrix3::identity() * COV)
        .unwrap();
    let goal_before = s.goal();
    let fail = |s: &mut PathSelectorCore, frame: &str, g: Point| {
        Navigation::start(s, frame, g, 0.0).unwrap_err()
    };
    let e = fail(&mut s, "map", Point::new(30.0, 1.0, 0.0));
    assert_eq!(e.code, code::GOAL_OUTSIDE_MAP);
    assert!(e.message.contains("outside the map"), "{}", e.message);
    let e = fail(&mut s, "map", Point::new(6.5, 3.5, 0.0));
    assert_eq!(e.code, code::GOAL_OCCUPIED);
    let e = fail(&mut s, "map", Point::new(f64::NAN, 3.5, 0.0));
    assert_eq!(e.code, code::GOAL_OUTSIDE_MAP);
    let e = fail(&mut s, "odom", Point::new(1.5, 3.5, 0.0));
    assert_eq!(e.code, code::TF_ERROR);
    // A free cell walled in on the chart: (0.5, 11.5) with (0, 10) and (1, 11)
    // and (1, 10) blocked.
    let mut w = map();
    for c in [
        Cell::new(0, 10, 0),
        Cell::new(1, 10, 0),
        Cell::new(1, 11, 0),
    ] {
        w.set_obstacle(c, true);
    }
    let mut walled =
        PathSelectorCore::new(w, &[2, 2], HgqParams::default(), SelectorConfig::default()).unwrap();
    walled
        .on_odometry(0.0, Point::new(0.5, 0.5, 0.0), Matrix3::identity() * COV)
        .unwrap();
    let e = fail(&mut walled, "map", Point::new(0.5, 11.5, 0.0));
    assert_eq!(e.code, code::NO_VALID_PATH);
    assert!(e.message.contains("cannot be reached"), "{}", e.message);
    // None of them became the goal.
    assert_eq!(s.goal(), goal_before);
}

#[test]
fn a_cancel_holds_station_where_the_vehicle_is_and_a_new_goal_preempts() {
    let mut s = selector();
    let mut p = Point::new(0.5, 0.5, 0.0);
    s.on_odometry(0.0, p, Matrix3::identity() * COV).unwrap();
    let nav = Navigation::start(&mut s, "map", Point::new(10.5, 10.5, 0.0), 0.0).unwrap();
    s.on_route(route()).unwrap();
    let mut t = 0.0;
    for _ in 0..40 {
        let v = s.tick(t).velocity;
        p += v * 0.1;
        t += 0.1;
        s.on_odometry(t, p, Matrix3::identity() * COV).unwrap();
    }
    let stopped_at = p;
    assert!((stopped_at - Point::new(0.5, 0.5, 0.0)).norm() > 1.0);
    s.stop();
    assert_eq!(s.phase(), &Phase::Stopped);
    assert!(matches!(nav.status(&s), NavStatus::Failed(_)));
    // The same route again does not start it moving.
    assert!(matches!(s.on_route(route()).unwrap(), RouteUse::Waiting(_)));
    for _ in 0..100 {
        let v = s.tick(t).velocity;
        p += v * 0.1;
        t += 0.1;
        s.on_odometry(t, p, Matrix3::identity() * COV).unwrap();
    }
    assert_eq!(s.phase(), &Phase::Stopped);
    assert!(
        (p - stopped_at).norm() < 0.6,
        "drifted from {stopped_at:?} to {p:?}"
    );
    // A new goal takes over (preemption of the old navigation).
    let next = Navigation::start(&mut s, "map", Point::new(10.5, 0.5, 0.0), t).unwrap();
    assert!(matches!(nav.status(&s), NavStatus::Failed(f) if f.message.contains("preempted")));
    assert_eq!(next.status(&s), NavStatus::Active);
    assert_eq!(s.phase(), &Phase::WaitingForRoute);
}

#[test]
fn a_plan_preview_leaves_the_vehicle_plan_alone() {
    let mut s = selector();
    // Before odometry, an empty start has nothing to start from.
    assert_eq!(
        s.preview_plan("map", None, Point::new(10.5, 10.5, 0.0)),
        Err(MissionError::NoEstimate)
    );
    s.on_odometry(0.0, Point::new(0.5, 0.5, 0.0), Matrix3::identity() * COV)
        .unwrap();
    s.on_route(route()).unwrap();
    let version = s.path_version();
    let followed = s.current_path().unwrap();
    let plan = s
        .preview_plan(
            "map",
            Some(Point::new(11.5, 0.5, 0.0)),
            Point::new(0.5, 11.5, 0.0),
        )
        .unwrap();
    assert_eq!(plan.first(), Some(&Point::new(11.5, 0.5, 0.0)));
    assert_eq!(plan.last(), Some(&Point::new(0.5, 11.5, 0.0)));
    for w in plan.windows(2) {
        let c = s.map().grid.cell_of(&w[1]).unwrap();
        assert!(!s.map().is_obstacle(c), "{:?} in an obstacle", w[1]);
    }
    assert_eq!(s.path_version(), version);
    assert_eq!(s.current_path().unwrap(), followed);
    assert_eq!(s.goal(), Point::new(10.5, 10.5, 0.0));
    // Bad requests name what was wrong.
    assert!(matches!(
        s.preview_plan(
            "map",
            Some(Point::new(-3.0, 0.5, 0.0)),
            Point::new(1.5, 1.5, 0.0)
        ),
        Err(MissionError::StartRefused(_))
    ));
    assert!(matches!(
        s.preview_plan("map", None, Point::new(6.5, 3.5, 0.0)),
        Err(MissionError::GoalInObstacle(_))
    ));
    // An empty start is the vehicle's estimate.
    let from_here = s
        .preview_plan("map", None, Point::new(10.5, 0.5, 0.0))
        .unwrap();
    assert_eq!(from_here.first(), Some(&Point::new(0.5, 0.5, 0.0)));
}

#[test]
fn cores_without_a_goal_track_the_vehicle_and_plan_nothing_until_one_comes() {
    let mut s = selector().without_goal();
    let p = Point::new(0.5, 0.5, 0.0);
    s.on_odometry(0.0, p, Matrix3::identity() * COV).unwrap();
    assert_eq!(
        s.on_route(route()).unwrap(),
        RouteUse::Waiting("no goal yet")
    );
    let tick = s.tick(0.1);
    assert_eq!(tick.phase, Phase::WaitingForGoal);
    assert!(!tick.phase.commands_motion());
    assert_eq!(s.path_version(), 0);
    assert!(s.estimate().is_some());
    let used = s.set_goal(Point::new(10.5, 10.5, 0.0)).unwrap();
    assert!(matches!(used, RouteUse::Planned { .. }), "{used:?}");
    assert_eq!(s.phase(), &Phase::Following);

    let mut u = upper(UpperConfig::default()).without_goal();
    u.on_position(0.0, p).unwrap();
    assert_eq!(u.update(0.0).unwrap(), None);
    assert!(!u.has_goal());
    u.set_goal(Point::new(10.5, 10.5, 0.0)).unwrap();
    assert!(u.update(0.1).unwrap().is_some());
}

#[test]
fn a_clock_jump_back_restarts_the_time_based_state_and_replans_from_the_new_position() {
    let mut s = selector();
    let (p, t) = following(&mut s, 60);
    assert!(t > 5.0);
    assert!((p - Point::new(0.5, 0.5, 0.0)).norm() > 2.0);
    let version = s.path_version();
    // The simulator restarted: time from 0, the vehicle back at the start.
    s.on_time_jump();
    assert_eq!(s.phase(), &Phase::WaitingForOdometry);
    assert!(s.estimate().is_none());
    let start = Point::new(0.5, 0.5, 0.0);
    let used = s
        .on_odometry(0.0, start, Matrix3::identity() * COV)
        .unwrap();
    assert!(matches!(used, RouteUse::Planned { .. }), "{used:?}");
    assert!(s.path_version() > version);
    assert_eq!(
        s.current_path().unwrap()[0],
        start,
        "planned from where it is now"
    );
    // Ticks at the new, earlier times move it again.
    let mut q = start;
    let mut t = 0.0;
    let last = drive(&mut s, &mut q, &mut t, 30);
    assert_eq!(last.phase, Phase::Following);
    assert!((q - start).norm() > 1.0, "moved {q:?}");

    let mut u = upper(UpperConfig::default());
    u.on_position(50.0, start).unwrap();
    assert!(u.update(50.0).unwrap().is_some());
    u.on_time_jump();
    assert_eq!(u.update(0.0).unwrap(), None, "no position since the jump");
    u.on_position(0.0, start).unwrap();
    assert!(u.update(0.1).unwrap().is_some(), "planned again");
}

#[test]
fn a_clock_jump_back_forgets_the_odometry_drift_both_levels_had_observed() {
    // The wall cell (6, 4) seen 0.2 m nearer than the odometry puts it: drift.
    let pos = Point::new(3.5, 4.5, 0.0);
    let mut u = upper(UpperConfig::default());
    scans(&mut u, pos, 0.0, &[det(2.8, 0.0)], 20);
    assert!(u.drift().bias().norm() > 0.05, "{:?}", u.drift().bias());
    u.on_time_jump();
    assert_eq!(u.drift().bias(), nalgebra::Vector3::zeros());

    let mut s = selector();
    for k in 0..20 {
        s.on_scan(0.2 * k as f64, &pos, 0.0, COV, &[det(2.8, 0.0)]);
    }
    assert!(s.drift().bias().norm() > 0.05, "{:?}", s.drift().bias());
    s.on_time_jump();
    assert_eq!(s.drift().bias(), nalgebra::Vector3::zeros());
}

#[test]
fn a_restarted_level_starts_from_the_other_levels_drift() {
    use crate::drift::{PeerDrift, PeerUse};
    // The upper level has seen the wall cell (6, 4) 0.2 m nearer than the
    // odometry puts it for a while: a settled estimate of the drift (the
    // odometry lies 0.2 m short of the truth in x).
    let pos = Point::new(3.5, 4.5, 0.0);
    let mut u = upper(UpperConfig::default());
    scans(&mut u, pos, 0.0, &[det(2.8, 0.0)], 200);
    let drift = u.drift().bias();
    assert!(
        (drift - Vector3::new(-0.2, 0.0, 0.0)).norm() < 0.01,
        "{drift:?}"
    );
    assert!(!u.drift().is_fresh());
    let published = PeerDrift {
        bias: drift,
        variance: u.drift().variance(),
        stamp: 60.0,
    };
    // A restarted lower level whose filter started on the uncorrected odometry.
    let mut s = selector();
    s.on_odometry(60.5, pos, Matrix3::identity() * COV).unwrap();
    let (before, _, _) = s.estimate().unwrap();
    assert!((before - pos).norm() < 1e-9);
    assert_eq!(
        s.take_peer_drift(&published, 60.6, None),
        Ok(PeerUse::Taken)
    );
    assert_eq!(s.drift().bias(), drift);
    // The filter moved with the correction: the vehicle is where the drift says.
    let (after, _, _) = s.estimate().unwrap();
    assert!((after - (pos - drift)).norm() < 1e-9, "{after:?}");
    // And the other way round: a restarted upper level takes the lower's.
    let mut u2 = upper(UpperConfig::default());
    let from_lower = PeerDrift {
        bias: drift,
        variance: u.drift().variance(),
        stamp: 61.0,
    };
    assert_eq!(
        u2.take_peer_drift(&from_lower, 61.0, None),
        Ok(PeerUse::Taken)
    );
    u2.on_position(61.0, pos).unwrap();
    assert_eq!(u2.drift().bias(), drift);
    // A clock jump back resets both, and the pre-jump sample stays out.
    s.on_time_jump();
    assert_eq!(s.drift().bias(), Vector3::zeros());
    assert!(matches!(
        s.take_peer_drift(&published, 0.1, Some(0.0)),
        Ok(PeerUse::Kept(_))
    ));
    assert_eq!(s.drift().bias(), Vector3::zeros());
}

/// An upper level that confirmed two new obstacles, (4.5, 3.5) and (4.5, 9.5),
/// from 8 scans each (drift off: the returns are where the odometry says).
fn upper_with_two_obstacles() -> BlockPlannerCore {
    let mut u = upper(UpperConfig {
        drift: DriftParams {
            enabled: false,
            ..DriftParams::default()
        },
        ..UpperConfig::default()
    });
    scans(&mut u, Point::new(2.5, 3.5, 0.0), 0.0, &[det(2.0, 0.0)], 8);
    scans(&mut u, Point::new(2.5, 9.5, 0.0), 0.0, &[det(2.0, 0.0)], 8);
    assert_eq!(u.obstacles().len(), 2, "{:?}", u.obstacles());
    u
}

#[test]
fn a_restarted_upper_level_takes_back_the_obstacles_it_had_published() {
    use crate::mission::held::{HeldKept, HeldObstacles, HeldUse};
    let before = upper_with_two_obstacles();
    let published = before.obstacles();
    let set = HeldObstacles {
        obstacles: published.clone(),
        stamp: 40.0,
    };
    // The restarted level: nothing known, then path_selector's set.
    let mut u = upper(UpperConfig::default());
    assert!(u.obstacles().is_empty());
    assert_eq!(
        u.take_held_obstacles(&set, 40.3, None),
        Ok(HeldUse::Taken { added: 2, known: 0 })
    );
    // The same obstacles, means, variances and hits, as it had published.
    let after = u.obstacles();
    assert_eq!(after.len(), 2);
    for (a, b) in after.iter().zip(&published) {
        assert!((a.mean - b.mean).norm() < 1e-12, "{a:?} {b:?}");
        assert!((a.var - b.var).abs() < 1e-15, "{a:?} {b:?}");
        assert_eq!(a.hits, b.hits);
        assert!(a.hits >= HgqParams::default().confirm_hits);
    }
    // A set sent after the take is path_selector's copy of this level's own
    // obstacles: no news.
    let echo = HeldObstacles {
        stamp: 40.5,
        ..set.clone()
    };
    assert_eq!(
        u.take_held_obstacles(&echo, 41.0, None),
        Ok(HeldUse::Kept(HeldKept::Taken))
    );
    // An older one of the old run, delivered late by the latched topic, is
    // merged: what it holds is known.
    let older = HeldObstacles {
        obstacles: published[..1].to_vec(),
        stamp: 35.0,
    };
    assert_eq!(
        u.take_held_obstacles(&older, 41.0, None),
        Ok(HeldUse::Taken { added: 0, known: 1 })
    );
    // Its returns merge into the adopted tracks: no second track, no
    // re-confirmation.
    let (confirmed, _) = u.on_detections(&Point::new(2.5, 3.5, 0.0), 0.0, 0.0, &[det(2.0, 0.0)]);
    assert!(confirmed.is_empty());
    assert_eq!(u.obstacles().len(), 2);
    assert_eq!(u.obstacles()[0].hits, published[0].hits + 1);
    // The block statistics are those of before: the same route from the same
    // place to the same goal (both levels' random choices seeded alike).
    let mut b2 = upper(UpperConfig::default());
    b2.take_held_obstacles(&set, 40.0, None).unwrap();
    let mut fresh_before = before
        .with_params(HgqParams::default(), UpperConfig::default())
        .unwrap();
    for c in [&mut b2, &mut fresh_before] {
        c.on_position(50.0, Point::new(1.5, 1.5, 0.0)).unwrap();
    }
    let r1 = b2.update(50.0).unwrap().cloned();
    let r2 = fresh_before.update(50.0).unwrap().cloned();
    assert!(r1.is_some());
    assert_eq!(r1.map(|r| r.blocks), r2.map(|r| r.blocks));
}

#[test]
fn own_confirmations_stay_and_a_held_set_is_merged_into_them_once() {
    use crate::mission::held::{HeldKept, HeldObstacles, HeldUse};
    let published = upper_with_two_obstacles().obstacles();
    // The restarted level confirmed (4.5, 3.5) itself before the set came, and
    // holds a tentative track near (4.5, 9.5).
    let mut u = upper(UpperConfig {
        drift: DriftParams {
            enabled: false,
            ..DriftParams::default()
        },
        ..UpperConfig::default()
    });
    scans(&mut u, Point::new(2.5, 3.5, 0.0), 0.0, &[det(2.0, 0.0)], 3);
    u.on_detections(&Point::new(2.5, 9.5, 0.0), 0.0, 0.0, &[det(2.1, 0.0)]);
    assert_eq!(u.obstacles().len(), 1);
    assert_eq!(u.belief().len(), 2);
    // A charted cell's estimate in the set is no news either. Two of the set's
    // obstacles 0.36 m apart (tracks that started a gate apart and moved) both
    // come back.
    let mut obstacles = published.clone();
    obstacles.push(ObstacleEstimate {
        mean: Point::new(6.5, 4.5, 0.0),
        var: 0.01,
        hits: 5,
    });
    let near = ObstacleEstimate {
        mean: published[1].mean + Vector3::new(-0.2, 0.3, 0.0),
        ..published[1]
    };
    obstacles.push(near);
    let set = HeldObstacles {
        obstacles,
        stamp: 10.0,
    };
    assert_eq!(
        u.take_held_obstacles(&set, 10.0, None),
        Ok(HeldUse::Taken { added: 2, known: 2 })
    );
    // Three obstacles, the tentative track absorbed by the adopted ones.
    assert_eq!(u.obstacles().len(), 3);
    assert_eq!(u.belief().len(), 3);
    assert!((u.obstacles()[1].mean - published[1].mean).norm() < 1e-12);
    assert!((u.obstacles()[2].mean - near.mean).norm() < 1e-12);
    assert_eq!(
        u.take_held_obstacles(&HeldObstacles { stamp: 10.5, ..set }, 11.0, None),
        Ok(HeldUse::Kept(HeldKept::Taken))
    );
}

#[test]
fn held_sets_that_are_empty_stale_or_malformed_are_not_taken() {
    use crate::mission::held::{HeldKept, HeldObstacles, HeldRefusal, HeldUse};
    let published = upper_with_two_obstacles().obstacles();
    let mut u = upper(UpperConfig::default());
    let set = |obstacles: Vec<ObstacleEstimate>, stamp: f64| HeldObstacles { obstacles, stamp };
    // Nothing held yet: no news, and the one take is not spent on it.
    assert_eq!(
        u.take_held_obstacles(&set(vec![], 5.0), 5.0, None),
        Ok(HeldUse::Kept(HeldKept::Empty))
    );
    // Sent before the clock went back (a restarted simulator): stamped after
    // now, or before the jump this node saw. path_selector re-sends it.
    assert_eq!(
        u.take_held_obstacles(&set(published.clone(), 300.0), 4.0, None),
        Ok(HeldUse::Kept(HeldKept::FromTheFuture))
    );
    assert_eq!(
        u.take_held_obstacles(&set(published.clone(), 2.0), 4.0, Some(3.0)),
        Ok(HeldUse::Kept(HeldKept::BeforeTimeJump))
    );
    // Malformed: refused whole, nothing taken.
    let mut bad = published.clone();
    bad[1].var = -1.0;
    assert!(matches!(
        u.take_held_obstacles(&set(bad, 5.0), 5.0, None),
        Err(HeldRefusal::NotValid { index: 1, .. })
    ));
    let mut bad = published.clone();
    bad[0].mean.x = f64::NAN;
    assert!(matches!(
        u.take_held_obstacles(&set(bad, 5.0), 5.0, None),
        Err(HeldRefusal::NotValid { index: 0, .. })
    ));
    let mut bad = published.clone();
    bad[1].mean.y = 40.0;
    assert!(matches!(
        u.take_held_obstacles(&set(bad, 5.0), 5.0, None),
        Err(HeldRefusal::OutsideMap { index: 1, .. })
    ));
    assert!(matches!(
        u.take_held_obstacles(&set(published.clone(), f64::INFINITY), 5.0, None),
        Err(HeldRefusal::Stamp(_))
    ));
    assert!(u.obstacles().is_empty());
    // The re-sent set, stamped after the jump, is taken; a time jump keeps it.
    assert_eq!(
        u.take_held_obstacles(&set(published.clone(), 3.5), 4.0, Some(3.0)),
        Ok(HeldUse::Taken { added: 2, known: 0 })
    );
    u.on_time_jump();
    assert_eq!(u.obstacles().len(), 2);
    // After the jump nothing more is taken (the belief kept them).
    assert_eq!(
        u.take_held_obstacles(&set(published.clone(), 0.5), 1.0, Some(0.2)),
        Ok(HeldUse::Kept(HeldKept::Taken))
    );
    // A new chart starts the belief again and takes no set placed on the old.
    let next = u.on_new_chart(map(), &[2, 2]).unwrap();
    let mut next = next;
    assert!(next.obstacles().is_empty());
    assert_eq!(
        next.take_held_obstacles(&set(published, 6.0), 6.0, None),
        Ok(HeldUse::Kept(HeldKept::Taken))
    );
}

#[test]
fn the_line_from_the_vehicle_does_not_turn_back_to_its_cells_pushed_centre() {
    // The vehicle just west of its cell's centre (9.5, 8.5), under a ridge of rock
    // in row 9, bound west along row 8: keep_clear pushes that centre south, off the
    // rock, and a line through it would turn back on itself (a spur behind the
    // vehicle). The line runs from the vehicle on west, and the vehicle gets there.
    let at = Point::new(9.44, 8.5, 0.0);
    let goal = Point::new(2.5, 8.5, 0.0);
    let mut w = World::new(Grid::cells2(12, 12), at, goal);
    for x in 7..11 {
        w.set_obstacle(Cell::new(x, 9, 0), true);
    }
    let mut s = PathSelectorCore::new(
        w.clone(),
        &[2, 2],
        HgqParams::default(),
        SelectorConfig::default(),
    )
    .unwrap();
    let mut p = at;
    s.on_odometry(0.0, p, Matrix3::identity() * COV).unwrap();
    s.on_route(vec![Block::new(1, 1, 0), Block::new(0, 1, 0)])
        .unwrap();
    let line = s.followed_line().to_vec();
    assert!((line[0] - at).norm() < 1e-9, "{line:?}");
    for k in 1..line.len() - 1 {
        let turn = (line[k] - line[k - 1]).dot(&(line[k + 1] - line[k]));
        assert!(turn >= 0.0, "turns back at {:?}: {line:?}", line[k]);
    }
    assert!(line[1].x < at.x, "the first leg heads west: {line:?}");
    let mut t = 0.0;
    let last = drive(&mut s, &mut p, &mut t, 400);
    assert_eq!(last.phase, Phase::Reached, "at {p:?} after {t:.1} s");
}
