//! The cell's workspace: the box in the robot base frame that every tool target must lie
//! in. Its lower z is the lowest the tool centre point may go (it keeps the fingers off
//! the table). Both planners check plans against the same box.

use serde::{Deserialize, Serialize};

/// An axis-aligned box in the base frame (m).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
#[serde(deny_unknown_fields)]
pub struct Workspace {
    /// Lower corner (m); its z is the lowest tool-centre-point height.
    pub min: [f64; 3],
    /// Upper corner (m).
    pub max: [f64; 3],
}

impl Workspace {
    /// The GBT-C5A's cell: over the table in front of the base, from just above the table
    /// to well above the approach height.
    pub const CELL: Workspace = Workspace {
        min: [0.15, -0.5, 0.02],
        max: [0.75, 0.5, 0.6],
    };

    /// Why the box is unusable, if it is.
    pub fn problem(&self) -> Option<String> {
        (0..3)
            .find(|&k| {
                !(self.min[k].is_finite() && self.max[k].is_finite() && self.min[k] < self.max[k])
            })
            .map(|k| {
                format!(
                    "workspace axis {k}: min {} must be below max {}",
                    self.min[k], self.max[k]
                )
            })
    }

    pub fn contains(&self, p: &[f64; 3]) -> bool {
        (0..3).all(|k| p[k] >= self.min[k] && p[k] <= self.max[k])
    }

    /// The lowest tool-centre-point height.
    pub fn min_z(&self) -> f64 {
        self.min[2]
    }
}

impl Default for Workspace {
    fn default() -> Self {
        Workspace::CELL
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_box_with_an_empty_or_non_finite_axis_is_a_problem() {
        assert_eq!(Workspace::CELL.problem(), None);
        let flat = Workspace {
            min: [0.0, 0.0, 0.5],
            max: [1.0, 1.0, 0.5],
        };
        assert!(flat.problem().unwrap().contains("axis 2"));
        let nan = Workspace {
            min: [f64::NAN, 0.0, 0.0],
            ..Workspace::CELL
        };
        assert!(nan.problem().unwrap().contains("axis 0"));
        assert!(Workspace::CELL.contains(&[0.4, 0.0, 0.02]));
        assert!(!Workspace::CELL.contains(&[0.4, 0.0, 0.01]));
    }
}
