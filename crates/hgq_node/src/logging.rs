//! Logging to stdout and `/rosout`, the `log` crate bridge, and
//! [`ErrorLatch`] for "log once per cause, count the rest".
//!
//! Stdout lines look like rcutils' default:
//! `[INFO] [1712345678.123456789] [ns.node]: message`.
//! `/rosout` gets an `rcl_interfaces/msg/Log` with the ROS logger name
//! (namespace tokens and node name joined by dots, e.g. `hgq.block_planner`).

use std::collections::BTreeMap;
use std::fmt::Display;
use std::io::Write;
use std::sync::atomic::{AtomicBool, AtomicU8, Ordering};
use std::sync::{Arc, Mutex, OnceLock, RwLock};

use ros2_client::builtin_interfaces::Time;
use ros2_client::ros2::LogLevel;
use ros2_client::rosout::RosoutRaw;
use ros2_client::NodeLoggingHandle;

/// The ROS logger name of node `name` in namespace `ns` (`/a/b`, `n` → `a.b.n`).
pub fn logger_name(ns: &str, name: &str) -> String {
    ns.split('/')
        .filter(|s| !s.is_empty())
        .chain(std::iter::once(name))
        .collect::<Vec<_>>()
        .join(".")
}

fn level_str(l: LogLevel) -> &'static str {
    match l {
        LogLevel::Debug => "DEBUG",
        LogLevel::Info => "INFO",
        LogLevel::Warn => "WARN",
        LogLevel::Error => "ERROR",
        LogLevel::Fatal => "FATAL",
    }
}

fn level_from_u8(v: u8) -> LogLevel {
    match v {
        0..=10 => LogLevel::Debug,
        11..=20 => LogLevel::Info,
        21..=30 => LogLevel::Warn,
        31..=40 => LogLevel::Error,
        _ => LogLevel::Fatal,
    }
}

struct Inner {
    name: String,
    level: AtomicU8,
    stdout: AtomicBool,
    rosout: Mutex<Option<NodeLoggingHandle>>,
}

/// A node's logger: cheap to clone, usable from any thread or task.
#[derive(Clone)]
pub struct Logger {
    inner: Arc<Inner>,
}

impl std::fmt::Debug for Logger {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Logger")
            .field("name", &self.inner.name)
            .finish()
    }
}

impl Logger {
    /// A logger printing to stdout only (until [`Self::attach_rosout`]).
    pub fn new(name: &str, level: LogLevel) -> Logger {
        Logger {
            inner: Arc::new(Inner {
                name: name.to_string(),
                level: AtomicU8::new(level as u8),
                stdout: AtomicBool::new(true),
                rosout: Mutex::new(None),
            }),
        }
    }

    /// Also publish every record on `/rosout` through `handle`.
    pub fn attach_rosout(&self, handle: NodeLoggingHandle) {
        if let Ok(mut g) = self.inner.rosout.lock() {
            *g = Some(handle);
        }
    }

    /// Stop publishing on `/rosout` (before the node goes away).
    pub fn detach_rosout(&self) {
        if let Ok(mut g) = self.inner.rosout.lock() {
            *g = None;
        }
    }

    /// Turn stdout output on or off.
    pub fn set_stdout(&self, on: bool) {
        self.inner.stdout.store(on, Ordering::Relaxed);
    }

    /// The ROS logger name.
    pub fn name(&self) -> &str {
        &self.inner.name
    }

    /// Current threshold.
    pub fn level(&self) -> LogLevel {
        level_from_u8(self.inner.level.load(Ordering::Relaxed))
    }

    /// Change the threshold.
    pub fn set_level(&self, level: LogLevel) {
        self.inner.level.store(level as u8, Ordering::Relaxed);
    }

    /// Would a record at `level` be emitted?
    pub fn enabled(&self, level: LogLevel) -> bool {
        level as u8 >= self.inner.level.load(Ordering::Relaxed)
    }

    /// Emit `msg` at `level` with source location.
    pub fn log_at(&self, level: LogLevel, msg: &str, file: &str, line: u32) {
        if !self.enabled(level) {
            return;
        }
        let now = Time::now();
        if self.inner.stdout.load(Ordering::Relaxed) {
            let nanos = now.to_nanos();
            let line_out = format!(
                "[{}] [{}.{:09}] [{}]: {}\n",
                level_str(level),
                nanos.div_euclid(1_000_000_000),
                nanos.rem_euclid(1_000_000_000),
                self.inner.name,
                msg
            );
            let mut out = std::io::stdout().lock();
            let _ = out.write_all(line_out.as_bytes());
            let _ = out.flush();
        }
        if let Ok(g) = self.inner.rosout.lock() {
            if let Some(h) = g.as_ref() {
                h.rosout_raw(now, level, &self.inner.name, msg, file, "", line);
            }
        }
    }

    /// Emit at `level` without source location.
    pub fn log(&self, level: LogLevel, msg: impl Display) {
        if self.enabled(level) {
            self.log_at(level, &msg.to_string(), "", 0);
        }
    }

    /// Debug record.
    pub fn debug(&self, msg: impl Display) {
        self.log(LogLevel::Debug, msg)
    }
    /// Info record.
    pub fn info(&self, msg: impl Display) {
        self.log(LogLevel::Info, msg)
    }
    /// Warning record.
    pub fn warn(&self, msg: impl Display) {
        self.log(LogLevel::Warn, msg)
    }
    /// Error record.
    pub fn error(&self, msg: impl Display) {
        self.log(LogLevel::Error, msg)
    }
    /// Fatal record.
    pub fn fatal(&self, msg: impl Display) {
        self.log(LogLevel::Fatal, msg)
    }
}

// ---------------------------------------------------------------------------
// `log` crate bridge

struct Bridge {
    node: RwLock<Option<Logger>>,
    external: AtomicU8,
    repeats: Mutex<Repeats>,
}

/// Library messages printed per kind (target and the message's first words):
/// the first [`Repeats::FREE`], then one per [`Repeats::EVERY`] with the count
/// of those left out, so a peer that makes RustDDS log at message rate (an
/// unauthenticated participant sending to a secure one: one error per datagram)
/// cannot flood the node's log.
#[derive(Default)]
struct Repeats {
    kinds: BTreeMap<String, (u64, std::time::Instant, u64)>,
}

impl Repeats {
    const FREE: u64 = 3;
    const EVERY: std::time::Duration = std::time::Duration::from_secs(10);
    const MAX_KINDS: usize = 512;

    /// Whether to print this one, and how many of its kind were left out since.
    fn admit(&mut self, target: &str, msg: &str) -> Option<u64> {
        let head: String = msg
            .chars()
            .filter(|c| !c.is_ascii_hexdigit())
            .take(48)
            .collect();
        let key = format!("{target} {head}");
        let now = std::time::Instant::now();
        if self.kinds.len() >= Self::MAX_KINDS && !self.kinds.contains_key(&key) {
            self.kinds.clear();
        }
        let e = self.kinds.entry(key).or_insert((0, now, 0));
        e.0 += 1;
        if e.0 <= Self::FREE || now.duration_since(e.1) >= Self::EVERY {
            e.1 = now;
            let left_out = e.2;
            e.2 = 0;
            Some(left_out)
        } else {
            e.2 += 1;
            None
        }
    }
}

static BRIDGE: OnceLock<Bridge> = OnceLock::new();

const EXTERNAL_TARGETS: &[&str] = &["rustdds", "ros2_client", "mio", "polling", "async_io"];

/// Known harmless library messages, shown only at debug level: the ROS_DISTRO
/// hint, RustDDS fragmentation notes, and the `/clock` type clash between
/// ros2-client's internal `builtin_interfaces/Time` reader and our
/// `rosgraph_msgs/Clock` one.
fn is_noise(target: &str, msg: &std::fmt::Arguments) -> bool {
    if target.starts_with("ros2_client::distributions")
        || target.starts_with("rustdds::network::udp_sender")
    {
        return true;
    }
    if target.starts_with("rustdds::rtps::dp_event_loop") {
        // Secure mode: a participant's own builtin endpoints seen as a remote.
        let m = msg.to_string();
        if m.contains("have incompatible security, ignoring the remote") {
            let prefixes: Vec<&str> = m
                .split("GUID {")
                .skip(1)
                .filter_map(|p| p.split_whitespace().next())
                .collect();
            return prefixes.len() == 2 && prefixes[0] == prefixes[1];
        }
    }
    if target.starts_with("rustdds::discovery") {
        let m = msg.to_string();
        return m.contains("Inconsistent topic update")
            && m.contains("rosgraph_msgs::msg::dds_::Clock_")
            && m.contains("builtin_interfaces::msg::dds_::Time_");
    }
    false
}

fn to_ros(l: log::Level) -> LogLevel {
    match l {
        log::Level::Error => LogLevel::Error,
        log::Level::Warn => LogLevel::Warn,
        log::Level::Info => LogLevel::Info,
        log::Level::Debug | log::Level::Trace => LogLevel::Debug,
    }
}

impl log::Log for Bridge {
    fn enabled(&self, _m: &log::Metadata) -> bool {
        true
    }

    fn log(&self, r: &log::Record) {
        let level = to_ros(r.level());
        let target = r.target();
        let external = EXTERNAL_TARGETS
            .iter()
            .any(|t| target == *t || target.starts_with(&format!("{t}::")));
        let Ok(node) = self.node.read() else { return };
        let level = if external && is_noise(target, r.args()) {
            LogLevel::Debug
        } else {
            level
        };
        if external {
            // Library chatter: stdout only, own threshold (default warn).
            if level as u8 >= self.external.load(Ordering::Relaxed) {
                let msg = r.args().to_string();
                let admitted = match self.repeats.lock() {
                    Ok(mut g) => g.admit(target, &msg),
                    Err(_) => Some(0),
                };
                let Some(left_out) = admitted else { return };
                let name = node
                    .as_ref()
                    .map(|n| n.name().to_string())
                    .unwrap_or_default();
                let more = if left_out > 0 {
                    format!(" ({left_out} more like this not shown)")
                } else {
                    String::new()
                };
                let mut out = std::io::stdout().lock();
                let _ = writeln!(
                    out,
                    "[{}] [{name}] [{target}]: {msg}{more}",
                    level_str(level),
                );
            }
            return;
        }
        match node.as_ref() {
            Some(l) => {
                if l.enabled(level) {
                    l.log_at(
                        level,
                        &r.args().to_string(),
                        r.file().unwrap_or(""),
                        r.line().unwrap_or(0),
                    )
                }
            }
            None => {
                let mut out = std::io::stdout().lock();
                let _ = writeln!(out, "[{}] [{target}]: {}", level_str(level), r.args());
            }
        }
    }

    fn flush(&self) {
        let _ = std::io::stdout().flush();
    }
}

/// Route the `log` crate's macros (`log::info!` ...) to `logger` (stdout and
/// `/rosout`); records from rustdds/ros2-client go to stdout only, at
/// `external_level` and above. Safe to call more than once (the last logger wins).
pub fn install_log_bridge(logger: &Logger, external_level: LogLevel) {
    let bridge = BRIDGE.get_or_init(|| Bridge {
        node: RwLock::new(None),
        external: AtomicU8::new(LogLevel::Warn as u8),
        repeats: Mutex::new(Repeats::default()),
    });
    if let Ok(mut g) = bridge.node.write() {
        *g = Some(logger.clone());
    }
    bridge
        .external
        .store(external_level as u8, Ordering::Relaxed);
    // Fails harmlessly if another logger (or we) was installed before.
    let _ = log::set_logger(bridge);
    log::set_max_level(log::LevelFilter::Debug);
}

/// Detach the bridge from its node logger (records then go to stdout only).
pub fn uninstall_log_bridge() {
    if let Some(b) = BRIDGE.get() {
        if let Ok(mut g) = b.node.write() {
            *g = None;
        }
    }
}

// ---------------------------------------------------------------------------
// ErrorLatch

/// What an [`ErrorLatch`] knows about one cause.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct LatchEntry {
    /// How many times it was reported since it was last cleared.
    pub count: u64,
    /// The message of the latest report.
    pub last_message: String,
}

/// Logs a problem once per cause (`key`), then only counts repeats; a
/// [`clear`](ErrorLatch::clear) logs the recovery with the count. Use it for
/// bad input that would otherwise flood the log at message rate.
///
/// ```
/// # use hgq_node::logging::{Logger, ErrorLatch};
/// # use ros2_client::ros2::LogLevel;
/// let latch = ErrorLatch::new(Logger::new("doc", LogLevel::Fatal));
/// for _ in 0..100 { latch.report("odom_nan", "odometry contains NaN"); }
/// assert_eq!(latch.count("odom_nan"), 100);
/// ```
#[derive(Debug)]
pub struct ErrorLatch {
    logger: Logger,
    level: LogLevel,
    entries: Mutex<BTreeMap<String, LatchEntry>>,
}

/// Same thing, named for its use on non-error conditions.
pub type LogOnce = ErrorLatch;

impl ErrorLatch {
    /// A latch logging first reports as warnings through `logger`.
    pub fn new(logger: Logger) -> ErrorLatch {
        ErrorLatch {
            logger,
            level: LogLevel::Warn,
            entries: Mutex::new(BTreeMap::new()),
        }
    }

    /// Use `level` for first reports.
    pub fn with_level(mut self, level: LogLevel) -> ErrorLatch {
        self.level = level;
        self
    }

    /// Report `key` happening; logs only the first time (since the last
    /// clear). Returns the count including this report.
    pub fn report(&self, key: &str, msg: impl Display) -> u64 {
        let msg = msg.to_string();
        let count = {
            let Ok(mut m) = self.entries.lock() else {
                return 0;
            };
            let e = m.entry(key.to_string()).or_insert(LatchEntry {
                count: 0,
                last_message: String::new(),
            });
            e.count += 1;
            e.last_message.clone_from(&msg);
            e.count
        };
        if count == 1 {
            self.logger.log(
                self.level,
                format!("{msg} [{key}; logged once, repeats are counted]"),
            );
        }
        count
    }

    /// How often `key` was reported since it was last cleared.
    pub fn count(&self, key: &str) -> u64 {
        self.entries
            .lock()
            .ok()
            .and_then(|m| m.get(key).map(|e| e.count))
            .unwrap_or(0)
    }

    /// The cause went away: forget it, log the total at info, return it.
    pub fn clear(&self, key: &str) -> Option<u64> {
        let removed = self.entries.lock().ok()?.remove(key)?;
        self.logger.info(format!(
            "{key} resolved after {} occurrence(s)",
            removed.count
        ));
        Some(removed.count)
    }

    /// All active causes (for diagnostics).
    pub fn active(&self) -> Vec<(String, LatchEntry)> {
        self.entries
            .lock()
            .map(|m| m.iter().map(|(k, v)| (k.clone(), v.clone())).collect())
            .unwrap_or_default()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn library_repeats_are_limited() {
        let mut r = Repeats::default();
        let t = "rustdds::rtps::message_receiver";
        let m = |g: &str| format!("Received an unprotected message for GUID {g}");
        let shown: Vec<Option<u64>> = (0..100)
            .map(|i| r.admit(t, &m(&format!("{i:x}"))))
            .collect();
        assert_eq!(shown.iter().filter(|s| s.is_some()).count(), 3);
        assert_eq!(&shown[..3], &[Some(0), Some(0), Some(0)]);
        // Another kind is counted apart.
        assert_eq!(r.admit(t, "Could not find decode key materials"), Some(0));
        // After EVERY the next one is shown with the count left out.
        r.kinds.values_mut().for_each(|e| e.1 -= Repeats::EVERY);
        assert_eq!(r.admit(t, &m("ff")), Some(97));
    }

    #[test]
    fn own_builtin_endpoints_are_noise() {
        let own = format_args!("Local reader GUID {{c7d6 EntityId::SPDP}} and remote writer GUID {{c7d6 EntityId::SPDP}} have incompatible security, ignoring the remote.").to_string();
        let other = format_args!("Local reader GUID {{c7d6 EntityId::SPDP}} and remote writer GUID {{ab12 EntityId::SPDP}} have incompatible security, ignoring the remote.").to_string();
        assert!(is_noise(
            "rustdds::rtps::dp_event_loop",
            &format_args!("{own}")
        ));
        assert!(!is_noise(
            "rustdds::rtps::dp_event_loop",
            &format_args!("{other}")
        ));
    }

    #[test]
    fn names() {
        assert_eq!(logger_name("/", "n"), "n");
        assert_eq!(logger_name("/a/b", "n"), "a.b.n");
    }

    #[test]
    fn levels() {
        let l = Logger::new("t", LogLevel::Warn);
        assert!(!l.enabled(LogLevel::Info));
        assert!(l.enabled(LogLevel::Warn));
        assert!(l.enabled(LogLevel::Fatal));
        l.set_level(LogLevel::Debug);
        assert!(l.enabled(LogLevel::Debug));
        assert_eq!(l.level(), LogLevel::Debug);
    }

    #[test]
    fn latch_counts_and_clears() {
        let latch = ErrorLatch::new(Logger::new("t", LogLevel::Fatal)).with_level(LogLevel::Error);
        assert_eq!(latch.report("a", "x"), 1);
        assert_eq!(latch.report("a", "y"), 2);
        assert_eq!(latch.report("b", "z"), 1);
        assert_eq!(latch.count("a"), 2);
        assert_eq!(latch.count("nope"), 0);
        let active = latch.active();
        assert_eq!(active.len(), 2);
        assert_eq!(active[0].1.last_message, "y");
        assert_eq!(latch.clear("a"), Some(2));
        assert_eq!(latch.clear("a"), None);
        assert_eq!(latch.report("a", "again"), 1);
    }
}
