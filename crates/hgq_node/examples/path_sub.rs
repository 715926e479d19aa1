//! DDS benchmark subscriber (bench/dds_bench.py): the ros2-client counterpart of
//! bench/rclpy_path_sub.py, through hgq_node.
//!
//! Subscribes to nav_msgs/Path on `--topic` (reliable, volatile, keep last
//! `--depth`) and records for every message its sequence number
//! (`header.frame_id`), its receive time (CLOCK_REALTIME, taken when the
//! deserialised message is handed to the application) and receive - stamp.
//! Prints `path_sub: ready` once the subscription exists. Stops when all
//! `--expect` messages arrived, `--idle-s` after the last message, or after
//! `--timeout-s`, and writes `{"received", "seq", "recv_ns", "lat_ns"}` as JSON
//! to `--out`.
//!
//! ```text
//! launch_scripts/isolated.sh cargo run --release -p hgq_node --example path_sub -- \
//!     --topic /bench/path --expect 550 --out /tmp/sub.json
//! ```

use std::collections::HashSet;
use std::io::Write;
use std::time::{Duration, SystemTime, UNIX_EPOCH};

use futures::StreamExt;
use hgq_msgs::nav_msgs::Path;
use hgq_node::{qos, HgqNode, NodeError};

#[derive(Debug, Clone)]
struct Opts {
    topic: String,
    expect: u64,
    depth: usize,
    idle_s: f64,
    timeout_s: f64,
    out: String,
}

const USAGE: &str = "usage: path_sub --expect N --out FILE [--topic T] [--depth N] \
[--idle-s S] [--timeout-s S] [--ros-args ...]";

fn parse_opts(args: &[String]) -> Result<Opts, String> {
    let mut o = Opts {
        topic: "/bench/path".into(),
        expect: 0,
        depth: 10,
        idle_s: 5.0,
        timeout_s: 120.0,
        out: String::new(),
    };
    let mut it = args.iter();
    while let Some(a) = it.next() {
        if a == "-h" || a == "--help" {
            return Err(USAGE.into());
        }
        let v = it
            .next()
            .ok_or_else(|| format!("{a} needs a value\n{USAGE}"))?;
        let bad = |e: &dyn std::fmt::Display| format!("{a} {v}: {e}");
        match a.as_str() {
            "--topic" => o.topic = v.clone(),
            "--expect" => o.expect = v.parse().map_err(|e| bad(&e))?,
            "--depth" => o.depth = v.parse().map_err(|e| bad(&e))?,
            "--idle-s" => o.idle_s = v.parse().map_err(|e| bad(&e))?,
            "--timeout-s" => o.timeout_s = v.parse().map_err(|e| bad(&e))?,
            "--out" => o.out = v.clone(),
            _ => return Err(format!("unknown argument {a}\n{USAGE}")),
        }
    }
    if o.expect == 0 || o.out.is_empty() {
        return Err(USAGE.into());
    }
    Ok(o)
}

fn wall_ns() -> i64 {
    SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .unwrap_or_default()
        .as_nanos() as i64
}

fn json_array<T: std::fmt::Display>(v: &[T]) -> String {
    let items: Vec<String> = v.iter().map(|x| x.to_string()).collect();
    format!("[{}]", items.join(","))
}

async fn run(o: Opts) -> Result<(), NodeError> {
    let node = HgqNode::builder("path_sub").build()?;
    // The benchmark's paths are at most hgq_node::limits::MAX_PATH_POSES long.
    let sub = node.subscription_limited::<Path>(
        &o.topic,
        qos::reliable(o.depth),
        hgq_node::limits::path(hgq_node::limits::MAX_PATH_POSES),
    )?;
    println!("path_sub: ready on {}", node.resolve_topic(&o.topic)?);
    let _ = std::io::stdout().flush();

    let (mut seqs, mut recv, mut lat) = (Vec::new(), Vec::new(), Vec::new());
    let mut unique = HashSet::new();
    let mut bad = 0u64;
    let overall = tokio::time::sleep(Duration::from_secs_f64(o.timeout_s));
    tokio::pin!(overall);
    {
        let mut stream = std::pin::pin!(sub.async_stream());
        loop {
            let idle = Duration::from_secs_f64(if seqs.is_empty() {
                o.timeout_s
            } else {
                o.idle_s
            });
            tokio::select! {
                _ = node.shutdown().wait() => break,
                _ = &mut overall => break,
                _ = tokio::time::sleep(idle) => break,
                m = stream.next() => {
                    let now = wall_ns();
                    match m {
                        Some(Ok((msg, _))) => {
                            let Ok(seq) = msg.header.frame_id.parse::<u64>() else {
                                bad += 1;
                                continue;
                            };
                            seqs.push(seq);
                            recv.push(now);
                            lat.push(now - msg.header.stamp.as_nanos());
                            unique.insert(seq);
                            if unique.len() as u64 >= o.expect {
                                break;
                            }
                        }
                        Some(Err(e)) => {
                            bad += 1;
                            node.logger().warn(format!("path_sub: read error {e:?}"));
                        }
                        None => break,
                    }
                }
            }
        }
    }
    let json = format!(
        "{{\"received\":{},\"unique\":{},\"bad\":{},\"seq\":{},\"recv_ns\":{},\"lat_ns\":{}}}\n",
        seqs.len(),
        unique.len(),
        bad,
        json_array(&seqs),
        json_array(&recv),
        json_array(&lat),
    );
    if let Err(e) = std::fs::write(&o.out, json) {
        eprintln!("path_sub: cannot write {}: {e}", o.out);
        std::process::exit(1);
    }
    println!(
        "path_sub: done received={} unique={}",
        seqs.len(),
        unique.len()
    );
    drop(sub);
    node.close().await;
    Ok(())
}

#[tokio::main]
async fn main() {
    let argv: Vec<String> = std::env::args().collect();
    let user: Vec<String> = match hgq_node::parse_args(argv) {
        Ok((_, user)) => user.into_iter().skip(1).collect(),
        Err(e) => {
            eprintln!("path_sub: {e}");
            std::process::exit(2);
        }
    };
    let opts = match parse_opts(&user) {
        Ok(o) => o,
        Err(e) => {
            eprintln!("path_sub: {e}");
            std::process::exit(2);
        }
    };
    if let Err(e) = run(opts).await {
        eprintln!("path_sub: {e}");
        std::process::exit(1);
    }
}
