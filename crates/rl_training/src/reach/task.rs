//! The sub-goal task as the paper poses it: drive the tool centre point to a target with
//! normalised joint velocities, rewarded by r = w_target·r_target + w_dist·r_dist (+ an
//! optional tool-orientation term for the grasp approach), success inside a radius.

use serde::Deserialize;

use arm_cell::Workspace;

use super::targets::TRAINING_REGION;

/// Everything that defines a sub-goal task; the training config's `task:` section.
#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ReachTaskConfig {
    /// Control rate (Hz): one action per 1/rate s.
    pub control_rate: f64,
    /// Episode limit in control steps (time-limit truncation, not failure).
    pub max_steps: usize,
    /// Success when the TCP is within this distance of the target (m).
    pub success_radius: f64,
    /// Success also needs the tool axis within this angle of straight down (rad); none:
    /// orientation is free.
    pub success_tilt: Option<f64>,
    /// r_target: the bonus on the success step, and its weight.
    pub target_bonus: f64,
    pub target_weight: f64,
    /// r_dist = −‖p_tcp − p_target‖ per step, and its weight.
    pub distance_weight: f64,
    /// Weight of the progress term (d_before − d_after) per step: potential-based
    /// shaping (Ng et al. 1999), which leaves the optimal policy unchanged; 0 is the
    /// paper's reward.
    pub progress_weight: f64,
    /// Weight of −(1 − cos tilt) per step; 0 leaves orientation to the policy.
    pub orientation_weight: f64,
    /// A TCP below this height has hit the table: the episode ends with the penalty.
    pub floor_z: f64,
    pub floor_penalty: f64,
    /// Action 1.0 commands this fraction of each joint's velocity limit.
    pub action_scale: f64,
    /// Where targets (and random start poses) are drawn from.
    pub workspace: Workspace,
    /// Start poses: HOME plus uniform noise of this amplitude (rad) ...
    pub home_noise: f64,
    /// ... or, with this probability, a random reachable pose of the workspace.
    pub random_start_probability: f64,
    /// Joint acceleration limit of the kinematic training model (rad/s²).
    pub acceleration_limit: f64,
}

impl Default for ReachTaskConfig {
    /// The paper's reach ("move to point") task: 60 Hz, 0.05 m, 10·r_target + 1·r_dist.
    fn default() -> Self {
        ReachTaskConfig {
            control_rate: 60.0,
            max_steps: 200,
            success_radius: 0.05,
            success_tilt: None,
            target_bonus: 100.0,
            target_weight: 10.0,
            distance_weight: 1.0,
            progress_weight: 0.0,
            orientation_weight: 0.0,
            floor_z: 0.005,
            floor_penalty: 100.0,
            action_scale: 1.0,
            workspace: TRAINING_REGION,
            home_noise: 0.05,
            random_start_probability: 0.5,
            acceleration_limit: arm_model::DEFAULT_ACCELERATION_LIMIT,
        }
    }
}

impl ReachTaskConfig {
    pub fn dt(&self) -> f64 {
        1.0 / self.control_rate
    }

    /// The first thing wrong with the config, if any.
    pub fn problem(&self) -> Option<String> {
        let positive = [
            ("control_rate", self.control_rate),
            ("success_radius", self.success_radius),
            ("action_scale", self.action_scale),
            ("acceleration_limit", self.acceleration_limit),
        ];
        if let Some((name, v)) = positive.iter().find(|(_, v)| !(v.is_finite() && *v > 0.0)) {
            return Some(format!("task.{name} = {v} must be finite and positive"));
        }
        if self.max_steps == 0 {
            return Some("task.max_steps must be at least 1".into());
        }
        if !(0.0..=1.0).contains(&self.random_start_probability) {
            return Some("task.random_start_probability must be in [0, 1]".into());
        }
        if let Some(t) = self.success_tilt {
            if !(t.is_finite() && t > 0.0) {
                return Some(format!("task.success_tilt = {t} must be positive"));
            }
        }
        let finite = [
            self.target_bonus,
            self.target_weight,
            self.distance_weight,
            self.orientation_weight,
            self.progress_weight,
            self.floor_z,
            self.floor_penalty,
            self.home_noise,
        ];
        if finite.iter().any(|v| !v.is_finite()) {
            return Some("task weights, floor_z and home_noise must be finite".into());
        }
        self.workspace.problem()
    }

    /// 1 − cos of the angle between the tool axis and straight down.
    pub fn tilt_cost(tool_z_z: f64) -> f64 {
        1.0 + tool_z_z
    }

    pub fn success(&self, distance: f64, tool_z_z: f64) -> bool {
        distance < self.success_radius
            && self
                .success_tilt
                .is_none_or(|t| Self::tilt_cost(tool_z_z) <= 1.0 - t.cos())
    }

    /// The per-step reward: the paper's composite (reach part) plus the options.
    pub fn reward(
        &self,
        previous_distance: f64,
        distance: f64,
        tool_z_z: f64,
        success: bool,
        hit_floor: bool,
    ) -> f64 {
        let mut r = -self.distance_weight * distance
            + self.progress_weight * (previous_distance - distance)
            - self.orientation_weight * Self::tilt_cost(tool_z_z);
        if success {
            r += self.target_weight * self.target_bonus;
        }
        if hit_floor {
            r -= self.floor_penalty;
        }
        r
    }
}
