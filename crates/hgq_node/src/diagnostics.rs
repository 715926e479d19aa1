//! `/diagnostics` (diagnostic_msgs/DiagnosticArray, reliable) for every node.
//!
//! Status names follow the ROS convention `"<node>: <component>"`, and the
//! hardware id is the node's fully qualified name.

use hgq_msgs::diagnostic_msgs::{DiagnosticArray, DiagnosticStatus, KeyValue};
use hgq_msgs::std_msgs::Header;

use crate::logging::ErrorLatch;
use crate::node::{Clock, HgqNode, NodeError, Publisher};

/// Diagnostic level (`DiagnosticStatus.level`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
pub enum DiagLevel {
    /// Everything fine.
    Ok,
    /// Degraded.
    Warn,
    /// Failing.
    Error,
    /// No recent information.
    Stale,
}

impl DiagLevel {
    /// The wire byte.
    pub fn byte(self) -> u8 {
        match self {
            DiagLevel::Ok => DiagnosticStatus::OK,
            DiagLevel::Warn => DiagnosticStatus::WARN,
            DiagLevel::Error => DiagnosticStatus::ERROR,
            DiagLevel::Stale => DiagnosticStatus::STALE,
        }
    }
}

/// Publishes this node's statuses on `/diagnostics`.
pub struct Diagnostics {
    publisher: Publisher<DiagnosticArray>,
    node_name: String,
    hardware_id: String,
    clock: Clock,
}

impl Diagnostics {
    /// A `/diagnostics` publisher (remappable) for `node`.
    pub fn new(node: &HgqNode) -> Result<Diagnostics, NodeError> {
        Ok(Diagnostics {
            publisher: node.publisher("/diagnostics", crate::qos::diagnostics())?,
            node_name: node.name().to_string(),
            hardware_id: node.fully_qualified_name().to_string(),
            clock: node.clock().clone(),
        })
    }

    /// A status named `"<node>: <name>"` with key-values.
    pub fn status<K: Into<String>, V: ToString>(
        &self,
        level: DiagLevel,
        name: &str,
        message: &str,
        values: impl IntoIterator<Item = (K, V)>,
    ) -> DiagnosticStatus {
        DiagnosticStatus {
            level: level.byte(),
            name: format!("{}: {name}", self.node_name),
            message: message.to_string(),
            hardware_id: self.hardware_id.clone(),
            values: values
                .into_iter()
                .map(|(k, v)| KeyValue::new(k, v.to_string()))
                .collect(),
        }
    }

    /// A status summarising an [`ErrorLatch`]: WARN listing each active cause
    /// with its count and last message, or OK when none is active.
    pub fn latch_status(&self, name: &str, latch: &ErrorLatch) -> DiagnosticStatus {
        let active = latch.active();
        let (level, msg) = if active.is_empty() {
            (DiagLevel::Ok, "no input errors".to_string())
        } else {
            (
                DiagLevel::Warn,
                format!("{} active input error cause(s)", active.len()),
            )
        };
        self.status(
            level,
            name,
            &msg,
            active
                .into_iter()
                .map(|(k, e)| (k, format!("{} x: {}", e.count, e.last_message))),
        )
    }

    /// Publish `statuses` as one stamped array.
    pub fn publish(&self, statuses: Vec<DiagnosticStatus>) -> Result<(), NodeError> {
        let msg = DiagnosticArray {
            header: Header::new("", self.clock.stamp()),
            status: statuses,
        };
        self.publisher
            .publish(msg)
            .map_err(|e| NodeError::Dds(format!("publish /diagnostics: {e:?}")))
    }

    /// Publish a single status.
    pub fn publish_one<K: Into<String>, V: ToString>(
        &self,
        level: DiagLevel,
        name: &str,
        message: &str,
        values: impl IntoIterator<Item = (K, V)>,
    ) -> Result<(), NodeError> {
        self.publish(vec![self.status(level, name, message, values)])
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn level_bytes() {
        assert_eq!(DiagLevel::Ok.byte(), 0);
        assert_eq!(DiagLevel::Warn.byte(), 1);
        assert_eq!(DiagLevel::Error.byte(), 2);
        assert_eq!(DiagLevel::Stale.byte(), 3);
    }
}
