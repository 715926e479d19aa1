//! Whose samples an internal topic takes: the writer of each sample, named
//! through the ROS 2 graph, must be the expected node (path_selector takes
//! `hgq/block_route` and `hgq/obstacles` only from the block_planner of its own
//! namespace).
//!
//! ROS 2 names writers in `ros_discovery_info` (`rmw_dds_common`'s
//! ParticipantEntitiesInfo: each participant lists its nodes, with their
//! namespace, name and writer gids). [`Graph`] keeps the latest announcement of
//! every participant; [`judge`] says whose a writer is; [`TrustGate`] is one
//! topic's policy:
//!
//! - a sample of the expected node is **accepted**;
//! - a sample of another node is **refused** (the caller logs it once per
//!   writer: [`Offer::Refused::first`]) and the last good state is kept;
//! - a sample of a writer no node names yet (its participant's announcement
//!   may come after its first latched sample) is **held**, the newest per
//!   writer, until the graph names the writer (then accepted or refused) or
//!   `hold_s` has passed (then dropped, [`Release::Expired`]). Nothing is used
//!   before the graph names its writer.
//!
//! This is no authentication: a node that calls itself `block_planner` in the
//! namespace is trusted. What it stops is a sample from any other node, a
//! mistaken publisher or a second suite on the same topic. Pure: no DDS, no
//! clock (times are given).

use std::collections::{BTreeMap, BTreeSet};

/// A ROS 2 gid (Jazzy: 16 bytes, the DDS GUID: a 12-byte participant prefix
/// and a 4-byte entity id).
pub type Gid = [u8; 16];

/// Participants kept at most; announcements of more are refused.
pub const MAX_PARTICIPANTS: usize = 256;
/// Foreign writers remembered (for logging each once) at most.
pub const MAX_REMEMBERED: usize = 256;
/// Samples held per topic at most (the newest of each unknown writer).
pub const MAX_HELD: usize = 8;

/// The participant a gid belongs to: its 12-byte GUID prefix.
pub fn participant_of(g: &Gid) -> [u8; 12] {
    let mut p = [0u8; 12];
    p.copy_from_slice(&g[..12]);
    p
}

/// `namespace` + `name` as ROS writes a node's fully qualified name.
pub fn fully_qualified(namespace: &str, name: &str) -> String {
    let ns = namespace.trim_end_matches('/');
    format!("{ns}/{name}")
}

/// A gid as hex, for log lines.
pub fn gid_hex(g: &Gid) -> String {
    g.iter().map(|b| format!("{b:02x}")).collect()
}

/// One node of an announcement: its name and the writers it lists.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct GraphNode {
    /// The node's namespace (`/` or `/auv1`).
    pub namespace: String,
    /// The node's base name.
    pub name: String,
    /// The gids of its writers.
    pub writers: Vec<Gid>,
}

/// Why an announcement was not taken.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum GraphRefusal {
    /// It was sent by another participant than the one it describes.
    #[error("participant {participant} announced by a writer of participant {sender}")]
    NotItsOwn {
        /// The participant described (hex).
        participant: String,
        /// The sender's gid (hex).
        sender: String,
    },
    /// [`MAX_PARTICIPANTS`] are known already.
    #[error("more than {MAX_PARTICIPANTS} participants")]
    Full,
}

/// Which node each writer belongs to: the latest announcement of every
/// participant.
#[derive(Debug, Clone, Default)]
pub struct Graph {
    participants: BTreeMap<[u8; 12], Vec<(String, Vec<Gid>)>>,
}

impl Graph {
    /// An empty graph.
    pub fn new() -> Graph {
        Graph::default()
    }

    /// Takes `participant`'s announcement of its `nodes`, received from the
    /// writer `sender`; it replaces the participant's earlier one. A participant
    /// speaks only for itself: an announcement sent by another participant's
    /// writer is refused, and writers a node lists that are not the
    /// participant's own are left out.
    pub fn update(
        &mut self,
        sender: &Gid,
        participant: &Gid,
        nodes: &[GraphNode],
    ) -> Result<(), GraphRefusal> {
        let key = participant_of(participant);
        if participant_of(sender) != key {
            return Err(GraphRefusal::NotItsOwn {
                participant: gid_hex(participant),
                sender: gid_hex(sender),
            });
        }
        if !self.participants.contains_key(&key) && self.participants.len() >= MAX_PARTICIPANTS {
            return Err(GraphRefusal::Full);
        }
        let named = nodes
            .iter()
            .map(|n| {
                let own = n
                    .writers
                    .iter()
                    .filter(|w| participant_of(w) == key)
                    .copied()
                    .collect();
                (fully_qualified(&n.namespace, &n.name), own)
            })
            .collect();
        self.participants.insert(key, named);
        Ok(())
    }

    /// The fully qualified name of the node that lists `writer`, if any does.
    pub fn node_of(&self, writer: &Gid) -> Option<&str> {
        self.participants
            .get(&participant_of(writer))?
            .iter()
            .find(|(_, ws)| ws.contains(writer))
            .map(|(n, _)| n.as_str())
    }

    /// How many participants announced themselves.
    pub fn len(&self) -> usize {
        self.participants.len()
    }

    /// Whether none did.
    pub fn is_empty(&self) -> bool {
        self.participants.is_empty()
    }
}

/// Whose a writer is, against the node expected.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Verdict {
    /// The expected node's.
    Trusted,
    /// Another node's (its fully qualified name).
    Foreign(String),
    /// No node names it (yet).
    Unknown,
}

/// Whether `writer` belongs to the node `expected` (fully qualified).
pub fn judge(graph: &Graph, writer: &Gid, expected: &str) -> Verdict {
    match graph.node_of(writer) {
        Some(n) if n == expected => Verdict::Trusted,
        Some(n) => Verdict::Foreign(n.to_string()),
        None => Verdict::Unknown,
    }
}

/// What became of a sample offered to a [`TrustGate`].
#[derive(Debug, Clone, PartialEq)]
pub enum Offer<T> {
    /// From the expected node: use it.
    Accepted(T),
    /// From another node: not used.
    Refused {
        /// The writer's node (fully qualified).
        node: String,
        /// The first refusal of this writer (log it).
        first: bool,
    },
    /// From a writer the graph does not name yet: held.
    Held,
}

/// What a held sample became once the graph changed or time passed.
#[derive(Debug, Clone, PartialEq)]
pub enum Release<T> {
    /// Its writer is now named the expected node: use it.
    Accepted(T),
    /// Its writer is now named another node.
    Refused {
        /// The writer's node (fully qualified).
        node: String,
        /// The first refusal of this writer.
        first: bool,
    },
    /// No node named its writer within the hold time: dropped.
    Expired {
        /// The writer.
        writer: Gid,
        /// The first time this writer's sample expired.
        first: bool,
    },
}

/// One topic's trust policy (module docs): accepted, refused or held.
#[derive(Debug, Clone)]
pub struct TrustGate<T> {
    expected: String,
    hold_s: f64,
    /// Held samples, oldest first: (writer, since, sample), one per writer.
    held: Vec<(Gid, f64, T)>,
    remembered: BTreeSet<Gid>,
}

impl<T> TrustGate<T> {
    /// Samples are taken from the node `expected` (fully qualified); a sample
    /// of an unnamed writer is held at most `hold_s` seconds.
    pub fn new(expected: impl Into<String>, hold_s: f64) -> TrustGate<T> {
        TrustGate {
            expected: expected.into(),
            hold_s,
            held: Vec::new(),
            remembered: BTreeSet::new(),
        }
    }

    /// The node trusted.
    pub fn expected(&self) -> &str {
        &self.expected
    }

    /// How many samples are held.
    pub fn held(&self) -> usize {
        self.held.len()
    }

    fn first(&mut self, writer: &Gid) -> bool {
        if self.remembered.contains(writer) || self.remembered.len() >= MAX_REMEMBERED {
            return false;
        }
        self.remembered.insert(*writer);
        true
    }

    /// A sample of `writer` received at time `t` [s].
    pub fn offer(&mut self, graph: &Graph, writer: &Gid, t: f64, sample: T) -> Offer<T> {
        match judge(graph, writer, &self.expected) {
            Verdict::Trusted => {
                // The newest trusted sample supersedes anything held before it.
                self.held.clear();
                Offer::Accepted(sample)
            }
            Verdict::Foreign(node) => {
                self.held.retain(|(w, _, _)| w != writer);
                Offer::Refused {
                    node,
                    first: self.first(writer),
                }
            }
            Verdict::Unknown => {
                self.held.retain(|(w, _, _)| w != writer);
                if self.held.len() >= MAX_HELD {
                    self.held.remove(0);
                }
                self.held.push((*writer, t, sample));
                Offer::Held
            }
        }
    }

    /// The held samples decided at time `t` [s], oldest first: those whose
    /// writer the graph names now, and those held longer than the hold time.
    /// Of several accepted at once only the newest is given (it supersedes the
    /// others). Call it after each graph update and now and then.
    pub fn release(&mut self, graph: &Graph, t: f64) -> Vec<Release<T>> {
        let mut out = Vec::new();
        let mut keep = Vec::new();
        for (writer, since, sample) in std::mem::take(&mut self.held) {
            match judge(graph, &writer, &self.expected) {
                Verdict::Trusted => {
                    out.retain(|r| !matches!(r, Release::Accepted(_)));
                    out.push(Release::Accepted(sample));
                }
                Verdict::Foreign(node) => {
                    let first = self.first(&writer);
                    out.push(Release::Refused { node, first });
                }
                Verdict::Unknown if t - since > self.hold_s => {
                    let first = self.first(&writer);
                    out.push(Release::Expired { writer, first });
                }
                Verdict::Unknown => keep.push((writer, since, sample)),
            }
        }
        self.held = keep;
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A gid of participant `p`, entity `e`.
    fn gid(p: u8, e: u8) -> Gid {
        let mut g = [0u8; 16];
        g[..12].fill(p);
        g[12..].copy_from_slice(&[0, 0, e, 0x03]);
        g
    }

    fn participant(p: u8) -> Gid {
        let mut g = gid(p, 0);
        g[12..].copy_from_slice(&[0, 0, 1, 0xc1]);
        g
    }

    fn node(ns: &str, name: &str, writers: &[Gid]) -> GraphNode {
        GraphNode {
            namespace: ns.into(),
            name: name.into(),
            writers: writers.to_vec(),
        }
    }

    /// Participant 1 runs /block_planner (writer 1.7), participant 2 /forger
    /// (writer 2.7), participant 3 /auv2/block_planner (writer 3.7).
    fn graph() -> Graph {
        let mut g = Graph::new();
        g.update(
            &gid(1, 9),
            &participant(1),
            &[node("/", "block_planner", &[gid(1, 7)])],
        )
        .unwrap();
        g.update(
            &gid(2, 9),
            &participant(2),
            &[node("/", "forger", &[gid(2, 7)])],
        )
        .unwrap();
        g.update(
            &gid(3, 9),
            &participant(3),
            &[node("/auv2", "block_planner", &[gid(3, 7)])],
        )
        .unwrap();
        g
    }

    #[test]
    fn names_and_verdicts() {
        assert_eq!(fully_qualified("/", "block_planner"), "/block_planner");
        assert_eq!(
            fully_qualified("/auv1", "block_planner"),
            "/auv1/block_planner"
        );
        assert_eq!(fully_qualified("/auv1/", "x"), "/auv1/x");
        let g = graph();
        assert_eq!(g.len(), 3);
        assert_eq!(judge(&g, &gid(1, 7), "/block_planner"), Verdict::Trusted);
        assert_eq!(
            judge(&g, &gid(2, 7), "/block_planner"),
            Verdict::Foreign("/forger".into())
        );
        // The same name in another namespace is another node.
        assert_eq!(
            judge(&g, &gid(3, 7), "/block_planner"),
            Verdict::Foreign("/auv2/block_planner".into())
        );
        assert_eq!(
            judge(&g, &gid(3, 7), "/auv2/block_planner"),
            Verdict::Trusted
        );
        // A writer its participant does not list, and an unknown participant.
        assert_eq!(judge(&g, &gid(1, 8), "/block_planner"), Verdict::Unknown);
        assert_eq!(judge(&g, &gid(4, 7), "/block_planner"), Verdict::Unknown);
    }

    #[test]
    fn a_participant_speaks_only_for_itself() {
        let mut g = graph();
        // Participant 2 claims to be participant 1, naming its writer block_planner.
        let forged = [node("/", "block_planner", &[gid(2, 7)])];
        assert!(matches!(
            g.update(&gid(2, 9), &participant(1), &forged),
            Err(GraphRefusal::NotItsOwn { .. })
        ));
        assert_eq!(judge(&g, &gid(1, 7), "/block_planner"), Verdict::Trusted);
        // Participant 2 lists participant 1's writer as its own node's: left out.
        g.update(
            &gid(2, 9),
            &participant(2),
            &[node("/", "forger", &[gid(1, 7), gid(2, 7)])],
        )
        .unwrap();
        assert_eq!(judge(&g, &gid(1, 7), "/block_planner"), Verdict::Trusted);
        // A later announcement replaces the earlier one.
        g.update(
            &gid(2, 9),
            &participant(2),
            &[node("/", "forger2", &[gid(2, 8)])],
        )
        .unwrap();
        assert_eq!(judge(&g, &gid(2, 7), "/block_planner"), Verdict::Unknown);
        assert_eq!(
            judge(&g, &gid(2, 8), "/block_planner"),
            Verdict::Foreign("/forger2".into())
        );
    }

    #[test]
    fn the_graph_is_bounded() {
        let mut g = Graph::new();
        for i in 0..MAX_PARTICIPANTS {
            let mut p = [0u8; 16];
            p[..4].copy_from_slice(&(i as u32).to_le_bytes());
            g.update(&p, &p, &[]).unwrap();
        }
        let mut extra = [0xffu8; 16];
        extra[0] = 0xfe;
        assert_eq!(g.update(&extra, &extra, &[]), Err(GraphRefusal::Full));
        // A known participant may still update.
        let p = [0u8; 16];
        assert!(g.update(&p, &p, &[]).is_ok());
    }

    #[test]
    fn trusted_accepted_foreign_refused_once() {
        let g = graph();
        let mut gate = TrustGate::new("/block_planner", 5.0);
        assert_eq!(
            gate.offer(&g, &gid(1, 7), 0.0, "route a"),
            Offer::Accepted("route a")
        );
        assert_eq!(
            gate.offer(&g, &gid(2, 7), 0.1, "forged"),
            Offer::Refused {
                node: "/forger".into(),
                first: true
            }
        );
        assert_eq!(
            gate.offer(&g, &gid(2, 7), 0.2, "forged again"),
            Offer::Refused {
                node: "/forger".into(),
                first: false
            }
        );
        assert_eq!(gate.held(), 0);
    }

    #[test]
    fn an_unnamed_writer_is_held_until_the_graph_names_it() {
        let mut g = Graph::new();
        let mut gate = TrustGate::new("/block_planner", 5.0);
        assert_eq!(gate.offer(&g, &gid(1, 7), 0.0, "old"), Offer::Held);
        assert_eq!(gate.offer(&g, &gid(1, 7), 0.5, "latched"), Offer::Held);
        assert_eq!(gate.offer(&g, &gid(2, 7), 0.6, "forged"), Offer::Held);
        assert_eq!(gate.held(), 2, "the newest of each writer");
        assert!(gate.release(&g, 1.0).is_empty());
        g.update(
            &gid(1, 9),
            &participant(1),
            &[node("/", "block_planner", &[gid(1, 7)])],
        )
        .unwrap();
        assert_eq!(gate.release(&g, 1.0), vec![Release::Accepted("latched")]);
        assert_eq!(gate.held(), 1);
        g.update(
            &gid(2, 9),
            &participant(2),
            &[node("/", "forger", &[gid(2, 7)])],
        )
        .unwrap();
        assert_eq!(
            gate.release(&g, 1.1),
            vec![Release::Refused {
                node: "/forger".into(),
                first: true
            }]
        );
        assert_eq!(gate.held(), 0);
    }

    #[test]
    fn a_refused_writer_has_nothing_left_held() {
        let mut g = Graph::new();
        let mut gate = TrustGate::new("/block_planner", 5.0);
        assert_eq!(gate.offer(&g, &gid(2, 7), 0.0, "early"), Offer::Held);
        g.update(
            &gid(2, 9),
            &participant(2),
            &[node("/", "forger", &[gid(2, 7)])],
        )
        .unwrap();
        assert!(matches!(
            gate.offer(&g, &gid(2, 7), 0.1, "late"),
            Offer::Refused { first: true, .. }
        ));
        assert_eq!(gate.held(), 0);
        assert!(gate.release(&g, 0.2).is_empty());
    }

    #[test]
    fn held_samples_expire_and_a_trusted_one_supersedes_them() {
        let g = graph();
        let mut gate = TrustGate::new("/block_planner", 5.0);
        assert_eq!(gate.offer(&g, &gid(5, 7), 0.0, "nobody's"), Offer::Held);
        assert!(gate.release(&g, 4.9).is_empty());
        assert_eq!(
            gate.release(&g, 5.1),
            vec![Release::Expired {
                writer: gid(5, 7),
                first: true
            }]
        );
        assert_eq!(gate.offer(&g, &gid(5, 7), 6.0, "nobody's"), Offer::Held);
        assert_eq!(
            gate.offer(&g, &gid(1, 7), 6.1, "newer"),
            Offer::Accepted("newer")
        );
        assert_eq!(
            gate.held(),
            0,
            "an older held sample is not used after a newer one"
        );
        // Held samples are bounded: the oldest goes.
        for i in 0..(MAX_HELD as u8 + 3) {
            assert_eq!(gate.offer(&g, &gid(10 + i, 7), 7.0, "x"), Offer::Held);
        }
        assert_eq!(gate.held(), MAX_HELD);
    }

    #[test]
    fn of_several_released_at_once_only_the_newest_is_accepted() {
        let mut g = Graph::new();
        let mut gate = TrustGate::new("/block_planner", 5.0);
        assert_eq!(gate.offer(&g, &gid(1, 7), 0.0, "first"), Offer::Held);
        assert_eq!(gate.offer(&g, &gid(1, 8), 0.1, "second"), Offer::Held);
        g.update(
            &gid(1, 9),
            &participant(1),
            &[node("/", "block_planner", &[gid(1, 7), gid(1, 8)])],
        )
        .unwrap();
        assert_eq!(gate.release(&g, 0.2), vec![Release::Accepted("second")]);
    }
}
