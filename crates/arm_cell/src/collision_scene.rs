//! The scene as solid boxes, once for every user: the simulator builds its colliders from
//! them and the planners and guards their collision model ([`arm_model::collision`]), so
//! what the planners avoid is what the simulator (and the real cell) has.
//!
//! A table, a block and an obstacle are one box each; a bin is an open box, a floor and
//! four walls [`BIN_WALL_THICKNESS`] thick inside its bounding box.

use arm_model::collision::{ArmBody, CollisionChecker, CollisionObject};
use nalgebra::{Isometry3, Translation3, Vector3};

use crate::scene::{ObjectKind, Scene, SceneObject};

/// Wall and floor thickness of every bin (m).
pub const BIN_WALL_THICKNESS: f64 = 0.01;

/// One solid box of an object, in the object's frame (its bounding-box centre, yawed).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SolidBox {
    pub centre: Vector3<f64>,
    pub half_extents: Vector3<f64>,
}

impl SceneObject {
    /// The boxes the object is made of (one, or a bin's floor and four walls).
    pub fn solid_boxes(&self) -> Vec<SolidBox> {
        let h = self.half_extents();
        match self.kind {
            ObjectKind::Block | ObjectKind::Table | ObjectKind::Obstacle => vec![SolidBox {
                centre: Vector3::zeros(),
                half_extents: h,
            }],
            ObjectKind::Bin => {
                let t = BIN_WALL_THICKNESS.min(h.x).min(h.y).min(h.z);
                let ht = t / 2.0;
                let solid = |centre: [f64; 3], half: [f64; 3]| SolidBox {
                    centre: Vector3::from(centre),
                    half_extents: Vector3::from(half),
                };
                vec![
                    solid([0.0, 0.0, -h.z + ht], [h.x, h.y, ht]),
                    solid([h.x - ht, 0.0, 0.0], [ht, h.y, h.z]),
                    solid([-h.x + ht, 0.0, 0.0], [ht, h.y, h.z]),
                    solid([0.0, h.y - ht, 0.0], [h.x - t, ht, h.z]),
                    solid([0.0, -h.y + ht, 0.0], [h.x - t, ht, h.z]),
                ]
            }
        }
    }

    /// Whether a point (base frame) is inside the bin's walls and below its rim, at least
    /// `above_floor` over the floor's top. False for objects that are not bins.
    pub fn bin_holds(&self, p: [f64; 3], above_floor: f64) -> bool {
        if self.kind != ObjectKind::Bin {
            return false;
        }
        let local = self
            .pose()
            .inverse_transform_point(&nalgebra::Point3::from(p));
        let h = self.half_extents();
        local.x.abs() < h.x - BIN_WALL_THICKNESS
            && local.y.abs() < h.y - BIN_WALL_THICKNESS
            && local.z < h.z
            && local.z > -h.z + BIN_WALL_THICKNESS + above_floor
    }
}

/// Every object of the scene as the collision model's boxes, named by the object's id.
pub fn collision_objects(scene: &Scene) -> Vec<CollisionObject> {
    let mut objects = Vec::new();
    for object in &scene.objects {
        let pose = object.pose();
        for solid in object.solid_boxes() {
            objects.push(CollisionObject {
                name: object.id.clone(),
                pose: pose
                    * Isometry3::from_parts(Translation3::from(solid.centre), Default::default()),
                half_extents: solid.half_extents,
            });
        }
    }
    objects
}

/// The arm against `scene`, with the one contact every cell has: the base standing on the
/// table.
pub fn collision_checker(body: ArmBody, scene: &Scene) -> CollisionChecker {
    let mut checker = CollisionChecker::new(body);
    update_collision_checker(&mut checker, scene);
    checker
}

/// Replaces the checker's objects with the scene's (keeping its held object), allowing the
/// base's contact with the table.
pub fn update_collision_checker(checker: &mut CollisionChecker, scene: &Scene) {
    checker.set_objects(&collision_objects(scene));
    let base = checker.body().link_names().first().map(|l| (*l).to_owned());
    for table in scene.objects.iter().filter(|o| o.kind == ObjectKind::Table) {
        if let Some(base) = &base {
            checker
                .allow_contact(Some(base), &table.id)
                .expect("the base link and the table are in the model");
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::poses::HOME;
    use arm_model::RobotModel;

    fn default_scene() -> Scene {
        let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../assets");
        Scene::from_yaml_file(root.join("scenes/default.yaml")).unwrap()
    }

    fn body() -> ArmBody {
        let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../assets");
        ArmBody::new(&RobotModel::from_urdf_file(root.join("urdf/gbt_c5a.urdf")).unwrap()).unwrap()
    }

    #[test]
    fn a_bin_is_a_floor_and_four_walls_inside_its_bounding_box() {
        let scene = default_scene();
        let bin = scene.objects.iter().find(|o| o.id == "blue_bin").unwrap();
        let boxes = bin.solid_boxes();
        assert_eq!(boxes.len(), 5);
        let h = bin.half_extents();
        for b in &boxes {
            for k in 0..3 {
                assert!(
                    b.centre[k].abs() + b.half_extents[k] <= h[k] + 1e-12,
                    "{b:?}"
                );
            }
        }
        // The walls do not overlap one another (the x walls span y, the y walls fit between).
        let volume: f64 = boxes.iter().map(|b| 8.0 * b.half_extents.product()).sum();
        let t = BIN_WALL_THICKNESS;
        let (x, y, z) = (2.0 * h.x, 2.0 * h.y, 2.0 * h.z);
        let expected = x * y * t + 2.0 * t * y * z + 2.0 * (x - 2.0 * t) * t * z;
        assert!((volume - expected).abs() < 1e-12, "{volume} vs {expected}");
        assert!(bin.bin_holds(bin.position, 0.0));
        assert!(!bin.bin_holds(
            [bin.position[0] + h.x, bin.position[1], bin.position[2]],
            0.0
        ));
    }

    #[test]
    fn at_home_the_arm_clears_the_default_scene_and_only_the_base_touches_the_table() {
        let scene = default_scene();
        let checker = collision_checker(body(), &scene);
        let c = checker.clearance(&HOME, 0.04).unwrap();
        assert!(c.distance > 0.05, "{c:?}");
        let mut strict = CollisionChecker::new(body());
        strict.set_objects(&collision_objects(&scene));
        let touching = strict.clearance(&HOME, 0.04).unwrap();
        assert_eq!(
            (
                touching.distance,
                touching.link.as_str(),
                touching.object.as_str()
            ),
            (0.0, "base_link", "table")
        );
    }
}
