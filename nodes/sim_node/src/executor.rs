//! The simulated arm as the graph's executor: it takes joint-velocity and gripper commands
//! as they arrive on the wire, refuses what is unsafe, stops the arm when commands stop,
//! and steps the physics. The DDS shell (main.rs) only moves messages in and out.

use arm_cell::{validate_command, CommandError, ErrorThrottle, JointVelocityCommand};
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
}

pub struct SimExecutor {
    world: SimWorld,
    joint_names: [String; ARM_DOF],
    velocity_limits: JointVector,
    command: JointVelocityCommand,
    watchdog: Watchdog,
    throttle: ErrorThrottle,
    events: Vec<ExecutorEvent>,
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
        }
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
        self.world.step(&velocity);
    }

    pub fn time(&self) -> f64 {
        self.world.time()
    }

    pub fn gripper_state(&self) -> GripperState {
        self.world.gripper_state()
    }

    /// Events since the last call.
    pub fn drain_events(&mut self) -> std::vec::Drain<'_, ExecutorEvent> {
        self.events.drain(..)
    }
}
