//! The validator catches each kind of unsafe plan, reporting every violation with its step.

mod common;

use arm_cell::Subgoal;
use task_planner::{parse_llm_plan, validate, OfflinePlanner, Plan, PlanViolation, SafetyLimits};

/// The offline plan for the red block into bin 1.
fn offline() -> Plan {
    OfflinePlanner::default()
        .plan("put the red block in the blue bin", &common::scene())
        .unwrap()
}

/// The same pick and place in the LLM's simple shape, every sideways move at the scene's
/// travel height: 0 above red, 1 grasp, 2 close, 3 lift, 4 above bin_1, 5 lower, 6 open,
/// 7 retreat, 8 home.
fn baseline() -> Plan {
    let travel = OfflinePlanner::default().travel_height(&common::scene());
    let mut steps: Vec<Subgoal> = offline()
        .subgoals
        .into_iter()
        .filter(|s| !s.target_description.starts_with("over "))
        .collect();
    for i in [0, 3, 4, 7] {
        steps[i].position[2] = travel;
    }
    Plan::new(steps)
}

fn violations(plan: &Plan) -> Vec<PlanViolation> {
    validate(plan, &common::scene(), &SafetyLimits::default())
        .err()
        .unwrap_or_default()
}

fn has(v: &[PlanViolation], f: impl Fn(&PlanViolation) -> bool) -> bool {
    v.iter().any(f)
}

#[test]
fn the_baseline_is_safe() {
    assert_eq!(violations(&baseline()), vec![]);
}

#[test]
fn unsafe_z() {
    let mut p = baseline();
    p.subgoals[1].position[2] = 0.0;
    let v = violations(&p);
    assert!(
        has(&v, |x| matches!(
            x,
            PlanViolation::BelowMinZ { index: 1, .. }
        )),
        "{v:?}"
    );
    assert!(
        v[0].to_string()
            .starts_with("steps[1]: z = 0.000 m is below the minimum z 0.020 m"),
        "{}",
        v[0]
    );
}

#[test]
fn out_of_workspace_and_reach() {
    let mut p = baseline();
    p.subgoals[4].position = [0.9, 0.3, 0.2];
    let v = violations(&p);
    assert!(
        has(&v, |x| matches!(
            x,
            PlanViolation::OutsideWorkspace { index: 4, .. }
        )),
        "{v:?}"
    );
    assert!(
        has(&v, |x| matches!(
            x,
            PlanViolation::OutOfReach { index: 4, .. }
        )),
        "{v:?}"
    );
}

#[test]
fn hallucinated_object_is_refused() {
    let mut p = baseline();
    for i in 0..4 {
        p.subgoals[i].position[0] = 0.45;
        p.subgoals[i].position[1] = -0.25;
    }
    let v = violations(&p);
    let e = v
        .iter()
        .find(|x| matches!(x, PlanViolation::GraspWithoutObject { index: 2, .. }))
        .unwrap_or_else(|| panic!("{v:?}"));
    assert!(e.to_string().contains("nearest: block_red"), "{e}");
}

#[test]
fn close_before_approach() {
    let mut p = baseline();
    p.subgoals.remove(0);
    let v = violations(&p);
    assert!(
        has(&v, |x| matches!(
            x,
            PlanViolation::NotApproachedFromAbove { index: 1, .. }
        )),
        "{v:?}"
    );
}

#[test]
fn placement_not_approached_from_above() {
    let mut p = baseline();
    p.subgoals.remove(4);
    let v = violations(&p);
    // Straight from the lift into the bin: through its wall.
    assert!(
        has(
            &v,
            |x| matches!(x, PlanViolation::Collision { index: 4, object, .. } if object == "bin_1")
        ),
        "{v:?}"
    );
    assert!(
        has(
            &v,
            |x| matches!(x, PlanViolation::NotApproachedFromAbove { index: 5, object, .. } if object == "bin_1")
        ),
        "{v:?}"
    );
}

#[test]
fn gripper_order() {
    let mut p = baseline();
    p.subgoals
        .insert(1, Subgoal::open_gripper("nothing", [0.4, -0.15, 0.2]));
    assert_eq!(
        violations(&p),
        vec![PlanViolation::OpenWithoutHolding { index: 1 }]
    );

    let mut p = baseline();
    p.subgoals
        .insert(3, Subgoal::close_gripper("again", [0.4, -0.15, 0.02]));
    assert_eq!(
        violations(&p),
        vec![PlanViolation::CloseWhileClosed { index: 3 }]
    );

    let mut p = baseline();
    p.subgoals.truncate(4);
    assert_eq!(
        violations(&p),
        vec![PlanViolation::EndsHolding {
            object: "block_red".into()
        }]
    );
}

#[test]
fn nan_position() {
    let mut p = baseline();
    p.subgoals[4].position[0] = f64::NAN;
    let v = violations(&p);
    assert!(
        has(&v, |x| *x == PlanViolation::NonFinitePosition { index: 4 }),
        "{v:?}"
    );
}

#[test]
fn speed_and_tolerance() {
    let mut p = baseline();
    p.subgoals[0].speed_scale = 1.5;
    p.subgoals[1].speed_scale = f64::NAN;
    p.subgoals[2].tolerance = 0.0;
    p.subgoals[3].tolerance = 0.2;
    let v = violations(&p);
    assert_eq!(v.len(), 4, "{v:?}");
    assert!(has(&v, |x| matches!(
        x,
        PlanViolation::InvalidSpeedScale { index: 0, .. }
    )));
    assert!(has(&v, |x| matches!(
        x,
        PlanViolation::InvalidSpeedScale { index: 1, .. }
    )));
    assert!(has(&v, |x| matches!(
        x,
        PlanViolation::InvalidTolerance { index: 2, .. }
    )));
    assert!(has(&v, |x| matches!(
        x,
        PlanViolation::InvalidTolerance { index: 3, .. }
    )));
}

#[test]
fn placement_on_a_block_and_a_high_drop() {
    let mut p = baseline();
    // Release onto the green block at (0.50, -0.05).
    for i in 4..8 {
        p.subgoals[i].position[0] = 0.50;
        p.subgoals[i].position[1] = -0.05;
    }
    p.subgoals[5].position[2] = 0.065;
    let v = violations(&p);
    assert!(
        has(
            &v,
            |x| matches!(x, PlanViolation::PlacementBlocked { index: 6, blocker, .. } if blocker == "block_green")
        ),
        "{v:?}"
    );

    // A drop from the approach height onto the table.
    let mut p = baseline();
    for i in 4..8 {
        p.subgoals[i].position[0] = 0.45;
        p.subgoals[i].position[1] = -0.35;
    }
    p.subgoals[5].position[2] = 0.2;
    let v = violations(&p);
    assert!(
        has(&v, |x| matches!(
            x,
            PlanViolation::PlacementTooHigh { index: 6, .. }
        )),
        "{v:?}"
    );
}

#[test]
fn low_path_through_an_obstacle() {
    // White block 2 (0.32, 0.30) into bin 1 (0.60, 0.30) straight through obstacle_1 at 0.45.
    let p = Plan::new(vec![
        Subgoal::move_cart("above", [0.32, 0.30, 0.2]),
        Subgoal::move_cart("grasp", [0.32, 0.30, 0.02]),
        Subgoal::close_gripper("white", [0.32, 0.30, 0.02]),
        Subgoal::move_cart("lift a little", [0.32, 0.30, 0.08]),
        Subgoal::move_cart("across", [0.60, 0.30, 0.08]),
        Subgoal::move_cart("lower", [0.64, 0.34, 0.12]),
        Subgoal::open_gripper("release", [0.64, 0.34, 0.12]),
        Subgoal::move_cart("retreat", [0.64, 0.34, 0.2]),
        Subgoal::move_home(),
    ]);
    let v = violations(&p);
    assert!(
        has(
            &v,
            |x| matches!(x, PlanViolation::Collision { index: 4, object, .. } if object == "obstacle_1")
        ),
        "{v:?}"
    );
    // It also arrives in the bin sideways, through its wall.
    assert!(
        has(
            &v,
            |x| matches!(x, PlanViolation::Collision { index: 4, object, .. } if object == "bin_1")
        ),
        "{v:?}"
    );
}

#[test]
fn the_offline_plan_crosses_below_the_old_fixed_travel_height_where_nothing_is_in_the_way() {
    let p = offline();
    assert_eq!(violations(&p), vec![]);
    // Lift and arrival over the bin: lower than the 0.20 m every sideways move used to take.
    assert!(p.subgoals[3].position[2] < 0.2, "{:?}", p.subgoals[3]);
    assert!(p.subgoals[4].position[2] < 0.2, "{:?}", p.subgoals[4]);
}

#[test]
fn a_block_dragged_sideways_straight_after_the_grasp_is_refused() {
    let mut p = baseline();
    let lift = p.subgoals[3].position;
    p.subgoals[3].position[2] =
        p.subgoals[1].position[2] + SafetyLimits::default().approach_depth / 2.0;
    let v = violations(&p);
    assert!(
        has(&v, |x| matches!(
            x,
            PlanViolation::NotLeftVertically { index: 4, min_z, .. } if *min_z > p.subgoals[3].position[2]
        )),
        "{v:?}"
    );
    assert!(lift[2] >= p.subgoals[1].position[2] + SafetyLimits::default().approach_depth);
}

#[test]
fn a_low_crossing_over_another_block_or_the_table_is_refused() {
    // Red block (0.40, -0.15) to bin 1 (0.60, 0.30): low enough to brush the green block on
    // the way, then so low that the held block scrapes the table.
    let scene = common::scene();
    let green = scene
        .object("block_green")
        .expect("the common scene has a green block");
    let mut p = baseline();
    let [gx, gy, gz] = green.position;
    p.subgoals
        .insert(4, Subgoal::move_cart("over green", [gx, gy, gz + 0.05]));
    let v = violations(&p);
    assert!(
        has(
            &v,
            |x| matches!(x, PlanViolation::Collision { index: 4, object, .. } if object == "block_green")
        ),
        "{v:?}"
    );
    let mut p = baseline();
    let [x, y, _] = p.subgoals[3].position;
    p.subgoals
        .insert(4, Subgoal::move_cart("skim", [x + 0.05, y, 0.03]));
    let v = violations(&p);
    assert!(
        has(
            &v,
            |x| matches!(x, PlanViolation::Collision { index: 4, object, .. } if object == "table")
        ),
        "{v:?}"
    );
}

#[test]
fn all_violations_are_reported_at_once() {
    let mut p = baseline();
    p.subgoals[0].position[2] = 0.01;
    p.subgoals[4].position[0] = 0.9;
    p.subgoals[7].speed_scale = 0.0;
    let v = violations(&p);
    let indices: Vec<String> = v.iter().map(ToString::to_string).collect();
    assert!(
        indices.iter().any(|m| m.starts_with("steps[0]")),
        "{indices:?}"
    );
    assert!(
        indices.iter().any(|m| m.starts_with("steps[4]")),
        "{indices:?}"
    );
    assert!(
        indices.iter().any(|m| m.starts_with("steps[7]")),
        "{indices:?}"
    );
}

#[test]
fn plan_level_violations() {
    assert_eq!(violations(&Plan::default()), vec![PlanViolation::EmptyPlan]);
    let limits = SafetyLimits {
        max_steps: 5,
        ..SafetyLimits::default()
    };
    let v = validate(&baseline(), &common::scene(), &limits).unwrap_err();
    assert_eq!(v, vec![PlanViolation::TooManySteps { count: 9, max: 5 }]);
}

#[test]
fn an_llm_reply_goes_through_parse_then_validate() {
    // A plausible LLM reply that grasps a block which is not there.
    let reply = r#"```json
{"subgoals": [
  {"action_type": "move_cart", "target_description": "above purple block", "parameters": {"x": 0.45, "y": -0.25, "z": 0.2}},
  {"action_type": "move_cart", "target_description": "purple block", "parameters": {"x": 0.45, "y": -0.25, "z": 0.02}},
  {"action_type": "close_gripper", "target_description": "purple block", "parameters": {}},
  {"action_type": "move_cart", "target_description": "lift", "parameters": {"x": 0.45, "y": -0.25, "z": 0.2}},
  {"action_type": "move_home", "target_description": "home", "parameters": {}}
]}
```"#;
    let plan = parse_llm_plan(reply).unwrap();
    let v = violations(&plan);
    assert!(
        has(&v, |x| matches!(
            x,
            PlanViolation::GraspWithoutObject { index: 2, .. }
        )),
        "{v:?}"
    );
    // Round trip of a good plan through the LLM format.
    let good = baseline();
    let back = parse_llm_plan(&good.to_llm_json().to_string()).unwrap();
    assert_eq!(back, good);
    assert_eq!(violations(&back), vec![]);
}
