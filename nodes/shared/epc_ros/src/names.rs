//! Name expansion and remapping, following the ROS 2 design article "Topic and Service name
//! mapping to DDS" and rcl's `rcl_expand_topic_name` / `rcl_remap_*`:
//! `~/x` is private to the node (`/ns/node/x`), `x` is relative to the namespace (`/ns/x`),
//! `/x` is absolute. A remap rule's `from` and `to` are expanded the same way, and a rule
//! applies when its expanded `from` equals the expanded name. The first matching rule wins,
//! as in rcl.

use crate::args::Remap;

#[derive(Debug, thiserror::Error, PartialEq, Eq)]
pub enum NameError {
    #[error("`{name}` is not a valid ROS name: {reason}")]
    Invalid { name: String, reason: &'static str },
}

/// The node's identity, for expanding names.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct NodeIdentity {
    /// Absolute namespace, `/` or `/a/b`.
    pub namespace: String,
    pub name: String,
}

impl NodeIdentity {
    pub fn new(namespace: &str, name: &str) -> Result<Self, NameError> {
        let namespace = if namespace.is_empty() { "/".to_string() } else { namespace.to_string() };
        if namespace != "/" {
            validate(&namespace)?;
        }
        validate_token(name, name)?;
        Ok(Self { namespace, name: name.to_string() })
    }

    /// `/ns/node`.
    pub fn fully_qualified_name(&self) -> String {
        join(&self.namespace, &self.name)
    }

    /// Expand a topic or service name to its fully qualified form.
    pub fn expand(&self, name: &str) -> Result<String, NameError> {
        let full = if name == "~" {
            self.fully_qualified_name()
        } else if let Some(private) = name.strip_prefix("~/") {
            join(&self.fully_qualified_name(), private)
        } else if name.starts_with('/') {
            name.to_string()
        } else {
            join(&self.namespace, name)
        };
        validate(&full)?;
        Ok(full)
    }

    /// Expand `name` and apply the first matching rule of `remaps`.
    pub fn resolve(&self, name: &str, remaps: &[Remap]) -> Result<String, NameError> {
        let expanded = self.expand(name)?;
        for rule in remaps {
            if rule.node.as_deref().is_some_and(|n| n != self.name) || rule.from.starts_with("__") {
                continue;
            }
            if self.expand(&rule.from)? == expanded {
                return self.expand(&rule.to);
            }
        }
        Ok(expanded)
    }
}

fn join(prefix: &str, rest: &str) -> String {
    if prefix == "/" {
        format!("/{rest}")
    } else {
        format!("{prefix}/{rest}")
    }
}

fn validate_token(token: &str, whole: &str) -> Result<(), NameError> {
    let invalid = |reason| Err(NameError::Invalid { name: whole.to_string(), reason });
    if token.is_empty() {
        return invalid("empty token (double or trailing slash)");
    }
    if token.starts_with(|c: char| c.is_ascii_digit()) {
        return invalid("a token starts with a digit");
    }
    if !token.chars().all(|c| c.is_ascii_alphanumeric() || c == '_') {
        return invalid("only letters, digits, '_' and '/' are allowed");
    }
    if token.contains("__") {
        return invalid("'__' is reserved");
    }
    Ok(())
}

/// Validate a fully qualified name.
fn validate(full: &str) -> Result<(), NameError> {
    let Some(rest) = full.strip_prefix('/') else {
        return Err(NameError::Invalid { name: full.into(), reason: "not absolute" });
    };
    rest.split('/').try_for_each(|t| validate_token(t, full))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn remap(from: &str, to: &str) -> Remap {
        Remap { node: None, from: from.into(), to: to.into() }
    }

    #[test]
    fn expands_relative_absolute_and_private_names() {
        let id = NodeIdentity::new("/robot", "arm").unwrap();
        assert_eq!(id.expand("joint_states").unwrap(), "/robot/joint_states");
        assert_eq!(id.expand("/clock").unwrap(), "/clock");
        assert_eq!(id.expand("~/self_test").unwrap(), "/robot/arm/self_test");
        let root = NodeIdentity::new("/", "arm").unwrap();
        assert_eq!(root.expand("a/b").unwrap(), "/a/b");
        assert_eq!(root.expand("~/p").unwrap(), "/arm/p");
    }

    #[test]
    fn remaps_match_after_expansion_and_first_rule_wins() {
        let id = NodeIdentity::new("/robot", "arm").unwrap();
        let rules = vec![remap("/robot/in", "out"), remap("in", "/other"), remap("~/x", "/y")];
        assert_eq!(id.resolve("in", &rules).unwrap(), "/robot/out");
        assert_eq!(id.resolve("~/x", &rules).unwrap(), "/y");
        assert_eq!(id.resolve("keep", &rules).unwrap(), "/robot/keep");
        let other_node = vec![Remap { node: Some("base".into()), from: "in".into(), to: "z".into() }];
        assert_eq!(id.resolve("in", &other_node).unwrap(), "/robot/in");
    }

    #[test]
    fn rejects_invalid_names() {
        let id = NodeIdentity::new("/", "n").unwrap();
        assert!(id.expand("1abc").is_err());
        assert!(id.expand("a//b").is_err());
        assert!(id.expand("a/").is_err());
        assert!(id.expand("a-b").is_err());
        assert!(id.expand("a__b").is_err());
        assert!(NodeIdentity::new("/ns", "bad name").is_err());
    }
}
