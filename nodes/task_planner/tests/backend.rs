//! The node's planner backends over real HTTP (the `stand_in` server): the LLM backend names
//! itself, and the offline fallback happens only when the LLM gives no answer and
//! `llm.fallback_offline` asks for it.

mod common;
mod stand_in;

use std::time::Duration;

use stand_in::{Scripted, StandIn};
use task_planner::{
    Backend, BackendKind, LlmConfig, LlmError, LlmPlanError, LlmSettings, OfflinePlanner,
    PlanFailure, PromptTemplates, SafetyLimits,
};

const INSTRUCTION: &str = "put the red block in bin 2";

fn settings(base_url: String, fallback_offline: bool) -> LlmSettings {
    LlmSettings {
        config: LlmConfig {
            base_url,
            model: "stand-in-model".into(),
            api_key: Some("sk-backend-test".into()),
            timeout: Duration::from_secs(2),
            max_retries: 1,
            initial_backoff: Duration::ZERO,
            ..Default::default()
        },
        max_repairs: 1,
        fallback_offline,
    }
}

fn llm_backend(base_url: String, fallback_offline: bool) -> Backend {
    Backend::llm(
        settings(base_url, fallback_offline),
        PromptTemplates::builtin().unwrap(),
        SafetyLimits::default(),
    )
    .unwrap()
}

fn offline_plan() -> task_planner::Plan {
    OfflinePlanner::default()
        .plan(INSTRUCTION, &common::scene())
        .unwrap()
}

/// A port nothing listens on (it was free a moment ago).
fn closed_port_url() -> String {
    let port = std::net::TcpListener::bind("127.0.0.1:0")
        .unwrap()
        .local_addr()
        .unwrap()
        .port();
    format!("http://127.0.0.1:{port}")
}

#[test]
fn the_llm_backend_returns_the_llms_plan_and_says_llm() {
    let plan = offline_plan();
    let server = StandIn::start(vec![Scripted::completion(&plan.to_llm_json_string())]);
    let backend = llm_backend(server.url(), false);
    assert_eq!(backend.kind(), BackendKind::Llm);
    let planned = backend.plan(INSTRUCTION, &common::scene()).unwrap();
    assert_eq!(planned.planner, BackendKind::Llm);
    assert_eq!(planned.plan, plan);
    assert!(planned.note.contains("stand-in-model"), "{}", planned.note);
    assert_eq!(server.count(), 1);
}

#[test]
fn without_fallback_an_unreachable_llm_fails_the_task() {
    let err = llm_backend(closed_port_url(), false)
        .plan(INSTRUCTION, &common::scene())
        .unwrap_err();
    assert!(
        matches!(
            err,
            PlanFailure::Llm(LlmPlanError::Client(LlmError::Connection {
                attempts: 2,
                ..
            }))
        ),
        "{err:?}"
    );
    assert!(err.to_string().contains("cannot reach"), "{err}");
}

#[test]
fn with_fallback_an_unreachable_llm_is_replaced_by_the_offline_planner() {
    let planned = llm_backend(closed_port_url(), true)
        .plan(INSTRUCTION, &common::scene())
        .unwrap();
    assert_eq!(planned.planner, BackendKind::Offline);
    assert_eq!(planned.plan, offline_plan());
    assert!(planned.note.contains("fallback"), "{}", planned.note);
    assert!(planned.note.contains("cannot reach"), "{}", planned.note);
}

#[test]
fn with_fallback_an_unreachable_llm_and_a_bad_instruction_fail_with_both_reasons() {
    let err = llm_backend(closed_port_url(), true)
        .plan("put the purple block in bin 2", &common::scene())
        .unwrap_err();
    assert!(matches!(err, PlanFailure::Fallback { .. }), "{err:?}");
    let text = err.to_string();
    assert!(text.contains("cannot reach"), "{text}");
    assert!(text.contains("purple"), "{text}");
}

#[test]
fn fallback_never_replaces_an_unsafe_llm_plan() {
    let mut unsafe_plan = offline_plan();
    unsafe_plan.subgoals[1].position[2] = -0.05;
    let server = StandIn::start(vec![Scripted::completion(
        &unsafe_plan.to_llm_json_string(),
    )]);
    let err = llm_backend(server.url(), true)
        .plan(INSTRUCTION, &common::scene())
        .unwrap_err();
    assert!(
        matches!(
            err,
            PlanFailure::Llm(LlmPlanError::Invalid { attempts: 2, .. })
        ),
        "{err:?}"
    );
    assert!(err.to_string().contains("below the minimum z"), "{err}");
    // One answer and one repair round (max_repairs = 1), nothing more.
    assert_eq!(server.count(), 2);
}

#[test]
fn fallback_never_hides_a_configuration_error() {
    let server = StandIn::start(vec![Scripted::error(401, "invalid key")]);
    let err = llm_backend(server.url(), true)
        .plan(INSTRUCTION, &common::scene())
        .unwrap_err();
    assert!(
        matches!(
            err,
            PlanFailure::Llm(LlmPlanError::Client(LlmError::Unauthorized { .. }))
        ),
        "{err:?}"
    );
}

#[test]
fn the_offline_backend_says_offline() {
    let backend = Backend::offline(SafetyLimits::default());
    assert_eq!(backend.kind(), BackendKind::Offline);
    let planned = backend.plan(INSTRUCTION, &common::scene()).unwrap();
    assert_eq!(planned.planner, BackendKind::Offline);
    assert_eq!(planned.plan, offline_plan());
}
