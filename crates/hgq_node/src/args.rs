//! The ROS 2 command line: `--ros-args ... [--]`, parsed the way rcl does.
//!
//! Inside a `--ros-args` section (ended by `--` or the end of the command
//! line; several sections may appear):
//!
//! | flag | meaning |
//! |---|---|
//! | `-r`/`--remap [node:]from:=to` | topic/service remap; `__ns:=/x` namespace; `__node:=n` (or `__name`) node name |
//! | `-p`/`--param name:=value` | parameter override, YAML typed |
//! | `--params-file FILE` | parameter file (see [`crate::params`]) |
//! | `--log-level LEVEL` or `--log-level logger:=LEVEL` | debug, info, warn, error, fatal (any case) |
//! | `-e`/`--enclave E` | the secure-mode enclave ([`crate::security`]); ignored without `ROS_SECURITY_ENABLE=true` |
//! | `--log-config-file F` | accepted, recorded, otherwise ignored |
//! | `--enable-/--disable-rosout-logs`, `-stdout-logs`, `-external-lib-logs` | output switches |
//!
//! Everything outside the sections (including `argv[0]` and a `--` that is
//! not closing a section) is returned untouched as the user's arguments.
//! Unknown flags inside a section are errors, as in rclcpp.

use std::path::PathBuf;

use ros2_client::ros2::LogLevel;
use ros2_client::ParameterValue;

use crate::names::{validate_namespace, validate_node_name, Remap};
use crate::params::{parse_value, validate_param_name, ParamError};

/// A bad `--ros-args` command line.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ArgsError {
    /// A flag needs a value but the command line ended.
    #[error("--ros-args: {0} needs an argument")]
    MissingValue(String),
    /// A flag rcl does not know.
    #[error("--ros-args: unknown argument {0:?}")]
    Unknown(String),
    /// A malformed `-r` rule.
    #[error("--ros-args: bad remap rule {rule:?}: {reason}")]
    BadRemap {
        /// The rule as written.
        rule: String,
        /// Why.
        reason: String,
    },
    /// A malformed `-p`.
    #[error("--ros-args: bad parameter {arg:?}: {reason}")]
    BadParam {
        /// The argument as written.
        arg: String,
        /// Why.
        reason: String,
    },
    /// A bad `--log-level`.
    #[error("--ros-args: bad log level {0:?} (use debug, info, warn, error, fatal)")]
    BadLogLevel(String),
}

/// Where a parameter override comes from, in command line order.
#[derive(Debug, Clone, PartialEq)]
pub enum ParamSource {
    /// `-p name:=value`.
    Param {
        /// Parameter name.
        name: String,
        /// Typed value.
        value: ParameterValue,
    },
    /// `--params-file FILE`.
    File(PathBuf),
}

/// A `__ns`/`__node` replacement, optionally for one node only.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct NodeRule {
    /// Only for the node whose name (as given in code) is this.
    pub node: Option<String>,
    /// New namespace or node name.
    pub value: String,
}

/// Everything found in the `--ros-args` sections.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct RosArgs {
    /// Topic/service remap rules, in order (first match wins).
    pub remaps: Vec<Remap>,
    /// `__ns:=` rules, in order (last applicable wins).
    pub namespaces: Vec<NodeRule>,
    /// `__node:=` rules, in order (last applicable wins).
    pub node_names: Vec<NodeRule>,
    /// Parameter overrides and files, in order (later wins).
    pub params: Vec<ParamSource>,
    /// `--log-level LEVEL`.
    pub log_level: Option<LogLevel>,
    /// `--log-level logger:=LEVEL`.
    pub logger_levels: Vec<(String, LogLevel)>,
    /// `--enclave`.
    pub enclave: Option<String>,
    /// `--log-config-file` (not used by hgq).
    pub log_config_file: Option<PathBuf>,
    /// `--enable-/--disable-rosout-logs`.
    pub rosout_logs: Option<bool>,
    /// `--enable-/--disable-stdout-logs`.
    pub stdout_logs: Option<bool>,
    /// `--enable-/--disable-external-lib-logs`.
    pub external_lib_logs: Option<bool>,
}

/// Parse a log level name (case-insensitive).
pub fn parse_log_level(s: &str) -> Result<LogLevel, ArgsError> {
    match s.to_ascii_lowercase().as_str() {
        "debug" => Ok(LogLevel::Debug),
        "info" => Ok(LogLevel::Info),
        "warn" | "warning" => Ok(LogLevel::Warn),
        "error" => Ok(LogLevel::Error),
        "fatal" => Ok(LogLevel::Fatal),
        _ => Err(ArgsError::BadLogLevel(s.to_string())),
    }
}

/// Split the command line into ROS arguments and the user's arguments.
pub fn parse_args<I, S>(args: I) -> Result<(RosArgs, Vec<String>), ArgsError>
where
    I: IntoIterator<Item = S>,
    S: Into<String>,
{
    let mut ros = RosArgs::default();
    let mut user = Vec::new();
    let mut in_ros = false;
    let mut it = args.into_iter().map(Into::into);
    while let Some(a) = it.next() {
        if a == "--ros-args" {
            in_ros = true;
            continue;
        }
        if !in_ros {
            user.push(a);
            continue;
        }
        let mut value = |flag: &str| {
            it.next()
                .ok_or_else(|| ArgsError::MissingValue(flag.to_string()))
        };
        match a.as_str() {
            "--" => in_ros = false,
            "-r" | "--remap" => {
                let v = value(&a)?;
                parse_remap(&mut ros, &v)?
            }
            "-p" | "--param" => {
                let v = value(&a)?;
                ros.params.push(parse_param(&v)?)
            }
            "--params-file" => {
                let v = value(&a)?;
                ros.params.push(ParamSource::File(PathBuf::from(v)))
            }
            "--log-level" => {
                let v = value(&a)?;
                match v.split_once(":=") {
                    Some((logger, lvl)) if !logger.is_empty() => ros
                        .logger_levels
                        .push((logger.to_string(), parse_log_level(lvl)?)),
                    Some(_) => return Err(ArgsError::BadLogLevel(v)),
                    None => ros.log_level = Some(parse_log_level(&v)?),
                }
            }
            "-e" | "--enclave" => ros.enclave = Some(value(&a)?),
            "--log-config-file" => ros.log_config_file = Some(PathBuf::from(value(&a)?)),
            "--enable-rosout-logs" => ros.rosout_logs = Some(true),
            "--disable-rosout-logs" => ros.rosout_logs = Some(false),
            "--enable-stdout-logs" => ros.stdout_logs = Some(true),
            "--disable-stdout-logs" => ros.stdout_logs = Some(false),
            "--enable-external-lib-logs" => ros.external_lib_logs = Some(true),
            "--disable-external-lib-logs" => ros.external_lib_logs = Some(false),
            _ => return Err(ArgsError::Unknown(a)),
        }
    }
    Ok((ros, user))
}

fn parse_remap(ros: &mut RosArgs, rule: &str) -> Result<(), ArgsError> {
    let bad = |reason: &str| ArgsError::BadRemap {
        rule: rule.to_string(),
        reason: reason.to_string(),
    };
    let (lhs, to) = rule
        .split_once(":=")
        .ok_or_else(|| bad("expected from:=to"))?;
    // `node:from` — a node prefix is a plain name before a single ':'.
    let (node, from) = match lhs.split_once(':') {
        Some((n, f)) => {
            validate_node_name(n).map_err(|e| bad(&e.to_string()))?;
            (Some(n.to_string()), f)
        }
        None => (None, lhs),
    };
    if from.is_empty() || to.is_empty() {
        return Err(bad("empty side"));
    }
    match from {
        "__ns" => {
            validate_namespace(to).map_err(|e| bad(&e.to_string()))?;
            ros.namespaces.push(NodeRule {
                node,
                value: to.to_string(),
            });
        }
        "__node" | "__name" => {
            validate_node_name(to).map_err(|e| bad(&e.to_string()))?;
            ros.node_names.push(NodeRule {
                node,
                value: to.to_string(),
            });
        }
        _ if from.starts_with("__") => return Err(bad("unknown special name")),
        _ => {
            // Check both sides expand to valid names in some namespace.
            for side in [from, to] {
                crate::names::expand(side, "/ns", "node").map_err(|e| bad(&e.to_string()))?;
            }
            ros.remaps.push(Remap {
                node,
                from: from.to_string(),
                to: to.to_string(),
            });
        }
    }
    Ok(())
}

fn parse_param(arg: &str) -> Result<ParamSource, ArgsError> {
    let bad = |e: ParamError| ArgsError::BadParam {
        arg: arg.to_string(),
        reason: e.to_string(),
    };
    let (name, text) = arg.split_once(":=").ok_or_else(|| ArgsError::BadParam {
        arg: arg.to_string(),
        reason: "expected name:=value".into(),
    })?;
    validate_param_name(name).map_err(bad)?;
    let value = parse_value(name, text).map_err(bad)?;
    Ok(ParamSource::Param {
        name: name.to_string(),
        value,
    })
}

impl RosArgs {
    /// Node base name after `__node` rules (`name` is the name in code).
    pub fn node_name(&self, name: &str) -> String {
        last_rule(&self.node_names, name)
            .unwrap_or(name)
            .to_string()
    }

    /// Namespace after `__ns` rules (`name` is the node name in code).
    pub fn namespace(&self, name: &str, default_ns: &str) -> String {
        last_rule(&self.namespaces, name)
            .unwrap_or(default_ns)
            .to_string()
    }

    /// Level for `logger`: a `logger:=level` rule, else `--log-level`, else Info.
    pub fn level_for(&self, logger: &str) -> LogLevel {
        self.logger_levels
            .iter()
            .rev()
            .find(|(l, _)| l == logger)
            .map(|(_, lvl)| *lvl)
            .or(self.log_level)
            .unwrap_or(LogLevel::Info)
    }

    /// Parameter overrides for node `fqn`, in application order; params files
    /// are read through `read` (path → text), so tests need no files.
    pub fn param_overrides_with(
        &self,
        fqn: &str,
        read: impl Fn(&std::path::Path) -> std::io::Result<String>,
    ) -> Result<Vec<(String, ParameterValue)>, ParamError> {
        let mut out = Vec::new();
        for src in &self.params {
            match src {
                ParamSource::Param { name, value } => out.push((name.clone(), value.clone())),
                ParamSource::File(path) => {
                    let shown = path.display().to_string();
                    let text = read(path).map_err(|e| ParamError::BadFile {
                        file: shown.clone(),
                        reason: e.to_string(),
                    })?;
                    let entries = crate::params::parse_params_yaml(&shown, &text)?;
                    out.extend(crate::params::params_for_node(&entries, fqn));
                }
            }
        }
        Ok(out)
    }

    /// [`Self::param_overrides_with`] reading real files ([`read_regular_file`]).
    pub fn param_overrides(&self, fqn: &str) -> Result<Vec<(String, ParameterValue)>, ParamError> {
        self.param_overrides_with(fqn, read_regular_file)
    }
}

/// The text of the file at `path`, which must be a regular file: checked before
/// it is opened, so a FIFO or a device never blocks a node's start-up (as for
/// scenario files, `hgq_site::file::load_with`).
pub fn read_regular_file(path: &std::path::Path) -> std::io::Result<String> {
    let meta = std::fs::metadata(path)?;
    if !meta.is_file() {
        let what = if meta.is_dir() {
            "a directory"
        } else {
            "a FIFO, socket or device"
        };
        return Err(std::io::Error::new(
            std::io::ErrorKind::InvalidInput,
            format!("not a regular file ({what})"),
        ));
    }
    std::fs::read_to_string(path)
}

fn last_rule<'a>(rules: &'a [NodeRule], name: &str) -> Option<&'a str> {
    rules
        .iter()
        .rev()
        .find(|r| r.node.as_deref().is_none_or(|n| n == name))
        .map(|r| r.value.as_str())
}

#[cfg(test)]
mod tests {
    use super::*;
    use ParameterValue as P;

    fn parse(a: &[&str]) -> Result<(RosArgs, Vec<String>), ArgsError> {
        parse_args(a.iter().copied())
    }

    #[test]
    fn params_file_must_be_a_regular_file() {
        let dir = std::env::temp_dir().join(format!("hgq_args_{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let e = read_regular_file(&dir).unwrap_err();
        assert!(e.to_string().contains("a directory"), "{e}");
        let fifo = dir.join("fifo");
        let made = std::process::Command::new("mkfifo")
            .arg(&fifo)
            .status()
            .is_ok_and(|s| s.success());
        if made {
            // Refused without opening: opening a FIFO with no writer would block.
            let e = read_regular_file(&fifo).unwrap_err();
            assert!(e.to_string().contains("FIFO"), "{e}");
            let (r, _) =
                parse(&["p", "--ros-args", "--params-file", fifo.to_str().unwrap()]).unwrap();
            let e = r.param_overrides("/n").unwrap_err();
            assert!(e.to_string().contains("not a regular file"), "{e}");
        }
        let f = dir.join("p.yaml");
        std::fs::write(&f, "n: {ros__parameters: {a: 1}}").unwrap();
        assert!(read_regular_file(&f).unwrap().contains("ros__parameters"));
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn no_ros_args() {
        let (r, u) = parse(&["prog", "a", "--", "-r", "b"]).unwrap();
        assert_eq!(r, RosArgs::default());
        assert_eq!(u, ["prog", "a", "--", "-r", "b"]);
        let (_, u) = parse(&[]).unwrap();
        assert!(u.is_empty());
    }

    #[test]
    fn full_command_line() {
        let (r, u) = parse(&[
            "prog",
            "user1",
            "--ros-args",
            "-r",
            "chatter:=/out",
            "-r",
            "__ns:=/x",
            "--remap",
            "__node:=renamed",
            "-p",
            "gain:=2.5",
            "--param",
            "name:=hello",
            "--params-file",
            "/tmp/p.yaml",
            "--log-level",
            "debug",
            "--log-level",
            "rustdds:=WARN",
            "-e",
            "/enc",
            "--disable-rosout-logs",
            "--",
            "user2",
            "--ros-args",
            "-p",
            "n:=1",
            "--ros-args",
            "-r",
            "me:a:=b",
        ])
        .unwrap();
        assert_eq!(u, ["prog", "user1", "user2"]);
        assert_eq!(r.remaps.len(), 2);
        assert_eq!(
            r.remaps[0],
            Remap {
                node: None,
                from: "chatter".into(),
                to: "/out".into()
            }
        );
        assert_eq!(
            r.remaps[1],
            Remap {
                node: Some("me".into()),
                from: "a".into(),
                to: "b".into()
            }
        );
        assert_eq!(r.namespace("demo", "/"), "/x");
        assert_eq!(r.node_name("demo"), "renamed");
        assert_eq!(
            r.params,
            vec![
                ParamSource::Param {
                    name: "gain".into(),
                    value: P::Double(2.5)
                },
                ParamSource::Param {
                    name: "name".into(),
                    value: P::String("hello".into())
                },
                ParamSource::File("/tmp/p.yaml".into()),
                ParamSource::Param {
                    name: "n".into(),
                    value: P::Integer(1)
                },
            ]
        );
        assert_eq!(r.log_level, Some(LogLevel::Debug));
        assert_eq!(r.level_for("rustdds"), LogLevel::Warn);
        assert_eq!(r.level_for("demo"), LogLevel::Debug);
        assert_eq!(r.enclave.as_deref(), Some("/enc"));
        assert_eq!(r.rosout_logs, Some(false));
    }

    #[test]
    fn node_specific_rules() {
        let (r, _) = parse(&[
            "--ros-args",
            "-r",
            "a:__node:=a2",
            "-r",
            "b:__ns:=/bns",
            "-r",
            "__ns:=/all",
            "-r",
            "b:__ns:=/bns2",
        ])
        .unwrap();
        assert_eq!(r.node_name("a"), "a2");
        assert_eq!(r.node_name("b"), "b");
        assert_eq!(r.namespace("a", "/"), "/all");
        assert_eq!(r.namespace("b", "/"), "/bns2");
        let (r, _) = parse(&[]).unwrap();
        assert_eq!(r.namespace("a", "/def"), "/def");
        assert_eq!(r.level_for("a"), LogLevel::Info);
    }

    #[test]
    fn errors() {
        let cases: &[&[&str]] = &[
            &["--ros-args", "-r"],
            &["--ros-args", "-p"],
            &["--ros-args", "--params-file"],
            &["--ros-args", "--log-level"],
            &["--ros-args", "--log-level", "loud"],
            &["--ros-args", "--log-level", ":=debug"],
            &["--ros-args", "--bogus"],
            &["--ros-args", "extra"],
            &["--ros-args", "-r", "nocolon"],
            &["--ros-args", "-r", "a:="],
            &["--ros-args", "-r", ":=b"],
            &["--ros-args", "-r", "__ns:=relative"],
            &["--ros-args", "-r", "__ns:=/trailing/"],
            &["--ros-args", "-r", "__node:=bad/name"],
            &["--ros-args", "-r", "__foo:=x"],
            &["--ros-args", "-r", "a:=b c"],
            &["--ros-args", "-r", "bad node:a:=b"],
            &["--ros-args", "-p", "novalue"],
            &["--ros-args", "-p", "1bad:=1"],
            &["--ros-args", "-p", "x:=[1, a]"],
        ];
        for c in cases {
            let r = parse(c);
            assert!(r.is_err(), "{c:?} gave {r:?}");
            assert!(r.unwrap_err().to_string().contains("--ros-args"));
        }
    }

    #[test]
    fn param_values_in_args() {
        let (r, _) = parse(&[
            "--ros-args",
            "-p",
            "a:=[1.0, 2.0]",
            "-p",
            "b:=true",
            "-p",
            "c:=x:=y",
            "-p",
            "d:=",
        ])
        .unwrap();
        assert_eq!(
            r.params,
            vec![
                ParamSource::Param {
                    name: "a".into(),
                    value: P::DoubleArray(vec![1.0, 2.0])
                },
                ParamSource::Param {
                    name: "b".into(),
                    value: P::Boolean(true)
                },
                ParamSource::Param {
                    name: "c".into(),
                    value: P::String("x:=y".into())
                },
                ParamSource::Param {
                    name: "d".into(),
                    value: P::String("".into())
                },
            ]
        );
    }

    #[test]
    fn overrides_in_order_with_files() {
        let (r, _) = parse(&[
            "--ros-args",
            "-p",
            "gain:=1.0",
            "--params-file",
            "f1",
            "-p",
            "other:=5",
            "--params-file",
            "missing",
        ])
        .unwrap();
        let read = |p: &std::path::Path| {
            if p == std::path::Path::new("f1") {
                Ok("/**:\n  ros__parameters:\n    gain: 3.0\n/x:\n  ros__parameters:\n    gain: 9.0\n".into())
            } else {
                Err(std::io::Error::new(std::io::ErrorKind::NotFound, "nope"))
            }
        };
        let e = r.param_overrides_with("/demo", read).unwrap_err();
        assert!(e.to_string().contains("missing"));
        let (r, _) = parse(&[
            "--ros-args",
            "-p",
            "gain:=1.0",
            "--params-file",
            "f1",
            "-p",
            "other:=5",
        ])
        .unwrap();
        let o = r.param_overrides_with("/demo", read).unwrap();
        assert_eq!(
            o,
            vec![
                ("gain".to_string(), P::Double(1.0)),
                ("gain".to_string(), P::Double(3.0)),
                ("other".to_string(), P::Integer(5)),
            ]
        );
        let o = r.param_overrides_with("/x", read).unwrap();
        assert_eq!(o[2], ("gain".to_string(), P::Double(9.0)));
    }
}
