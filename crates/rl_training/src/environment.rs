//! The RL environment: one episodic control task on the arm, as PPO trains it and
//! evaluation measures it. The reach sub-goal ([`crate::reach`]) and the whole
//! pick-and-place ([`crate::pick_place`]) are its two tasks; [`VecEnv`] steps many of
//! either as one batch, and [`evaluate`] runs either deterministically on fixed episodes.

use std::collections::BTreeMap;
use std::fmt::Debug;

use nalgebra::Point3;

use crate::ppo::BatchEnvironment;
use rl_planner::ActorCritic;

/// The outcome of one control step.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct StepResult {
    pub reward: f64,
    /// The episode ended in a terminal state (success or a failure).
    pub terminated: bool,
    /// The episode hit its step limit.
    pub truncated: bool,
    pub success: bool,
    /// Distance to the goal after the step (m).
    pub distance: f64,
}

/// One episodic task of the arm.
pub trait Environment {
    /// What an episode is given, to be run again ([`Environment::reset_to`]).
    type Episode;
    /// How an ended episode ended, for the tallies.
    type Ending: Copy + Debug + Ord;
    /// Values in one observation.
    const OBSERVATION_SIZE: usize;
    /// Values in one action.
    const ACTION_SIZE: usize;
    /// A new random episode.
    fn reset(&mut self);
    /// A given episode (evaluation, tests).
    fn reset_to(&mut self, episode: &Self::Episode);
    /// The observation now, into `out` (OBSERVATION_SIZE values).
    fn observe(&self, out: &mut [f32]);
    /// Runs one control step; does not reset (see [`VecEnv`]).
    fn step(&mut self, action: &[f32]) -> StepResult;
    /// How the latest episode ended (meaningful once it has).
    fn ending(&self) -> Self::Ending;
    /// Where the tool centre point is (for the path length).
    fn tcp_position(&self) -> Point3<f64>;
    /// Seconds per control step.
    fn dt(&self) -> f64;
}

/// Many environments stepped as one batch; an ended episode resets at once, and its last
/// observation is kept for bootstrapping the value of a truncated episode.
pub struct VecEnv<E: Environment> {
    pub envs: Vec<E>,
    /// n × OBSERVATION_SIZE: the observation each environment is in now.
    pub observations: Vec<f32>,
    /// n × OBSERVATION_SIZE: the last observation of an episode that ended on the latest
    /// step.
    pub final_observations: Vec<f32>,
    pub results: Vec<StepResult>,
    /// How the episodes that ended on the latest step ended.
    pub ended: Vec<Option<E::Ending>>,
    /// Episodes ended since the last [`VecEnv::take_tally`], by ending.
    tally: BTreeMap<E::Ending, usize>,
}

impl<E: Environment> VecEnv<E> {
    pub fn new(envs: Vec<E>) -> Self {
        let n = envs.len();
        let w = E::OBSERVATION_SIZE;
        let mut v = VecEnv {
            envs,
            observations: vec![0.0; n * w],
            final_observations: vec![0.0; n * w],
            results: vec![StepResult::default(); n],
            ended: vec![None; n],
            tally: BTreeMap::new(),
        };
        for i in 0..n {
            v.envs[i].reset();
            v.envs[i].observe(&mut v.observations[i * w..(i + 1) * w]);
        }
        v
    }

    pub fn len(&self) -> usize {
        self.envs.len()
    }

    pub fn is_empty(&self) -> bool {
        self.envs.is_empty()
    }

    /// `actions` is n × ACTION_SIZE.
    pub fn step(&mut self, actions: &[f32]) {
        let (w, a) = (E::OBSERVATION_SIZE, E::ACTION_SIZE);
        for (i, env) in self.envs.iter_mut().enumerate() {
            let r = env.step(&actions[i * a..(i + 1) * a]);
            let o = i * w..(i + 1) * w;
            self.ended[i] = None;
            if r.terminated || r.truncated {
                let ending = env.ending();
                self.ended[i] = Some(ending);
                *self.tally.entry(ending).or_default() += 1;
                env.observe(&mut self.final_observations[o.clone()]);
                env.reset();
            }
            env.observe(&mut self.observations[o]);
            self.results[i] = r;
        }
    }

    /// Episodes ended since the last call, by ending.
    pub fn take_tally(&mut self) -> BTreeMap<E::Ending, usize> {
        std::mem::take(&mut self.tally)
    }
}

impl<E: Environment> BatchEnvironment for VecEnv<E> {
    fn len(&self) -> usize {
        self.envs.len()
    }

    fn observation_size(&self) -> usize {
        E::OBSERVATION_SIZE
    }

    fn action_size(&self) -> usize {
        E::ACTION_SIZE
    }

    fn observations(&self) -> &[f32] {
        &self.observations
    }

    fn final_observations(&self) -> &[f32] {
        &self.final_observations
    }

    fn results(&self) -> &[StepResult] {
        &self.results
    }

    fn step(&mut self, actions: &[f32]) {
        VecEnv::step(self, actions)
    }
}

/// A deterministic evaluation: how often the policy succeeded, how it got there, and how
/// every episode ended.
#[derive(Clone, Debug, PartialEq)]
pub struct Evaluation<K: Ord> {
    pub episodes: usize,
    pub successes: usize,
    pub success_rate: f64,
    /// Over the successful episodes: control steps, simulated time (s) and TCP path (m).
    pub mean_steps_to_success: f64,
    pub mean_time_to_success: f64,
    pub mean_path_length: f64,
    /// Mean distance to the goal when the episodes ended (m).
    pub mean_final_distance: f64,
    pub endings: BTreeMap<K, usize>,
}

/// Runs every episode with the policy's mean action, `envs.len()` at a time.
pub fn evaluate<E: Environment>(
    policy: &ActorCritic,
    envs: &mut [E],
    episodes: &[E::Episode],
) -> Evaluation<E::Ending> {
    let (w, a) = (E::OBSERVATION_SIZE, E::ACTION_SIZE);
    let mut result = Evaluation {
        episodes: episodes.len(),
        successes: 0,
        success_rate: 0.0,
        mean_steps_to_success: 0.0,
        mean_time_to_success: 0.0,
        mean_path_length: 0.0,
        mean_final_distance: 0.0,
        endings: BTreeMap::new(),
    };
    let (mut steps_sum, mut time_sum, mut dist_sum, mut path_sum) = (0.0, 0.0, 0.0, 0.0);
    for chunk in episodes.chunks(envs.len().max(1)) {
        let active = &mut envs[..chunk.len()];
        for (env, episode) in active.iter_mut().zip(chunk) {
            env.reset_to(episode);
        }
        let mut running = vec![true; chunk.len()];
        let mut steps = vec![0usize; chunk.len()];
        let mut path = vec![0.0f64; chunk.len()];
        let mut obs = vec![0f32; chunk.len() * w];
        while running.iter().any(|&r| r) {
            for (i, env) in active.iter().enumerate() {
                env.observe(&mut obs[i * w..(i + 1) * w]);
            }
            let actions = policy.act_batch(&obs);
            for (i, env) in active.iter_mut().enumerate() {
                if !running[i] {
                    continue;
                }
                let before = env.tcp_position();
                let r = env.step(&actions[i * a..(i + 1) * a]);
                path[i] += (env.tcp_position() - before).norm();
                steps[i] += 1;
                if r.terminated || r.truncated {
                    running[i] = false;
                    dist_sum += r.distance;
                    *result.endings.entry(env.ending()).or_default() += 1;
                    if r.success {
                        result.successes += 1;
                        steps_sum += steps[i] as f64;
                        time_sum += steps[i] as f64 * env.dt();
                        path_sum += path[i];
                    }
                }
            }
        }
    }
    let n = result.episodes.max(1) as f64;
    let s = result.successes.max(1) as f64;
    result.success_rate = result.successes as f64 / n;
    result.mean_final_distance = dist_sum / n;
    result.mean_steps_to_success = steps_sum / s;
    result.mean_time_to_success = time_sum / s;
    result.mean_path_length = path_sum / s;
    result
}
