//! The simulated arm as the graph's executor: it takes joint-velocity and gripper commands
//! as they arrive on the wire, refuses what is unsafe, stops the arm when commands stop,
//! and steps the physics. The DDS shell (main.rs) only moves messages in and out.

use arm_cell::{
    validate_command, CollisionGuard, CommandError, ErrorThrottle, GuardVerdict,
    JointVelocityCommand,
};
use arm_model::collision::AttachedObject;
use arm_model::{JointVector, ARM_DOF};

use crate::arm_backend::{GraspOutcome, GripperState};
use crate::physics::SimWorld;
use crate::watchdog::{Watchdog, WatchdogState};

/// Something the executor wants the operator to know (the shell logs it).
#[derive(Debug, Clone, PartialEq)]
pub enum ExecutorEvent {
    /// A command was refused; `suppressed` similar refusals were not reported since.
    CommandRefused {
        error: CommandError,
        suppressed: u64,
    },
    /// A command asked for more than a joint's velocity limit and was clamped.
    CommandClamped {
        joints: Vec<String>,
        suppressed: u64,
    },
    /// No valid command for longer than the watchdog timeout: the arm is being stopped.
    WatchdogTripped {
        timeout: f64,
    },
    Grasp(GraspOutcome),
    Released {
        object_id: Option<String>,
    },
    /// The collision guard slowed or stopped a command; `suppressed` similar ones since.
    GuardScaled {
        verdict: GuardVerdict,
        suppressed: u64,
    },
}

pub struct SimExecutor {
    world: SimWorld,
    joint_names: [String; ARM_DOF],
    velocity_limits: JointVector,
    command: JointVelocityCommand,
    watchdog: Watchdog,
    throttle: ErrorThrottle,
    events: Vec<ExecutorEvent>,
    guard: Option<CollisionGuard>,
    /// Physics steps whose command the guard scaled down (since start).
    pub guard_interventions: u64,
}

impl SimExecutor {
    pub fn new(world: SimWorld, joint_names: [String; ARM_DOF], watchdog_timeout: f64) -> Self {
        let velocity_limits = std::array::from_fn(|i| world.joint_limits()[i].velocity);
        SimExecutor {
            world,
            joint_names,
            velocity_limits,
            command: JointVelocityCommand::ZERO,
            watchdog: Watchdog::new(watchdog_timeout),
            throttle: ErrorThrottle::new(1.0),
            events: Vec::new(),
            guard: None,
            guard_interventions: 0,
        }
    }

    /// Every command passes the collision guard before it reaches the arm.
    pub fn with_guard(mut self, guard: CollisionGuard) -> Self {
        self.set_guard(guard);
        self
    }

    pub fn set_guard(&mut self, guard: CollisionGuard) {
        self.guard = Some(guard);
        self.update_held();
    }

    pub fn guard(&self) -> Option<&CollisionGuard> {
        self.guard.as_ref()
    }

    /// The guard carries the block the gripper holds, where the gripper holds it.
    fn update_held(&mut self) {
        let Some(guard) = &mut self.guard else {
            return;
        };
        let held = match self.world.gripper_state() {
            GripperState::Closed { holding: Some(id) } => {
                let spec = self.world.object_specs().find(|o| o.id == id).cloned();
                match (spec, self.world.object_pose(&id)) {
                    (Some(spec), Some(pose)) => Some(AttachedObject {
                        name: id,
                        tcp_to_object: self.world.tcp_pose().inverse() * pose,
                        half_extents: spec.half_extents(),
                    }),
                    _ => None,
                }
            }
            _ => None,
        };
        let finger = self
            .world
            .finger_positions()
            .into_iter()
            .fold(0.0, f64::max);
        guard.set_held(held.as_ref(), &self.world.joint_positions(), finger);
    }

    pub fn world(&self) -> &SimWorld {
        &self.world
    }

    pub fn joint_names(&self) -> &[String; ARM_DOF] {
        &self.joint_names
    }

    pub fn set_watchdog_timeout(&mut self, timeout: f64) {
        self.watchdog = Watchdog::new(timeout);
    }

    /// A JointVelocity as received. Valid commands drive the arm until the next one or
    /// until the watchdog trips; refused ones change nothing.
    pub fn on_joint_velocity(
        &mut self,
        names: &[String],
        velocity: &[f64],
    ) -> Result<(), CommandError> {
        let now = self.world.time();
        let names_ref: [&str; ARM_DOF] = std::array::from_fn(|i| self.joint_names[i].as_str());
        match validate_command(names, velocity, &names_ref, &self.velocity_limits) {
            Ok(cmd) => {
                if cmd.any_clamped() {
                    if let Some(suppressed) = self.throttle.allow("clamped", now) {
                        let joints = (0..ARM_DOF)
                            .filter(|&i| cmd.clamped[i])
                            .map(|i| self.joint_names[i].clone())
                            .collect();
                        self.events
                            .push(ExecutorEvent::CommandClamped { joints, suppressed });
                    }
                }
                self.command = cmd;
                self.watchdog.feed(now);
                Ok(())
            }
            Err(error) => {
                if let Some(suppressed) = self.throttle.allow(error.kind(), now) {
                    self.events.push(ExecutorEvent::CommandRefused {
                        error: error.clone(),
                        suppressed,
                    });
                }
                Err(error)
            }
        }
    }

    pub fn on_gripper(&mut self, close: bool) {
        let event = if close {
            ExecutorEvent::Grasp(self.world.close_gripper())
        } else {
            ExecutorEvent::Released {
                object_id: self.world.open_gripper(),
            }
        };
        self.events.push(event);
        self.update_held();
    }

    /// One physics step with the current command, or at rest if the watchdog says so.
    pub fn step(&mut self) {
        let now = self.world.time();
        let velocity = match self.watchdog.check(now) {
            WatchdogState::Fed => self.command.velocity,
            WatchdogState::JustTripped => {
                self.events.push(ExecutorEvent::WatchdogTripped {
                    timeout: self.watchdog.timeout(),
                });
                self.command = JointVelocityCommand::ZERO;
                [0.0; ARM_DOF]
            }
            WatchdogState::Idle | WatchdogState::Tripped => [0.0; ARM_DOF],
        };
        let mut velocity = velocity;
        if let Some(guard) = &mut self.guard {
            // The model moves both fingers together; rapier's are servos that give under
            // the arm's accelerations, so both extremes are checked: the wider for what is
            // outside the pads, the narrower for what is between them.
            let fingers = self.world.finger_positions();
            let wide = fingers.iter().copied().fold(0.0, f64::max);
            let narrow = fingers.iter().copied().fold(wide, f64::min);
            let (q, qdot) = (self.world.joint_positions(), self.world.joint_velocities());
            guard.update(&q, wide);
            if velocity.iter().any(|v| *v != 0.0) {
                let (safe, wide_verdict) = guard.filter(&q, &qdot, wide, &velocity);
                let (safe, narrow_verdict) = guard.filter(&q, &qdot, narrow, &safe);
                let verdict = GuardVerdict {
                    scale: wide_verdict.scale * narrow_verdict.scale,
                    limiting: narrow_verdict.limiting.or(wide_verdict.limiting),
                };
                if verdict.scale < 1.0 {
                    self.guard_interventions += 1;
                    if let Some(suppressed) = self.throttle.allow("guard", now) {
                        self.events.push(ExecutorEvent::GuardScaled {
                            verdict,
                            suppressed,
                        });
                    }
                }
                velocity = safe;
            }
        }
        self.world.step(&velocity);
    }

    pub fn time(&self) -> f64 {
        self.world.time()
    }

    /// Whether a command is driving the arm: a non-zero one within the watchdog timeout.
    pub fn is_commanded(&self) -> bool {
        self.command.velocity.iter().any(|v| *v != 0.0) && self.watchdog.is_fed(self.time())
    }

    pub fn gripper_state(&self) -> GripperState {
        self.world.gripper_state()
    }

    /// Events since the last call.
    pub fn drain_events(&mut self) -> std::vec::Drain<'_, ExecutorEvent> {
        self.events.drain(..)
    }
}
