//! The LLM planner: prompt, ask, parse, validate, and feed the errors back for a bounded number
//! of repair rounds (docs/ARCHITECTURE.md, "The planner and the policies"). Whatever it returns has passed [`validate`]; a plan that
//! still fails is an error with the reasons, and nothing moves.

use std::time::Duration;

use thiserror::Error;

use crate::llm_client::{ChatReply, LlmClient, LlmError, Usage};
use crate::plan::{parse_llm_plan, Plan, PlanParseError};
use crate::prompt::{ChatMessage, PromptTemplates, Role};
use crate::safety::{validate, SafetyLimits};
use arm_cell::{Scene, SceneError};

/// Repair rounds after the first answer when [`LlmPlanner::with_max_repairs`] is not called.
pub const DEFAULT_MAX_REPAIRS: u32 = 2;

/// A validated plan and how it was obtained.
#[derive(Debug, Clone, PartialEq)]
pub struct PlanOutcome {
    pub plan: Plan,
    /// LLM answers requested (1 + repair rounds used).
    pub attempts: u32,
    /// Whether a repair round was needed.
    pub repaired: bool,
    /// Summed over the answers, for benchmarks.
    pub usage: Usage,
    pub server_time: Duration,
}

#[derive(Debug, Error)]
pub enum LlmPlanError {
    #[error("the scene cannot be planned against: {0}")]
    Scene(#[from] SceneError),
    #[error("the LLM request failed: {0}")]
    Client(#[from] LlmError),
    /// The LLM answered `{"error": ...}`: it declined (e.g. the object is not in the scene).
    /// Not repaired: asking again would only invite a guess.
    #[error("the LLM declined the task: {reason}")]
    Refused { attempts: u32, reason: String },
    #[error(
        "the LLM plan is still invalid after {attempts} attempt(s): {}",
        errors.join("; ")
    )]
    Invalid { attempts: u32, errors: Vec<String> },
}

pub struct LlmPlanner {
    client: LlmClient,
    templates: PromptTemplates,
    limits: SafetyLimits,
    max_repairs: u32,
}

impl std::fmt::Debug for LlmPlanner {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("LlmPlanner")
            .field("client", &self.client)
            .field("max_repairs", &self.max_repairs)
            .finish_non_exhaustive()
    }
}

/// Why one answer was not accepted, as text to send back.
enum Rejection {
    Refused(String),
    Errors(Vec<String>),
}

impl LlmPlanner {
    /// The limits are both rendered into the prompt and enforced, so the LLM is told the
    /// numbers it is checked against.
    pub fn new(client: LlmClient, templates: PromptTemplates, limits: SafetyLimits) -> Self {
        Self {
            client,
            templates,
            limits,
            max_repairs: DEFAULT_MAX_REPAIRS,
        }
    }

    pub fn with_max_repairs(mut self, max_repairs: u32) -> Self {
        self.max_repairs = max_repairs;
        self
    }

    pub fn max_repairs(&self) -> u32 {
        self.max_repairs
    }

    pub fn limits(&self) -> &SafetyLimits {
        &self.limits
    }

    pub fn client(&self) -> &LlmClient {
        &self.client
    }

    /// Plans the instruction against the scene; blocks for the LLM round trips.
    pub fn plan(&self, instruction: &str, scene: &Scene) -> Result<PlanOutcome, LlmPlanError> {
        scene.validate("/scene")?;
        let mut messages = self.templates.render(scene, &self.limits, instruction);
        let mut usage = Usage::default();
        let mut server_time = Duration::ZERO;
        let mut attempts = 0;
        loop {
            attempts += 1;
            let reply: ChatReply = self.client.chat(&messages)?;
            if let Some(u) = reply.usage {
                usage += u;
            }
            server_time += reply.server_time;
            let errors = match self.check(&reply.content, scene) {
                Ok(plan) => {
                    tracing::info!(attempts, steps = plan.len(), "LLM plan accepted");
                    return Ok(PlanOutcome {
                        plan,
                        attempts,
                        repaired: attempts > 1,
                        usage,
                        server_time,
                    });
                }
                Err(Rejection::Refused(reason)) => {
                    tracing::info!(attempts, %reason, "LLM declined the task");
                    return Err(LlmPlanError::Refused { attempts, reason });
                }
                Err(Rejection::Errors(errors)) => errors,
            };
            tracing::warn!(
                attempts,
                errors = %errors.join("; "),
                "LLM plan rejected"
            );
            if attempts > self.max_repairs {
                return Err(LlmPlanError::Invalid { attempts, errors });
            }
            messages.push(ChatMessage {
                role: Role::Assistant,
                content: reply.content,
            });
            messages.push(ChatMessage {
                role: Role::User,
                content: repair_request(&errors),
            });
        }
    }

    fn check(&self, reply: &str, scene: &Scene) -> Result<Plan, Rejection> {
        let plan = match parse_llm_plan(reply) {
            Ok(plan) => plan,
            Err(PlanParseError::Refused(reason)) => return Err(Rejection::Refused(reason)),
            Err(e) => return Err(Rejection::Errors(vec![e.to_string()])),
        };
        validate(&plan, scene, &self.limits)
            .map_err(|v| Rejection::Errors(v.iter().map(ToString::to_string).collect()))?;
        Ok(plan)
    }
}

/// The user turn of a repair round. The violation texts name their step (`steps[i]`, 0-based)
/// and say what to do, so they go back verbatim.
pub fn repair_request(errors: &[String]) -> String {
    let mut out =
        String::from("Your plan was rejected by the safety check (steps are numbered from 0):\n");
    for e in errors {
        out.push_str("- ");
        out.push_str(e);
        out.push('\n');
    }
    out.push_str(
        "\nReply with the complete corrected plan as JSON only, in the same format \
         ({\"subgoals\": [...]}), or {\"error\": \"...\"} if the task cannot be done safely.",
    );
    out
}
