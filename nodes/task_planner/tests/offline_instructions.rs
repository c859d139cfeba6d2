//! The offline planner against a table of English and Chinese instructions.

mod common;

use arm_cell::{ActionType, ObjectKind, Scene, SceneObject, Subgoal};
use task_planner::{
    validate, Assignment, Destination, InstructionError, OfflinePlanner, Plan, SafetyLimits,
};

fn pairs(v: &[Assignment]) -> Vec<(String, String)> {
    v.iter()
        .map(|a| (a.object_id.clone(), a.destination.to_string()))
        .collect()
}

/// Expected [(block id, destination id or "table")].
type Pairs = &'static [(&'static str, &'static str)];

/// (instruction, expected pairs).
const TABLE: &[(&str, Pairs)] = &[
    // English
    (
        "pick up the red block and put it in the blue bin",
        &[("block_red", "bin_1")],
    ),
    (
        "move the green cube into bin 2",
        &[("block_green", "bin_2")],
    ),
    (
        "put the red block in the blue bin and the green block in the red bin",
        &[("block_red", "bin_1"), ("block_green", "bin_2")],
    ),
    (
        "place the yellow block on the table",
        &[("block_yellow", "table")],
    ),
    (
        "Put the red and green blocks in the green bin.",
        &[("block_red", "bin_3"), ("block_green", "bin_3")],
    ),
    (
        "drop the blue brick into the red basket",
        &[("block_blue", "bin_2")],
    ),
    (
        "put the yellow cube in the second bin",
        &[("block_yellow", "bin_2")],
    ),
    ("move block_blue to bin_3", &[("block_blue", "bin_3")]),
    (
        "put the left white block in the red container",
        &[("block_white_2", "bin_2")],
    ),
    (
        "put the white block on the right into the blue tray",
        &[("block_white_1", "bin_1")],
    ),
    (
        "take the orange block out of bin 1 and put it on the table",
        &[("block_orange", "table")],
    ),
    (
        "put the red one in the blue box and the green one in bin three",
        &[("block_red", "bin_1"), ("block_green", "bin_3")],
    ),
    (
        "put both white blocks in the green bin",
        &[("block_white_1", "bin_3"), ("block_white_2", "bin_3")],
    ),
    (
        "move the nearest white cube to box number 2",
        &[("block_white_1", "bin_2")],
    ),
    ("Put the RED block in bin #3", &[("block_red", "bin_3")]),
    (
        "grab the yellow block, then drop it in bin2",
        &[("block_yellow", "bin_2")],
    ),
    (
        "put the green and yellow blocks into bin 1 and bin 2 respectively",
        &[("block_green", "bin_1"), ("block_yellow", "bin_2")],
    ),
    (
        "move the far white block onto the table",
        &[("block_white_2", "table")],
    ),
    (
        "Put the red block into the blue bin. Then put the green block into the red bin.",
        &[("block_red", "bin_1"), ("block_green", "bin_2")],
    ),
    ("put the red in the blue", &[("block_red", "bin_1")]),
    // Chinese
    ("把红色方块放到蓝色箱子里", &[("block_red", "bin_1")]),
    ("将绿色方块放入2号箱", &[("block_green", "bin_2")]),
    (
        "把红色和绿色的方块都放进蓝色箱子",
        &[("block_red", "bin_1"), ("block_green", "bin_1")],
    ),
    ("把黄色积木放到桌子上", &[("block_yellow", "table")]),
    ("把蓝色立方体放进红色的篮子", &[("block_blue", "bin_2")]),
    ("把左边的白色方块放到3号筐里", &[("block_white_2", "bin_3")]),
    (
        "请把红色方块放到1号箱，把绿色方块放到2号箱。",
        &[("block_red", "bin_1"), ("block_green", "bin_2")],
    ),
    ("把黄色方块放到第二个箱子里", &[("block_yellow", "bin_2")]),
    (
        "从1号箱里拿出橙色方块放到桌子上",
        &[("block_orange", "table")],
    ),
    ("把红方块放进绿盒子", &[("block_red", "bin_3")]),
    ("拿起蓝色的方块，放进蓝色的箱子", &[("block_blue", "bin_1")]),
    ("把 block_yellow 放到 bin_1", &[("block_yellow", "bin_1")]),
    // Full-width digit, as typed with a Chinese IME.
    ("把红色方块放到２号箱", &[("block_red", "bin_2")]),
    (
        "把绿色方块和黄色方块分别放到1号箱和2号箱",
        &[("block_green", "bin_1"), ("block_yellow", "bin_2")],
    ),
    ("把红色的放到蓝色的里面", &[("block_red", "bin_1")]),
    (
        "把最右边的白色方块放进蓝色箱子",
        &[("block_white_1", "bin_1")],
    ),
    (
        "把所有白色方块放到绿色箱子里",
        &[("block_white_1", "bin_3"), ("block_white_2", "bin_3")],
    ),
    (
        "把两个白色方块放到三号盒子",
        &[("block_white_1", "bin_3"), ("block_white_2", "bin_3")],
    ),
];

#[test]
fn instruction_table() {
    let scene = common::scene();
    let planner = OfflinePlanner::default();
    let mut failures = Vec::new();
    for (instruction, expected) in TABLE {
        let expected: Vec<(String, String)> = expected
            .iter()
            .map(|(a, b)| (a.to_string(), b.to_string()))
            .collect();
        match planner.interpret(instruction, &scene) {
            Ok(got) if pairs(&got) == expected => {}
            other => failures.push(format!(
                "{instruction:?}: expected {expected:?}, got {other:?}"
            )),
        }
    }
    assert!(
        failures.is_empty(),
        "{} of {} failed:\n{}",
        failures.len(),
        TABLE.len(),
        failures.join("\n")
    );
    assert!(TABLE.len() >= 20);
}

#[test]
fn every_plan_of_the_table_validates_and_has_the_pick_place_shape() {
    let scene = common::scene();
    let limits = SafetyLimits::default();
    let planner = OfflinePlanner::new(limits.clone());
    for (instruction, expected) in TABLE {
        let plan = planner
            .plan(instruction, &scene)
            .unwrap_or_else(|e| panic!("{instruction:?}: {e}"));
        assert_eq!(validate(&plan, &scene, &limits), Ok(()), "{instruction:?}");
        let core = pick_place_steps(&plan);
        assert_eq!(core.len(), 8 * expected.len() + 1, "{instruction:?}");
        use ActionType::*;
        let shape = [
            MoveCart,
            MoveCart,
            CloseGripper,
            MoveCart,
            MoveCart,
            MoveCart,
            OpenGripper,
            MoveCart,
        ];
        for (i, s) in core.iter().enumerate().take(8 * expected.len()) {
            assert_eq!(s.action_type, shape[i % 8], "{instruction:?} step {i}");
        }
        assert_eq!(core.last().unwrap().action_type, MoveHome);
        // The grasp is at the block, the approach above it.
        for (k, (block, _)) in expected.iter().enumerate() {
            let b = scene.object(block).unwrap();
            let grasp = core[8 * k + 1].position;
            assert!(
                (grasp[0] - b.position[0]).abs() < 1e-9 && (grasp[1] - b.position[1]).abs() < 1e-9
            );
            let above = core[8 * k].position;
            assert!(above[2] >= grasp[2] + limits.approach_depth - 1e-9);
            assert!((above[0] - grasp[0]).abs() < 1e-9 && (above[1] - grasp[1]).abs() < 1e-9);
        }
    }
}

#[test]
fn placements_land_where_the_instruction_says() {
    let scene = common::scene();
    let planner = OfflinePlanner::default();
    let plan = planner
        .plan("把红色和绿色的方块都放进蓝色箱子", &scene)
        .unwrap();
    let bin = scene.object("bin_1").unwrap();
    let r1 = pick_place_steps(&plan)[5].position;
    let r2 = pick_place_steps(&plan)[13].position;
    assert!(bin.footprint_contains(r1, -0.02) && bin.footprint_contains(r2, -0.02));
    // The orange block sits in the middle of bin 1, so the two go to different free corners.
    let apart =
        |a: [f64; 3], b: [f64; 3]| (a[0] - b[0]).abs() >= 0.04 || (a[1] - b[1]).abs() >= 0.04;
    assert!(
        apart(r1, r2) && apart(r1, bin.position) && apart(r2, bin.position),
        "{r1:?} {r2:?}"
    );
    // Released above the rim, a short fall.
    assert!(r1[2] > bin.top_z() && r1[2] < bin.top_z() + 0.1);

    let plan = planner
        .plan(
            "take the orange block out of bin 1 and put it on the table",
            &scene,
        )
        .unwrap();
    let spot = pick_place_steps(&plan)[5].position;
    for o in &scene.objects {
        if o.kind != ObjectKind::Table && o.id != "block_orange" {
            assert!(!o.footprint_contains(spot, 0.02), "lands on {}", o.id);
        }
    }
    assert!((spot[2] - 0.025).abs() < 1e-9);
}

#[test]
fn plans_are_deterministic() {
    let scene = common::scene();
    let planner = OfflinePlanner::default();
    let a = planner.plan(
        "put the red block in the blue bin and the green block in the red bin",
        &scene,
    );
    let b = planner.plan(
        "put the red block in the blue bin and the green block in the red bin",
        &scene,
    );
    assert_eq!(a, b);
}

fn err(instruction: &str) -> InstructionError {
    OfflinePlanner::default()
        .plan(instruction, &common::scene())
        .expect_err(instruction)
}

#[test]
fn error_cases() {
    assert_eq!(err(""), InstructionError::Empty);
    assert_eq!(err(" \n\t "), InstructionError::Empty);
    assert!(matches!(
        err(&"put the red block in the blue bin ".repeat(20)),
        InstructionError::TooLong { .. }
    ));
    assert!(matches!(
        err("hello there"),
        InstructionError::NotUnderstood(_)
    ));
    assert!(matches!(err("你好"), InstructionError::NotUnderstood(_)));

    let e = err("put the purple block in the blue bin");
    assert_eq!(
        e.to_string(),
        "there is no purple block in the scene; blocks: blue, green, orange, red, white, yellow"
    );
    assert!(matches!(
        err("把紫色方块放进蓝色箱子"),
        InstructionError::NoSuchObject { .. }
    ));

    // Regression (found by the bad-input test over DDS): an unknown object after a colour
    // was planned as the block of that colour, and the arm moved it.
    let e = err("put the red hammer in the blue bin");
    assert_eq!(
        e,
        InstructionError::UnknownObject {
            colors: vec!["red".into()]
        }
    );
    assert!(e.to_string().contains("\"the red block\""), "{e}");
    assert!(matches!(
        err("把红色的锤子放到蓝色箱子里"),
        InstructionError::UnknownObject { .. }
    ));
    assert!(OfflinePlanner::default()
        .plan(
            "put the big red wooden block in the blue bin",
            &common::scene()
        )
        .is_ok());

    let e = err("put the white block in the blue bin");
    match &e {
        InstructionError::Ambiguous { what, candidates } => {
            assert_eq!(what, "white block");
            assert_eq!(candidates.len(), 2);
        }
        other => panic!("{other:?}"),
    }
    assert!(e.to_string().contains("block_white_1"), "{e}");
    assert!(matches!(
        err("把白色方块放到红色箱子"),
        InstructionError::Ambiguous { .. }
    ));

    assert_eq!(
        err("pick up the red block"),
        InstructionError::MissingDestination {
            object: "red block".into()
        }
    );
    assert!(matches!(
        err("把红色方块拿起来"),
        InstructionError::MissingDestination { .. }
    ));
    assert!(matches!(
        err("put it in the blue bin"),
        InstructionError::MissingObject { .. }
    ));

    let e = err("put the red block in the purple bin");
    assert!(
        matches!(e, InstructionError::NoSuchObject { kinds: "bins", .. }),
        "{e:?}"
    );
    assert!(e.to_string().contains("bin_1 (blue)"), "{e}");
    assert!(matches!(
        err("put the red block in bin 9"),
        InstructionError::NoSuchObject { kinds: "bins", .. }
    ));
    assert!(matches!(
        err("put the red block in the red or blue bin"),
        InstructionError::Ambiguous { .. }
    ));
    assert_eq!(
        err("put the red block in bin 1 and the red block in bin 2"),
        InstructionError::Repeated("block_red".into())
    );
    assert_eq!(
        err("move obstacle_1 into the blue bin"),
        InstructionError::NotMovable("obstacle_1".into())
    );
    assert!(matches!(
        err("put the red block on the green block"),
        InstructionError::BadDestination(_)
    ));
    assert!(matches!(
        err("put the yellow block in bin 1 from bin 2"),
        InstructionError::NoSuchObject { .. }
    ));
    assert!(matches!(
        err("put the red, green and blue blocks into bin 1 and bin 2"),
        InstructionError::Ambiguous { .. }
    ));
}

#[test]
fn unreachable_blocks_and_full_tables_are_refused() {
    let mut scene = common::scene();
    scene
        .objects
        .push(common::block("block_far", "pink", 0.9, 0.0));
    let e = OfflinePlanner::default()
        .plan("put the pink block in the blue bin", &scene)
        .unwrap_err();
    match e {
        InstructionError::Unsafe(v) => assert!(!v.is_empty()),
        other => panic!("{other:?}"),
    }

    let tiny = Scene::new(vec![
        SceneObject::new(
            "table",
            ObjectKind::Table,
            "",
            [0.4, 0.0, -0.025],
            [0.06, 0.06, 0.05],
        ),
        common::block("b", "red", 0.4, 0.0),
    ]);
    // The only table spot is where the block is; with another block beside it, none is free.
    let mut crowded = tiny.clone();
    crowded.objects.push(common::block("c", "blue", 0.42, 0.0));
    let e = OfflinePlanner::default()
        .plan("put the red block on the table", &crowded)
        .unwrap_err();
    assert!(matches!(e, InstructionError::NoFreeSpot(_)), "{e:?}");

    let mut bad = common::scene();
    bad.objects[1].position[0] = f64::NAN;
    assert!(matches!(
        OfflinePlanner::default().plan("put the green block in bin 1", &bad),
        Err(InstructionError::InvalidScene(_))
    ));
}

#[test]
fn plan_assignments_directly() {
    let scene = common::scene();
    let plan = OfflinePlanner::default()
        .plan_assignments(
            &[Assignment {
                object_id: "block_blue".into(),
                destination: Destination::Bin("bin_2".into()),
            }],
            &scene,
        )
        .unwrap();
    assert_eq!(pick_place_steps(&plan).len(), 9);
    assert!(OfflinePlanner::default()
        .plan_assignments(
            &[Assignment {
                object_id: "block_nope".into(),
                destination: Destination::Table
            }],
            &scene
        )
        .is_err());
}

/// The sim's scene files (assets/scenes/default.yaml, two_blocks_obstacle.yaml): ids
/// without numbers, so "bin 2" is the second bin listed.
#[test]
fn the_sim_scenes_plan_and_validate() {
    // The assets' own scenes, as sim_node loads them and /scene carries them.
    let assets = arm_cell::AssetRoot::locate().unwrap();
    let load = |name: &str| {
        let mut scene = Scene::from_yaml_file(assets.scene(name)).unwrap();
        scene.canonicalize_colors();
        scene
    };
    let default = load("default");
    let obstacle = load("two_blocks_obstacle");
    let planner = OfflinePlanner::default();
    let cases: &[(&Scene, &str, Pairs)] = &[
        (
            &default,
            "put the red block in the blue bin",
            &[("red_block", "blue_bin")],
        ),
        (
            &default,
            "move every block into bin 3",
            &[
                ("red_block", "green_bin"),
                ("green_block", "green_bin"),
                ("blue_block", "green_bin"),
            ],
        ),
        (
            &default,
            "把蓝色方块放到2号箱里",
            &[("blue_block", "blue_bin")],
        ),
        (
            &obstacle,
            "put the red block in the red bin and the blue block in the blue bin",
            &[("red_block", "red_bin"), ("blue_block", "blue_bin")],
        ),
        (&obstacle, "把红色方块放到桌子上", &[("red_block", "table")]),
    ];
    for (scene, instruction, expected) in cases {
        let got = planner.interpret(instruction, scene).unwrap();
        let expected: Vec<(String, String)> = expected
            .iter()
            .map(|(a, b)| (a.to_string(), b.to_string()))
            .collect();
        assert_eq!(pairs(&got), expected, "{instruction}");
        let plan = planner.plan(instruction, scene).unwrap();
        assert_eq!(
            validate(&plan, scene, &SafetyLimits::default()),
            Ok(()),
            "{instruction}"
        );
    }
    // Over the 0.20 m pillar the LLM's travel height rises to 0.27 m.
    assert!((planner.travel_height(&obstacle) - 0.27).abs() < 1e-9);
    // The offline plan's transit: red block to the red bin passes the pillar, so it climbs
    // over it with the clearance and the hanging block, and comes down beyond it; to a bin
    // with nothing in between it stays low. Every waypoint but the grasp and the release is
    // passed through.
    for (scene, instruction, over_pillar) in [
        (&obstacle, "put the red block in the red bin", true),
        (&default, "put the red block in the blue bin", false),
    ] {
        let plan = planner.plan(instruction, scene).unwrap();
        let core = pick_place_steps(&plan);
        let transit = [core[3].position[2], core[4].position[2]];
        assert!(transit.iter().all(|&z| z < 0.2), "{transit:?}");
        let over: Vec<f64> = plan
            .subgoals
            .iter()
            .filter(|s| s.target_description.starts_with("over pillar"))
            .map(|s| s.position[2])
            .collect();
        if over_pillar {
            let top = scene.object("pillar").unwrap().top_z();
            assert!(!over.is_empty(), "{plan:?}");
            assert!(over.iter().all(|&z| z > top + 0.02 + 0.02), "{over:?}");
        } else {
            assert!(over.is_empty(), "{over:?}");
        }
        for s in &plan.subgoals {
            let reached = s.target_description.starts_with("grasp")
                || s.target_description.starts_with("lower");
            let expected = if reached { 0.01 } else { 0.02 };
            assert!(
                s.action_type != ActionType::MoveCart || s.tolerance == expected,
                "{instruction}: {s:?}"
            );
        }
    }
}

/// The plan's pick-and-place steps, without the waypoints its crossings pass over objects.
fn pick_place_steps(plan: &Plan) -> Vec<&Subgoal> {
    plan.subgoals
        .iter()
        .filter(|s| !s.target_description.starts_with("over "))
        .collect()
}

/// Regression: in the default scene the green bin's keep-out box just touches the red block's
/// column, and a dry run and its execution, planned from `/scene` a moment apart (the
/// simulator's settling moves objects by micrometres), differed by 6 cm in the approach.
#[test]
fn micrometres_of_settling_do_not_change_the_plan() {
    let assets = arm_cell::AssetRoot::locate().unwrap();
    let mut scene = Scene::from_yaml_file(assets.scene("default")).unwrap();
    scene.canonicalize_colors();
    let planner = OfflinePlanner::default();
    let instruction = "put the red block in the blue bin";
    let plan = planner.plan(instruction, &scene).unwrap();
    for dx in [-2e-6, 2e-6] {
        let mut settled = scene.clone();
        for o in &mut settled.objects {
            o.position[0] += dx;
            o.position[2] -= dx.abs();
        }
        assert_eq!(planner.plan(instruction, &settled).unwrap(), plan, "{dx}");
    }
}
