//! The paper's experiment (Table 1) in simulation: seeded, randomised pick-and-place scenes
//! with static obstacles, three methods side by side on the same scenes, each scene's
//! lower bounds, and the report.
//!
//! - [`scenario`]: the scenes and their instructions;
//! - [`trial`]: one method on one scene — sim_node's executor and physics, measured;
//! - [`methods`]: pure LLM (IK + joint moves) and LLM-RL fusion (rl_planner's executor);
//!   pure RL (the whole-task policy) runs in [`runner`] through rl_planner's `run_pick_place`;
//! - [`bounds`]: the straight-line and time-optimal lower bounds of a scene;
//! - [`runner`]: the experiment loop and the common verdict;
//! - [`report`] and [`figures`]: the table (beside the paper's), JSON and PNGs;
//! - [`soak`]: the bookkeeping of the `soak` binary (many tasks on the running graph).

pub mod bounds;
pub mod figures;
pub mod methods;
pub mod report;
pub mod runner;
pub mod scenario;
pub mod soak;
pub mod trial;

pub use runner::{run, ExperimentConfig, ExperimentRun, Method, TrialResult};
pub use scenario::{Scenario, ScenarioConfig};
