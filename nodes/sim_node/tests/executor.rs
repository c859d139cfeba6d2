//! The executor between the wire and the physics: the watchdog brings the arm to rest,
//! refused commands never reach a motor, and floods of them are logged sparingly.

mod common;

use arm_cell::CommandError;
use arm_model::ARM_DOF;
use sim_node::{ExecutorEvent, GraspOutcome, SimExecutor};

fn executor(timeout: f64) -> SimExecutor {
    let names = std::array::from_fn(|i| format!("joint{}", i + 1));
    SimExecutor::new(common::default_world(), names, timeout)
}

fn names() -> Vec<String> {
    (1..=ARM_DOF).map(|i| format!("joint{i}")).collect()
}

fn max_speed(e: &SimExecutor) -> f64 {
    e.world()
        .joint_velocities()
        .iter()
        .fold(0.0, |m: f64, v| m.max(v.abs()))
}

fn run(e: &mut SimExecutor, seconds: f64) {
    let steps = (seconds / e.world().physics_dt()).round() as usize;
    for _ in 0..steps {
        e.step();
    }
}

#[test]
fn watchdog_brings_the_arm_to_rest_when_commands_stop() {
    let mut e = executor(0.1);
    let cmd = [0.4, -0.3, 0.3, 0.5, -0.5, 0.5];
    // 60 Hz commands for half a second: the arm follows.
    for _ in 0..30 {
        e.on_joint_velocity(&names(), &cmd).unwrap();
        run(&mut e, 1.0 / 60.0);
    }
    let moving = e.world().joint_velocities();
    for i in 0..ARM_DOF {
        assert!(
            (moving[i] - cmd[i]).abs() < 0.02,
            "joint{} at {} rad/s, commanded {}",
            i + 1,
            moving[i],
            cmd[i]
        );
    }
    // Commands stop: still moving within the timeout, at rest soon after it.
    run(&mut e, 0.08);
    assert!(max_speed(&e) > 0.25, "stopped before the watchdog timeout");
    run(&mut e, 0.05);
    assert!(
        max_speed(&e) < 1e-3,
        "still moving {} rad/s after the timeout",
        max_speed(&e)
    );
    let tripped = e
        .drain_events()
        .filter(|ev| matches!(ev, ExecutorEvent::WatchdogTripped { .. }))
        .count();
    assert_eq!(tripped, 1, "the trip is reported once");
    // And stays at rest.
    let q = e.world().joint_positions();
    run(&mut e, 0.5);
    let drift = q
        .iter()
        .zip(e.world().joint_positions())
        .fold(0.0, |m: f64, (a, b)| m.max((a - b).abs()));
    assert!(drift < 1e-5, "drifted {drift} rad at rest");
}

#[test]
fn refused_commands_never_reach_the_motors_and_do_not_feed_the_watchdog() {
    let mut e = executor(0.1);
    let q0 = e.world().joint_positions();
    let bad: Vec<(Vec<String>, Vec<f64>)> = vec![
        (names(), vec![f64::NAN, 0.5, 0.5, 0.5, 0.5, 0.5]),
        (names(), vec![0.5, 0.5, 0.5, 0.5, 0.5, f64::INFINITY]),
        (names()[..5].to_vec(), vec![0.5; 5]),
        (
            vec![
                "elbow".into(),
                "joint2".into(),
                "joint3".into(),
                "joint4".into(),
                "joint5".into(),
                "joint6".into(),
            ],
            vec![0.5; 6],
        ),
        (vec![], vec![0.5; 3]),
    ];
    for _ in 0..60 {
        for (n, v) in &bad {
            assert!(e.on_joint_velocity(n, v).is_err());
        }
        run(&mut e, 1.0 / 60.0);
    }
    assert!(max_speed(&e) < 1e-9, "a refused command moved the arm");
    let moved = q0
        .iter()
        .zip(e.world().joint_positions())
        .fold(0.0, |m: f64, (a, b)| m.max((a - b).abs()));
    assert!(moved < 1e-9);
    // 300 refusals in one second of 5 kinds: one line per kind, the rest counted.
    let refusals: Vec<ExecutorEvent> = e
        .drain_events()
        .filter(|ev| matches!(ev, ExecutorEvent::CommandRefused { .. }))
        .collect();
    assert!(
        refusals.len() <= 10,
        "{} refusal lines for 300 refusals",
        refusals.len()
    );
    assert!(refusals.iter().any(|ev| matches!(
        ev,
        ExecutorEvent::CommandRefused {
            error: CommandError::NonFinite { .. },
            ..
        }
    )));

    // A valid command after a moving one, then garbage: the garbage does not extend it.
    e.on_joint_velocity(&names(), &[0.5, 0.0, 0.0, 0.0, 0.0, 0.0])
        .unwrap();
    run(&mut e, 0.05);
    for _ in 0..10 {
        let _ = e.on_joint_velocity(&names(), &[f64::NAN; 6]);
        run(&mut e, 0.02);
    }
    assert!(max_speed(&e) < 1e-3, "garbage kept the arm moving");
}

#[test]
fn over_limit_commands_are_clamped_and_reported() {
    let mut e = executor(0.1);
    for _ in 0..30 {
        e.on_joint_velocity(&names(), &[5.0, 0.0, 0.0, 0.0, 0.0, -9.0])
            .unwrap();
        run(&mut e, 1.0 / 60.0);
    }
    let v = e.world().joint_velocities();
    let limits = e.world().joint_limits();
    assert!(
        v[0].abs() <= limits[0].velocity * 1.01 && v[0] > 0.9 * limits[0].velocity,
        "{v:?}"
    );
    assert!(v[5].abs() <= limits[5].velocity * 1.01, "{v:?}");
    assert!(e.drain_events().any(
        |ev| matches!(ev, ExecutorEvent::CommandClamped { ref joints, .. } if joints.len() == 2)
    ));
}

#[test]
fn closing_on_nothing_is_reported() {
    let mut e = executor(0.1);
    e.on_gripper(true);
    assert!(e
        .drain_events()
        .any(|ev| ev == ExecutorEvent::Grasp(GraspOutcome::Empty)));
    assert!(e.gripper_state().is_closed());
    e.on_gripper(false);
    assert!(e
        .drain_events()
        .any(|ev| ev == ExecutorEvent::Released { object_id: None }));
}
