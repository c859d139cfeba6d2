//! The gripper: a scripted pick-and-place (IK waypoints, joint-space P control, no RL)
//! puts a block in its bin; closing on nothing says so.

mod common;

use arm_cell::HOME;
use nalgebra::Point3;
use sim_node::{GraspOutcome, GripperState};

#[test]
fn scripted_pick_and_place_puts_the_red_block_in_the_red_bin() {
    let k = common::kinematics();
    let mut world = common::default_world();
    world.reset(&HOME).unwrap();
    let block = world
        .object_specs()
        .find(|o| o.id == "red_block")
        .unwrap()
        .clone();
    let bin = world
        .object_specs()
        .find(|o| o.id == "red_bin")
        .unwrap()
        .clone();
    // Let the blocks settle on the table first.
    for _ in 0..60 {
        world.step(&[0.0; 6]);
    }
    let b = world.object_pose("red_block").unwrap().translation.vector;
    let approach = 0.20;

    common::move_tcp_line(&mut world, &k, Point3::new(b.x, b.y, approach), 0.05);
    common::move_tcp_line(&mut world, &k, Point3::new(b.x, b.y, b.z), 0.02);
    assert_eq!(
        world.close_gripper(),
        GraspOutcome::Grasped {
            object_id: "red_block".into()
        }
    );
    // Closing again while holding changes nothing.
    assert_eq!(
        world.close_gripper(),
        GraspOutcome::AlreadyHolding {
            object_id: "red_block".into()
        }
    );
    assert_eq!(
        world.gripper_state(),
        GripperState::Closed {
            holding: Some("red_block".into())
        }
    );

    // Carry: the block must stay with the TCP the whole way.
    let offset = world.tcp_pose().inverse() * world.object_pose("red_block").unwrap();
    let mut worst_slip: f64 = 0.0;
    let [bx, by, _] = bin.position;
    let drop_z = bin.top_z() + 0.05;
    for target in [
        Point3::new(b.x, b.y, approach),
        Point3::new(bx, by, approach),
        Point3::new(bx, by, drop_z),
    ] {
        common::move_tcp_line(&mut world, &k, target, 0.05);
        let now = world.tcp_pose().inverse() * world.object_pose("red_block").unwrap();
        worst_slip = worst_slip.max((now.translation.vector - offset.translation.vector).norm());
    }
    println!(
        "held block moved by at most {:.2e} m relative to the TCP",
        worst_slip
    );
    assert!(
        worst_slip < 2e-3,
        "block slipped {worst_slip} m in the gripper"
    );
    assert!(
        world.arm_collisions().is_empty(),
        "{:?}",
        world.arm_collisions()
    );

    assert_eq!(world.open_gripper().as_deref(), Some("red_block"));
    assert_eq!(world.gripper_state(), GripperState::Open);
    // Let it fall and settle, then leave.
    for _ in 0..240 {
        world.step(&[0.0; 6]);
    }
    common::move_tcp_line(&mut world, &k, Point3::new(bx, by, approach), 0.05);

    let p = world.object_pose("red_block").unwrap().translation.vector;
    let half = bin.half_extents();
    let wall = arm_cell::BIN_WALL_THICKNESS;
    let inner_x = half.x - wall - block.size[0] / 2.0 * 0.9;
    let inner_y = half.y - wall - block.size[1] / 2.0 * 0.9;
    println!("block at {p:?}, bin centre {:?}", bin.position);
    assert!(
        (p.x - bx).abs() < inner_x && (p.y - by).abs() < inner_y,
        "block at {p:?} is not inside the bin"
    );
    let floor_top = bin.position[2] - half.z + wall;
    assert!(
        (p.z - (floor_top + block.size[2] / 2.0)).abs() < 3e-3,
        "block at height {} is not resting on the bin floor ({floor_top})",
        p.z
    );
    // The other blocks did not move.
    for id in ["green_block", "blue_block"] {
        let spec = world.object_specs().find(|o| o.id == id).unwrap().clone();
        let moved = (world.object_pose(id).unwrap().translation.vector
            - nalgebra::Vector3::from(spec.position))
        .norm();
        assert!(moved < 2e-3, "{id} moved {moved} m");
    }
}

#[test]
fn closing_on_nothing_is_reported() {
    let mut world = common::default_world();
    world.reset(&HOME).unwrap();
    assert_eq!(world.close_gripper(), GraspOutcome::Empty);
    assert_eq!(
        world.gripper_state(),
        GripperState::Closed { holding: None }
    );
    // The fingers really close.
    for _ in 0..120 {
        world.step(&[0.0; 6]);
    }
    assert!(
        world.finger_positions().iter().all(|f| *f < 2e-3),
        "{:?}",
        world.finger_positions()
    );
    assert_eq!(world.open_gripper(), None);
    assert_eq!(world.gripper_state(), GripperState::Open);
}

#[test]
fn a_block_beside_the_fingers_is_not_grasped() {
    let k = common::kinematics();
    let mut world = common::default_world();
    world.reset(&HOME).unwrap();
    let b = world.object_pose("red_block").unwrap().translation.vector;
    // 6 cm to the side of the block, at grasp height: not between the fingers.
    common::move_tcp_line(&mut world, &k, Point3::new(b.x - 0.06, b.y, 0.12), 0.05);
    common::move_tcp_line(&mut world, &k, Point3::new(b.x - 0.06, b.y, 0.06), 0.02);
    assert_eq!(world.close_gripper(), GraspOutcome::Empty);
}
