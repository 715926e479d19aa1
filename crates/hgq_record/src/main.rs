//! `hgq_record`: records every topic of the suite ([`hgq_record::TOPICS`]) into one
//! MCAP file with the ROS 2 profile, the serialized messages exactly as received.
//!
//! ```text
//! hgq_record -o run.mcap [--flush-s 1.0] [--ros-args ...]
//! ```
//!
//! Each topic is read by a RustDDS reader whose `DeserializerAdapter` keeps the
//! payload bytes instead of decoding them ([`RawAdapter`]); the message goes to the
//! file as CDR with its 4-byte encapsulation header (representation identifier as
//! received, options 0), which is what rosbag2 stores. Log time: reception (system
//! clock); publish time: the writer's source timestamp. A chunk is closed every
//! `--flush-s` seconds, so SIGKILL loses at most that much; SIGINT/SIGTERM write
//! the summary and footer. Prints the message count per topic at the end.

use std::path::PathBuf;
use std::pin::Pin;
use std::time::{Duration, SystemTime, UNIX_EPOCH};

use futures::stream::{select_all, Stream, StreamExt};
use hgq_node::{qos, HgqNode};
use hgq_record::{McapRecorder, TopicSpec, READ_BEST_EFFORT, TOPICS};
use ros2_client::qos::{Durability, History};
use ros2_client::QosProfile;
use rustdds::no_key::{Decode, DefaultDecoder, DeserializerAdapter};
use rustdds::{QosPolicies, RepresentationIdentifier, Timestamp};

/// A message as received: its representation and payload, not decoded.
struct RawMsg {
    encoding: RepresentationIdentifier,
    payload: Vec<u8>,
}

impl RawMsg {
    /// The payload with its encapsulation header, as rosbag2 records it.
    fn to_cdr(&self) -> Vec<u8> {
        let mut v = Vec::with_capacity(self.payload.len() + 4);
        v.extend_from_slice(&self.encoding.to_bytes());
        v.extend_from_slice(&[0, 0]);
        v.extend_from_slice(&self.payload);
        v
    }
}

/// The largest sample recorded, bytes. The suite's largest messages (the Q field
/// of a 100 x 100 chart, the candidate paths' markers) are well under 1 MiB; a
/// larger sample is a fault, counted as a read error and not copied.
const MAX_SAMPLE: usize = 16 << 20;

#[derive(Debug)]
struct TooLarge(usize);
impl std::fmt::Display for TooLarge {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "sample of {} bytes not recorded: larger than {MAX_SAMPLE}",
            self.0
        )
    }
}
impl std::error::Error for TooLarge {}

/// Keeps the serialized payload.
struct RawAdapter;

#[derive(Clone)]
struct RawDecoder;

impl<'de> Decode<'de, RawMsg> for RawDecoder {
    type Error = TooLarge;
    fn decode_bytes(
        self,
        input_bytes: &'de [u8],
        encoding: RepresentationIdentifier,
    ) -> Result<RawMsg, TooLarge> {
        if input_bytes.len() > MAX_SAMPLE {
            return Err(TooLarge(input_bytes.len()));
        }
        Ok(RawMsg {
            encoding,
            payload: input_bytes.to_vec(),
        })
    }
}

impl DeserializerAdapter<RawMsg> for RawAdapter {
    type Error = TooLarge;
    type Decoded = RawMsg;
    fn supported_encodings() -> &'static [RepresentationIdentifier] {
        &[
            RepresentationIdentifier::CDR_LE,
            RepresentationIdentifier::CDR_BE,
        ]
    }
    fn transform_decoded(decoded: RawMsg) -> RawMsg {
        decoded
    }
}

impl DefaultDecoder<RawMsg> for RawAdapter {
    type Decoder = RawDecoder;
    const DECODER: RawDecoder = RawDecoder;
}

fn profile(t: &TopicSpec) -> QosProfile {
    let base = if t.qos.reliable && !READ_BEST_EFFORT.contains(&t.name) {
        qos::reliable(t.qos.depth as usize)
    } else {
        qos::best_effort(t.qos.depth as usize)
    };
    let mut p = base.durability(if t.qos.transient_local {
        Durability::TransientLocal
    } else {
        Durability::Volatile
    });
    // The reader keeps more than the writer so a burst is not dropped here.
    p = p.history(History::KeepLast {
        depth: t.qos.depth.max(100) as usize,
    });
    p
}

fn ns(t: Timestamp) -> u64 {
    let ticks = t.to_ticks();
    (ticks >> 32) * 1_000_000_000 + (((ticks & 0xFFFF_FFFF) * 1_000_000_000) >> 32)
}

fn now_ns() -> u64 {
    SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .map(|d| d.as_nanos() as u64)
        .unwrap_or(0)
}

struct Opts {
    output: PathBuf,
    flush: Duration,
}

fn usage() -> String {
    "usage: hgq_record -o FILE.mcap [--flush-s SECONDS] [--ros-args ...]".to_string()
}

fn parse(user: &[String]) -> Result<Opts, String> {
    let mut output = None;
    let mut flush = Duration::from_secs(1);
    let mut it = user.iter().skip(1);
    while let Some(a) = it.next() {
        match a.as_str() {
            "-o" | "--output" => output = it.next().map(PathBuf::from),
            "--flush-s" => {
                let v = it.next().ok_or_else(usage)?;
                let s: f64 = v
                    .parse()
                    .map_err(|_| format!("--flush-s {v}: not a number"))?;
                if !(s > 0.0 && s.is_finite()) {
                    return Err(format!("--flush-s {v}: must be > 0"));
                }
                flush = Duration::from_secs_f64(s);
            }
            "-h" | "--help" => return Err(usage()),
            other => return Err(format!("unknown argument {other:?}\n{}", usage())),
        }
    }
    Ok(Opts {
        output: output.ok_or_else(usage)?,
        flush,
    })
}

async fn run() -> Result<(), String> {
    let node = HgqNode::builder("hgq_record")
        .args(std::env::args())
        .build()
        .map_err(|e| e.to_string())?;
    let opts = parse(node.user_args())?;
    let log = node.logger().clone();
    let mut rec = McapRecorder::create(&opts.output, TOPICS).map_err(|e| e.to_string())?;

    let participant = node.domain_participant().map_err(|e| e.to_string())?;
    let subscriber = participant
        .create_subscriber(&QosPolicies::qos_none())
        .map_err(|e| format!("subscriber: {e:?}"))?;
    let mut readers = Vec::new();
    for t in TOPICS {
        let p = profile(t);
        let topic = node
            .dds_topic(t.name, t.type_name, &p)
            .map_err(|e| format!("{}: {e}", t.name))?;
        let r = subscriber
            .create_simple_datareader_no_key::<RawMsg, RawAdapter>(
                &topic,
                Some(QosPolicies::from(&p)),
            )
            .map_err(|e| format!("{}: reader: {e:?}", t.name))?;
        readers.push((t.name, r));
    }
    // The node keeps the participant; a clone of it here would outlive
    // `node.close()` and delay the participant's leaving until `run` returns.
    drop(participant);
    type Item = (&'static str, Result<(RawMsg, Option<Timestamp>), String>);
    let streams: Vec<Pin<Box<dyn Stream<Item = Item> + '_>>> = readers
        .iter()
        .map(|(name, r)| {
            let name: &'static str = name;
            let s = r.as_async_stream().map(move |m| {
                (
                    name,
                    m.map(|dcc| {
                        let ts = dcc.source_timestamp();
                        (dcc.into_value(), ts)
                    })
                    .map_err(|e| format!("{e:?}")),
                )
            });
            Box::pin(s) as Pin<Box<dyn Stream<Item = Item> + '_>>
        })
        .collect();
    let mut all = select_all(streams);
    log.info(format!(
        "recording {} topics to {}",
        TOPICS.len(),
        opts.output.display()
    ));
    let mut flush = tokio::time::interval(opts.flush);
    let start = std::time::Instant::now();
    let mut read_errors = 0u64;
    let why = loop {
        tokio::select! {
            why = node.shutdown().wait() => break why,
            _ = flush.tick() => {
                if let Err(e) = rec.flush() {
                    return Err(format!("{}: {e}", opts.output.display()));
                }
            }
            Some((topic, m)) = all.next() => match m {
                Ok((m, src)) => {
                    let log_time = now_ns();
                    let pub_time = src.map(ns).unwrap_or(log_time);
                    if let Err(e) = rec.write(topic, log_time, pub_time, &m.to_cdr()) {
                        return Err(format!("{}: {e}", opts.output.display()));
                    }
                }
                Err(e) => {
                    read_errors += 1;
                    if read_errors == 1 {
                        log.warn(format!("{topic}: read error {e} (further ones counted)"));
                    }
                }
            },
        }
    };
    drop(all);
    let counts = rec
        .finish()
        .map_err(|e| format!("{}: {e}", opts.output.display()))?;
    let total: u64 = counts.values().sum();
    let size = std::fs::metadata(&opts.output)
        .map(|m| m.len())
        .unwrap_or(0);
    println!(
        "hgq_record: {why}: wrote {} ({total} messages, {size} bytes, {:.1} s, {read_errors} read errors)",
        opts.output.display(),
        start.elapsed().as_secs_f64()
    );
    for (topic, n) in &counts {
        println!("  {topic:<22} {n}");
    }
    // The readers and their subscriber go before the node ([`HgqNode::close`]):
    // made on the participant directly, they do not keep it alive.
    drop(readers);
    drop(subscriber);
    node.close().await;
    Ok(())
}

#[tokio::main]
async fn main() {
    if let Err(e) = run().await {
        eprintln!("hgq_record: {e}");
        std::process::exit(1);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn samples_over_the_limit_are_not_copied() {
        let le = RepresentationIdentifier::CDR_LE;
        let small = RawDecoder.decode_bytes(&[1, 2, 3], le).unwrap();
        assert_eq!(small.to_cdr(), [0, 1, 0, 0, 1, 2, 3]);
        let big = vec![0u8; MAX_SAMPLE + 1];
        match RawDecoder.decode_bytes(&big, le) {
            Err(e) => assert!(e.to_string().contains("not recorded"), "{e}"),
            Ok(_) => panic!("a sample over the limit was recorded"),
        }
        assert!(RawDecoder.decode_bytes(&big[..MAX_SAMPLE], le).is_ok());
    }
}
