//! The node around the simulator, without DDS: its parameters, when it publishes what,
//! and the messages it publishes, so that main.rs only wires topics.

use std::path::Path;

use arm_cell::AssetRoot;
use arm_model::{JointLimitOverlay, JointVector, RobotModel, BASE_LINK};
use arm_planner_msgs::convert::{header, joint_state_msg, scene_object_msg};
use arm_planner_msgs::{arm_planner_msgs as apm, builtin_interfaces, sensor_msgs};
use schemars::JsonSchema;
use serde::{Deserialize, Serialize};

use crate::executor::SimExecutor;

/// The GBT-C5A in rapier physics, with the real arm's topics: /joint_velocity_cmd and
/// /gripper_cmd in; /joint_states, /scene, /robot_description and /clock out. Commands
/// are clamped to the joint limits and the arm stops when they stop (watchdog_timeout).
/// Parameters: params/sim_node.yaml; the watchdog and the scene change live (setting
/// `scene_file`, even to the same file, resets the cell to it with the arm at its initial
/// positions; refused while the arm moves or if the file does not load).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
#[schemars(extend("readOnly" = true))]
pub struct SimNodeParams {
    /// URDF of the arm (default: the assets' GBT-C5A).
    pub urdf_file: String,
    /// Scene YAML: table, blocks, bins, obstacles (default: the assets' default scene).
    /// Setting it live resets the cell to that scene.
    #[schemars(extend("readOnly" = false))]
    pub scene_file: String,
    /// Physics time step (s).
    #[schemars(range(min = 1e-4, max = 0.05))]
    pub physics_step: f64,
    /// Pace the physics to the wall clock (false: as fast as possible).
    pub real_time: bool,
    /// Rate of /joint_states and /clock (Hz).
    #[schemars(range(min = 1.0, max = 1000.0))]
    pub joint_state_rate: f64,
    /// Rate of /scene when nothing moves (Hz); it is also sent on grasp and release, and at
    /// joint_state_rate while a block is carried.
    #[schemars(range(min = 0.1, max = 100.0))]
    pub scene_rate: f64,
    /// Stop the arm when no valid command came for this long (s).
    #[schemars(range(min = 0.01, max = 2.0), extend("readOnly" = false))]
    pub watchdog_timeout: f64,
    /// Arm joint positions at start (rad).
    pub initial_positions: JointVector,
    /// Frame of /scene.
    pub frame_id: String,
    /// Joint limits (rad, rad/s, N·m) per arm joint; the defaults are the URDF's, which
    /// public sources disagree with, so they stay parameters.
    pub joint_limits: JointLimitOverlay,
    /// Every command passes the collision guard: scaled so that the motion it implies
    /// (to rest at the acceleration limit) keeps the arm off the table, bins and obstacles.
    pub collision_guard: bool,
    /// The clearance the guard keeps for the arm's links (m); below rl_planner's
    /// `clearance_margin`, so it does not stop what a previewed plan does.
    #[schemars(range(min = 0.0, max = 0.05))]
    pub guard_margin: f64,
    /// The same for the tool: flange, gripper, fingers, held block (m); more than rapier's
    /// 2 mm contact distance, at most rl_planner's `tool_clearance_margin`.
    #[schemars(range(min = 0.0, max = 0.05))]
    pub guard_tool_margin: f64,
}

impl SimNodeParams {
    /// The defaults: the assets' URDF and scene, the joint limits of `model` (loaded from
    /// `urdf`), the physics step that is measured to work.
    pub fn defaults(assets: &AssetRoot, urdf: &Path, model: &RobotModel) -> Self {
        SimNodeParams {
            urdf_file: urdf.display().to_string(),
            scene_file: assets.default_scene().display().to_string(),
            physics_step: crate::PhysicsConfig::default().dt,
            real_time: true,
            joint_state_rate: 100.0,
            scene_rate: 1.0,
            watchdog_timeout: 0.1,
            initial_positions: arm_cell::HOME,
            frame_id: BASE_LINK.to_string(),
            joint_limits: model.arm_limit_overlay(),
            collision_guard: true,
            guard_margin: 0.005,
            guard_tool_margin: 0.003,
        }
    }

    /// Whether these values can replace the running ones: the scene file must load, and
    /// a new scene is refused while the arm moves (`moving`).
    pub fn check(&self, loaded_scene: &str, moving: bool) -> Result<(), String> {
        arm_cell::Scene::from_yaml_file(&self.scene_file)
            .map_err(|e| format!("scene_file: {e}"))?;
        if moving && self.scene_file != loaded_scene {
            return Err(format!(
                "scene_file: the arm is moving; the scene changes only at rest (now {loaded_scene})"
            ));
        }
        Ok(())
    }

    /// The collision guard these parameters ask for, on `model` in `scene`, checking
    /// every physics step of `dt` (None: off).
    pub fn collision_guard(
        &self,
        model: &RobotModel,
        scene: &arm_cell::Scene,
        dt: f64,
    ) -> Result<Option<arm_cell::CollisionGuard>, arm_model::collision::BodyError> {
        if !self.collision_guard {
            return Ok(None);
        }
        let margins = arm_model::collision::ClearanceMargins {
            arm: self.guard_margin,
            tool: self.guard_tool_margin,
        };
        let accel = arm_model::DEFAULT_ACCELERATION_LIMIT;
        arm_cell::CollisionGuard::for_model(model, scene, margins, accel, dt).map(Some)
    }
}

/// What is due at one physics step.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Due {
    /// /joint_states and /clock.
    pub joint_state: bool,
    /// /scene.
    pub scene: bool,
}

/// When sim_node publishes: joint states at their rate; the scene at its rate, at once when
/// the gripper acted, and at the joint-state rate while a block is carried (it moves with
/// the arm). Times are simulated seconds.
#[derive(Clone, Debug)]
pub struct PublishSchedule {
    state_period: f64,
    scene_period: f64,
    next_state: f64,
    next_scene: f64,
    next_carry: f64,
}

impl PublishSchedule {
    pub fn new(joint_state_rate: f64, scene_rate: f64) -> Self {
        PublishSchedule {
            state_period: 1.0 / joint_state_rate,
            scene_period: 1.0 / scene_rate,
            next_state: 0.0,
            next_scene: 0.0,
            next_carry: 0.0,
        }
    }

    /// At simulated time `t`; `gripper_acted` when a gripper command came this step,
    /// `carrying` asked only at the joint-state rate (it clones the held block's id).
    pub fn due(&mut self, t: f64, gripper_acted: bool, carrying: impl FnOnce() -> bool) -> Due {
        const SLACK: f64 = 1e-9;
        let joint_state = t + SLACK >= self.next_state;
        if joint_state {
            self.next_state += self.state_period;
        }
        let mut carried = false;
        if t + SLACK >= self.next_carry {
            self.next_carry = t + self.state_period;
            carried = carrying();
        }
        let periodic = t + SLACK >= self.next_scene;
        if periodic {
            self.next_scene += self.scene_period;
        }
        Due {
            joint_state,
            scene: gripper_acted || periodic || carried,
        }
    }
}

/// /joint_states from the simulated arm: the arm joints, then the fingers.
pub fn joint_state_message(
    exec: &SimExecutor,
    finger_names: &[String],
    stamp: builtin_interfaces::Time,
) -> sensor_msgs::JointState {
    let w = exec.world();
    joint_state_msg(
        header(stamp, ""),
        (
            exec.joint_names(),
            &w.joint_positions(),
            &w.joint_velocities(),
        ),
        (finger_names, &w.finger_positions()),
    )
}

/// /scene with every object where the physics has it now.
pub fn scene_message(
    exec: &SimExecutor,
    frame_id: &str,
    stamp: builtin_interfaces::Time,
) -> apm::Scene {
    let w = exec.world();
    apm::Scene {
        header: header(stamp, frame_id),
        objects: w
            .object_specs()
            .map(|spec| {
                let pose = w.object_pose(&spec.id).unwrap_or_else(|| spec.pose());
                scene_object_msg(spec, &pose)
            })
            .collect(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn joint_states_come_at_their_rate_and_the_scene_when_due_or_when_something_moved() {
        let mut s = PublishSchedule::new(100.0, 1.0);
        let dt = 1.0 / 240.0;
        let (mut states, mut scenes) = (0, 0);
        for k in 0..240 {
            let due = s.due(k as f64 * dt, false, || false);
            states += due.joint_state as u32;
            scenes += due.scene as u32;
        }
        assert_eq!((states, scenes), (100, 1), "one second of physics");
        assert!(s.due(1.0 + dt, true, || false).scene, "a gripper command");
        let carried = (0..24)
            .filter(|k| s.due(1.1 + *k as f64 * dt, false, || true).scene)
            .count();
        // Checked 10 ms after the last check, so every third 240 Hz step: 8 in 24 steps.
        assert_eq!(carried, 8, "a carried block near the joint-state rate");
    }
}
