//! `obstacle_sensor`: the simulated sonar as a ROS 2 node (wiring: topics <-> hgq_sim).
//!
//! Keeps the scenario's true world (fixed obstacles, dynamic obstacles released by
//! [`hgq_sim::TrueWorld`] as mission time and the true position say, and obstacles
//! requested on `/sim/spawn_obstacle`) and scans it with [`hgq_sim::Sonar`] from
//! the true pose.
//!
//! | topic | type | QoS | |
//! |---|---|---|---|
//! | `/auv/ground_truth` (in) | nav_msgs/Odometry | best effort, 5 | pose and mission time (stamp) |
//! | `/sim/spawn_obstacle` (in) | geometry_msgs/PointStamped (map) | reliable | a circle/sphere of `spawn_radius_m`, at least the point's cell |
//! | `sim/world_changes` (in) | sensor_msgs/PointCloud2 (map; x y z index) | reliable, transient local | auv_sim's released obstacles and spawned cells: taken in, so a restarted sensor releases nothing twice ([`hgq_sim::world_changes`]) |
//! | `/sonar/detections` | sensor_msgs/PointCloud2 (base_link; x y z sigma float32) | best effort, 5 | stamp = truth stamp |
//! | `/sim/obstacles` | visualization_msgs/MarkerArray | reliable, transient local | one CUBE_LIST of the true cells, on every change |
//!
//! Mission time is the ground-truth stamp when `use_sim_time` is true (auv_sim's sim
//! time starts at 0), else the time since the first ground truth received.
//! Scans happen at `rate_hz` of mission time, on ground-truth messages (so at most
//! at auv_sim's odometry rate). The schedule of dynamic obstacles runs once
//! auv_sim's `sim/world_changes` came (or [`CHANGES_WAIT`] after the first ground
//! truth without it, logged): a restarted sensor first takes in what auv_sim's
//! world gained meanwhile. Exits 0 on SIGINT/SIGTERM, 1 on a bad parameter or
//! scenario.

mod convert;

use futures::StreamExt;
use hgq_msgs::builtin_interfaces::Time;
use hgq_msgs::geometry_msgs::PointStamped;
use hgq_msgs::nav_msgs::Odometry as OdometryMsg;
use hgq_msgs::sensor_msgs::PointCloud2;
use hgq_msgs::tf2_msgs::TFMessage;
use hgq_msgs::visualization_msgs::MarkerArray;
use hgq_node::{limits, qos, ErrorLatch, HgqNode};
use hgq_sim::world_changes::{WorldChanges, FIELDS};
use hgq_sim::{Every, Scenario, Sonar, TrueWorld};
use std::time::{Duration, Instant};

/// How long the schedule waits for auv_sim's `sim/world_changes` after the
/// first ground truth (wall time; the latched sample comes with discovery).
const CHANGES_WAIT: Duration = Duration::from_secs(2);

type BoxError = Box<dyn std::error::Error>;

const DEFAULT_SCENARIO: &str = "launch_scripts/scenarios/paper_2d.yaml";

async fn run() -> Result<(), BoxError> {
    let node = HgqNode::builder("obstacle_sensor")
        .declare(
            "scenario",
            DEFAULT_SCENARIO,
            "Scenario file; absolute, or relative to the working directory, $HGQ_ROOT or the repository",
        )
        .declare_range("seed", 1i64, 0.0, 9.0e18, "Seed of the sonar's noise, misses and false positives (>= 0)")
        .declare_range(
            "spawn_radius_m",
            0.5,
            0.0,
            100.0,
            "Radius of an obstacle requested on /sim/spawn_obstacle [m]; the point's cell is always taken",
        )
        .declare_range(
            "rate_hz",
            0.0,
            0.0,
            1000.0,
            "Scan rate in mission time [Hz]; 0 = the scenario's sonar.rate_hz (read at start)",
        )
        .declare("sonar_frame", "sonar_link", "The sonar's frame: detections are published in it, and base_link -> it on /tf_static")
        .declare_range("sonar_mount_m", vec![0.4, 0.0, 0.0], -100.0, 100.0, "The sonar's position in base_link, x y z [m] (no rotation)")
        .build()?;
    let log = node.logger().clone();

    let path = hgq_node::paths::resolve_data_path(&node.param_str("scenario")?);
    let scenario =
        Scenario::load(&path).map_err(|e| format!("scenario {}: {e}", path.display()))?;
    let seed = node.param_i64("seed")?;
    let seed =
        u64::try_from(seed).map_err(|_| format!("parameter seed must be >= 0, got {seed}"))?;
    let rate = node.param_f64("rate_hz")?;
    let rate = if rate == 0.0 {
        scenario.sonar.rate_hz
    } else {
        rate
    };
    if !(rate.is_finite() && rate > 0.0) {
        return Err(
            format!("parameter rate_hz must be > 0 (or 0 for the scenario's), got {rate}").into(),
        );
    }

    let mut sonar = Sonar::new(scenario.sonar.clone(), seed);
    let mut truth_world = TrueWorld::new(&scenario);
    let mut scan_every = Every::hz(rate);

    let mount = convert::Mount {
        frame: node
            .param_str("sonar_frame")?
            .trim_start_matches('/')
            .to_string(),
        offset: match node.param("sonar_mount_m")? {
            hgq_node::ParameterValue::DoubleArray(v)
                if v.len() == 3 && v.iter().all(|x| x.is_finite()) =>
            {
                [v[0], v[1], v[2]]
            }
            other => {
                return Err(format!(
                    "parameter sonar_mount_m must be three finite numbers x y z, got {other:?}"
                )
                .into())
            }
        },
    };
    if mount.frame.is_empty() || mount.frame == "base_link" && mount.offset != [0.0; 3] {
        return Err(
            "parameter sonar_frame must name a frame of its own when sonar_mount_m is not 0 0 0"
                .into(),
        );
    }
    let cloud_pub = node.publisher::<PointCloud2>("sonar/detections", qos::sensor_data())?;
    // The mount, latched, for the planners (and RViz).
    let tf_static_pub = node.publisher::<TFMessage>("/tf_static", qos::latched())?;
    if mount.frame != "base_link" {
        if let Err(e) = tf_static_pub.publish(mount.tf_static(node.clock().stamp())) {
            return Err(format!("publishing /tf_static failed: {e:?}").into());
        }
    }
    let marker_pub = node.publisher::<MarkerArray>("sim/obstacles", qos::latched())?;
    let truth_sub = node.subscription::<OdometryMsg>("auv/ground_truth", qos::sensor_data())?;
    let spawn_sub = node.subscription::<PointStamped>("sim/spawn_obstacle", qos::reliable(10))?;
    let rows_max = truth_world.world().grid.len() + scenario.dynamic_obstacles.len();
    let changes_sub = node.subscription_limited::<PointCloud2>(
        "sim/world_changes",
        qos::latched(),
        limits::cloud(rows_max),
    )?;
    let mut truths = Box::pin(truth_sub.async_stream());
    let mut spawns = Box::pin(spawn_sub.async_stream());
    let mut changes = Box::pin(changes_sub.async_stream());
    // False until auv_sim's world changes came (or the wait ran out): the
    // schedule does not run before.
    let mut schedule_on = false;
    let mut first_truth: Option<Instant> = None;

    let latch = ErrorLatch::new(log.clone());
    let publish_markers = |w: &TrueWorld, stamp: Time| {
        if let Err(e) = marker_pub.publish(convert::obstacle_markers(w.world(), stamp)) {
            latch.report(
                "publish_markers",
                format!("publishing /sim/obstacles failed: {e:?}"),
            );
        }
    };
    publish_markers(&truth_world, Time::default());
    log.info(format!(
        "{}: scenario {} ({}), {} true obstacle cells, sonar {rate} Hz, range {} m, seed {seed}",
        node.fully_qualified_name(),
        scenario.site.name,
        path.display(),
        truth_world.world().obstacle_count(),
        scenario.sonar.range_m,
    ));

    let use_sim_time = node.clock().is_sim();
    let mut origin: Option<f64> = use_sim_time.then_some(0.0);
    let mut last_stamp = Time::default();
    let why = loop {
        tokio::select! {
            why = node.shutdown().wait() => break why,
            Some(m) = truths.next() => {
                let m = match m {
                    Ok((m, _)) => m,
                    Err(e) => { latch.report(&limits::read_key("truth", &e), format!("reading /auv/ground_truth: {}", limits::read_reason(&e))); continue; }
                };
                let state = match convert::truth(&m) {
                    Ok(s) => { latch.clear("truth"); s }
                    Err(e) => { latch.report("truth", e); continue; }
                };
                let stamp_s = m.header.stamp.as_secs_f64();
                let t = stamp_s - *origin.get_or_insert(stamp_s);
                last_stamp = m.header.stamp;
                let waited = first_truth.get_or_insert_with(Instant::now).elapsed();
                if !schedule_on && waited >= CHANGES_WAIT {
                    log.warn(format!("no sim/world_changes from auv_sim within {CHANGES_WAIT:?}: the dynamic obstacles are released by this node's own schedule from its start"));
                    schedule_on = true;
                }
                let released = if schedule_on { truth_world.poll(t, &state.position) } else { Vec::new() };
                if !released.is_empty() {
                    log.info(format!("t={t:.2}s: dynamic obstacle appeared ({} cells)", released.len()));
                    publish_markers(&truth_world, last_stamp);
                }
                if scan_every.due(t) {
                    let d = sonar.scan(truth_world.world(), &state);
                    if let Err(e) = cloud_pub.publish(convert::detections(&d, m.header.stamp, &mount)) {
                        latch.report("publish_cloud", format!("publishing /sonar/detections failed: {e:?}"));
                    }
                }
            }
            Some(m) = spawns.next() => match m {
                Ok((m, _)) => {
                    let p = hgq_core::Point::new(m.point.x, m.point.y, m.point.z);
                    match truth_world.spawn_in(&m.header.frame_id, &p, node.param_f64("spawn_radius_m")?) {
                        Ok(cells) => {
                            log.info(format!("spawned obstacle at ({:.2}, {:.2}, {:.2}): {} new cell(s)", p.x, p.y, p.z, cells.len()));
                            publish_markers(&truth_world, last_stamp);
                        }
                        Err(e) => log.error(format!("refusing spawn: {e}")),
                    }
                }
                Err(e) => { latch.report(&limits::read_key("spawn", &e), format!("reading /sim/spawn_obstacle: {}", limits::read_reason(&e))); }
            },
            Some(m) = changes.next() => match m {
                Ok((m, _)) => {
                    match world_changes(&m, &truth_world, rows_max) {
                        Ok(c) => {
                            latch.clear("world_changes");
                            schedule_on = true;
                            let taken = truth_world.take_changes(&c);
                            if taken.released + taken.spawned > 0 {
                                log.info(format!(
                                    "{} released dynamic obstacle(s) and {} spawned cell(s) taken from auv_sim on sim/world_changes: in the world already, not released again",
                                    taken.released, taken.spawned
                                ));
                                publish_markers(&truth_world, last_stamp);
                            }
                        }
                        Err(e) => { latch.report("world_changes", format!("sim/world_changes refused: {e}")); }
                    }
                }
                Err(e) => { latch.report(&limits::read_key("world_changes", &e), format!("reading sim/world_changes: {}", limits::read_reason(&e))); }
            },
        }
    };
    log.info(format!(
        "{why}: stopping ({} true obstacle cells, {} dynamic pending)",
        truth_world.world().obstacle_count(),
        truth_world.pending()
    ));
    drop((cloud_pub, marker_pub, tf_static_pub));
    drop(truths);
    drop(spawns);
    drop(changes);
    drop((truth_sub, spawn_sub, changes_sub));
    node.close().await;
    Ok(())
}

/// auv_sim's `sim/world_changes` as this node's scenario reads it: frame map
/// (or odom, map in the simulation), at most `rows_max` rows, each a cell of
/// the map and a dynamic obstacle of this scenario at its cell, or a spawn.
fn world_changes(m: &PointCloud2, w: &TrueWorld, rows_max: usize) -> Result<WorldChanges, String> {
    hgq_sim::live::spawn_frame(&m.header.frame_id).map_err(|e| e.to_string())?;
    hgq_node::convert::check_points(m, rows_max).map_err(|e| e.to_string())?;
    let rows = m.decode(&FIELDS).map_err(|e| e.to_string())?;
    WorldChanges::from_rows(&rows, &w.world().grid, |i| w.dynamic_cells(i))
        .map_err(|e| e.to_string())
}

#[tokio::main]
async fn main() {
    if let Err(e) = run().await {
        eprintln!("obstacle_sensor: {e}");
        std::process::exit(1);
    }
}
