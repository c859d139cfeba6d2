//! rl_planner: the paper's lower layer at run time. A validated plan's sub-goals are
//! executed one by one: the PPO reach policy moves the arm in free space, a precision servo
//! finishes the last centimetres, gripper steps are confirmed from the finger joints, and
//! /task_status reports throughout.
//!
//! [`policy`] is the shipped network and what it sees, [`execution`] the executor (a state
//! machine driven by joint feedback and a clock), [`node`] the node's parameters and its
//! handling of each message. Training and evaluation live in `rl_training`.

pub mod execution;
pub mod node;
pub mod policy;

pub use node::{ExecutionNode, RlPlannerParams};
pub use policy::{ActorCritic, PolicyError, PolicySpec};
