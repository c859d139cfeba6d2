//! Where sub-goal targets and start poses come from: points over the table that the arm
//! reaches with the tool pointing down, each with its elbow-up IK solution. Sub-goals in
//! a pick-and-place start where the previous one ended, so the start poses are drawn from
//! the same set as the targets.

use nalgebra::Point3;
use serde::Deserialize;
use sim_node::{ArmKinematics, IkOptions, JointVector, HOME};

use crate::rng::Rng;

/// An axis-aligned box in the base frame (m).
#[derive(Clone, Copy, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct WorkspaceRegion {
    pub min: [f64; 3],
    pub max: [f64; 3],
}

impl Default for WorkspaceRegion {
    /// The default scene's work area: over the table, in front of the base, from just
    /// above the blocks' grasp height to above the approach height.
    fn default() -> Self {
        WorkspaceRegion {
            min: [0.22, -0.42, 0.02],
            max: [0.65, 0.42, 0.40],
        }
    }
}

impl WorkspaceRegion {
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

    pub fn contains(&self, p: &Point3<f64>) -> bool {
        (0..3).all(|k| p[k] >= self.min[k] && p[k] <= self.max[k])
    }

    fn sample(&self, rng: &mut Rng) -> Point3<f64> {
        Point3::new(
            rng.range(self.min[0], self.max[0]),
            rng.range(self.min[1], self.max[1]),
            rng.range(self.min[2], self.max[2]),
        )
    }
}

/// Reachable points and the joint configurations that reach them.
#[derive(Clone, Debug)]
pub struct ReachablePool {
    pub points: Vec<Point3<f64>>,
    pub configurations: Vec<JointVector>,
}

impl ReachablePool {
    /// Samples `n` points in `region` that IK (tool down, seeded from HOME) reaches; gives
    /// up after 20·n tries, so a region out of reach gives a small or empty pool.
    pub fn sample(
        kinematics: &ArmKinematics,
        region: &WorkspaceRegion,
        n: usize,
        seed: u64,
    ) -> Self {
        let mut rng = Rng::new(seed);
        let options = IkOptions {
            position_tolerance: 1e-4,
            orientation_tolerance: 1e-3,
            max_iterations: 150,
            restarts: 0,
            ..IkOptions::pointing_down()
        };
        let mut pool = ReachablePool {
            points: Vec::with_capacity(n),
            configurations: Vec::with_capacity(n),
        };
        let mut tries = 0;
        while pool.points.len() < n && tries < 20 * n {
            tries += 1;
            let p = region.sample(&mut rng);
            if let Ok(solution) = kinematics.inverse_tcp_position(&p, &HOME, &options) {
                pool.points.push(p);
                pool.configurations.push(solution.q);
            }
        }
        pool
    }

    pub fn len(&self) -> usize {
        self.points.len()
    }

    pub fn is_empty(&self) -> bool {
        self.points.is_empty()
    }
}
