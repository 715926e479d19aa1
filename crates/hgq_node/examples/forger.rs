//! A hostile participant for the secure-mode test (tests/python/test_secure.py):
//! publishes a forged goal on `goal_pose`, forged obstacles on `hgq/obstacles`
//! and a forged block route on `hgq/block_route`, with the QoS the planners
//! use, every `--period` seconds, until SIGINT/SIGTERM or `--duration`.
//!
//! It is an ordinary hgq_node participant: without `ROS_SECURITY_*` it is
//! unauthenticated; built with `--features secure` and given a keystore of
//! another CA it presents a certificate the suite does not trust. Run it as
//! `-r __node:=block_planner` so the trust gate's name check would take its
//! route and obstacles: only DDS Security keeps them out.
//!
//! ```text
//! launch_scripts/isolated.sh target/release/examples/forger --goal 1.5,8.5 \
//!     --obstacle 6.5,5.5 --route "2.5,2.5;7.5,2.5;7.5,7.5" --ros-args -r __node:=block_planner
//! ```
//!
//! Once a second it prints `forger: sent=N goal_pose_readers=A obstacles_readers=B
//! route_readers=C`, the readers of each topic it has discovered in the ROS graph.

use std::time::{Duration, Instant};

use hgq_core::obstacle::ObstacleEstimate;
use hgq_core::world::Point;
use hgq_msgs::geometry_msgs::{Point as PointMsg, Pose, PoseStamped, Quaternion};
use hgq_msgs::nav_msgs::Path;
use hgq_msgs::sensor_msgs::PointCloud2;
use hgq_msgs::std_msgs::Header;
use hgq_node::{convert, qos, HgqNode, NodeError};

#[derive(Debug, Default)]
struct Opts {
    goal: Option<(f64, f64)>,
    obstacles: Vec<(f64, f64)>,
    route: Vec<(f64, f64)>,
    period_s: f64,
    duration_s: Option<f64>,
}

fn pair(s: &str) -> Result<(f64, f64), String> {
    let (x, y) = s
        .split_once(',')
        .ok_or_else(|| format!("{s:?} is not x,y"))?;
    let p = |v: &str| {
        v.trim()
            .parse::<f64>()
            .map_err(|_| format!("{v:?} is not a number"))
    };
    Ok((p(x)?, p(y)?))
}

fn parse_opts(args: &[String]) -> Result<Opts, String> {
    let mut o = Opts {
        period_s: 0.5,
        ..Opts::default()
    };
    let mut it = args.iter();
    while let Some(a) = it.next() {
        let mut value = || it.next().ok_or_else(|| format!("{a} needs a value"));
        match a.as_str() {
            "--goal" => o.goal = Some(pair(value()?)?),
            "--obstacle" => o.obstacles.push(pair(value()?)?),
            "--route" => {
                o.route = value()?
                    .split(';')
                    .map(pair)
                    .collect::<Result<Vec<_>, _>>()?
            }
            "--period" => {
                o.period_s = value()?
                    .parse()
                    .ok()
                    .filter(|p: &f64| *p > 0.0)
                    .ok_or("--period wants seconds > 0")?
            }
            "--duration" => {
                o.duration_s = Some(
                    value()?
                        .parse()
                        .ok()
                        .filter(|d: &f64| *d > 0.0)
                        .ok_or("--duration wants seconds > 0")?,
                )
            }
            other => return Err(format!("unknown argument {other:?}")),
        }
    }
    if o.goal.is_none() && o.obstacles.is_empty() && o.route.is_empty() {
        return Err("nothing to forge: give --goal, --obstacle or --route".into());
    }
    Ok(o)
}

fn pose(frame: &str, x: f64, y: f64) -> PoseStamped {
    PoseStamped {
        header: Header::new(frame, Default::default()),
        pose: Pose {
            position: PointMsg { x, y, z: 0.0 },
            orientation: Quaternion::from_yaw(0.0),
        },
    }
}

async fn run(o: Opts) -> Result<(), NodeError> {
    let node = HgqNode::builder("forger").build()?;
    let log = node.logger().clone();
    // Only the writers it needs (an enclave may publish only its permitted topics).
    let goal_pub = match o.goal {
        Some(_) => Some(node.publisher::<PoseStamped>("goal_pose", qos::reliable(10))?),
        None => None,
    };
    let obs_pub = match o.obstacles.is_empty() {
        false => Some(node.publisher::<PointCloud2>("hgq/obstacles", qos::latched())?),
        true => None,
    };
    let route_pub = match o.route.is_empty() {
        false => Some(node.publisher::<Path>("hgq/block_route", qos::latched())?),
        true => None,
    };
    let topics = [
        node.resolve_topic("goal_pose")?,
        node.resolve_topic("hgq/obstacles")?,
        node.resolve_topic("hgq/block_route")?,
    ];
    log.info(format!(
        "forger {}: goal {:?}, obstacles {:?}, route {:?}",
        node.fully_qualified_name(),
        o.goal,
        o.obstacles,
        o.route
    ));
    let start = Instant::now();
    let mut tick = tokio::time::interval(Duration::from_secs_f64(o.period_s));
    let mut sent = 0u64;
    let mut last_report = Instant::now() - Duration::from_secs(2);
    loop {
        tokio::select! {
            _ = node.shutdown().wait() => break,
            _ = tick.tick() => {}
        }
        if o.duration_s
            .is_some_and(|d| start.elapsed().as_secs_f64() > d)
        {
            break;
        }
        let header = Header::new("map", node.clock().stamp());
        if let (Some((x, y)), Some(p)) = (o.goal, &goal_pub) {
            let mut g = pose("map", x, y);
            g.header = header.clone();
            let _ = p.publish(g);
        }
        if let Some(p) = &obs_pub {
            let obs: Vec<ObstacleEstimate> = o
                .obstacles
                .iter()
                .map(|&(x, y)| ObstacleEstimate {
                    mean: Point::new(x, y, 0.0),
                    var: 0.0025,
                    hits: 5,
                })
                .collect();
            let _ = p.publish(convert::obstacles_to_cloud(header.clone(), &obs));
        }
        if let Some(p) = &route_pub {
            let pts: Vec<Point> = o
                .route
                .iter()
                .map(|&(x, y)| Point::new(x, y, 0.0))
                .collect();
            let _ = p.publish(convert::path_to_msg(header.clone(), &pts));
        }
        sent += 1;
        if last_report.elapsed() >= Duration::from_secs(1) {
            last_report = Instant::now();
            let counts: Vec<usize> = topics
                .iter()
                .map(|t| {
                    node.with_ros2_node(|n| n.subscription_count(t))
                        .unwrap_or(0)
                })
                .collect();
            println!(
                "forger: sent={sent} goal_pose_readers={} obstacles_readers={} route_readers={}",
                counts[0], counts[1], counts[2]
            );
        }
    }
    drop((goal_pub, obs_pub, route_pub));
    node.close().await;
    Ok(())
}

#[tokio::main]
async fn main() {
    let argv: Vec<String> = std::env::args().collect();
    let user: Vec<String> = match hgq_node::parse_args(argv) {
        Ok((_, user)) => user.into_iter().skip(1).collect(),
        Err(e) => {
            eprintln!("forger: {e}");
            std::process::exit(2);
        }
    };
    let opts = match parse_opts(&user) {
        Ok(o) => o,
        Err(e) => {
            eprintln!("forger: {e}");
            std::process::exit(2);
        }
    };
    if let Err(e) = run(opts).await {
        eprintln!("forger: {e}");
        std::process::exit(1);
    }
}
