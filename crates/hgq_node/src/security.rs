//! Secure mode: DDS Security (OMG DDS Security 1.1 builtin plugins, through
//! RustDDS) for every node, configured the ROS 2 way.
//!
//! | variable / argument | values | effect |
//! |---|---|---|
//! | `ROS_SECURITY_ENABLE` | unset/empty/`false` → off; `true` → on | secure mode |
//! | `ROS_SECURITY_KEYSTORE` | a directory (`launch_scripts/make_keystore.sh DIR`) | required when on |
//! | `ROS_SECURITY_ENCLAVE_OVERRIDE` | an enclave, e.g. `/block_planner` | wins over `--enclave` |
//! | `--ros-args --enclave E` (`-e E`) | an enclave | else the node's fully qualified name |
//! | `ROS_SECURITY_STRATEGY` | unset/empty/`Enforce` | `Permissive` is refused: hgq always enforces |
//!
//! The enclave's files are `<keystore>/enclaves/<enclave>/` + [`ENCLAVE_FILES`],
//! the names rmw_dds_common (and RustDDS's `with_ros_default_names`) use. A node
//! in secure mode whose enclave is missing, incomplete or refused by RustDDS
//! (bad certificate, signature, XML) stops at start with one error naming the
//! file or the reason; it never runs unsecured. A binary built without the
//! `secure` feature refuses `ROS_SECURITY_ENABLE=true` the same way.
//!
//! Differences from rcl: the default enclave is the node's fully qualified name
//! (rcl's is `/`), so one keystore serves the whole suite without arguments;
//! there is no Permissive fallback to an unsecured participant.

use std::path::{Path, PathBuf};

/// The files of an enclave directory, in the order RustDDS reads them.
pub const ENCLAVE_FILES: [&str; 6] = [
    "identity_ca.cert.pem",
    "cert.pem",
    "key.pem",
    "permissions_ca.cert.pem",
    "governance.p7s",
    "permissions.p7s",
];

/// Whether this binary can run secure (built with the `secure` feature).
pub const AVAILABLE: bool = cfg!(feature = "secure");

/// Secure mode as the environment asks for it.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct SecurityEnv {
    /// `ROS_SECURITY_KEYSTORE`.
    pub keystore: PathBuf,
    /// `ROS_SECURITY_ENCLAVE_OVERRIDE`.
    pub enclave_override: Option<String>,
}

/// A secure-mode setting or keystore that cannot be used.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum SecurityError {
    /// `ROS_SECURITY_ENABLE` is neither true nor false.
    #[error("ROS_SECURITY_ENABLE={0:?} is neither true nor false")]
    Enable(String),
    /// Secure mode without a keystore.
    #[error("ROS_SECURITY_ENABLE=true but ROS_SECURITY_KEYSTORE is not set")]
    NoKeystore,
    /// An unsupported strategy.
    #[error("ROS_SECURITY_STRATEGY={0:?}: hgq supports only Enforce (a node never runs unsecured when security is asked for)")]
    Strategy(String),
    /// A malformed enclave name.
    #[error("enclave {0:?} is not a name like /block_planner")]
    EnclaveName(String),
    /// The keystore directory does not exist.
    #[error("secure mode: keystore {0} is not a directory (make one with launch_scripts/make_keystore.sh DIR)")]
    KeystoreMissing(PathBuf),
    /// The enclave directory does not exist.
    #[error("secure mode: no enclave {enclave} in keystore {keystore} ({dir} is not a directory; make_keystore.sh --enclave {enclave} or --namespace makes one)")]
    EnclaveMissing {
        /// The enclave.
        enclave: String,
        /// The keystore.
        keystore: PathBuf,
        /// The directory looked for.
        dir: PathBuf,
    },
    /// A file of the enclave is missing, not a regular file or empty.
    #[error("secure mode: enclave {enclave}: {file} {reason}")]
    File {
        /// The enclave.
        enclave: String,
        /// The file.
        file: PathBuf,
        /// What is wrong with it.
        reason: &'static str,
    },
    /// Asked for, but this binary has no DDS Security.
    #[error("ROS_SECURITY_ENABLE=true but this binary was built without DDS Security; build it with `--features secure` (README \"Secure mode\")")]
    NotBuilt,
}

/// Read the secure-mode variables through `lookup`; `None` when off.
pub fn from_lookup(
    lookup: impl Fn(&str) -> Option<String>,
) -> Result<Option<SecurityEnv>, SecurityError> {
    let get = |k: &str| {
        lookup(k)
            .map(|v| v.trim().to_string())
            .filter(|v| !v.is_empty())
    };
    match get("ROS_SECURITY_ENABLE").as_deref() {
        None => return Ok(None),
        Some(v) if v.eq_ignore_ascii_case("false") => return Ok(None),
        Some(v) if v.eq_ignore_ascii_case("true") => {}
        Some(other) => return Err(SecurityError::Enable(other.to_string())),
    }
    match get("ROS_SECURITY_STRATEGY").as_deref() {
        None => {}
        Some(v) if v.eq_ignore_ascii_case("enforce") => {}
        Some(other) => return Err(SecurityError::Strategy(other.to_string())),
    }
    let keystore = get("ROS_SECURITY_KEYSTORE").ok_or(SecurityError::NoKeystore)?;
    let enclave_override = get("ROS_SECURITY_ENCLAVE_OVERRIDE");
    if let Some(e) = &enclave_override {
        enclave_path(e)?;
    }
    Ok(Some(SecurityEnv {
        keystore: PathBuf::from(keystore),
        enclave_override,
    }))
}

/// The enclave's path below `enclaves/` (`/auv1/block_planner` → `auv1/block_planner`).
fn enclave_path(enclave: &str) -> Result<PathBuf, SecurityError> {
    let bad = || SecurityError::EnclaveName(enclave.to_string());
    let rel = enclave.strip_prefix('/').unwrap_or(enclave);
    if rel.is_empty() {
        return Err(bad());
    }
    for part in rel.split('/') {
        let ok = part
            .chars()
            .next()
            .is_some_and(|c| c.is_ascii_alphabetic() || c == '_')
            && part.chars().all(|c| c.is_ascii_alphanumeric() || c == '_');
        if !ok {
            return Err(bad());
        }
    }
    Ok(PathBuf::from(rel))
}

impl SecurityEnv {
    /// The enclave a node uses: the override, else `--enclave`, else its
    /// fully qualified name.
    pub fn enclave(&self, arg: Option<&str>, fqn: &str) -> String {
        let e = self
            .enclave_override
            .as_deref()
            .or(arg)
            .unwrap_or(fqn)
            .to_string();
        if e.starts_with('/') {
            e
        } else {
            format!("/{e}")
        }
    }

    /// The enclave's directory, after checking that each of [`ENCLAVE_FILES`]
    /// is a non-empty regular file there.
    pub fn enclave_dir(&self, enclave: &str) -> Result<PathBuf, SecurityError> {
        let rel = enclave_path(enclave)?;
        if !self.keystore.is_dir() {
            return Err(SecurityError::KeystoreMissing(self.keystore.clone()));
        }
        let dir = self.keystore.join("enclaves").join(rel);
        if !dir.is_dir() {
            return Err(SecurityError::EnclaveMissing {
                enclave: enclave.to_string(),
                keystore: self.keystore.clone(),
                dir,
            });
        }
        for f in ENCLAVE_FILES {
            check_file(enclave, &dir.join(f))?;
        }
        Ok(dir)
    }
}

fn check_file(enclave: &str, file: &Path) -> Result<(), SecurityError> {
    let err = |reason| SecurityError::File {
        enclave: enclave.to_string(),
        file: file.to_path_buf(),
        reason,
    };
    // Follows symbolic links, as sros2 keystores link the CA and governance.
    match std::fs::metadata(file) {
        Err(_) => Err(err("is missing")),
        Ok(m) if !m.is_file() => Err(err("is not a regular file")),
        Ok(m) if m.len() == 0 => Err(err("is empty")),
        Ok(_) => std::fs::File::open(file)
            .map(|_| ())
            .map_err(|_| err("cannot be read")),
    }
}

/// Add the enclave's DDS Security plugins to a participant builder.
#[cfg(feature = "secure")]
pub(crate) fn configure(
    dpb: rustdds::DomainParticipantBuilder,
    dir: &Path,
) -> rustdds::DomainParticipantBuilder {
    use rustdds::DomainParticipantSecurityConfigFiles as Files;
    // The key is an unencrypted PKCS#8 file (RustDDS reads no encrypted identity key).
    dpb.builtin_security(Files::with_ros_default_names(dir, String::new()))
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::collections::HashMap;

    fn sec(pairs: &[(&str, &str)]) -> Result<Option<SecurityEnv>, SecurityError> {
        let m: HashMap<String, String> = pairs
            .iter()
            .map(|(k, v)| (k.to_string(), v.to_string()))
            .collect();
        from_lookup(move |k| m.get(k).cloned())
    }

    #[test]
    fn off_unless_enabled() {
        assert_eq!(sec(&[]), Ok(None));
        assert_eq!(sec(&[("ROS_SECURITY_KEYSTORE", "/ks")]), Ok(None));
        assert_eq!(
            sec(&[
                ("ROS_SECURITY_ENABLE", "false"),
                ("ROS_SECURITY_KEYSTORE", "/ks")
            ]),
            Ok(None)
        );
        assert_eq!(
            sec(&[("ROS_SECURITY_ENABLE", "yes")]),
            Err(SecurityError::Enable("yes".into()))
        );
    }

    #[test]
    fn enabled_needs_a_keystore_and_enforce() {
        assert_eq!(
            sec(&[("ROS_SECURITY_ENABLE", "true")]),
            Err(SecurityError::NoKeystore)
        );
        let on = [
            ("ROS_SECURITY_ENABLE", "true"),
            ("ROS_SECURITY_KEYSTORE", "/ks"),
        ];
        assert_eq!(
            sec(&on),
            Ok(Some(SecurityEnv {
                keystore: "/ks".into(),
                enclave_override: None
            }))
        );
        let mut p = on.to_vec();
        p.push(("ROS_SECURITY_STRATEGY", "Permissive"));
        assert_eq!(sec(&p), Err(SecurityError::Strategy("Permissive".into())));
        let mut e = on.to_vec();
        e.push(("ROS_SECURITY_STRATEGY", "Enforce"));
        assert!(sec(&e).unwrap().is_some());
        let mut o = on.to_vec();
        o.push(("ROS_SECURITY_ENCLAVE_OVERRIDE", "../etc"));
        assert_eq!(sec(&o), Err(SecurityError::EnclaveName("../etc".into())));
    }

    #[test]
    fn enclave_choice() {
        let s = SecurityEnv {
            keystore: "/ks".into(),
            enclave_override: None,
        };
        assert_eq!(
            s.enclave(None, "/auv1/block_planner"),
            "/auv1/block_planner"
        );
        assert_eq!(s.enclave(Some("operator"), "/block_planner"), "/operator");
        let o = SecurityEnv {
            enclave_override: Some("/x".into()),
            ..s
        };
        assert_eq!(o.enclave(Some("/operator"), "/block_planner"), "/x");
        for bad in ["/", "", "/a/../b", "/a b", "/1x"] {
            assert!(enclave_path(bad).is_err(), "{bad:?}");
        }
        assert_eq!(
            enclave_path("/auv1/path_selector").unwrap(),
            PathBuf::from("auv1/path_selector")
        );
    }

    #[test]
    fn enclave_files_checked() {
        let ks = std::env::temp_dir().join(format!("hgq_ks_test_{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&ks);
        let s = SecurityEnv {
            keystore: ks.clone(),
            enclave_override: None,
        };
        assert_eq!(
            s.enclave_dir("/block_planner"),
            Err(SecurityError::KeystoreMissing(ks.clone()))
        );
        let dir = ks.join("enclaves/block_planner");
        std::fs::create_dir_all(&dir).unwrap();
        assert!(matches!(
            s.enclave_dir("/path_selector"),
            Err(SecurityError::EnclaveMissing { .. })
        ));
        for f in ENCLAVE_FILES {
            std::fs::write(dir.join(f), "x").unwrap();
        }
        assert_eq!(s.enclave_dir("/block_planner"), Ok(dir.clone()));
        std::fs::write(dir.join("key.pem"), "").unwrap();
        let e = s.enclave_dir("/block_planner").unwrap_err();
        assert_eq!(
            e,
            SecurityError::File {
                enclave: "/block_planner".into(),
                file: dir.join("key.pem"),
                reason: "is empty"
            }
        );
        assert!(e.to_string().contains("key.pem is empty"), "{e}");
        std::fs::remove_file(dir.join("permissions.p7s")).unwrap();
        std::fs::write(dir.join("key.pem"), "x").unwrap();
        assert!(s
            .enclave_dir("/block_planner")
            .unwrap_err()
            .to_string()
            .contains("permissions.p7s is missing"));
        std::fs::remove_dir_all(&ks).unwrap();
    }
}
