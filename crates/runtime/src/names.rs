//! Topic name resolution: namespace, private names and `-r from:=to` remapping.

use crate::ros_args::{check_topic_name, Remap, RosArgsError};

/// Resolves the names a node uses into fully qualified topic names.
#[derive(Debug, Clone)]
pub struct NameResolver {
    namespace: String,
    node_name: String,
    remaps: Vec<Remap>,
}

impl NameResolver {
    /// `remaps` are those of `--ros-args`; rules for other nodes are dropped here.
    pub fn new(namespace: &str, node_name: &str, remaps: &[Remap]) -> Self {
        let remaps = remaps
            .iter()
            .filter(|r| r.node.as_deref().is_none_or(|n| n == node_name))
            .cloned()
            .collect();
        NameResolver {
            namespace: namespace.to_string(),
            node_name: node_name.to_string(),
            remaps,
        }
    }

    /// `name` made absolute: `/x` stays, `x` goes under the namespace, `~/x` under the node.
    pub fn expand(&self, name: &str) -> Result<String, RosArgsError> {
        check_topic_name(name)?;
        let ns = self.namespace.trim_end_matches('/');
        Ok(if name.starts_with('/') {
            name.to_string()
        } else if let Some(rest) = name.strip_prefix("~/") {
            format!("{ns}/{}/{rest}", self.node_name)
        } else if name == "~" {
            format!("{ns}/{}", self.node_name)
        } else {
            format!("{ns}/{name}")
        })
    }

    /// The fully qualified name after the first matching remapping rule.
    pub fn resolve(&self, name: &str) -> Result<String, RosArgsError> {
        let expanded = self.expand(name)?;
        for rule in &self.remaps {
            if self.expand(&rule.from)? == expanded {
                return self.expand(&rule.to);
            }
        }
        Ok(expanded)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn remap(from: &str, to: &str) -> Remap {
        Remap {
            node: None,
            from: from.into(),
            to: to.into(),
        }
    }

    #[test]
    fn relative_private_and_absolute() {
        let r = NameResolver::new("/arm", "sim", &[]);
        assert_eq!(r.resolve("joint_states").unwrap(), "/arm/joint_states");
        assert_eq!(r.resolve("/clock").unwrap(), "/clock");
        assert_eq!(r.resolve("~/debug").unwrap(), "/arm/sim/debug");
        let root = NameResolver::new("/", "sim", &[]);
        assert_eq!(root.resolve("joint_states").unwrap(), "/joint_states");
    }

    #[test]
    fn remaps_match_on_resolved_names() {
        let rules = [
            remap("joint_states", "/left/joint_states"),
            remap("/scene", "world"),
        ];
        let r = NameResolver::new("/arm", "sim", &rules);
        assert_eq!(r.resolve("joint_states").unwrap(), "/left/joint_states");
        assert_eq!(
            r.resolve("/arm/joint_states").unwrap(),
            "/left/joint_states"
        );
        assert_eq!(r.resolve("/scene").unwrap(), "/arm/world");
        assert_eq!(r.resolve("other").unwrap(), "/arm/other");
    }

    #[test]
    fn rules_for_other_nodes_are_ignored() {
        let rules = [Remap {
            node: Some("planner".into()),
            from: "a".into(),
            to: "b".into(),
        }];
        assert_eq!(
            NameResolver::new("/", "sim", &rules).resolve("a").unwrap(),
            "/a"
        );
        assert_eq!(
            NameResolver::new("/", "planner", &rules)
                .resolve("a")
                .unwrap(),
            "/b"
        );
    }

    #[test]
    fn bad_names_are_errors() {
        let r = NameResolver::new("/", "sim", &[]);
        assert!(r.resolve("").is_err());
        assert!(r.resolve("a//b").is_err());
        assert!(r.resolve("9a").is_err());
    }
}
