//! The planner's view of the scene: what it may grasp (blocks), where it may place (bins, the
//! table) and what it must avoid (obstacles). The node converts `arm_planner_msgs/Scene` into
//! this so that the planning logic stays free of DDS types.

use std::fmt;
use std::str::FromStr;

use serde::{Deserialize, Serialize};
use thiserror::Error;

/// What a scene object is, as in `SceneObject.kind`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ObjectKind {
    Block,
    Bin,
    Obstacle,
    Table,
}

impl ObjectKind {
    pub const ALL: [ObjectKind; 4] = [Self::Block, Self::Bin, Self::Obstacle, Self::Table];

    /// The `SceneObject.kind` string.
    pub fn as_str(self) -> &'static str {
        match self {
            Self::Block => "block",
            Self::Bin => "bin",
            Self::Obstacle => "obstacle",
            Self::Table => "table",
        }
    }
}

impl fmt::Display for ObjectKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.as_str())
    }
}

#[derive(Debug, Clone, PartialEq, Eq, Error)]
#[error("unknown scene object kind {0:?} (expected block, bin, obstacle or table)")]
pub struct UnknownKind(pub String);

impl FromStr for ObjectKind {
    type Err = UnknownKind;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        let t = s.trim().to_ascii_lowercase();
        Self::ALL
            .into_iter()
            .find(|k| k.as_str() == t)
            .ok_or_else(|| UnknownKind(s.to_owned()))
    }
}

/// One object: an axis-aligned box (the planner ignores orientation; blocks and bins on the
/// table are upright and the grasp is top-down).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SceneObjectView {
    pub id: String,
    pub kind: ObjectKind,
    /// Lower-case English colour name; empty when the object has none.
    #[serde(default)]
    pub color: String,
    /// Centre (m, robot base frame).
    pub position: [f64; 3],
    /// Full extents (m).
    pub size: [f64; 3],
}

impl SceneObjectView {
    pub fn new(
        id: impl Into<String>,
        kind: ObjectKind,
        color: impl Into<String>,
        position: [f64; 3],
        size: [f64; 3],
    ) -> Self {
        Self {
            id: id.into(),
            kind,
            color: canonical_color(&color.into()),
            position,
            size,
        }
    }

    pub fn half_size(&self) -> [f64; 3] {
        self.size.map(|s| s / 2.0)
    }

    pub fn top_z(&self) -> f64 {
        self.position[2] + self.size[2] / 2.0
    }

    pub fn bottom_z(&self) -> f64 {
        self.position[2] - self.size[2] / 2.0
    }

    /// Whether the point's (x, y) lies inside the footprint grown by `margin` (negative shrinks).
    pub fn footprint_contains(&self, p: [f64; 3], margin: f64) -> bool {
        (0..2).all(|i| (p[i] - self.position[i]).abs() <= self.size[i] / 2.0 + margin)
    }

    /// "red block", "blue bin", "obstacle": how messages and target descriptions name it.
    pub fn describe(&self) -> String {
        if self.color.is_empty() {
            self.kind.to_string()
        } else {
            format!("{} {}", self.color, self.kind)
        }
    }

    /// The number in the id ("bin_2" → 2), used for "bin 2" / "2号箱".
    pub fn id_number(&self) -> Option<u32> {
        let digits: String = self
            .id
            .chars()
            .rev()
            .take_while(char::is_ascii_digit)
            .collect::<Vec<_>>()
            .into_iter()
            .rev()
            .collect();
        digits.parse().ok()
    }
}

/// Why a scene cannot be planned against.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum SceneError {
    #[error("a scene object has an empty id")]
    EmptyId,
    #[error("two scene objects share the id {0:?}")]
    DuplicateId(String),
    #[error("scene object {0:?} has a non-finite position or size")]
    NonFinite(String),
    #[error("scene object {0:?} has a size that is not positive")]
    NonPositiveSize(String),
}

/// All objects the planner knows about.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct SceneView {
    pub objects: Vec<SceneObjectView>,
}

impl SceneView {
    pub fn new(objects: Vec<SceneObjectView>) -> Self {
        Self { objects }
    }

    /// Rejects scenes the geometry code cannot reason about (a bad perception message must not
    /// turn into a plan).
    pub fn check(&self) -> Result<(), SceneError> {
        let mut seen = std::collections::HashSet::new();
        for o in &self.objects {
            if o.id.trim().is_empty() {
                return Err(SceneError::EmptyId);
            }
            if !seen.insert(o.id.as_str()) {
                return Err(SceneError::DuplicateId(o.id.clone()));
            }
            if o.position.iter().chain(&o.size).any(|v| !v.is_finite()) {
                return Err(SceneError::NonFinite(o.id.clone()));
            }
            if o.size.iter().any(|&s| s <= 0.0) {
                return Err(SceneError::NonPositiveSize(o.id.clone()));
            }
        }
        Ok(())
    }

    pub fn get(&self, id: &str) -> Option<&SceneObjectView> {
        self.objects.iter().find(|o| o.id == id)
    }

    /// Case-insensitive id lookup (instructions are lower-cased before parsing).
    pub fn get_ignore_case(&self, id: &str) -> Option<&SceneObjectView> {
        self.objects.iter().find(|o| o.id.eq_ignore_ascii_case(id))
    }

    pub fn of_kind(&self, kind: ObjectKind) -> impl Iterator<Item = &SceneObjectView> + '_ {
        self.objects.iter().filter(move |o| o.kind == kind)
    }

    pub fn blocks(&self) -> impl Iterator<Item = &SceneObjectView> + '_ {
        self.of_kind(ObjectKind::Block)
    }

    pub fn bins(&self) -> impl Iterator<Item = &SceneObjectView> + '_ {
        self.of_kind(ObjectKind::Bin)
    }

    pub fn obstacles(&self) -> impl Iterator<Item = &SceneObjectView> + '_ {
        self.of_kind(ObjectKind::Obstacle)
    }

    pub fn table(&self) -> Option<&SceneObjectView> {
        self.of_kind(ObjectKind::Table).next()
    }

    /// Height of the table surface when the scene has a table.
    pub fn table_top(&self) -> Option<f64> {
        self.table().map(SceneObjectView::top_z)
    }

    /// Objects of a kind with a colour (canonical names, so "grey" finds "gray").
    pub fn find(&self, kind: ObjectKind, color: &str) -> Vec<&SceneObjectView> {
        let c = canonical_color(color);
        self.of_kind(kind).filter(|o| o.color == c).collect()
    }

    /// Sorted distinct colours of a kind, for "blocks: red, green" in error messages.
    pub fn colors_of(&self, kind: ObjectKind) -> Vec<String> {
        let mut v: Vec<String> = self
            .of_kind(kind)
            .map(|o| o.color.clone())
            .filter(|c| !c.is_empty())
            .collect();
        v.sort();
        v.dedup();
        v
    }

    /// The bin whose footprint holds the point, if any.
    pub fn bin_at(&self, p: [f64; 3]) -> Option<&SceneObjectView> {
        self.bins().find(|b| b.footprint_contains(p, 0.0))
    }
}

/// Lower-case colour names with the usual spelling variants folded together.
pub fn canonical_color(c: &str) -> String {
    let c = c.trim().to_lowercase();
    match c.as_str() {
        "grey" => "gray".to_owned(),
        "violet" => "purple".to_owned(),
        _ => c,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn scene() -> SceneView {
        SceneView::new(vec![
            SceneObjectView::new(
                "block_red",
                ObjectKind::Block,
                "Red",
                [0.4, 0.0, 0.02],
                [0.04; 3],
            ),
            SceneObjectView::new(
                "bin_2",
                ObjectKind::Bin,
                "grey",
                [0.6, 0.3, 0.04],
                [0.16, 0.16, 0.08],
            ),
        ])
    }

    #[test]
    fn lookups_and_colours() {
        let s = scene();
        assert!(s.check().is_ok());
        assert_eq!(s.get("block_red").unwrap().color, "red");
        assert_eq!(s.find(ObjectKind::Bin, "gray").len(), 1);
        assert_eq!(s.find(ObjectKind::Bin, "Grey").len(), 1);
        assert_eq!(s.colors_of(ObjectKind::Block), vec!["red"]);
        assert_eq!(s.get("bin_2").unwrap().id_number(), Some(2));
        assert_eq!(s.get("block_red").unwrap().id_number(), None);
        assert_eq!(s.bin_at([0.65, 0.35, 0.5]).unwrap().id, "bin_2");
        assert!(s.bin_at([0.4, 0.0, 0.0]).is_none());
        assert!((s.get("bin_2").unwrap().top_z() - 0.08).abs() < 1e-12);
        assert_eq!("Bin".parse::<ObjectKind>(), Ok(ObjectKind::Bin));
        assert!("shelf".parse::<ObjectKind>().is_err());
    }

    #[test]
    fn check_rejects_bad_scenes() {
        let mut s = scene();
        s.objects[1].id = "block_red".into();
        assert_eq!(s.check(), Err(SceneError::DuplicateId("block_red".into())));
        let mut s = scene();
        s.objects[0].position[0] = f64::NAN;
        assert!(matches!(s.check(), Err(SceneError::NonFinite(_))));
        let mut s = scene();
        s.objects[0].size[2] = 0.0;
        assert!(matches!(s.check(), Err(SceneError::NonPositiveSize(_))));
    }
}
