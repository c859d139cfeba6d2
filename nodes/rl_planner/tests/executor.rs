//! The sub-goal executor without DDS: the shipped reach policy and the precision servo
//! drive the kinematic arm through a plan; stale feedback, pre-emption and an empty
//! grasp each end the task with the arm told to stop.

use arm_cell::HOME;
use arm_model::{ArmKinematics, KinematicArm, RobotModel, ARM_DOF};
use nalgebra::Point3;
use rl_planner::execution::{
    ExecutionConfig, ExecutionPlan, JointFeedback, JointMove, PlannedStep, StatusEvent,
    SubgoalExecutor, TaskOutcome, ToolOrientation,
};
use rl_planner::ActorCritic;

const DT: f64 = 1.0 / 60.0;

fn setup() -> (RobotModel, SubgoalExecutor) {
    let model = RobotModel::from_urdf_file(arm_cell::AssetRoot::locate().unwrap().urdf()).unwrap();
    let path = arm_cell::AssetRoot::locate().unwrap().policy("reach");
    let policy = ActorCritic::load_with_card(&model, &path).unwrap();
    let exec = SubgoalExecutor::new(ExecutionConfig::default(), policy, &model);
    (model, exec)
}

/// The kinematic arm (the training model's joint motion, no physics) with its forward
/// kinematics: what the executor commands, closed loop.
struct Arm {
    motion: KinematicArm,
    kinematics: ArmKinematics,
}

impl Arm {
    fn new(model: &RobotModel) -> Self {
        Arm {
            motion: KinematicArm::from_model(model),
            kinematics: ArmKinematics::new(model),
        }
    }
    fn reset(&mut self, q: &[f64; ARM_DOF]) -> Result<(), arm_model::MotionError> {
        self.motion.reset(q)
    }
    fn advance(&mut self, cmd: &[f64; ARM_DOF], dt: f64) {
        self.motion.step(cmd, dt);
    }
    fn joint_positions(&self) -> [f64; ARM_DOF] {
        *self.motion.q()
    }
    fn joint_velocities(&self) -> [f64; ARM_DOF] {
        *self.motion.qdot()
    }
    fn tcp_pose(&self) -> nalgebra::Isometry3<f64> {
        self.kinematics.tcp_pose(self.motion.q())
    }
    fn tcp_position(&self) -> Point3<f64> {
        self.kinematics.tcp_position(self.motion.q())
    }
}

fn move_to(x: f64, y: f64, z: f64, tolerance: f64) -> PlannedStep {
    PlannedStep::MoveCart {
        target: Point3::new(x, y, z),
        tolerance,
        speed_scale: 1.0,
        description: "test".into(),
        tool: None,
    }
}

fn feedback(arm: &Arm, fingers: &[f64], time: f64) -> JointFeedback {
    JointFeedback {
        q: arm.joint_positions(),
        qdot: arm.joint_velocities(),
        fingers: fingers.to_vec(),
        time,
    }
}

fn finished(events: &[StatusEvent]) -> Option<(TaskOutcome, f64)> {
    events.iter().find_map(|e| match e {
        StatusEvent::Finished {
            outcome,
            path_length,
            ..
        } => Some((outcome.clone(), *path_length)),
        _ => None,
    })
}

/// Runs the loop until the task ends or `limit` s pass; returns the outcome, the path
/// and the last command.
fn run(
    exec: &mut SubgoalExecutor,
    arm: &mut Arm,
    t: &mut f64,
    limit: f64,
    fingers: &[f64],
) -> Option<(TaskOutcome, f64, [f64; ARM_DOF])> {
    run_watching(exec, arm, t, limit, fingers, |_| {})
}

/// The same, calling `watch` with the arm after every control period.
fn run_watching(
    exec: &mut SubgoalExecutor,
    arm: &mut Arm,
    t: &mut f64,
    limit: f64,
    fingers: &[f64],
    mut watch: impl FnMut(&Arm),
) -> Option<(TaskOutcome, f64, [f64; ARM_DOF])> {
    let end = *t + limit;
    let mut last = [0.0; ARM_DOF];
    while *t < end {
        exec.on_feedback(feedback(arm, fingers, *t));
        let tick = exec.tick(*t);
        if let Some(v) = tick.velocity {
            last = v;
        }
        if let Some((o, p)) = finished(&tick.events) {
            return Some((o, p, last));
        }
        arm.advance(&last, DT);
        *t += DT;
        watch(arm);
    }
    None
}

#[test]
fn a_two_move_plan_reaches_each_target_to_tolerance_and_stops() {
    let (model, mut exec) = setup();
    let mut arm = Arm::new(&model);
    arm.reset(&HOME).unwrap();
    let plan = ExecutionPlan {
        task_id: "two-moves".into(),
        steps: vec![
            move_to(0.45, -0.15, 0.20, 0.005),
            move_to(0.45, -0.15, 0.02, 0.005),
            move_to(0.28, 0.38, 0.20, 0.01),
        ],
    };
    let mut t = 0.0;
    exec.submit(plan, t);
    let (outcome, path, last) = run(&mut exec, &mut arm, &mut t, 30.0, &[]).expect("the task ends");
    assert_eq!(outcome, TaskOutcome::Succeeded);
    let tcp = arm.tcp_position();
    assert!(
        (tcp - Point3::new(0.28, 0.38, 0.20)).norm() < 0.01,
        "ended at {tcp}"
    );
    assert_eq!(last, [0.0; ARM_DOF], "the last command is a stop");
    // Straight-line lower bound: 0.15 + 0.18 + 0.58.
    assert!(path > 0.85 && path < 2.0, "path {path}");
    // The precision servo ends with the tool pointing down (a grasp needs it).
    let tool_z = arm.tcp_pose().rotation * nalgebra::Vector3::z();
    assert!(tool_z.z < -0.99, "tool axis {tool_z}");
}

#[test]
fn a_plan_sent_before_the_first_joint_state_waits_for_it_and_then_runs() {
    // Regression: a freshly started rl_planner under DDS Security got its first plan
    // before /joint_states had matched and failed it 0.5 s later, though nothing had moved.
    let (model, mut exec) = setup();
    let mut arm = Arm::new(&model);
    arm.reset(&HOME).unwrap();
    let mut t = 0.0;
    exec.submit(
        ExecutionPlan {
            task_id: "early".into(),
            steps: vec![move_to(0.45, 0.1, 0.25, 0.01)],
        },
        t,
    );
    let first_state_at = 2.0;
    assert!(first_state_at > 5.0 * ExecutionConfig::default().feedback_timeout);
    assert!(first_state_at < ExecutionConfig::default().first_feedback_timeout);
    while t < first_state_at {
        let tick = exec.tick(t);
        assert_eq!(
            tick.velocity, None,
            "commanded without feedback at {t:.2} s"
        );
        assert_eq!(finished(&tick.events), None, "ended at {t:.2} s");
        t += DT;
    }
    assert!(exec.is_busy());
    let (outcome, _, _) = run(&mut exec, &mut arm, &mut t, 10.0, &[]).expect("the move ends");
    assert_eq!(outcome, TaskOutcome::Succeeded);
}

#[test]
fn a_plan_with_no_joint_state_ever_fails_without_commanding_anything() {
    let (_model, mut exec) = setup();
    exec.submit(
        ExecutionPlan {
            task_id: "no arm".into(),
            steps: vec![move_to(0.45, 0.1, 0.25, 0.01)],
        },
        0.0,
    );
    let limit = ExecutionConfig::default().first_feedback_timeout;
    let mut t = 0.0;
    let failed_at = loop {
        let tick = exec.tick(t);
        if let Some((TaskOutcome::Failed(reason), _)) = finished(&tick.events) {
            assert!(reason.contains("no joint states"), "{reason}");
            break t;
        }
        assert_eq!(
            tick.velocity, None,
            "commanded without feedback at {t:.2} s"
        );
        assert!(t < limit + 1.0, "still waiting at {t:.2} s");
        t += DT;
    };
    assert!(
        failed_at >= limit && failed_at <= limit + DT + 1e-9,
        "failed at {failed_at} s"
    );
    assert!(!exec.is_busy());
}

#[test]
fn stale_feedback_stops_the_arm_and_fails_the_task() {
    let (model, mut exec) = setup();
    let mut arm = Arm::new(&model);
    arm.reset(&HOME).unwrap();
    let mut t = 0.0;
    exec.submit(
        ExecutionPlan {
            task_id: "stale".into(),
            steps: vec![move_to(0.5, 0.2, 0.1, 0.005)],
        },
        t,
    );
    assert!(
        run(&mut exec, &mut arm, &mut t, 0.5, &[]).is_none(),
        "still moving after 0.5 s"
    );
    // Feedback stops: within the timeout the executor keeps commanding, after it stops.
    let last_feedback = t;
    let mut stopped_at = None;
    while t < last_feedback + 1.0 {
        let tick = exec.tick(t);
        if let Some((TaskOutcome::Failed(reason), _)) = finished(&tick.events) {
            assert!(reason.contains("stale"), "{reason}");
            assert_eq!(tick.velocity, Some([0.0; ARM_DOF]));
            stopped_at = Some(t);
            break;
        }
        t += DT;
    }
    let stopped_at = stopped_at.expect("the task fails on stale feedback");
    let waited = stopped_at - last_feedback;
    assert!(
        waited <= ExecutionConfig::default().feedback_timeout + DT + 1e-9,
        "waited {waited} s"
    );
    assert!(!exec.is_busy());
    assert_eq!(
        exec.tick(t + 1.0).velocity,
        None,
        "nothing is commanded after the failure"
    );
}

#[test]
fn a_new_plan_preempts_the_running_one() {
    let (model, mut exec) = setup();
    let mut arm = Arm::new(&model);
    arm.reset(&HOME).unwrap();
    let mut t = 0.0;
    exec.submit(
        ExecutionPlan {
            task_id: "first".into(),
            steps: vec![move_to(0.5, -0.3, 0.1, 0.005)],
        },
        t,
    );
    assert!(run(&mut exec, &mut arm, &mut t, 0.5, &[]).is_none());
    let tick = exec.submit(
        ExecutionPlan {
            task_id: "second".into(),
            steps: vec![move_to(0.4, 0.2, 0.25, 0.005)],
        },
        t,
    );
    match &tick.events[..] {
        [StatusEvent::Finished {
            task_id,
            outcome: TaskOutcome::Cancelled(reason),
            ..
        }] => {
            assert_eq!(task_id, "first");
            assert!(reason.contains("second"), "{reason}");
        }
        other => panic!("expected the first task cancelled, got {other:?}"),
    }
    assert_eq!(tick.velocity, Some([0.0; ARM_DOF]));
    let (outcome, _, _) = run(&mut exec, &mut arm, &mut t, 20.0, &[]).expect("second ends");
    assert_eq!(outcome, TaskOutcome::Succeeded);
    assert!((arm.tcp_position() - Point3::new(0.4, 0.2, 0.25)).norm() < 0.005);
}

#[test]
fn closing_on_nothing_fails_and_an_open_confirms_from_the_fingers() {
    let (model, mut exec) = setup();
    let mut arm = Arm::new(&model);
    arm.reset(&HOME).unwrap();
    let mut t = 0.0;
    exec.submit(
        ExecutionPlan {
            task_id: "empty".into(),
            steps: vec![PlannedStep::Gripper { close: true }],
        },
        t,
    );
    let (outcome, _, _) = run(&mut exec, &mut arm, &mut t, 5.0, &[0.0, 0.0]).expect("ends");
    assert!(
        matches!(&outcome, TaskOutcome::Failed(r) if r.contains("closed on nothing")),
        "{outcome:?}"
    );
    exec.submit(
        ExecutionPlan {
            task_id: "open".into(),
            steps: vec![PlannedStep::Gripper { close: false }],
        },
        t,
    );
    let (outcome, _, _) = run(&mut exec, &mut arm, &mut t, 5.0, &[0.04, 0.04]).expect("ends");
    assert_eq!(outcome, TaskOutcome::Succeeded);
    // A grasp that closes on a 4 cm block (fingers stop at ≈ 0.019 m) succeeds.
    exec.submit(
        ExecutionPlan {
            task_id: "grasp".into(),
            steps: vec![PlannedStep::Gripper { close: true }],
        },
        t,
    );
    let (outcome, _, _) = run(&mut exec, &mut arm, &mut t, 5.0, &[0.019, 0.019]).expect("ends");
    assert_eq!(outcome, TaskOutcome::Succeeded);
}

/// Regression: the reach policy's command on the tool-roll joint (which cannot move the
/// TCP, so the policy's output there is noise) wound the wrist up by ≈ 4.5 rad over the
/// slow moves of a pick-and-place in rapier, and move_home then ran out of time (6 of 100
/// experiment scenes). The executor holds that joint still while the policy drives.
#[test]
fn wrist_roll_does_not_wind_up_under_the_policy() {
    let (model, _) = setup();
    let path = arm_cell::AssetRoot::locate().unwrap().policy("reach");
    let policy = ActorCritic::load_with_card(&model, &path).unwrap();
    // The whole move left to the policy: no servo near the target, none on a stall.
    let config = ExecutionConfig {
        precision_radius: 0.0,
        vertical_move_radius: 0.0,
        stall_timeout: 1e9,
        ..ExecutionConfig::default()
    };
    let mut exec = SubgoalExecutor::new(config, policy, &model);
    let mut arm = Arm::new(&model);
    arm.reset(&HOME).unwrap();
    let mut t = 0.0;
    exec.submit(
        ExecutionPlan {
            task_id: "policy only".into(),
            steps: vec![move_to(0.30, 0.40, 0.27, 0.001)],
        },
        t,
    );
    let mut moving = 0;
    while t < 3.0 {
        exec.on_feedback(feedback(&arm, &[], t));
        let v = exec
            .tick(t)
            .velocity
            .expect("the policy commands every tick");
        assert_eq!(
            v[ARM_DOF - 1],
            0.0,
            "the policy turned the wrist at t = {t:.2} s"
        );
        moving += usize::from(v.iter().any(|x| x.abs() > 1e-3));
        arm.advance(&v, DT);
        t += DT;
    }
    assert!(moving > 30, "the policy did not drive the other joints");
    let tcp = arm.tcp_position();
    assert!(
        (tcp - Point3::new(0.30, 0.40, 0.27)).norm() < 0.08,
        "the policy got no nearer than {tcp}"
    );
}

/// Regression: a grasp approach left to the policy swung the open fingers into the table
/// (or a bin wall) beside the block; vertical moves now go straight down in the precision
/// mode.
#[test]
fn a_vertical_approach_goes_straight_down() {
    let (model, mut exec) = setup();
    let mut arm = Arm::new(&model);
    arm.reset(&HOME).unwrap();
    let mut t = 0.0;
    exec.submit(
        ExecutionPlan {
            task_id: "above".into(),
            steps: vec![move_to(0.40, 0.25, 0.27, 0.005)],
        },
        t,
    );
    let (outcome, _, _) = run(&mut exec, &mut arm, &mut t, 20.0, &[]).expect("above");
    assert_eq!(outcome, TaskOutcome::Succeeded);
    let start = arm.tcp_position();
    exec.submit(
        ExecutionPlan {
            task_id: "descend".into(),
            steps: vec![PlannedStep::MoveCart {
                target: Point3::new(0.40, 0.25, 0.02),
                tolerance: 0.005,
                speed_scale: 1.0,
                description: "grasp".into(),
                tool: None,
            }],
        },
        t,
    );
    let mut worst: f64 = 0.0;
    let done = run_watching(&mut exec, &mut arm, &mut t, 20.0, &[], |arm| {
        worst = worst.max((arm.tcp_position().xy() - start.xy()).norm());
    });
    assert_eq!(done.map(|d| d.0), Some(TaskOutcome::Succeeded));
    assert!(worst < 0.01, "the descent strayed {worst:.4} m sideways");
}

/// A grasp's planned orientation: the roll joint turns the tool's yaw on the way above
/// the block (the policy still gets there: it is shown the roll joint as the move found
/// it), the servo leans the tool before the descent and holds it down to the grasp, which
/// ends with the tool as planned.
#[test]
fn a_grasp_with_a_planned_orientation_ends_with_the_tool_turned_and_leaning_as_planned() {
    let (model, mut exec) = setup();
    let mut arm = Arm::new(&model);
    arm.reset(&HOME).unwrap();
    let start_yaw = arm_model::tool_yaw(&arm.tcp_pose());
    let tool = ToolOrientation {
        yaw: start_yaw + 0.7,
        tilt: 0.3,
    };
    let step = |z: f64| PlannedStep::MoveCart {
        target: Point3::new(0.40, 0.25, z),
        tolerance: 0.005,
        speed_scale: 1.0,
        description: "block".into(),
        tool: Some(tool),
    };
    let mut t = 0.0;
    exec.submit(
        ExecutionPlan {
            task_id: "oriented".into(),
            steps: vec![step(0.27)],
        },
        t,
    );
    let (outcome, _, _) = run(&mut exec, &mut arm, &mut t, 20.0, &[]).expect("above");
    assert_eq!(outcome, TaskOutcome::Succeeded);
    // Not in the servo's fallback: the policy brought the arm there.
    assert_eq!(exec.servo_fallbacks, 0);
    let above = arm.tcp_pose();
    assert!(above.rotation.angle_to(&tool.rotation()) < exec.config.orientation_tolerance);
    let start = arm.tcp_position();
    exec.submit(
        ExecutionPlan {
            task_id: "descend".into(),
            steps: vec![step(0.02)],
        },
        t,
    );
    let (mut worst, mut strayed) = (0.0f64, 0.0f64);
    let done = run_watching(&mut exec, &mut arm, &mut t, 20.0, &[], |arm| {
        worst = worst.max(arm.tcp_pose().rotation.angle_to(&tool.rotation()));
        strayed = strayed.max((arm.tcp_position().xy() - start.xy()).norm());
    });
    assert_eq!(done.map(|d| d.0), Some(TaskOutcome::Succeeded));
    assert!(
        strayed < 0.01,
        "the descent strayed {strayed:.4} m sideways"
    );
    let grasp = arm.tcp_pose();
    assert!(
        (Point3::from(grasp.translation.vector) - Point3::new(0.40, 0.25, 0.02)).norm() < 0.005
    );
    assert!(grasp.rotation.angle_to(&tool.rotation()) < exec.config.orientation_tolerance);
    assert!(
        worst < 0.05,
        "the tool strayed {worst:.3} rad from its orientation on the descent"
    );
}

/// Regression: rapier's velocity motors take any jump in the command, while the policy was
/// trained on an arm limited to 10 rad/s²; unlimited, the reach policy placed 92 % of
/// rapier episodes instead of 98 %. Every command now changes by at most the limit, and
/// only a stop may jump.
#[test]
fn commands_change_no_faster_than_the_training_acceleration_limit() {
    let (model, mut exec) = setup();
    let limit = exec.config.acceleration_limit;
    assert!(limit > 0.0);
    let mut arm = Arm::new(&model);
    arm.reset(&HOME).unwrap();
    let mut t = 0.0;
    exec.submit(
        ExecutionPlan {
            task_id: "ramps".into(),
            steps: vec![
                move_to(0.45, -0.30, 0.27, 0.01),
                move_to(0.30, 0.40, 0.27, 0.01),
            ],
        },
        t,
    );
    let mut last = [0.0; ARM_DOF];
    let mut worst: f64 = 0.0;
    let mut done = false;
    while t < 20.0 && !done {
        exec.on_feedback(feedback(&arm, &[], t));
        let tick = exec.tick(t);
        done = finished(&tick.events).is_some();
        if let Some(v) = tick.velocity {
            if v.iter().any(|x| *x != 0.0) {
                for i in 0..ARM_DOF {
                    worst = worst.max((v[i] - last[i]).abs() / DT);
                }
            }
            last = v;
        }
        arm.advance(&last, DT);
        t += DT;
    }
    assert!(done, "the plan did not finish");
    assert!(
        worst <= limit * (1.0 + 1e-9),
        "a command changed at {worst:.1} rad/s²"
    );
    assert!(
        worst > 0.5 * limit,
        "the moves never used the acceleration ({worst:.2})"
    );
}

/// Runs `plan` from `q` to its end; returns the outcome, its duration, the tool's tilt from
/// straight down at the end (rad) and the slowest the fastest joint moved between the first
/// and the last step's start (rad/s; zero when the arm stopped on the way).
fn run_timed(
    exec: &mut SubgoalExecutor,
    arm: &mut Arm,
    q: &[f64; ARM_DOF],
    plan: ExecutionPlan,
) -> (TaskOutcome, f64, f64, f64) {
    arm.reset(q).unwrap();
    let steps = plan.steps.len();
    let mut t = 0.0;
    exec.submit(plan, t);
    let mut last = [0.0; ARM_DOF];
    let mut slowest = f64::INFINITY;
    let mut moving = false;
    while t < 30.0 {
        exec.on_feedback(feedback(arm, &[], t));
        let tick = exec.tick(t);
        if let Some(v) = tick.velocity {
            last = v;
        }
        for e in &tick.events {
            if let StatusEvent::Executing { index, .. } = e {
                moving = *index + 1 < steps;
            }
        }
        if let Some((outcome, _)) = finished(&tick.events) {
            let tool_z = arm.tcp_pose().rotation * nalgebra::Vector3::z();
            let tilt = tool_z.angle(&-nalgebra::Vector3::z());
            return (outcome, t, tilt, slowest);
        }
        arm.advance(&last, DT);
        t += DT;
        if moving && t > 0.2 {
            let speed = arm
                .joint_velocities()
                .iter()
                .fold(0.0f64, |m, v| m.max(v.abs()));
            slowest = slowest.min(speed);
        }
    }
    panic!("the plan did not end within 30 s");
}

#[test]
fn move_home_follows_the_time_optimal_joint_trajectory_and_ends_there_at_rest() {
    let (model, mut exec) = setup();
    let mut arm = Arm::new(&model);
    let start = [0.9, 0.3, -0.4, 0.5, -0.6, 0.2];
    let plan = ExecutionPlan {
        task_id: "home".into(),
        steps: vec![PlannedStep::MoveHome { speed_scale: 1.0 }],
    };
    let (outcome, took, _, _) = run_timed(&mut exec, &mut arm, &start, plan);
    assert_eq!(outcome, TaskOutcome::Succeeded);
    let limits = model.arm_limits().map(|l| l.velocity);
    let optimal = JointMove::new(
        start,
        HOME,
        &limits,
        exec.config.acceleration_limit,
        exec.config.jerk_limit,
    )
    .unwrap()
    .duration;
    // The trajectory's duration, then the settling of the tracking (a few periods).
    assert!(
        took >= optimal - DT && took <= optimal + 0.25,
        "home took {took:.3} s, the time-optimal move {optimal:.3} s"
    );
    let q = arm.joint_positions();
    assert!((0..ARM_DOF).all(|i| (q[i] - HOME[i]).abs() < exec.config.home_tolerance));
    // At half speed it takes longer: the plan's speed_scale holds.
    let half = ExecutionPlan {
        task_id: "home-half".into(),
        steps: vec![PlannedStep::MoveHome { speed_scale: 0.5 }],
    };
    let (_, slower, _, _) = run_timed(&mut exec, &mut arm, &start, half);
    assert!(
        slower > took + 0.3,
        "{slower:.3} s at half speed vs {took:.3} s"
    );
}

#[test]
fn a_waypoint_before_move_home_is_passed_through_without_stopping() {
    let (model, mut exec) = setup();
    let mut arm = Arm::new(&model);
    let plan = || ExecutionPlan {
        task_id: "retreat".into(),
        steps: vec![
            move_to(0.30, 0.35, 0.22, 0.03),
            PlannedStep::MoveHome { speed_scale: 1.0 },
        ],
    };
    let (outcome, blended, _, slowest) = run_timed(&mut exec, &mut arm, &HOME, plan());
    assert_eq!(outcome, TaskOutcome::Succeeded);
    assert!(
        slowest > 0.05,
        "the arm stopped on the way ({slowest:.3} rad/s)"
    );
    exec.config.blend_waypoints = false;
    let (outcome, stopped, _, slowest) = run_timed(&mut exec, &mut arm, &HOME, plan());
    assert_eq!(outcome, TaskOutcome::Succeeded);
    assert!(slowest < exec.config.settle_speed, "{slowest:.3} rad/s");
    assert!(
        blended < stopped,
        "blended {blended:.3} s, stopped {stopped:.3} s"
    );
}

/// When the TCP first comes within `radius` of `target` under `plan`: the time and the
/// tool's tilt from straight down (rad).
fn arrival(
    exec: &mut SubgoalExecutor,
    arm: &mut Arm,
    plan: ExecutionPlan,
    target: Point3<f64>,
    radius: f64,
) -> (f64, f64) {
    arm.reset(&HOME).unwrap();
    let mut t = 0.0;
    exec.submit(plan, t);
    let mut last = [0.0; ARM_DOF];
    while t < 10.0 {
        exec.on_feedback(feedback(arm, &[], t));
        if let Some(v) = exec.tick(t).velocity {
            last = v;
        }
        arm.advance(&last, DT);
        t += DT;
        if (arm.tcp_position() - target).norm() < radius {
            let tool_z = arm.tcp_pose().rotation * nalgebra::Vector3::z();
            exec.cancel("measured", t);
            return (t, tool_z.angle(&-nalgebra::Vector3::z()));
        }
    }
    panic!("the TCP never came within {radius} m of {target}");
}

#[test]
fn under_the_policy_the_tool_turns_down_so_the_descent_that_follows_is_sooner_done() {
    let (model, mut exec) = setup();
    let mut arm = Arm::new(&model);
    let above = Point3::new(0.28, 0.38, 0.20);
    let approach = || ExecutionPlan {
        task_id: "transit".into(),
        steps: vec![move_to(above.x, above.y, above.z, 0.01)],
    };
    let descent = || ExecutionPlan {
        task_id: "transit-and-descent".into(),
        steps: vec![
            move_to(above.x, above.y, above.z, 0.05),
            move_to(above.x, above.y, 0.03, 0.01),
        ],
    };
    // Just outside the precision radius: what the policy made of the move.
    let radius = exec.config.precision_radius + 0.01;
    let mut measured = Vec::new();
    for down in [false, true] {
        exec.config.tool_down_in_free_space = down;
        let (_, tilt) = arrival(&mut exec, &mut arm, approach(), above, radius);
        let (outcome, took, _, _) = run_timed(&mut exec, &mut arm, &HOME, descent());
        assert_eq!(outcome, TaskOutcome::Succeeded);
        measured.push((tilt, took));
    }
    let [(free_tilt, free), (down_tilt, down)] = measured[..] else {
        unreachable!()
    };
    assert!(
        down_tilt < 0.5 * free_tilt,
        "tilt on arrival {down_tilt:.3} rad with the correction, {free_tilt:.3} without"
    );
    assert!(
        down < free,
        "transit and descent {down:.3} s with it, {free:.3} s without"
    );
}

/// Regression: turning the roll joint to a grasp's yaw under the reach policy stalled it
/// (the precision servo took over at 10–13 cm in 207 of 200 experiment trials' first
/// moves, and the approach took 0.2 s longer): the policy sees the roll joint, which it
/// never moved in deployment. It is now shown the roll joint as the move found it, at rest.
#[test]
fn a_roll_turning_to_a_grasp_yaw_does_not_stall_the_reach_policy() {
    let (model, mut exec) = setup();
    for (x, y, turn) in [
        (0.40, 0.25, -0.78),
        (0.50, -0.20, 0.78),
        (0.55, 0.10, -0.4),
        (0.35, 0.40, 0.4),
    ] {
        let mut arm = Arm::new(&model);
        arm.reset(&HOME).unwrap();
        let tool = ToolOrientation {
            yaw: arm_model::tool_yaw(&arm.tcp_pose()) + turn,
            tilt: 0.0,
        };
        let before = exec.servo_fallbacks;
        let mut t = 0.0;
        exec.submit(
            ExecutionPlan {
                task_id: "turned".into(),
                steps: vec![PlannedStep::MoveCart {
                    target: Point3::new(x, y, 0.25),
                    tolerance: 0.005,
                    speed_scale: 1.0,
                    description: "above the block".into(),
                    tool: Some(tool),
                }],
            },
            t,
        );
        let (outcome, _, _) = run(&mut exec, &mut arm, &mut t, 20.0, &[]).expect("ends");
        assert_eq!(outcome, TaskOutcome::Succeeded);
        assert_eq!(
            exec.servo_fallbacks, before,
            "({x}, {y}) turning {turn}: the policy stalled"
        );
        assert!(
            arm.tcp_pose().rotation.angle_to(&tool.rotation()) < exec.config.orientation_tolerance
        );
    }
}

/// Drives `plan` from `q` on the kinematic arm, calling `watch` with the arm and the
/// command after every control period; returns the outcome and the time it ended.
fn run_from(
    exec: &mut SubgoalExecutor,
    arm: &mut Arm,
    q: &[f64; ARM_DOF],
    plan: ExecutionPlan,
    mut watch: impl FnMut(&Arm, f64),
) -> (TaskOutcome, f64) {
    arm.reset(q).unwrap();
    let mut t = 0.0;
    exec.submit(plan, t);
    let mut last = [0.0; ARM_DOF];
    while t < 20.0 {
        exec.on_feedback(feedback(arm, &[], t));
        let tick = exec.tick(t);
        if let Some(v) = tick.velocity {
            last = v;
        }
        if let Some((outcome, _)) = finished(&tick.events) {
            return (outcome, t);
        }
        arm.advance(&last, DT);
        t += DT;
        watch(arm, t);
    }
    panic!("the plan did not end within 20 s");
}

/// Where the arm is after a move to `(x, y, z)` from HOME (tool down, at rest).
fn configuration_at(model: &RobotModel, x: f64, y: f64, z: f64) -> [f64; ARM_DOF] {
    let (_, mut exec) = setup();
    let mut arm = Arm::new(model);
    let plan = ExecutionPlan {
        task_id: "place".into(),
        steps: vec![move_to(x, y, z, 0.003)],
    };
    let (outcome, _) = run_from(&mut exec, &mut arm, &HOME, plan, |_, _| {});
    assert_eq!(outcome, TaskOutcome::Succeeded);
    arm.joint_positions()
}

/// The transits of a pick: from above a block to above a bin across the table, and back.
const TRANSITS: [([f64; 3], [f64; 3]); 3] = [
    ([0.40, -0.25, 0.20], [0.30, 0.35, 0.20]),
    ([0.30, 0.35, 0.20], [0.55, -0.10, 0.20]),
    ([0.50, 0.20, 0.22], [0.35, -0.35, 0.22]),
];

/// Moves from HOME to above blocks.
const APPROACHES: [[f64; 3]; 4] = [
    [0.40, 0.25, 0.20],
    [0.45, -0.30, 0.22],
    [0.30, 0.40, 0.20],
    [0.60, 0.05, 0.25],
];

/// Regression: the tool-down turn used only the speed the policy left free, so on a
/// transit, with the base joint at its limit, the tilt the policy's wrist built up was
/// undone only when the policy slowed near the target — every joint busy turning, the TCP
/// all but still for up to 0.5 s (experiment seed 31, scene 0: 1.25 s for a 0.7 m
/// transit, 0.5 s of it within 10 cm). The turn now shares the speed with the policy.
#[test]
fn a_transit_keeps_the_tool_down_on_the_way_rather_than_righting_it_at_the_end() {
    let (model, mut exec) = setup();
    let mut arm = Arm::new(&model);
    for (from, to) in TRANSITS {
        let q = configuration_at(&model, from[0], from[1], from[2]);
        let target = Point3::from(to);
        let plan = ExecutionPlan {
            task_id: "transit".into(),
            steps: vec![move_to(to[0], to[1], to[2], 0.01)],
        };
        let radius = exec.config.precision_radius;
        let mut worst: f64 = 0.0;
        let (outcome, _) = run_from(&mut exec, &mut arm, &q, plan, |arm, _| {
            if (arm.tcp_position() - target).norm() > radius {
                let tool_z = arm.tcp_pose().rotation * nalgebra::Vector3::z();
                worst = worst.max(tool_z.angle(&-nalgebra::Vector3::z()));
            }
        });
        assert_eq!(outcome, TaskOutcome::Succeeded);
        assert!(
            worst < 0.15,
            "{from:?} -> {to:?}: the tool tilted {worst:.3} rad on the way"
        );
    }
}

/// The reach policy decides where the arm goes; the executor drives it there at the
/// joints' limits: after the acceleration, the fastest joint is at its limit wherever the
/// policy has the arm. As trained, the policy slows down from about 15 cm out: on the
/// approach from HOME to (0.45, -0.30) the arm was at its limits in 11 of 22 periods.
#[test]
fn under_the_policy_the_arm_moves_at_its_joints_velocity_limits() {
    let (model, mut exec) = setup();
    let mut arm = Arm::new(&model);
    let limits = model.arm_limits().map(|l| l.velocity);
    let moves = APPROACHES.into_iter().map(|to| (HOME, to)).chain(
        TRANSITS
            .into_iter()
            .map(|(from, to)| (configuration_at(&model, from[0], from[1], from[2]), to)),
    );
    for (q, to) in moves {
        let target = Point3::from(to);
        let plan = ExecutionPlan {
            task_id: "move".into(),
            steps: vec![move_to(to[0], to[1], to[2], 0.01)],
        };
        // The policy's part of the move only: its trained success radius is the servo's
        // here, and the arm needs 3 cm to slow down for the servo.
        exec.config.precision_radius = 0.05;
        let free = exec.config.precision_radius + 0.03;
        let (mut ticks, mut at_limit) = (0, 0);
        let (outcome, _) = run_from(&mut exec, &mut arm, &q, plan, |arm, t| {
            if t > 0.2 && (arm.tcp_position() - target).norm() > free {
                ticks += 1;
                let fastest = (0..ARM_DOF)
                    .map(|i| arm.joint_velocities()[i].abs() / limits[i])
                    .fold(0.0, f64::max);
                if fastest > 0.95 {
                    at_limit += 1;
                }
            }
        });
        assert_eq!(outcome, TaskOutcome::Succeeded);
        assert!(ticks > 10, "to {to:?}: only {ticks} periods in free space");
        assert!(
            at_limit as f64 >= 0.8 * ticks as f64,
            "to {to:?}: at the limit in {at_limit} of {ticks} periods"
        );
    }
}

/// Regression: the servo's turn to a grasp's orientation used only the speed the descent
/// left, and a vertical descent holds a wrist joint at its limit, so a yaw still to turn
/// waited for the descent's end (+0.3 s on such grasps). The turn about the tool's own axis
/// is the roll joint's alone, which the descent does not use.
#[test]
fn a_grasp_yaw_turns_during_the_descent_not_after_it() {
    let (model, mut exec) = setup();
    let mut arm = Arm::new(&model);
    let above = configuration_at(&model, 0.40, 0.25, 0.27);
    let yaw = arm_model::tool_yaw(&arm.kinematics.tcp_pose(&above));
    let mut took = Vec::new();
    for turn in [0.0, 0.5] {
        let plan = ExecutionPlan {
            task_id: "descend".into(),
            steps: vec![PlannedStep::MoveCart {
                target: Point3::new(0.40, 0.25, 0.02),
                tolerance: 0.005,
                speed_scale: 1.0,
                description: "grasp".into(),
                tool: Some(ToolOrientation {
                    yaw: yaw + turn,
                    tilt: 0.0,
                }),
            }],
        };
        let (outcome, t) = run_from(&mut exec, &mut arm, &above, plan, |_, _| {});
        assert_eq!(outcome, TaskOutcome::Succeeded);
        took.push(t);
    }
    assert!(
        took[1] <= took[0] + 0.05,
        "the descent took {:.3} s with a 0.5 rad yaw to turn, {:.3} s without",
        took[1],
        took[0]
    );
}
