//! What the network sees of the paper's 18-value state. The state itself always; the
//! target relative to the TCP (a subtraction the first layer would otherwise have to
//! learn); and, for the kinematic features, the direction Jᵀ·e in joint space that
//! reduces the position error e fastest — a model-based feature computed from the same
//! 18 values with the arm's Jacobian.

use arm_model::{ArmKinematics, RobotModel, ARM_DOF};
use serde::{Deserialize, Serialize};

use crate::policy::observation::{
    pick_place_layout as layout, OBSERVATION_SIZE, PICK_PLACE_OBSERVATION_SIZE,
};

/// Errors (m) at which the saturated pick-and-place features reach ±1.
pub const PRECISION_SCALE: f64 = 0.03;

#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Deserialize, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum InputFeatures {
    /// The 18 state values only (the paper's input).
    State,
    /// The state and target − TCP.
    #[default]
    RelativeTarget,
    /// The state, target − TCP, and Jᵀ·(target − TCP).
    Kinematic,
    /// The whole pick-and-place task's observation
    /// (rl_training's `pick_place::observation`) and Jᵀ·(goal error): the joint direction that
    /// moves the controlled point (TCP, or the held block) towards the phase's goal; then
    /// the goal error, Jᵀ of it and the block's offset across the fingers, each saturated
    /// at [`PRECISION_SCALE`], so that the last centimetres of a grasp are as visible to
    /// the network as the first decimetres.
    PickPlace,
}

impl InputFeatures {
    pub fn size(self) -> usize {
        match self {
            InputFeatures::State => OBSERVATION_SIZE,
            InputFeatures::RelativeTarget => OBSERVATION_SIZE + 3,
            InputFeatures::Kinematic => OBSERVATION_SIZE + 3 + ARM_DOF,
            InputFeatures::PickPlace => PICK_PLACE_OBSERVATION_SIZE + 2 * ARM_DOF + 3 + 2,
        }
    }

    /// Values in one observation row of the task these features are for.
    pub fn observation_size(self) -> usize {
        match self {
            InputFeatures::PickPlace => PICK_PLACE_OBSERVATION_SIZE,
            _ => OBSERVATION_SIZE,
        }
    }
}

/// Computes the network input from observations.
#[derive(Clone, Debug)]
pub struct FeatureMap {
    pub kind: InputFeatures,
    kinematics: ArmKinematics,
}

impl FeatureMap {
    pub fn new(kind: InputFeatures, model: &RobotModel) -> Self {
        FeatureMap {
            kind,
            kinematics: ArmKinematics::new(model),
        }
    }

    pub fn size(&self) -> usize {
        self.kind.size()
    }

    /// Rows of 18 observations in, rows of [`Self::size`] features out.
    pub fn compute(&self, obs: &[f32]) -> Vec<f32> {
        if self.kind == InputFeatures::PickPlace {
            return self.compute_pick_place(obs);
        }
        let mut out = Vec::with_capacity(obs.len() / OBSERVATION_SIZE * self.size());
        for row in obs.chunks_exact(OBSERVATION_SIZE) {
            out.extend_from_slice(row);
            if self.kind == InputFeatures::State {
                continue;
            }
            let e: [f64; 3] = std::array::from_fn(|k| (row[15 + k] - row[12 + k]) as f64);
            out.extend(e.iter().map(|&v| v as f32));
            if self.kind == InputFeatures::Kinematic {
                let q: [f64; ARM_DOF] = std::array::from_fn(|i| row[i] as f64);
                let j = self.kinematics.tcp_jacobian(&q);
                for i in 0..ARM_DOF {
                    out.push((0..3).map(|k| j[(k, i)] * e[k]).sum::<f64>() as f32);
                }
            }
        }
        out
    }

    fn compute_pick_place(&self, obs: &[f32]) -> Vec<f32> {
        let width = PICK_PLACE_OBSERVATION_SIZE;
        let mut out = Vec::with_capacity(obs.len() / width * self.size());
        for row in obs.chunks_exact(width) {
            out.extend_from_slice(row);
            let q: [f64; ARM_DOF] = std::array::from_fn(|i| row[layout::Q + i] as f64);
            let e: [f64; 3] = std::array::from_fn(|k| row[layout::GOAL_ERROR + k] as f64);
            let norm = e.iter().map(|v| v * v).sum::<f64>().sqrt();
            let gain = 1.0 / norm.max(PRECISION_SCALE);
            let fine: [f64; 3] = e.map(|v| v * gain);
            let j = self.kinematics.tcp_jacobian(&q);
            for error in [e, fine] {
                for i in 0..ARM_DOF {
                    out.push((0..3).map(|k| j[(k, i)] * error[k]).sum::<f64>() as f32);
                }
            }
            out.extend(fine.iter().map(|&v| v as f32));
            for k in 0..2 {
                let local = row[layout::BLOCK_IN_TCP + k] as f64;
                out.push((local / PRECISION_SCALE).clamp(-1.0, 1.0) as f32);
            }
        }
        out
    }
}
