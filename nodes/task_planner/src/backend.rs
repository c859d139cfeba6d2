//! Which planner the node runs (the `planner` parameter), and one call that plans with it.
//!
//! - `offline`: the deterministic planner, no network.
//! - `llm` (alias `deepseek`): the LLM planner. Without a key it still runs (local servers such
//!   as Ollama need none); DeepSeek then answers 401 and every task fails with that reason.
//! - `auto`: the LLM planner when `DEEPSEEK_API_KEY` is set, else the offline planner.
//!
//! Offline fallback: off by default. When the LLM cannot be reached (connection refused or
//! reset, timeout, 429 or 5xx after the retries) and `llm.fallback_offline` is true, the
//! offline planner plans instead and the SubgoalArray says `offline`. It never replaces an
//! answer: an LLM plan that is still unsafe after the repairs, or that the LLM declined, fails
//! the task, and so do configuration errors (401, 400, 404), which need fixing, not hiding.
//! By default the task fails: the arm must not carry out a plan from a planner the user did
//! not expect.

use std::fmt;
use std::str::FromStr;

use schemars::JsonSchema;
use serde::{Deserialize, Serialize};
use thiserror::Error;

use crate::llm_client::{LlmClient, LlmConfig, LlmError};
use crate::llm_planner::{LlmPlanError, LlmPlanner};
use crate::offline::{InstructionError, OfflinePlanner};
use crate::plan::Plan;
use crate::prompt::PromptTemplates;
use crate::safety::SafetyLimits;
use arm_cell::Scene;

/// The value of the `planner` parameter.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, JsonSchema)]
#[serde(rename_all = "lowercase")]
pub enum PlannerChoice {
    Auto,
    Offline,
    #[serde(alias = "deepseek")]
    Llm,
}

#[derive(Debug, Clone, PartialEq, Eq, Error)]
#[error("unknown planner {0:?}: use auto, offline or llm (alias deepseek)")]
pub struct UnknownPlanner(pub String);

impl FromStr for PlannerChoice {
    type Err = UnknownPlanner;
    fn from_str(s: &str) -> Result<Self, UnknownPlanner> {
        match s.trim().to_ascii_lowercase().as_str() {
            "auto" => Ok(Self::Auto),
            "offline" => Ok(Self::Offline),
            "llm" | "deepseek" => Ok(Self::Llm),
            _ => Err(UnknownPlanner(s.to_owned())),
        }
    }
}

/// The planner that actually runs; its name is what `SubgoalArray.planner` carries.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum BackendKind {
    Offline,
    Llm,
}

impl BackendKind {
    pub fn name(self) -> &'static str {
        match self {
            Self::Offline => "offline",
            Self::Llm => "llm",
        }
    }
}

impl fmt::Display for BackendKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl PlannerChoice {
    /// The backend this choice means given whether an API key is set, and why, for the log
    /// (it says whether the key is set, never what it is).
    pub fn resolve(self, key_set: bool) -> (BackendKind, &'static str) {
        match (self, key_set) {
            (Self::Offline, _) => (BackendKind::Offline, "planner=offline"),
            (Self::Llm, true) => (BackendKind::Llm, "planner=llm, DEEPSEEK_API_KEY is set"),
            (Self::Llm, false) => (
                BackendKind::Llm,
                "planner=llm, DEEPSEEK_API_KEY is not set: requests carry no key (fine for a \
                 local server; DeepSeek will refuse them)",
            ),
            (Self::Auto, true) => (BackendKind::Llm, "planner=auto and DEEPSEEK_API_KEY is set"),
            (Self::Auto, false) => (
                BackendKind::Offline,
                "planner=auto and DEEPSEEK_API_KEY is not set",
            ),
        }
    }
}

/// How the LLM backend is set up (the node's `llm.*` parameters).
#[derive(Debug, Clone)]
pub struct LlmSettings {
    pub config: LlmConfig,
    pub max_repairs: u32,
    /// See the module documentation: offline planning when the LLM cannot be reached.
    pub fallback_offline: bool,
}

/// A validated plan and who made it.
#[derive(Debug, Clone, PartialEq)]
pub struct Planned {
    pub plan: Plan,
    pub planner: BackendKind,
    /// How it went, for /task_status and the log ("2 LLM answers, repaired", fallback notes).
    pub note: String,
    /// The instruction's goal holds already ("the red block is in the blue bin"): the plan
    /// is empty and the task succeeds without motion.
    pub already_done: Option<String>,
}

#[derive(Debug, Error)]
pub enum PlanFailure {
    #[error("{0}")]
    Offline(#[from] InstructionError),
    #[error("{0}")]
    Llm(#[from] LlmPlanError),
    #[error("{llm}; the offline fallback failed too: {offline}")]
    // Boxed: both errors at once would make every Result of plan() that large.
    Fallback {
        llm: Box<LlmPlanError>,
        offline: Box<InstructionError>,
    },
}

pub enum Backend {
    Offline(OfflinePlanner),
    Llm {
        // Boxed: the LLM planner (client, templates) is several times the offline one.
        planner: Box<LlmPlanner>,
        fallback: Option<OfflinePlanner>,
        /// Reads the instruction first, to tell a goal that holds already (no LLM call).
        reader: OfflinePlanner,
    },
}

impl fmt::Debug for Backend {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::Offline(_) => f.write_str("Backend::Offline"),
            Self::Llm {
                planner, fallback, ..
            } => f
                .debug_struct("Backend::Llm")
                .field("planner", planner)
                .field("fallback_offline", &fallback.is_some())
                .finish(),
        }
    }
}

impl Backend {
    pub fn offline(limits: SafetyLimits) -> Self {
        Self::Offline(OfflinePlanner::new(limits))
    }

    /// Builds the HTTP client (no request is made). Call outside any async runtime: the
    /// blocking client must neither be made nor used inside one.
    pub fn llm(
        settings: LlmSettings,
        templates: PromptTemplates,
        limits: SafetyLimits,
    ) -> Result<Self, LlmError> {
        let client = LlmClient::new(settings.config)?;
        let fallback = settings
            .fallback_offline
            .then(|| OfflinePlanner::new(limits.clone()));
        let reader = OfflinePlanner::new(limits.clone());
        let planner = Box::new(
            LlmPlanner::new(client, templates, limits).with_max_repairs(settings.max_repairs),
        );
        Ok(Self::Llm {
            planner,
            fallback,
            reader,
        })
    }

    pub fn kind(&self) -> BackendKind {
        match self {
            Self::Offline(_) => BackendKind::Offline,
            Self::Llm { .. } => BackendKind::Llm,
        }
    }

    /// Plans one instruction; blocks for the LLM round trips with the LLM backend.
    pub fn plan(&self, instruction: &str, scene: &Scene) -> Result<Planned, PlanFailure> {
        let reader = match self {
            Self::Offline(p) => p,
            Self::Llm { reader, .. } => reader,
        };
        if let Some(done) = reader.already_done(instruction, scene) {
            return Ok(Planned {
                plan: Plan::default(),
                planner: self.kind(),
                note: String::new(),
                already_done: Some(done),
            });
        }
        match self {
            Self::Offline(p) => Ok(Planned {
                plan: p.plan(instruction, scene)?,
                planner: BackendKind::Offline,
                note: String::new(),
                already_done: None,
            }),
            Self::Llm {
                planner, fallback, ..
            } => match planner.plan(instruction, scene) {
                Ok(o) => Ok(Planned {
                    plan: o.plan,
                    planner: BackendKind::Llm,
                    note: format!(
                        "model {}, {} LLM answer(s){}",
                        planner.client().config().model,
                        o.attempts,
                        if o.repaired { ", repaired" } else { "" }
                    ),
                    already_done: None,
                }),
                Err(e) => match fallback {
                    Some(offline) if is_unreachable(&e) => {
                        tracing::warn!(
                            error = %e,
                            "the LLM is unreachable; planning with the offline planner \
                             (llm.fallback_offline is true)"
                        );
                        match offline.plan(instruction, scene) {
                            Ok(plan) => Ok(Planned {
                                plan,
                                planner: BackendKind::Offline,
                                note: format!(
                                    "offline fallback (llm.fallback_offline): the LLM was \
                                     unreachable: {e}"
                                ),
                                already_done: None,
                            }),
                            Err(offline) => Err(PlanFailure::Fallback {
                                llm: Box::new(e),
                                offline: Box::new(offline),
                            }),
                        }
                    }
                    _ => Err(e.into()),
                },
            },
        }
    }
}

/// The LLM gave no answer at all (as opposed to a bad one, or a configuration error).
pub fn is_unreachable(e: &LlmPlanError) -> bool {
    matches!(
        e,
        LlmPlanError::Client(
            LlmError::Timeout { .. }
                | LlmError::Connection { .. }
                | LlmError::RateLimited { .. }
                | LlmError::Server { .. }
        )
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn planner_names() {
        assert_eq!("auto".parse(), Ok(PlannerChoice::Auto));
        assert_eq!(" Offline ".parse(), Ok(PlannerChoice::Offline));
        assert_eq!("llm".parse(), Ok(PlannerChoice::Llm));
        assert_eq!("deepseek".parse(), Ok(PlannerChoice::Llm));
        let e = "gpt".parse::<PlannerChoice>().unwrap_err();
        assert!(e.to_string().contains("auto, offline or llm"), "{e}");
    }

    #[test]
    fn auto_uses_the_llm_only_with_a_key() {
        assert_eq!(PlannerChoice::Auto.resolve(true).0, BackendKind::Llm);
        assert_eq!(PlannerChoice::Auto.resolve(false).0, BackendKind::Offline);
        assert_eq!(PlannerChoice::Offline.resolve(true).0, BackendKind::Offline);
        assert_eq!(PlannerChoice::Llm.resolve(false).0, BackendKind::Llm);
        assert_eq!(BackendKind::Llm.to_string(), "llm");
    }

    #[test]
    fn only_a_missing_answer_counts_as_unreachable() {
        let conn = LlmPlanError::Client(LlmError::Connection {
            url: "http://127.0.0.1:9".into(),
            attempts: 1,
            message: "refused".into(),
        });
        assert!(is_unreachable(&conn));
        let auth = LlmPlanError::Client(LlmError::Unauthorized {
            status: 401,
            key_set: true,
        });
        assert!(!is_unreachable(&auth));
        let invalid = LlmPlanError::Invalid {
            attempts: 3,
            errors: vec!["steps[1]: z below".into()],
        };
        assert!(!is_unreachable(&invalid));
    }
}
