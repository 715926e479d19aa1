//! `auv_sim`: the simulated AUV as a ROS 2 node (wiring: topics <-> hgq_sim).
//!
//! Steps [`hgq_sim::Auv`] at `rate_hz` (sim time) under the body-frame command on
//! `/auv/cmd_vel`, running `real_time_factor` times faster than wall time, and is
//! the clock of the simulation: sim time starts at 0 and goes out on `/clock`.
//!
//! | topic | type | QoS | |
//! |---|---|---|---|
//! | `/auv/cmd_vel` (in) | geometry_msgs/Twist | read best effort, depth 1 (newest wins) | zeroed after `cmd_timeout_s` |
//! | `/sim/spawn_obstacle` (in) | geometry_msgs/PointStamped | reliable | added to the true world |
//! | `/auv/odom` | nav_msgs/Odometry | reliable, 5 | noisy, odom -> base_link |
//! | `/auv/ground_truth` | nav_msgs/Odometry | best effort, 5 | truth, map -> base_link |
//! | `/tf` | tf2_msgs/TFMessage | reliable | map -> odom (identity), odom -> base_link |
//! | `/clock` | rosgraph_msgs/Clock | best effort, 1 | when `publish_clock` |
//! | `sim/world_changes` | sensor_msgs/PointCloud2 (map; x y z index) | reliable, transient local | the dynamic obstacles released and the cells spawned so far ([`hgq_sim::world_changes`]): a restarted obstacle_sensor starts from them |
//! | `/diagnostics` | diagnostic_msgs/DiagnosticArray | reliable | status `auv_sim`: `collisions`, `min_clearance_m`, `cmd_timeouts` and `max_cmd_gap_s` (silences of `/auv/cmd_vel`) |
//!
//! Stamps are sim time when `publish_clock` is true; otherwise the node's clock at
//! start plus sim time. Collisions are checked every step against the scenario's true
//! world: the dynamic obstacles are released by the same schedule obstacle_sensor
//! polls, and spawned obstacles are added with the same `spawn_radius_m`.
//! Non-finite commands are ignored (logged once). Exits 0 on SIGINT/SIGTERM, 1 on a
//! bad parameter or scenario.

mod convert;

use std::pin::pin;
use std::time::{Duration, Instant};

use futures::StreamExt;
use hgq_msgs::builtin_interfaces::Time;
use hgq_msgs::diagnostic_msgs::DiagnosticArray;
use hgq_msgs::geometry_msgs::{PointStamped, Twist as TwistMsg};
use hgq_msgs::nav_msgs::Odometry as OdometryMsg;
use hgq_msgs::rosgraph_msgs::Clock;
use hgq_msgs::sensor_msgs::PointCloud2;
use hgq_msgs::tf2_msgs::TFMessage;
use hgq_node::{limits, qos, ErrorLatch, HgqNode};
use hgq_sim::{ClockFollower, CollisionMonitor, CommandHold, Every, Pacer, Scenario, TrueWorld};
use tokio::time::{interval, Interval, MissedTickBehavior};

type BoxError = Box<dyn std::error::Error>;

const DEFAULT_SCENARIO: &str = "launch_scripts/scenarios/paper_2d.yaml";

/// Wakes about once per step (at least every 1 ms); the [`Pacer`] decides how many
/// steps each wake-up takes, so timer overhead does not slow sim time down.
fn step_interval(dt: f64, rtf: f64) -> Interval {
    let mut i = interval(Duration::from_secs_f64((dt / rtf).max(1e-3)));
    i.set_missed_tick_behavior(MissedTickBehavior::Skip);
    i
}

/// Most steps one wake-up takes before sim time is allowed to fall behind.
const MAX_CATCH_UP_STEPS: usize = 50;

fn positive(name: &str, v: f64) -> Result<f64, BoxError> {
    if v.is_finite() && v > 0.0 {
        Ok(v)
    } else {
        Err(format!("parameter {name} must be > 0, got {v}").into())
    }
}

async fn run() -> Result<(), BoxError> {
    let node = HgqNode::builder("auv_sim")
        .declare(
            "scenario",
            DEFAULT_SCENARIO,
            "Scenario file; absolute, or relative to the working directory, $HGQ_ROOT or the repository",
        )
        .declare_range("seed", 1i64, 0.0, 9.0e18, "Seed of the vehicle's process and odometry noise (>= 0)")
        .declare_range("rate_hz", 50.0, 1.0, 10000.0, "Simulation step rate, sim time [Hz] (read at start)")
        .declare_range(
            "real_time_factor",
            1.0,
            0.01,
            1000.0,
            "Sim seconds per wall second [1]; 5 runs five times faster than real time",
        )
        .declare_range(
            "cmd_timeout_s",
            0.5,
            -1.0,
            3600.0,
            "The command is zeroed when /auv/cmd_vel is silent this long, sim time [s]; <= 0: never",
        )
        .declare("publish_clock", true, "Publish sim time on /clock (stamps are sim time from 0); false under use_sim_time: follow the /clock another auv_sim publishes (several vehicles, one clock)")
        .declare_range("odom_rate_hz", 20.0, 1.0, 1000.0, "Rate of /auv/odom, /auv/ground_truth and /tf, sim time [Hz] (read at start)")
        .declare_range(
            "start_delay_s",
            0.0,
            0.0,
            60.0,
            "Wall seconds before the simulation starts: no /clock, odometry or /tf until then, so a recorder matches every node's writers first (sim.sh --record: 2) [s] (read at start)",
        )
        .declare_range(
            "spawn_radius_m",
            0.5,
            0.0,
            100.0,
            "Radius of an obstacle requested on /sim/spawn_obstacle [m]; same as obstacle_sensor's",
        )
        .build()?;
    let log = node.logger().clone();

    let path = hgq_node::paths::resolve_data_path(&node.param_str("scenario")?);
    let scenario =
        Scenario::load(&path).map_err(|e| format!("scenario {}: {e}", path.display()))?;
    let seed = node.param_i64("seed")?;
    let seed =
        u64::try_from(seed).map_err(|_| format!("parameter seed must be >= 0, got {seed}"))?;
    let rate_hz = positive("rate_hz", node.param_f64("rate_hz")?)?;
    let odom_hz = positive("odom_rate_hz", node.param_f64("odom_rate_hz")?)?;
    let rtf = positive("real_time_factor", node.param_f64("real_time_factor")?)?;
    let publish_clock = node.param_bool("publish_clock")?;
    let dt = 1.0 / rate_hz;

    let mut auv = scenario.auv(seed);
    let mut truth_world = TrueWorld::new(&scenario);
    let mut monitor = CollisionMonitor::new(scenario.vehicle.radius_m);
    monitor.update(truth_world.world(), &auv.truth().position);
    let mut hold = CommandHold::new(node.param_f64("cmd_timeout_s")?);
    let mut odom_every = Every::hz(odom_hz);
    // No clock of its own under use_sim_time: follow the one on /clock.
    let follow_clock = !publish_clock && node.clock().is_sim();
    let origin_ns = if publish_clock || follow_clock {
        0
    } else {
        node.clock().now().to_nanos()
    };
    let mut follower = ClockFollower::new(MAX_CATCH_UP_STEPS);
    let offset_ns = std::cell::Cell::new(0i64);
    let stamp = |t: f64| Time::from_nanos(origin_ns + offset_ns.get() + (t * 1e9).round() as i64);

    // Reliable, as ROS drivers publish odometry: it serves reliable readers (rclpy's
    // and RViz's default) and best-effort ones alike.
    let odom_pub = node.publisher::<OdometryMsg>("auv/odom", qos::reliable(5))?;
    // Reliable like /auv/odom: serves reliable (rclpy default) and best-effort readers.
    let truth_pub = node.publisher::<OdometryMsg>("auv/ground_truth", qos::reliable(5))?;
    let tf_pub = node.publisher::<TFMessage>("/tf", qos::reliable(100))?;
    let clock_pub = if publish_clock {
        Some(node.publisher::<Clock>("/clock", qos::clock())?)
    } else {
        None
    };
    let diag_pub = node.publisher::<DiagnosticArray>("/diagnostics", qos::diagnostics())?;
    // What the true world gained since t = 0, latched: a restarted
    // obstacle_sensor takes it in instead of starting its schedule again.
    let changes_pub = node.publisher::<PointCloud2>("sim/world_changes", qos::latched())?;
    let mut changes_sent: Option<u64> = None;
    // Best effort, newest wins, as a thruster driver wants its set-points: a
    // reliable reader withholds every newer command until a lost one is repaired,
    // which under 30 % datagram loss left the vehicle without a command for more
    // than cmd_timeout_s 30 times in a paper_2d mission (longest 1.5 s). It
    // matches path_selector's reliable writer (and any other).
    let cmd_sub = node.subscription::<TwistMsg>("auv/cmd_vel", qos::best_effort(1))?;
    let spawn_sub = node.subscription::<PointStamped>("sim/spawn_obstacle", qos::reliable(10))?;
    let mut cmds = Box::pin(cmd_sub.async_stream());
    let mut spawns = Box::pin(spawn_sub.async_stream());

    log.info(format!(
        "{}: scenario {} ({}), seed {seed}, {rate_hz} Hz x{rtf}, odometry {odom_hz} Hz, clock {}",
        node.fully_qualified_name(),
        scenario.site.name,
        path.display(),
        if publish_clock {
            "on /clock from 0"
        } else if follow_clock {
            "following /clock"
        } else {
            "not published"
        },
    ));

    let latch = ErrorLatch::new(log.clone());
    let mut params = node.params();
    let wall0 = Instant::now();
    let wall = || wall0.elapsed().as_secs_f64();
    let mut pacer = Pacer::new(rtf, wall(), auv.time(), MAX_CATCH_UP_STEPS);
    let mut step = step_interval(dt, rtf);
    let mut diag_tick = interval(Duration::from_secs(1));
    let start_delay = node.param_f64("start_delay_s")?.max(0.0);
    let mut started = start_delay == 0.0;
    let mut held = pin!(tokio::time::sleep(Duration::from_secs_f64(start_delay)));
    if !started {
        log.info(format!(
            "holding the simulation for {start_delay} s (start_delay_s): no /clock or odometry until then"
        ));
    }
    let mut spawned = 0u64;
    let publish_diag =
        |monitor: &CollisionMonitor, hold: &CommandHold, t: f64, pending, spawned| {
            let msg = convert::diagnostics(
                node.fully_qualified_name(),
                monitor,
                t,
                pending,
                spawned,
                hold,
                stamp(t),
            );
            if let Err(e) = diag_pub.publish(msg) {
                latch.report(
                    "publish_diagnostics",
                    format!("publishing /diagnostics failed: {e:?}"),
                );
            }
        };

    let why = loop {
        tokio::select! {
            why = node.shutdown().wait() => break why,
            r = params.changed() => {
                if r.is_err() { break "parameter channel closed"; }
                let p = params.borrow_and_update().clone();
                match p.f64("real_time_factor") {
                    Ok(v) if v.is_finite() && v > 0.0 => {
                        if v != pacer.rtf() {
                            pacer.set_rtf(v, wall(), auv.time());
                            step = step_interval(dt, v);
                            log.info(format!("real_time_factor {v}"));
                        }
                    }
                    Ok(v) => log.error(format!("real_time_factor must be > 0, got {v}; keeping {}", pacer.rtf())),
                    Err(e) => log.error(e),
                }
                if let Ok(v) = p.f64("cmd_timeout_s") { hold.set_timeout(v); }
            }
            Some(m) = cmds.next() => match m {
                Ok((m, _)) => {
                    if hold.set(convert::command(&m), auv.time()) {
                        latch.clear("cmd_vel");
                    } else {
                        latch.report("cmd_vel", format!("ignoring /auv/cmd_vel with a non-finite component: {m:?}"));
                    }
                }
                Err(e) => { latch.report(&limits::read_key("cmd_vel", &e), format!("reading /auv/cmd_vel: {}", limits::read_reason(&e))); }
            },
            Some(m) = spawns.next() => match m {
                Ok((m, _)) => {
                    let p = hgq_core::Point::new(m.point.x, m.point.y, m.point.z);
                    match truth_world.spawn_in(&m.header.frame_id, &p, node.param_f64("spawn_radius_m")?) {
                        Ok(cells) => {
                            spawned += 1;
                            log.info(format!("spawned obstacle at ({:.2}, {:.2}, {:.2}): {} new cell(s)", p.x, p.y, p.z, cells.len()));
                        }
                        Err(e) => log.error(format!("refusing spawn: {e}")),
                    }
                }
                Err(e) => { latch.report(&limits::read_key("spawn", &e), format!("reading /sim/spawn_obstacle: {}", limits::read_reason(&e))); }
            },
            _ = diag_tick.tick() => {
                publish_diag(&monitor, &hold, auv.time(), truth_world.pending(), spawned);
            }
            _ = &mut held, if !started => {
                started = true;
                pacer = Pacer::new(pacer.rtf(), wall(), auv.time(), MAX_CATCH_UP_STEPS);
                log.info("start_delay_s over: simulating");
            }
            _ = step.tick(), if started => {
              let n = if follow_clock {
                  let n = follower.steps(node.clock().now_secs(), auv.time(), dt);
                  offset_ns.set((follower.offset_s() * 1e9).round() as i64);
                  n
              } else {
                  pacer.steps(wall(), auv.time(), dt)
              };
              for _ in 0..n {
                let cmd = hold.current(auv.time());
                auv.step(&cmd, dt);
                let t = auv.time();
                let truth = auv.truth();
                let released = truth_world.poll(t, &truth.position);
                if !released.is_empty() {
                    log.info(format!("t={t:.2}s: dynamic obstacle appeared ({} cells)", released.len()));
                }
                if monitor.update(truth_world.world(), &truth.position) {
                    log.error(format!(
                        "t={t:.2}s: COLLISION #{} at ({:.2}, {:.2}, {:.2})",
                        monitor.collisions(), truth.position.x, truth.position.y, truth.position.z
                    ));
                    publish_diag(&monitor, &hold, t, truth_world.pending(), spawned);
                }
                if odom_every.due(t) {
                    let odom = auv.odometry();
                    let s = stamp(t);
                    let r1 = odom_pub.publish(convert::odometry(&odom, s)).map_err(|e| format!("{e:?}"));
                    let r2 = truth_pub.publish(convert::ground_truth(&truth, s)).map_err(|e| format!("{e:?}"));
                    let r3 = tf_pub.publish(convert::tf(&odom, s)).map_err(|e| format!("{e:?}"));
                    if let Err(e) = r1.and(r2).and(r3) {
                        latch.report("publish_odom", format!("publishing odometry failed: {e}"));
                    }
                }
              }
              if changes_sent != Some(truth_world.version()) {
                  match changes_pub.publish(convert::world_changes(&truth_world, stamp(auv.time()))) {
                      Ok(()) => changes_sent = Some(truth_world.version()),
                      Err(e) => { latch.report("publish_world_changes", format!("publishing sim/world_changes failed: {e:?}")); }
                  }
              }
              if let (Some(c), true) = (&clock_pub, n > 0) {
                  if let Err(e) = c.publish(Clock { clock: stamp(auv.time()) }) {
                      latch.report("publish_clock", format!("publishing /clock failed: {e:?}"));
                  }
              }
            }
        }
    };
    log.info(format!(
        "{why}: stopping at sim time {:.2}s ({} collision(s), min clearance {:.2} m; /auv/cmd_vel silent past the timeout {} time(s), longest {:.2} s)",
        auv.time(),
        monitor.collisions(),
        monitor.min_clearance(),
        hold.timeouts(),
        hold.max_gap_s()
    ));
    drop((
        odom_pub,
        truth_pub,
        tf_pub,
        clock_pub,
        diag_pub,
        changes_pub,
    ));
    drop(cmds);
    drop(spawns);
    drop((cmd_sub, spawn_sub));
    node.close().await;
    Ok(())
}

#[tokio::main]
async fn main() {
    if let Err(e) = run().await {
        eprintln!("auv_sim: {e}");
        std::process::exit(1);
    }
}
