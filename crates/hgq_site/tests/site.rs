//! The site keys of a scenario file: what the planners read, what they ignore, and
//! the errors of a bad file or path.

use hgq_core::{Cell, Connectivity};
use hgq_site::{Site, SiteError};
use std::path::PathBuf;

fn shipped(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../../launch_scripts/scenarios")
        .join(name)
}

const BASE: &str =
    "name: t\ndims: 2\nsize: [10.0, 10.0]\nresolution: 1.0\nstart: [0.5, 0.5]\ngoal: [9.5, 9.5]\n";

/// A fresh directory under the system's temporary one.
fn scratch(tag: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("hgq_site_{tag}_{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

#[test]
fn shipped_files_load_as_sites() {
    let s = Site::load(shipped("paper_2d.yaml")).unwrap();
    assert_eq!(s.name, "paper_2d");
    assert_eq!((s.dims(), s.blocks.clone()), (2, vec![3, 3]));
    assert_eq!(s.connectivity, Connectivity::Four);
    assert!(s.world().is_obstacle(Cell::new2(3, 15)));
    assert_eq!(s.block_grid().len(), 9);
    // 300 positions drawn with repetition, as the paper drew them: 267 cells.
    let s = Site::load(shipped("paper_3d_300.yaml")).unwrap();
    assert_eq!(s.random_cells.len(), 267);
    assert_eq!(s.world().obstacle_count(), 267);
}

#[test]
fn the_simulator_keys_are_ignored_but_unknown_keys_are_not() {
    // Whatever the vehicle, sonar and new obstacles hold, the site does not read them.
    let sim = "dynamic_obstacles: [{bogus: 1}]\nvehicle: {max_sped: 2.0}\nsonar: 3\n";
    let s = Site::from_yaml_str(&format!("{BASE}{sim}")).unwrap();
    assert_eq!(s, Site::from_yaml_str(BASE).unwrap());
    let e = Site::from_yaml_str(&format!("{BASE}colour: red\n")).unwrap_err();
    assert!(e.to_string().contains("colour"), "{e}");
    let e = Site::from_yaml_str(&format!("{BASE}hgq: {{gama: 0.5}}\n")).unwrap_err();
    assert!(e.to_string().contains("gama"), "{e}");
    let e = Site::from_yaml_str(&BASE.replace("dims: 2\n", "")).unwrap_err();
    assert!(e.to_string().contains("missing field `dims`"), "{e}");
}

#[test]
fn range_errors_name_their_key() {
    let cases = [
        ("start: [0.5, 0.5]", "start: [0.5, 0.5, 1.0]", "start"),
        ("dims: 2", "dims: 4", "dims"),
        ("name: t", "name: ' '", "name"),
    ];
    for (from, to, key) in cases {
        let e = Site::from_yaml_str(&BASE.replace(from, to)).unwrap_err();
        assert_eq!(e.key(), Some(key), "{e}");
    }
    let e = Site::from_yaml_str(&format!("{BASE}obstacles: [{{at_s: 1.0, cell: [3, 3]}}]\n"))
        .unwrap_err();
    assert_eq!(e.key(), Some("obstacles[0]"), "{e}");
    let e = Site::from_yaml_str(&format!("{BASE}random_obstacles: {{count: 99}}\n")).unwrap_err();
    assert_eq!(e.key(), Some("random_obstacles.count"), "{e}");
    let e = Site::from_yaml_str(&format!("{BASE}hgq: {{gamma: 1.5}}\n")).unwrap_err();
    assert_eq!(e.key(), Some("hgq.gamma"), "{e}");
}

#[test]
fn the_random_draw_depends_on_the_seed_only() {
    let text = format!("{BASE}random_obstacles: {{count: 20, seed: 9}}\n");
    let a = Site::from_yaml_str(&text).unwrap();
    assert_eq!(
        a.random_cells,
        Site::from_yaml_str(&text).unwrap().random_cells
    );
    let b = Site::from_yaml_str(&text.replace("seed: 9", "seed: 10")).unwrap();
    assert_ne!(a.random_cells, b.random_cells);
    let w = a.world();
    assert!(w.is_free(w.start_cell()) && w.is_free(w.goal_cell()));
}

#[test]
fn a_missing_file_or_a_directory_is_an_error_naming_the_path() {
    let e = Site::load("/nonexistent/x.yaml").unwrap_err();
    assert!(matches!(e, SiteError::Io { .. }));
    assert!(e.to_string().contains("/nonexistent/x.yaml"), "{e}");
    let d = scratch("dir");
    let e = Site::load(&d).unwrap_err();
    assert!(e.to_string().contains("not a regular file"), "{e}");
    let bad = d.join("bad.yaml");
    std::fs::write(&bad, "name: [").unwrap();
    let e = Site::load(&bad).unwrap_err();
    assert!(matches!(e, SiteError::Parse(_)));
    assert!(e.to_string().starts_with(&bad.display().to_string()), "{e}");
    std::fs::remove_dir_all(&d).unwrap();
}

#[cfg(unix)]
#[test]
fn a_fifo_is_refused_without_blocking() {
    let d = scratch("fifo");
    let fifo = d.join("f.yaml");
    let made = std::process::Command::new("mkfifo").arg(&fifo).status();
    if made.is_ok_and(|s| s.success()) {
        // Opening a FIFO for reading would wait for a writer forever.
        let e = Site::load(&fifo).unwrap_err();
        assert!(e.to_string().contains("not a regular file"), "{e}");
    }
    std::fs::remove_dir_all(&d).unwrap();
}

#[test]
fn blocks_default_to_the_paper_split_and_a_given_split_wins() {
    // Every map without `blocks` gets the planner's split: the paper's 3 per axis
    // (fewer on short axes), also a big one (the bounded split lengthens the
    // planner's paths; hgq_core::blocks::planner_counts) ...
    let s = Site::from_yaml_str(BASE).unwrap();
    assert_eq!(s.blocks, vec![3, 3]);
    let thin = BASE.replace("size: [10.0, 10.0]", "size: [10.0, 5.0]");
    let thin = thin.replace("goal: [9.5, 9.5]", "goal: [9.5, 4.5]");
    assert_eq!(Site::from_yaml_str(&thin).unwrap().blocks, vec![3, 2]);
    let big = BASE
        .replace("size: [10.0, 10.0]", "size: [200.0, 100.0]")
        .replace("goal: [9.5, 9.5]", "goal: [199.5, 99.5]");
    let s = Site::from_yaml_str(&big).unwrap();
    assert_eq!(s.blocks, vec![3, 3]);
    assert_eq!(s.block_grid().len(), 9);
    let cube = "name: c\ndims: 3\nsize: [50.0, 50.0, 10.0]\nresolution: 1.0\n\
                start: [0.5, 0.5, 0.5]\ngoal: [49.5, 49.5, 9.5]\n";
    assert_eq!(Site::from_yaml_str(cube).unwrap().blocks, vec![3, 3, 3]);
    // ... and `blocks` in the file is taken as written.
    let given = format!("{big}blocks: [13, 7]\n");
    assert_eq!(Site::from_yaml_str(&given).unwrap().blocks, vec![13, 7]);
    // The bounded split (Fig. 1 at scale) is there for whoever asks for it.
    assert_eq!(hgq_core::default_counts(&[200, 100]), vec![13, 7]);
    assert_eq!(hgq_core::default_counts(&[50, 50, 10]), vec![7, 7, 3]);
}

mod occupancy {
    use hgq_core::{Cell, HgqParams};
    use hgq_site::{ChartRules, OccupancyGrid, Site};

    fn grid(data: &[i8], w: u32, h: u32) -> OccupancyGrid<'_> {
        OccupancyGrid {
            width: w,
            height: h,
            resolution: 0.5,
            origin: [0.0; 3],
            orientation: [0.0, 0.0, 0.0, 1.0],
            data,
        }
    }

    #[test]
    fn occupied_and_unknown_cells_follow_the_rules() {
        // 4 x 3, row-major from (0, 0): 100 at (1, 0), 65 at (2, 1), 64 at (3, 1),
        // unknown at (0, 2).
        let mut d = vec![0i8; 12];
        d[1] = 100;
        d[4 + 2] = 65;
        d[4 + 3] = 64;
        d[8] = -1;
        let s = Site::from_occupancy(
            "m",
            &grid(&d, 4, 3),
            &ChartRules::default(),
            HgqParams::default(),
        )
        .unwrap();
        assert_eq!(s.grid.shape[..2], [4, 3]);
        assert_eq!(s.grid.size[..2], [2.0, 1.5]);
        assert_eq!(s.chart_cells, vec![Cell::new(1, 0, 0), Cell::new(2, 1, 0)]);
        let w = s.world();
        assert!(w.is_obstacle(Cell::new(1, 0, 0)) && !w.is_obstacle(Cell::new(3, 1, 0)));
        assert!(!w.is_obstacle(Cell::new(0, 2, 0)));
        let rules = ChartRules {
            unknown_is_obstacle: true,
            occupied_threshold: 50,
            blocks: Some(vec![2, 1]),
        };
        let s = Site::from_occupancy("m", &grid(&d, 4, 3), &rules, HgqParams::default()).unwrap();
        assert_eq!(s.chart_cells.len(), 4);
        assert_eq!(s.blocks, vec![2, 1]);
    }

    #[test]
    fn malformed_grids_are_refused_by_name() {
        let d = vec![0i8; 12];
        let bad = |g: OccupancyGrid| {
            Site::from_occupancy("m", &g, &ChartRules::default(), HgqParams::default())
                .unwrap_err()
                .to_string()
        };
        assert!(bad(grid(&d, 4, 4)).contains("map.data: 12 values for 4 x 4"));
        assert!(bad(OccupancyGrid {
            resolution: 0.0,
            ..grid(&d, 4, 3)
        })
        .contains("resolution"));
        assert!(bad(OccupancyGrid {
            resolution: f64::NAN,
            ..grid(&d, 4, 3)
        })
        .contains("resolution"));
        assert!(bad(grid(&[], 0, 0)).contains("map.info"));
        assert!(bad(OccupancyGrid {
            orientation: [0.0, 0.0, 0.38, 0.92],
            ..grid(&d, 4, 3)
        })
        .contains("rotation"));
        assert!(bad(OccupancyGrid {
            origin: [f64::NAN, 0.0, 0.0],
            ..grid(&d, 4, 3)
        })
        .contains("origin"));
        // A shifted origin is fine: the site is in chart coordinates.
        let shifted = OccupancyGrid {
            origin: [-10.0, -5.0, 0.0],
            ..grid(&d, 4, 3)
        };
        assert!(
            Site::from_occupancy("m", &shifted, &ChartRules::default(), HgqParams::default())
                .is_ok()
        );
        assert!(bad(grid(&[100; 12], 4, 3)).contains("every cell is an obstacle"));
        let rules = ChartRules {
            blocks: Some(vec![9, 9]),
            ..ChartRules::default()
        };
        assert!(Site::from_occupancy("m", &grid(&d, 4, 3), &rules, HgqParams::default()).is_err());
    }
}
