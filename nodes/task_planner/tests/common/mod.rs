//! The test scene shared by the integration tests: a table, seven blocks (two white ones, an
//! orange one inside bin 1), three numbered bins and a low obstacle.
#![allow(dead_code)]

use arm_cell::{ObjectKind, Scene, SceneObject};

pub const CUBE: [f64; 3] = [0.04; 3];
pub const BIN: [f64; 3] = [0.16, 0.16, 0.08];

pub fn block(id: &str, color: &str, x: f64, y: f64) -> SceneObject {
    SceneObject::new(id, ObjectKind::Block, color, [x, y, 0.02], CUBE)
}

pub fn bin(id: &str, color: &str, x: f64, y: f64) -> SceneObject {
    SceneObject::new(id, ObjectKind::Bin, color, [x, y, 0.04], BIN)
}

pub fn table() -> SceneObject {
    SceneObject::new(
        "table",
        ObjectKind::Table,
        "",
        [0.45, 0.0, -0.025],
        [0.8, 1.2, 0.05],
    )
}

pub fn scene() -> Scene {
    Scene::new(vec![
        table(),
        block("block_red", "red", 0.40, -0.15),
        block("block_green", "green", 0.50, -0.05),
        block("block_blue", "blue", 0.35, 0.05),
        block("block_yellow", "yellow", 0.55, 0.12),
        block("block_white_1", "white", 0.30, -0.30),
        block("block_white_2", "white", 0.32, 0.30),
        block("block_orange", "orange", 0.60, 0.30),
        bin("bin_1", "blue", 0.60, 0.30),
        bin("bin_2", "red", 0.60, -0.30),
        bin("bin_3", "green", 0.68, 0.0),
        SceneObject::new(
            "obstacle_1",
            ObjectKind::Obstacle,
            "gray",
            [0.45, 0.30, 0.05],
            [0.05, 0.05, 0.10],
        ),
    ])
}
