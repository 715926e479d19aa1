//! The `hgq` binary end to end: arguments, exit codes, JSON outputs and figures.

use serde_json::Value;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn hgq(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_hgq"))
        .args(args)
        .output()
        .expect("hgq runs")
}

fn scenario(name: &str) -> String {
    format!(
        "{}/../../launch_scripts/scenarios/{name}.yaml",
        env!("CARGO_MANIFEST_DIR")
    )
}

fn tmpdir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("hgq_cli_test_{}_{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn stdout_json(o: &Output) -> Value {
    assert!(
        o.status.success(),
        "status {:?}, stderr: {}",
        o.status,
        String::from_utf8_lossy(&o.stderr)
    );
    serde_json::from_slice(&o.stdout).unwrap_or_else(|e| {
        panic!(
            "stdout is not JSON ({e}): {}",
            String::from_utf8_lossy(&o.stdout)
        )
    })
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// `hgq sim ARGS --brief --json OUT [--selector SEL]`, which must succeed: the
/// JSON it wrote.
fn sim_json(args: &[&str], out: &Path, selector: Option<&Path>) -> Value {
    let mut a: Vec<&str> = vec!["sim"];
    a.extend_from_slice(args);
    a.extend(["--brief", "--json", out.to_str().unwrap()]);
    if let Some(p) = selector {
        a.extend(["--selector", p.to_str().unwrap()]);
    }
    let o = hgq(&a);
    assert!(o.status.success(), "stderr: {}", stderr(&o));
    serde_json::from_str(&std::fs::read_to_string(out).unwrap()).unwrap()
}

fn point(v: &Value) -> Vec<f64> {
    v.as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_f64().unwrap())
        .collect()
}

#[test]
fn plan_paper_2d_gives_ten_connected_paths_from_start_to_goal() {
    let v = stdout_json(&hgq(&["plan", "--scenario", &scenario("paper_2d")]));
    assert_eq!(v["reachable"], true);
    assert!(v.get("reason").is_none());
    let astar = v["astar_length"].as_f64().unwrap();
    assert!(astar > 0.0);
    let route = v["block_route"].as_array().unwrap();
    assert!(!route.is_empty());
    assert!(route.iter().all(|b| b.as_array().unwrap().len() == 2));
    assert_eq!(route[0], serde_json::json!([0, 0]));
    assert_eq!(route.last().unwrap(), &serde_json::json!([2, 2]));
    let paths = v["paths"].as_array().unwrap();
    assert_eq!(paths.len(), 10);
    for p in paths {
        let pts: Vec<Vec<f64>> = p["points"].as_array().unwrap().iter().map(point).collect();
        assert_eq!(pts.first().unwrap(), &vec![1.5, 1.5]);
        assert_eq!(pts.last().unwrap(), &vec![15.5, 15.5]);
        for w in pts.windows(2) {
            let d = ((w[1][0] - w[0][0]).powi(2) + (w[1][1] - w[0][1]).powi(2)).sqrt();
            assert!((d - 1.0).abs() < 1e-9, "step {d} between {:?}", w);
        }
        let len = p["length"].as_f64().unwrap();
        assert!((len - (pts.len() - 1) as f64).abs() < 1e-9);
        assert!(len >= astar - 1e-9, "path {len} shorter than A* {astar}");
    }
    assert!(v["diversity_m"].as_f64().unwrap() > 0.0);
    assert!(v["stats"].is_object());
}

#[test]
fn plan_json_out_writes_the_same_json() {
    let d = tmpdir("plan_out");
    let f = d.join("plan.json");
    let v = stdout_json(&hgq(&[
        "plan",
        "--scenario",
        &scenario("paper_2d"),
        "--json-out",
        f.to_str().unwrap(),
    ]));
    let w: Value = serde_json::from_str(&std::fs::read_to_string(&f).unwrap()).unwrap();
    assert_eq!(v, w);
}

#[test]
fn plan_paper_3d_800_as_distinct_cells_is_unreachable_with_a_reason_and_exit_0() {
    // The distinct-cell reading of "800 obstacles" (80 % of the world).
    let d = tmpdir("cells_800");
    let text = std::fs::read_to_string(scenario("paper_3d_800"))
        .unwrap()
        .replace("draw: positions", "draw: cells");
    let f = d.join("cells_800.yaml");
    std::fs::write(&f, text).unwrap();
    let v = stdout_json(&hgq(&["plan", "--scenario", f.to_str().unwrap()]));
    assert_eq!(v["random_obstacles"]["distinct_cells"], 800);
    assert_eq!(v["reachable"], false);
    assert!(!v["reason"].as_str().unwrap().is_empty());
    assert!(v["paths"].as_array().unwrap().is_empty());
    assert!(v["block_route"].is_array());
    assert!(v.get("astar_length").is_some());
}

#[test]
fn plan_paper_3d_800_as_positions_reaches_the_goal() {
    // Fig. 4.b: 800 positions drawn with repetition block 543 distinct cells.
    let v = stdout_json(&hgq(&["plan", "--scenario", &scenario("paper_3d_800")]));
    assert_eq!(v["random_obstacles"]["draw"], "positions");
    assert_eq!(v["random_obstacles"]["drawn"], 800);
    assert_eq!(v["random_obstacles"]["distinct_cells"], 543);
    assert_eq!(v["known_obstacle_cells"], 543);
    assert_eq!(v["reachable"], true);
    assert!(!v["paths"].as_array().unwrap().is_empty());
}

#[test]
fn plan_paper_3d_300_gives_3d_points() {
    let v = stdout_json(&hgq(&["plan", "--scenario", &scenario("paper_3d_300")]));
    assert_eq!(v["reachable"], true);
    assert!(v["block_route"][0].as_array().unwrap().len() == 3);
    let p = &v["paths"][0]["points"];
    assert_eq!(point(&p[0]), vec![0.5, 0.5, 0.5]);
}

#[test]
fn plan_bad_scenario_unknown_key_names_the_key() {
    let d = tmpdir("bad_key");
    let text = std::fs::read_to_string(scenario("paper_2d"))
        .unwrap()
        .replace("vehicle: {}", "vehicle: {max_sped: 1.0}");
    let f = d.join("bad.yaml");
    std::fs::write(&f, text).unwrap();
    let o = hgq(&["plan", "--scenario", f.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2), "stderr: {}", stderr(&o));
    let e = stderr(&o);
    assert!(e.contains("max_sped"), "stderr: {e}");
    assert!(e.contains("bad.yaml"), "stderr: {e}");
    assert!(!e.contains("panicked"), "stderr: {e}");
    assert!(o.stdout.is_empty());
}

#[test]
fn plan_bad_scenario_top_level_key_and_range() {
    let d = tmpdir("bad_top");
    let base = std::fs::read_to_string(scenario("paper_2d")).unwrap();
    let f = d.join("top.yaml");
    std::fs::write(
        &f,
        base.replace("resolution: 1.0", "resolution: 1.0\ncolour: red"),
    )
    .unwrap();
    let o = hgq(&["plan", "--scenario", f.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("colour"), "stderr: {}", stderr(&o));
    let f = d.join("goal.yaml");
    std::fs::write(&f, base.replace("goal: [15.5, 15.5]", "goal: [25.5, 15.5]")).unwrap();
    let o = hgq(&["plan", "--scenario", f.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("goal"), "stderr: {}", stderr(&o));
}

#[test]
fn plan_missing_file_names_the_file() {
    let o = hgq(&[
        "plan",
        "--scenario",
        "/nonexistent/dir/missing_scenario.yaml",
    ]);
    assert_eq!(o.status.code(), Some(2));
    let e = stderr(&o);
    assert!(e.contains("missing_scenario.yaml"), "stderr: {e}");
    assert!(!e.contains("panicked"), "stderr: {e}");
}

#[test]
fn bad_arguments_exit_2() {
    for args in [
        vec!["plan"],
        vec!["frobnicate"],
        vec!["sim", "--scenario", "x.yaml", "--seeds", "0"],
        vec!["sim", "--scenario", "x.yaml", "--seed", "minus one"],
        vec!["reproduce"],
    ] {
        let o = hgq(&args);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {}", stderr(&o));
        assert!(!stderr(&o).is_empty());
    }
    let o = hgq(&["sim", "--scenario", &scenario("paper_2d"), "--max-time=-1"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("--max-time"));
    assert!(hgq(&["--help"]).status.success());
}

#[test]
fn sim_no_noise_json_reaches_the_goal() {
    let d = tmpdir("sim");
    let f = d.join("sim.json");
    let o = hgq(&[
        "sim",
        "--scenario",
        &scenario("paper_2d"),
        "--no-noise",
        "--json",
        f.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "stderr: {}", stderr(&o));
    let out = String::from_utf8_lossy(&o.stdout);
    assert!(out.contains("reached goal"), "stdout: {out}");
    let v: Value = serde_json::from_str(&std::fs::read_to_string(&f).unwrap()).unwrap();
    assert_eq!(v["reached_goal"], true);
    assert!(v["collisions"].is_u64());
    assert!(v["switches"].is_u64());
    assert!(v["path_length"].as_f64().unwrap() > 0.0);
    assert!(v["min_clearance"].is_number());
    assert!(v["mission_s"].as_f64().unwrap() > 0.0);
    assert_eq!(v["new_obstacles"], 3);
    assert!(!v["trajectory"].as_array().unwrap().is_empty());
}

#[test]
fn sim_seeds_aggregates() {
    let d = tmpdir("sim_seeds");
    let f = d.join("sim.json");
    let o = hgq(&[
        "sim",
        "--scenario",
        &scenario("paper_2d"),
        "--seeds",
        "2",
        "--brief",
        "--json",
        f.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "stderr: {}", stderr(&o));
    let v: Value = serde_json::from_str(&std::fs::read_to_string(&f).unwrap()).unwrap();
    for k in [
        "reached_goal",
        "collisions",
        "switches",
        "path_length",
        "min_clearance",
        "mission_s",
    ] {
        assert!(v.get(k).is_some(), "missing {k}");
    }
    let a = &v["aggregate"];
    assert_eq!(a["runs"], 2);
    assert!(a["success_rate"].is_number());
    assert!(a["collisions_total"].is_u64());
    for k in ["switches_min", "switches_median", "switches_max"] {
        assert!(a[k].is_number(), "{k}");
    }
    let runs = v["runs"].as_array().unwrap();
    assert_eq!(runs.len(), 2);
    assert_eq!(runs[0]["seed"], 1);
    assert_eq!(runs[1]["seed"], 2);
    assert!(runs[0].get("trajectory").is_none());
}

fn check_png(path: &Path) {
    let bytes = std::fs::read(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let img = image::load_from_memory(&bytes).unwrap().to_rgb8();
    assert!(img.width() >= 400 && img.height() >= 400);
    let inked = img.pixels().filter(|p| p.0 != [255, 255, 255]).count();
    let share = inked as f64 / (img.width() * img.height()) as f64;
    assert!(share > 0.03, "{}: only {share:.3} inked", path.display());
}

fn is_int(v: &Value) -> bool {
    v.is_u64()
}
fn is_float(v: &Value) -> bool {
    v.is_number()
}

#[test]
fn reproduce_quick_writes_every_key_and_the_four_figures() {
    let d = tmpdir("repro");
    let o = hgq(&["reproduce", "--out", d.to_str().unwrap(), "--quick"]);
    assert!(o.status.success(), "stderr: {}", stderr(&o));
    let v: Value =
        serde_json::from_str(&std::fs::read_to_string(d.join("results.json")).unwrap()).unwrap();

    let c = &v["convergence"];
    for l in ["flat", "hierarchical"] {
        assert!(is_int(&c[l]["steps_median"]), "{l}.steps_median");
        assert!(c[l]["steps_median"].as_u64().unwrap() > 0);
        assert!(is_float(&c[l]["seconds_median"]), "{l}.seconds_median");
    }
    assert!(c["ratio_steps"].as_f64().unwrap() > 0.0);
    assert!(is_int(&c["seeds"]));
    assert!(c["seeds"].as_u64().unwrap() >= 1);
    let u = &c["upper_step_as_block_cells"];
    assert_eq!(u["upper_step_cost"], 7);
    assert!(u["ratio_steps"].as_f64().unwrap() > 0.0);

    let p = &v["paths_2d"];
    assert_eq!(p["count"], 10);
    let lengths = p["lengths"].as_array().unwrap();
    assert_eq!(lengths.len(), 10);
    assert!(lengths.iter().all(|l| l.is_number()));
    let astar = p["astar_length"].as_f64().unwrap();
    assert!(astar > 0.0);
    assert!(p["best_ratio"].as_f64().unwrap() >= 1.0 - 1e-9);
    assert_eq!(p["touches_obstacle"], false);
    assert!(p["diversity_m"].is_number());

    let s = &v["switching"];
    assert!(is_int(&s["new_obstacles"]));
    assert_eq!(s["new_obstacles"], 3);
    assert!(is_int(&s["switches"]));
    assert!(s["reached_goal"].is_boolean());
    assert!(is_int(&s["collisions"]));

    let t = v["three_d"].as_array().unwrap();
    assert_eq!(t.len(), 2);
    let counts: Vec<u64> = t.iter().map(|i| i["obstacles"].as_u64().unwrap()).collect();
    assert_eq!(counts, vec![300, 800]);
    let cells: Vec<u64> = t
        .iter()
        .map(|i| i["distinct_cells"].as_u64().unwrap())
        .collect();
    assert_eq!(cells, vec![267, 543]);
    assert!(t.iter().all(|i| i["draw"] == "positions"));
    for i in t {
        assert!(i["reached_goal"].is_boolean());
        assert!(is_float(&i["path_length"]));
        assert!(is_float(&i["astar_length"]));
    }
    assert_eq!(t[0]["reached_goal"], true);
    assert!(t[0]["path_length"].as_f64().unwrap() >= t[0]["astar_length"].as_f64().unwrap());
    // Fig. 4.b with a path (draw: positions).
    assert_eq!(t[1]["reached_goal"], true);
    assert!(t[1]["path_length"].as_f64().unwrap() >= t[1]["astar_length"].as_f64().unwrap());
    assert_eq!(t[1]["reachable"], true);
    assert!(t[1]["reason"].is_null());

    for f in [
        "fig1_convergence.png",
        "fig2_paths.png",
        "fig3_q_field.png",
        "fig4_3d.png",
    ] {
        check_png(&d.join(f));
    }
}

#[test]
fn reproduce_into_an_unwritable_place_fails_cleanly() {
    let d = tmpdir("unwritable");
    let file = d.join("a_file");
    std::fs::write(&file, "x").unwrap();
    let out = file.join("sub");
    let o = hgq(&["reproduce", "--out", out.to_str().unwrap(), "--quick"]);
    assert_eq!(o.status.code(), Some(1));
    assert!(stderr(&o).contains("a_file"), "stderr: {}", stderr(&o));
}

#[test]
fn sim_selector_file_sets_the_follower_and_bad_keys_are_named() {
    let d = tmpdir("sim_selector");
    let run = |sel: Option<&Path>| {
        let mut args = vec![
            "sim".to_string(),
            "--scenario".into(),
            scenario("paper_2d"),
            "--no-noise".into(),
            "--brief".into(),
            "--json".into(),
            "-".into(),
        ];
        if let Some(p) = sel {
            args.push("--selector".into());
            args.push(p.to_str().unwrap().into());
        }
        let a: Vec<&str> = args.iter().map(|s| s.as_str()).collect();
        hgq(&a)
    };
    let json_of = |o: &Output| -> Value {
        let text = String::from_utf8_lossy(&o.stdout);
        let start = text.find('{').expect("JSON on stdout");
        serde_json::from_str(&text[start..]).expect("valid JSON")
    };
    let base = run(None);
    assert!(base.status.success(), "stderr: {}", stderr(&base));
    // Raw cell-centre samples with plain LOS: a different trajectory.
    let raw = d.join("raw.yaml");
    std::fs::write(&raw, "smooth_path: false\n").unwrap();
    let o = run(Some(&raw));
    assert!(o.status.success(), "stderr: {}", stderr(&o));
    let (a, b) = (json_of(&base), json_of(&o));
    assert_eq!(b["reached_goal"], true);
    let (la, lb) = (
        a["path_length"].as_f64().unwrap(),
        b["path_length"].as_f64().unwrap(),
    );
    assert!(
        (la - lb).abs() > 1e-6,
        "same path length {la} with and without smoothing"
    );
    // An unknown key and a missing file are usage errors that name themselves.
    let bad = d.join("bad.yaml");
    std::fs::write(&bad, "no_such_key: 1\n").unwrap();
    let o = run(Some(&bad));
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("no_such_key"), "stderr: {}", stderr(&o));
    let o = run(Some(&d.join("missing.yaml")));
    assert_eq!(o.status.code(), Some(2));
    assert!(
        stderr(&o).contains("missing.yaml"),
        "stderr: {}",
        stderr(&o)
    );
}

#[test]
fn sim_compares_the_planners_side_by_side_and_names_a_bad_one() {
    let d = tmpdir("sim_planners");
    let f = d.join("cmp.json");
    let o = hgq(&[
        "sim",
        "--scenario",
        &scenario("paper_2d"),
        "--seeds",
        "2",
        "--near-m",
        "2.5",
        "--planner",
        "hgq,astar,dstar_lite",
        "--json",
        f.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "stderr: {}", stderr(&o));
    let table = String::from_utf8_lossy(&o.stdout);
    for p in ["| hgq |", "| astar |", "| dstar_lite |"] {
        assert!(table.contains(p), "{p} missing from\n{table}");
    }
    let v: Value = serde_json::from_str(&std::fs::read_to_string(&f).unwrap()).unwrap();
    for p in ["hgq", "astar", "dstar_lite"] {
        let a = &v["planners"][p];
        assert_eq!(a["runs"], 2, "{p}");
        assert_eq!(a["reached"], 2, "{p}: {a}");
        assert!(a["plan_compute_ms_p50"].is_number(), "{p}: {a}");
        assert!(a["reactions"].as_u64().unwrap() >= 2, "{p}: {a}");
    }
    let o = hgq(&[
        "sim",
        "--scenario",
        &scenario("paper_2d"),
        "--planner",
        "rrt",
    ]);
    assert_eq!(o.status.code(), Some(2));
    assert!(
        stderr(&o).contains("unknown planner \"rrt\""),
        "{}",
        stderr(&o)
    );
    let o = hgq(&["sim", "--scenario", &scenario("paper_2d"), "--near-m", "0"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("--near-m"), "{}", stderr(&o));
}

/// Runs `hgq sim` on paper_2d for seeds `seed .. seed + n` into `file`.
fn sim_seeds(seed: u64, n: u64, file: &Path) {
    let o = hgq(&[
        "sim",
        "--scenario",
        &scenario("paper_2d"),
        "--seed",
        &seed.to_string(),
        "--seeds",
        &n.to_string(),
        "--brief",
        "--json",
        file.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "stderr: {}", stderr(&o));
}

/// The aggregate without its wall-clock keys (planning compute times).
fn aggregate_without_timing(v: &Value) -> Value {
    let mut a = v["aggregate"].clone();
    let m = a.as_object_mut().unwrap();
    m.retain(|k, _| !k.starts_with("plan_compute_ms"));
    a
}

#[test]
fn merge_of_seed_ranges_equals_one_run_of_all_seeds() {
    let d = tmpdir("merge");
    let (all, a, b) = (d.join("all.json"), d.join("a.json"), d.join("b.json"));
    sim_seeds(1, 4, &all);
    sim_seeds(3, 2, &b);
    sim_seeds(1, 2, &a);
    let out = d.join("merged.json");
    // Given out of seed order: the merge sorts by seed.
    let o = hgq(&[
        "merge",
        b.to_str().unwrap(),
        a.to_str().unwrap(),
        "--json",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "stderr: {}", stderr(&o));
    let merged: Value = serde_json::from_str(&std::fs::read_to_string(&out).unwrap()).unwrap();
    let whole: Value = serde_json::from_str(&std::fs::read_to_string(&all).unwrap()).unwrap();
    assert_eq!(merged["aggregate"]["runs"], 4);
    assert_eq!(
        aggregate_without_timing(&merged),
        aggregate_without_timing(&whole)
    );
    for k in [
        "reached_goal",
        "collisions",
        "switches",
        "path_length",
        "min_clearance",
        "mission_s",
    ] {
        assert_eq!(merged[k], whole[k], "{k}");
    }
    let seeds: Vec<u64> = merged["runs"]
        .as_array()
        .unwrap()
        .iter()
        .map(|r| r["seed"].as_u64().unwrap())
        .collect();
    assert_eq!(seeds, [1, 2, 3, 4]);
    // Overlapping ranges, a missing file and a file without runs are refused.
    let o = hgq(&["merge", all.to_str().unwrap(), a.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("seed 1 is in"), "{}", stderr(&o));
    let o = hgq(&["merge", d.join("nope.json").to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("nope.json"), "{}", stderr(&o));
    let one = d.join("one.json");
    std::fs::write(&one, "{\"reached_goal\": true}").unwrap();
    let o = hgq(&["merge", one.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("no \"runs\""), "{}", stderr(&o));
}

/// Issue 13 item 2: on the generated 20³ map with 10 % obstacles, seeds
/// 9001-9030 (tuning seeds of the velocity feedback), no noisy mission touches a
/// cell with the follower's velocity feedback; with it off (`--selector`), five of
/// them do (9003, 9009, 9013, 9015, 9024 on the release before it).
#[test]
fn velocity_feedback_keeps_3d_missions_off_the_rock() {
    let d = tmpdir("feedback_3d");
    let sc = scenario("gen_3d_20_10");
    let run = |sel: Option<&Path>| -> Value {
        let out = d.join(if sel.is_some() { "off.json" } else { "on.json" });
        sim_json(
            &["--scenario", &sc, "--seed", "9001", "--seeds", "30"],
            &out,
            sel,
        )
    };
    let with_contact = |v: &Value| -> Vec<u64> {
        v["runs"]
            .as_array()
            .unwrap()
            .iter()
            .filter(|r| r["collisions"].as_u64().unwrap() > 0)
            .map(|r| r["seed"].as_u64().unwrap())
            .collect()
    };
    let on = run(None);
    assert_eq!(on["aggregate"]["runs"], 30);
    let reached = on["runs"].as_array().unwrap().iter();
    assert!(reached.clone().all(|r| r["reached_goal"] == true));
    assert_eq!(with_contact(&on), Vec::<u64>::new());
    let off_file = d.join("off.yaml");
    std::fs::write(&off_file, "guidance: {cross_track_feedback: off}\n").unwrap();
    let off = run(Some(&off_file));
    assert!(with_contact(&off).len() >= 3, "{:?}", with_contact(&off));
}

/// Issue 8: paper_2d with the new obstacles appearing 2.0 m ahead, the three
/// noisy seeds of 3001..4000 whose contacts were read for the velocity feedback in
/// 2D (all three at the second new obstacle's cell (12, 9), the vehicle 0.20-0.26 m
/// off the line): none touches with the feedback, its default; with it off
/// (`--selector`), at least two do.
#[test]
fn velocity_feedback_keeps_2d_missions_off_a_new_obstacle() {
    let d = tmpdir("feedback_2d");
    let off_file = d.join("off.yaml");
    std::fs::write(&off_file, "guidance: {cross_track_feedback: off}\n").unwrap();
    let sc = scenario("paper_2d");
    let contacts = |seed: u64, sel: Option<&Path>| -> (u64, bool) {
        let out = d.join(format!("{seed}-{}.json", sel.is_some()));
        let seed = seed.to_string();
        let args = [
            "--scenario",
            &sc,
            "--near-m",
            "2.0",
            "--seed",
            &seed,
            "--seeds",
            "1",
        ];
        let v = sim_json(&args, &out, sel);
        let r = v.get("runs").map(|r| r[0].clone()).unwrap_or(v);
        (r["collisions"].as_u64().unwrap(), r["reached_goal"] == true)
    };
    let seeds = [3473, 3587, 3817];
    for s in seeds {
        assert_eq!(contacts(s, None), (0, true), "seed {s} with the feedback");
    }
    let off: Vec<u64> = seeds
        .into_iter()
        .filter(|s| contacts(*s, Some(&off_file)).0 > 0)
        .collect();
    assert!(off.len() >= 2, "seeds with a contact without it: {off:?}");
}
