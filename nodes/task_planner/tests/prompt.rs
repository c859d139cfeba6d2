//! The prompt files: the few-shot examples are what the offline planner produces for them
//! (regenerate with `cargo test -p task_planner --test prompt -- --ignored regenerate_few_shot`),
//! they parse and validate against their own scenes, and the rendered prompt carries the scene.

mod common;

use std::path::PathBuf;

use arm_cell::{ObjectKind, Scene, SceneObject};
use serde_json::{json, Value};
use task_planner::{
    parse_llm_plan, validate, OfflinePlanner, PlanParseError, PromptTemplates, Role, SafetyLimits,
};

fn prompts_dir() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../assets/prompts")
}

fn scene_a() -> Scene {
    Scene::new(vec![
        common::table(),
        common::block("block_red", "red", 0.40, -0.10),
        common::block("block_green", "green", 0.45, 0.12),
        common::bin("bin_1", "blue", 0.60, 0.25),
        common::bin("bin_2", "red", 0.60, -0.25),
    ])
}

/// A tall post between the blocks and the bin: the travel height rises above it.
fn scene_b() -> Scene {
    Scene::new(vec![
        common::table(),
        common::block("block_yellow", "yellow", 0.35, -0.15),
        common::block("block_green", "green", 0.35, 0.15),
        common::bin("bin_1", "red", 0.65, 0.0),
        SceneObject::new(
            "post_1",
            ObjectKind::Obstacle,
            "gray",
            [0.50, 0.0, 0.125],
            [0.06, 0.06, 0.25],
        ),
    ])
}

fn specs() -> Vec<(&'static str, Scene)> {
    vec![
        (
            "Pick up the red block and put it in the blue bin.",
            scene_a(),
        ),
        ("把绿色方块放到2号箱里", scene_a()),
        ("Put the yellow and green blocks in the red bin.", scene_b()),
        ("把紫色方块放进蓝色箱子", scene_a()),
    ]
}

/// The reply the LLM should give: the offline plan, or its refusal.
fn expected_reply(instruction: &str, scene: &Scene) -> Value {
    match OfflinePlanner::default().plan(instruction, scene) {
        Ok(plan) => plan.to_llm_json(),
        Err(e) => json!({ "error": e.to_string() }),
    }
}

#[test]
#[ignore = "writes assets/prompts/few_shot.json"]
fn regenerate_few_shot() {
    let examples: Vec<Value> = specs()
        .into_iter()
        .map(|(instruction, scene)| {
            json!({
                "instruction": instruction,
                "scene": scene,
                "reply": expected_reply(instruction, &scene),
            })
        })
        .collect();
    let file = json!({
        "comment": "Generated from the offline planner by nodes/task_planner/tests/prompt.rs (regenerate_few_shot); edit the test, not this file.",
        "examples": examples,
    });
    let text = serde_json::to_string_pretty(&file).unwrap() + "\n";
    std::fs::write(prompts_dir().join("few_shot.json"), text).unwrap();
}

#[test]
fn few_shot_file_is_what_the_offline_planner_produces() {
    let t = PromptTemplates::builtin().unwrap();
    let specs = specs();
    assert_eq!(t.few_shot.len(), specs.len(), "regenerate few_shot.json");
    for (ex, (instruction, scene)) in t.few_shot.iter().zip(&specs) {
        assert_eq!(ex.instruction, *instruction);
        assert_eq!(&ex.scene, scene, "{instruction}");
        assert_eq!(
            ex.reply,
            expected_reply(instruction, scene),
            "{instruction}: regenerate few_shot.json"
        );
    }
}

#[test]
fn few_shot_examples_parse_and_validate_against_their_scene() {
    let t = PromptTemplates::builtin().unwrap();
    let limits = SafetyLimits::default();
    let (mut plans, mut refusals, mut chinese) = (0, 0, 0);
    for ex in &t.few_shot {
        ex.scene.validate("few_shot.json").unwrap();
        if ex
            .instruction
            .chars()
            .any(|c| ('\u{4e00}'..='\u{9fff}').contains(&c))
        {
            chinese += 1;
        }
        match parse_llm_plan(&ex.reply.to_string()) {
            Ok(plan) => {
                assert_eq!(
                    validate(&plan, &ex.scene, &limits),
                    Ok(()),
                    "{}",
                    ex.instruction
                );
                plans += 1;
            }
            Err(PlanParseError::Refused(reason)) => {
                assert!(reason.contains("there is no purple block"), "{reason}");
                refusals += 1;
            }
            Err(e) => panic!("{}: {e}", ex.instruction),
        }
    }
    assert!(
        plans >= 3 && refusals == 1 && chinese >= 2,
        "{plans} {refusals} {chinese}"
    );
}

#[test]
fn rendered_prompt_carries_the_scene_and_the_limits() {
    let t = PromptTemplates::builtin().unwrap();
    let scene = common::scene();
    let limits = SafetyLimits::default();
    let msgs = t.render(&scene, &limits, "  put the red block in bin 2 ");
    assert_eq!(msgs.len(), 1 + 2 * t.few_shot.len() + 1);
    assert_eq!(msgs[0].role, Role::System);
    for (i, m) in msgs[1..].iter().enumerate() {
        assert_eq!(
            m.role,
            if i % 2 == 0 {
                Role::User
            } else {
                Role::Assistant
            }
        );
    }
    let system = &msgs[0].content;
    assert!(system.contains("robotic task planning assistant"));
    assert!(
        system.contains("action_type")
            && system.contains("target_description")
            && system.contains("parameters")
    );
    assert!(system.contains("z >= 0.020 m"), "{system}");
    assert!(
        system.contains("x 0.15..0.75 m, y -0.50..0.50 m"),
        "{system}"
    );
    assert!(
        system.contains("at least 0.030 m above"),
        "approach depth: {system}"
    );
    let user = &msgs.last().unwrap().content;
    for o in &scene.objects {
        if o.kind != ObjectKind::Table {
            assert!(user.contains(&o.id), "{} missing:\n{user}", o.id);
        }
    }
    assert!(
        user.contains("- block_red: red block, centre (0.400, -0.150, 0.020)"),
        "{user}"
    );
    assert!(user.contains("- bin_2: bin 2, red bin"), "{user}");
    assert!(user.contains("(inside bin_1)"), "{user}");
    assert!(user.contains("obstacle_1: gray obstacle"), "{user}");
    assert!(
        // Over obstacle_1 (0.10 m) with the clearance, a hanging block and 1 cm to spare.
        user.contains("Travel height for sideways moves in this scene: 0.170 m"),
        "{user}"
    );
    assert!(user.ends_with("put the red block in bin 2\n"), "{user:?}");
    for m in &msgs {
        assert!(
            !m.content.contains("{{"),
            "unfilled placeholder in {:?}",
            m.content
        );
    }
    // Few-shot assistant turns are the JSON replies, verbatim.
    assert!(parse_llm_plan(&msgs[2].content).is_ok());
    // The taller scene asks for a higher travel height.
    assert!(
        msgs[5]
            .content
            .contains("Travel height for sideways moves in this scene: 0.320 m"),
        "{}",
        msgs[5].content
    );
    // OpenAI-compatible serialisation.
    let v = serde_json::to_value(&msgs[0]).unwrap();
    assert_eq!(v["role"], "system");
}

#[test]
fn loading_the_directory_gives_the_builtin_prompts() {
    assert_eq!(
        PromptTemplates::load(&prompts_dir()).unwrap(),
        PromptTemplates::builtin().unwrap()
    );
    assert!(PromptTemplates::load(&prompts_dir().join("nope")).is_err());
}
