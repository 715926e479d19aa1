//! DDS benchmark publisher (bench/dds_bench.py): nav_msgs/Path through hgq_node,
//! i.e. the same ros2-client / RustDDS stack every hgq node uses.
//!
//! Publishes `--warmup + --count` paths of `--poses` poses on `--topic`
//! (reliable, volatile, keep last `--depth`). Message `i` carries
//! `header.frame_id = "i"` and `header.stamp` = CLOCK_REALTIME taken right
//! before `publish` (serialisation and sending are part of the latency).
//! With `--flood` it publishes back to back, as fast as the reliable writer
//! admits (a full send window is retried); otherwise at `--rate` Hz.
//!
//! It starts sending once a subscription has matched (and `--settle-s` more),
//! prints one line `path_pub: done sent=N seconds=S would_block=K` and then
//! stays up (so the reliable writer can repair losses) until SIGINT/SIGTERM or
//! `--linger-s` seconds.
//!
//! ```text
//! launch_scripts/isolated.sh cargo run --release -p hgq_node --example path_pub -- \
//!     --poses 100 --rate 50 --count 500 --topic /bench/path
//! ```

use std::time::{Duration, Instant, SystemTime, UNIX_EPOCH};

use hgq_msgs::builtin_interfaces::Time;
use hgq_msgs::geometry_msgs::{Point, Pose, PoseStamped, Quaternion};
use hgq_msgs::nav_msgs::Path;
use hgq_msgs::std_msgs::Header;
use hgq_node::{qos, HgqNode, NodeError};
use ros2_client::WriteError;

#[derive(Debug, Clone)]
struct Opts {
    poses: usize,
    rate: f64,
    count: u64,
    warmup: u64,
    topic: String,
    depth: usize,
    flood: bool,
    wait_s: f64,
    settle_s: f64,
    linger_s: f64,
}

const USAGE: &str = "usage: path_pub [--poses N] [--rate HZ] [--count N] [--warmup N] \
[--topic T] [--depth N] [--flood] [--wait-s S] [--settle-s S] [--linger-s S] [--ros-args ...]";

fn parse_opts(args: &[String]) -> Result<Opts, String> {
    let mut o = Opts {
        poses: 100,
        rate: 50.0,
        count: 500,
        warmup: 50,
        topic: "/bench/path".into(),
        depth: 10,
        flood: false,
        wait_s: 20.0,
        settle_s: 0.5,
        linger_s: 60.0,
    };
    let mut it = args.iter();
    while let Some(a) = it.next() {
        if a == "--flood" {
            o.flood = true;
            continue;
        }
        if a == "-h" || a == "--help" {
            return Err(USAGE.into());
        }
        let v = it
            .next()
            .ok_or_else(|| format!("{a} needs a value\n{USAGE}"))?;
        let bad = |e: &dyn std::fmt::Display| format!("{a} {v}: {e}");
        match a.as_str() {
            "--poses" => o.poses = v.parse().map_err(|e| bad(&e))?,
            "--rate" => o.rate = v.parse().map_err(|e| bad(&e))?,
            "--count" => o.count = v.parse().map_err(|e| bad(&e))?,
            "--warmup" => o.warmup = v.parse().map_err(|e| bad(&e))?,
            "--topic" => o.topic = v.clone(),
            "--depth" => o.depth = v.parse().map_err(|e| bad(&e))?,
            "--wait-s" => o.wait_s = v.parse().map_err(|e| bad(&e))?,
            "--settle-s" => o.settle_s = v.parse().map_err(|e| bad(&e))?,
            "--linger-s" => o.linger_s = v.parse().map_err(|e| bad(&e))?,
            _ => return Err(format!("unknown argument {a}\n{USAGE}")),
        }
    }
    if !(o.rate > 0.0 && o.rate.is_finite()) {
        return Err(format!("--rate must be positive, got {}", o.rate));
    }
    Ok(o)
}

/// CLOCK_REALTIME as a message stamp (what Python's `time.time_ns()` reads).
fn wall_stamp() -> Time {
    let d = SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .unwrap_or_default();
    Time::from_nanos(d.as_nanos() as i64)
}

/// A path of `n` poses along a gentle curve (values do not matter, size does).
fn make_path(n: usize) -> Path {
    let poses = (0..n)
        .map(|i| {
            let t = i as f64 * 0.1;
            PoseStamped {
                header: Header::new("map", Time::default()),
                pose: Pose {
                    position: Point {
                        x: t,
                        y: (t * 0.3).sin(),
                        z: -1.0,
                    },
                    orientation: Quaternion::from_yaw(t * 0.1),
                },
            }
        })
        .collect();
    Path {
        header: Header::new("0", Time::default()),
        poses,
    }
}

async fn run(o: Opts) -> Result<(), NodeError> {
    let node = HgqNode::builder("path_pub").build()?;
    let log = node.logger().clone();
    let publisher = node.publisher::<Path>(&o.topic, qos::reliable(o.depth))?;
    log.info(format!(
        "path_pub: {} poses on {} ({}), waiting for a subscription",
        o.poses,
        node.resolve_topic(&o.topic)?,
        if o.flood {
            "flood".to_string()
        } else {
            format!("{} Hz", o.rate)
        }
    ));

    // Wait (bounded) for a subscription: first discovered on the topic, then
    // matched to our writer (ros2-client logs an error when asked about the
    // matches of a writer it has no match record for yet), then settle.
    let fq_topic = node.resolve_topic(&o.topic)?;
    let deadline = Instant::now() + Duration::from_secs_f64(o.wait_s);
    let mut discovered = false;
    loop {
        if !discovered {
            discovered = node.with_ros2_node(|n| n.subscription_count(&fq_topic))? > 0;
        }
        if discovered && node.with_ros2_node(|n| publisher.get_subscription_count(n))? > 0 {
            break;
        }
        if Instant::now() > deadline || node.shutdown().requested().is_some() {
            log.error("path_pub: no subscription matched; giving up");
            drop(publisher);
            node.close().await;
            std::process::exit(3);
        }
        tokio::time::sleep(Duration::from_millis(20)).await;
    }
    tokio::time::sleep(Duration::from_secs_f64(o.settle_s)).await;

    let template = make_path(o.poses);
    let total = o.warmup + o.count;
    let mut tick = tokio::time::interval(Duration::from_secs_f64(1.0 / o.rate));
    tick.set_missed_tick_behavior(tokio::time::MissedTickBehavior::Burst);
    let mut would_block = 0u64;
    let mut failed = 0u64;
    let start = Instant::now();
    let mut sent = 0u64;
    'send: for seq in 0..total {
        if node.shutdown().requested().is_some() {
            break;
        }
        if !o.flood {
            tick.tick().await;
        }
        let mut msg = template.clone();
        msg.header.frame_id = seq.to_string();
        loop {
            msg.header.stamp = wall_stamp();
            let r = if o.flood {
                publisher.async_publish(msg).await
            } else {
                publisher.publish(msg)
            };
            match r {
                Ok(()) => break,
                // Send window full for longer than the max blocking time: retry
                // with a fresh stamp (back-pressure, not loss).
                Err(WriteError::WouldBlock { data }) => {
                    would_block += 1;
                    msg = data;
                    if node.shutdown().requested().is_some() {
                        break 'send;
                    }
                }
                Err(e) => {
                    failed += 1;
                    log.warn(format!("path_pub: publish {seq} failed: {e:?}"));
                    break;
                }
            }
        }
        sent += 1;
    }
    let secs = start.elapsed().as_secs_f64();
    // One machine-readable line for the orchestrator.
    println!(
        "path_pub: done sent={sent} seconds={secs:.6} would_block={would_block} failed={failed}"
    );

    tokio::select! {
        _ = node.shutdown().wait() => {}
        _ = tokio::time::sleep(Duration::from_secs_f64(o.linger_s)) => {}
    }
    drop(publisher);
    node.close().await;
    Ok(())
}

#[tokio::main]
async fn main() {
    // Our flags are user arguments; `--ros-args ...` (if any) goes to hgq_node.
    let argv: Vec<String> = std::env::args().collect();
    let user: Vec<String> = match hgq_node::parse_args(argv.clone()) {
        Ok((_, user)) => user.into_iter().skip(1).collect(),
        Err(e) => {
            eprintln!("path_pub: {e}");
            std::process::exit(2);
        }
    };
    let opts = match parse_opts(&user) {
        Ok(o) => o,
        Err(e) => {
            eprintln!("path_pub: {e}");
            std::process::exit(2);
        }
    };
    if let Err(e) = run(opts).await {
        eprintln!("path_pub: {e}");
        std::process::exit(1);
    }
}
