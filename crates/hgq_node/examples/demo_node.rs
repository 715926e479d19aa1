//! Integration demo for hgq_node (used by tests/python/test_node_plumbing.py).
//!
//! Declares the double parameter `value` (default 1.5) and publishes
//! `std_msgs/msg/String` "value=<value>" on the relative, remappable topic
//! `demo_out` at 10 Hz, latched (reliable, transient local, depth 1).
//! Publishes /diagnostics at 5 Hz with status "<node>: demo" carrying the keys
//! `value`, `now` (node clock, seconds; follows /clock with use_sim_time) and
//! `sim_time`. Exits with status 0 on SIGINT/SIGTERM.
//!
//! ```text
//! launch_scripts/isolated.sh cargo run -p hgq_node --example demo_node -- \
//!     --ros-args -r __ns:=/demo -r demo_out:=/renamed -p value:=2.0
//! ```

use std::time::Duration;

use hgq_node::{qos, DiagLevel, Diagnostics, ErrorLatch, HgqNode};
use serde::{Deserialize, Serialize};

/// Mirror of std_msgs/msg/String.
#[derive(Debug, Clone, Serialize, Deserialize)]
struct StringMsg {
    data: String,
}

impl hgq_msgs::RosType for StringMsg {
    const PACKAGE: &'static str = "std_msgs";
    const NAME: &'static str = "String";
}

async fn run() -> Result<(), hgq_node::NodeError> {
    let node = HgqNode::builder("demo_node")
        .declare("value", 1.5, "Number echoed in every message [1]")
        .declare("rate_hz", 10.0, "Publish rate [Hz]")
        .build()?;
    let log = node.logger().clone();
    let publisher = node.publisher::<StringMsg>("demo_out", qos::latched())?;
    let diagnostics = Diagnostics::new(&node)?;
    let mut diag_tick = tokio::time::interval(Duration::from_millis(200));
    log.info(format!(
        "{} publishing on {} (domain {}); user args {:?}",
        node.fully_qualified_name(),
        node.resolve_topic("demo_out")?,
        node.ros_env().domain_id,
        &node.user_args()[1..],
    ));

    let latch = ErrorLatch::new(log.clone());
    let mut params = node.params();
    let period = |hz: f64| Duration::from_secs_f64(1.0 / hz.clamp(0.1, 1000.0));
    let mut tick = tokio::time::interval(period(node.param_f64("rate_hz")?));
    let why = loop {
        tokio::select! {
            why = node.shutdown().wait() => break why,
            r = params.changed() => {
                if r.is_err() { break "parameter channel closed"; }
                let p = params.borrow_and_update().clone();
                log.info(format!("parameters changed (version {}): value={:?}", p.version, p.f64("value")));
                if let Ok(hz) = p.f64("rate_hz") {
                    tick = tokio::time::interval(period(hz));
                }
            }
            _ = diag_tick.tick() => {
                let values = [
                    ("value", format!("{}", node.param_f64("value")?)),
                    ("now", format!("{:.3}", node.clock().now_secs())),
                    ("sim_time", format!("{}", node.clock().is_sim())),
                ];
                let mut status = vec![diagnostics.status(DiagLevel::Ok, "demo", "running", values)];
                status.push(diagnostics.latch_status("input", &latch));
                if let Err(e) = diagnostics.publish(status) {
                    latch.report("diagnostics", e);
                }
            }
            _ = tick.tick() => {
                let value = node.param_f64("value")?;
                let msg = StringMsg { data: format!("value={value}") };
                match publisher.publish(msg) {
                    Ok(()) => { latch.clear("publish"); }
                    Err(e) => { latch.report("publish", format!("publish failed: {e:?}")); }
                }
            }
        }
    };
    log.info(format!("{why}: shutting down"));
    drop(publisher);
    drop(diagnostics);
    node.close().await;
    Ok(())
}

#[tokio::main]
async fn main() {
    if let Err(e) = run().await {
        eprintln!("demo_node: {e}");
        std::process::exit(1);
    }
}
