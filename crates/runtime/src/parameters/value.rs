//! Parameter values with ROS 2's parameter types, and the Rust types they are read as.

use std::fmt;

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

    /// The number of elements of an array value.
    pub fn array_len(&self) -> Option<usize> {
        match self {
            ParamValue::BoolArray(v) => Some(v.len()),
            ParamValue::IntegerArray(v) => Some(v.len()),
            ParamValue::DoubleArray(v) => Some(v.len()),
            ParamValue::StringArray(v) => Some(v.len()),
            _ => None,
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
