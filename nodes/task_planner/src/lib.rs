//! task_planner: turns a natural-language pick-and-place instruction into the sub-goals that
//! rl_planner executes (DESIGN.md §3). This library is the node's logic, free of DDS:
//!
//! - [`scene_view`]: the planner's view of the scene (blocks, bins, obstacles, the table);
//! - [`plan`]: sub-goals and plans, and the paper's LLM JSON format (strict parsing);
//! - [`safety`]: validation of any plan against the scene and the safety limits;
//! - [`offline`]: the deterministic English/Chinese planner used without an LLM;
//! - [`prompt`]: the LLM prompt (system, scene, few-shot) rendered from `assets/prompts`;
//! - [`llm_client`]: a blocking OpenAI-compatible chat-completions client (DeepSeek by default);
//! - [`llm_planner`]: prompt, ask, parse, validate, and a bounded repair loop;
//! - [`backend`]: the node's choice of planner (`auto`, `offline`, `llm`) and offline fallback;
//! - [`supervision`]: watching the tasks handed to the executor until it finishes them;
//! - [`ros`]: conversions to and from `arm_planner_msgs`.

pub mod backend;
pub mod llm_client;
pub mod llm_planner;
pub mod offline;
pub mod plan;
pub mod prompt;
pub mod ros;
pub mod safety;
pub mod scene_view;
pub mod supervision;

pub use backend::{
    Backend, BackendKind, LlmSettings, PlanFailure, Planned, PlannerChoice, UnknownPlanner,
};
pub use llm_client::{ChatReply, LlmClient, LlmConfig, LlmError, Usage, API_KEY_ENV};
pub use llm_planner::{LlmPlanError, LlmPlanner, PlanOutcome, DEFAULT_MAX_REPAIRS};
pub use offline::{Assignment, Destination, InstructionError, OfflinePlanner};
pub use plan::{parse_llm_plan, ActionType, Plan, PlanParseError, Subgoal};
pub use prompt::{ChatMessage, FewShotExample, PromptError, PromptTemplates, Role};
pub use safety::{validate, PlanViolation, SafetyLimits};
pub use scene_view::{ObjectKind, SceneError, SceneObjectView, SceneView};
pub use supervision::{ExecutionSupervisor, SilentExecutor};
