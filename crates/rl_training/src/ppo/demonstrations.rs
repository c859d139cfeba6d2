//! Demonstrations for PPO to imitate early in training (the behaviour-cloning term of
//! DAPG, Rajeswaran et al. 2018): state–action pairs from a scripted controller, and a
//! weight that falls linearly to zero so that the reward alone shapes the final policy.

use serde::Deserialize;

/// A training config's `demonstrations:` section (absent: pure PPO).
#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct DemonstrationConfig {
    /// Demonstrated episodes that reached their goal, collected before training.
    pub episodes: usize,
    /// Minibatches of imitation alone before the first rollout (behaviour cloning), so PPO
    /// starts from a policy that does what was shown.
    pub pretrain_steps: usize,
    /// Weight of the imitation loss beside the PPO loss at the start of training ...
    pub weight: f64,
    /// ... falling linearly to zero when this fraction of the budget is spent.
    pub until: f64,
    /// Standard deviation of the noise added to the demonstrator's joint actions while it
    /// runs (its clean actions are what is imitated): the demonstrations then cover the
    /// states just off its path that a learning policy visits, and how to get back.
    pub noise: f64,
}

impl Default for DemonstrationConfig {
    fn default() -> Self {
        DemonstrationConfig {
            episodes: 256,
            pretrain_steps: 3000,
            weight: 1.0,
            until: 0.5,
            noise: 0.2,
        }
    }
}

impl DemonstrationConfig {
    pub fn problem(&self) -> Option<String> {
        if self.episodes == 0 {
            return Some("demonstrations.episodes must be at least 1".into());
        }
        if !(self.weight.is_finite() && self.weight > 0.0) {
            return Some(format!(
                "demonstrations.weight = {} must be finite and positive",
                self.weight
            ));
        }
        if !(self.until > 0.0 && self.until <= 1.0) {
            return Some(format!(
                "demonstrations.until = {} must be in (0, 1]",
                self.until
            ));
        }
        if !(self.noise.is_finite() && self.noise >= 0.0) {
            return Some(format!(
                "demonstrations.noise = {} must be finite and non-negative",
                self.noise
            ));
        }
        None
    }

    /// The imitation weight when `progress` (0..1) of the budget is spent.
    pub fn weight_at(&self, progress: f64) -> f64 {
        self.weight * (1.0 - progress / self.until).max(0.0)
    }
}

/// Demonstrated steps: each environment observation and the action shown in it.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Demonstrations {
    /// Rows of the environment's observation size.
    pub observations: Vec<f32>,
    /// Rows of the environment's action size.
    pub actions: Vec<f32>,
    /// Episodes the steps come from ...
    pub episodes: usize,
    /// ... of the episodes the demonstrator was run on (the others failed, or were not its
    /// to show).
    pub tried: usize,
}

impl Demonstrations {
    /// Appends one episode's steps.
    pub fn push_episode(&mut self, observations: &[f32], actions: &[f32]) {
        self.observations.extend_from_slice(observations);
        self.actions.extend_from_slice(actions);
        self.episodes += 1;
    }

    /// Demonstrated steps, for rows of `action_size` actions.
    pub fn steps(&self, action_size: usize) -> usize {
        self.actions.len() / action_size.max(1)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_imitation_weight_falls_linearly_to_zero_and_stays_there() {
        let c = DemonstrationConfig {
            weight: 2.0,
            until: 0.4,
            ..Default::default()
        };
        assert_eq!(c.weight_at(0.0), 2.0);
        assert!((c.weight_at(0.2) - 1.0).abs() < 1e-12);
        assert_eq!(c.weight_at(0.4), 0.0);
        assert_eq!(c.weight_at(0.9), 0.0);
    }

    #[test]
    fn a_config_without_episodes_weight_or_schedule_is_refused() {
        let ok = DemonstrationConfig::default();
        assert_eq!(ok.problem(), None);
        for bad in [
            DemonstrationConfig {
                episodes: 0,
                ..ok.clone()
            },
            DemonstrationConfig {
                weight: 0.0,
                ..ok.clone()
            },
            DemonstrationConfig {
                until: 0.0,
                ..ok.clone()
            },
            DemonstrationConfig {
                until: 1.5,
                ..ok.clone()
            },
            DemonstrationConfig {
                noise: f64::NAN,
                ..ok.clone()
            },
        ] {
            assert!(bad.problem().is_some(), "{bad:?} accepted");
        }
    }
}
