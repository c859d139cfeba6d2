//! The shipped scene files load, and the arm reaches every block and bin from above with
//! the tool pointing down, starting from HOME.

mod common;

use arm_cell::{ObjectKind, Scene, HOME};
use arm_model::IkOptions;
use nalgebra::{Point3, Vector3};

#[test]
fn home_points_the_tool_down_above_the_table_inside_the_limits() {
    let k = common::kinematics();
    let pose = k.tcp_pose(&HOME);
    let tool_z = pose.rotation * Vector3::z();
    assert!(tool_z.z < -0.9999, "tool z at HOME: {tool_z:?}");
    assert!(
        pose.translation.z > 0.3,
        "TCP height at HOME: {}",
        pose.translation.z
    );
    for (i, (q, l)) in HOME.iter().zip(k.limits()).enumerate() {
        // Well inside: at least 0.3 rad from either limit.
        assert!(
            q - l.lower > 0.3 && l.upper - q > 0.3,
            "joint {i}: {q} vs {l:?}"
        );
    }
}

#[test]
fn every_scene_file_loads_and_its_blocks_and_bins_are_reachable_from_above() {
    let k = common::kinematics();
    let mut files: Vec<_> = std::fs::read_dir(arm_cell::AssetRoot::locate().unwrap().scenes_dir())
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "yaml"))
        .collect();
    files.sort();
    assert!(files.len() >= 3, "{files:?}");
    for file in &files {
        let scene = Scene::from_yaml_file(file).unwrap();
        assert_eq!(
            scene.objects_of_kind(ObjectKind::Table).count(),
            1,
            "{}",
            file.display()
        );
        for object in scene.blocks().chain(scene.bins()) {
            let [x, y, _] = object.position;
            // Grasp height for blocks, drop height for bins, and the approach above both.
            let low = match object.kind {
                ObjectKind::Block => object.position[2],
                _ => object.top_z() + 0.04,
            };
            for z in [low, 0.25] {
                let target = Point3::new(x, y, z);
                let sol = k
                    .inverse_tcp_position(&target, &HOME, &IkOptions::pointing_down())
                    .unwrap_or_else(|e| {
                        panic!("{}: {} at {target:?}: {e}", file.display(), object.id)
                    });
                assert!(sol.position_error < 1e-4);
            }
        }
    }
}

#[test]
fn default_scene_has_a_bin_for_every_block_colour() {
    let scene = common::scene("default.yaml");
    assert!(scene.blocks().count() >= 3);
    for block in scene.blocks() {
        assert_eq!(block.size, [0.04; 3], "{}", block.id);
        assert!(
            scene.bins().any(|b| b.color == block.color),
            "no bin for {}",
            block.id
        );
        // Blocks rest on the table top (z = 0).
        assert!((block.position[2] - block.size[2] / 2.0).abs() < 1e-9);
    }
}
