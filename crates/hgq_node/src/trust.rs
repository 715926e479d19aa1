//! Trusting the right publishers (issue 12): the ROS 2 graph read from
//! `ros_discovery_info`, and each sample of an internal topic put through its
//! [`TrustGate`] (the decision: `hgq_core::mission::trust`) with the writer's
//! gid from the sample's `MessageInfo`.
//!
//! The node reads `ros_discovery_info` itself (ros2-client's Node keeps that
//! graph but does not expose the writer gids): a reliable, transient-local
//! reader of depth 64, so every participant's latest announcement arrives,
//! also those sent before this node started, decoded within [`GRAPH_LIMITS`].

use std::time::Instant;

use hgq_core::mission::trust::{Gid, Graph, GraphNode, Offer, Release, TrustGate};
use ros2_client::{MessageInfo, MessageTypeName, ReadResult};
use serde::Deserialize;

use crate::limits::Limits;
use crate::node::{BoundedSubscription, HgqNode, NodeError};
use crate::{limits, qos, ErrorLatch, Logger};

/// How long a sample of a writer no node names yet is held [s of wall time].
pub const HOLD_S: f64 = 10.0;

/// `rmw_dds_common/msg/Gid` (Jazzy: `char[16] data`).
#[derive(Debug, Clone, Copy, Deserialize)]
pub struct GidMsg {
    /// The gid's bytes.
    pub data: Gid,
}

/// `rmw_dds_common/msg/NodeEntitiesInfo`.
#[derive(Debug, Clone, Deserialize)]
pub struct NodeEntitiesInfo {
    /// The node's namespace.
    pub node_namespace: String,
    /// The node's name.
    pub node_name: String,
    /// Its readers.
    pub reader_gid_seq: Vec<GidMsg>,
    /// Its writers.
    pub writer_gid_seq: Vec<GidMsg>,
}

/// `rmw_dds_common/msg/ParticipantEntitiesInfo`: the nodes of one participant.
#[derive(Debug, Clone, Deserialize)]
pub struct ParticipantEntitiesInfo {
    /// The participant.
    pub gid: GidMsg,
    /// Its nodes.
    pub node_entities_info_seq: Vec<NodeEntitiesInfo>,
}

/// The largest announcement taken: 256 KiB (some 16 000 gids), 1024 nodes
/// per participant and gids per node, names of 256 bytes (the message's
/// bound). With `hgq_core::mission::trust::MAX_PARTICIPANTS` (256) the graph
/// stays under 64 MiB whatever is announced.
pub const GRAPH_LIMITS: Limits = Limits {
    max_bytes: 256 << 10,
    max_seq: 1024,
    max_str: limits::FRAME_ID_MAX,
};

/// The subscription to `ros_discovery_info`.
pub fn subscribe_graph(
    node: &HgqNode,
) -> Result<BoundedSubscription<ParticipantEntitiesInfo>, NodeError> {
    node.dds_subscription(
        "ros_discovery_info".to_string(),
        MessageTypeName::new("rmw_dds_common", "ParticipantEntitiesInfo").dds_msg_type(),
        qos::latched_depth(64),
        GRAPH_LIMITS,
    )
}

/// The writer of a sample.
pub fn writer_of(info: &MessageInfo) -> Gid {
    gid_bytes(&info.publisher_gid())
}

/// A ros2-client gid as the 16 bytes the graph names.
pub fn gid_bytes(gid: &ros2_client::Gid) -> Gid {
    let mut g = [0u8; 16];
    let b = gid.as_bytes();
    let n = b.len().min(16);
    g[..n].copy_from_slice(&b[..n]);
    g
}

/// The graph and the logging of what the gates decide.
pub struct Trust {
    graph: Graph,
    start: Instant,
    log: Logger,
}

impl Trust {
    /// An empty graph; decisions are logged on `log`.
    pub fn new(log: Logger) -> Trust {
        Trust {
            graph: Graph::new(),
            start: Instant::now(),
            log,
        }
    }

    /// Seconds since the start (wall time: the hold does not follow `/clock`).
    pub fn now(&self) -> f64 {
        self.start.elapsed().as_secs_f64()
    }

    /// The graph as announced so far.
    pub fn graph(&self) -> &Graph {
        &self.graph
    }

    /// One `ros_discovery_info` sample; refusals are reported once per cause.
    pub fn on_graph(
        &mut self,
        sample: ReadResult<(ParticipantEntitiesInfo, MessageInfo)>,
        latch: &ErrorLatch,
    ) {
        match sample {
            Ok((m, info)) => {
                let nodes: Vec<GraphNode> = m
                    .node_entities_info_seq
                    .iter()
                    .map(|n| GraphNode {
                        namespace: n.node_namespace.clone(),
                        name: n.node_name.clone(),
                        writers: n.writer_gid_seq.iter().map(|g| g.data).collect(),
                    })
                    .collect();
                if let Err(e) = self.graph.update(&writer_of(&info), &m.gid.data, &nodes) {
                    latch.report("graph", format!("ros_discovery_info refused: {e}"));
                }
            }
            Err(e) => {
                latch.report(
                    &limits::read_key("graph", &e),
                    format!("ros_discovery_info: {}", limits::read_reason(&e)),
                );
            }
        }
    }

    fn refused(&self, topic: &str, node: &str, expected: &str) {
        self.log.error(format!(
            "{topic} from node {node} refused: only {expected} is trusted on it \
             (trusted_publishers); the last good state is kept"
        ));
    }

    /// A sample of `topic` offered to its gate: `Some` when it is to be used
    /// now (its writer is the expected node). A refusal is logged once per
    /// foreign writer.
    pub fn admit<T>(
        &self,
        gate: &mut TrustGate<T>,
        topic: &str,
        info: &MessageInfo,
        sample: T,
    ) -> Option<T> {
        match gate.offer(&self.graph, &writer_of(info), self.now(), sample) {
            Offer::Accepted(s) => Some(s),
            Offer::Refused { node, first } => {
                if first {
                    self.refused(topic, &node, gate.expected());
                }
                None
            }
            Offer::Held => None,
        }
    }

    /// The gate's held samples decided now (after a graph update, and now and
    /// then for the hold time): the one to use, if any.
    pub fn release<T>(&self, gate: &mut TrustGate<T>, topic: &str) -> Option<T> {
        let mut out = None;
        for r in gate.release(&self.graph, self.now()) {
            match r {
                Release::Accepted(s) => out = Some(s),
                Release::Refused { node, first } => {
                    if first {
                        self.refused(topic, &node, gate.expected());
                    }
                }
                Release::Expired { writer, first } => {
                    if first {
                        self.log.error(format!(
                            "{topic}: a sample of writer {} dropped: no node in the ROS graph \
                             named it within {HOLD_S} s (trusted_publishers)",
                            hgq_core::mission::trust::gid_hex(&writer)
                        ));
                    }
                }
            }
        }
        out
    }
}
