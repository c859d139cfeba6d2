//! task_planner: turns a natural-language pick-and-place instruction into the sub-goals that
//! rl_planner executes. This library is the node's logic, free of DDS:
//!
//! - [`plan`]: plans of sub-goals, and the paper's LLM JSON format (strict parsing);
//! - [`safety`]: validation of any plan against the scene and the safety limits;
//! - [`clearance`]: the cell's objects as keep-out boxes for the tool point;
//! - [`offline`]: the deterministic English/Chinese planner used without an LLM;
//! - [`prompt`]: the LLM prompt (system, scene, few-shot) rendered from `assets/prompts`;
//! - [`llm_client`]: a blocking OpenAI-compatible chat-completions client (DeepSeek by default);
//! - [`llm_planner`]: prompt, ask, parse, validate, and a bounded repair loop;
//! - [`backend`]: the node's choice of planner (`auto`, `offline`, `llm`) and offline fallback;
//! - [`lifecycle`]: a task's life from instruction to hand-over and supervision;
//! - [`supervision`]: watching the tasks handed to the executor until it finishes them;
//! - [`goals`]: the goals of the `/execute_instruction` action, each one task;
//! - [`goal_messages`]: the action's feedback, result and status messages;
//! - [`node`]: the node's parameters.
//!
//! The scene and the sub-goals are `arm_cell`'s types; their messages convert in
//! `arm_planner_msgs::convert`.

pub mod backend;
pub mod clearance;
pub mod goal_messages;
pub mod goals;
pub mod lifecycle;
pub mod llm_client;
pub mod llm_planner;
pub mod node;
pub mod offline;
pub mod plan;
pub mod prompt;
pub mod safety;
pub mod supervision;

pub use backend::{
    Backend, BackendKind, LlmSettings, PlanFailure, Planned, PlannerChoice, UnknownPlanner,
};
pub use goals::{GoalBook, GoalState, GoalUpdate, TaskProgress};
pub use lifecycle::{GoalOptions, LifecycleConfig, Output, TaskLifecycle};
pub use llm_client::{ChatReply, LlmClient, LlmConfig, LlmError, Usage, API_KEY_ENV};
pub use llm_planner::{LlmPlanError, LlmPlanner, PlanOutcome, DEFAULT_MAX_REPAIRS};
pub use node::TaskPlannerParams;
pub use offline::{Assignment, Destination, InstructionError, OfflinePlanner};
pub use plan::{parse_llm_plan, Plan, PlanParseError};
pub use prompt::{ChatMessage, FewShotExample, PromptError, PromptTemplates, Role};
pub use safety::{validate, PlanViolation, SafetyLimits};
pub use supervision::{ExecutionSupervisor, SilentExecutor};
