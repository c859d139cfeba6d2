//! The bridge node's parameters (params/agilebot_bridge.yaml) and the [`BridgeConfig`]
//! they make. Every SDK behaviour these rely on: ASSUMPTIONS.md.

use std::path::Path;

use arm_cell::{AssetRoot, CollisionGuard, Scene};
use arm_model::collision::{BodyError, ClearanceMargins};
use arm_model::{JointLimitOverlay, RobotModel, ARM_DOF, BASE_LINK};
use schemars::JsonSchema;
use serde::{Deserialize, Serialize};

use crate::bridge::BridgeConfig;
use crate::gripper::GripperModel;
use crate::limits::{LimitsError, MotionLimits};
use crate::protocol::{SAMPLE_PERIOD, SEGMENT_SAMPLES};
use crate::readiness::ReadinessRules;

/// The real GBT-C5A behind sim_node's topics: velocity commands streamed as 1 ms position
/// setpoints to a sidecar on Agilebot's Python SDK, with velocity and acceleration caps,
/// watchdogs and a readiness gate. Parameters: params/agilebot_bridge.yaml; only the
/// operator's requests (servo_on, reset_alarms) and the speed override change live.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
#[schemars(extend("readOnly" = true))]
pub struct AgilebotBridgeParams {
    /// URDF of the arm (default: the assets' GBT-C5A).
    pub urdf_file: String,
    /// Scene YAML published on /scene (the bridge does not perceive; keep it true to the
    /// cell).
    pub scene_file: String,
    /// Frame of /scene.
    pub frame_id: String,
    /// Unix socket the sidecar connects to.
    pub sidecar_socket: String,
    /// Rate of /joint_states (Hz).
    #[schemars(range(min = 1.0, max = 500.0))]
    pub joint_state_rate: f64,
    /// Rate of /scene (Hz).
    #[schemars(range(min = 0.1, max = 100.0))]
    pub scene_rate: f64,
    /// Setpoint velocity cap, as a fraction of each joint's velocity limit.
    #[schemars(range(min = 0.01, max = 1.0))]
    pub velocity_cap_fraction: f64,
    /// Setpoint acceleration limit of every joint (rad/s^2).
    #[schemars(range(min = 0.01, max = 50.0))]
    pub acceleration_limit: f64,
    /// Setpoints stay this far inside the joint limits (rad).
    #[schemars(range(min = 0.0, max = 0.5))]
    pub soft_limit_margin: f64,
    /// Every segment's command passes the collision guard: scaled so that the motion it
    /// implies (one segment, then braking at acceleration_limit) keeps the links
    /// guard_margin, and the fingers guard_tool_margin, from the scene's table, bins and
    /// obstacles (not its blocks: the bridge does not perceive them).
    pub collision_guard: bool,
    /// The clearance the guard keeps for the arm's links (m).
    #[schemars(range(min = 0.0, max = 0.1))]
    pub guard_margin: f64,
    /// The clearance it keeps for the fingers (m).
    #[schemars(range(min = 0.0, max = 0.1))]
    pub guard_tool_margin: f64,
    /// No valid command for this long: ramp to rest (s).
    #[schemars(range(min = 0.01, max = 1.0))]
    pub command_timeout: f64,
    /// The ramp to rest takes at most this long (s).
    #[schemars(range(min = 0.01, max = 1.0))]
    pub ramp_time: f64,
    /// No joint feedback for this long while moving: stop (s).
    #[schemars(range(min = 0.01, max = 1.0))]
    pub feedback_timeout: f64,
    /// 10 ms segments kept ahead of the controller's interpolator.
    #[schemars(range(min = 1, max = 20))]
    pub lead_segments: u32,
    /// At rest without commands this long: leave trajectory control (s).
    #[schemars(range(min = 0.0, max = 10.0))]
    pub exit_idle_time: f64,
    /// Longest wait for trajectory control to be confirmed (s).
    #[schemars(range(min = 0.1, max = 10.0))]
    pub enter_timeout: f64,
    /// Controller speed override (the SDK's OVC), fraction.
    #[schemars(range(min = 0.01, max = 1.0), extend("readOnly" = false))]
    pub speed_override: f64,
    /// get_current_pose (deg) and the joint subscription (rad) must agree this well (rad).
    #[schemars(range(min = 1e-4, max = 0.5))]
    pub unit_check_tolerance: f64,
    /// Ask the controller for servo_on when the sidecar connects.
    pub servo_on_at_start: bool,
    /// Set true to ask for servo_on now (it reads back false).
    #[schemars(extend("readOnly" = false))]
    pub servo_on: bool,
    /// Set true to ask for servo_reset and an alarm reset now (it reads back false).
    #[schemars(extend("readOnly" = false))]
    pub reset_alarms: bool,
    /// Controller states that count as engaged.
    pub engaged_controller_states: Vec<String>,
    /// Servo states that count as ready.
    pub ready_servo_states: Vec<String>,
    /// Operating modes motion is allowed in (set on the pendant).
    pub allowed_op_modes: Vec<String>,
    /// The gripper on the controller's digital outputs, as /joint_states shows it.
    pub gripper: GripperParams,
    /// Joint limits (rad, rad/s, N·m) per arm joint; the defaults are the URDF's.
    pub joint_limits: JointLimitOverlay,
}

/// The gripper as the bridge reports it (`gripper.*`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct GripperParams {
    /// Finger joint position shown when the gripper is open (m).
    pub open_position: f64,
    /// Finger joint position shown when closed on the expected part (m).
    pub closed_position: f64,
    /// Finger speed shown on /joint_states (m/s).
    #[schemars(range(min = 0.001, max = 10.0))]
    pub speed: f64,
}

impl AgilebotBridgeParams {
    /// The defaults: the assets' URDF and scene, the joint limits of `model` (loaded from
    /// `urdf`), setpoints at 10 % of the velocity limits until the cell is proven.
    pub fn defaults(assets: &AssetRoot, urdf: &Path, model: &RobotModel) -> Self {
        let rules = ReadinessRules::default();
        AgilebotBridgeParams {
            urdf_file: urdf.display().to_string(),
            scene_file: assets.default_scene().display().to_string(),
            frame_id: BASE_LINK.to_string(),
            sidecar_socket: "/tmp/agilebot_bridge.sock".into(),
            joint_state_rate: 100.0,
            scene_rate: 1.0,
            velocity_cap_fraction: 0.1,
            acceleration_limit: 2.0,
            soft_limit_margin: 0.05,
            collision_guard: true,
            guard_margin: 0.005,
            guard_tool_margin: 0.003,
            command_timeout: 0.1,
            ramp_time: 0.1,
            feedback_timeout: 0.2,
            lead_segments: 4,
            exit_idle_time: 0.5,
            enter_timeout: 2.0,
            speed_override: 1.0,
            unit_check_tolerance: 0.01,
            servo_on_at_start: false,
            servo_on: false,
            reset_alarms: false,
            engaged_controller_states: rules.engaged_controller_states,
            ready_servo_states: rules.ready_servo_states,
            allowed_op_modes: rules.allowed_op_modes,
            gripper: GripperParams {
                open_position: 0.04,
                closed_position: 0.019,
                speed: 0.1,
            },
            joint_limits: model.arm_limit_overlay(),
        }
    }

    /// The collision guard these parameters ask for, on `model` in `scene` (None: off).
    pub fn collision_guard(
        &self,
        model: &RobotModel,
        scene: &Scene,
    ) -> Result<Option<CollisionGuard>, BodyError> {
        if !self.collision_guard {
            return Ok(None);
        }
        let margins = ClearanceMargins {
            arm: self.guard_margin,
            tool: self.guard_tool_margin,
        };
        let segment = SEGMENT_SAMPLES as f64 * SAMPLE_PERIOD;
        CollisionGuard::for_model(model, scene, margins, self.acceleration_limit, segment).map(Some)
    }

    /// The bridge's configuration for `model` (its limits already overlaid).
    pub fn bridge_config(&self, model: &RobotModel) -> Result<BridgeConfig, LimitsError> {
        let joint_limits = model.arm_limits();
        let motion = MotionLimits::new(
            &joint_limits,
            self.velocity_cap_fraction,
            [self.acceleration_limit; ARM_DOF],
            self.soft_limit_margin,
        )?;
        Ok(BridgeConfig {
            joint_names: std::array::from_fn(|i| model.arm_joint(i).name.clone()),
            joint_limits,
            motion,
            command_timeout: self.command_timeout,
            ramp_time: self.ramp_time,
            feedback_timeout: self.feedback_timeout,
            lead_segments: self.lead_segments as usize,
            exit_idle_time: self.exit_idle_time,
            enter_timeout: self.enter_timeout,
            readiness: ReadinessRules {
                engaged_controller_states: self.engaged_controller_states.clone(),
                ready_servo_states: self.ready_servo_states.clone(),
                allowed_op_modes: self.allowed_op_modes.clone(),
            },
            speed_override: self.speed_override,
            unit_check_tolerance: self.unit_check_tolerance,
            servo_on_at_start: self.servo_on_at_start,
            gripper: GripperModel::new(
                self.gripper.open_position,
                self.gripper.closed_position,
                self.gripper.speed,
            ),
        })
    }
}
