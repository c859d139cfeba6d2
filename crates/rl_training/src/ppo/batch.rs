//! What the PPO trainer needs of a batch of environments, so one trainer trains the
//! batch of any task alike ([`VecEnv`](crate::environment::VecEnv) of the reach sub-goal
//! or of the whole pick-and-place).

use crate::environment::StepResult;

/// Environments stepped as one batch, resetting an ended episode at once.
pub trait BatchEnvironment {
    /// Environments in the batch.
    fn len(&self) -> usize;
    fn is_empty(&self) -> bool {
        self.len() == 0
    }
    /// Values in one observation row.
    fn observation_size(&self) -> usize;
    /// Values in one action row.
    fn action_size(&self) -> usize;
    /// len × observation_size: the observation each environment is in now.
    fn observations(&self) -> &[f32];
    /// len × observation_size: the last observation of an episode that ended on the
    /// latest step (for bootstrapping a truncated episode's value).
    fn final_observations(&self) -> &[f32];
    /// The latest step's result of each environment.
    fn results(&self) -> &[StepResult];
    /// Steps every environment with its row of `actions` (len × action_size).
    fn step(&mut self, actions: &[f32]);
}
