//! rl_planner's preview of a plan's motion against the scene, on the plans the offline
//! planner makes: the soak's two deterministic failures (seed 1, tasks 19 and 98: on the
//! way down to the block the forearm swept into a pillar and jammed there) are, as
//! planned with the tool straight down, caught before any motion, naming the sub-goal,
//! the link and the pillar; prepared as rl_planner prepares a plan on arrival they run
//! with a grasp that leans the wrist clear, and a plan no grasp pose saves is refused.
//! The README's demo task previews clear to its end, also from the middle with the block
//! in the gripper.

use arm_cell::{AssetRoot, Scene, HOME};
use arm_model::collision::ClearanceMargins;
use arm_model::RobotModel;
use arm_planner_experiment::runner::{plan_checker, planning_scene, prepare};
use arm_planner_experiment::{ExperimentConfig, ScenarioConfig};
use arm_planner_msgs::arm_planner_msgs as apm;
use arm_planner_msgs::convert::{joint_state_msg, scene_msg, subgoal_array};
use arm_planner_msgs::std_msgs;
use rl_planner::execution::{
    ExecutionPlan, JointFeedback, MotionPreview, PlannedStep, SubgoalExecutor, TaskOutcome,
};
use rl_planner::node::JointMap;
use rl_planner::{ActorCritic, ExecutionNode, RlPlannerParams};
use task_planner::{OfflinePlanner, SafetyLimits};

struct Setup {
    model: RobotModel,
    preview: MotionPreview,
}

fn setup() -> Setup {
    let assets = AssetRoot::locate().unwrap();
    let model = RobotModel::from_urdf_file(assets.urdf()).unwrap();
    let policy = ActorCritic::load_with_card(&model, &assets.policy("reach")).unwrap();
    let params = RlPlannerParams::defaults(&assets);
    let preview = params.motion_preview(&model, policy).unwrap();
    Setup { model, preview }
}

fn at_home() -> JointFeedback {
    JointFeedback {
        q: HOME,
        qdot: [0.0; 6],
        fingers: vec![0.04, 0.04],
        time: 0.0,
    }
}

/// The soak's task `index` (seed 1, the soak's default) as the offline planner plans it.
fn soak_task(model: &RobotModel, index: usize) -> (Scene, ExecutionPlan) {
    let (scene, plan, _) = soak_task_message(model, index);
    (scene, plan)
}

/// The same, with the /subgoals message task_planner would send.
fn soak_task_message(
    model: &RobotModel,
    index: usize,
) -> (Scene, ExecutionPlan, apm::SubgoalArray) {
    seeded_task_message(model, index, 1)
}

fn seeded_task_message(
    model: &RobotModel,
    index: usize,
    seed: u64,
) -> (Scene, ExecutionPlan, apm::SubgoalArray) {
    let config = ExperimentConfig {
        scenes: index + 1,
        seed,
        scenario: ScenarioConfig::default(),
        time_limit: 60.0,
        settle: 1.5,
        methods: vec![],
        urdf: AssetRoot::locate().unwrap().urdf(),
        reach_policy: Default::default(),
        pick_place_policy: Default::default(),
    };
    let (scenario, plan, _) =
        prepare(index, &config, model, &plan_checker(model), &mut vec![]).unwrap();
    let planned = OfflinePlanner::new(SafetyLimits::default())
        .plan(&scenario.instruction, &planning_scene(&scenario))
        .unwrap();
    let msg = subgoal_array(
        std_msgs::Header::default(),
        &format!("soak-{index}"),
        &scenario.instruction,
        "offline",
        &planned.subgoals,
    );
    (scenario.scene, plan, msg)
}

/// An rl_planner node with the preview, the arm at HOME and the scene of soak task
/// `index`; its preview keeps `margins`.
fn node_at_home(
    model: &RobotModel,
    mut preview: MotionPreview,
    margins: ClearanceMargins,
    scene: &Scene,
) -> ExecutionNode {
    let assets = AssetRoot::locate().unwrap();
    let params = RlPlannerParams::defaults(&assets);
    let policy = ActorCritic::load_with_card(model, &assets.policy("reach")).unwrap();
    let executor = SubgoalExecutor::new(params.execution_config(), policy, model);
    let joints = JointMap::of(model);
    preview.margins = margins;
    let mut node = ExecutionNode::new(
        executor,
        params.plan_checker(model).unwrap(),
        joints.clone(),
        params.status_period,
    )
    .with_preview(preview);
    node.on_scene(&scene_msg(scene, std_msgs::Header::default()));
    let fingers = vec![0.04; joints.fingers.len()];
    node.on_joint_state(
        &joint_state_msg(
            std_msgs::Header::default(),
            (&joints.arm, &HOME, &[0.0; 6]),
            (&joints.fingers, &fingers),
        ),
        0.0,
    );
    node
}

#[test]
fn rl_planner_takes_such_a_plan_with_a_leaning_grasp_and_refuses_one_no_grasp_saves() {
    let Setup { model, preview } = setup();
    let (scene, _, msg) = soak_task_message(&model, 19);
    let margins = preview.margins;
    let mut node = node_at_home(&model, preview, margins, &scene);
    node.on_plan(&msg, 0.01)
        .unwrap_or_else(|r| panic!("{}", r.reason))
        .expect("a new plan starts");
    assert!(node.executor.is_busy());
    let said: Vec<String> = node
        .tick(0.02)
        .events
        .iter()
        .map(|e| format!("{e:?}"))
        .collect();
    println!("{said:?}");
    assert!(
        said.iter()
            .any(|e| e.contains("tilted") && !e.contains("tilted 0°")),
        "the first sub-goal goes above the block with the tool leaning: {said:?}"
    );

    // With no lean allowed (`max_grasp_tilt` 0, set live), the four upright yaws keep the
    // forearm where it meets the pillar: refused.
    let Setup { preview, .. } = setup();
    let mut node = node_at_home(&model, preview, margins, &scene);
    let mut params = RlPlannerParams::defaults(&AssetRoot::locate().unwrap());
    params.max_grasp_tilt = 0.0;
    node.reconfigure(&params);
    let refused = node
        .on_plan(&msg, 0.01)
        .expect_err("no upright grasp keeps clear");
    assert!(
        refused.reason.contains("link4") && refused.reason.contains("3 other poses"),
        "{}",
        refused.reason
    );

    // With an arm margin (8 cm) no pose of this grasp keeps on the descent, the plan is
    // refused and nothing moves.
    let Setup { preview, .. } = setup();
    let wide = ClearanceMargins {
        arm: 0.08,
        ..margins
    };
    let mut node = node_at_home(&model, preview, wide, &scene);
    let refused = node
        .on_plan(&msg, 0.01)
        .expect_err("refused before any motion");
    println!("{}", refused.reason);
    assert!(
        refused.reason.starts_with("plan refused: sub-goal 2"),
        "{}",
        refused.reason
    );
    assert!(
        refused.reason.contains("link4") && refused.reason.contains("pillar_1"),
        "{}",
        refused.reason
    );
    assert!(refused.reason.contains("other poses"), "{}", refused.reason);
    assert!(!node.executor.is_busy());
    let tick = node.tick(0.02);
    assert!(tick.velocity.is_none(), "nothing moves: {tick:?}");
}

#[test]
fn the_soak_plans_whose_forearm_met_a_pillar_run_with_a_grasp_that_leans_the_wrist_clear() {
    let Setup { model, mut preview } = setup();
    // Seed 1's tasks the soak refused (14, 19, 64, 98: link4 on the descent; 33: the held
    // block in transit, now carried at the block's own yaw), and seed 59's scenes 52 and
    // 196, where a pillar stands between the base and the block.
    let tasks = [
        (1, 14),
        (1, 19),
        (1, 33),
        (1, 64),
        (1, 98),
        (59, 52),
        (59, 196),
    ];
    for (seed, index) in tasks {
        let (scene, plan, _) = seeded_task_message(&model, index, seed);
        // Task 33's transit now goes over what its held block came near.
        assert_eq!(
            preview.run(&plan, &scene, &at_home()).is_err(),
            index != 33,
            "seed {seed} task {index} as planned comes within a margin"
        );
        let (prepared, seen) = preview
            .prepare(&plan, &scene, &at_home())
            .unwrap_or_else(|c| panic!("seed {seed} task {index}: {c}"));
        assert_eq!(
            seen.outcome,
            Some(TaskOutcome::Succeeded),
            "seed {seed} task {index}"
        );
        let closest = seen.closest.expect("the gripper works near the table");
        assert!(closest.distance >= closest.margin, "{closest:?}");
        // The approach, the descent and the lift carry the chosen pose.
        let close = prepared
            .steps
            .iter()
            .position(|s| matches!(s, PlannedStep::Gripper { close: true }))
            .expect("a grasp");
        let tools: Vec<_> = [close - 2, close - 1, close + 1]
            .iter()
            .map(|&i| match &prepared.steps[i] {
                PlannedStep::MoveCart { tool, .. } => *tool,
                other => panic!("{other:?}"),
            })
            .collect();
        let tool = tools[0].expect("a grasp pose");
        assert_eq!(tools, vec![Some(tool); 3]);
        println!("seed {seed} task {index}: {tool:?}, closest {closest:?}");
        // Leaning (either way about the fingers' axis: the nearer of the two equal yaws).
        if index != 33 {
            assert!(tool.tilt != 0.0, "seed {seed} task {index}: {tool:?}");
        }
    }
}

#[test]
fn as_planned_the_soak_plans_whose_forearm_meets_a_pillar_are_caught_naming_the_link_and_the_pillar(
) {
    let Setup { model, mut preview } = setup();
    for index in [19, 98] {
        let (scene, plan) = soak_task(&model, index);
        let contact = preview
            .run(&plan, &scene, &at_home())
            .expect_err("the forearm's sweep meets the pillar");
        println!("task {index}: {contact}");
        // Sub-goal 2, the descent to the block.
        assert_eq!(contact.index, 1, "task {index}: {contact}");
        assert_eq!(contact.clearance.link, "link4", "task {index}: {contact}");
        assert_eq!(
            contact.clearance.object, "pillar_1",
            "task {index}: {contact}"
        );
        // Stopped where it first comes within the margin (to the check's 0.1 mm).
        assert!(contact.clearance.distance < contact.clearance.margin + 1e-3);
        let reason = contact.to_string();
        for named in ["sub-goal 2", "link4", "pillar_1"] {
            assert!(reason.contains(named), "{reason}");
        }
    }
}

/// The README's demo task in the default scene: the scene, the offline planner's plan and
/// the plan as rl_planner checked it.
fn demo_plan(model: &RobotModel) -> (Scene, task_planner::Plan, ExecutionPlan) {
    let assets = AssetRoot::locate().unwrap();
    let mut scene = Scene::from_yaml_file(assets.scene("default")).unwrap();
    scene.canonicalize_colors();
    let planned = OfflinePlanner::new(SafetyLimits::default())
        .plan("put the red block in the blue bin", &scene)
        .unwrap();
    let msg = subgoal_array(
        std_msgs::Header::default(),
        "demo",
        "put the red block in the blue bin",
        "offline",
        &planned.subgoals,
    );
    let plan = plan_checker(model).check(&msg).unwrap();
    (scene, planned, plan)
}

#[test]
fn the_demo_task_previews_clear_to_its_end() {
    let Setup { model, mut preview } = setup();
    let (scene, _, plan) = demo_plan(&model);
    let seen = preview.run(&plan, &scene, &at_home()).unwrap();
    println!("{seen:?}");
    assert_eq!(seen.outcome, Some(TaskOutcome::Succeeded));
    let closest = seen
        .closest
        .expect("the gripper works near the table and the blocks");
    assert!(closest.distance >= closest.margin, "{closest:?}");
    // The same plan with an arm margin no motion can keep is refused.
    preview.margins = ClearanceMargins {
        arm: 0.1,
        tool: 0.003,
    };
    assert!(preview.run(&plan, &scene, &at_home()).is_err());
}

/// The preview began every plan with the gripper open: a plan arriving while the arm held a
/// block (one that pre-empts a running task, or the next task after a cancel mid-carry) saw
/// that block between the pads as an obstacle and was refused ("gripper_finger_right would
/// come within 0.001 m of green_block, 0.0 s into the plan").
#[test]
fn a_plan_previewed_from_a_gripper_closed_on_its_block_carries_the_block() {
    let Setup { model, mut preview } = setup();
    let (scene, planned, plan) = demo_plan(&model);
    let grasp = planned
        .subgoals
        .iter()
        .position(|s| s.action_type == arm_cell::ActionType::CloseGripper)
        .unwrap();
    let part = |steps: std::ops::Range<usize>| ExecutionPlan {
        task_id: "demo".into(),
        steps: plan.steps[steps].to_vec(),
    };
    // Up to the grasp: the arm ends with the fingers closed on the red block.
    let picked = preview
        .run(&part(0..grasp + 1), &scene, &at_home())
        .unwrap();
    assert_eq!(picked.outcome, Some(TaskOutcome::Succeeded), "{picked:?}");
    assert!(picked.end_finger < 0.03, "closed on the block: {picked:?}");
    // The rest, from there, as a new plan: lifted, carried and released, no contact.
    let holding = JointFeedback {
        q: picked.end,
        qdot: [0.0; 6],
        fingers: vec![picked.end_finger; 2],
        time: 0.0,
    };
    let carried = preview
        .run(&part(grasp + 1..plan.steps.len()), &scene, &holding)
        .unwrap_or_else(|c| panic!("refused from a closed gripper: {c}"));
    assert_eq!(carried.outcome, Some(TaskOutcome::Succeeded), "{carried:?}");
}

/// Regression: seed 59's scenes 15 and 50 (and 68, on the way home from a low retreat), once
/// the offline planner's crossings
/// went as low as the tool point's clearance allows: a link would come within its margin of
/// what the crossing passes, in every grasp pose, and the plan was refused.
#[test]
fn a_crossing_that_would_bring_a_link_too_close_is_raised_before_the_arm_moves() {
    let Setup { model, mut preview } = setup();
    for (seed, index, ends) in [(59, 15, 2), (59, 50, 2), (59, 68, 1)] {
        let (scene, plan, _) = seeded_task_message(&model, index, seed);
        assert!(
            preview.run(&plan, &scene, &at_home()).is_err(),
            "seed {seed} scene {index}"
        );
        let (prepared, seen) = preview
            .prepare(&plan, &scene, &at_home())
            .unwrap_or_else(|c| panic!("seed {seed} scene {index}: {c}"));
        assert_eq!(
            seen.outcome,
            Some(TaskOutcome::Succeeded),
            "seed {seed} scene {index}"
        );
        let z = |p: &ExecutionPlan| -> Vec<Option<f64>> {
            p.steps
                .iter()
                .map(|s| match s {
                    PlannedStep::MoveCart { target, .. } => Some(target.z),
                    _ => None,
                })
                .collect()
        };
        let (before, after) = (z(&plan), z(&prepared));
        let raised: Vec<usize> = (0..before.len())
            .filter(|&i| before[i] != after[i])
            .collect();
        // The two ends of one crossing, a move_cart and the one before it, higher; or the
        // retreat the move home starts from.
        let at = format!("seed {seed} scene {index}: {before:?} → {after:?}");
        assert_eq!(raised.len(), ends, "{at}");
        if ends == 2 {
            assert_eq!(raised[1], raised[0] + 1, "{at}");
        } else {
            let home = matches!(prepared.steps[raised[0] + 1], PlannedStep::MoveHome { .. });
            assert!(home, "{at}");
        }
        for i in raised {
            assert!(after[i] > before[i], "{at}");
        }
    }
}
