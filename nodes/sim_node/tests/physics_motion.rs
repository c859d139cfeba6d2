//! Velocity motors track commands; velocity and position limits hold.

mod common;

use arm_cell::{Scene, HOME};
use sim_node::ArmBackend;

#[test]
fn commanded_velocities_are_tracked() {
    let mut world = common::world_with(&Scene::default(), Default::default());
    world.reset(&HOME).unwrap();
    let dt = world.physics_dt();
    let (mut sum_sq, mut count, mut worst) = (0.0, 0usize, 0.0f64);
    // 2 s of smooth, different sinusoids on every joint, within the velocity limits.
    for n in 0..480 {
        let t = n as f64 * dt;
        let cmd: [f64; 6] = std::array::from_fn(|i| {
            0.8 * (2.0 * std::f64::consts::PI * (0.3 + 0.15 * i as f64) * t).sin()
        });
        world.step(&cmd);
        let v = world.joint_velocities();
        for i in 0..6 {
            let e = v[i] - cmd[i];
            sum_sq += e * e;
            count += 1;
            worst = worst.max(e.abs());
        }
    }
    let rms = (sum_sq / count as f64).sqrt();
    println!("velocity tracking over 2 s at 240 Hz: RMS {rms:.2e} rad/s, max {worst:.2e} rad/s");
    assert!(rms < 1e-3, "RMS tracking error {rms:.2e} rad/s");
    assert!(worst < 1e-2, "worst tracking error {worst:.2e} rad/s");
}

#[test]
fn over_limit_commands_are_clamped_to_the_velocity_limits() {
    let mut world = common::world_with(&Scene::default(), Default::default());
    world.reset(&HOME).unwrap();
    let cmd = [5.0, -5.0, 3.0, -3.0, 10.0, f64::NAN];
    let (mut worst, mut worst_transient): (f64, f64) = (0.0, 0.0);
    for n in 0..120 {
        let outcome = world.step(&cmd);
        assert_eq!(outcome.velocity_clamped, 0b111111);
        let v = world.joint_velocities();
        for (i, (v, l)) in v.iter().zip(world.joint_limits()).enumerate() {
            // The command is clamped exactly. While all joints start at full effort the
            // coupling can push a joint slightly past its command (its motor is then at
            // the effort limit); once moving, only the motor's tracking error remains.
            if n < 30 {
                worst_transient = worst_transient.max(v.abs());
                assert!(
                    v.abs() <= l.velocity * 1.02,
                    "step {n}, joint {i}: {v} rad/s"
                );
            } else {
                worst = worst.max(v.abs());
                assert!(
                    v.abs() <= l.velocity + 2e-3,
                    "step {n}, joint {i}: {v} rad/s"
                );
            }
        }
        // The NaN joint is held still once the others' effort-limited start is over.
        if n >= 30 {
            assert!(v[5].abs() < 1e-3, "{v:?}");
        }
    }
    println!("over-limit commands: fastest joint {worst_transient:.4} rad/s while starting, {worst:.5} rad/s after (limit 1)");
    // And the clamped joints do run at the limit.
    assert!((worst - 1.0).abs() < 2e-3, "fastest joint {worst}");
}

#[test]
fn position_limits_hold_under_commands_into_them() {
    let mut world = common::world_with(&Scene::default(), Default::default());
    let limits = *world.joint_limits();
    // Start near joint3's upper and joint2's lower limit and drive into both.
    let mut q = HOME;
    q[1] = limits[1].lower + 0.2;
    q[2] = limits[2].upper - 0.2;
    world.reset(&q).unwrap();
    let cmd = [0.0, -1.0, 1.0, 0.0, 0.0, 0.0];
    let mut limited = 0u8;
    let tol = 2e-3;
    for n in 0..480 {
        limited |= world.step(&cmd).position_limited;
        let q = world.joint_positions();
        assert!(
            q[1] >= limits[1].lower - tol,
            "step {n}: joint2 at {}",
            q[1]
        );
        assert!(
            q[2] <= limits[2].upper + tol,
            "step {n}: joint3 at {}",
            q[2]
        );
    }
    assert_eq!(limited, 0b110);
    let (q, v) = (world.joint_positions(), world.joint_velocities());
    println!(
        "at the limits: joint2 {:.2e} rad past, joint3 {:.2e} rad short",
        limits[1].lower - q[1],
        limits[2].upper - q[2]
    );
    assert!((q[1] - limits[1].lower).abs() < tol && (q[2] - limits[2].upper).abs() < tol);
    assert!(v[1].abs() < 1e-3 && v[2].abs() < 1e-3, "{v:?}");
    // Commanding away from the limit moves off it.
    for _ in 0..24 {
        world.step(&[0.0, 1.0, -1.0, 0.0, 0.0, 0.0]);
    }
    let q = world.joint_positions();
    assert!(q[1] > limits[1].lower + 0.05 && q[2] < limits[2].upper - 0.05);
}

#[test]
fn advance_runs_whole_substeps_for_the_control_period() {
    let mut world = common::world_with(&Scene::default(), Default::default());
    world.reset(&HOME).unwrap();
    world.advance(&[0.5; 6], 1.0 / 60.0);
    assert_eq!(world.steps(), 4);
    assert!((ArmBackend::time(&world) - 1.0 / 60.0).abs() < 1e-9);
    // A period that is not a multiple of the physics step still advances exactly dt.
    world.advance(&[0.5; 6], 0.01);
    assert_eq!(world.steps(), 7);
    assert!((world.time() - (1.0 / 60.0 + 0.01)).abs() < 1e-6);
    // Resets to the start.
    world.reset(&HOME).unwrap();
    assert_eq!((world.steps(), world.time()), (0, 0.0));
    assert!(common::max_abs_diff(&world.joint_positions(), &HOME) < 1e-6);
    assert!(world.joint_velocities().iter().all(|v| *v == 0.0));
}

#[test]
fn reset_outside_the_limits_is_an_error() {
    let mut world = common::world_with(&Scene::default(), Default::default());
    let mut q = HOME;
    q[2] = 3.0;
    assert!(world.reset(&q).is_err());
    q[2] = f64::NAN;
    assert!(world.reset(&q).is_err());
}
