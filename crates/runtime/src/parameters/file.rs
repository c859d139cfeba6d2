//! ROS 2 parameter YAML, as `--params-file` gives it:
//! ```yaml
//! /**:                      # every node
//!   ros__parameters:
//!     use_sim_time: false
//! sim_node:                 # one node, by name or by /namespace/name
//!   ros__parameters:
//!     physics:
//!       step: 0.004166      # nested maps become dotted names: physics.step
//! ```

use std::path::{Path, PathBuf};

use crate::parameters::{ParamError, ParamValue, ParameterSet};

impl ParameterSet {
    pub fn apply_file(&mut self, node_fqn: &str, file: &Path) -> Result<(), ParamError> {
        let file_err = |reason: String| ParamError::File {
            file: file.to_path_buf(),
            reason,
        };
        let text = std::fs::read_to_string(file).map_err(|e| file_err(e.to_string()))?;
        self.apply_yaml(node_fqn, &text, &file.display().to_string())
            .map_err(|e| match e {
                ParamError::File { reason, .. } => file_err(reason),
                other => other,
            })
    }

    /// Apply ROS 2 parameter YAML; `origin` names where it came from in errors.
    pub fn apply_yaml(
        &mut self,
        node_fqn: &str,
        text: &str,
        origin: &str,
    ) -> Result<(), ParamError> {
        for (exact, name, value) in node_values(node_fqn, text, origin)? {
            // Wildcard sections are shared by many nodes: keys this node lacks are someone else's.
            if !exact && !self.entries.contains_key(&name) {
                continue;
            }
            self.override_value(origin, node_fqn, &name, value)?;
        }
        Ok(())
    }
}

/// The value the YAML gives `key` for the node, if any, without declaring anything: for a
/// parameter whose value decides the others' defaults (the URDF the joint limits come from).
pub fn peek_yaml(
    node_fqn: &str,
    text: &str,
    origin: &str,
    key: &str,
) -> Result<Option<ParamValue>, ParamError> {
    Ok(node_values(node_fqn, text, origin)?
        .into_iter()
        .rev()
        .find(|(_, name, _)| name == key)
        .map(|(_, _, value)| value))
}

/// Every value of the sections that select the node, in file order, each with whether its
/// section names the node exactly.
fn node_values(
    node_fqn: &str,
    text: &str,
    origin: &str,
) -> Result<Vec<(bool, String, ParamValue)>, ParamError> {
    let file_err = |reason: String| ParamError::File {
        file: PathBuf::from(origin),
        reason,
    };
    let doc: serde_yaml::Value = serde_yaml::from_str(text).map_err(|e| file_err(e.to_string()))?;
    let top = match doc {
        serde_yaml::Value::Mapping(m) => m,
        serde_yaml::Value::Null => return Ok(vec![]),
        _ => {
            return Err(file_err(
                "the top level must map node names to ros__parameters".into(),
            ))
        }
    };
    let mut out = Vec::new();
    for (key, section) in top {
        let pattern = key
            .as_str()
            .ok_or_else(|| file_err("node names must be strings".into()))?;
        // Checked for every section, this node's or not: a file of the wrong shape (a flat
        // list of parameters, say) would otherwise be silently ignored.
        let params = section
            .get("ros__parameters")
            .filter(|p| p.is_mapping())
            .ok_or_else(|| {
                file_err(format!(
                    "section '{pattern}' is not a mapping with ros__parameters (the layout is \
                     <node>: {{ros__parameters: {{name: value}}}})"
                ))
            })?;
        let Some(exact) = node_pattern_matches(pattern, node_fqn) else {
            continue;
        };
        let mut flat = Vec::new();
        flatten("", params, &mut flat)
            .map_err(|reason| file_err(format!("section '{pattern}': {reason}")))?;
        for (name, value) in flat {
            let value = ParamValue::from_yaml(&value).map_err(|reason| ParamError::BadValue {
                origin: origin.to_string(),
                key: name.clone(),
                reason,
            })?;
            out.push((exact, name, value));
        }
    }
    Ok(out)
}

/// Whether a YAML section key selects the node; `Some(true)` when it names it exactly.
/// Supports `/**`, `name`, `/ns/name`, `/**/name` and `*` for one segment.
pub(crate) fn node_pattern_matches(pattern: &str, node_fqn: &str) -> Option<bool> {
    let base = node_fqn.rsplit('/').next().unwrap_or(node_fqn);
    if pattern == "/**" || pattern == "**" {
        return Some(false);
    }
    if pattern == node_fqn
        || pattern == base
        || pattern.trim_start_matches('/') == node_fqn.trim_start_matches('/')
    {
        return Some(true);
    }
    let pat: Vec<&str> = pattern.trim_start_matches('/').split('/').collect();
    let name: Vec<&str> = node_fqn.trim_start_matches('/').split('/').collect();
    glob_segments(&pat, &name).then_some(false)
}

fn glob_segments(pat: &[&str], name: &[&str]) -> bool {
    match (pat.first(), name.first()) {
        (None, None) => true,
        (Some(&"**"), _) => {
            glob_segments(&pat[1..], name) || (!name.is_empty() && glob_segments(pat, &name[1..]))
        }
        (Some(p), Some(n)) => (*p == "*" || p == n) && glob_segments(&pat[1..], &name[1..]),
        _ => false,
    }
}

fn flatten(
    prefix: &str,
    v: &serde_yaml::Value,
    out: &mut Vec<(String, serde_yaml::Value)>,
) -> Result<(), String> {
    match v {
        serde_yaml::Value::Mapping(m) => {
            for (k, child) in m {
                let k = k
                    .as_str()
                    .ok_or_else(|| "parameter names must be strings".to_string())?;
                let name = if prefix.is_empty() {
                    k.to_string()
                } else {
                    format!("{prefix}.{k}")
                };
                flatten(&name, child, out)?;
            }
            Ok(())
        }
        serde_yaml::Value::Null if prefix.is_empty() => Ok(()),
        other => {
            out.push((prefix.to_string(), other.clone()));
            Ok(())
        }
    }
}
