//! A policy's action distribution: a diagonal Gaussian over the normalised joint
//! velocities and, for a whole-task policy, a three-way choice for the gripper (open,
//! keep, close).
//!
//! Why the gripper is a choice and not a Gaussian dimension: a deployed policy acts on its
//! mode, and a Gaussian's mean can settle below the close threshold while the training
//! noise alone closes the gripper often enough to learn from — the trained policy then
//! never grasps (one of three seeds of the whole-task recipe did exactly that). A choice's
//! mode is the option training found best.

use serde::{Deserialize, Serialize};
use tch::{Kind, Tensor};

/// How the last action dimension drives a gripper, if the policy has one.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum GripperAction {
    /// Every action dimension is Gaussian (reach policies, and whole-task policies trained
    /// before the choice existed: their gripper is their last Gaussian dimension).
    #[default]
    Continuous,
    /// The last action is one of open (−1), keep (0) and close (+1).
    OpenKeepClose,
}

/// The gripper's options, in the order of the network's logits, as action values.
const GRIPPER_OPTIONS: [f64; 3] = [-1.0, 0.0, 1.0];

impl GripperAction {
    /// The actor's outputs for `action` action dimensions.
    pub fn actor_outputs(self, action: i64) -> i64 {
        match self {
            GripperAction::Continuous => action,
            GripperAction::OpenKeepClose => action - 1 + GRIPPER_OPTIONS.len() as i64,
        }
    }

    /// How many action dimensions are Gaussian.
    pub fn gaussian_dimensions(self, action: i64) -> i64 {
        match self {
            GripperAction::Continuous => action,
            GripperAction::OpenKeepClose => action - 1,
        }
    }
}

/// The distribution over a batch's actions (batch × action).
pub struct ActionDistribution {
    /// Means of the Gaussian dimensions (batch × gaussian).
    pub mean: Tensor,
    /// Their log standard deviations, broadcast to the batch.
    pub log_std: Tensor,
    /// The gripper's logits over open, keep, close (batch × 3), if it is a choice.
    pub gripper_logits: Option<Tensor>,
}

impl ActionDistribution {
    /// Splits the actor's raw output (batch × outputs) into the distribution's parts.
    pub fn from_actor(output: Tensor, log_std: &Tensor, gripper: GripperAction) -> Self {
        match gripper {
            GripperAction::Continuous => ActionDistribution {
                log_std: log_std.expand_as(&output),
                mean: output,
                gripper_logits: None,
            },
            GripperAction::OpenKeepClose => {
                let gaussian = output.size()[1] - GRIPPER_OPTIONS.len() as i64;
                let mean = output.narrow(1, 0, gaussian);
                ActionDistribution {
                    log_std: log_std.expand_as(&mean),
                    gripper_logits: Some(output.narrow(1, gaussian, GRIPPER_OPTIONS.len() as i64)),
                    mean,
                }
            }
        }
    }

    /// A sample from standard normal noise (batch × gaussian) and, for the gripper's choice,
    /// uniform draws in [0, 1) (batch). Panics when the distribution has a gripper choice
    /// and no draws are given.
    pub fn sample(&self, normal: &Tensor, uniform: Option<&Tensor>) -> Tensor {
        let continuous = &self.mean + self.log_std.exp() * normal;
        match &self.gripper_logits {
            None => continuous,
            Some(logits) => {
                let uniform = uniform.expect("a gripper choice is drawn from uniform draws");
                // Inverse-CDF sampling: the option is how many cumulative probabilities the
                // draw passes.
                let cumulative = logits.softmax(-1, Kind::Float).cumsum(-1, Kind::Float);
                let index = uniform
                    .unsqueeze(1)
                    .ge_tensor(&cumulative)
                    .sum_dim_intlist(-1, true, Kind::Int64)
                    .clamp_max(GRIPPER_OPTIONS.len() as i64 - 1);
                Tensor::cat(&[continuous, option_value(&index)], 1)
            }
        }
    }

    /// Log-probability of `actions` (batch × action), summed over the dimensions.
    pub fn log_prob(&self, actions: &Tensor) -> Tensor {
        let gaussian = self.mean.size()[1];
        let a = actions.narrow(1, 0, gaussian);
        let z = (&a - &self.mean) / self.log_std.exp();
        let lp = (z.pow_tensor_scalar(2) * -0.5
            - &self.log_std
            - 0.5 * (2.0 * std::f64::consts::PI).ln())
        .sum_dim_intlist(-1, false, Kind::Float);
        match &self.gripper_logits {
            None => lp,
            Some(logits) => {
                let index = option_index(&actions.narrow(1, gaussian, 1));
                let choice = logits
                    .log_softmax(-1, Kind::Float)
                    .gather(1, &index, false)
                    .squeeze_dim(-1);
                lp + choice
            }
        }
    }

    /// Entropy per sample.
    pub fn entropy(&self) -> Tensor {
        let gaussian = (&self.log_std + 0.5 * (1.0 + (2.0 * std::f64::consts::PI).ln()))
            .sum_dim_intlist(-1, false, Kind::Float);
        match &self.gripper_logits {
            None => gaussian,
            Some(logits) => {
                let log_p = logits.log_softmax(-1, Kind::Float);
                gaussian - (log_p.exp() * &log_p).sum_dim_intlist(-1, false, Kind::Float)
            }
        }
    }

    /// How far the policy is from demonstrated `actions` (batch × action), per batch: the
    /// mean squared error of the Gaussian means to the demonstrated values clipped to
    /// [-1, 1] (what the deployed policy's mode can command), plus, for a gripper choice,
    /// the cross-entropy of the demonstrated options, each option shown counting equally
    /// however rarely it is shown. Means only, not the log-likelihood: imitation should
    /// move what the policy does, not shrink its exploration noise.
    ///
    /// Why the balance: a demonstrated grasp closes once in about a hundred steps, and on
    /// the unweighted cross-entropy a cloned policy came down onto the block and never
    /// closed.
    pub fn imitation_loss(&self, actions: &Tensor) -> Tensor {
        let gaussian = self.mean.size()[1];
        let target = actions.narrow(1, 0, gaussian).clamp(-1.0, 1.0);
        let squared = (&self.mean - target).pow_tensor_scalar(2).mean(Kind::Float);
        match &self.gripper_logits {
            None => squared,
            Some(logits) => {
                let index = option_index(&actions.narrow(1, gaussian, 1));
                let shown = index
                    .squeeze_dim(1)
                    .one_hot(GRIPPER_OPTIONS.len() as i64)
                    .to_kind(Kind::Float);
                let counts = shown.sum_dim_intlist(0, true, Kind::Float);
                let options_shown = counts.gt(0.0).sum(Kind::Float);
                // Each row weighs 1 / (rows showing its option · options shown).
                let weights =
                    (&shown / counts.clamp_min(1.0)).sum_dim_intlist(1, false, Kind::Float)
                        / options_shown;
                let surprise = -logits
                    .log_softmax(-1, Kind::Float)
                    .gather(1, &index, false)
                    .squeeze_dim(1);
                squared + (surprise * weights).sum(Kind::Float)
            }
        }
    }

    /// The deterministic action: the Gaussian means clipped to [-1, 1] and the gripper's
    /// most likely option.
    pub fn mode(&self) -> Tensor {
        let continuous = self.mean.clamp(-1.0, 1.0);
        match &self.gripper_logits {
            None => continuous,
            Some(logits) => {
                let index = logits.argmax(-1, true);
                Tensor::cat(&[continuous, option_value(&index)], 1)
            }
        }
    }
}

/// Option indices (batch × 1, int64) as action values (batch × 1, float).
fn option_value(index: &Tensor) -> Tensor {
    index.to_kind(Kind::Float) + GRIPPER_OPTIONS[0]
}

/// Action values (batch × 1) as option indices (batch × 1, int64).
fn option_index(value: &Tensor) -> Tensor {
    (value - GRIPPER_OPTIONS[0])
        .round()
        .clamp(0.0, GRIPPER_OPTIONS.len() as f64 - 1.0)
        .to_kind(Kind::Int64)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn choice(logits: &[f32]) -> ActionDistribution {
        let n = logits.len() as i64 / 3;
        let output = Tensor::cat(
            &[
                Tensor::zeros([n, 2], (Kind::Float, tch::Device::Cpu)),
                Tensor::from_slice(logits).view([n, 3]),
            ],
            1,
        );
        ActionDistribution::from_actor(
            output,
            &Tensor::from_slice(&[-1.0f32, -1.0]),
            GripperAction::OpenKeepClose,
        )
    }

    fn values(t: &Tensor) -> Vec<f32> {
        Vec::<f32>::try_from(&t.to_kind(Kind::Float).flatten(0, -1)).unwrap()
    }

    #[test]
    fn the_mode_is_the_most_likely_gripper_option() {
        let d = choice(&[0.0, 2.0, 0.5, 3.0, 0.0, 2.9, -1.0, 0.0, 4.0]);
        let m = values(&d.mode());
        assert_eq!(m, vec![0.0, 0.0, 0.0, 0.0, 0.0, -1.0, 0.0, 0.0, 1.0]);
    }

    #[test]
    fn sampled_gripper_options_follow_their_probabilities() {
        // p = softmax(0, ln 2, ln 7) = (0.1, 0.2, 0.7).
        let n = 4000;
        let logits: Vec<f32> = (0..n).flat_map(|_| [0.0, 2f32.ln(), 7f32.ln()]).collect();
        let d = choice(&logits);
        let uniform: Vec<f32> = (0..n).map(|i| (i as f32 + 0.5) / n as f32).collect();
        let normal = Tensor::zeros([n as i64, 2], (Kind::Float, tch::Device::Cpu));
        let a = values(&d.sample(&normal, Some(&Tensor::from_slice(&uniform))));
        let share = |v: f32| a.chunks(3).filter(|r| r[2] == v).count() as f64 / n as f64;
        assert!((share(-1.0) - 0.1).abs() < 0.01, "{}", share(-1.0));
        assert!((share(0.0) - 0.2).abs() < 0.01, "{}", share(0.0));
        assert!((share(1.0) - 0.7).abs() < 0.01, "{}", share(1.0));
    }

    #[test]
    fn imitation_costs_the_squared_error_of_the_means_and_each_shown_options_surprise_equally() {
        // Means (0, 0); p = (0.1, 0.2, 0.7) over open, keep, close, on every row.
        let d = choice(&[0.0, 2f32.ln(), 7f32.ln()].repeat(4));
        // Joints (0.5, −3 → clipped to −1) then zeros; one close shown, three opens.
        let a = Tensor::from_slice(&[
            0.5f32, -3.0, 1.0, 0.0, 0.0, -1.0, 0.0, 0.0, -1.0, 0.0, 0.0, -1.0,
        ])
        .view([4, 3]);
        let loss = d.imitation_loss(&a).double_value(&[]);
        let squared = (0.25 + 1.0) / 8.0;
        // The one close weighs as much as the three opens together.
        let surprise = -(0.7f64.ln() + 0.1f64.ln()) / 2.0;
        assert!((loss - (squared + surprise)).abs() < 1e-5, "{loss}");
        // Demonstrating what the policy already does most costs least.
        let at_mode = d.imitation_loss(&d.mode()).double_value(&[]);
        assert!((at_mode + 0.7f64.ln()).abs() < 1e-5, "{at_mode}");
    }

    #[test]
    fn the_log_probability_of_a_choice_is_its_log_softmax() {
        let d = choice(&[0.0, 2f32.ln(), 7f32.ln()]);
        // The Gaussian part at its mean: −log σ − ½ log 2π per dimension.
        let gaussian = 2.0 * (1.0 - 0.5 * (2.0 * std::f64::consts::PI).ln());
        for (value, p) in [(-1.0f32, 0.1f64), (0.0, 0.2), (1.0, 0.7)] {
            let a = Tensor::from_slice(&[0.0f32, 0.0, value]).view([1, 3]);
            let lp = d.log_prob(&a).double_value(&[0]);
            assert!((lp - (gaussian + p.ln())).abs() < 1e-5, "{value}: {lp}");
        }
        let h = d.entropy().double_value(&[0]);
        let gaussian_h = 2.0 * (-1.0 + 0.5 * (1.0 + (2.0 * std::f64::consts::PI).ln()));
        let choice_h = -[0.1f64, 0.2, 0.7].iter().map(|p| p * p.ln()).sum::<f64>();
        assert!((h - gaussian_h - choice_h).abs() < 1e-5, "{h}");
    }
}
