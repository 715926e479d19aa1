//! Recording the suite as MCAP with the ROS 2 profile (what rosbag2's MCAP storage
//! writes), and reading such a recording back.
//!
//! - [`TOPICS`]: every topic of the suite, with its type and the QoS its
//!   publisher offers (README, "Topics").
//! - [`McapRecorder`]: one schema per type (encoding `ros2msg`, the full
//!   definition text of [`defs`]), one channel per topic (encoding `cdr`, the
//!   offered QoS as rosbag2's `offered_qos_profiles` YAML), chunked (zstd), a
//!   chunk closed at least every [`McapRecorder::flush`] so a killed recorder
//!   leaves a file readable up to its last chunk.
//! - [`read_messages`]: a recording's messages in log time order, for `hgq replay`.
//!
//! No DDS here: the `hgq_record` binary subscribes and hands the serialized
//! messages (CDR with its 4-byte encapsulation header, as rosbag2 stores them) in.

pub mod defs;

use std::collections::BTreeMap;
use std::fs::File;
use std::io::BufWriter;
use std::path::Path;

/// The QoS a topic's publisher offers (and the recorder asks for).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct TopicQos {
    pub reliable: bool,
    pub transient_local: bool,
    /// Keep last `depth`.
    pub depth: u32,
    /// Lifespan in seconds; `None` = infinite.
    pub lifespan_s: Option<u32>,
}

const fn q(reliable: bool, transient_local: bool, depth: u32) -> TopicQos {
    TopicQos {
        reliable,
        transient_local,
        depth,
        lifespan_s: None,
    }
}

const BEST_EFFORT_5: TopicQos = q(false, false, 5);
const LATCHED: TopicQos = q(true, true, 1);

/// One recorded topic.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct TopicSpec {
    pub name: &'static str,
    /// ROS type, `pkg/msg/Type`.
    pub type_name: &'static str,
    pub qos: TopicQos,
}

const fn t(name: &'static str, type_name: &'static str, qos: TopicQos) -> TopicSpec {
    TopicSpec {
        name,
        type_name,
        qos,
    }
}

/// Every topic of the suite (README, "Topics"), plus `/tf_static`.
pub const TOPICS: &[TopicSpec] = &[
    t("/auv/cmd_vel", "geometry_msgs/msg/Twist", q(true, false, 1)),
    t("/auv/odom", "nav_msgs/msg/Odometry", q(true, false, 5)),
    t(
        "/auv/ground_truth",
        "nav_msgs/msg/Odometry",
        q(true, false, 5),
    ),
    t("/tf", "tf2_msgs/msg/TFMessage", q(true, false, 100)),
    t("/tf_static", "tf2_msgs/msg/TFMessage", LATCHED),
    t("/clock", "rosgraph_msgs/msg/Clock", q(false, false, 1)),
    t(
        "/sonar/detections",
        "sensor_msgs/msg/PointCloud2",
        BEST_EFFORT_5,
    ),
    t(
        "/sim/spawn_obstacle",
        "geometry_msgs/msg/PointStamped",
        q(true, false, 10),
    ),
    t(
        "/sim/obstacles",
        "visualization_msgs/msg/MarkerArray",
        LATCHED,
    ),
    t("/sim/world_changes", "sensor_msgs/msg/PointCloud2", LATCHED),
    t(
        "/goal_pose",
        "geometry_msgs/msg/PoseStamped",
        q(true, false, 10),
    ),
    t("/map", "nav_msgs/msg/OccupancyGrid", LATCHED),
    t("/hgq/goal", "geometry_msgs/msg/PoseStamped", LATCHED),
    t(
        "/hgq/odom_drift",
        "geometry_msgs/msg/PoseWithCovarianceStamped",
        LATCHED,
    ),
    t("/hgq/obstacles", "sensor_msgs/msg/PointCloud2", LATCHED),
    t(
        "/hgq/held_obstacles",
        "sensor_msgs/msg/PointCloud2",
        LATCHED,
    ),
    t("/hgq/block_route", "nav_msgs/msg/Path", LATCHED),
    t("/hgq/blocks", "visualization_msgs/msg/MarkerArray", LATCHED),
    t("/hgq/path", "nav_msgs/msg/Path", LATCHED),
    t(
        "/hgq/candidates",
        "visualization_msgs/msg/MarkerArray",
        LATCHED,
    ),
    t("/hgq/q_field", "nav_msgs/msg/OccupancyGrid", LATCHED),
    t("/hgq/estimate", "nav_msgs/msg/Odometry", q(true, false, 5)),
    t(
        "/hgq/selector_journal",
        "std_msgs/msg/Float64MultiArray",
        q(true, true, 1000),
    ),
    t(
        "/hgq/planner_journal",
        "std_msgs/msg/Float64MultiArray",
        q(true, true, 1000),
    ),
    t(
        "/diagnostics",
        "diagnostic_msgs/msg/DiagnosticArray",
        q(true, false, 10),
    ),
    t(
        "/rosout",
        "rcl_interfaces/msg/Log",
        TopicQos {
            reliable: true,
            transient_local: true,
            depth: 1000,
            lifespan_s: Some(10),
        },
    ),
];

/// Topics the recorder reads best effort although the suite's publisher is
/// reliable: a real driver may publish them best effort (the planners read
/// them so, README "Attaching a real AUV"), and a reliable reader would not
/// match it. A best-effort reader matches both.
pub const READ_BEST_EFFORT: &[&str] = &["/auv/odom"];

/// The full ros2msg definition text of `type_name` (`pkg/msg/Type`).
pub fn definition(type_name: &str) -> Option<&'static str> {
    defs::DEFINITIONS
        .iter()
        .find(|(n, _)| *n == type_name)
        .map(|(_, d)| *d)
}

/// rosbag2's `offered_qos_profiles` channel metadata (Jazzy, bag format 9: the
/// policies by name, an infinite duration as 9223372036 s 854775807 ns).
pub fn offered_qos_yaml(qos: &TopicQos) -> String {
    const INF: (u64, u64) = (9223372036, 854775807);
    let dur = |d: (u64, u64)| format!("\n    sec: {}\n    nsec: {}", d.0, d.1);
    let lifespan = qos.lifespan_s.map(|s| (s as u64, 0)).unwrap_or(INF);
    format!(
        "- history: keep_last\n  depth: {}\n  reliability: {}\n  durability: {}\n  deadline:{}\n  lifespan:{}\n  liveliness: automatic\n  liveliness_lease_duration:{}\n  avoid_ros_namespace_conventions: false",
        qos.depth,
        if qos.reliable { "reliable" } else { "best_effort" },
        if qos.transient_local { "transient_local" } else { "volatile" },
        dur(INF),
        dur(lifespan),
        dur(INF),
    )
}

/// Why a recording could not be written or read.
#[derive(Debug, thiserror::Error)]
pub enum RecordError {
    #[error("{path}: {source}")]
    Io {
        path: String,
        source: std::io::Error,
    },
    #[error("{0}")]
    Mcap(#[from] mcap::McapError),
    #[error("no message definition for type {0}")]
    UnknownType(String),
    #[error("unknown topic {0}")]
    UnknownTopic(String),
}

/// Writes one MCAP file, ROS 2 profile.
pub struct McapRecorder {
    writer: mcap::Writer<BufWriter<File>>,
    /// topic -> (channel id, next sequence number)
    channels: BTreeMap<String, (u16, u32)>,
    counts: BTreeMap<String, u64>,
}

/// Chunks of about 1 MiB (before compression); [`McapRecorder::flush`] closes one sooner.
pub const CHUNK_SIZE: u64 = 1 << 20;

impl McapRecorder {
    /// Creates `path` with a schema and a channel for each of `topics`.
    pub fn create(path: &Path, topics: &[TopicSpec]) -> Result<McapRecorder, RecordError> {
        let file = File::create(path).map_err(|e| RecordError::Io {
            path: path.display().to_string(),
            source: e,
        })?;
        let mut writer = mcap::WriteOptions::new()
            .profile("ros2")
            .library(concat!("hgq_record ", env!("CARGO_PKG_VERSION")))
            .compression(Some(mcap::Compression::Zstd))
            .chunk_size(Some(CHUNK_SIZE))
            .create(BufWriter::new(file))?;
        let mut schemas: BTreeMap<&str, u16> = BTreeMap::new();
        let mut channels = BTreeMap::new();
        for t in topics {
            let schema = match schemas.get(t.type_name) {
                Some(id) => *id,
                None => {
                    let text = definition(t.type_name)
                        .ok_or_else(|| RecordError::UnknownType(t.type_name.to_string()))?;
                    let id = writer.add_schema(t.type_name, "ros2msg", text.as_bytes())?;
                    schemas.insert(t.type_name, id);
                    id
                }
            };
            let mut meta = BTreeMap::new();
            meta.insert("offered_qos_profiles".to_string(), offered_qos_yaml(&t.qos));
            let id = writer.add_channel(schema, t.name, "cdr", &meta)?;
            channels.insert(t.name.to_string(), (id, 0));
        }
        // Schemas and channels on disk at once: even a file killed before its
        // first full chunk lists them.
        writer.flush()?;
        Ok(McapRecorder {
            writer,
            channels,
            counts: BTreeMap::new(),
        })
    }

    /// Writes one message: `data` is the serialized message with its 4-byte CDR
    /// encapsulation header; times in ns since the epoch.
    pub fn write(
        &mut self,
        topic: &str,
        log_time: u64,
        publish_time: u64,
        data: &[u8],
    ) -> Result<(), RecordError> {
        let (id, seq) = self
            .channels
            .get_mut(topic)
            .ok_or_else(|| RecordError::UnknownTopic(topic.to_string()))?;
        let header = mcap::records::MessageHeader {
            channel_id: *id,
            sequence: *seq,
            log_time,
            publish_time,
        };
        *seq = seq.wrapping_add(1);
        self.writer.write_to_known_channel(&header, data)?;
        *self.counts.entry(topic.to_string()).or_insert(0) += 1;
        Ok(())
    }

    /// Closes the current chunk and writes it to the file.
    pub fn flush(&mut self) -> Result<(), RecordError> {
        Ok(self.writer.flush()?)
    }

    /// Messages written per topic.
    pub fn counts(&self) -> &BTreeMap<String, u64> {
        &self.counts
    }

    /// Writes the summary and the footer.
    pub fn finish(mut self) -> Result<BTreeMap<String, u64>, RecordError> {
        self.writer.finish()?;
        Ok(self.counts)
    }
}

/// One recorded message.
#[derive(Debug, Clone)]
pub struct RecordedMessage {
    pub topic: String,
    pub schema: String,
    /// Index of the message on its topic, from 0.
    pub index: usize,
    pub log_time: u64,
    pub publish_time: u64,
    /// CDR with its encapsulation header.
    pub data: Vec<u8>,
}

/// Every message of the MCAP file at `path`, in log time order (ties in file
/// order). A file without summary (a killed recorder) is read up to its last
/// complete chunk; `truncated` then says so.
pub fn read_messages(path: &Path) -> Result<(Vec<RecordedMessage>, bool), RecordError> {
    let buf = std::fs::read(path).map_err(|e| RecordError::Io {
        path: path.display().to_string(),
        source: e,
    })?;
    let mut out = Vec::new();
    let mut truncated = false;
    let mut per_topic: BTreeMap<String, usize> = BTreeMap::new();
    let stream = mcap::MessageStream::new(&buf)?;
    for m in stream {
        let m = match m {
            Ok(m) => m,
            Err(e) if out.is_empty() => return Err(e.into()),
            Err(_) => {
                truncated = true;
                break;
            }
        };
        let index = per_topic.entry(m.channel.topic.clone()).or_insert(0);
        out.push(RecordedMessage {
            topic: m.channel.topic.clone(),
            schema: m
                .channel
                .schema
                .as_ref()
                .map(|s| s.name.clone())
                .unwrap_or_default(),
            index: *index,
            log_time: m.log_time,
            publish_time: m.publish_time,
            data: m.data.into_owned(),
        });
        *index += 1;
    }
    out.sort_by_key(|m| m.log_time);
    Ok((out, truncated))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_topic_has_a_definition() {
        for t in TOPICS {
            let d = definition(t.type_name).unwrap_or_else(|| panic!("{}", t.type_name));
            assert!(!d.is_empty());
        }
        assert!(definition("nav_msgs/msg/Odometry")
            .unwrap()
            .contains("\n================================================================================\nMSG: std_msgs/Header\n"));
    }

    #[test]
    fn qos_yaml() {
        let y = offered_qos_yaml(&LATCHED);
        assert!(y.starts_with("- history: keep_last\n  depth: 1\n  reliability: reliable\n  durability: transient_local\n"), "{y}");
        assert!(offered_qos_yaml(&BEST_EFFORT_5).contains("reliability: best_effort"));
    }

    #[test]
    fn write_and_read_back() {
        let dir = std::env::temp_dir().join(format!("hgq_record_test_{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let p = dir.join("a.mcap");
        let mut r = McapRecorder::create(&p, TOPICS).unwrap();
        r.write("/clock", 20, 10, &[0, 1, 0, 0, 1, 0, 0, 0, 2, 0, 0, 0])
            .unwrap();
        r.write("/clock", 10, 5, &[0, 1, 0, 0, 0, 0, 0, 0, 1, 0, 0, 0])
            .unwrap();
        assert!(matches!(
            r.write("/nope", 1, 1, &[]),
            Err(RecordError::UnknownTopic(_))
        ));
        r.flush().unwrap();
        let counts = r.finish().unwrap();
        assert_eq!(counts["/clock"], 2);
        let (msgs, truncated) = read_messages(&p).unwrap();
        assert!(!truncated);
        assert_eq!(msgs.len(), 2);
        assert_eq!(msgs[0].log_time, 10);
        assert_eq!(msgs[0].index, 1);
        assert_eq!(msgs[0].schema, "rosgraph_msgs/msg/Clock");
        // Not an MCAP file: an error, not a panic.
        std::fs::write(dir.join("b.mcap"), b"not mcap at all").unwrap();
        assert!(read_messages(&dir.join("b.mcap")).is_err());
        assert!(read_messages(&dir.join("missing.mcap")).is_err());
        std::fs::remove_dir_all(&dir).ok();
    }
}
