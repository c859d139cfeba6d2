//! Where sub-goal targets and start poses come from: points over the table that the arm
//! reaches with the tool pointing down, each with its elbow-up IK solution. Sub-goals in
//! a pick-and-place start where the previous one ended, so the start poses are drawn from
//! the same set as the targets.

use arm_cell::{Workspace, HOME};
use arm_model::{ArmKinematics, IkOptions, JointVector};
use nalgebra::Point3;

use crate::rng::Rng;

/// Where the reach task draws its targets unless configured otherwise: the default
/// scene's work area, over the table in front of the base, from just above the blocks'
/// grasp height to above the approach height.
pub const TRAINING_REGION: Workspace = Workspace {
    min: [0.22, -0.42, 0.02],
    max: [0.65, 0.42, 0.40],
};

/// A uniform point of the box.
fn uniform_point(region: &Workspace, rng: &mut Rng) -> Point3<f64> {
    Point3::new(
        rng.range(region.min[0], region.max[0]),
        rng.range(region.min[1], region.max[1]),
        rng.range(region.min[2], region.max[2]),
    )
}

/// Reachable points and the joint configurations that reach them.
/// The elbow-up configuration (seeded from HOME) that puts the TCP at `p` with the tool
/// pointing down, to the pools' tolerance; none when IK does not get there.
pub fn reach_down(kinematics: &ArmKinematics, p: &Point3<f64>) -> Option<JointVector> {
    let options = IkOptions {
        position_tolerance: 1e-4,
        orientation_tolerance: 1e-3,
        max_iterations: 150,
        restarts: 0,
        ..IkOptions::pointing_down()
    };
    kinematics
        .inverse_tcp_position(p, &HOME, &options)
        .ok()
        .map(|s| s.q)
}

#[derive(Clone, Debug)]
pub struct ReachablePool {
    pub points: Vec<Point3<f64>>,
    pub configurations: Vec<JointVector>,
}

impl ReachablePool {
    /// Samples `n` points in `region` that IK (tool down, seeded from HOME) reaches; gives
    /// up after 20·n tries, so a region out of reach gives a small or empty pool.
    pub fn sample(kinematics: &ArmKinematics, region: &Workspace, n: usize, seed: u64) -> Self {
        let mut rng = Rng::new(seed);
        let mut pool = ReachablePool {
            points: Vec::with_capacity(n),
            configurations: Vec::with_capacity(n),
        };
        let mut tries = 0;
        while pool.points.len() < n && tries < 20 * n {
            tries += 1;
            let p = uniform_point(region, &mut rng);
            if let Some(q) = reach_down(kinematics, &p) {
                pool.points.push(p);
                pool.configurations.push(q);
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
