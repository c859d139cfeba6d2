//! Joint limits: what the URDF gives, and the overlay that parameters put on top of it.
//!
//! Public sources disagree about the GBT-C5A's limits, so every node that drives the arm
//! takes `joint_limits.<joint>.{lower,upper,velocity,effort}` parameters whose defaults are
//! the URDF's ([`JointLimitOverlay::of_arm`]), and applies them with
//! [`RobotModel::apply_limit_overlay`](crate::RobotModel::apply_limit_overlay).

use std::collections::BTreeMap;

use serde::{Deserialize, Serialize};

/// Limits of one joint, in rad (or m for prismatic joints), rad/s (m/s), N·m (N).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct JointLimits {
    pub lower: f64,
    pub upper: f64,
    pub velocity: f64,
    pub effort: f64,
}

impl JointLimits {
    /// Why a set of limits is unusable, if it is. Infinite position limits are allowed
    /// (continuous joints); velocity must be finite and positive because commands are
    /// scaled by it.
    pub fn problem(&self) -> Option<String> {
        if self.lower.is_nan() || self.upper.is_nan() || self.lower > self.upper {
            return Some(format!(
                "position limits [{}, {}] are not an interval",
                self.lower, self.upper
            ));
        }
        if !(self.velocity.is_finite() && self.velocity > 0.0) {
            return Some(format!(
                "velocity limit {} must be finite and positive",
                self.velocity
            ));
        }
        if !(self.effort.is_finite() && self.effort >= 0.0) {
            return Some(format!(
                "effort limit {} must be finite and non-negative",
                self.effort
            ));
        }
        None
    }

    pub fn contains(&self, position: f64) -> bool {
        position >= self.lower && position <= self.upper
    }

    pub fn clamp_position(&self, position: f64) -> f64 {
        position.clamp(self.lower, self.upper)
    }
}

/// A partial change of a joint's limits, as it comes from parameters: only the fields
/// given are replaced.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
#[serde(default, deny_unknown_fields)]
pub struct JointLimitsOverride {
    /// Lower position limit (rad).
    pub lower: Option<f64>,
    /// Upper position limit (rad).
    pub upper: Option<f64>,
    /// Velocity limit (rad/s).
    pub velocity: Option<f64>,
    /// Effort limit (N·m).
    pub effort: Option<f64>,
}

impl JointLimitsOverride {
    pub fn apply_to(&self, limits: &JointLimits) -> JointLimits {
        JointLimits {
            lower: self.lower.unwrap_or(limits.lower),
            upper: self.upper.unwrap_or(limits.upper),
            velocity: self.velocity.unwrap_or(limits.velocity),
            effort: self.effort.unwrap_or(limits.effort),
        }
    }
}

/// Per-joint limit changes by joint name, as the `joint_limits` parameters hold them.
pub type JointLimitOverlay = BTreeMap<String, JointLimitsOverride>;

impl JointLimitsOverride {
    /// Every field given: the limits as they are.
    pub fn all(limits: &JointLimits) -> Self {
        JointLimitsOverride {
            lower: Some(limits.lower),
            upper: Some(limits.upper),
            velocity: Some(limits.velocity),
            effort: Some(limits.effort),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_override_parses_from_parameter_yaml_and_refuses_misspelt_keys() {
        let ok: JointLimitsOverride = serde_yaml::from_str("velocity: 2.5\nupper: 2.0\n").unwrap();
        assert_eq!(ok.velocity, Some(2.5));
        assert_eq!(ok.upper, Some(2.0));
        assert_eq!(ok.lower, None);
        assert!(serde_yaml::from_str::<JointLimitsOverride>("velocty: 2.5\n").is_err());
    }

    #[test]
    fn an_override_changes_only_its_given_fields() {
        let base = JointLimits {
            lower: -1.0,
            upper: 1.0,
            velocity: 2.0,
            effort: 3.0,
        };
        let change = JointLimitsOverride {
            upper: Some(0.5),
            ..Default::default()
        };
        assert_eq!(change.apply_to(&base), JointLimits { upper: 0.5, ..base });
        assert_eq!(
            JointLimitsOverride::all(&base).apply_to(&JointLimits { lower: 9.0, ..base }),
            base
        );
    }
}
