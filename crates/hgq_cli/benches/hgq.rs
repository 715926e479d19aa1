//! Micro-benchmarks of the pieces `hgq bench` times end to end:
//! `cargo bench -p hgq_cli --bench hgq` (each bench measures ~1 s).

use byteorder::LittleEndian;
use criterion::{black_box, criterion_group, criterion_main, BatchSize, Criterion};
use hgq_cli::bench::random_world;
use hgq_core::astar::astar;
use hgq_core::dstar_lite::DStarLite;
use hgq_core::gaussian::{goal_gaussian, Region};
use hgq_core::grid_search::reachable;
use hgq_core::kalman::{KalmanFilter, KalmanParams};
use hgq_core::{
    block_stats, learn_block_route, BlockGrid, GaussianQ, HgqParams, HgqPlanner, ObstacleEstimate,
    RewardField,
};
use hgq_msgs::geometry_msgs::{Pose, PoseStamped};
use hgq_msgs::nav_msgs::Path;
use hgq_msgs::sensor_msgs::PointCloud2;
use hgq_msgs::std_msgs::Header;
use nalgebra::{Matrix3, Vector3};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use std::time::Duration;

fn config() -> Criterion {
    Criterion::default()
        .sample_size(10)
        .warm_up_time(Duration::from_millis(200))
        .measurement_time(Duration::from_millis(800))
}

fn planning(c: &mut Criterion) {
    // The first seed from 1 whose goal is reachable (seed 1 at 20 % is not, and the
    // plan and switch benches need a path), as `hgq bench` resamples.
    let w = (1..)
        .map(|seed| random_world(2, 100, 0.2, seed))
        .find(|w| reachable(w, w.start_cell(), w.goal_cell()))
        .expect("a reachable seed");
    let (sc, gc) = (w.start_cell(), w.goal_cell());
    let p = HgqParams::default();

    // Upper level: block statistics and block Q-learning (3 x 3 blocks).
    let bg = BlockGrid::new(&w.grid, &[3, 3]).unwrap();
    let obs: Vec<ObstacleEstimate> = w
        .obstacle_cells()
        .into_iter()
        .map(|c| ObstacleEstimate::exact(w.grid.center(c)))
        .collect();
    c.bench_function("upper: block stats + block Q-learning, 100x100", |b| {
        b.iter(|| {
            let st = block_stats(&bg, &obs, &p);
            let mut rng = ChaCha8Rng::seed_from_u64(1);
            learn_block_route(&bg, &st, bg.block_of(sc), bg.block_of(gc), &p, &mut rng).unwrap()
        })
    });

    // Lower level: one learn call (from scratch) on one 34 x 34 block toward the goal.
    let region = Region::from_boxes(&w.grid, &[bg.cell_range(bg.block_of(gc))]);
    let mut field = RewardField::new(&w.grid, p.gaussian_cutoff_sigmas);
    field.add(&w.grid, &goal_gaussian(&w.grid, &w.goal, &p).unwrap());
    let q0 = GaussianQ::new(&w, region, &[(gc, 0.0)], &p);
    c.bench_function("lower: Gaussian Q-learning, one block learn call", |b| {
        b.iter_batched(
            || q0.clone(),
            |mut q| q.learn(&field, &[], &p),
            BatchSize::LargeInput,
        )
    });

    // Path set: the whole plan (upper + lower + K paths).
    let planner = HgqPlanner::new(w.clone(), &[3, 3], p.clone()).unwrap();
    c.bench_function(
        "plan: HgqPlanner::plan with K = 10 paths, 100x100 20%",
        |b| {
            b.iter_batched(
                || planner.clone(),
                |mut pl| pl.plan(w.start, w.goal).unwrap(),
                BatchSize::LargeInput,
            )
        },
    );

    // A switch: obstacle on the followed path at 1/3.
    let mut planned = planner.clone();
    planned.plan(w.start, w.goal).unwrap();
    let cur = planned.current().unwrap().clone();
    let oi = cur.cells.len() / 3;
    let pos = cur.samples[oi - 3];
    let ob = ObstacleEstimate::exact(cur.samples[oi]);
    c.bench_function("switch: HgqPlanner::switch_path", |b| {
        b.iter_batched(
            || planned.clone(),
            |mut pl| pl.switch_path(&ob, &pos),
            BatchSize::LargeInput,
        )
    });

    c.bench_function("A*: 100x100 20%", |b| {
        b.iter(|| astar(black_box(&w), sc, gc))
    });

    let mut ds = DStarLite::new(w.clone(), sc, gc);
    ds.compute().unwrap();
    let (vc, oc) = (cur.cells[oi - 3], cur.cells[oi]);
    c.bench_function(
        "D* Lite: update (move_start + set_obstacle + compute)",
        |b| {
            b.iter_batched(
                || ds.clone(),
                |mut d| {
                    d.move_start(vc);
                    d.set_obstacle(oc, true);
                    d.compute()
                },
                BatchSize::LargeInput,
            )
        },
    );
}

fn kalman(c: &mut Criterion) {
    let mut kf = KalmanFilter::new(
        2,
        hgq_core::Point::new(1.0, 1.0, 0.0),
        KalmanParams::default(),
    )
    .unwrap();
    let cov = Matrix3::from_diagonal_element(0.04);
    c.bench_function("Kalman: predict + position update", |b| {
        b.iter(|| {
            kf.predict(0.1, Some(Vector3::new(0.5, 0.1, 0.0))).unwrap();
            kf.update_position(black_box(hgq_core::Point::new(1.05, 1.0, 0.0)), cov)
                .unwrap()
        })
    });
}

fn messages(c: &mut Criterion) {
    let rows: Vec<Vec<f32>> = (0..1000)
        .map(|i| vec![i as f32 * 0.1, 2.0, 0.0, 0.3, 4.0])
        .collect();
    let fields = ["x", "y", "z", "sigma", "hits"];
    c.bench_function("PointCloud2: encode 1000 points x 5 fields", |b| {
        b.iter(|| PointCloud2::from_points(Header::default(), &fields, black_box(&rows)).unwrap())
    });
    let cloud = PointCloud2::from_points(Header::default(), &fields, &rows).unwrap();
    c.bench_function("PointCloud2: decode 1000 points x 5 fields", |b| {
        b.iter(|| black_box(&cloud).decode(&fields).unwrap())
    });
    let path = Path {
        header: Header {
            frame_id: "map".into(),
            ..Default::default()
        },
        poses: (0..400)
            .map(|i| {
                let mut p = PoseStamped {
                    header: Header {
                        frame_id: "map".into(),
                        ..Default::default()
                    },
                    pose: Pose::default(),
                };
                p.pose.position.x = i as f64 + 0.5;
                p.pose.position.y = 0.5 * i as f64;
                p
            })
            .collect(),
    };
    c.bench_function("nav_msgs/Path: CDR serialise 400 poses", |b| {
        b.iter(|| cdr_encoding::to_vec::<Path, LittleEndian>(black_box(&path)).unwrap())
    });
    let bytes = cdr_encoding::to_vec::<Path, LittleEndian>(&path).unwrap();
    c.bench_function("nav_msgs/Path: CDR deserialise 400 poses", |b| {
        b.iter(|| cdr_encoding::from_bytes::<Path, LittleEndian>(black_box(&bytes)).unwrap())
    });
}

criterion_group! {
    name = benches;
    config = config();
    targets = planning, kalman, messages
}
criterion_main!(benches);
