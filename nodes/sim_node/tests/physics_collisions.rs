//! The collision query reports the arm pushed into the table or an obstacle.

mod common;

use arm_cell::{ObjectKind, HOME};
use arm_model::IkOptions;
use nalgebra::Point3;
use sim_node::ArmBackend;

#[test]
fn pushing_the_gripper_into_the_table_is_reported() {
    let k = common::kinematics();
    let mut world = common::default_world();
    world.reset(&HOME).unwrap();
    world.step(&[0.0; 6]);
    assert!(
        world.arm_collisions().is_empty(),
        "{:?}",
        world.arm_collisions()
    );
    assert!(!world.arm_in_collision());
    // A free spot on the table; aim the TCP 3 cm below its surface.
    let goal = k
        .inverse_tcp_position(
            &Point3::new(0.35, 0.20, -0.03),
            &HOME,
            &IkOptions::pointing_down(),
        )
        .unwrap();
    common::move_joints(&mut world, &goal.q, 0.3, 1e-3, 4.0);
    let contacts = world.arm_collisions();
    println!("{contacts:?}");
    assert!(world.arm_in_collision());
    assert!(
        contacts.iter().any(|c| c.kind == ObjectKind::Table
            && c.object_id == "table"
            && c.link.starts_with("gripper")),
        "{contacts:?}"
    );
    // The table stops the gripper: the TCP is held above its target.
    assert!(world.tcp_position().z > -0.02);
}

#[test]
fn pushing_into_an_obstacle_is_reported() {
    let k = common::kinematics();
    let mut world = common::world_with(
        &common::scene("two_blocks_obstacle.yaml"),
        Default::default(),
    );
    world.reset(&HOME).unwrap();
    world.step(&[0.0; 6]);
    assert!(!world.arm_in_collision());
    // The pillar's top is at z = 0.20: aim the TCP into it.
    let goal = k
        .inverse_tcp_position(
            &Point3::new(0.45, 0.0, 0.16),
            &HOME,
            &IkOptions::pointing_down(),
        )
        .unwrap();
    common::move_joints(&mut world, &goal.q, 0.3, 1e-3, 4.0);
    let contacts = world.arm_collisions();
    println!("{contacts:?}");
    assert!(
        contacts
            .iter()
            .any(|c| c.kind == ObjectKind::Obstacle && c.object_id == "pillar"),
        "{contacts:?}"
    );
}
