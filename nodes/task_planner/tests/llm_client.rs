//! The LLM client and planner over real HTTP against a local OpenAI-compatible stand-in
//! (`stand_in`): request shape, the repair loop, retries and their bounds, non-retried errors,
//! and that the API key goes only into the `Authorization` header.

mod stand_in;

use std::io::Write;
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use arm_cell::{ActionType, ObjectKind, Scene, SceneObject};
use serde_json::json;
use stand_in::{Scripted, StandIn};
use task_planner::{
    validate, LlmClient, LlmConfig, LlmError, LlmPlanError, LlmPlanner, OfflinePlanner, Plan,
    PromptTemplates, SafetyLimits,
};
use tracing_subscriber::fmt::MakeWriter;

const KEY: &str = "sk-test-7f3a9c2e-SECRET-d41d8cd98f00";
const MODEL: &str = "stand-in-model";
const INSTRUCTION: &str = "Put the red block in the blue bin.";

fn scene() -> Scene {
    Scene::new(vec![
        SceneObject::new(
            "table",
            ObjectKind::Table,
            "",
            [0.45, 0.0, -0.025],
            [0.8, 1.2, 0.05],
        ),
        SceneObject::new(
            "block_red",
            ObjectKind::Block,
            "red",
            [0.40, -0.10, 0.02],
            [0.04; 3],
        ),
        SceneObject::new(
            "block_green",
            ObjectKind::Block,
            "green",
            [0.45, 0.12, 0.02],
            [0.04; 3],
        ),
        SceneObject::new(
            "bin_1",
            ObjectKind::Bin,
            "blue",
            [0.60, 0.25, 0.04],
            [0.16, 0.16, 0.08],
        ),
    ])
}

/// What a good LLM answers: the offline planner's plan, which validates.
fn good_plan() -> Plan {
    let plan = OfflinePlanner::default()
        .plan(INSTRUCTION, &scene())
        .expect("the offline planner handles the instruction");
    validate(&plan, &scene(), &SafetyLimits::default()).expect("the good plan validates");
    plan
}

fn grasp_index(plan: &Plan) -> usize {
    plan.subgoals
        .iter()
        .position(|s| s.action_type == ActionType::CloseGripper)
        .expect("the plan grasps")
}

/// The good plan with its grasp point pushed into the table.
fn unsafe_z_plan() -> (Plan, usize) {
    let mut plan = good_plan();
    let i = grasp_index(&plan) - 1;
    plan.subgoals[i].position[2] = -0.05;
    (plan, i)
}

/// The good plan grasping at an empty spot of the table, as if a block were there.
fn hallucinated_plan() -> Plan {
    let mut plan = good_plan();
    let g = grasp_index(&plan);
    for s in &mut plan.subgoals[..=g + 1] {
        if s.action_type != ActionType::MoveHome {
            s.position[0] = 0.30;
            s.position[1] = 0.20;
        }
    }
    plan
}

fn config(server: &StandIn) -> LlmConfig {
    LlmConfig {
        base_url: server.url(),
        model: MODEL.into(),
        api_key: Some(KEY.into()),
        timeout: Duration::from_secs(5),
        max_retries: 2,
        initial_backoff: Duration::ZERO,
        max_backoff: Duration::from_secs(2),
        ..Default::default()
    }
}

fn client(config: LlmConfig) -> LlmClient {
    LlmClient::new(config).expect("valid config")
}

fn planner(server: &StandIn) -> LlmPlanner {
    LlmPlanner::new(
        client(config(server)),
        PromptTemplates::builtin().unwrap(),
        SafetyLimits::default(),
    )
}

fn user_turn() -> Vec<task_planner::ChatMessage> {
    PromptTemplates::builtin()
        .unwrap()
        .render(&scene(), &SafetyLimits::default(), INSTRUCTION)
}

fn assert_no_key(text: &str) {
    assert!(!text.contains(KEY), "the API key leaked into: {text}");
    // Not even a recognisable piece of it.
    assert!(
        !text.contains("SECRET"),
        "part of the API key leaked into: {text}"
    );
}

fn assert_error_hides_key(e: &LlmError) {
    assert_no_key(&e.to_string());
    assert_no_key(&format!("{e:?}"));
}

// ---------------------------------------------------------------------------------------------
// The planner: request shape and the repair loop

#[test]
fn good_plan_is_accepted_first_time() {
    let server = StandIn::start(vec![Scripted::completion(
        &good_plan().to_llm_json_string(),
    )]);
    let outcome = planner(&server).plan(INSTRUCTION, &scene()).unwrap();
    assert_eq!(outcome.plan, good_plan());
    assert_eq!(outcome.attempts, 1);
    assert!(!outcome.repaired);
    assert_eq!(outcome.usage.total_tokens, 120);
    assert!(outcome.server_time > Duration::ZERO);

    let reqs = server.requests();
    assert_eq!(reqs.len(), 1);
    let r = &reqs[0];
    assert_eq!(r.method, "POST");
    assert_eq!(r.path, "/chat/completions");
    assert!(r
        .header("content-type")
        .unwrap()
        .contains("application/json"));
    let body = r.json();
    assert_eq!(body["model"], MODEL);
    assert_eq!(body["response_format"], json!({"type": "json_object"}));
    assert_eq!(body["temperature"], json!(0.0));
    let messages = r.messages();
    // Exactly the rendered prompt: system, few-shot pairs, then the scene and instruction.
    assert_eq!(
        messages,
        serde_json::to_value(user_turn())
            .unwrap()
            .as_array()
            .unwrap()
            .clone()
    );
    assert_eq!(messages[0]["role"], "system");
    assert!(messages[0]["content"]
        .as_str()
        .unwrap()
        .contains("robotic task planning assistant"));
    let last = messages.last().unwrap();
    assert_eq!(last["role"], "user");
    let scene_text = last["content"].as_str().unwrap();
    for needle in ["block_red", "block_green", "bin_1", INSTRUCTION] {
        assert!(scene_text.contains(needle), "{needle} not in {scene_text}");
    }
}

#[test]
fn malformed_json_is_repaired_on_the_second_request() {
    let malformed = r#"{"subgoals": [{"action_type": "move_cart", "#;
    let server = StandIn::start(vec![
        Scripted::completion(malformed),
        Scripted::completion(&good_plan().to_llm_json_string()),
    ]);
    let outcome = planner(&server).plan(INSTRUCTION, &scene()).unwrap();
    assert_eq!(outcome.plan, good_plan());
    assert_eq!(outcome.attempts, 2);
    assert!(outcome.repaired);
    assert_eq!(outcome.usage.total_tokens, 240);

    let reqs = server.requests();
    assert_eq!(reqs.len(), 2);
    let (first, second) = (reqs[0].messages(), reqs[1].messages());
    // The conversation goes on: the bad answer, then the feedback.
    assert_eq!(second.len(), first.len() + 2);
    assert_eq!(second[..first.len()], first[..]);
    assert_eq!(
        second[first.len()],
        json!({"role": "assistant", "content": malformed})
    );
    let feedback = &second[first.len() + 1];
    assert_eq!(feedback["role"], "user");
    let text = feedback["content"].as_str().unwrap();
    assert!(text.contains("not valid JSON"), "{text}");
}

#[test]
fn unsafe_z_still_unsafe_is_invalid_after_max_repairs() {
    let (bad, index) = unsafe_z_plan();
    let server = StandIn::start(vec![Scripted::completion(&bad.to_llm_json_string())]);
    let planner = planner(&server);
    assert_eq!(planner.max_repairs(), 2);
    let err = planner.plan(INSTRUCTION, &scene()).unwrap_err();
    let LlmPlanError::Invalid { attempts, errors } = &err else {
        panic!("expected Invalid, got {err:?}");
    };
    assert_eq!(*attempts, 3);
    let step = format!("steps[{index}]");
    assert!(
        errors
            .iter()
            .any(|e| e.contains(&step) && e.contains("below the minimum z")),
        "{errors:?}"
    );
    assert!(err.to_string().contains("below the minimum z"), "{err}");

    let reqs = server.requests();
    assert_eq!(reqs.len(), 3, "max_repairs + 1 requests");
    for r in &reqs[1..] {
        let text = r.messages().last().unwrap()["content"]
            .as_str()
            .unwrap()
            .to_owned();
        assert!(
            text.contains(&step) && text.contains("below the minimum z"),
            "{text}"
        );
    }
}

#[test]
fn max_repairs_zero_asks_once() {
    let (bad, _) = unsafe_z_plan();
    let server = StandIn::start(vec![Scripted::completion(&bad.to_llm_json_string())]);
    let err = planner(&server)
        .with_max_repairs(0)
        .plan(INSTRUCTION, &scene())
        .unwrap_err();
    assert!(
        matches!(err, LlmPlanError::Invalid { attempts: 1, .. }),
        "{err:?}"
    );
    assert_eq!(server.count(), 1);
}

#[test]
fn hallucinated_object_is_refused_then_repaired() {
    let server = StandIn::start(vec![
        Scripted::completion(&hallucinated_plan().to_llm_json_string()),
        Scripted::completion(&good_plan().to_llm_json_string()),
    ]);
    let outcome = planner(&server).plan(INSTRUCTION, &scene()).unwrap();
    assert_eq!(outcome.plan, good_plan());
    assert!(outcome.repaired);
    let reqs = server.requests();
    assert_eq!(reqs.len(), 2);
    let text = reqs[1].messages().last().unwrap()["content"]
        .as_str()
        .unwrap()
        .to_owned();
    let step = format!("steps[{}]", grasp_index(&good_plan()));
    assert!(
        text.contains(&step) && text.contains("no block of the scene"),
        "{text}"
    );
}

#[test]
fn refusal_is_returned_without_repair() {
    let server = StandIn::start(vec![Scripted::completion(
        r#"{"error": "there is no purple block in the scene"}"#,
    )]);
    let err = planner(&server).plan(INSTRUCTION, &scene()).unwrap_err();
    match &err {
        LlmPlanError::Refused { attempts, reason } => {
            assert_eq!(*attempts, 1);
            assert!(reason.contains("purple"), "{reason}");
        }
        other => panic!("expected Refused, got {other:?}"),
    }
    assert_eq!(server.count(), 1);
}

#[test]
fn client_errors_reach_the_planner_caller() {
    let server = StandIn::start(vec![Scripted::error(401, "Authentication Fails")]);
    let err = planner(&server).plan(INSTRUCTION, &scene()).unwrap_err();
    assert!(
        matches!(
            err,
            LlmPlanError::Client(LlmError::Unauthorized { status: 401, .. })
        ),
        "{err:?}"
    );
}

// ---------------------------------------------------------------------------------------------
// The client: retries and errors

fn hello() -> Vec<task_planner::ChatMessage> {
    vec![task_planner::ChatMessage {
        role: task_planner::Role::User,
        content: "hello".into(),
    }]
}

#[test]
fn timeout_is_retried_and_bounded() {
    let server = StandIn::start(vec![
        Scripted::completion("{}").with_delay(Duration::from_secs(3))
    ]);
    let c = client(LlmConfig {
        timeout: Duration::from_millis(200),
        max_retries: 1,
        ..config(&server)
    });
    let t = Instant::now();
    let err = c.chat(&hello()).unwrap_err();
    let elapsed = t.elapsed();
    assert!(
        matches!(err, LlmError::Timeout { attempts: 2, .. }),
        "{err:?}"
    );
    assert!(elapsed >= Duration::from_millis(400), "{elapsed:?}");
    assert!(elapsed < Duration::from_millis(2000), "{elapsed:?}");
    assert_eq!(server.count(), 2);
    assert_eq!(err.attempts(), 2);
}

#[test]
fn rate_limit_then_success_honours_retry_after() {
    let server = StandIn::start(vec![
        Scripted::error(429, "Rate limit reached").with_header("Retry-After", "1"),
        Scripted::completion("ok"),
    ]);
    let t = Instant::now();
    let reply = client(config(&server)).chat(&hello()).unwrap();
    let elapsed = t.elapsed();
    assert_eq!(reply.content, "ok");
    assert_eq!(reply.attempts, 2);
    assert_eq!(server.count(), 2);
    // initial_backoff is zero: only Retry-After explains the wait.
    assert!(elapsed >= Duration::from_millis(950), "{elapsed:?}");
    // The server time is the successful exchange only, not the wait.
    assert!(reply.server_time < Duration::from_millis(500), "{reply:?}");
    assert!(reply.total_time >= Duration::from_millis(950), "{reply:?}");
    assert_eq!(reply.usage.unwrap().prompt_tokens, 100);
    assert_eq!(reply.finish_reason.as_deref(), Some("stop"));
}

#[test]
fn retry_after_is_capped() {
    let server = StandIn::start(vec![
        Scripted::error(429, "slow down").with_header("Retry-After", "30"),
        Scripted::completion("ok"),
    ]);
    let t = Instant::now();
    let reply = client(LlmConfig {
        max_backoff: Duration::from_millis(50),
        ..config(&server)
    })
    .chat(&hello())
    .unwrap();
    assert_eq!(reply.attempts, 2);
    assert!(t.elapsed() < Duration::from_secs(2), "{:?}", t.elapsed());
}

#[test]
fn server_errors_until_retries_run_out() {
    let server = StandIn::start(vec![Scripted::error(500, "internal meltdown")]);
    let err = client(LlmConfig {
        max_retries: 3,
        ..config(&server)
    })
    .chat(&hello())
    .unwrap_err();
    match &err {
        LlmError::Server {
            status: 500,
            attempts: 4,
            message,
        } => assert!(message.contains("internal meltdown"), "{message}"),
        other => panic!("expected Server 500 after 4 attempts, got {other:?}"),
    }
    assert_eq!(server.count(), 4, "max_retries + 1 requests");
}

#[test]
fn exponential_backoff_is_applied_between_retries() {
    let server = StandIn::start(vec![Scripted::error(503, "overloaded")]);
    let t = Instant::now();
    let err = client(LlmConfig {
        max_retries: 2,
        initial_backoff: Duration::from_millis(100),
        ..config(&server)
    })
    .chat(&hello())
    .unwrap_err();
    // 100 ms, then 200 ms.
    assert!(
        t.elapsed() >= Duration::from_millis(300),
        "{:?}",
        t.elapsed()
    );
    assert!(
        matches!(
            err,
            LlmError::Server {
                status: 503,
                attempts: 3,
                ..
            }
        ),
        "{err:?}"
    );
    assert_eq!(server.count(), 3);
}

#[test]
fn bad_request_is_not_retried_and_carries_the_server_message() {
    let server = StandIn::start(vec![Scripted::error(
        400,
        "response_format type is unavailable now",
    )]);
    let err = client(config(&server)).chat(&hello()).unwrap_err();
    assert!(
        matches!(err, LlmError::BadRequest { status: 400, .. }),
        "{err:?}"
    );
    assert!(
        err.to_string()
            .contains("response_format type is unavailable now"),
        "{err}"
    );
    assert_eq!(server.count(), 1);
}

#[test]
fn unauthorized_is_not_retried_and_says_the_key_is_wrong() {
    // Some servers echo the key back in the error body; it must not come through.
    let server = StandIn::start(vec![Scripted::error(
        401,
        &format!("Incorrect API key provided: {KEY}"),
    )]);
    let err = client(config(&server)).chat(&hello()).unwrap_err();
    assert!(
        matches!(
            err,
            LlmError::Unauthorized {
                status: 401,
                key_set: true
            }
        ),
        "{err:?}"
    );
    assert!(err.to_string().contains("key is wrong"), "{err}");
    assert_error_hides_key(&err);
    assert_eq!(server.count(), 1);

    let server = StandIn::start(vec![Scripted::error(403, "forbidden")]);
    let err = client(config(&server)).chat(&hello()).unwrap_err();
    assert!(
        matches!(err, LlmError::Unauthorized { status: 403, .. }),
        "{err:?}"
    );
    assert_eq!(server.count(), 1);
}

#[test]
fn without_a_key_no_authorization_is_sent_and_401_says_so() {
    let server = StandIn::start(vec![Scripted::error(401, "Authentication Fails")]);
    let err = client(LlmConfig {
        api_key: None,
        ..config(&server)
    })
    .chat(&hello())
    .unwrap_err();
    assert!(err.to_string().contains("no API key is set"), "{err}");
    assert_eq!(server.requests()[0].header("authorization"), None);
}

#[test]
fn not_found_names_the_model_and_url() {
    let server = StandIn::start(vec![Scripted::error(404, "Model Not Exist")]);
    let err = client(config(&server)).chat(&hello()).unwrap_err();
    let text = err.to_string();
    assert!(matches!(err, LlmError::NotFound { .. }), "{err:?}");
    assert!(
        text.contains(MODEL) && text.contains(&server.url()),
        "{text}"
    );
    assert!(text.contains("Model Not Exist"), "{text}");
    assert_eq!(server.count(), 1);
}

#[test]
fn a_non_completion_body_is_a_bad_response() {
    let server = StandIn::start(vec![Scripted::json(200, json!({"object": "list"}))]);
    let err = client(config(&server)).chat(&hello()).unwrap_err();
    assert!(matches!(err, LlmError::BadResponse(_)), "{err:?}");
    assert_eq!(server.count(), 1);
}

#[test]
fn connection_refused_is_retried() {
    // A port that was just free: nothing listens there.
    let port = std::net::TcpListener::bind("127.0.0.1:0")
        .unwrap()
        .local_addr()
        .unwrap()
        .port();
    let err = client(LlmConfig {
        base_url: format!("http://127.0.0.1:{port}"),
        model: MODEL.into(),
        api_key: Some(KEY.into()),
        timeout: Duration::from_secs(2),
        max_retries: 2,
        initial_backoff: Duration::ZERO,
        ..Default::default()
    })
    .chat(&hello())
    .unwrap_err();
    assert!(
        matches!(err, LlmError::Connection { attempts: 3, .. }),
        "{err:?}"
    );
    assert_error_hides_key(&err);
}

#[test]
fn base_url_with_v1_and_json_mode_off() {
    let server = StandIn::start(vec![Scripted::completion("ok")]);
    let c = client(LlmConfig {
        base_url: format!("{}/v1/", server.url()),
        json_mode: false,
        ..config(&server)
    });
    assert_eq!(
        c.endpoint(),
        format!("{}/v1/chat/completions", server.url())
    );
    c.chat(&hello()).unwrap();
    let r = &server.requests()[0];
    assert_eq!(r.path, "/v1/chat/completions");
    assert!(r.json().get("response_format").is_none(), "{}", r.body);
}

#[test]
fn invalid_configs_are_rejected() {
    for cfg in [
        LlmConfig {
            base_url: "not a url".into(),
            ..Default::default()
        },
        LlmConfig {
            base_url: "ftp://example.com".into(),
            ..Default::default()
        },
        LlmConfig {
            model: " ".into(),
            ..Default::default()
        },
    ] {
        let err = LlmClient::new(cfg).unwrap_err();
        assert!(matches!(err, LlmError::Config(_)), "{err:?}");
    }
}

// ---------------------------------------------------------------------------------------------
// The key

/// Collects everything a tracing subscriber writes.
#[derive(Clone, Default)]
struct Captured(Arc<Mutex<Vec<u8>>>);

impl Captured {
    fn text(&self) -> String {
        String::from_utf8_lossy(&self.0.lock().unwrap()).into_owned()
    }
}

impl Write for Captured {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        self.0.lock().unwrap().extend_from_slice(buf);
        Ok(buf.len())
    }
    fn flush(&mut self) -> std::io::Result<()> {
        Ok(())
    }
}

impl<'a> MakeWriter<'a> for Captured {
    type Writer = Captured;
    fn make_writer(&'a self) -> Self::Writer {
        self.clone()
    }
}

#[test]
fn key_is_sent_as_bearer_and_never_displayed_or_logged() {
    let logs = Captured::default();
    let subscriber = tracing_subscriber::fmt()
        .with_writer(logs.clone())
        .with_max_level(tracing::Level::TRACE)
        .with_ansi(false)
        .finish();
    let server = StandIn::start(vec![
        Scripted::error(500, &format!("upstream failed for key {KEY}")),
        Scripted::completion(&unsafe_z_plan().0.to_llm_json_string()),
        Scripted::completion(&good_plan().to_llm_json_string()),
        Scripted::error(400, &format!("bad request from {KEY}")),
        Scripted::error(401, &format!("Incorrect API key provided: {KEY}")),
    ]);
    let cfg = config(&server);
    assert_no_key(&format!("{cfg:?}"));
    let mut errors = Vec::new();
    tracing::subscriber::with_default(subscriber, || {
        let planner = LlmPlanner::new(
            client(cfg.clone()),
            PromptTemplates::builtin().unwrap(),
            SafetyLimits::default(),
        );
        assert_no_key(&format!("{planner:?}"));
        assert_no_key(&format!("{:?}", planner.client()));
        // 500 (retried), unsafe (repaired), good.
        let outcome = planner.plan(INSTRUCTION, &scene()).unwrap();
        assert!(outcome.repaired);
        let c = client(cfg.clone());
        errors.push(c.chat(&hello()).unwrap_err()); // 400
        errors.push(c.chat(&hello()).unwrap_err()); // 401
    });
    let reqs = server.requests();
    assert_eq!(reqs.len(), 5);
    for r in &reqs {
        assert_eq!(
            r.header("authorization"),
            Some(format!("Bearer {KEY}").as_str())
        );
        assert_no_key(&r.body);
    }
    assert!(
        matches!(errors[0], LlmError::BadRequest { .. }),
        "{:?}",
        errors[0]
    );
    assert!(
        matches!(errors[1], LlmError::Unauthorized { .. }),
        "{:?}",
        errors[1]
    );
    for e in &errors {
        assert_error_hides_key(e);
    }
    let text = logs.text();
    // The capture works: the retry, the rejection and the failures were logged.
    for needle in [
        "retrying",
        "LLM plan rejected",
        "LLM plan accepted",
        "HTTP 401",
    ] {
        assert!(text.contains(needle), "{needle:?} not logged:\n{text}");
    }
    assert_no_key(&text);
}
