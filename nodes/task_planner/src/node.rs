//! task_planner's node without DDS: its parameters, and the planner they ask for.

use std::path::PathBuf;
use std::time::Duration;

use arm_cell::Workspace;
use schemars::JsonSchema;
use serde::{Deserialize, Serialize};

use crate::backend::{Backend, BackendKind, LlmSettings, PlannerChoice};
use crate::lifecycle::LifecycleConfig;
use crate::llm_client::{LlmConfig, API_KEY_ENV};
use crate::llm_planner::DEFAULT_MAX_REPAIRS;
use crate::prompt::{PromptError, PromptTemplates};
use crate::safety::SafetyLimits;

/// Turns an instruction on /instruction ("put the red block in the blue bin", English or
/// Chinese) into a validated plan on /subgoals, with the offline planner or an LLM
/// (DeepSeek by default; the key is read from DEEPSEEK_API_KEY only and never goes into a
/// parameter or a log), and follows the task on /task_status. Parameters:
/// params/task_planner.yaml.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
#[schemars(extend("readOnly" = true))]
pub struct TaskPlannerParams {
    /// Planner backend: auto (llm when DEEPSEEK_API_KEY is set, else offline), offline
    /// (deterministic, no network) or llm (alias deepseek).
    pub planner: PlannerChoice,
    /// The LLM planner.
    pub llm: LlmParams,
    /// How long a finished plan waits for an executor (rl_planner) subscribed to /subgoals
    /// before the task fails (s).
    #[schemars(range(min = 0.0, max = 120.0), extend("readOnly" = false))]
    pub executor_wait: f64,
    /// A task handed to the executor fails when the executor says nothing about it for this
    /// long (rl_planner repeats its status every status_period) (s).
    #[schemars(range(min = 0.1, max = 600.0))]
    pub execution_silence_timeout: f64,
    /// A handed-over plan the executor has not yet reported on is sent again this often,
    /// until execution_silence_timeout fails the task; 0: sent once (s).
    #[schemars(range(min = 0.0, max = 60.0))]
    pub handover_resend_period: f64,
    /// Instructions waiting to be planned; more are refused.
    #[schemars(range(min = 1, max = 1000))]
    pub queue_size: u32,
    /// Longest instruction accepted (characters).
    #[schemars(range(min = 1, max = 10000))]
    pub max_instruction_length: u32,
    /// How long an instruction waits for a first /scene (s).
    #[schemars(range(min = 0.0, max = 60.0))]
    pub scene_timeout: f64,
    /// Every validated plan is shown on /plan_review and waits for /approve_plan before
    /// the arm moves (on for the real arm; an action goal can also ask for it).
    pub require_approval: bool,
    /// A plan under review that is neither approved nor rejected within this fails (s).
    #[schemars(range(min = 1.0, max = 3600.0))]
    pub approval_timeout: f64,
    /// The limits every plan is validated against.
    pub safety: SafetyParams,
}

/// The LLM planner's parameters (`llm.*`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct LlmParams {
    /// OpenAI-compatible API root; {base_url}/chat/completions is called.
    pub base_url: String,
    /// Model name sent to the LLM server.
    pub model: String,
    /// Timeout of one LLM request, connect to last byte (s).
    #[schemars(range(min = 0.1, max = 600.0))]
    pub timeout: f64,
    /// Retries of one request after a timeout, a connection error, 429 or 5xx.
    #[schemars(range(min = 0, max = 10))]
    pub max_retries: u32,
    /// Repair rounds (errors fed back) after an invalid LLM plan before the task fails.
    #[schemars(range(min = 0, max = 10))]
    pub max_repairs: u32,
    /// Plan with the offline planner when the LLM cannot be reached (never when its plan is
    /// invalid).
    pub fallback_offline: bool,
    /// Request response_format json_object (turn off for servers that reject it).
    pub json_mode: bool,
    /// Folder with system.md, scene_template.md and few_shot.json; empty: the built-in
    /// prompt (assets/prompts, compiled in).
    pub prompt_dir: String,
}

/// The plan validator's parameters (`safety.*`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct SafetyParams {
    /// How far above a grasp or release the tool moves vertically (m).
    pub approach_depth: f64,
    /// The box every tool target must lie in; its lower z is the lowest tool height.
    pub workspace: Workspace,
    /// Farthest horizontal reach of the tool (m).
    pub max_reach: f64,
}

impl Default for TaskPlannerParams {
    fn default() -> Self {
        let llm = LlmConfig::default();
        let safety = SafetyLimits::default();
        TaskPlannerParams {
            planner: PlannerChoice::Auto,
            llm: LlmParams {
                base_url: llm.base_url,
                model: llm.model,
                timeout: llm.timeout.as_secs_f64(),
                max_retries: llm.max_retries,
                max_repairs: DEFAULT_MAX_REPAIRS,
                fallback_offline: false,
                json_mode: llm.json_mode,
                prompt_dir: String::new(),
            },
            executor_wait: 5.0,
            execution_silence_timeout: 2.0,
            handover_resend_period: 0.5,
            queue_size: 8,
            max_instruction_length: 500,
            scene_timeout: 5.0,
            require_approval: false,
            approval_timeout: 60.0,
            safety: SafetyParams {
                approach_depth: safety.approach_depth,
                workspace: safety.workspace,
                max_reach: safety.max_reach,
            },
        }
    }
}

impl TaskPlannerParams {
    pub fn safety_limits(&self) -> SafetyLimits {
        SafetyLimits {
            approach_depth: self.safety.approach_depth,
            workspace: self.safety.workspace,
            max_reach: self.safety.max_reach,
            ..SafetyLimits::default()
        }
    }

    pub fn lifecycle(&self) -> LifecycleConfig {
        LifecycleConfig {
            queue_size: self.queue_size as usize,
            max_instruction_length: self.max_instruction_length as usize,
            executor_wait: Duration::from_secs_f64(self.executor_wait),
            execution_silence_timeout: Duration::from_secs_f64(self.execution_silence_timeout),
            handover_resend_period: Duration::from_secs_f64(self.handover_resend_period),
            require_approval: self.require_approval,
            approval_timeout: Duration::from_secs_f64(self.approval_timeout),
        }
    }

    /// The planner these parameters ask for, with whether an API key is in the environment.
    /// The key is only handed to the client; the log says whether it is set, never what it
    /// is.
    pub fn backend(&self) -> Result<Backend, BackendSetupError> {
        let limits = self.safety_limits();
        let config = LlmConfig {
            base_url: self.llm.base_url.clone(),
            model: self.llm.model.clone(),
            timeout: Duration::from_secs_f64(self.llm.timeout),
            max_retries: self.llm.max_retries,
            json_mode: self.llm.json_mode,
            ..LlmConfig::default()
        }
        .with_api_key_from_env(API_KEY_ENV);
        let (kind, why) = self.planner.resolve(config.api_key.is_some());
        if kind == BackendKind::Offline {
            tracing::info!("using the offline planner ({why})");
            return Ok(Backend::offline(limits));
        }
        let templates = match self.llm.prompt_dir.trim() {
            "" => PromptTemplates::builtin(),
            d => PromptTemplates::load(&PathBuf::from(d)),
        }
        .map_err(|error| BackendSetupError::Prompt {
            dir: self.llm.prompt_dir.clone(),
            error,
        })?;
        let settings = LlmSettings {
            max_repairs: self.llm.max_repairs,
            fallback_offline: self.llm.fallback_offline,
            config,
        };
        let c = &settings.config;
        tracing::info!(
            "using the llm planner ({why}): model {} at {}, timeout {:?}, {} retries, {} repair \
             rounds; offline fallback when the LLM is unreachable: {}",
            c.model,
            c.endpoint(),
            c.timeout,
            c.max_retries,
            settings.max_repairs,
            if settings.fallback_offline {
                "on (llm.fallback_offline)"
            } else {
                "off, the task fails"
            }
        );
        Backend::llm(settings, templates, limits).map_err(BackendSetupError::Llm)
    }
}

#[derive(Debug, thiserror::Error)]
pub enum BackendSetupError {
    #[error("llm.prompt_dir {dir:?}: {error}")]
    Prompt { dir: String, error: PromptError },
    #[error(transparent)]
    Llm(crate::llm_client::LlmError),
}
