//! What the policies see and what their actions mean: the paper's 18-value state of a
//! sub-goal (q, q̇, TCP xyz, target xyz) and the layout of the whole task's 32-value
//! observation; six normalised joint velocities (and the gripper) out. Training and the
//! executor both build observations here, so a trained policy sees at run time what it
//! saw in training.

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
pub const PICK_PLACE_OBSERVATION_SIZE: usize = 32;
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
}
