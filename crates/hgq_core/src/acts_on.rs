//! On which maps a follower feature acts: one switch shared by the landmark
//! look ([`crate::look::LookMode`]) and the velocity feedback of the guidance
//! ([`crate::guidance::CrossTrackFeedback`]), both measured in 3D first.

use serde::{Deserialize, Serialize};

/// On which maps a feature acts (YAML: `off`, `three_d`, `always`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ActsOn {
    /// Never.
    Off,
    /// On 3D maps only.
    ThreeD,
    /// On every map.
    Always,
}

impl ActsOn {
    /// Whether the feature acts on a map of `dims` dimensions.
    pub fn acts(self, dims: usize) -> bool {
        match self {
            ActsOn::Off => false,
            ActsOn::ThreeD => dims == 3,
            ActsOn::Always => true,
        }
    }
}
