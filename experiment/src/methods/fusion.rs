//! LLM-RL fusion (the paper's method, and ours): the planner's sub-goals executed by the
//! per-sub-goal policies — rl_planner's [`SubgoalExecutor`], the same code the node runs,
//! fed the simulator's joint feedback at the control rate. As in the node, the plan is
//! first prepared by the [`MotionPreview`] (its grasps' poses chosen, its motion checked
//! against the scene); a plan it refuses is a failed trial, and the arm never moves.

use arm_cell::Scene;
use arm_model::RobotModel;
use rl_planner::execution::{
    ExecutionConfig, ExecutionPlan, ExecutorTick, MotionPreview, StatusEvent, SubgoalExecutor,
    TaskOutcome,
};
use rl_planner::ActorCritic;

use crate::trial::Trial;

pub struct Fusion {
    executor: SubgoalExecutor,
    preview: MotionPreview,
}

impl Fusion {
    /// `preview` runs its own executor (the same policy and configuration) on the
    /// kinematic arm.
    pub fn new(
        model: &RobotModel,
        reach_policy: ActorCritic,
        config: ExecutionConfig,
        preview: MotionPreview,
    ) -> Self {
        Fusion {
            executor: SubgoalExecutor::new(config, reach_policy, model),
            preview,
        }
    }

    /// Prepares the plan in `scene` and executes it to its end (or `limit` s of simulated
    /// time).
    pub fn run(
        &mut self,
        trial: &mut Trial,
        plan: ExecutionPlan,
        scene: &Scene,
        limit: f64,
    ) -> Result<(), String> {
        let (plan, _) = self
            .preview
            .prepare(&plan, scene, &trial.feedback())
            .map_err(|contact| format!("plan refused: {contact}"))?;
        self.executor.on_feedback(trial.feedback());
        let mut tick = self.executor.submit(plan, trial.time());
        loop {
            for e in &tick.events {
                if let StatusEvent::Executing { index, .. } = e {
                    trial.begin_step(*index);
                }
            }
            apply(trial, &tick)?;
            if let Some(outcome) = tick.events.iter().find_map(|e| match e {
                StatusEvent::Finished { outcome, .. } => Some(outcome.clone()),
                _ => None,
            }) {
                return match outcome {
                    TaskOutcome::Succeeded => Ok(()),
                    TaskOutcome::Failed(why) | TaskOutcome::Cancelled(why) => {
                        Err(format!("{why} ({})", trial.contacts()))
                    }
                };
            }
            if trial.time() > limit {
                let stop = self.executor.cancel("experiment time limit", trial.time());
                let _ = apply(trial, &stop);
                return Err(format!("not finished after {limit} s"));
            }
            trial.advance();
            self.executor.on_feedback(trial.feedback());
            tick = self.executor.tick(trial.time());
        }
    }
}

/// Publishes what a tick asks for, as the node does.
fn apply(trial: &mut Trial, tick: &ExecutorTick) -> Result<(), String> {
    if let Some(v) = tick.velocity {
        trial
            .command(&v)
            .map_err(|e| format!("sim_node refused rl_planner's command: {e}"))?;
    }
    if let Some(close) = tick.gripper {
        trial.gripper(close);
    }
    Ok(())
}
