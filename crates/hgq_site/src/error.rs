//! The error of a scenario file that cannot be used: every variant names the key
//! (or the file) at fault.

use hgq_core::{BlockError, ParamError, WorldError};
use thiserror::Error;

/// A scenario file (or its site keys) that cannot be used; every variant names the
/// key.
#[derive(Debug, Error)]
pub enum SiteError {
    /// Not YAML, an unknown key, a missing key or a value of the wrong type. The
    /// message is the parser's, which names the key path (`vehicle: unknown field
    /// `max_sped``, `missing field `dims``) and the line.
    #[error("{0}")]
    Parse(String),
    /// A value out of its range.
    #[error("{key}: {problem}")]
    Invalid { key: String, problem: String },
    /// The file could not be read (missing, unreadable, not a regular file).
    #[error("{path}: {source}")]
    Io {
        path: String,
        #[source]
        source: std::io::Error,
    },
}

impl SiteError {
    /// A value out of its range: `key: problem`.
    pub fn invalid(key: impl Into<String>, problem: impl Into<String>) -> SiteError {
        SiteError::Invalid {
            key: key.into(),
            problem: problem.into(),
        }
    }

    /// The key at fault, for [`SiteError::Invalid`].
    pub fn key(&self) -> Option<&str> {
        match self {
            SiteError::Invalid { key, .. } => Some(key),
            _ => None,
        }
    }
}

/// `msg` without a leading `key: ` (the library errors name their key themselves).
fn strip(key: &str, msg: String) -> String {
    msg.strip_prefix(&format!("{key}: "))
        .map(str::to_string)
        .unwrap_or(msg)
}

impl From<WorldError> for SiteError {
    fn from(e: WorldError) -> Self {
        let key = match &e {
            WorldError::Dims(_) => "dims",
            WorldError::Length { key, .. }
            | WorldError::NotPositive { key, .. }
            | WorldError::OutsideMap { key, .. }
            | WorldError::InsideObstacle { key, .. }
            | WorldError::TooLarge { key, .. } => key,
        };
        SiteError::invalid(key, strip(key, e.to_string()))
    }
}

impl From<BlockError> for SiteError {
    fn from(e: BlockError) -> Self {
        SiteError::invalid("blocks", strip("blocks", e.to_string()))
    }
}

impl From<ParamError> for SiteError {
    fn from(e: ParamError) -> Self {
        SiteError::invalid(format!("hgq.{}", e.key), e.problem)
    }
}
