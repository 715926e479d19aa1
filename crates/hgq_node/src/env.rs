//! The ROS 2 environment variables that select the DDS domain and how far
//! discovery reaches, read the way ROS 2 Jazzy reads them.
//!
//! | variable | values | effect |
//! |---|---|---|
//! | `ROS_DOMAIN_ID` | unset/empty → 0; an integer in `0..=232` | DDS domain |
//! | `ROS_AUTOMATIC_DISCOVERY_RANGE` | unset/empty/`SYSTEM_DEFAULT` → `SUBNET`; `SUBNET`, `LOCALHOST`, `OFF` | see [`DiscoveryRange`] |
//! | `ROS_LOCALHOST_ONLY` (deprecated) | `1` → `LOCALHOST` (wins over the range variable, as in Jazzy) | |
//! | `ROS_STATIC_PEERS` | not supported by RustDDS: a warning is returned when set | |
//! | `ROS_SECURITY_ENABLE`, `ROS_SECURITY_KEYSTORE`, `ROS_SECURITY_ENCLAVE_OVERRIDE`, `ROS_SECURITY_STRATEGY` | see [`crate::security`] | secure mode |
//!
//! Bad values are errors naming the variable, never silently a default.

use std::net::{IpAddr, Ipv4Addr};

/// Largest domain id ROS 2 accepts on Linux (ports beyond it overflow).
pub const MAX_DOMAIN_ID: u16 = 232;

/// How far automatic discovery reaches (`ROS_AUTOMATIC_DISCOVERY_RANGE`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum DiscoveryRange {
    /// Default: every network interface, multicast discovery (RustDDS default).
    Subnet,
    /// Only the loopback interface: RustDDS `with_only_networks([127.0.0.1])`,
    /// so multicast joins/sends and advertised locators are loopback only.
    Localhost,
    /// No discovery with other processes, like ROS's `OFF`: RustDDS gets an
    /// empty interface list (no multicast, no advertised unicast locator) and
    /// `same_host_loopback(false)` (no SPDP to the localhost well-known ports).
    /// Entities of the same participant still talk to each other.
    Off,
}

impl DiscoveryRange {
    /// The interface filter handed to RustDDS `with_only_networks`, if any.
    pub fn only_networks(self) -> Option<Vec<IpAddr>> {
        match self {
            DiscoveryRange::Subnet => None,
            DiscoveryRange::Localhost => Some(vec![IpAddr::V4(Ipv4Addr::LOCALHOST)]),
            DiscoveryRange::Off => Some(Vec::new()),
        }
    }
}

/// What the ROS environment asks for.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct RosEnv {
    /// DDS domain id, `0..=232`.
    pub domain_id: u16,
    /// Discovery range.
    pub discovery_range: DiscoveryRange,
    /// Non-fatal remarks (deprecated or unsupported variables) to log.
    pub warnings: Vec<String>,
    /// Secure mode (`ROS_SECURITY_*`, [`crate::security`]), `None` when off.
    pub security: Option<crate::security::SecurityEnv>,
}

/// A bad ROS environment variable.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum EnvError {
    /// `ROS_DOMAIN_ID` is not an integer in `0..=232`.
    #[error("ROS_DOMAIN_ID={0:?} is not an integer in 0..=232")]
    DomainId(String),
    /// `ROS_AUTOMATIC_DISCOVERY_RANGE` has an unknown value.
    #[error(
        "ROS_AUTOMATIC_DISCOVERY_RANGE={0:?} is not one of SUBNET, LOCALHOST, OFF, SYSTEM_DEFAULT"
    )]
    DiscoveryRange(String),
    /// `ROS_LOCALHOST_ONLY` is neither 0 nor 1.
    #[error("ROS_LOCALHOST_ONLY={0:?} is neither 0 nor 1")]
    LocalhostOnly(String),
    /// A bad `ROS_SECURITY_*` variable.
    #[error(transparent)]
    Security(#[from] crate::security::SecurityError),
}

impl RosEnv {
    /// Read the process environment.
    pub fn from_env() -> Result<RosEnv, EnvError> {
        RosEnv::from_lookup(|k| std::env::var(k).ok())
    }

    /// Read through `lookup` (variable name → value); pure, for tests.
    pub fn from_lookup(lookup: impl Fn(&str) -> Option<String>) -> Result<RosEnv, EnvError> {
        let get = |k: &str| {
            lookup(k)
                .map(|v| v.trim().to_string())
                .filter(|v| !v.is_empty())
        };
        let mut warnings = Vec::new();

        let domain_id = match get("ROS_DOMAIN_ID") {
            None => 0,
            Some(v) => match v.parse::<u16>() {
                Ok(id) if id <= MAX_DOMAIN_ID => id,
                _ => return Err(EnvError::DomainId(v)),
            },
        };

        let mut discovery_range = match get("ROS_AUTOMATIC_DISCOVERY_RANGE").as_deref() {
            None | Some("SYSTEM_DEFAULT") | Some("SUBNET") => DiscoveryRange::Subnet,
            Some("LOCALHOST") => DiscoveryRange::Localhost,
            Some("OFF") => DiscoveryRange::Off,
            Some(other) => return Err(EnvError::DiscoveryRange(other.to_string())),
        };

        match get("ROS_LOCALHOST_ONLY").as_deref() {
            None | Some("0") => {}
            Some("1") => {
                warnings.push(
                    "ROS_LOCALHOST_ONLY is deprecated; use ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST"
                        .to_string(),
                );
                if get("ROS_AUTOMATIC_DISCOVERY_RANGE").is_some()
                    && discovery_range != DiscoveryRange::Localhost
                {
                    warnings.push(
                        "ROS_LOCALHOST_ONLY=1 overrides ROS_AUTOMATIC_DISCOVERY_RANGE".to_string(),
                    );
                }
                discovery_range = DiscoveryRange::Localhost;
            }
            Some(other) => return Err(EnvError::LocalhostOnly(other.to_string())),
        }

        if get("ROS_STATIC_PEERS").is_some() {
            warnings
                .push("ROS_STATIC_PEERS is not supported by RustDDS and is ignored".to_string());
        }

        let security = crate::security::from_lookup(&lookup)?;

        Ok(RosEnv {
            domain_id,
            discovery_range,
            warnings,
            security,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::collections::HashMap;

    fn env(pairs: &[(&str, &str)]) -> Result<RosEnv, EnvError> {
        let m: HashMap<String, String> = pairs
            .iter()
            .map(|(k, v)| (k.to_string(), v.to_string()))
            .collect();
        RosEnv::from_lookup(move |k| m.get(k).cloned())
    }

    #[test]
    fn defaults() {
        let e = env(&[]).unwrap();
        assert_eq!(e.domain_id, 0);
        assert_eq!(e.discovery_range, DiscoveryRange::Subnet);
        assert!(e.warnings.is_empty());
        assert_eq!(e.discovery_range.only_networks(), None);
    }

    #[test]
    fn domain_id_values() {
        assert_eq!(env(&[("ROS_DOMAIN_ID", "42")]).unwrap().domain_id, 42);
        assert_eq!(env(&[("ROS_DOMAIN_ID", " 7 ")]).unwrap().domain_id, 7);
        assert_eq!(env(&[("ROS_DOMAIN_ID", "")]).unwrap().domain_id, 0);
        assert_eq!(env(&[("ROS_DOMAIN_ID", "232")]).unwrap().domain_id, 232);
        for bad in ["233", "-1", "abc", "1.5", "99999", "0x10"] {
            let e = env(&[("ROS_DOMAIN_ID", bad)]).unwrap_err();
            assert_eq!(e, EnvError::DomainId(bad.to_string()));
            assert!(e.to_string().contains("ROS_DOMAIN_ID"));
        }
    }

    #[test]
    fn discovery_range_values() {
        let r = |v| env(&[("ROS_AUTOMATIC_DISCOVERY_RANGE", v)]).map(|e| e.discovery_range);
        assert_eq!(r("SUBNET"), Ok(DiscoveryRange::Subnet));
        assert_eq!(r("SYSTEM_DEFAULT"), Ok(DiscoveryRange::Subnet));
        assert_eq!(r(""), Ok(DiscoveryRange::Subnet));
        assert_eq!(r("LOCALHOST"), Ok(DiscoveryRange::Localhost));
        assert_eq!(r("OFF"), Ok(DiscoveryRange::Off));
        assert!(matches!(r("localhost"), Err(EnvError::DiscoveryRange(_))));
        assert!(matches!(r("LAN"), Err(EnvError::DiscoveryRange(_))));
        assert_eq!(
            DiscoveryRange::Localhost.only_networks(),
            Some(vec![IpAddr::V4(Ipv4Addr::LOCALHOST)])
        );
        assert_eq!(DiscoveryRange::Off.only_networks(), Some(vec![]));
    }

    #[test]
    fn legacy_localhost_only() {
        let e = env(&[("ROS_LOCALHOST_ONLY", "1")]).unwrap();
        assert_eq!(e.discovery_range, DiscoveryRange::Localhost);
        assert_eq!(e.warnings.len(), 1);
        let e = env(&[("ROS_LOCALHOST_ONLY", "0")]).unwrap();
        assert_eq!(e.discovery_range, DiscoveryRange::Subnet);
        let e = env(&[
            ("ROS_LOCALHOST_ONLY", "1"),
            ("ROS_AUTOMATIC_DISCOVERY_RANGE", "SUBNET"),
        ])
        .unwrap();
        assert_eq!(e.discovery_range, DiscoveryRange::Localhost);
        assert_eq!(e.warnings.len(), 2);
        assert!(matches!(
            env(&[("ROS_LOCALHOST_ONLY", "yes")]),
            Err(EnvError::LocalhostOnly(_))
        ));
    }

    #[test]
    fn static_peers_warns() {
        let e = env(&[("ROS_STATIC_PEERS", "10.0.0.1")]).unwrap();
        assert_eq!(e.warnings.len(), 1);
    }
}
