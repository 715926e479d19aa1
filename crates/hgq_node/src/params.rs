//! Parameter values with YAML typing (`-p name:=value` and params files) and
//! the ROS 2 params-file layout.
//!
//! Typing follows YAML 1.2 (serde_yaml): `1` integer, `1.0`/`1e3`/`.inf`
//! double, `true`/`false` (any case form YAML allows) bool, anything else or
//! quoted a string, `[..]` a homogeneous array (integers mixed with doubles
//! become a double array). Unlike rcl, `yes`/`on` are strings, not bools.
//!
//! Params file:
//!
//! ```yaml
//! /**:                      # every node
//!   ros__parameters: {use_sim_time: true}
//! demo_node:                # a node by base name, in the root namespace
//!   ros__parameters:
//!     gain: 2.0
//!     limits: {max: 3}      # nested maps become dotted names: limits.max
//! /ns/demo_node:            # by fully qualified name (also nested: ns: {demo_node: ...})
//!   ros__parameters: {}
//! ```
//!
//! Node keys without a leading `/` are taken as absolute (`demo_node` means
//! `/demo_node`). `*` matches within one name token, `**` any number of
//! tokens. Entries whose key has a wildcard apply before exact entries; among
//! equals, later entries win.

use ros2_client::ParameterValue;
use serde_yaml::Value;

/// A parameter value or params file that cannot be used.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ParamError {
    /// The value has no ROS parameter type.
    #[error("parameter {name:?}: {reason}")]
    BadValue {
        /// Parameter name.
        name: String,
        /// Why.
        reason: String,
    },
    /// The params file is malformed.
    #[error("params file {file}: {reason}")]
    BadFile {
        /// File path (or `<string>`).
        file: String,
        /// Why.
        reason: String,
    },
    /// The parameter name breaks the rules.
    #[error("invalid parameter name {0:?}")]
    BadName(String),
}

fn bad(name: &str, reason: impl Into<String>) -> ParamError {
    ParamError::BadValue {
        name: name.to_string(),
        reason: reason.into(),
    }
}

/// Check a parameter name: dot-separated tokens `[A-Za-z_][A-Za-z0-9_]*`.
pub fn validate_param_name(name: &str) -> Result<(), ParamError> {
    let ok = !name.is_empty()
        && name.split('.').all(|t| {
            !t.is_empty()
                && t.chars().all(|c| c.is_ascii_alphanumeric() || c == '_')
                && !t.starts_with(|c: char| c.is_ascii_digit())
        });
    if ok {
        Ok(())
    } else {
        Err(ParamError::BadName(name.to_string()))
    }
}

/// Parse a command line value (`-p name:=VALUE`) with YAML typing.
pub fn parse_value(name: &str, text: &str) -> Result<ParameterValue, ParamError> {
    if text.trim().is_empty() {
        return Ok(ParameterValue::String(text.to_string()));
    }
    let v: Value = serde_yaml::from_str(text).map_err(|e| bad(name, format!("bad YAML: {e}")))?;
    yaml_to_value(name, &v)
}

/// Convert a YAML scalar or sequence into a parameter value.
pub fn yaml_to_value(name: &str, v: &Value) -> Result<ParameterValue, ParamError> {
    Ok(match v {
        Value::Bool(b) => ParameterValue::Boolean(*b),
        Value::Number(n) => number(name, n)?,
        Value::String(s) => ParameterValue::String(s.clone()),
        Value::Sequence(items) => array(name, items)?,
        Value::Null => return Err(bad(name, "null/empty value has no type")),
        Value::Mapping(_) => return Err(bad(name, "a map is not a parameter value")),
        Value::Tagged(t) => yaml_to_value(name, &t.value)?,
    })
}

fn number(name: &str, n: &serde_yaml::Number) -> Result<ParameterValue, ParamError> {
    if let Some(i) = n.as_i64() {
        Ok(ParameterValue::Integer(i))
    } else if n.is_u64() {
        Err(bad(name, "integer does not fit in int64"))
    } else {
        Ok(ParameterValue::Double(n.as_f64().unwrap_or(f64::NAN)))
    }
}

fn array(name: &str, items: &[Value]) -> Result<ParameterValue, ParamError> {
    let vals: Vec<ParameterValue> = items
        .iter()
        .map(|i| match i {
            Value::Sequence(_) => Err(bad(name, "nested arrays are not parameter values")),
            other => yaml_to_value(name, other),
        })
        .collect::<Result<_, _>>()?;
    if vals.is_empty() {
        // Type unknown; `coerce` turns it into the declared array type.
        return Ok(ParameterValue::StringArray(vec![]));
    }
    use ParameterValue as P;
    if vals.iter().all(|v| matches!(v, P::Boolean(_))) {
        return Ok(P::BooleanArray(
            vals.iter()
                .filter_map(|v| match v {
                    P::Boolean(b) => Some(*b),
                    _ => None,
                })
                .collect(),
        ));
    }
    if vals.iter().all(|v| matches!(v, P::Integer(_))) {
        return Ok(P::IntegerArray(
            vals.iter()
                .filter_map(|v| match v {
                    P::Integer(i) => Some(*i),
                    _ => None,
                })
                .collect(),
        ));
    }
    if vals
        .iter()
        .all(|v| matches!(v, P::Integer(_) | P::Double(_)))
    {
        return Ok(P::DoubleArray(
            vals.iter()
                .filter_map(|v| match v {
                    P::Integer(i) => Some(*i as f64),
                    P::Double(d) => Some(*d),
                    _ => None,
                })
                .collect(),
        ));
    }
    if vals.iter().all(|v| matches!(v, P::String(_))) {
        return Ok(P::StringArray(
            vals.into_iter()
                .filter_map(|v| match v {
                    P::String(s) => Some(s),
                    _ => None,
                })
                .collect(),
        ));
    }
    Err(bad(name, "array elements must all have one type"))
}

/// The inclusive range a numeric parameter must lie in (integers, doubles and
/// their arrays, element by element). Declared next to the parameter
/// ([`crate::HgqNodeBuilder::declare_range`]); checked on the start values and
/// on every set, local or through `ros2 param set`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Range {
    /// Smallest value allowed.
    pub min: f64,
    /// Largest value allowed.
    pub max: f64,
}

impl std::fmt::Display for Range {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "[{}, {}]", self.min, self.max)
    }
}

/// Checks `value` of parameter `name` against `range`: a number (or each
/// element of a number array) must be finite and within it; a parameter with a
/// range cannot be unset. Other types have no range and pass.
pub fn check_range(name: &str, value: &ParameterValue, range: &Range) -> Result<(), ParamError> {
    use ParameterValue as P;
    let check = |v: f64| {
        if v.is_finite() && v >= range.min && v <= range.max {
            Ok(())
        } else {
            Err(bad(name, format!("must be in {range}, got {v}")))
        }
    };
    match value {
        P::Double(v) => check(*v),
        P::Integer(i) => check(*i as f64),
        P::DoubleArray(a) => a.iter().try_for_each(|v| check(*v)),
        P::IntegerArray(a) => a.iter().try_for_each(|i| check(*i as f64)),
        P::NotSet => Err(bad(name, format!("cannot be unset (range {range})"))),
        _ => Ok(()),
    }
}

/// Make an override fit the declared default's type where ROS users expect it
/// (integer → double, integer array → double array, empty array → any array).
/// Any other type mismatch is an error naming the parameter.
pub fn coerce(
    name: &str,
    declared: &ParameterValue,
    value: ParameterValue,
) -> Result<ParameterValue, ParamError> {
    use ParameterValue as P;
    let same = std::mem::discriminant(declared) == std::mem::discriminant(&value);
    Ok(match (declared, value) {
        (_, v) if same => v,
        (P::NotSet, v) => v,
        (P::Double(_), P::Integer(i)) => P::Double(i as f64),
        (P::DoubleArray(_), P::IntegerArray(a)) => {
            P::DoubleArray(a.into_iter().map(|i| i as f64).collect())
        }
        (P::DoubleArray(_), P::StringArray(a)) if a.is_empty() => P::DoubleArray(vec![]),
        (P::IntegerArray(_), P::StringArray(a)) if a.is_empty() => P::IntegerArray(vec![]),
        (P::BooleanArray(_), P::StringArray(a)) if a.is_empty() => P::BooleanArray(vec![]),
        (P::ByteArray(_), P::StringArray(a)) if a.is_empty() => P::ByteArray(vec![]),
        (d, v) => {
            return Err(bad(
                name,
                format!(
                    "expected {:?}, got {:?}",
                    d.to_parameter_type(),
                    v.to_parameter_type()
                ),
            ))
        }
    })
}

/// One `ros__parameters` block of a params file.
#[derive(Debug, Clone, PartialEq)]
pub struct ParamsEntry {
    /// Node pattern, absolute (`/**`, `/demo_node`, `/ns/*`).
    pub node_pattern: String,
    /// Parameters in file order, nested names flattened with dots.
    pub params: Vec<(String, ParameterValue)>,
}

/// Parse params-file text. `file` is only used in error messages.
pub fn parse_params_yaml(file: &str, text: &str) -> Result<Vec<ParamsEntry>, ParamError> {
    let fe = |reason: String| ParamError::BadFile {
        file: file.to_string(),
        reason,
    };
    let root: Value = serde_yaml::from_str(text).map_err(|e| fe(format!("bad YAML: {e}")))?;
    let mut out = Vec::new();
    match &root {
        Value::Null => {}
        Value::Mapping(m) => walk_nodes(m, "", &mut out).map_err(fe)?,
        _ => return Err(fe("top level must be a map of node names".into())),
    }
    Ok(out)
}

fn key_str(k: &Value) -> Result<String, String> {
    match k {
        Value::String(s) => Ok(s.clone()),
        other => Err(format!("key {other:?} is not a string")),
    }
}

fn walk_nodes(
    m: &serde_yaml::Mapping,
    prefix: &str,
    out: &mut Vec<ParamsEntry>,
) -> Result<(), String> {
    for (k, v) in m {
        let k = key_str(k)?;
        if k == "ros__parameters" {
            let node_pattern = if prefix.is_empty() {
                "/".to_string()
            } else {
                prefix.to_string()
            };
            if node_pattern == "/" {
                return Err("ros__parameters must be under a node name".into());
            }
            let mut params = Vec::new();
            match v {
                Value::Mapping(pm) => flatten(pm, "", &mut params)?,
                Value::Null => {}
                _ => return Err(format!("{node_pattern}: ros__parameters must be a map")),
            }
            out.push(ParamsEntry {
                node_pattern,
                params,
            });
            continue;
        }
        let seg = k.trim_matches('/');
        if seg.is_empty() {
            return Err(format!("bad node key {k:?}"));
        }
        let path = format!("{prefix}/{seg}");
        match v {
            Value::Mapping(sub) => walk_nodes(sub, &path, out)?,
            _ => return Err(format!("{path}: expected a map with ros__parameters")),
        }
    }
    Ok(())
}

fn flatten(
    m: &serde_yaml::Mapping,
    prefix: &str,
    out: &mut Vec<(String, ParameterValue)>,
) -> Result<(), String> {
    for (k, v) in m {
        let k = key_str(k)?;
        let name = if prefix.is_empty() {
            k
        } else {
            format!("{prefix}.{k}")
        };
        match v {
            Value::Mapping(sub) => flatten(sub, &name, out)?,
            other => {
                validate_param_name(&name).map_err(|e| e.to_string())?;
                out.push((
                    name.clone(),
                    yaml_to_value(&name, other).map_err(|e| e.to_string())?,
                ));
            }
        }
    }
    Ok(())
}

/// Does the absolute node `pattern` (`*`, `**` wildcards) match node `fqn`?
pub fn node_pattern_matches(pattern: &str, fqn: &str) -> bool {
    let p: Vec<&str> = pattern.split('/').filter(|s| !s.is_empty()).collect();
    let n: Vec<&str> = fqn.split('/').filter(|s| !s.is_empty()).collect();
    match_segs(&p, &n)
}

fn match_segs(p: &[&str], n: &[&str]) -> bool {
    match p.split_first() {
        None => n.is_empty(),
        Some((&"**", rest)) => (0..=n.len()).any(|i| match_segs(rest, &n[i..])),
        Some((seg, rest)) => n
            .split_first()
            .is_some_and(|(first, nrest)| glob(seg, first) && match_segs(rest, nrest)),
    }
}

fn glob(p: &str, s: &str) -> bool {
    match p.split_once('*') {
        None => p == s,
        Some((head, tail)) => {
            s.starts_with(head)
                && (head.len()..=s.len()).any(|i| s.is_char_boundary(i) && glob(tail, &s[i..]))
        }
    }
}

/// Parameters the entries give node `fqn`, in application order (wildcard
/// entries first, then exact ones; later wins).
pub fn params_for_node(entries: &[ParamsEntry], fqn: &str) -> Vec<(String, ParameterValue)> {
    let wild = |e: &&ParamsEntry| e.node_pattern.contains('*');
    let matching = entries
        .iter()
        .filter(|e| node_pattern_matches(&e.node_pattern, fqn));
    let (w, exact): (Vec<_>, Vec<_>) = matching.partition(wild);
    w.into_iter()
        .chain(exact)
        .flat_map(|e| e.params.iter().cloned())
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use ParameterValue as P;

    #[test]
    fn scalar_typing() {
        let p = |s| parse_value("x", s).unwrap();
        assert_eq!(p("1"), P::Integer(1));
        assert_eq!(p("-42"), P::Integer(-42));
        assert_eq!(p("1.5"), P::Double(1.5));
        assert_eq!(p("1e3"), P::Double(1000.0));
        assert_eq!(p("-.5"), P::Double(-0.5));
        assert_eq!(p(".inf"), P::Double(f64::INFINITY));
        assert_eq!(p("true"), P::Boolean(true));
        assert_eq!(p("False"), P::Boolean(false));
        assert_eq!(p("TRUE"), P::Boolean(true));
        assert_eq!(p("yes"), P::String("yes".into()));
        assert_eq!(p("hello world"), P::String("hello world".into()));
        assert_eq!(p("'1'"), P::String("1".into()));
        assert_eq!(p("\"true\""), P::String("true".into()));
        assert_eq!(p("/a/b"), P::String("/a/b".into()));
        assert_eq!(p(""), P::String("".into()));
    }

    #[test]
    fn array_typing() {
        let p = |s| parse_value("x", s).unwrap();
        assert_eq!(p("[1, 2, 3]"), P::IntegerArray(vec![1, 2, 3]));
        assert_eq!(p("[1.0, 2]"), P::DoubleArray(vec![1.0, 2.0]));
        assert_eq!(p("[true, false]"), P::BooleanArray(vec![true, false]));
        assert_eq!(p("[a, 'b']"), P::StringArray(vec!["a".into(), "b".into()]));
        assert_eq!(p("[]"), P::StringArray(vec![]));
        assert!(parse_value("x", "[1, a]").is_err());
        assert!(parse_value("x", "[[1]]").is_err());
        assert!(parse_value("x", "{a: 1}").is_err());
        assert!(parse_value("x", "~").is_err());
        assert!(parse_value("x", "[1, ").is_err());
        assert!(parse_value("x", "99999999999999999999").is_err());
    }

    #[test]
    fn coercion() {
        assert_eq!(
            coerce("g", &P::Double(0.0), P::Integer(2)).unwrap(),
            P::Double(2.0)
        );
        assert_eq!(
            coerce("g", &P::DoubleArray(vec![]), P::IntegerArray(vec![1])).unwrap(),
            P::DoubleArray(vec![1.0])
        );
        assert_eq!(
            coerce("g", &P::IntegerArray(vec![1]), P::StringArray(vec![])).unwrap(),
            P::IntegerArray(vec![])
        );
        assert_eq!(
            coerce("g", &P::String("a".into()), P::String("b".into())).unwrap(),
            P::String("b".into())
        );
        let e = coerce("g", &P::Integer(1), P::Double(1.5)).unwrap_err();
        assert!(e.to_string().contains("\"g\""), "{e}");
        assert!(coerce("g", &P::Boolean(true), P::String("x".into())).is_err());
    }

    #[test]
    fn ranges() {
        let r = Range {
            min: 0.0,
            max: 10.0,
        };
        assert!(check_range("v", &P::Double(0.0), &r).is_ok());
        assert!(check_range("v", &P::Double(10.0), &r).is_ok());
        assert!(check_range("v", &P::Integer(3), &r).is_ok());
        let e = check_range("max_speed", &P::Double(-1.0), &r).unwrap_err();
        assert_eq!(
            e.to_string(),
            "parameter \"max_speed\": must be in [0, 10], got -1"
        );
        assert!(check_range("v", &P::Double(f64::NAN), &r).is_err());
        assert!(check_range("v", &P::Double(f64::INFINITY), &r).is_err());
        assert!(check_range("v", &P::Integer(11), &r).is_err());
        assert!(check_range("v", &P::DoubleArray(vec![1.0, -0.1]), &r).is_err());
        assert!(check_range("v", &P::IntegerArray(vec![1, 2]), &r).is_ok());
        assert!(check_range("v", &P::NotSet, &r).is_err());
        assert!(check_range("v", &P::String("x".into()), &r).is_ok());
    }

    #[test]
    fn names() {
        assert!(validate_param_name("a.b_c.d1").is_ok());
        for bad in ["", "a..b", ".a", "1a", "a-b", "a/b"] {
            assert!(validate_param_name(bad).is_err(), "{bad}");
        }
    }

    const FILE: &str = r#"
/**:
  ros__parameters:
    use_sim_time: true
    gain: 0.5
demo_node:
  ros__parameters:
    gain: 2.0
    nested:
      a: 1
      b: [1.0, 2.5]
    label: hi
/ns/demo_node:
  ros__parameters:
    gain: 3.0
ns2:
  sub:
    demo_node:
      ros__parameters:
        gain: 4.0
/**/demo_*:
  ros__parameters:
    wild: true
"#;

    #[test]
    fn params_file_layout() {
        let e = parse_params_yaml("f", FILE).unwrap();
        let pats: Vec<&str> = e.iter().map(|e| e.node_pattern.as_str()).collect();
        assert_eq!(
            pats,
            [
                "/**",
                "/demo_node",
                "/ns/demo_node",
                "/ns2/sub/demo_node",
                "/**/demo_*"
            ]
        );
        assert_eq!(
            e[1].params,
            vec![
                ("gain".to_string(), P::Double(2.0)),
                ("nested.a".to_string(), P::Integer(1)),
                ("nested.b".to_string(), P::DoubleArray(vec![1.0, 2.5])),
                ("label".to_string(), P::String("hi".into())),
            ]
        );
    }

    #[test]
    fn params_for_nodes() {
        let e = parse_params_yaml("f", FILE).unwrap();
        let last = |fqn: &str, name: &str| {
            params_for_node(&e, fqn)
                .into_iter()
                .rev()
                .find(|(n, _)| n == name)
                .map(|(_, v)| v)
        };
        assert_eq!(last("/demo_node", "gain"), Some(P::Double(2.0)));
        assert_eq!(last("/ns/demo_node", "gain"), Some(P::Double(3.0)));
        assert_eq!(last("/ns2/sub/demo_node", "gain"), Some(P::Double(4.0)));
        assert_eq!(last("/other", "gain"), Some(P::Double(0.5)));
        assert_eq!(last("/other", "use_sim_time"), Some(P::Boolean(true)));
        assert_eq!(last("/x/y/demo_z", "wild"), Some(P::Boolean(true)));
        assert_eq!(last("/demo_node", "wild"), Some(P::Boolean(true)));
        assert_eq!(last("/other", "wild"), None);
        assert_eq!(last("/ns/demo_node", "label"), None);
    }

    #[test]
    fn pattern_matching() {
        assert!(node_pattern_matches("/**", "/a"));
        assert!(node_pattern_matches("/**", "/a/b/c"));
        assert!(node_pattern_matches("/*", "/a"));
        assert!(!node_pattern_matches("/*", "/a/b"));
        assert!(node_pattern_matches("/a/*", "/a/b"));
        assert!(node_pattern_matches("/**/c", "/c"));
        assert!(node_pattern_matches("/**/c", "/a/b/c"));
        assert!(!node_pattern_matches("/a", "/a/b"));
        assert!(node_pattern_matches("/x*y", "/xaay"));
        assert!(!node_pattern_matches("/x*y", "/xaaz"));
    }

    #[test]
    fn bad_files() {
        for bad in [
            "[1, 2]",
            "demo: 3",
            "demo: {ros__parameters: [1]}",
            "demo: {ros__parameters: {a: {b: null}}}",
            "ros__parameters: {a: 1}",
            "demo: {ros__parameters: {a: [1, x]}}",
            "demo: {ros__parameters: {1bad: 1}}",
            "demo: {ros__parameters: {a: 1}",
            "/: {ros__parameters: {a: 1}}",
        ] {
            let r = parse_params_yaml("f.yaml", bad);
            assert!(r.is_err(), "{bad:?} gave {r:?}");
            assert!(r.unwrap_err().to_string().contains("f.yaml"));
        }
        assert_eq!(parse_params_yaml("f", "").unwrap(), vec![]);
        assert_eq!(
            parse_params_yaml("f", "n: {ros__parameters: }").unwrap(),
            vec![ParamsEntry {
                node_pattern: "/n".into(),
                params: vec![]
            }]
        );
    }
}
