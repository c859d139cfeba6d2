//! The PPO trainer: collects a rollout from a batch of environments with the current
//! policy, then runs the clipped-surrogate epochs over it; each iteration reports its
//! losses and where its time went.

use std::time::Instant;
use tch::{nn, nn::OptimizerConfig, Kind, Tensor};

use super::{
    BatchEnvironment, DemonstrationConfig, Demonstrations, PpoConfig, RolloutBuffer, RunningMeanStd,
};
use crate::rng::Rng;
use arm_model::RobotModel;
use rl_planner::{ActorCritic, PolicySpec};

/// What one rollout and update did, for the training curve.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct UpdateStats {
    pub update: usize,
    pub env_steps: u64,
    pub learning_rate: f64,
    pub episodes: usize,
    /// Over the episodes that ended in this rollout (NaN when none did).
    pub mean_return: f64,
    pub success_rate: f64,
    pub mean_episode_length: f64,
    pub policy_loss: f64,
    pub value_loss: f64,
    pub entropy: f64,
    pub approx_kl: f64,
    pub clip_fraction: f64,
    pub std: f64,
    /// The imitation term's weight in this update and its loss (0 without demonstrations).
    pub imitation_weight: f64,
    pub imitation_loss: f64,
    /// Wall time of this iteration's parts (s): stepping the environments, the rest of the
    /// rollout (sampling actions, normalising, advantages), and the PPO epochs.
    pub environment_s: f64,
    pub sampling_s: f64,
    pub update_s: f64,
}

pub struct PpoTrainer {
    pub config: PpoConfig,
    pub policy: ActorCritic,
    optimizer: nn::Optimizer,
    observation_stats: RunningMeanStd,
    return_stats: RunningMeanStd,
    discounted_returns: Vec<f64>,
    episode_returns: Vec<f64>,
    episode_lengths: Vec<usize>,
    buffer: RolloutBuffer,
    pub env_steps: u64,
    pub updates: usize,
    /// Row sizes of the environments' observations and actions.
    observation_size: usize,
    action_size: usize,
    rng: Rng,
    imitation: Option<Imitation>,
}

/// Demonstrations as the network sees them, and how much to imitate them.
struct Imitation {
    /// The demonstrated observations' network inputs (raw: normalised when used, with the
    /// statistics of the moment, as the rollouts are).
    inputs: Vec<f32>,
    actions: Vec<f32>,
    config: DemonstrationConfig,
}

fn to_vec(t: &Tensor) -> Vec<f32> {
    Vec::<f32>::try_from(&t.to_kind(Kind::Float).flatten(0, -1)).expect("float tensor")
}

impl PpoTrainer {
    /// Seeds libtorch's generator; the observation normaliser starts from the
    /// environments' initial observations.
    pub fn new<E: BatchEnvironment>(
        config: PpoConfig,
        seed: u64,
        model: &RobotModel,
        env: &E,
    ) -> Result<Self, String> {
        if let Some(p) = config.problem() {
            return Err(p);
        }
        if env.len() != config.n_envs {
            return Err(format!(
                "{} environments for ppo.n_envs = {}",
                env.len(),
                config.n_envs
            ));
        }
        // libtorch's generator is global: seed and initialise under a lock so trainers on
        // other threads cannot interleave; the rollout noise and minibatch order come from
        // the trainer's own generator.
        static INIT: std::sync::Mutex<()> = std::sync::Mutex::new(());
        let guard = INIT.lock().unwrap_or_else(|p| p.into_inner());
        tch::manual_seed(seed as i64);
        let policy = ActorCritic::new(
            PolicySpec {
                observation: env.observation_size() as i64,
                action: env.action_size() as i64,
                hidden: config.hidden,
                features: config.features,
                gripper: config.gripper,
            },
            model,
        );
        drop(guard);
        let input_size = policy.features.size();
        policy.set_log_std(config.initial_log_std);
        let optimizer = nn::Adam {
            eps: 1e-5,
            ..Default::default()
        }
        .build(&policy.vs, config.learning_rate)
        .map_err(|e| e.to_string())?;
        let observation_stats = RunningMeanStd::new(input_size);
        let n = config.n_envs;
        let action_size = env.action_size();
        Ok(PpoTrainer {
            buffer: RolloutBuffer::new(config.n_steps, n, input_size, action_size),
            config,
            policy,
            optimizer,
            observation_stats,
            return_stats: RunningMeanStd::new(1),
            discounted_returns: vec![0.0; n],
            episode_returns: vec![0.0; n],
            episode_lengths: vec![0; n],
            env_steps: 0,
            updates: 0,
            observation_size: env.observation_size(),
            action_size,
            rng: Rng::new(seed ^ 0x7070),
            imitation: None,
        })
    }

    /// Adds an imitation term on `demonstrations` (rows of the environments' sizes) to
    /// every minibatch's loss, weighted as `config` says; none when they hold no step.
    pub fn imitate(&mut self, demonstrations: &Demonstrations, config: DemonstrationConfig) {
        let steps = demonstrations.steps(self.action_size);
        if steps == 0 {
            self.imitation = None;
            return;
        }
        let observations = &demonstrations.observations[..steps * self.observation_size];
        let inputs = self.policy.features.compute(observations);
        if config.pretrain_steps > 0 {
            // The normaliser must know these states before anything is learnt on them.
            self.observation_stats.update(&inputs);
        }
        let pretrain_steps = config.pretrain_steps;
        self.imitation = Some(Imitation {
            inputs,
            actions: demonstrations.actions[..steps * self.action_size].to_vec(),
            config,
        });
        let size = self.config.minibatch_size;
        for _ in 0..pretrain_steps {
            let (x, a) = self
                .demonstration_minibatch(size)
                .expect("imitation was just set");
            let (shown, _) = self.policy.distribution(&x);
            self.optimizer
                .backward_step_clip_norm(&shown.imitation_loss(&a), self.config.max_grad_norm);
        }
        self.policy
            .set_normaliser(&self.observation_stats.mean, &self.observation_stats.var);
    }

    /// A random minibatch of the demonstrations, normalised, and the actions shown.
    fn demonstration_minibatch(&mut self, size: usize) -> Option<(Tensor, Tensor)> {
        let imitation = self.imitation.as_ref()?;
        let width = self.policy.features.size();
        let steps = imitation.actions.len() / self.action_size;
        let rows: Vec<usize> = (0..size).map(|_| self.rng.index(steps)).collect();
        let inputs: Vec<f32> = rows
            .iter()
            .flat_map(|&r| imitation.inputs[r * width..(r + 1) * width].iter().copied())
            .collect();
        let actions: Vec<f32> = rows
            .iter()
            .flat_map(|&r| {
                imitation.actions[r * self.action_size..(r + 1) * self.action_size]
                    .iter()
                    .copied()
            })
            .collect();
        let x = Tensor::from_slice(&self.normalise(&inputs)).view([size as i64, width as i64]);
        let a = Tensor::from_slice(&actions).view([size as i64, self.action_size as i64]);
        Some((x, a))
    }

    /// Normalised copies of raw observations, with the current statistics (as SB3's
    /// VecNormalize: the buffer holds what the policy saw, so log-probabilities stay
    /// consistent however the statistics move).
    fn normalise(&self, input: &[f32]) -> Vec<f32> {
        let s = &self.observation_stats;
        input
            .chunks_exact(self.observation_stats.mean.len())
            .flat_map(|row| {
                row.iter().enumerate().map(|(k, &x)| {
                    (((x as f64 - s.mean[k]) / (s.var[k] + 1e-8).sqrt()).clamp(-10.0, 10.0)) as f32
                })
            })
            .collect()
    }

    fn values_of(&self, normalised: &[f32]) -> Vec<f32> {
        let _g = tch::no_grad_guard();
        let x = Tensor::from_slice(normalised).view([-1, self.policy.features.size() as i64]);
        to_vec(&self.policy.forward_normalised(&x).1)
    }

    /// One rollout and one PPO update; `progress` (0..1) sets the learning rate.
    pub fn iterate<E: BatchEnvironment>(&mut self, env: &mut E, progress: f64) -> UpdateStats {
        let mut stats = UpdateStats {
            update: self.updates + 1,
            ..Default::default()
        };
        let (mut ret_sum, mut succ, mut len_sum) = (0.0, 0usize, 0usize);
        let n = self.config.n_envs;
        let obs_size = self.observation_size;
        let gamma = self.config.gamma;
        self.buffer.clear();
        let (mut rewards, mut dones) = (vec![0f32; n], vec![0f32; n]);
        let rollout_start = Instant::now();
        while !self.buffer.is_full() {
            let input = self.policy.features.compute(env.observations());
            self.observation_stats.update(&input);
            let obs = self.normalise(&input);
            let (actions, log_probs, values) = {
                let _g = tch::no_grad_guard();
                let x =
                    Tensor::from_slice(&obs).view([n as i64, self.policy.features.size() as i64]);
                let (distribution, value) = self.policy.distribution(&x);
                let gaussian = distribution.mean.size()[1];
                let noise: Vec<f32> = (0..n as i64 * gaussian)
                    .map(|_| self.rng.normal() as f32)
                    .collect();
                let noise = Tensor::from_slice(&noise).view([n as i64, gaussian]);
                // Drawn only for a gripper choice, so a Gaussian-only policy's noise stream
                // is what it always was.
                let uniform = distribution.gripper_logits.is_some().then(|| {
                    let u: Vec<f32> = (0..n).map(|_| self.rng.uniform() as f32).collect();
                    Tensor::from_slice(&u)
                });
                let a = distribution.sample(&noise, uniform.as_ref());
                let lp = distribution.log_prob(&a);
                (to_vec(&a), to_vec(&lp), to_vec(&value))
            };
            let step_start = Instant::now();
            env.step(&actions);
            stats.environment_s += step_start.elapsed().as_secs_f64();
            self.env_steps += n as u64;
            let mut truncated = Vec::new();
            for i in 0..n {
                let r = env.results()[i];
                self.episode_returns[i] += r.reward;
                self.episode_lengths[i] += 1;
                // Return normalisation (as SB3's VecNormalize): scale by the running
                // std of the discounted return, never shift.
                self.discounted_returns[i] = self.discounted_returns[i] * gamma + r.reward;
                rewards[i] = r.reward as f32;
                dones[i] = if r.terminated || r.truncated {
                    1.0
                } else {
                    0.0
                };
                if r.truncated {
                    truncated.push(i);
                }
                if r.terminated || r.truncated {
                    stats.episodes += 1;
                    ret_sum += self.episode_returns[i];
                    len_sum += self.episode_lengths[i];
                    succ += r.success as usize;
                    self.episode_returns[i] = 0.0;
                    self.episode_lengths[i] = 0;
                }
            }
            let drs: Vec<f32> = self.discounted_returns.iter().map(|&v| v as f32).collect();
            self.return_stats.update(&drs);
            let scale = if self.config.normalise_rewards {
                1.0 / (self.return_stats.var[0] + 1e-8).sqrt()
            } else {
                1.0
            };
            for i in 0..n {
                rewards[i] = ((rewards[i] as f64 * scale).clamp(-10.0, 10.0)) as f32;
                if dones[i] == 1.0 {
                    self.discounted_returns[i] = 0.0;
                }
            }
            if !truncated.is_empty() {
                // A time limit is not a terminal state: bootstrap from the final observation.
                let finals: Vec<f32> = truncated
                    .iter()
                    .flat_map(|&i| {
                        env.final_observations()[i * obs_size..(i + 1) * obs_size].to_vec()
                    })
                    .collect();
                let v = self.values_of(&self.normalise(&self.policy.features.compute(&finals)));
                for (k, &i) in truncated.iter().enumerate() {
                    rewards[i] += (gamma as f32) * v[k];
                }
            }
            self.buffer
                .push(&obs, &actions, &log_probs, &values, &rewards, &dones);
        }
        let last_values =
            self.values_of(&self.normalise(&self.policy.features.compute(env.observations())));
        self.buffer
            .compute_advantages(&last_values, gamma, self.config.gae_lambda);
        if stats.episodes > 0 {
            stats.mean_return = ret_sum / stats.episodes as f64;
            stats.success_rate = succ as f64 / stats.episodes as f64;
            stats.mean_episode_length = len_sum as f64 / stats.episodes as f64;
        } else {
            stats.mean_return = f64::NAN;
            stats.success_rate = f64::NAN;
            stats.mean_episode_length = f64::NAN;
        }
        stats.learning_rate = self.config.learning_rate_at(progress);
        stats.imitation_weight = self
            .imitation
            .as_ref()
            .map_or(0.0, |i| i.config.weight_at(progress));
        stats.sampling_s = rollout_start.elapsed().as_secs_f64() - stats.environment_s;
        let update_start = Instant::now();
        self.update(&mut stats);
        stats.update_s = update_start.elapsed().as_secs_f64();
        self.policy
            .set_normaliser(&self.observation_stats.mean, &self.observation_stats.var);
        self.updates += 1;
        stats.env_steps = self.env_steps;
        stats
    }

    fn update(&mut self, stats: &mut UpdateStats) {
        let c = self.config.clone();
        self.optimizer.set_lr(stats.learning_rate);
        let b = self.buffer.observations.len() / self.policy.features.size();
        let obs = Tensor::from_slice(&self.buffer.observations)
            .view([b as i64, self.policy.features.size() as i64]);
        let actions =
            Tensor::from_slice(&self.buffer.actions).view([b as i64, self.action_size as i64]);
        let old_log_probs = Tensor::from_slice(&self.buffer.log_probs);
        let advantages = Tensor::from_slice(&self.buffer.advantages);
        let returns = Tensor::from_slice(&self.buffer.returns);
        let (mut pl, mut vl, mut ent, mut kl, mut cf, mut il, mut count) =
            (0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0usize);
        'epochs: for _ in 0..c.epochs {
            let mut order: Vec<i64> = (0..b as i64).collect();
            for i in (1..order.len()).rev() {
                order.swap(i, self.rng.index(i + 1));
            }
            let perm = Tensor::from_slice(&order);
            let mut start = 0;
            while start + c.minibatch_size <= b {
                let idx = perm.narrow(0, start as i64, c.minibatch_size as i64);
                start += c.minibatch_size;
                let o = obs.index_select(0, &idx);
                let a = actions.index_select(0, &idx);
                let old = old_log_probs.index_select(0, &idx);
                let adv = advantages.index_select(0, &idx);
                let adv = (&adv - adv.mean(Kind::Float)) / (adv.std(true) + 1e-8);
                let ret = returns.index_select(0, &idx);
                let (distribution, value) = self.policy.distribution(&o);
                let lp = distribution.log_prob(&a);
                let log_ratio = &lp - &old;
                let ratio = log_ratio.exp();
                let surrogate = (&ratio * &adv)
                    .min_other(&(ratio.clamp(1.0 - c.clip_range, 1.0 + c.clip_range) * &adv));
                let policy_loss = -surrogate.mean(Kind::Float);
                let value_loss = (&value - &ret).pow_tensor_scalar(2).mean(Kind::Float);
                let entropy = distribution.entropy().mean(Kind::Float);
                let mut loss =
                    &policy_loss + c.value_coef * &value_loss - c.entropy_coef * &entropy;
                // Drawn only while imitating, so a run without demonstrations keeps its
                // random stream.
                let shown = (stats.imitation_weight > 0.0)
                    .then(|| self.demonstration_minibatch(c.minibatch_size))
                    .flatten();
                if let Some((x, a)) = shown {
                    let (shown, _) = self.policy.distribution(&x);
                    let imitation_loss = shown.imitation_loss(&a);
                    il += imitation_loss.double_value(&[]);
                    loss += stats.imitation_weight * imitation_loss;
                }
                self.optimizer
                    .backward_step_clip_norm(&loss, c.max_grad_norm);
                let approx_kl = tch::no_grad(|| {
                    ((log_ratio.exp() - 1.0) - &log_ratio)
                        .mean(Kind::Float)
                        .double_value(&[])
                });
                pl += policy_loss.double_value(&[]);
                vl += value_loss.double_value(&[]);
                ent += entropy.double_value(&[]);
                kl += approx_kl;
                cf += tch::no_grad(|| {
                    ((&ratio - 1.0).abs().gt(c.clip_range))
                        .to_kind(Kind::Float)
                        .mean(Kind::Float)
                        .double_value(&[])
                });
                count += 1;
                if c.target_kl.is_some_and(|t| approx_kl > 1.5 * t) {
                    break 'epochs;
                }
            }
        }
        let k = count.max(1) as f64;
        stats.policy_loss = pl / k;
        stats.value_loss = vl / k;
        stats.entropy = ent / k;
        stats.approx_kl = kl / k;
        stats.clip_fraction = cf / k;
        stats.imitation_loss = il / k;
        stats.std = tch::no_grad(|| {
            self.policy
                .log_std
                .exp()
                .mean(Kind::Float)
                .double_value(&[])
        });
    }
}
