//! `diagnostic_msgs`: the `/diagnostics` topic.

use crate::std_msgs::Header;
use serde::{Deserialize, Serialize};

/// `diagnostic_msgs/KeyValue`: one named value.
#[derive(Serialize, Deserialize, Clone, Debug, PartialEq, Eq, Default, Hash)]
pub struct KeyValue {
    /// `string key`.
    pub key: String,
    /// `string value`.
    pub value: String,
}

impl KeyValue {
    /// A key-value pair.
    pub fn new(key: impl Into<String>, value: impl Into<String>) -> Self {
        Self {
            key: key.into(),
            value: value.into(),
        }
    }
}

/// `diagnostic_msgs/DiagnosticStatus`: the state of one component.
#[derive(Serialize, Deserialize, Clone, Debug, PartialEq, Eq, Default, Hash)]
pub struct DiagnosticStatus {
    /// `byte level`: one of [`Self::OK`], [`Self::WARN`], [`Self::ERROR`], [`Self::STALE`].
    pub level: u8,
    /// `string name`.
    pub name: String,
    /// `string message`.
    pub message: String,
    /// `string hardware_id`.
    pub hardware_id: String,
    /// `KeyValue[] values`.
    pub values: Vec<KeyValue>,
}

impl DiagnosticStatus {
    /// `byte OK=0`.
    pub const OK: u8 = 0;
    /// `byte WARN=1`.
    pub const WARN: u8 = 1;
    /// `byte ERROR=2`.
    pub const ERROR: u8 = 2;
    /// `byte STALE=3`.
    pub const STALE: u8 = 3;
}

/// `diagnostic_msgs/DiagnosticArray`: the statuses one publisher reports at once.
#[derive(Serialize, Deserialize, Clone, Debug, PartialEq, Eq, Default, Hash)]
pub struct DiagnosticArray {
    /// `std_msgs/Header header`.
    pub header: Header,
    /// `DiagnosticStatus[] status`.
    pub status: Vec<DiagnosticStatus>,
}

crate::ros_type!("diagnostic_msgs":
    KeyValue => "KeyValue",
    DiagnosticStatus => "DiagnosticStatus",
    DiagnosticArray => "DiagnosticArray",
);
