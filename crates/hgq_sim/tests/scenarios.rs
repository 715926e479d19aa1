//! The scenario format: shipped files, the ARCHITECTURE example, and every error
//! naming its key.

use hgq_core::{Cell, Connectivity, Point, Shape, World};
use hgq_sim::{Scenario, ScenarioError, Trigger};
use std::collections::VecDeque;
use std::path::PathBuf;

fn shipped(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../../launch_scripts/scenarios")
        .join(name)
}

/// Breadth-first search from the start cell to the goal cell over the world's own
/// connectivity (diagonals do not cut corners).
fn reachable(w: &World) -> bool {
    let (s, g) = (w.start_cell(), w.goal_cell());
    let mut seen = vec![false; w.grid.len()];
    let mut q = VecDeque::from([s]);
    seen[w.grid.index(s)] = true;
    while let Some(c) = q.pop_front() {
        if c == g {
            return true;
        }
        for (n, _) in w.free_neighbours(c) {
            let i = w.grid.index(n);
            if !seen[i] {
                seen[i] = true;
                q.push_back(n);
            }
        }
    }
    false
}

fn ascii(w: &World, extra: &[Cell]) -> String {
    let mut s = String::new();
    for y in (0..w.grid.shape[1] as i32).rev() {
        for x in 0..w.grid.shape[0] as i32 {
            let c = Cell::new2(x, y);
            s.push(if c == w.start_cell() {
                'S'
            } else if c == w.goal_cell() {
                'G'
            } else if extra.contains(&c) {
                'N'
            } else if w.is_obstacle(c) {
                '#'
            } else {
                '.'
            });
        }
        s.push('\n');
    }
    s
}

const EXAMPLE: &str = r#"
name: paper_2d
dims: 2                      # 2 or 3; every vector below has dims entries
size: [20.0, 20.0]           # m; the map is [0, size] on each axis
resolution: 1.0              # m per cell
blocks: [3, 3]               # upper-level blocks per axis
start: [1.5, 1.5]            # m
goal: [15.5, 15.5]           # m
obstacles:                   # the true world at t = 0
  - cell: [7, 3]             # cell indices
  - circle: {center: [5.0, 5.0], radius: 1.0}   # a sphere when dims is 3
  - box: {min: [10.0, 2.0], max: [11.0, 8.0]}   # m
random_obstacles: {count: 0, seed: 1}           # random free cells, never on start or goal
dynamic_obstacles:           # "new obstacles": appear during the mission
  - {at_s: 30.0, circle: {center: [9.5, 9.5], radius: 0.8}}
  - {near_m: 3.0, cell: [12, 12]}               # appears when the vehicle comes this close
vehicle: {}                  # max speed, thrust drift, current, odometry noise
sonar: {}                    # range, field of view, noise, misses, false positives, rate
hgq: {}                      # gamma 0.5, alpha 0.7, sigma2 0.1, paths 10, a, b, ...
"#;

#[test]
fn architecture_example_parses() {
    let s = Scenario::from_yaml_str(EXAMPLE).unwrap();
    assert_eq!(s.site.name, "paper_2d");
    assert_eq!(s.dims(), 2);
    assert_eq!(s.site.grid.shape, [20, 20, 1]);
    assert_eq!(s.site.connectivity, Connectivity::Four);
    let w = s.world();
    assert!(w.is_obstacle(Cell::new2(7, 3)));
    assert!(w.is_obstacle(Cell::new2(4, 4))); // circle
    assert!(w.is_obstacle(Cell::new2(10, 5))); // box: centre x 10.5
    assert_eq!(w.obstacle_count(), 1 + 4 + 6);
    assert_eq!(s.dynamic_obstacles.len(), 2);
    assert_eq!(s.dynamic_obstacles[0].trigger, Trigger::AtTime(30.0));
    assert_eq!(s.dynamic_obstacles[1].trigger, Trigger::Near(3.0));
    assert_eq!(
        s.dynamic_obstacles[1].shape,
        Shape::Cell(Cell::new2(12, 12))
    );
    assert_eq!(s.block_grid().len(), 9);
    assert_eq!(s.site.hgq.gamma, 0.5);
    assert_eq!(s.vehicle.max_speed, 1.0);
    assert_eq!(s.sonar.range_m, 8.0);
}

#[test]
fn minimal_file_and_defaults() {
    let s = Scenario::from_yaml_str(
        "name: m\ndims: 3\nsize: [6, 6, 6]\nresolution: 1\nstart: [0.5, 0.5, 0.5]\ngoal: [5.5, 5.5, 5.5]\n",
    )
    .unwrap();
    assert_eq!(s.site.blocks, vec![3, 3, 3]);
    assert_eq!(s.site.connectivity, Connectivity::Paper10);
    assert_eq!(s.world().obstacle_count(), 0);
    // Null sections mean defaults.
    let s = Scenario::from_yaml_str(
        "name: m\ndims: 2\nsize: [6, 6]\nresolution: 1\nstart: [0.5, 0.5]\ngoal: [5.5, 5.5]\nvehicle:\nsonar:\nhgq:\n",
    )
    .unwrap();
    assert_eq!(s.vehicle, Default::default());
}

#[test]
fn connectivity_extension() {
    let base =
        "name: m\ndims: 2\nsize: [6, 6]\nresolution: 1\nstart: [0.5, 0.5]\ngoal: [5.5, 5.5]\n";
    let s = Scenario::from_yaml_str(&format!("{base}connectivity: eight\n")).unwrap();
    assert_eq!(s.world().connectivity, Connectivity::Eight);
    let e = Scenario::from_yaml_str(&format!("{base}connectivity: paper10\n")).unwrap_err();
    assert_eq!(e.key(), Some("connectivity"));
    let e = Scenario::from_yaml_str(&format!("{base}connectivity: nine\n")).unwrap_err();
    assert!(e.to_string().contains("connectivity"), "{e}");
}

#[test]
fn shipped_paper_2d() {
    let s = Scenario::load(shipped("paper_2d.yaml")).unwrap();
    assert_eq!(s.site.name, "paper_2d");
    assert_eq!(s.site.grid.shape, [20, 20, 1]);
    assert_eq!(s.site.blocks, vec![3, 3]);
    assert_eq!(s.site.start, Point::new(1.5, 1.5, 0.0));
    assert_eq!(s.site.goal, Point::new(15.5, 15.5, 0.0));
    assert_eq!(s.dynamic_obstacles.len(), 3);
    // Proximity triggers far enough out to confirm and switch before the vehicle
    // (1 s lag at 1 m/s) gets there.
    assert!(s
        .dynamic_obstacles
        .iter()
        .all(|d| matches!(d.trigger, Trigger::Near(m) if m >= 3.0)));
    let w = s.world();
    assert!(w.validate().is_ok());
    // The straight route is interesting: the diagonal crosses a fixed obstacle.
    let blocked_on_diagonal = (1..16).any(|i| w.is_obstacle(Cell::new2(i, i)));
    assert!(blocked_on_diagonal);
    // Every new obstacle lies on or near the straight route (within 2.5 m: the
    // second is on the corridor east of the rock), never on start/goal; that each
    // lies across the route actually taken is checked by the missions' switches.
    let (a, b) = (s.site.start, s.site.goal);
    let mut new_cells = vec![];
    for d in &s.dynamic_obstacles {
        let cells = d.shape.cells(&s.site.grid);
        assert!(!cells.is_empty());
        let near = cells.iter().any(|c| {
            let p = s.site.grid.center(*c);
            let t = ((p - a).dot(&(b - a)) / (b - a).norm_squared()).clamp(0.0, 1.0);
            (p - (a + (b - a) * t)).norm() < 2.5
        });
        assert!(near, "{:?} is far from the straight route", d.shape);
        assert!(!cells.contains(&w.start_cell()) && !cells.contains(&w.goal_cell()));
        // A timed obstacle cannot appear on the vehicle: at its time the vehicle
        // (max speed + current + 3 gust sigmas) cannot have reached it yet.
        if let Trigger::AtTime(t) = d.trigger {
            let v = s.vehicle.max_speed
                + s.vehicle.current_vector().norm()
                + 3.0 * s.vehicle.gust_sigma;
            let dist = cells
                .iter()
                .map(|c| hgq_sim::collision::distance_to_cell(&w, *c, &s.site.start))
                .fold(f64::INFINITY, f64::min);
            assert!(dist > v * t + s.vehicle.radius_m, "{dist} m at {t} s");
        }
        new_cells.extend(cells);
    }
    let fin = s.final_world();
    println!(
        "paper_2d with the new obstacles (N):\n{}",
        ascii(&fin, &new_cells)
    );
    assert!(reachable(&w), "goal unreachable at t = 0");
    assert!(reachable(&fin), "goal unreachable with the new obstacles");
}

#[test]
fn the_planners_site_is_the_scenarios_site() {
    // The planner nodes read only the site keys (hgq_site); the simulator reads the
    // same file through the same parser, so both see the same chart and cells.
    for file in ["paper_2d.yaml", "paper_3d_300.yaml", "paper_3d_800.yaml"] {
        let sc = Scenario::load(shipped(file)).unwrap();
        assert_eq!(
            hgq_site::Site::load(shipped(file)).unwrap(),
            sc.site,
            "{file}"
        );
    }
    // A bad simulator key fails the scenario only.
    let text = format!("{BASE}vehicle: {{max_sped: 2.0}}\n");
    assert!(Scenario::from_yaml_str(&text).is_err());
    assert!(hgq_site::Site::from_yaml_str(&text).is_ok());
}

#[test]
fn shipped_paper_3d() {
    // (file, drawn, distinct cells the draw blocks): `draw: positions`, MATLAB randi's
    // reading, so fewer distinct cells than draws (paper section 5, Fig. 4).
    for (file, count, distinct) in [
        ("paper_3d_300.yaml", 300usize, DISTINCT_300),
        ("paper_3d_800.yaml", 800, DISTINCT_800),
    ] {
        let s = Scenario::load(shipped(file)).unwrap();
        assert_eq!(s.dims(), 3);
        assert_eq!(s.site.grid.shape, [10, 10, 10]);
        assert_eq!(s.site.blocks, vec![2, 2, 2]);
        assert_eq!(s.site.connectivity, Connectivity::Paper10);
        assert_eq!(s.site.start, Point::new(0.5, 0.5, 0.5));
        assert_eq!(s.site.goal, Point::new(9.5, 9.5, 9.5));
        assert_eq!(s.site.random_obstacles.count, count);
        assert_eq!(s.site.random_obstacles.draw, hgq_site::Draw::Positions);
        let w = s.world();
        assert_eq!(w.obstacle_count(), distinct);
        assert!(w.is_free(w.start_cell()) && w.is_free(w.goal_cell()));
        let r = reachable(&w);
        println!("{file}: {count} drawn, {distinct} cells, goal reachable under paper10: {r}");
        // Both reachable: Fig. 4.a and 4.b show a path.
        assert!(r, "{file}: the goal should be reachable");
    }
}

const DISTINCT_300: usize = 267;
const DISTINCT_800: usize = 543;

#[test]
fn paper_3d_800_as_distinct_cells_is_unreachable() {
    // The other reading of "800 obstacles": 800 distinct cells of 1000.
    let text = std::fs::read_to_string(shipped("paper_3d_800.yaml"))
        .unwrap()
        .replace("draw: positions", "draw: cells");
    let s = Scenario::from_yaml_str(&text).unwrap();
    let w = s.world();
    assert_eq!(w.obstacle_count(), 800);
    assert!(!reachable(&w));
}

#[test]
fn positions_draw_repeats_and_avoids_start_goal() {
    let base = "name: r\ndims: 3\nsize: [10, 10, 10]\nresolution: 1\nblocks: [2, 2, 2]\nstart: [0.5, 0.5, 0.5]\ngoal: [9.5, 9.5, 9.5]\n";
    let with = |draw: &str| {
        let t = format!("{base}random_obstacles: {{count: 800, seed: 800{draw}}}\n");
        Scenario::from_yaml_str(&t).unwrap()
    };
    let cells = with("");
    let cells2 = with(", draw: cells");
    assert_eq!(cells.site.random_cells, cells2.site.random_cells);
    assert_eq!(cells.site.random_cells.len(), 800);
    let pos = with(", draw: positions");
    let n = pos.site.random_cells.len();
    // Expected distinct cells: 998 (1 - (1 - 1/998)^800) = 550.
    assert!((500..600).contains(&n), "{n} distinct cells");
    let mut sorted = pos.site.random_cells.clone();
    sorted.sort_by_key(|c| (c.x, c.y, c.z));
    sorted.dedup();
    assert_eq!(sorted.len(), n, "each cell listed once");
    let w = pos.world();
    assert!(w.is_free(w.start_cell()) && w.is_free(w.goal_cell()));
    assert_eq!(w.obstacle_count(), n);
    assert_eq!(
        with(", draw: positions").site.random_cells,
        pos.site.random_cells
    );
    // More draws than cells is fine with repetition.
    let t = "name: r\ndims: 2\nsize: [3, 3]\nresolution: 1\nstart: [0.5, 0.5]\ngoal: [2.5, 2.5]\nrandom_obstacles: {count: 500, seed: 2, draw: positions}\n";
    assert_eq!(
        Scenario::from_yaml_str(t).unwrap().site.random_cells.len(),
        7
    );
}

#[test]
fn random_obstacles_are_deterministic_and_avoid_start_goal() {
    let text = "name: r\ndims: 2\nsize: [5, 5]\nresolution: 1\nstart: [0.5, 0.5]\ngoal: [4.5, 4.5]\nrandom_obstacles: {count: 23, seed: 9}\n";
    let a = Scenario::from_yaml_str(text).unwrap();
    let b = Scenario::from_yaml_str(text).unwrap();
    assert_eq!(a.site.random_cells, b.site.random_cells);
    let w = a.world();
    assert_eq!(w.obstacle_count(), 23); // every cell but start and goal
    assert!(w.is_free(w.start_cell()) && w.is_free(w.goal_cell()));
    let c =
        Scenario::from_yaml_str(&text.replace("seed: 9", "seed: 10").replace("23", "5")).unwrap();
    let d = Scenario::from_yaml_str(&text.replace("23", "5")).unwrap();
    assert_ne!(c.site.random_cells, d.site.random_cells);
    // Random cells avoid fixed obstacles too.
    let e = Scenario::from_yaml_str(&format!(
        "{}obstacles:\n  - cell: [2, 2]\n",
        text.replace("23", "22")
    ))
    .unwrap();
    assert!(!e.site.random_cells.contains(&Cell::new2(2, 2)));
    assert_eq!(e.world().obstacle_count(), 23);
}

#[test]
fn dynamic_schedule_releases_each_once() {
    let s = Scenario::from_yaml_str(EXAMPLE).unwrap();
    let mut sch = s.schedule();
    assert_eq!(sch.pending(), 2);
    assert!(sch.poll(0.0, &Point::new(1.5, 1.5, 0.0)).is_empty());
    // Cell (12, 12) spans [12, 13]^2: 3 m from (9, 12.5).
    let got = sch.poll(1.0, &Point::new(9.0, 12.5, 0.0));
    assert_eq!(got, vec![Shape::Cell(Cell::new2(12, 12))]);
    assert!(sch.poll(2.0, &Point::new(9.0, 12.5, 0.0)).is_empty());
    let got = sch.poll(30.0, &Point::new(1.5, 1.5, 0.0));
    assert_eq!(got.len(), 1);
    assert!(matches!(got[0], Shape::Sphere { .. }));
    assert_eq!((sch.pending(), sch.released()), (0, 2));
    assert!(sch.poll(100.0, &Point::new(12.5, 12.5, 0.0)).is_empty());
    let mut sch = s.schedule();
    assert!(sch.poll(0.0, &Point::new(8.9, 12.5, 0.0)).is_empty()); // 3.1 m away
}

#[test]
fn scenario_builds_a_planar_auv() {
    let s = Scenario::from_yaml_str(EXAMPLE).unwrap();
    let auv = s.auv(3);
    assert!(auv.is_planar());
    assert_eq!(auv.truth().position, s.site.start);
}

// ------------------------------------------------------------------ errors

const BASE: &str = "name: t
dims: 2
size: [10.0, 10.0]
resolution: 1.0
blocks: [3, 3]
start: [1.5, 1.5]
goal: [8.5, 8.5]
";

/// Replaces the line starting with `key:` in BASE (or appends `line`).
fn with(key: &str, line: &str) -> String {
    let mut out = String::new();
    let mut done = false;
    for l in BASE.lines() {
        if l.starts_with(&format!("{key}:")) {
            if !line.is_empty() {
                out.push_str(line);
                out.push('\n');
            }
            done = true;
        } else {
            out.push_str(l);
            out.push('\n');
        }
    }
    if !done {
        out.push_str(line);
        out.push('\n');
    }
    out
}

fn err(text: &str) -> ScenarioError {
    match Scenario::from_yaml_str(text) {
        Ok(_) => panic!("expected an error for:\n{text}"),
        Err(e) => e,
    }
}

/// The error's message names `key`, and, for a range error, `key()` is `key`.
fn names(text: &str, key: &str) {
    let e = err(text);
    let msg = e.to_string();
    assert!(msg.contains(key), "error does not name `{key}`: {msg}");
    if let Some(k) = e.key() {
        assert_eq!(k, key, "{msg}");
    }
}

#[test]
fn base_is_valid() {
    Scenario::from_yaml_str(BASE).unwrap();
}

#[test]
fn unknown_keys_are_named() {
    names(&with("colour", "colour: red"), "colour");
    names(&with("vehicle", "vehicle: {max_sped: 2.0}"), "max_sped");
    assert!(err(&with("vehicle", "vehicle: {max_sped: 2.0}"))
        .to_string()
        .contains("vehicle"));
    names(&with("sonar", "sonar: {range: 2.0}"), "range");
    names(&with("hgq", "hgq: {gama: 0.5}"), "gama");
    names(
        &with("obstacles", "obstacles:\n  - {cell: [1, 1], colour: red}"),
        "colour",
    );
    names(
        &with(
            "obstacles",
            "obstacles:\n  - circle: {center: [1, 1], r: 1}",
        ),
        "r",
    );
    names(
        &with("random_obstacles", "random_obstacles: {count: 1, sed: 2}"),
        "sed",
    );
}

#[test]
fn missing_and_mistyped_keys_are_named() {
    names(&with("dims", ""), "dims");
    names(&with("goal", ""), "goal");
    names(&with("size", "size: 10"), "size");
    names(&with("resolution", "resolution: fine"), "resolution");
}

#[test]
fn wrong_lengths_are_named() {
    let e = err(&with("start", "start: [1.5, 1.5, 1.5]"));
    assert_eq!(e.to_string(), "start: expected 2 entries, got 3");
    names(&with("goal", "goal: [8.5]"), "goal");
    names(&with("size", "size: [10.0, 10.0, 10.0]"), "size");
    names(&with("blocks", "blocks: [3, 3, 3]"), "blocks");
    names(
        &with("obstacles", "obstacles:\n  - cell: [1, 1, 1]"),
        "obstacles[0].cell",
    );
    names(
        &with(
            "obstacles",
            "obstacles:\n  - cell: [1, 1]\n  - circle: {center: [5.0], radius: 1.0}",
        ),
        "obstacles[1].circle.center",
    );
    names(
        &with(
            "obstacles",
            "obstacles:\n  - box: {min: [1, 1], max: [2, 2, 2]}",
        ),
        "obstacles[0].box.max",
    );
    names(
        &with(
            "dynamic_obstacles",
            "dynamic_obstacles:\n  - {at_s: 1, cell: [5]}",
        ),
        "dynamic_obstacles[0].cell",
    );
    let three = "name: t\ndims: 3\nsize: [4, 4, 4]\nresolution: 1\nblocks: [1, 1, 1]\nstart: [0.5, 0.5, 0.5]\ngoal: [3.5, 3.5, 3.5]\n";
    names(
        &format!("{three}vehicle: {{current: [0.1, 0.0]}}\n"),
        "vehicle.current",
    );
}

#[test]
fn start_and_goal_must_be_in_free_map() {
    names(&with("start", "start: [-1.0, 1.5]"), "start");
    names(&with("goal", "goal: [8.5, 10.5]"), "goal");
    names(
        &with(
            "obstacles",
            "obstacles:\n  - circle: {center: [8.5, 8.5], radius: 0.5}",
        ),
        "goal",
    );
    names(&with("obstacles", "obstacles:\n  - cell: [1, 1]"), "start");
    names(&with("start", "start: [.nan, 1.5]"), "start");
}

#[test]
fn non_positive_sizes_are_named() {
    names(&with("size", "size: [10.0, 0.0]"), "size");
    names(&with("size", "size: [-10.0, 10.0]"), "size");
    names(&with("resolution", "resolution: 0"), "resolution");
    names(&with("resolution", "resolution: -1"), "resolution");
    names(&with("dims", "dims: 4"), "dims");
    names(&with("name", "name: ''"), "name");
}

#[test]
fn bad_blocks_are_named() {
    names(&with("blocks", "blocks: [6, 3]"), "blocks"); // 10 cells, 6 blocks
    names(&with("blocks", "blocks: [0, 3]"), "blocks");
}

#[test]
fn bad_shapes_are_named() {
    names(
        &with(
            "obstacles",
            "obstacles:\n  - {cell: [1, 2], box: {min: [1, 1], max: [2, 2]}}",
        ),
        "obstacles[0]",
    );
    names(&with("obstacles", "obstacles:\n  - {}"), "obstacles[0]");
    names(
        &with(
            "obstacles",
            "obstacles:\n  - box: {min: [3, 1], max: [2, 2]}",
        ),
        "obstacles[0].box",
    );
    names(
        &with(
            "obstacles",
            "obstacles:\n  - circle: {center: [3, 3], radius: -1}",
        ),
        "obstacles[0].circle.radius",
    );
    names(
        &with("obstacles", "obstacles:\n  - cell: [10, 3]"),
        "obstacles[0].cell",
    );
    names(
        &with(
            "obstacles",
            "obstacles:\n  - circle: {center: [3.0, 3.0], radius: 0.1}",
        ),
        "obstacles[0]",
    );
    names(
        &with("obstacles", "obstacles:\n  - {at_s: 3, cell: [3, 3]}"),
        "obstacles[0]",
    );
}

#[test]
fn bad_dynamic_obstacles_are_named() {
    names(
        &with(
            "dynamic_obstacles",
            "dynamic_obstacles:\n  - {cell: [5, 5]}",
        ),
        "dynamic_obstacles[0]",
    );
    names(
        &with(
            "dynamic_obstacles",
            "dynamic_obstacles:\n  - {at_s: 1, near_m: 2, cell: [5, 5]}",
        ),
        "dynamic_obstacles[0]",
    );
    names(
        &with(
            "dynamic_obstacles",
            "dynamic_obstacles:\n  - {at_s: -1, cell: [5, 5]}",
        ),
        "dynamic_obstacles[0].at_s",
    );
    names(
        &with(
            "dynamic_obstacles",
            "dynamic_obstacles:\n  - {cell: [5, 5]}\n  - {near_m: 0, cell: [5, 5]}",
        ),
        "dynamic_obstacles[0]",
    );
    names(
        &with(
            "dynamic_obstacles",
            "dynamic_obstacles:\n  - {at_s: 1, cell: [5, 5]}\n  - {near_m: 0, cell: [5, 5]}",
        ),
        "dynamic_obstacles[1].near_m",
    );
    let e = err(&with(
        "dynamic_obstacles",
        "dynamic_obstacles:\n  - {at_s: 1, cell: [8, 8]}",
    ));
    assert_eq!(e.key(), Some("dynamic_obstacles[0]"));
    assert!(e.to_string().contains("goal"), "{e}");
    names(
        &with(
            "dynamic_obstacles",
            "dynamic_obstacles:\n  - {near_m: 2, circle: {center: [1.5, 1.5], radius: 0.6}}",
        ),
        "dynamic_obstacles[0]",
    );
}

#[test]
fn too_many_random_obstacles_are_named() {
    // 100 cells, minus start and goal.
    Scenario::from_yaml_str(&with(
        "random_obstacles",
        "random_obstacles: {count: 98, seed: 1}",
    ))
    .unwrap();
    names(
        &with("random_obstacles", "random_obstacles: {count: 99, seed: 1}"),
        "random_obstacles.count",
    );
}

#[test]
fn bad_section_params_are_named() {
    names(
        &with("vehicle", "vehicle: {max_speed: -1}"),
        "vehicle.max_speed",
    );
    names(
        &with("vehicle", "vehicle: {current: [0.1]}"),
        "vehicle.current",
    );
    names(&with("sonar", "sonar: {fov_deg: 0}"), "sonar.fov_deg");
    names(&with("sonar", "sonar: {miss_prob: 2}"), "sonar.miss_prob");
    names(&with("hgq", "hgq: {gamma: 1.5}"), "hgq.gamma");
    names(&with("hgq", "hgq: {paths: 0}"), "hgq.paths");
    names(&with("vehicle", "vehicle: {max_speed: fast}"), "max_speed");
}

#[test]
fn default_blocks_fit_small_maps() {
    let s = Scenario::from_yaml_str(
        "name: m\ndims: 2\nsize: [5, 12]\nresolution: 1\nstart: [0.5, 0.5]\ngoal: [4.5, 4.5]\n",
    )
    .unwrap();
    assert_eq!(s.site.blocks, vec![2, 3]);
}

#[test]
fn print_some_messages() {
    for t in [
        with("vehicle", "vehicle: {max_sped: 2.0}"),
        with("colour", "colour: red"),
        with(
            "obstacles",
            "obstacles:\n  - circle: {center: [1, 1], r: 1}",
        ),
        with("dims", ""),
        with("goal", "goal: [8.5, 10.5]"),
        with("blocks", "blocks: [6, 3]"),
        with("hgq", "hgq: {gamma: 1.5}"),
        with("size", "size: 10"),
    ] {
        println!("{}", err(&t));
    }
}

#[test]
fn load_names_the_file() {
    let e = Scenario::load("/nonexistent/x.yaml").unwrap_err();
    assert!(e.to_string().contains("/nonexistent/x.yaml"));
}
