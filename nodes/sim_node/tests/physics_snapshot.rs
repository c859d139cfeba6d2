//! Snapshot and restore bring back exactly the same state, and the steps after a restore
//! are bit-for-bit the steps after the snapshot.

mod common;

use arm_cell::HOME;
use nalgebra::Point3;
use sim_node::{GripperState, SimWorld};

/// Everything observable, as raw numbers so equality is bitwise.
fn state(world: &SimWorld) -> Vec<f64> {
    let mut s = Vec::new();
    s.extend(world.joint_positions());
    s.extend(world.joint_velocities());
    s.extend(world.finger_positions());
    let tcp = world.tcp_pose();
    s.extend(tcp.translation.vector.iter());
    s.extend(tcp.rotation.coords.iter());
    for (_, pose) in world.object_poses() {
        s.extend(pose.translation.vector.iter());
        s.extend(pose.rotation.coords.iter());
    }
    s.push(world.time());
    s
}

fn run(world: &mut SimWorld, steps: usize) -> Vec<Vec<f64>> {
    (0..steps)
        .map(|n| {
            let t = n as f64 / 240.0;
            world.step(&[0.3 * t.sin(), -0.2, 0.25, 0.1 * t.cos(), 0.0, -0.4]);
            if n == 60 {
                // The held block is released mid-run: the weld must come back on restore.
                world.open_gripper();
            }
            state(world)
        })
        .collect()
}

#[test]
fn restore_returns_the_same_state_and_the_same_future() {
    let k = common::kinematics();
    let mut world = common::default_world();
    world.reset(&HOME).unwrap();
    // Hold a block so the snapshot includes a weld, contacts and moving bodies.
    let b = world.object_pose("green_block").unwrap().translation.vector;
    common::move_tcp_line(&mut world, &k, Point3::new(b.x, b.y, 0.15), 0.05);
    common::move_tcp_line(&mut world, &k, Point3::new(b.x, b.y, b.z), 0.02);
    assert!(world.close_gripper().held_object().is_some());
    common::move_tcp_line(&mut world, &k, Point3::new(b.x, b.y, 0.12), 0.05);

    let snapshot = world.snapshot();
    let at_snapshot = state(&world);
    let future = run(&mut world, 240);
    assert_eq!(world.gripper_state(), GripperState::Open);

    world.restore(&snapshot);
    assert_eq!(state(&world), at_snapshot);
    assert_eq!(
        world.gripper_state(),
        GripperState::Closed {
            holding: Some("green_block".into())
        }
    );
    let replay = run(&mut world, 240);
    for (n, (a, b)) in future.iter().zip(&replay).enumerate() {
        assert_eq!(a, b, "step {n} after restore differs");
    }

    // Restoring twice gives the same future again, and the cost is small.
    let reps = 200;
    let start = std::time::Instant::now();
    for _ in 0..reps {
        world.restore(&snapshot);
    }
    let per_restore = start.elapsed().as_secs_f64() / reps as f64;
    println!("restore: {:.1} µs", per_restore * 1e6);
    assert_eq!(run(&mut world, 240), future);
    assert!(
        per_restore < 5e-3,
        "restore took {:.1} µs",
        per_restore * 1e6
    );
}

#[test]
fn reset_puts_every_object_back() {
    let k = common::kinematics();
    let mut world = common::default_world();
    world.reset(&HOME).unwrap();
    let before = world.object_poses();
    let b = world.object_pose("red_block").unwrap().translation.vector;
    common::move_tcp_line(&mut world, &k, Point3::new(b.x, b.y, b.z), 0.03);
    world.close_gripper();
    common::move_tcp_line(&mut world, &k, Point3::new(b.x, b.y, 0.2), 0.05);
    assert!((world.object_pose("red_block").unwrap().translation.z - 0.2).abs() < 0.01);
    world.reset(&HOME).unwrap();
    assert_eq!(world.gripper_state(), GripperState::Open);
    assert_eq!(world.object_poses(), before);
    assert!(common::max_abs_diff(&world.joint_positions(), &HOME) < 1e-6);
}
