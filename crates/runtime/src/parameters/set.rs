//! The declared parameters of one node and their current values, changed only through
//! checks: type, range, length, finiteness, read-only, and the node's own whole-set check.

use std::collections::BTreeMap;
use std::fmt;
use std::sync::Arc;

use crate::parameters::{FromParam, ParamError, ParamSpec, ParamValue};

/// A check of the whole set, run after every change (the typed read of a node's parameter
/// struct): a change it refuses is undone.
pub type SetCheck = Arc<dyn Fn(&ParameterSet) -> Result<(), ParamError> + Send + Sync>;

/// The declared parameters of one node and their current values.
#[derive(Clone, Default)]
pub struct ParameterSet {
    pub(crate) entries: BTreeMap<String, (ParamSpec, ParamValue)>,
    check: Option<SetCheck>,
}

impl fmt::Debug for ParameterSet {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("ParameterSet")
            .field("entries", &self.entries)
            .field("checked", &self.check.is_some())
            .finish()
    }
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

    /// Runs `check` after every change from now on; a change it refuses is undone.
    pub fn checked_by(mut self, check: SetCheck) -> Self {
        self.check = Some(check);
        self
    }

    /// Replaces a value at start-up (a params file, `-p`), read-only or not.
    pub(crate) fn override_value(
        &mut self,
        origin: &str,
        node_fqn: &str,
        key: &str,
        value: ParamValue,
    ) -> Result<(), ParamError> {
        let Some((spec, _)) = self.entries.get(key) else {
            return Err(ParamError::Unknown {
                origin: origin.to_string(),
                node: node_fqn.to_string(),
                key: key.to_string(),
                known: self.entries.keys().cloned().collect::<Vec<_>>().join(", "),
            });
        };
        let new = check_value(origin, spec, value)?;
        self.replace_checked(key, new, origin)
    }

    /// Puts `value` in, then runs the whole-set check; undoes the change if it fails.
    fn replace_checked(
        &mut self,
        key: &str,
        value: ParamValue,
        origin: &str,
    ) -> Result<(), ParamError> {
        let slot = &mut self.entries.get_mut(key).expect("checked by the caller").1;
        let old = std::mem::replace(slot, value);
        if let Some(check) = self.check.clone() {
            if let Err(e) = check(self) {
                self.entries.get_mut(key).expect("present").1 = old;
                return Err(match e {
                    ParamError::Invalid { reason, .. } => ParamError::Invalid {
                        origin: origin.to_string(),
                        reason,
                    },
                    other => other,
                });
            }
        }
        Ok(())
    }

    /// A live change (parameter services): refused for read-only parameters.
    pub fn set(&mut self, key: &str, value: ParamValue) -> Result<(), ParamError> {
        let (spec, _) = self
            .entries
            .get(key)
            .ok_or_else(|| ParamError::NotDeclared {
                key: key.to_string(),
            })?;
        if spec.read_only {
            return Err(ParamError::ReadOnly {
                key: key.to_string(),
            });
        }
        // As rclcpp: a live change keeps the type (start-up overrides may widen an integer).
        if value.param_type() != spec.param_type() {
            return Err(ParamError::TypeChange {
                key: key.to_string(),
                declared: spec.param_type(),
                given: value.param_type(),
            });
        }
        let new = check_value("set_parameters", spec, value)?;
        self.replace_checked(key, new, "set_parameters")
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
    if let Some(n) = spec.length {
        if let Some(got) = value.array_len().filter(|&got| got != n) {
            return Err(ParamError::BadValue {
                origin: origin.to_string(),
                key: spec.name.clone(),
                reason: format!("expects {n} values, got {got}"),
            });
        }
    }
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
