//! A scripted grasp that demonstrates the whole task's hardest part to PPO: from wherever a
//! training episode starts, over the block, centred on it, down, and closed. It is
//! joint-space P control towards tool-down IK solutions (the tests' scripted
//! pick-and-place too), with the block's true pose: a demonstrator, not a policy.
//!
//! Why the grasp: every whole-task seed that stalls does so over the block, hovering a few
//! centimetres up and off its centre (the pads allow 1.4–2 cm), because the reward only
//! shows the descent's worth once a grasp is found by chance.

use arm_model::{ArmKinematics, IkOptions, JointVector, ARM_DOF};
use nalgebra::{Point3, Vector3};
use rl_planner::policy::PICK_PLACE_ACTION_SIZE;

use super::environment::{EpisodeOutcome, PickPlaceEnv};
use super::layout::PREGRASP_HEIGHTS;
use super::observation::goal;
use crate::environment::Environment;
use crate::ppo::{DemonstrationConfig, Demonstrations};
use crate::rng::Rng;

/// A normalised action of the arm and the gripper.
pub type PickPlaceAction = [f32; PICK_PLACE_ACTION_SIZE];

/// Gripper actions: open, keep, close.
pub const OPEN: f32 = -1.0;
pub const KEEP: f32 = 0.0;
pub const CLOSE: f32 = 1.0;

/// Normalised joint action per radian of joint error.
const GAIN: f64 = 6.0;
/// The close: the TCP this near the block centre horizontally and vertically (m), well
/// inside the grasp box (±20 mm, ±25 mm).
const CLOSE_WITHIN: [f64; 2] = [0.005, 0.008];
/// A demonstration that has not grasped after this many steps is dropped.
const MAX_STEPS: usize = 300;
/// Episodes tried per demonstration wanted (holding starts and failures are dropped).
const ATTEMPTS: usize = 4;

/// Joint-space P control towards the tool-down IK solution of `target` (seeded at `q`),
/// with the gripper action `gripper`; None when IK finds no solution.
pub fn toward(
    kinematics: &ArmKinematics,
    q: &JointVector,
    target: &Point3<f64>,
    gripper: f32,
) -> Option<PickPlaceAction> {
    let goal = kinematics
        .inverse_tcp_position(target, q, &IkOptions::pointing_down())
        .ok()?
        .q;
    let mut action = [gripper; PICK_PLACE_ACTION_SIZE];
    for i in 0..ARM_DOF {
        action[i] = ((goal[i] - q[i]) * GAIN).clamp(-1.0, 1.0) as f32;
    }
    Some(action)
}

/// The scripted grasp's action in `env`'s state; None once the block is held (the grasp
/// is done) or when IK fails.
pub fn scripted_grasp(env: &PickPlaceEnv) -> Option<PickPlaceAction> {
    let s = env.state();
    if s.holding {
        return None;
    }
    let kinematics = env.backend.kinematics();
    let (p, block) = (s.tcp_position(), s.block);
    let off = (p.x - block.x).hypot(p.y - block.y);
    let hover = block + Vector3::z() * PREGRASP_HEIGHTS[1];
    if s.closed {
        // Closed on nothing: open, back up over the block.
        return toward(kinematics, &s.q, &hover, OPEN);
    }
    if off <= CLOSE_WITHIN[0] && (p.z - block.z).abs() <= CLOSE_WITHIN[1] {
        return toward(kinematics, &s.q, &block, CLOSE);
    }
    // Towards the task's grasp goal (over the block, lower the nearer the TCP is to its
    // centre, so the pads come down over it instead of sweeping across it), keeping the
    // open fingers open: KEEP rather than OPEN, so what a policy learns to do by default
    // also holds a block once grasped (cloned on OPEN, a policy let go of every block it took).
    let (target, _) = goal(env.config(), &s);
    toward(kinematics, &s.q, &target, KEEP)
}

/// Demonstrations of the grasp from `env`'s training starts: each episode runs the scripted
/// grasp with Gaussian noise of `config.noise` on its joint actions and records the clean
/// actions; only episodes that grasp with nothing hit are kept. `env` is reset afterwards.
pub fn demonstrate(
    env: &mut PickPlaceEnv,
    config: &DemonstrationConfig,
    rng: &mut Rng,
) -> Demonstrations {
    let mut shown = Demonstrations::default();
    let (mut observations, mut actions) = (Vec::new(), Vec::new());
    for _ in 0..config.episodes * ATTEMPTS {
        if shown.episodes == config.episodes {
            break;
        }
        Environment::reset(env);
        shown.tried += 1;
        observations.clear();
        actions.clear();
        for _ in 0..MAX_STEPS {
            let Some(action) = scripted_grasp(env) else {
                break;
            };
            observations.extend_from_slice(&env.observation());
            actions.extend_from_slice(&action);
            let mut executed = action;
            for a in &mut executed[..ARM_DOF] {
                *a = (*a as f64 + config.noise * rng.normal()).clamp(-1.0, 1.0) as f32;
            }
            let r = env.step(&executed);
            if r.terminated || r.truncated {
                break;
            }
        }
        if env.grasped() && env.outcome() == EpisodeOutcome::Running {
            shown.push_episode(&observations, &actions);
        }
    }
    Environment::reset(env);
    shown
}
