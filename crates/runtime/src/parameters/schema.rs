//! A node's parameters as one Rust struct: the declarations come from the struct's JSON
//! Schema (schemars: doc comments are the descriptions, `#[schemars(range(...))]` the
//! bounds, `#[schemars(extend("readOnly" = true))]` the read-only flag, on a field or the
//! whole struct), the defaults from a value of it, and the typed read deserialises the
//! current values back into it. A struct is one source for the names, types, defaults,
//! descriptions and bounds that ROS 2 users see through the parameter services.
//!
//! Nested structs become dotted names (`llm.timeout`); a map field (`BTreeMap<String, T>`)
//! declares one group per entry of the default value (`joint_limits.joint1.velocity`).

use schemars::JsonSchema;
use serde::de::DeserializeOwned;
use serde::Serialize;
use serde_json::{Map, Value};

use crate::parameters::{ParamError, ParamSpec, ParamType, ParamValue, ParameterSet, USE_SIM_TIME};

/// What a node's parameter struct is: serialisable (its defaults), deserialisable (the
/// typed read) and described by a JSON Schema (the declarations).
pub trait NodeParameters: Serialize + DeserializeOwned + JsonSchema {}

impl<T: Serialize + DeserializeOwned + JsonSchema> NodeParameters for T {}

/// The declarations of `T`, with the values of `defaults` as defaults.
pub fn declarations<T: NodeParameters>(defaults: &T) -> Result<Vec<ParamSpec>, ParamError> {
    let schema = serde_json::to_value(schemars::schema_for!(T))
        .map_err(|e| ParamError::Schema(e.to_string()))?;
    let values = serde_json::to_value(defaults).map_err(|e| ParamError::Schema(e.to_string()))?;
    let defs = schema
        .get("$defs")
        .and_then(Value::as_object)
        .cloned()
        .unwrap_or_default();
    let mut out = Vec::new();
    Walker { defs: &defs }.object("", &schema, &values, false, &mut out)?;
    Ok(out)
}

/// What the struct's doc comment says (a node's `--help` opens with it).
pub fn description<T: NodeParameters>() -> String {
    serde_json::to_value(schemars::schema_for!(T))
        .ok()
        .and_then(|v| {
            v.get("description")
                .and_then(Value::as_str)
                .map(str::to_string)
        })
        .unwrap_or_default()
}

/// The current values of `set` as a `T`. The names read are `T`'s; an error names the
/// parameter whose value `T` refuses.
pub fn read<T: NodeParameters>(set: &ParameterSet) -> Result<T, ParamError> {
    let mut root = Map::new();
    for (name, (_, value)) in &set.entries {
        if name == USE_SIM_TIME {
            continue;
        }
        insert_dotted(&mut root, name, json_value(value));
    }
    let de = Value::Object(root);
    serde_path_to_error::deserialize(de).map_err(|e| ParamError::Invalid {
        origin: "parameters".into(),
        reason: format!("parameter '{}': {}", e.path(), e.inner()),
    })
}

struct Walker<'a> {
    defs: &'a Map<String, Value>,
}

impl Walker<'_> {
    /// Follows `$ref` (also inside a one-element `allOf`) to the definition.
    fn resolve<'s>(&'s self, schema: &'s Value) -> &'s Value {
        let target = schema.get("$ref").or_else(|| {
            schema
                .get("allOf")
                .and_then(Value::as_array)
                .filter(|a| a.len() == 1)
                .and_then(|a| a[0].get("$ref"))
        });
        match target
            .and_then(Value::as_str)
            .and_then(|r| r.strip_prefix("#/$defs/"))
            .and_then(|name| self.defs.get(name))
        {
            Some(def) => self.resolve(def),
            None => schema,
        }
    }

    fn object(
        &self,
        prefix: &str,
        schema: &Value,
        values: &Value,
        read_only: bool,
        out: &mut Vec<ParamSpec>,
    ) -> Result<(), ParamError> {
        let body = self.resolve(schema);
        let read_only = flag(schema, "readOnly")
            .or_else(|| flag(body, "readOnly"))
            .unwrap_or(read_only);
        let values = values.as_object().ok_or_else(|| {
            ParamError::Schema(format!("the default of '{prefix}' is not a struct"))
        })?;
        if let Some(props) = body.get("properties").and_then(Value::as_object) {
            for (key, prop) in props {
                let name = join(prefix, key);
                let value = values.get(key).unwrap_or(&Value::Null);
                self.entry(&name, prop, value, read_only, out)?;
            }
        } else if let Some(item) = body.get("additionalProperties").filter(|v| v.is_object()) {
            // A map: one group per entry of the default, described by the item schema.
            for (key, value) in values {
                let name = join(prefix, key);
                self.entry(&name, item, value, read_only, out)?;
            }
        }
        Ok(())
    }

    fn entry(
        &self,
        name: &str,
        schema: &Value,
        value: &Value,
        read_only: bool,
        out: &mut Vec<ParamSpec>,
    ) -> Result<(), ParamError> {
        let body = self.resolve(schema);
        if is_type(body, "object") {
            return self.object(name, schema, value, read_only, out);
        }
        let read_only = flag(schema, "readOnly")
            .or_else(|| flag(body, "readOnly"))
            .unwrap_or(read_only);
        let description = text(schema, "description")
            .or_else(|| text(body, "description"))
            .unwrap_or_default();
        let ty = leaf_type(body).ok_or_else(|| {
            ParamError::Schema(format!("parameter '{name}' has a type ROS 2 cannot hold"))
        })?;
        let default = param_value(ty, value).ok_or_else(|| {
            ParamError::Schema(format!(
                "parameter '{name}': its default {value} is not a {ty}"
            ))
        })?;
        let mut spec = ParamSpec::new(name, default, &description);
        spec.read_only = read_only;
        let lo = number(schema, "minimum").or_else(|| number(body, "minimum"));
        let hi = number(schema, "maximum").or_else(|| number(body, "maximum"));
        if lo.is_some() || hi.is_some() {
            spec.range = Some((lo.unwrap_or(f64::NEG_INFINITY), hi.unwrap_or(f64::INFINITY)));
        }
        let min_items = number(body, "minItems");
        if min_items.is_some() && min_items == number(body, "maxItems") {
            spec.length = min_items.map(|n| n as usize);
        }
        out.push(spec);
        Ok(())
    }
}

fn join(prefix: &str, key: &str) -> String {
    if prefix.is_empty() {
        key.to_string()
    } else {
        format!("{prefix}.{key}")
    }
}

fn flag(schema: &Value, key: &str) -> Option<bool> {
    schema.get(key).and_then(Value::as_bool)
}

fn text(schema: &Value, key: &str) -> Option<String> {
    schema.get(key).and_then(Value::as_str).map(str::to_string)
}

fn number(schema: &Value, key: &str) -> Option<f64> {
    schema.get(key).and_then(Value::as_f64)
}

/// The schema's JSON types, `null` left out (an `Option` is its inner type).
fn types(schema: &Value) -> Vec<&str> {
    match schema.get("type") {
        Some(Value::String(t)) => vec![t.as_str()],
        Some(Value::Array(ts)) => ts
            .iter()
            .filter_map(Value::as_str)
            .filter(|t| *t != "null")
            .collect(),
        _ => vec![],
    }
}

fn is_type(schema: &Value, t: &str) -> bool {
    types(schema) == [t]
}

/// Strings, numbers, booleans and arrays of one of them; an enum of names is a string.
fn leaf_type(schema: &Value) -> Option<ParamType> {
    let scalar = |s: &Value| -> Option<ParamType> {
        let enum_of_names = |s: &Value| {
            s.get("enum").is_some()
                || s.get("const").is_some()
                || s.get("oneOf")
                    .and_then(Value::as_array)
                    .is_some_and(|v| v.iter().all(|o| is_type(o, "string")))
        };
        match types(s).as_slice() {
            ["boolean"] => Some(ParamType::Bool),
            ["integer"] => Some(ParamType::Integer),
            ["number"] => Some(ParamType::Double),
            ["string"] => Some(ParamType::String),
            [] if enum_of_names(s) => Some(ParamType::String),
            _ => None,
        }
    };
    if is_type(schema, "array") {
        return match scalar(schema.get("items")?)? {
            ParamType::Bool => Some(ParamType::BoolArray),
            ParamType::Integer => Some(ParamType::IntegerArray),
            ParamType::Double => Some(ParamType::DoubleArray),
            ParamType::String => Some(ParamType::StringArray),
            _ => None,
        };
    }
    scalar(schema)
}

fn param_value(ty: ParamType, v: &Value) -> Option<ParamValue> {
    let items = || v.as_array();
    Some(match ty {
        ParamType::Bool => ParamValue::Bool(v.as_bool()?),
        ParamType::Integer => ParamValue::Integer(v.as_i64()?),
        ParamType::Double => ParamValue::Double(v.as_f64()?),
        ParamType::String => ParamValue::String(v.as_str()?.to_string()),
        ParamType::BoolArray => {
            ParamValue::BoolArray(items()?.iter().map(Value::as_bool).collect::<Option<_>>()?)
        }
        ParamType::IntegerArray => {
            ParamValue::IntegerArray(items()?.iter().map(Value::as_i64).collect::<Option<_>>()?)
        }
        ParamType::DoubleArray => {
            ParamValue::DoubleArray(items()?.iter().map(Value::as_f64).collect::<Option<_>>()?)
        }
        ParamType::StringArray => ParamValue::StringArray(
            items()?
                .iter()
                .map(|s| s.as_str().map(str::to_string))
                .collect::<Option<_>>()?,
        ),
    })
}

fn json_value(v: &ParamValue) -> Value {
    match v {
        ParamValue::Bool(b) => Value::from(*b),
        ParamValue::Integer(i) => Value::from(*i),
        ParamValue::Double(d) => Value::from(*d),
        ParamValue::String(s) => Value::from(s.clone()),
        ParamValue::BoolArray(a) => Value::from(a.clone()),
        ParamValue::IntegerArray(a) => Value::from(a.clone()),
        ParamValue::DoubleArray(a) => Value::from(a.clone()),
        ParamValue::StringArray(a) => Value::from(a.clone()),
    }
}

fn insert_dotted(root: &mut Map<String, Value>, name: &str, value: Value) {
    match name.split_once('.') {
        None => {
            root.insert(name.to_string(), value);
        }
        Some((head, rest)) => {
            let child = root
                .entry(head.to_string())
                .or_insert_with(|| Value::Object(Map::new()));
            if let Value::Object(map) = child {
                insert_dotted(map, rest, value);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use std::collections::BTreeMap;

    use serde::Deserialize;

    use super::*;

    /// A box.
    #[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
    #[serde(deny_unknown_fields)]
    struct Corners {
        /// Lower corner (m).
        min: [f64; 3],
        /// Upper corner (m).
        max: [f64; 3],
    }

    #[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize, JsonSchema)]
    #[serde(default, deny_unknown_fields)]
    struct Limit {
        /// Velocity limit (rad/s).
        velocity: Option<f64>,
    }

    #[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
    #[serde(rename_all = "snake_case")]
    enum Mode {
        Fast,
        Careful,
    }

    /// The test node's parameters.
    #[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
    #[serde(default, deny_unknown_fields)]
    #[schemars(extend("readOnly" = true))]
    struct Params {
        /// Control rate (Hz).
        #[schemars(range(min = 1.0, max = 1000.0))]
        rate: f64,
        /// Steps kept ahead.
        #[schemars(range(min = 1, max = 20), extend("readOnly" = false))]
        lead: u32,
        /// How to move.
        mode: Mode,
        /// Where targets may be.
        workspace: Corners,
        /// Names of the joints.
        names: Vec<String>,
        /// Per-joint limits.
        limits: BTreeMap<String, Limit>,
    }

    impl Default for Params {
        fn default() -> Self {
            Params {
                rate: 60.0,
                lead: 4,
                mode: Mode::Careful,
                workspace: Corners {
                    min: [0.0, -0.5, 0.02],
                    max: [0.7, 0.5, 0.6],
                },
                names: vec!["a".into()],
                limits: BTreeMap::from([(
                    "j1".to_string(),
                    Limit {
                        velocity: Some(1.0),
                    },
                )]),
            }
        }
    }

    fn specs() -> BTreeMap<String, ParamSpec> {
        declarations(&Params::default())
            .unwrap()
            .into_iter()
            .map(|s| (s.name.clone(), s))
            .collect()
    }

    #[test]
    fn a_struct_declares_its_fields_with_docs_defaults_ranges_and_read_only() {
        let s = specs();
        let names: Vec<&str> = s.keys().map(String::as_str).collect();
        assert_eq!(
            names,
            [
                "lead",
                "limits.j1.velocity",
                "mode",
                "names",
                "rate",
                "workspace.max",
                "workspace.min"
            ]
        );
        let rate = &s["rate"];
        assert_eq!(rate.default, ParamValue::Double(60.0));
        assert_eq!(rate.description, "Control rate (Hz).");
        assert_eq!(rate.range, Some((1.0, 1000.0)));
        assert!(rate.read_only, "the struct's readOnly holds for its fields");
        let lead = &s["lead"];
        assert_eq!(lead.default, ParamValue::Integer(4));
        assert!(!lead.read_only, "a field can be live");
        assert_eq!(lead.range, Some((1.0, 20.0)));
        assert_eq!(s["mode"].default, ParamValue::String("careful".into()));
        assert_eq!(s["workspace.min"].length, Some(3));
        assert_eq!(s["workspace.min"].description, "Lower corner (m).");
        assert_eq!(
            s["limits.j1.velocity"].default,
            ParamValue::Double(1.0),
            "a map declares the default's entries"
        );
        assert_eq!(s["names"].param_type(), ParamType::StringArray);
    }

    fn declared() -> ParameterSet {
        ParameterSet::declare(declarations(&Params::default()).unwrap()).unwrap()
    }

    #[test]
    fn the_typed_read_gives_back_the_defaults_and_then_the_overrides() {
        let mut set = declared();
        assert_eq!(read::<Params>(&set).unwrap(), Params::default());
        set.apply_yaml(
            "/n",
            "n:\n  ros__parameters:\n    rate: 120.0\n    mode: fast\n    workspace:\n      min: [0.1, -0.4, 0.03]\n    limits:\n      j1:\n        velocity: 0.5\n",
            "p.yaml",
        )
        .unwrap();
        let p = read::<Params>(&set).unwrap();
        assert_eq!(p.rate, 120.0);
        assert_eq!(p.mode, Mode::Fast);
        assert_eq!(p.workspace.min, [0.1, -0.4, 0.03]);
        assert_eq!(p.limits["j1"].velocity, Some(0.5));
    }

    #[test]
    fn a_file_with_a_misspelt_key_or_a_wrong_length_is_refused() {
        let mut set = declared();
        let err = set
            .apply_yaml("/n", "n:\n  ros__parameters:\n    rte: 5.0\n", "p.yaml")
            .unwrap_err();
        assert!(matches!(err, ParamError::Unknown { .. }), "{err}");
        let err = set
            .apply_yaml(
                "/n",
                "n:\n  ros__parameters:\n    workspace:\n      max: [1.0, 2.0]\n",
                "p.yaml",
            )
            .unwrap_err()
            .to_string();
        assert!(
            err.contains("workspace.max") && err.contains("3 values"),
            "{err}"
        );
    }

    #[test]
    fn a_value_the_struct_refuses_names_the_parameter_and_changes_nothing() {
        let check: crate::parameters::SetCheck =
            std::sync::Arc::new(|s: &ParameterSet| read::<Params>(s).map(|_| ()));
        let mut set = declared().checked_by(check);
        let err = set
            .apply_yaml(
                "/n",
                "n:\n  ros__parameters:\n    mode: reckless\n",
                "p.yaml",
            )
            .unwrap_err()
            .to_string();
        assert!(
            err.contains("p.yaml") && err.contains("'mode'") && err.contains("reckless"),
            "{err}"
        );
        assert_eq!(read::<Params>(&set).unwrap().mode, Mode::Careful);
    }
}
