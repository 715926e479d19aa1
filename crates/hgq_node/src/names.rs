//! ROS 2 name rules: validation, expansion of relative and `~` private names
//! against a node's namespace, and remapping rules.
//!
//! Expansion (as in rcl): `/a/b` stays; `a/b` becomes `<ns>/a/b`; `~` becomes
//! `<ns>/<node>`; `~/a` becomes `<ns>/<node>/a`. Both sides of a remap rule are
//! expanded the same way before matching, and the first matching rule wins.

/// A name that breaks the ROS 2 naming rules.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("invalid ROS name {name:?}: {reason}")]
pub struct NameError {
    /// The offending name.
    pub name: String,
    /// What is wrong with it.
    pub reason: String,
}

fn err(name: &str, reason: &str) -> NameError {
    NameError {
        name: name.to_string(),
        reason: reason.to_string(),
    }
}

/// Check one slash-free token (`[A-Za-z_][A-Za-z0-9_]*`).
fn check_token(full: &str, tok: &str) -> Result<(), NameError> {
    if tok.is_empty() {
        return Err(err(full, "empty token (repeated or trailing '/')"));
    }
    if let Some(c) = tok
        .chars()
        .find(|c| !(c.is_ascii_alphanumeric() || *c == '_'))
    {
        return Err(err(full, &format!("character {c:?} not allowed")));
    }
    if tok.starts_with(|c: char| c.is_ascii_digit()) {
        return Err(err(full, "a token must not start with a digit"));
    }
    Ok(())
}

/// Validate a node base name (no slashes).
pub fn validate_node_name(name: &str) -> Result<(), NameError> {
    if name.is_empty() {
        return Err(err(name, "node name is empty"));
    }
    if name.contains('/') {
        return Err(err(name, "node name must not contain '/'"));
    }
    check_token(name, name)
}

/// Validate a namespace: absolute, `/` alone or `/tok/tok` without trailing `/`.
pub fn validate_namespace(ns: &str) -> Result<(), NameError> {
    if ns == "/" {
        return Ok(());
    }
    let Some(rest) = ns.strip_prefix('/') else {
        return Err(err(ns, "namespace must be absolute (start with '/')"));
    };
    rest.split('/').try_for_each(|t| check_token(ns, t))
}

/// Validate a fully qualified (absolute, expanded) topic or service name.
pub fn validate_fqn(name: &str) -> Result<(), NameError> {
    let Some(rest) = name.strip_prefix('/') else {
        return Err(err(name, "not absolute"));
    };
    if rest.is_empty() {
        return Err(err(name, "name is just '/'"));
    }
    rest.split('/').try_for_each(|t| check_token(name, t))
}

/// Expand `name` against namespace `ns` and node base name `node` into a
/// fully qualified name, and validate the result.
pub fn expand(name: &str, ns: &str, node: &str) -> Result<String, NameError> {
    let join = |prefix: &str, rest: &str| {
        if prefix == "/" {
            format!("/{rest}")
        } else {
            format!("{prefix}/{rest}")
        }
    };
    let full = if name.is_empty() {
        return Err(err(name, "empty name"));
    } else if name.starts_with('/') {
        name.to_string()
    } else if name == "~" {
        join(ns, node)
    } else if let Some(rest) = name.strip_prefix("~/") {
        join(&join(ns, node), rest)
    } else if name.starts_with('~') {
        return Err(err(name, "'~' must be followed by '/'"));
    } else {
        join(ns, name)
    };
    if full.contains('{') || full.contains('}') {
        return Err(err(name, "substitutions {..} are not supported"));
    }
    validate_fqn(&full).map_err(|e| NameError {
        name: name.to_string(),
        reason: format!("expands to {full:?}: {}", e.reason),
    })?;
    Ok(full)
}

/// One remapping rule `[node:]from:=to` for topic/service names.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Remap {
    /// Only for the node with this base name (`node:from:=to`), or all nodes.
    pub node: Option<String>,
    /// Name to match (as written; expanded at match time).
    pub from: String,
    /// Replacement (as written; expanded at match time).
    pub to: String,
}

/// Apply `rules` (first match wins) to the already expanded `fqn` of node
/// `node` in namespace `ns`. Returns the remapped fully qualified name.
pub fn remap(fqn: &str, rules: &[Remap], ns: &str, node: &str) -> Result<String, NameError> {
    for r in rules {
        if r.node.as_deref().is_some_and(|n| n != node) {
            continue;
        }
        if expand(&r.from, ns, node)? == fqn {
            return expand(&r.to, ns, node);
        }
    }
    Ok(fqn.to_string())
}

/// Expand and then remap: the name a node actually uses for `name`.
pub fn resolve(name: &str, rules: &[Remap], ns: &str, node: &str) -> Result<String, NameError> {
    let fqn = expand(name, ns, node)?;
    remap(&fqn, rules, ns, node)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn rule(node: Option<&str>, from: &str, to: &str) -> Remap {
        Remap {
            node: node.map(str::to_string),
            from: from.into(),
            to: to.into(),
        }
    }

    #[test]
    fn expansion() {
        assert_eq!(expand("/a/b", "/ns", "n").unwrap(), "/a/b");
        assert_eq!(expand("a/b", "/ns", "n").unwrap(), "/ns/a/b");
        assert_eq!(expand("a", "/", "n").unwrap(), "/a");
        assert_eq!(expand("~", "/ns", "n").unwrap(), "/ns/n");
        assert_eq!(expand("~/x", "/ns", "n").unwrap(), "/ns/n/x");
        assert_eq!(expand("~/x", "/", "n").unwrap(), "/n/x");
        assert_eq!(expand("chatter", "/a/b", "n").unwrap(), "/a/b/chatter");
    }

    #[test]
    fn expansion_errors() {
        for bad in [
            "", "~x", "a//b", "a/", "/", "1abc", "a b", "a/{x}", "/a/2b", "a-b",
        ] {
            assert!(expand(bad, "/ns", "n").is_err(), "{bad:?} should fail");
        }
    }

    #[test]
    fn validators() {
        assert!(validate_node_name("talker_1").is_ok());
        assert!(validate_node_name("").is_err());
        assert!(validate_node_name("a/b").is_err());
        assert!(validate_node_name("1a").is_err());
        assert!(validate_namespace("/").is_ok());
        assert!(validate_namespace("/a/b").is_ok());
        assert!(validate_namespace("a").is_err());
        assert!(validate_namespace("/a/").is_err());
        assert!(validate_namespace("//").is_err());
        assert!(validate_fqn("/a").is_ok());
        assert!(validate_fqn("a").is_err());
    }

    #[test]
    fn remapping() {
        let rules = vec![
            rule(None, "chatter", "/renamed"),
            rule(Some("other"), "/odom", "/x"),
            rule(Some("me"), "/odom", "odom_me"),
            rule(None, "/odom", "/never"),
            rule(None, "~/private", "/public"),
        ];
        assert_eq!(resolve("chatter", &rules, "/ns", "me").unwrap(), "/renamed");
        assert_eq!(
            resolve("/ns/chatter", &rules, "/ns", "me").unwrap(),
            "/renamed"
        );
        // relative `from` is expanded against the namespace: /chatter is not /ns/chatter
        assert_eq!(
            resolve("/chatter", &rules, "/ns", "me").unwrap(),
            "/chatter"
        );
        // node-specific, first match wins
        assert_eq!(
            resolve("/odom", &rules, "/ns", "me").unwrap(),
            "/ns/odom_me"
        );
        assert_eq!(resolve("/odom", &rules, "/ns", "you").unwrap(), "/never");
        assert_eq!(
            resolve("~/private", &rules, "/ns", "me").unwrap(),
            "/public"
        );
        assert_eq!(resolve("unmapped", &rules, "/", "me").unwrap(), "/unmapped");
        assert!(resolve("x", &[rule(None, "x", "bad name")], "/", "n").is_err());
    }
}
