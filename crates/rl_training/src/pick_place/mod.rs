//! The whole pick-and-place as one RL task: the paper's pure-RL baseline (a PPO agent
//! trained end to end with r = 10·r_target + 1·r_dist + 10·r_place, phases switched by
//! gripper state and proximity), for the comparison with the LLM-decomposed sub-goals.
//!
//! [`task`] poses it (config, phases, reward), [`observation`] is what the policy sees,
//! [`gripper`] emulates SimWorld's grasp and contacts on the kinematic arm, [`scenes`]
//! draws cluttered cells (the experiment's too), [`layout`] draws blocks, bins, what else
//! stands on the table and start poses, [`environment`] is its RL environment on the
//! kinematic arm, [`demonstration`] a scripted grasp for PPO to imitate, [`training`] and
//! [`evaluation`] what training and measuring it need, and [`rapier`] runs the policy
//! closed loop in physics ([`run_pick_place`]).

pub mod demonstration;
pub mod environment;
pub mod evaluation;
pub mod gripper;
pub mod layout;
pub mod observation;
pub mod rapier;
pub mod scenes;
pub mod task;
pub mod training;

pub use environment::{EpisodeOutcome, PickPlaceEnding, PickPlaceEnv};
pub use evaluation::{evaluate_kinematic, KinematicEvaluation};
pub use layout::{layout_scene, obstacle_scene, LayoutPool, PickPlaceLayout, BIN_ID, BLOCK_ID};
pub use rapier::{
    run_pick_place, run_pick_place_with, PhysicsObserver, PickPlaceEpisode, PickPlaceError,
};
pub use task::{Phase, PickPlaceTaskConfig};
pub use training::{evaluation_envs, evaluation_layouts, PickPlaceTrainingConfig, PICK_PLACE_KIND};
