//! The scene the arm works in, as a YAML file in assets/scenes/: a table, coloured blocks,
//! bins (open boxes) and static obstacles, all in the robot base frame.
//!
//! ```yaml
//! objects:
//!   - { id: table, kind: table, color: grey, position: [0.35, 0.0, -0.025], size: [1.2, 1.2, 0.05] }
//!   - { id: red_block, kind: block, color: red, position: [0.45, -0.15, 0.02] }
//!   - { id: blue_bin, kind: bin, color: blue, position: [0.30, 0.35, 0.04], size: [0.16, 0.16, 0.08] }
//! ```
//!
//! `position` is the centre of the object's bounding box (m), `size` its full extents (m),
//! `yaw` a rotation about the base z axis (rad). `size` defaults to a 4 cm cube for blocks;
//! the other kinds must give it.

use std::collections::HashSet;
use std::path::{Path, PathBuf};

use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};
use serde::{Deserialize, Serialize};
use thiserror::Error;

use crate::kinematics::JointVector;

/// Edge of the default block, a cube (m).
pub const DEFAULT_BLOCK_SIZE: f64 = 0.04;

/// The home configuration: the tool points straight down, the TCP 0.35 m above the table
/// top at (0.40, 0.0) — above the middle of the default scene's work area and well inside
/// every joint limit. It is on the elbow-up IK branch (upper arm raised past vertical,
/// forearm reaching forward and down): IK seeded from here keeps the elbow high above the
/// table, where the elbow-down branch would drive the upper arm into it.
#[allow(clippy::approx_constant)] // IK's −1.5708 for joint5, not a use of π/2
pub const HOME: JointVector = [-0.3134, 1.8716, -1.9695, 1.6686, -1.5708, -0.2696];

/// The project's scenes folder (assets/scenes), located from this crate's source tree.
pub fn scenes_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../assets/scenes")
}

/// assets/scenes/default.yaml.
pub fn default_scene_path() -> PathBuf {
    scenes_dir().join("default.yaml")
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum ObjectKind {
    /// A dynamic body the gripper can pick.
    Block,
    /// An open box: a floor and four walls, static.
    Bin,
    /// A static box the arm must not touch.
    Obstacle,
    /// The static work surface.
    Table,
}

impl ObjectKind {
    /// The name used in the YAML and in arm_planner_msgs/SceneObject.kind.
    pub fn as_str(&self) -> &'static str {
        match self {
            ObjectKind::Block => "block",
            ObjectKind::Bin => "bin",
            ObjectKind::Obstacle => "obstacle",
            ObjectKind::Table => "table",
        }
    }
}

impl std::fmt::Display for ObjectKind {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.as_str())
    }
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SceneObjectSpec {
    pub id: String,
    pub kind: ObjectKind,
    /// Lower-case English colour name.
    pub color: String,
    /// Centre of the bounding box in the base frame (m).
    pub position: [f64; 3],
    /// Full extents (m); a block without one is a 4 cm cube.
    #[serde(default = "default_size_marker")]
    pub size: [f64; 3],
    /// Rotation about the base z axis (rad).
    #[serde(default)]
    pub yaw: f64,
}

/// Marks "size not given" so validation can fill in blocks and reject the other kinds.
fn default_size_marker() -> [f64; 3] {
    [f64::NEG_INFINITY; 3]
}

impl SceneObjectSpec {
    /// Pose of the bounding box centre in the base frame.
    pub fn pose(&self) -> Isometry3<f64> {
        let [x, y, z] = self.position;
        Isometry3::from_parts(
            Translation3::new(x, y, z),
            UnitQuaternion::from_axis_angle(&Vector3::z_axis(), self.yaw),
        )
    }

    pub fn half_extents(&self) -> Vector3<f64> {
        Vector3::from(self.size) * 0.5
    }

    /// Top face height for an unrotated-in-roll/pitch object (all scene objects are).
    pub fn top_z(&self) -> f64 {
        self.position[2] + 0.5 * self.size[2]
    }
}

#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Scene {
    pub objects: Vec<SceneObjectSpec>,
}

#[derive(Debug, Error)]
pub enum SceneError {
    #[error("{source_name}: cannot read the scene file: {error}")]
    Io {
        source_name: String,
        #[source]
        error: std::io::Error,
    },
    /// Syntax errors, unknown kinds and unknown fields (serde names them and the line).
    #[error("{source_name}: {error}")]
    Parse {
        source_name: String,
        #[source]
        error: serde_yaml::Error,
    },
    #[error("{source_name}: object id `{id}` appears more than once")]
    DuplicateId { source_name: String, id: String },
    #[error("{source_name}: object `{id}`: {problem}")]
    InvalidObject {
        source_name: String,
        id: String,
        problem: String,
    },
}

impl Scene {
    pub fn from_yaml_file(path: impl AsRef<Path>) -> Result<Self, SceneError> {
        let path = path.as_ref();
        let source_name = path.display().to_string();
        let text = std::fs::read_to_string(path).map_err(|error| SceneError::Io {
            source_name: source_name.clone(),
            error,
        })?;
        Self::from_yaml_str(&text, &source_name)
    }

    /// `source_name` names the text in error messages (a file name or a parameter).
    pub fn from_yaml_str(yaml: &str, source_name: &str) -> Result<Self, SceneError> {
        let mut scene: Scene = serde_yaml::from_str(yaml).map_err(|error| SceneError::Parse {
            source_name: source_name.to_owned(),
            error,
        })?;
        scene.validate(source_name)?;
        Ok(scene)
    }

    /// Fills in default block sizes and rejects what the physics could not build.
    fn validate(&mut self, source_name: &str) -> Result<(), SceneError> {
        let mut ids = HashSet::new();
        for object in &mut self.objects {
            let invalid = |problem: String| SceneError::InvalidObject {
                source_name: source_name.to_owned(),
                id: object.id.clone(),
                problem,
            };
            if object.id.trim().is_empty() {
                return Err(invalid("the id is empty".to_owned()));
            }
            if !ids.insert(object.id.clone()) {
                return Err(SceneError::DuplicateId {
                    source_name: source_name.to_owned(),
                    id: object.id.clone(),
                });
            }
            if object.size == default_size_marker() {
                if object.kind == ObjectKind::Block {
                    object.size = [DEFAULT_BLOCK_SIZE; 3];
                } else {
                    return Err(invalid(format!("a {} needs a size", object.kind)));
                }
            }
            if let Some(v) = object
                .position
                .iter()
                .chain([&object.yaw])
                .find(|v| !v.is_finite())
            {
                return Err(invalid(format!("position and yaw must be finite, got {v}")));
            }
            if object.size.iter().any(|s| !(s.is_finite() && *s > 0.0)) {
                return Err(invalid(format!(
                    "size {:?} must be finite and positive",
                    object.size
                )));
            }
            if object.color.is_empty() || object.color.chars().any(|c| c.is_uppercase()) {
                return Err(invalid(format!(
                    "color `{}` must be a lower-case English name",
                    object.color
                )));
            }
        }
        Ok(())
    }

    pub fn object(&self, id: &str) -> Option<&SceneObjectSpec> {
        self.objects.iter().find(|o| o.id == id)
    }

    pub fn objects_of_kind(&self, kind: ObjectKind) -> impl Iterator<Item = &SceneObjectSpec> {
        self.objects.iter().filter(move |o| o.kind == kind)
    }

    pub fn blocks(&self) -> impl Iterator<Item = &SceneObjectSpec> {
        self.objects_of_kind(ObjectKind::Block)
    }

    pub fn bins(&self) -> impl Iterator<Item = &SceneObjectSpec> {
        self.objects_of_kind(ObjectKind::Bin)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn block_size_defaults_to_a_4cm_cube() {
        let s = Scene::from_yaml_str(
            "objects:\n  - { id: b, kind: block, color: red, position: [0.4, 0, 0.02] }\n",
            "t.yaml",
        )
        .unwrap();
        assert_eq!(s.objects[0].size, [0.04; 3]);
        assert_eq!(s.objects[0].yaw, 0.0);
    }

    fn err(yaml: &str) -> String {
        Scene::from_yaml_str(yaml, "bad.yaml")
            .unwrap_err()
            .to_string()
    }

    #[test]
    fn errors_name_the_file_and_the_problem() {
        let e = err("objects:\n  - { id: a, kind: block, color: red, position: [0, 0, 0] }\n  - { id: a, kind: block, color: red, position: [0, 0, 0] }\n");
        assert!(
            e.starts_with("bad.yaml:") && e.contains("`a`") && e.contains("more than once"),
            "{e}"
        );
        let e = err("objects:\n  - { id: a, kind: bin, color: red, position: [0, 0, 0], size: [0.1, 0, 0.1] }\n");
        assert!(e.contains("bad.yaml") && e.contains("positive"), "{e}");
        let e = err("objects:\n  - { id: a, kind: shelf, color: red, position: [0, 0, 0] }\n");
        assert!(e.contains("bad.yaml") && e.contains("shelf"), "{e}");
        let e = err("objects:\n  - { id: a, kind: block, color: red, position: [.nan, 0, 0] }\n");
        assert!(e.contains("finite"), "{e}");
        let e = err("objects:\n  - { id: a, kind: obstacle, color: red, position: [0, 0, 0] }\n");
        assert!(e.contains("needs a size"), "{e}");
        let e = err("objects:\n  - { id: a, kind: block, color: Red, position: [0, 0, 0] }\n");
        assert!(e.contains("lower-case"), "{e}");
        let e = err("objects:\n  - { id: a, kind: block, colour: red, position: [0, 0, 0] }\n");
        assert!(e.contains("colour"), "{e}");
        assert!(matches!(
            Scene::from_yaml_file("/nonexistent/scene.yaml"),
            Err(SceneError::Io { .. })
        ));
    }
}
