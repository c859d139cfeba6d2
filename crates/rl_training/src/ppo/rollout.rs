//! The rollout buffer and its advantages.

/// One rollout of `n_steps` × `n_envs` transitions, step-major, and its GAE(λ)
/// advantages and returns.
#[derive(Clone, Debug)]
pub struct RolloutBuffer {
    pub n_steps: usize,
    pub n_envs: usize,
    pub observation_size: usize,
    pub action_size: usize,
    pub observations: Vec<f32>,
    pub actions: Vec<f32>,
    pub log_probs: Vec<f32>,
    pub values: Vec<f32>,
    /// Rewards as trained on: normalised, with a truncated episode's bootstrap added.
    pub rewards: Vec<f32>,
    /// 1 when the episode ended on this step (the next observation is a new episode's).
    pub dones: Vec<f32>,
    pub advantages: Vec<f32>,
    pub returns: Vec<f32>,
    len: usize,
}

impl RolloutBuffer {
    pub fn new(n_steps: usize, n_envs: usize, observation_size: usize, action_size: usize) -> Self {
        let n = n_steps * n_envs;
        RolloutBuffer {
            n_steps,
            n_envs,
            observation_size,
            action_size,
            observations: vec![0.0; n * observation_size],
            actions: vec![0.0; n * action_size],
            log_probs: vec![0.0; n],
            values: vec![0.0; n],
            rewards: vec![0.0; n],
            dones: vec![0.0; n],
            advantages: vec![0.0; n],
            returns: vec![0.0; n],
            len: 0,
        }
    }

    pub fn clear(&mut self) {
        self.len = 0;
    }

    pub fn is_full(&self) -> bool {
        self.len == self.n_steps
    }

    /// Adds one step of all environments.
    pub fn push(
        &mut self,
        observations: &[f32],
        actions: &[f32],
        log_probs: &[f32],
        values: &[f32],
        rewards: &[f32],
        dones: &[f32],
    ) {
        assert!(self.len < self.n_steps, "rollout buffer is full");
        let (t, n) = (self.len, self.n_envs);
        let (o, a) = (self.observation_size, self.action_size);
        self.observations[t * n * o..(t + 1) * n * o].copy_from_slice(observations);
        self.actions[t * n * a..(t + 1) * n * a].copy_from_slice(actions);
        self.log_probs[t * n..(t + 1) * n].copy_from_slice(log_probs);
        self.values[t * n..(t + 1) * n].copy_from_slice(values);
        self.rewards[t * n..(t + 1) * n].copy_from_slice(rewards);
        self.dones[t * n..(t + 1) * n].copy_from_slice(dones);
        self.len += 1;
    }

    /// GAE(λ) from the values of the observations after the last step.
    pub fn compute_advantages(&mut self, last_values: &[f32], gamma: f64, lambda: f64) {
        let n = self.n_envs;
        let (gamma, lambda) = (gamma as f32, lambda as f32);
        for (e, &last_value) in last_values.iter().enumerate().take(n) {
            let mut gae = 0.0f32;
            for t in (0..self.len).rev() {
                let i = t * n + e;
                let next_value = if t + 1 == self.len {
                    last_value
                } else {
                    self.values[i + n]
                };
                let not_done = 1.0 - self.dones[i];
                let delta = self.rewards[i] + gamma * next_value * not_done - self.values[i];
                gae = delta + gamma * lambda * not_done * gae;
                self.advantages[i] = gae;
                self.returns[i] = gae + self.values[i];
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn gae_with_lambda_one_is_the_discounted_return_and_stops_at_episode_ends() {
        let mut b = RolloutBuffer::new(3, 1, 1, 1);
        // Rewards 1, 2, 3; the episode ends after step 1; values all 0.
        b.push(&[0.0], &[0.0], &[0.0], &[0.0], &[1.0], &[0.0]);
        b.push(&[0.0], &[0.0], &[0.0], &[0.0], &[2.0], &[1.0]);
        b.push(&[0.0], &[0.0], &[0.0], &[0.0], &[3.0], &[0.0]);
        b.compute_advantages(&[10.0], 0.5, 1.0);
        assert_eq!(b.returns, vec![1.0 + 0.5 * 2.0, 2.0, 3.0 + 0.5 * 10.0]);
        // λ = 0: one-step TD errors.
        b.compute_advantages(&[10.0], 0.5, 0.0);
        assert_eq!(b.advantages, vec![1.0, 2.0, 8.0]);
    }
}
