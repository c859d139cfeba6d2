//! What the policies see and what their actions mean: the paper's 18-value state of a
//! sub-goal (q, q̇, TCP xyz, target xyz) and the layout of the whole task's 44-value
//! observation, the obstacles near each stretch of the arm among it; six normalised joint
//! velocities (and the gripper) out. Training and the
//! executor both build observations here, so a trained policy sees at run time what it
//! saw in training.

use std::ops::RangeInclusive;

use arm_model::collision::NearestPoints;
use arm_model::{JointVector, ARM_DOF};
use nalgebra::Point3;

/// Values in a sub-goal observation.
pub const OBSERVATION_SIZE: usize = 18;
/// Six normalised joint velocities.
pub const ACTION_SIZE: usize = ARM_DOF;

/// The paper's state vector, in its order.
pub fn observation(
    q: &JointVector,
    qdot: &JointVector,
    tcp: &Point3<f64>,
    target: &Point3<f64>,
) -> [f32; OBSERVATION_SIZE] {
    let mut o = [0f32; OBSERVATION_SIZE];
    for i in 0..ARM_DOF {
        o[i] = q[i] as f32;
        o[ARM_DOF + i] = qdot[i] as f32;
    }
    for k in 0..3 {
        o[12 + k] = tcp[k] as f32;
        o[15 + k] = target[k] as f32;
    }
    o
}

/// Normalised actions (clipped to [-1, 1]) to joint velocities (rad/s); a non-finite
/// action component becomes 0.
pub fn joint_velocities(action: &[f32], velocity_limits: &JointVector, scale: f64) -> JointVector {
    std::array::from_fn(|i| {
        let a = action[i] as f64;
        let a = if a.is_finite() {
            a.clamp(-1.0, 1.0)
        } else {
            0.0
        };
        a * velocity_limits[i] * scale
    })
}

/// Values in the whole pick-and-place task's observation (the pure-RL baseline's policy;
/// rl_training builds it).
pub const PICK_PLACE_OBSERVATION_SIZE: usize =
    pick_place_layout::OBSTACLES + OBSTACLE_VALUES * OBSTACLE_GROUPS.len();
/// Six normalised joint velocities and the gripper action.
pub const PICK_PLACE_ACTION_SIZE: usize = ARM_DOF + 1;

/// Offsets of the parts of the whole task's observation.
pub mod pick_place_layout {
    pub const Q: usize = 0;
    pub const QDOT: usize = 6;
    pub const TCP: usize = 12;
    pub const BLOCK: usize = 15;
    pub const BIN: usize = 18;
    /// 1 when the gripper is closed.
    pub const CLOSED: usize = 21;
    /// 1 when it holds the block (the place phase).
    pub const HOLDING: usize = 22;
    /// Goal − controlled point (the TCP in the grasp phase, the block in the place phase).
    pub const GOAL_ERROR: usize = 23;
    /// The tool axis (TCP z) in the base frame.
    pub const TOOL_Z: usize = 26;
    /// The block centre in the TCP frame: how the fingers are placed around it.
    pub const BLOCK_IN_TCP: usize = 29;
    /// Per stretch of [`super::OBSTACLE_GROUPS`], four values of
    /// [`super::obstacle_proximity`].
    pub const OBSTACLES: usize = 32;
}

/// The stretches of the arm whose nearest obstacle the whole-task policy sees, as
/// collision-model anchors: the upper arm and elbow (links 1–3), the wrist (links 4–5),
/// the tool (flange, gripper, fingers and the held block).
pub const OBSTACLE_GROUPS: [RangeInclusive<usize>; 3] = [1..=3, 4..=5, ARM_DOF..=ARM_DOF];
/// Values per stretch in the observation: the scaled direction (3) and the proximity.
const OBSTACLE_VALUES: usize = 4;
/// Obstacles further than this from a stretch are not seen (m).
pub const OBSTACLE_RANGE: f64 = 0.20;

/// What the policy sees of the obstacle nearest each stretch: its proximity
/// p = 1 − d / [`OBSTACLE_RANGE`] (0 out of range, 1 touching), and the direction from the
/// stretch to the obstacle scaled by p, so that only near obstacles weigh.
pub fn obstacle_proximity(
    nearest: &[Option<NearestPoints>; OBSTACLE_GROUPS.len()],
) -> [f32; OBSTACLE_VALUES * OBSTACLE_GROUPS.len()] {
    let mut out = [0f32; OBSTACLE_VALUES * OBSTACLE_GROUPS.len()];
    for (g, near) in nearest.iter().enumerate() {
        let Some(n) = near else { continue };
        let p = (1.0 - n.distance / OBSTACLE_RANGE).clamp(0.0, 1.0);
        let towards = n.on_object - n.on_body;
        let norm = towards.norm();
        let at = OBSTACLE_VALUES * g;
        if norm > 1e-9 {
            for k in 0..3 {
                out[at + k] = (towards[k] / norm * p) as f32;
            }
        }
        out[at + 3] = p as f32;
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_obstacle_weighs_more_the_nearer_it_is_and_points_from_the_arm_to_it() {
        let near = |d: f64| NearestPoints {
            distance: d,
            on_body: Point3::new(0.4, 0.0, 0.2),
            on_object: Point3::new(0.4, d, 0.2),
        };
        let o = obstacle_proximity(&[None, Some(near(0.05)), Some(near(0.0))]);
        // Out of range: nothing.
        assert_eq!(o[..4], [0.0; 4]);
        // 5 cm of a 20 cm range: proximity 0.75, towards +y.
        assert_eq!(o[4..8], [0.0, 0.75, 0.0, 0.75]);
        // Touching: proximity 1, no direction.
        assert_eq!(o[8..], [0.0, 0.0, 0.0, 1.0]);
        // Beyond the range (a horizon set wider): still nothing.
        let o = obstacle_proximity(&[Some(near(0.3)), None, None]);
        assert_eq!(o, [0.0; 12]);
    }
}
