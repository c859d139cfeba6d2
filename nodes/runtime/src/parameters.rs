//! Node parameters: declared with a type, a description and whether they may change live;
//! overridden from ROS 2 parameter YAML files and `-p name:=value`; read with typed access.
//!
//! The YAML format is ROS 2's:
//! ```yaml
//! /**:                      # every node
//!   ros__parameters:
//!     use_sim_time: false
//! sim_node:                 # one node, by name or by /namespace/name
//!   ros__parameters:
//!     physics:
//!       step: 0.004166      # nested maps become dotted names: physics.step
//! ```

use std::collections::BTreeMap;
use std::fmt;
use std::path::{Path, PathBuf};

use crate::ros_args::RosArgs;

/// A parameter value, with ROS 2's parameter types.
#[derive(Debug, Clone, PartialEq)]
pub enum ParamValue {
    Bool(bool),
    Integer(i64),
    Double(f64),
    String(String),
    BoolArray(Vec<bool>),
    IntegerArray(Vec<i64>),
    DoubleArray(Vec<f64>),
    StringArray(Vec<String>),
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ParamType {
    Bool,
    Integer,
    Double,
    String,
    BoolArray,
    IntegerArray,
    DoubleArray,
    StringArray,
}

impl fmt::Display for ParamType {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            ParamType::Bool => "bool",
            ParamType::Integer => "integer",
            ParamType::Double => "double",
            ParamType::String => "string",
            ParamType::BoolArray => "bool array",
            ParamType::IntegerArray => "integer array",
            ParamType::DoubleArray => "double array",
            ParamType::StringArray => "string array",
        })
    }
}

impl ParamValue {
    pub fn param_type(&self) -> ParamType {
        match self {
            ParamValue::Bool(_) => ParamType::Bool,
            ParamValue::Integer(_) => ParamType::Integer,
            ParamValue::Double(_) => ParamType::Double,
            ParamValue::String(_) => ParamType::String,
            ParamValue::BoolArray(_) => ParamType::BoolArray,
            ParamValue::IntegerArray(_) => ParamType::IntegerArray,
            ParamValue::DoubleArray(_) => ParamType::DoubleArray,
            ParamValue::StringArray(_) => ParamType::StringArray,
        }
    }

    /// A value as `-p name:=value` gives it: YAML scalars and flow sequences.
    pub fn from_yaml_str(s: &str) -> Result<Self, String> {
        let v: serde_yaml::Value = serde_yaml::from_str(s).map_err(|e| e.to_string())?;
        match v {
            // An unquoted word that YAML reads as something else stays the word itself.
            serde_yaml::Value::Null if s.trim().is_empty() => Ok(ParamValue::String(String::new())),
            other => Self::from_yaml(&other),
        }
    }

    pub fn from_yaml(v: &serde_yaml::Value) -> Result<Self, String> {
        use serde_yaml::Value as Y;
        match v {
            Y::Bool(b) => Ok(ParamValue::Bool(*b)),
            Y::Number(n) => {
                if let Some(i) = n.as_i64() {
                    Ok(ParamValue::Integer(i))
                } else {
                    n.as_f64()
                        .map(ParamValue::Double)
                        .ok_or_else(|| format!("number {n} is out of range"))
                }
            }
            Y::String(s) => Ok(ParamValue::String(s.clone())),
            Y::Sequence(items) => Self::from_sequence(items),
            Y::Null => Err("null is not a parameter value".into()),
            Y::Mapping(_) => Err("a mapping is not a parameter value".into()),
            Y::Tagged(t) => Self::from_yaml(&t.value),
        }
    }

    fn from_sequence(items: &[serde_yaml::Value]) -> Result<Self, String> {
        let scalars: Vec<ParamValue> = items
            .iter()
            .map(Self::from_yaml)
            .collect::<Result<_, _>>()?;
        let all = |t: ParamType| scalars.iter().all(|v| v.param_type() == t);
        if scalars.is_empty() {
            // Empty arrays carry no type; coercion lets them fill any array parameter.
            return Ok(ParamValue::StringArray(vec![]));
        }
        if all(ParamType::Bool) {
            return Ok(ParamValue::BoolArray(
                scalars.iter().filter_map(|v| v.as_bool()).collect(),
            ));
        }
        if all(ParamType::Integer) {
            return Ok(ParamValue::IntegerArray(
                scalars.iter().filter_map(|v| v.as_i64()).collect(),
            ));
        }
        if scalars
            .iter()
            .all(|v| matches!(v, ParamValue::Integer(_) | ParamValue::Double(_)))
        {
            return Ok(ParamValue::DoubleArray(
                scalars.iter().filter_map(|v| v.as_f64()).collect(),
            ));
        }
        if all(ParamType::String) {
            return Ok(ParamValue::StringArray(
                scalars
                    .iter()
                    .filter_map(|v| v.as_str().map(str::to_string))
                    .collect(),
            ));
        }
        Err("arrays must hold values of one type".into())
    }

    /// This value as a parameter of type `want`, allowing only lossless widening
    /// (integer → double, integer array → double array, empty array → any array).
    pub fn coerce_to(self, want: ParamType) -> Result<ParamValue, ParamValue> {
        match (self, want) {
            (v, t) if v.param_type() == t => Ok(v),
            (ParamValue::Integer(i), ParamType::Double) => Ok(ParamValue::Double(i as f64)),
            (ParamValue::IntegerArray(a), ParamType::DoubleArray) => Ok(ParamValue::DoubleArray(
                a.into_iter().map(|i| i as f64).collect(),
            )),
            (ParamValue::StringArray(a), t) if a.is_empty() => Ok(match t {
                ParamType::BoolArray => ParamValue::BoolArray(vec![]),
                ParamType::IntegerArray => ParamValue::IntegerArray(vec![]),
                ParamType::DoubleArray => ParamValue::DoubleArray(vec![]),
                ParamType::StringArray => ParamValue::StringArray(vec![]),
                _ => return Err(ParamValue::StringArray(a)),
            }),
            (v, _) => Err(v),
        }
    }

    pub fn as_bool(&self) -> Option<bool> {
        match self {
            ParamValue::Bool(b) => Some(*b),
            _ => None,
        }
    }
    pub fn as_i64(&self) -> Option<i64> {
        match self {
            ParamValue::Integer(i) => Some(*i),
            _ => None,
        }
    }
    pub fn as_f64(&self) -> Option<f64> {
        match self {
            ParamValue::Double(d) => Some(*d),
            ParamValue::Integer(i) => Some(*i as f64),
            _ => None,
        }
    }
    pub fn as_str(&self) -> Option<&str> {
        match self {
            ParamValue::String(s) => Some(s),
            _ => None,
        }
    }
}

impl fmt::Display for ParamValue {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            ParamValue::Bool(v) => write!(f, "{v}"),
            ParamValue::Integer(v) => write!(f, "{v}"),
            ParamValue::Double(v) => write!(f, "{v}"),
            ParamValue::String(v) => write!(f, "'{v}'"),
            ParamValue::BoolArray(v) => write!(f, "{v:?}"),
            ParamValue::IntegerArray(v) => write!(f, "{v:?}"),
            ParamValue::DoubleArray(v) => write!(f, "{v:?}"),
            ParamValue::StringArray(v) => write!(f, "{v:?}"),
        }
    }
}

macro_rules! impl_from {
    ($t:ty, $variant:ident) => {
        impl From<$t> for ParamValue {
            fn from(v: $t) -> Self {
                ParamValue::$variant(v.into())
            }
        }
    };
}
impl_from!(bool, Bool);
impl_from!(i64, Integer);
impl_from!(f64, Double);
impl_from!(String, String);
impl_from!(&str, String);
impl_from!(Vec<bool>, BoolArray);
impl_from!(Vec<i64>, IntegerArray);
impl_from!(Vec<f64>, DoubleArray);
impl_from!(Vec<String>, StringArray);

/// Rust types a parameter can be read as.
pub trait FromParam: Sized {
    const TYPE: ParamType;
    fn from_param(v: &ParamValue) -> Option<Self>;
}

macro_rules! impl_from_param {
    ($t:ty, $variant:ident) => {
        impl FromParam for $t {
            const TYPE: ParamType = ParamType::$variant;
            fn from_param(v: &ParamValue) -> Option<Self> {
                match v {
                    ParamValue::$variant(x) => Some(x.clone()),
                    _ => None,
                }
            }
        }
    };
}
impl_from_param!(bool, Bool);
impl_from_param!(i64, Integer);
impl_from_param!(f64, Double);
impl_from_param!(String, String);
impl_from_param!(Vec<bool>, BoolArray);
impl_from_param!(Vec<i64>, IntegerArray);
impl_from_param!(Vec<f64>, DoubleArray);
impl_from_param!(Vec<String>, StringArray);

/// A parameter a node declares: its default fixes its type.
#[derive(Debug, Clone, PartialEq)]
pub struct ParamSpec {
    pub name: String,
    pub default: ParamValue,
    pub description: String,
    /// Set at start-up only: changing it live would be unsafe or meaningless.
    pub read_only: bool,
    /// Inclusive bounds for integer and double parameters.
    pub range: Option<(f64, f64)>,
}

impl ParamSpec {
    pub fn new(name: &str, default: impl Into<ParamValue>, description: &str) -> Self {
        ParamSpec {
            name: name.to_string(),
            default: default.into(),
            description: description.to_string(),
            read_only: false,
            range: None,
        }
    }
    pub fn read_only(mut self) -> Self {
        self.read_only = true;
        self
    }
    pub fn range(mut self, lo: f64, hi: f64) -> Self {
        self.range = Some((lo, hi));
        self
    }
    pub fn param_type(&self) -> ParamType {
        self.default.param_type()
    }
}

#[derive(Debug, thiserror::Error, PartialEq)]
pub enum ParamError {
    #[error("parameter file {file}: {reason}")]
    File { file: PathBuf, reason: String },
    #[error("{origin}: parameter '{key}' expects {expected}, got {got} ({value})")]
    WrongType {
        origin: String,
        key: String,
        expected: ParamType,
        got: ParamType,
        value: String,
    },
    #[error("{origin}: parameter '{key}': {reason}")]
    BadValue {
        origin: String,
        key: String,
        reason: String,
    },
    #[error("{origin}: node '{node}' has no parameter '{key}' (known: {known})")]
    Unknown {
        origin: String,
        node: String,
        key: String,
        known: String,
    },
    #[error("parameter '{key}' is read-only; it is set at start-up (params file or -p)")]
    ReadOnly { key: String },
    #[error("parameter '{key}' was not declared")]
    NotDeclared { key: String },
    #[error("parameter '{key}' is a {actual}, not a {asked}")]
    Access {
        key: String,
        asked: ParamType,
        actual: ParamType,
    },
    #[error("parameter '{0}' is declared twice")]
    Duplicate(String),
}

/// The declared parameters of one node and their current values.
#[derive(Debug, Clone, Default)]
pub struct ParameterSet {
    entries: BTreeMap<String, (ParamSpec, ParamValue)>,
}

pub const USE_SIM_TIME: &str = "use_sim_time";

impl ParameterSet {
    /// The given parameters plus ROS 2's `use_sim_time`.
    pub fn declare(specs: impl IntoIterator<Item = ParamSpec>) -> Result<Self, ParamError> {
        let mut set = ParameterSet::default();
        let sim_time = ParamSpec::new(
            USE_SIM_TIME,
            false,
            "Use /clock instead of the wall clock for time stamps",
        )
        .read_only();
        for spec in std::iter::once(sim_time).chain(specs) {
            if set.entries.contains_key(&spec.name) {
                return Err(ParamError::Duplicate(spec.name));
            }
            let value = spec.default.clone();
            set.entries.insert(spec.name.clone(), (spec, value));
        }
        Ok(set)
    }

    /// Apply the files and `-p` overrides of `args` for the node `node_fqn`
    /// (`/ns/name`), in ROS 2's order: files first, in the order given, then `-p`.
    pub fn apply_overrides(&mut self, node_fqn: &str, args: &RosArgs) -> Result<(), ParamError> {
        for file in &args.params_files {
            self.apply_file(node_fqn, file)?;
        }
        let base = node_fqn.rsplit('/').next().unwrap_or(node_fqn);
        for (node, key, value) in &args.params {
            if node.as_deref().is_some_and(|n| n != base && n != node_fqn) {
                continue;
            }
            self.override_value("--ros-args -p", node_fqn, key, value.clone())?;
        }
        Ok(())
    }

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
        let file_err = |reason: String| ParamError::File {
            file: PathBuf::from(origin),
            reason,
        };
        let doc: serde_yaml::Value =
            serde_yaml::from_str(text).map_err(|e| file_err(e.to_string()))?;
        let top = match doc {
            serde_yaml::Value::Mapping(m) => m,
            serde_yaml::Value::Null => return Ok(()),
            _ => {
                return Err(file_err(
                    "the top level must map node names to ros__parameters".into(),
                ))
            }
        };
        for (key, section) in top {
            let pattern = key
                .as_str()
                .ok_or_else(|| file_err("node names must be strings".into()))?;
            // Checked for every section, this node's or not: a file of the wrong shape (a
            // flat list of parameters, say) would otherwise be silently ignored.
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
                let value =
                    ParamValue::from_yaml(&value).map_err(|reason| ParamError::BadValue {
                        origin: origin.to_string(),
                        key: name.clone(),
                        reason,
                    })?;
                // Wildcard sections are shared by many nodes: keys this node lacks are someone else's.
                if !exact && !self.entries.contains_key(&name) {
                    continue;
                }
                self.override_value(origin, node_fqn, &name, value)?;
            }
        }
        Ok(())
    }

    fn override_value(
        &mut self,
        origin: &str,
        node_fqn: &str,
        key: &str,
        value: ParamValue,
    ) -> Result<(), ParamError> {
        let Some((spec, current)) = self.entries.get_mut(key) else {
            return Err(ParamError::Unknown {
                origin: origin.to_string(),
                node: node_fqn.to_string(),
                key: key.to_string(),
                known: self.entries.keys().cloned().collect::<Vec<_>>().join(", "),
            });
        };
        *current = check_value(origin, spec, value)?;
        Ok(())
    }

    /// A live change (parameter services): refused for read-only parameters.
    pub fn set(&mut self, key: &str, value: ParamValue) -> Result<(), ParamError> {
        let (spec, current) = self
            .entries
            .get_mut(key)
            .ok_or_else(|| ParamError::NotDeclared {
                key: key.to_string(),
            })?;
        if spec.read_only {
            return Err(ParamError::ReadOnly {
                key: key.to_string(),
            });
        }
        *current = check_value("set_parameters", spec, value)?;
        Ok(())
    }

    pub fn get<T: FromParam>(&self, key: &str) -> Result<T, ParamError> {
        let (_, value) = self
            .entries
            .get(key)
            .ok_or_else(|| ParamError::NotDeclared {
                key: key.to_string(),
            })?;
        T::from_param(value).ok_or(ParamError::Access {
            key: key.to_string(),
            asked: T::TYPE,
            actual: value.param_type(),
        })
    }

    pub fn value(&self, key: &str) -> Option<&ParamValue> {
        self.entries.get(key).map(|(_, v)| v)
    }

    pub fn spec(&self, key: &str) -> Option<&ParamSpec> {
        self.entries.get(key).map(|(s, _)| s)
    }

    pub fn names(&self) -> impl Iterator<Item = &str> {
        self.entries.keys().map(String::as_str)
    }
}

fn check_value(
    origin: &str,
    spec: &ParamSpec,
    value: ParamValue,
) -> Result<ParamValue, ParamError> {
    let want = spec.param_type();
    let value = value.coerce_to(want).map_err(|v| ParamError::WrongType {
        origin: origin.to_string(),
        key: spec.name.clone(),
        expected: want,
        got: v.param_type(),
        value: v.to_string(),
    })?;
    if let (Some((lo, hi)), Some(x)) = (spec.range, value.as_f64()) {
        if !(lo..=hi).contains(&x) {
            return Err(ParamError::BadValue {
                origin: origin.to_string(),
                key: spec.name.clone(),
                reason: format!("{x} is outside [{lo}, {hi}]"),
            });
        }
    }
    // A NaN limit makes every comparison with it false: refuse it in arrays too.
    let non_finite = match &value {
        ParamValue::Double(x) => (!x.is_finite()).then(|| format!("{x} is not finite")),
        ParamValue::DoubleArray(xs) => xs
            .iter()
            .position(|x| !x.is_finite())
            .map(|i| format!("element {i} ({}) is not finite", xs[i])),
        _ => None,
    };
    if let Some(reason) = non_finite {
        return Err(ParamError::BadValue {
            origin: origin.to_string(),
            key: spec.name.clone(),
            reason,
        });
    }
    Ok(value)
}

/// Whether a YAML section key selects the node; `Some(true)` when it names it exactly.
/// Supports `/**`, `name`, `/ns/name`, `/**/name` and `*` for one segment.
fn node_pattern_matches(pattern: &str, node_fqn: &str) -> Option<bool> {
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

#[cfg(test)]
mod tests {
    use super::*;

    fn set() -> ParameterSet {
        ParameterSet::declare([
            ParamSpec::new("control_rate", 60.0, "Hz").range(1.0, 1000.0),
            ParamSpec::new("scene_file", "assets/scenes/default.yaml", "scene").read_only(),
            ParamSpec::new("physics.substeps", 4i64, "substeps"),
            ParamSpec::new("joints", vec!["a".to_string()], "names"),
        ])
        .unwrap()
    }

    #[test]
    fn yaml_sections_apply_in_order_and_nest() {
        let mut p = set();
        let yaml = "/**:\n  ros__parameters:\n    use_sim_time: true\n    other_nodes_param: 3\n\
                    /arm/sim_node:\n  ros__parameters:\n    control_rate: 120\n    physics:\n      substeps: 8\n\
                    rl_planner:\n  ros__parameters:\n    control_rate: 5.0\n";
        p.apply_yaml("/arm/sim_node", yaml, "test.yaml").unwrap();
        assert!(p.get::<bool>(USE_SIM_TIME).unwrap());
        assert_eq!(p.get::<f64>("control_rate").unwrap(), 120.0);
        assert_eq!(p.get::<i64>("physics.substeps").unwrap(), 8);
    }

    #[test]
    fn wrong_type_names_file_key_and_type() {
        let mut p = set();
        let err = p
            .apply_yaml(
                "/sim_node",
                "sim_node:\n  ros__parameters:\n    control_rate: fast\n",
                "params/sim.yaml",
            )
            .unwrap_err();
        let msg = err.to_string();
        assert!(msg.contains("params/sim.yaml"), "{msg}");
        assert!(msg.contains("control_rate"), "{msg}");
        assert!(msg.contains("expects double"), "{msg}");
    }

    /// Found writing the fuzz target's property (fuzz/src/lib.rs, params_file): only plain
    /// doubles were checked for NaN, so `[.nan, 0, 0]` passed as a workspace corner.
    #[test]
    fn a_nan_in_a_double_array_parameter_is_refused() {
        let mut p = ParameterSet::declare(vec![ParamSpec::new("corner", vec![0.1, 0.2, 0.3], "m")])
            .unwrap();
        for bad in ["[.nan, 0.0, 0.1]", "[0.0, .inf, 0.1]", "[0.0, 0.1, -.inf]"] {
            let yaml = format!("n:\n  ros__parameters:\n    corner: {bad}\n");
            let err = p.apply_yaml("/n", &yaml, "f.yaml").unwrap_err().to_string();
            assert!(
                err.contains("corner") && err.contains("not finite"),
                "{bad}: {err}"
            );
        }
        assert_eq!(p.get::<Vec<f64>>("corner").unwrap(), vec![0.1, 0.2, 0.3]);
    }

    /// Found by the bad-input test: a file without node sections was accepted (its keys
    /// read as node names that match nothing), so none of its values took effect.
    #[test]
    fn a_parameter_file_without_node_sections_is_refused() {
        let mut p = set();
        for bad in [
            "control_rate: 5.0\n",
            "other_node: 3\n",
            "n:\n  ros__parameters: 7\n",
        ] {
            let err = p
                .apply_yaml("/sim_node", bad, "flat.yaml")
                .unwrap_err()
                .to_string();
            assert!(
                err.contains("flat.yaml") && err.contains("ros__parameters"),
                "{bad}: {err}"
            );
        }
    }

    #[test]
    fn unknown_key_in_own_section_is_an_error() {
        let mut p = set();
        let err = p
            .apply_yaml(
                "/sim_node",
                "sim_node:\n  ros__parameters:\n    contrl_rate: 5.0\n",
                "f.yaml",
            )
            .unwrap_err();
        assert!(matches!(err, ParamError::Unknown { .. }), "{err}");
    }

    #[test]
    fn malformed_yaml_is_a_file_error() {
        let mut p = set();
        let err = p
            .apply_yaml("/sim_node", "sim_node: [unclosed", "bad.yaml")
            .unwrap_err();
        assert!(matches!(err, ParamError::File { .. }), "{err}");
        let err = p
            .apply_yaml("/sim_node", "sim_node:\n  rate: 1\n", "bad.yaml")
            .unwrap_err();
        assert!(err.to_string().contains("ros__parameters"), "{err}");
    }

    #[test]
    fn live_set_checks_type_range_and_read_only() {
        let mut p = set();
        assert!(p.set("control_rate", ParamValue::Integer(30)).is_ok());
        assert_eq!(p.get::<f64>("control_rate").unwrap(), 30.0);
        assert!(matches!(
            p.set("control_rate", ParamValue::String("x".into())),
            Err(ParamError::WrongType { .. })
        ));
        assert!(matches!(
            p.set("control_rate", ParamValue::Double(0.0)),
            Err(ParamError::BadValue { .. })
        ));
        assert!(matches!(
            p.set("control_rate", ParamValue::Double(f64::NAN)),
            Err(ParamError::BadValue { .. })
        ));
        assert!(matches!(
            p.set("scene_file", "x".into()),
            Err(ParamError::ReadOnly { .. })
        ));
        assert!(matches!(
            p.set("nope", true.into()),
            Err(ParamError::NotDeclared { .. })
        ));
        assert_eq!(
            p.get::<f64>("control_rate").unwrap(),
            30.0,
            "failed sets change nothing"
        );
    }

    #[test]
    fn cli_values_are_typed_like_ros() {
        assert_eq!(
            ParamValue::from_yaml_str("1").unwrap(),
            ParamValue::Integer(1)
        );
        assert_eq!(
            ParamValue::from_yaml_str("1.5").unwrap(),
            ParamValue::Double(1.5)
        );
        assert_eq!(
            ParamValue::from_yaml_str("true").unwrap(),
            ParamValue::Bool(true)
        );
        assert_eq!(
            ParamValue::from_yaml_str("[1, 2.5]").unwrap(),
            ParamValue::DoubleArray(vec![1.0, 2.5])
        );
        assert_eq!(
            ParamValue::from_yaml_str("hello").unwrap(),
            ParamValue::String("hello".into())
        );
        assert!(ParamValue::from_yaml_str("[1, a]").is_err());
    }

    #[test]
    fn node_patterns() {
        assert_eq!(node_pattern_matches("/**", "/a/b"), Some(false));
        assert_eq!(node_pattern_matches("b", "/a/b"), Some(true));
        assert_eq!(node_pattern_matches("/a/b", "/a/b"), Some(true));
        assert_eq!(node_pattern_matches("/**/b", "/a/b"), Some(false));
        assert_eq!(node_pattern_matches("/a/*", "/a/b"), Some(false));
        assert_eq!(node_pattern_matches("/c/b", "/a/b"), None);
        assert_eq!(node_pattern_matches("c", "/a/b"), None);
    }
}
