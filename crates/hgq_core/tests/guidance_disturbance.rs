//! Integral LOS guidance against a constant current and thruster errors, on a simple
//! kinematic vehicle defined here (not hgq_sim, so the guidance is tested on its own):
//! `position += (gain * R(bias) * cmd + current) * dt`.

use hgq_core::guidance::{GuidanceParams, LosGuidance};
use hgq_core::world::Point;
use nalgebra::{Rotation3, Vector3};

struct Vehicle {
    gain: f64,
    rot: Rotation3<f64>,
    current: Vector3<f64>,
}

struct Run {
    /// Max cross-track error after `settle_s`, outside `[switch - 10 s, switch + settle_s]`
    /// around every segment switch (LOS turns before a corner; a corner is a new transient).
    max_settled_error: f64,
    /// Max cross-track error after `settle_s` including corner transients.
    max_error: f64,
    reached: bool,
    time_s: f64,
    progress_monotone: bool,
    final_distance: f64,
}

fn run(params: GuidanceParams, veh: &Vehicle, path: &[Point], settle_s: f64) -> Run {
    let dt = 0.1;
    let mut g = LosGuidance::new(params);
    let mut p = path[0];
    let mut max_e: f64 = 0.0;
    let mut max_all: f64 = 0.0;
    let mut samples: Vec<(f64, f64)> = Vec::new();
    let mut switches: Vec<f64> = Vec::new();
    let mut last_k = 0;
    let mut monotone = true;
    let mut t = 0.0;
    let mut reached = false;
    while t < 400.0 {
        let c = g.command(path, p, dt);
        if c.progress_index < last_k {
            monotone = false;
        }
        if c.progress_index != last_k {
            switches.push(t);
        }
        last_k = c.progress_index;
        if c.done {
            reached = true;
            break;
        }
        if t >= settle_s {
            max_all = max_all.max(c.cross_track_error);
            samples.push((t, c.cross_track_error));
        }
        let v = veh.gain * (veh.rot * c.velocity) + veh.current;
        p += v * dt;
        t += dt;
    }
    for (ts, e) in samples {
        if switches
            .iter()
            .all(|sw| ts < sw - 10.0 || ts > sw + settle_s)
        {
            max_e = max_e.max(e);
        }
    }
    Run {
        max_settled_error: max_e,
        max_error: max_all,
        reached,
        time_s: t,
        progress_monotone: monotone,
        final_distance: (p - path[path.len() - 1]).norm(),
    }
}

fn disturbed_2d() -> Vehicle {
    Vehicle {
        gain: 0.8,
        rot: Rotation3::from_axis_angle(&Vector3::z_axis(), 10f64.to_radians()),
        current: Vector3::new(0.0, 0.3, 0.0), // crosswise to a path along x
    }
}

#[test]
fn holds_a_straight_path_against_current_and_thrust_errors() {
    let path = [Point::new(0.0, 0.0, 0.0), Point::new(80.0, 0.0, 0.0)];
    let veh = disturbed_2d();
    let with = run(GuidanceParams::default(), &veh, &path, 30.0);
    let without = run(
        GuidanceParams {
            integral_gain: 0.0,
            ..GuidanceParams::default()
        },
        &veh,
        &path,
        30.0,
    );
    eprintln!(
        "with integral: max e {:.3} m, t {:.1} s; without: max e {:.3} m, reached {}",
        with.max_settled_error, with.time_s, without.max_settled_error, without.reached
    );
    assert!(with.reached, "did not reach the end");
    assert!(with.progress_monotone);
    assert!(with.final_distance <= 0.5 + 1e-9);
    assert!(
        with.max_settled_error < 0.3,
        "settled cross-track error {} m",
        with.max_settled_error
    );
    // Pure LOS keeps a steady offset of about 1.3 m here.
    assert!(
        without.max_settled_error > 3.0 * with.max_settled_error && without.max_settled_error > 0.8,
        "integral term made no difference: {} vs {}",
        without.max_settled_error,
        with.max_settled_error
    );
}

#[test]
fn holds_an_l_shaped_path_after_the_corner() {
    // Along x (current crosswise), then along y (current along-track).
    let path = [
        Point::new(0.0, 0.0, 0.0),
        Point::new(50.0, 0.0, 0.0),
        Point::new(50.0, 50.0, 0.0),
    ];
    let veh = disturbed_2d();
    let with = run(GuidanceParams::default(), &veh, &path, 30.0);
    eprintln!(
        "L path: settled {:.3} m, with corner {:.3} m",
        with.max_settled_error, with.max_error
    );
    assert!(with.reached && with.progress_monotone);
    assert!(with.max_settled_error < 0.3, "{}", with.max_settled_error);
    // LOS cuts a 90 degree corner by design (about lookahead / 2 undisturbed); the
    // disturbance adds to it, but it stays bounded.
    assert!(with.max_error < 2.5, "{}", with.max_error);
}

#[test]
fn three_d_depth_follows_the_path() {
    // A descending leg under a current with a vertical component.
    let path = [Point::new(0.0, 0.0, -2.0), Point::new(60.0, 0.0, -12.0)];
    let veh = Vehicle {
        gain: 0.8,
        rot: Rotation3::from_axis_angle(&Vector3::z_axis(), 10f64.to_radians()),
        current: Vector3::new(0.0, 0.25, 0.1),
    };
    let with = run(GuidanceParams::default(), &veh, &path, 30.0);
    let without = run(
        GuidanceParams {
            integral_gain: 0.0,
            ..GuidanceParams::default()
        },
        &veh,
        &path,
        30.0,
    );
    eprintln!(
        "3D with: {:.3} m, without: {:.3} m",
        with.max_settled_error, without.max_settled_error
    );
    assert!(with.reached && with.progress_monotone);
    assert!(with.max_settled_error < 0.3, "{}", with.max_settled_error);
    assert!(without.max_settled_error > 3.0 * with.max_settled_error);
}

#[test]
fn undisturbed_vehicle_tracks_exactly() {
    let path = [Point::new(0.0, 0.0, 0.0), Point::new(30.0, 10.0, 0.0)];
    let veh = Vehicle {
        gain: 1.0,
        rot: Rotation3::identity(),
        current: Vector3::zeros(),
    };
    let r = run(GuidanceParams::default(), &veh, &path, 0.0);
    assert!(r.reached);
    assert!(r.max_settled_error < 1e-9);
    // 31.6 m at 1 m/s plus the slowdown over the last 2 m (~1.4 s extra).
    assert!(r.time_s > 31.0 && r.time_s < 34.0, "{}", r.time_s);
}
