//! Property tests of the vehicle, the frames, the sonar, collisions and the
//! random obstacles.

use hgq_core::{Cell, Grid, Point, World};
use hgq_sim::collision::distance_to_cell;
use hgq_sim::vehicle::wrap_angle;
use hgq_sim::{
    base_link_to_map, clearance, collides, map_to_base_link, Auv, Scenario, Sonar, SonarParams,
    Twist, VehicleParams, VehicleState,
};
use proptest::prelude::*;

fn ideal() -> VehicleParams {
    VehicleParams {
        time_constant_s: 0.0,
        yaw_time_constant_s: 0.0,
        ..VehicleParams::noise_free()
    }
}

fn yaw_rate() -> impl Strategy<Value = f64> {
    prop_oneof![Just(0.0), 0.05..0.5f64, -0.5..-0.05f64]
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 128, ..ProptestConfig::default() })]

    /// With no noise and no lag, the vehicle follows a constant command exactly:
    /// the closed-form arc, whatever the step size.
    #[test]
    fn noise_free_vehicle_follows_commands_exactly(
        vx in -0.7..0.7f64, vy in -0.7..0.7f64, vz in -0.5..0.5f64, w in yaw_rate(),
        yaw0 in -3.1..3.1f64, steps in 1usize..200, dt in 0.01..0.5f64, planar in any::<bool>(),
    ) {
        let start = Point::new(3.0, 4.0, if planar { 0.0 } else { 5.0 });
        let mut auv = Auv::new(ideal(), start, 1)
            .with_dims(if planar { 2 } else { 3 })
            .with_yaw(yaw0);
        let cmd = Twist::new(vx, vy, vz, w);
        for _ in 0..steps {
            auv.step(&cmd, dt);
        }
        let t = steps as f64 * dt;
        let (s, c) = if w == 0.0 {
            (t * yaw0.cos(), t * yaw0.sin())
        } else {
            (((yaw0 + w * t).sin() - yaw0.sin()) / w, (yaw0.cos() - (yaw0 + w * t).cos()) / w)
        };
        let expect = Point::new(
            start.x + vx * s - vy * c,
            start.y + vx * c + vy * s,
            if planar { 0.0 } else { start.z + vz * t },
        );
        let truth = auv.truth();
        prop_assert!((truth.position - expect).norm() < 1e-9, "{} vs {}", truth.position, expect);
        prop_assert!(wrap_angle(truth.yaw - (yaw0 + w * t)).abs() < 1e-9);
        prop_assert!((truth.yaw_rate - w).abs() < 1e-12);
        // Noise-free odometry is the truth.
        let o = auv.odometry();
        prop_assert!((o.position - truth.position).norm() < 1e-12);
        prop_assert!((o.velocity_map() - truth.velocity).norm() < 1e-12);
    }

    /// Under any command the water-relative speed stays within the limits, and a
    /// noisy vehicle's state stays finite.
    #[test]
    fn limits_hold_under_any_command(
        vx in -10.0..10.0f64, vy in -10.0..10.0f64, vz in -10.0..10.0f64, w in -10.0..10.0f64,
        seed in 0u64..1000,
    ) {
        let p = VehicleParams { current: vec![0.0, 0.0, 0.0], gust_sigma: 0.0, ..VehicleParams::default() };
        let mut auv = Auv::new(p.clone(), Point::new(5.0, 5.0, 5.0), seed);
        for _ in 0..100 {
            auv.step(&Twist::new(vx, vy, vz, w), 0.1);
            let t = auv.truth();
            prop_assert!(t.velocity.xy().norm() <= p.max_speed + 1e-9);
            prop_assert!(t.velocity.z.abs() <= p.max_heave_speed + 1e-9);
            prop_assert!(t.yaw_rate.abs() <= p.max_yaw_rate + 1e-12);
            prop_assert!(t.yaw > -std::f64::consts::PI - 1e-12 && t.yaw <= std::f64::consts::PI + 1e-12);
        }
        let o = auv.odometry();
        prop_assert!(o.position.iter().all(|v| v.is_finite()));
    }

    /// base_link <-> map is a round trip, preserves distances, and x is forward.
    #[test]
    fn frames_round_trip(
        px in -50.0..50.0f64, py in -50.0..50.0f64, pz in -5.0..5.0f64, yaw in -7.0..7.0f64,
        qx in -50.0..50.0f64, qy in -50.0..50.0f64, qz in -5.0..5.0f64,
    ) {
        let pos = Point::new(px, py, pz);
        let q = Point::new(qx, qy, qz);
        let b = map_to_base_link(&pos, yaw, &q);
        prop_assert!((base_link_to_map(&pos, yaw, &b) - q).norm() < 1e-9);
        prop_assert!(((q - pos).norm() - b.norm()).abs() < 1e-9);
        let st = VehicleState::at(pos, yaw);
        prop_assert!((st.to_base_link(&st.to_map(&q)) - q).norm() < 1e-9);
        let ahead = st.to_map(&Point::new(1.0, 0.0, 0.0));
        prop_assert!((ahead - pos - Point::new(yaw.cos(), yaw.sin(), 0.0)).norm() < 1e-12);
    }

    /// A noise-free sonar reports only true obstacle cells' centres, within range
    /// and field of view.
    #[test]
    fn noise_free_sonar_reports_true_cells(
        seed in 0u64..500, x in 0.5..19.5f64, y in 0.5..19.5f64, yaw in -3.1..3.1f64,
    ) {
        let mut w = World::new(Grid::cells2(20, 20), Point::zeros(), Point::zeros());
        let mut rng = <rand_chacha::ChaCha8Rng as rand::SeedableRng>::seed_from_u64(seed);
        for _ in 0..40 {
            let c = Cell::new2(rand::Rng::gen_range(&mut rng, 0..20), rand::Rng::gen_range(&mut rng, 0..20));
            w.set_obstacle(c, true);
        }
        let st = VehicleState::at(Point::new(x, y, 0.0), yaw);
        let mut sonar = Sonar::new(SonarParams::noise_free(), seed);
        for d in sonar.scan(&w, &st) {
            let m = st.to_map(&d.point);
            let c = w.grid.cell_of(&m).unwrap();
            prop_assert!(w.is_obstacle(c));
            prop_assert!((w.grid.center(c) - m).norm() < 1e-9);
            prop_assert!(d.point.norm() <= 8.0 + 1e-9);
            prop_assert!(d.point.y.atan2(d.point.x).abs() <= 60f64.to_radians() + 1e-9);
            prop_assert_eq!(d.sigma, 0.0);
        }
    }

    /// collides agrees with clearance, and clearance with brute force.
    #[test]
    fn collides_agrees_with_clearance(
        seed in 0u64..500, x in 0.0..20.0f64, y in 0.0..20.0f64, r in 0.05..2.0f64,
    ) {
        let mut w = World::new(Grid::cells2(20, 20), Point::zeros(), Point::zeros());
        let mut rng = <rand_chacha::ChaCha8Rng as rand::SeedableRng>::seed_from_u64(seed);
        for _ in 0..10 {
            let c = Cell::new2(rand::Rng::gen_range(&mut rng, 0..20), rand::Rng::gen_range(&mut rng, 0..20));
            w.set_obstacle(c, true);
        }
        let p = Point::new(x, y, 0.0);
        let cl = clearance(&w, &p);
        let brute = w.obstacle_cells().into_iter().map(|c| distance_to_cell(&w, c, &p)).fold(f64::INFINITY, f64::min);
        prop_assert!((cl - brute).abs() < 1e-12);
        prop_assert_eq!(collides(&w, &p, r), cl <= r);
    }

    /// Random obstacles: exactly `count`, never on start or goal, deterministic.
    #[test]
    fn random_obstacles_count_and_avoid_start_goal(count in 0usize..998, seed in any::<u64>()) {
        let text = format!(
            "name: r\ndims: 3\nsize: [10, 10, 10]\nresolution: 1\nblocks: [2, 2, 2]\nstart: [0.5, 0.5, 0.5]\ngoal: [9.5, 9.5, 9.5]\nrandom_obstacles: {{count: {count}, seed: {seed}}}\n"
        );
        let s = Scenario::from_yaml_str(&text).unwrap();
        let w = s.world();
        prop_assert_eq!(w.obstacle_count(), count);
        prop_assert!(w.is_free(w.start_cell()) && w.is_free(w.goal_cell()));
        prop_assert_eq!(Scenario::from_yaml_str(&text).unwrap().site.random_cells, s.site.random_cells);
    }
}
