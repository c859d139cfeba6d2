//! What an evaluation of a whole-task policy reports: success (a release over the bin),
//! grasps, the TCP path and the time of the successful episodes, and how the others ended.

use std::collections::BTreeMap;

use serde::Serialize;

use super::environment::{PickPlaceEnding, PickPlaceEnv};
use super::layout::PickPlaceLayout;
use crate::environment::{evaluate, Evaluation};
use rl_planner::ActorCritic;

#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct KinematicEvaluation {
    pub episodes: usize,
    pub successes: usize,
    pub success_rate: f64,
    /// Episodes in which the block was grasped.
    pub grasp_rate: f64,
    /// Over the successful episodes: TCP path (m) and time to the release (s).
    pub mean_path_length: f64,
    pub mean_time: f64,
    /// Mean goal distance when the episodes ended (m).
    pub mean_final_distance: f64,
    pub outcomes: BTreeMap<String, usize>,
}

impl From<&Evaluation<PickPlaceEnding>> for KinematicEvaluation {
    fn from(e: &Evaluation<PickPlaceEnding>) -> Self {
        let mut outcomes = BTreeMap::new();
        let mut grasps = 0;
        for (&(outcome, grasped), &n) in &e.endings {
            *outcomes.entry(outcome.as_str().to_string()).or_default() += n;
            if grasped {
                grasps += n;
            }
        }
        KinematicEvaluation {
            episodes: e.episodes,
            successes: e.successes,
            success_rate: e.success_rate,
            grasp_rate: grasps as f64 / e.episodes.max(1) as f64,
            mean_path_length: e.mean_path_length,
            mean_time: e.mean_time_to_success,
            mean_final_distance: e.mean_final_distance,
            outcomes,
        }
    }
}

/// Runs every layout on the kinematic model with the policy's mean action,
/// `envs.len()` at a time.
pub fn evaluate_kinematic(
    policy: &ActorCritic,
    envs: &mut [PickPlaceEnv],
    layouts: &[PickPlaceLayout],
) -> KinematicEvaluation {
    KinematicEvaluation::from(&evaluate(policy, envs, layouts))
}
