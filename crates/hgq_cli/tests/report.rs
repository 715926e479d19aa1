//! `hgq report` on a small MCAP written here with hgq_record's writer
//! (synthesised /clock, /hgq/estimate, /auv/ground_truth, /hgq/path,
//! /hgq/obstacles, /diagnostics), and on bad input.

use byteorder::LittleEndian;
use hgq_core::obstacle::ObstacleEstimate;
use hgq_core::world::Point;
use hgq_msgs::builtin_interfaces::Time;
use hgq_msgs::diagnostic_msgs::{DiagnosticArray, DiagnosticStatus, KeyValue};
use hgq_msgs::rosgraph_msgs::Clock;
use hgq_msgs::std_msgs::Header;
use hgq_node::convert::{self, OdomState};
use hgq_record::{McapRecorder, TOPICS};
use nalgebra::{Matrix3, Vector3};
use serde::Serialize;
use serde_json::Value;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn hgq(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_hgq"))
        .args(args)
        .output()
        .expect("hgq runs")
}

fn tmpdir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("hgq_report_test_{}_{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// small_2d: 10 x 10 m, 1 m cells, a wall x in [4, 5], y in [2, 7].
const SCENARIO: &str = "name: report_test\ndims: 2\nsize: [10.0, 10.0]\nresolution: 1.0\n\
blocks: [2, 2]\nstart: [1.5, 1.5]\ngoal: [8.5, 8.5]\nobstacles:\n  - box: {min: [4.0, 2.0], max: [5.0, 7.0]}\n\
random_obstacles: {count: 0, seed: 1}\ndynamic_obstacles: []\n";

fn cdr<T: Serialize>(m: &T) -> Vec<u8> {
    let mut v = vec![0, 1, 0, 0];
    v.extend(cdr_encoding::to_vec::<T, LittleEndian>(m).unwrap());
    v
}

fn stamp(t: f64) -> Time {
    Time {
        sec: t.floor() as i32,
        nanosec: ((t - t.floor()) * 1e9).round().min(999_999_999.0) as u32,
    }
}

fn odom(t: f64, p: Point) -> Vec<u8> {
    let s = OdomState {
        position: p,
        yaw: 0.0,
        position_cov: Matrix3::identity() * 0.01,
        velocity_body: Vector3::new(0.5, 0.0, 0.0),
        yaw_rate: 0.0,
    };
    cdr(&convert::odometry_to_msg(
        Header::new("map", stamp(t)),
        "base_link",
        &s,
    ))
}

fn path(t: f64, pts: &[[f64; 2]]) -> Vec<u8> {
    let pts: Vec<Point> = pts.iter().map(|p| Point::new(p[0], p[1], 0.0)).collect();
    cdr(&convert::path_to_msg(Header::new("map", stamp(t)), &pts))
}

/// 10 s at 10 Hz: the estimate runs along y = 1.0 from x = 1.5 at 0.5 m/s, the
/// truth 0.3 m beside it (y = 1.3); /hgq/path at 0 s, the same again at 2 s, another
/// at 4 s (one change); a new obstacle at (7.5, 1.5) (cell (7, 1)) confirmed at 5 s;
/// path_selector's diagnostics say 1 switch.
/// Clearance: the wall is 0.7 m from the truth, the new cell 0.5 m at the end.
fn write_recording(p: &Path, with_path: bool) {
    let mut r = McapRecorder::create(p, TOPICS).unwrap();
    let t0_log = 1_700_000_000_000_000_000u64;
    for i in 0..=100u64 {
        let t = i as f64 * 0.1;
        let log = t0_log + i * 100_000_000;
        let sim = 100.0 + t;
        r.write("/clock", log, log, &cdr(&Clock { clock: stamp(sim) }))
            .unwrap();
        let x = 1.5 + 0.5 * t;
        r.write(
            "/hgq/estimate",
            log + 1,
            log + 1,
            &odom(sim, Point::new(x, 1.0, 0.0)),
        )
        .unwrap();
        r.write(
            "/auv/ground_truth",
            log + 2,
            log + 2,
            &odom(sim, Point::new(x, 1.3, 0.0)),
        )
        .unwrap();
        if with_path && (i == 0 || i == 20) {
            let m = path(sim, &[[1.5, 1.5], [8.5, 1.5], [8.5, 8.5]]);
            r.write("/hgq/path", log + 3, log + 3, &m).unwrap();
        }
        if with_path && i == 40 {
            let m = path(sim, &[[3.5, 1.0], [6.0, 0.5], [8.5, 8.5]]);
            r.write("/hgq/path", log + 3, log + 3, &m).unwrap();
        }
        if i == 50 {
            let c = convert::obstacles_to_cloud(
                Header::new("map", stamp(sim)),
                &[ObstacleEstimate {
                    mean: Point::new(7.5, 1.5, 0.0),
                    var: 0.04,
                    hits: 3,
                }],
            );
            r.write("/hgq/obstacles", log + 4, log + 4, &cdr(&c))
                .unwrap();
        }
        if i % 10 == 0 {
            let d = DiagnosticArray {
                header: Header::new("", stamp(sim)),
                status: vec![DiagnosticStatus {
                    level: 0,
                    name: "path_selector".into(),
                    message: "following".into(),
                    hardware_id: String::new(),
                    values: vec![KeyValue {
                        key: "switches".into(),
                        value: if i >= 40 { "1" } else { "0" }.into(),
                    }],
                }],
            };
            r.write("/diagnostics", log + 5, log + 5, &cdr(&d)).unwrap();
        }
    }
    r.finish().unwrap();
}

fn png_size(p: &Path) -> (u32, u32, u64) {
    let len = std::fs::metadata(p)
        .unwrap_or_else(|e| panic!("{}: {e}", p.display()))
        .len();
    let img = image::open(p).unwrap();
    (img.width(), img.height(), len)
}

#[test]
fn report_draws_and_summarises_a_recording() {
    let d = tmpdir("ok");
    let sc = d.join("scenario.yaml");
    std::fs::write(&sc, SCENARIO).unwrap();
    let rec = d.join("run.mcap");
    write_recording(&rec, true);
    let out = d.join("report");
    let o = hgq(&[
        "report",
        rec.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--scenario",
        sc.to_str().unwrap(),
    ]);
    assert!(
        o.status.success(),
        "status {:?}, stderr: {}",
        o.status,
        String::from_utf8_lossy(&o.stderr)
    );
    for (f, min_h) in [("mission.png", 900), ("timeseries.png", 1100)] {
        let (w, h, len) = png_size(&out.join(f));
        assert!(w >= 900 && h >= min_h, "{f}: {w} x {h}");
        assert!(len > 10_000 && len < 2_000_000, "{f}: {len} bytes");
    }
    let s: Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    let f = |k: &str| {
        s[k].as_f64()
            .unwrap_or_else(|| panic!("summary.json {k}: {}", s[k]))
    };
    assert_eq!(s["time_base"], "/clock");
    assert!((f("duration_s") - 10.0).abs() < 1e-6, "{s}");
    assert_eq!(s["path_messages"], 3);
    assert_eq!(s["path_changes"], 1, "{s}");
    assert!((s["path_change_times_s"][0].as_f64().unwrap() - 4.0).abs() < 1e-6);
    assert_eq!(s["switches"], 1);
    assert_eq!(s["new_obstacles"], 1);
    assert!((s["new_obstacle_confirmed_s"][0].as_f64().unwrap() - 5.0).abs() < 1e-6);
    // The truth goes from x = 1.5 to 6.5: 5 m.
    assert!((f("distance_m") - 5.0).abs() < 1e-6, "{s}");
    assert_eq!(s["distance_from"], "/auv/ground_truth");
    // 0.5 m to the confirmed cell at the end (the wall alone: 0.7 m).
    assert!((f("min_clearance_m") - 0.5).abs() < 1e-6, "{s}");
    assert!((f("max_estimate_error_m") - 0.3).abs() < 1e-6, "{s}");
    assert!((f("max_cross_track_m") - 0.5).abs() < 1e-6, "{s}");
    assert_eq!(s["message_counts"]["/clock"], 101);
    assert_eq!(s["message_counts"]["/hgq/estimate"], 101);
    std::fs::remove_dir_all(&d).ok();
}

#[test]
fn report_bad_input_is_a_clear_error() {
    let d = tmpdir("bad");
    let out = d.join("report");
    let check = |file: &Path, what: &str| {
        let o = hgq(&[
            "report",
            file.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ]);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{what}: {err}");
        assert!(
            err.contains("hgq: error:") && !err.contains("internal error"),
            "{what}: {err}"
        );
        err.to_string()
    };
    check(&d.join("missing.mcap"), "missing file");
    std::fs::write(d.join("junk.mcap"), b"not an mcap file at all").unwrap();
    check(&d.join("junk.mcap"), "corrupt file");
    let rec = d.join("nopath.mcap");
    write_recording(&rec, false);
    let err = check(&rec, "no /hgq/path");
    assert!(err.contains("/hgq/path"), "{err}");
    std::fs::remove_dir_all(&d).ok();
}
