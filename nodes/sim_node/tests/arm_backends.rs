//! The same controller runs on either backend through `ArmBackend`, and the two agree.

mod common;

use arm_cell::{Scene, HOME};
use arm_model::IkOptions;
use nalgebra::Point3;
use sim_node::{ArmBackend, GraspOutcome, KinematicArmBackend};

/// Reaches a point with the tool down and grasps there; generic over the backend.
fn reach_and_grasp(arm: &mut impl ArmBackend, target: Point3<f64>) -> GraspOutcome {
    let k = common::kinematics();
    arm.reset(&HOME).unwrap();
    common::move_tcp_line(arm, &k, Point3::new(target.x, target.y, 0.15), 0.05);
    common::move_tcp_line(arm, &k, target, 0.02);
    arm.close_gripper()
}

#[test]
fn both_backends_reach_the_same_pose_and_grasp_the_same_block() {
    let scene = common::scene("default.yaml");
    let block = Point3::from(scene.object("blue_block").unwrap().position);
    let mut kinematic = KinematicArmBackend::new(&common::model()).with_scene(&scene);
    let mut physics = common::default_world();
    let a = reach_and_grasp(&mut kinematic, block);
    let b = reach_and_grasp(&mut physics, block);
    assert_eq!(
        a,
        GraspOutcome::Grasped {
            object_id: "blue_block".into()
        }
    );
    assert_eq!(a, b);
    let d = (kinematic.tcp_position() - physics.tcp_position()).norm();
    assert!(d < 1e-3, "TCPs differ by {d} m");
    // Lifting carries the block on both.
    let k = common::kinematics();
    common::move_tcp_line(&mut kinematic, &k, Point3::new(block.x, block.y, 0.2), 0.05);
    assert!((kinematic.block_position("blue_block").unwrap().z - 0.2).abs() < 1e-3);
    assert_eq!(kinematic.open_gripper().as_deref(), Some("blue_block"));
    // Without gravity the released block stays where it was let go; away from it a close
    // is empty.
    common::move_tcp_line(
        &mut kinematic,
        &k,
        Point3::new(block.x - 0.1, block.y, 0.2),
        0.05,
    );
    assert_eq!(kinematic.close_gripper(), GraspOutcome::Empty);
    assert!((kinematic.block_position("blue_block").unwrap().z - 0.2).abs() < 1e-3);
}

#[test]
fn kinematic_backend_tracks_time_limits_and_tcp() {
    let model = common::model();
    let k = common::kinematics();
    let mut arm = KinematicArmBackend::new(&model).with_scene(&Scene::default());
    arm.reset(&HOME).unwrap();
    let out = arm.advance(&[2.0, 0.0, 0.0, 0.0, 0.0, 0.0], 1.0 / 60.0);
    assert!(out.velocity_clamped(0));
    assert!((arm.time() - 1.0 / 60.0).abs() < 1e-12);
    assert_eq!(arm.tcp_pose(), k.tcp_pose(&arm.joint_positions()));
    assert!(arm.joint_velocities()[0] <= 1.0);
    let target = k.tcp_position(&HOME);
    let sol = k
        .inverse_tcp_position(&target, &HOME, &IkOptions::pointing_down())
        .unwrap();
    assert!(common::move_joints(&mut arm, &sol.q, 0.5, 1e-4, 5.0));
}
