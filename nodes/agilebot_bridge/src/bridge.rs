//! The bridge's logic without DDS or sockets: commands, gripper requests and sidecar
//! messages in; requests to the sidecar, the joint state to publish and reports (for the
//! log and /task_status) out. Time is passed in (seconds, the node's monotonic clock).
//!
//! Motion: `Idle` → a valid non-zero command that passes the readiness gate →
//! `Entering` (enter_trajectory sent) → confirmed → `Streaming` (a 10-sample segment per
//! 10 ms, `lead_segments` ahead) → commands stop: ramp to rest, then exit trajectory
//! control → `Idle`. Any alarm, loss of readiness, feedback older than
//! `feedback_timeout` or loss of the link while moving → `stop` sent → `Faulted`, until
//! the controller is ready again and a new command comes.
//!
//! With a collision guard (`arm_cell::CollisionGuard`, on the cell's fixed solids: the
//! bridge does not perceive, so blocks are not in it) every segment's command is first
//! scaled so that the motion it implies keeps the arm its margin from them.

use arm_cell::{validate_command, CollisionGuard, ErrorThrottle};
use arm_model::{JointLimits, ARM_DOF};

use crate::gripper::GripperModel;
use crate::limits::MotionLimits;
use crate::protocol::{
    ControllerStatus, FromSidecar, ProtocolError, ToSidecar, PROTOCOL_NAME, PROTOCOL_VERSION,
    SAMPLE_PERIOD, SEGMENT_SAMPLES,
};
use crate::readiness::ReadinessRules;
use crate::streaming::{SetpointStreamer, Target};
use crate::units::joints_deg_to_rad;
use crate::watchdog::Deadline;

/// Settings of the node's logic (the node's parameters).
#[derive(Clone, Debug)]
pub struct BridgeConfig {
    pub joint_names: [String; ARM_DOF],
    /// The joints' limits (rad, rad/s), as for sim_node.
    pub joint_limits: [JointLimits; ARM_DOF],
    pub motion: MotionLimits,
    /// No valid command for this long: ramp to rest (s).
    pub command_timeout: f64,
    /// The ramp to rest takes at most this long (s).
    pub ramp_time: f64,
    /// No joint feedback for this long while moving: stop (s).
    pub feedback_timeout: f64,
    /// Segments kept ahead of the controller's interpolator.
    pub lead_segments: usize,
    /// At rest without commands this long: leave trajectory control (s).
    pub exit_idle_time: f64,
    /// Longest wait for enter_trajectory to be confirmed (s).
    pub enter_timeout: f64,
    pub readiness: ReadinessRules,
    /// Speed override sent to the controller on connect (fraction).
    pub speed_override: f64,
    /// get_current_pose (degrees) and the subscription (rad) must agree this well (rad).
    pub unit_check_tolerance: f64,
    /// Ask for servo_on when the link comes up.
    pub servo_on_at_start: bool,
    pub gripper: GripperModel,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
pub enum Severity {
    Info,
    Warning,
    /// A refusal, an alarm or a stop: also goes to /task_status.
    Error,
}

#[derive(Clone, Debug, PartialEq)]
pub struct Report {
    pub severity: Severity,
    pub kind: &'static str,
    pub message: String,
    /// Similar reports not shown since the last one of this kind.
    pub suppressed: u64,
}

#[derive(Clone, Debug, PartialEq)]
enum Link {
    Down,
    AwaitingHello,
    Up { sidecar: String, sdk: String },
}

#[derive(Clone, Debug)]
enum Motion {
    Idle,
    Entering {
        since: f64,
    },
    Streaming {
        streamer: Box<SetpointStreamer>,
        t0: f64,
        sent: u64,
        /// When the setpoints came to rest with no command (for leaving trajectory control).
        rest_since: Option<f64>,
        was_moving: bool,
    },
    Faulted {
        reason: String,
    },
}

/// The joint state to publish.
#[derive(Clone, Debug, PartialEq)]
pub struct JointStateOut {
    pub position: [f64; ARM_DOF],
    pub velocity: [f64; ARM_DOF],
    pub fingers: f64,
}

pub struct Bridge {
    config: BridgeConfig,
    link: Link,
    status: Option<ControllerStatus>,
    feedback: Deadline,
    q: Option<[f64; ARM_DOF]>,
    qdot: [f64; ARM_DOF],
    history: std::collections::VecDeque<(f64, [f64; ARM_DOF])>,
    motion: Motion,
    command: [f64; ARM_DOF],
    command_alive: Deadline,
    outbound: Vec<ToSidecar>,
    reports: Vec<Report>,
    throttle: ErrorThrottle,
    last_time: Option<f64>,
    reported_ready: bool,
    known_alarms: Vec<i64>,
    velocity_valid: bool,
    guard: Option<CollisionGuard>,
    /// Segments whose command the guard scaled down (since start).
    pub guard_interventions: u64,
}

const MOVING: f64 = 1e-6;
/// The span joint velocities are estimated over (s).
const VELOCITY_WINDOW: f64 = 0.02;

impl Bridge {
    pub fn new(config: BridgeConfig) -> Self {
        Bridge {
            feedback: Deadline::new(config.feedback_timeout),
            command_alive: Deadline::new(config.command_timeout),
            config,
            link: Link::Down,
            status: None,
            q: None,
            qdot: [0.0; ARM_DOF],
            history: Default::default(),
            motion: Motion::Idle,
            command: [0.0; ARM_DOF],
            outbound: Vec::new(),
            reports: Vec::new(),
            throttle: ErrorThrottle::new(1.0),
            last_time: None,
            reported_ready: false,
            known_alarms: Vec::new(),
            velocity_valid: false,
            guard: None,
            guard_interventions: 0,
        }
    }

    /// Every segment's command passes the collision guard first (its period should be a
    /// segment, 10 ms).
    pub fn with_guard(mut self, guard: CollisionGuard) -> Self {
        self.guard = Some(guard);
        self
    }

    pub fn config(&self) -> &BridgeConfig {
        &self.config
    }

    fn report(&mut self, severity: Severity, kind: &'static str, message: String, now: f64) {
        if let Some(suppressed) = self.throttle.allow(kind, now) {
            self.reports.push(Report {
                severity,
                kind,
                message,
                suppressed,
            });
        }
    }

    /// A report that must never be throttled away (faults are rare and each matters).
    fn report_always(&mut self, severity: Severity, kind: &'static str, message: String) {
        self.reports.push(Report {
            severity,
            kind,
            message,
            suppressed: 0,
        });
    }

    pub fn link_up(&self) -> bool {
        matches!(self.link, Link::Up { .. })
    }

    pub fn is_streaming(&self) -> bool {
        matches!(self.motion, Motion::Streaming { .. })
    }

    pub fn fault(&self) -> Option<&str> {
        match &self.motion {
            Motion::Faulted { reason } => Some(reason),
            _ => None,
        }
    }

    pub fn status(&self) -> Option<&ControllerStatus> {
        self.status.as_ref()
    }

    // ---- the sidecar link ----

    pub fn on_link_connected(&mut self, now: f64) {
        self.link = Link::AwaitingHello;
        self.report(
            Severity::Info,
            "link",
            "sidecar connected; waiting for its hello".into(),
            now,
        );
    }

    pub fn on_link_closed(&mut self, why: &str, now: f64) {
        let was_up = self.link_up();
        self.link = Link::Down;
        self.status = None;
        self.feedback.clear();
        self.q = None;
        self.history.clear();
        self.velocity_valid = false;
        if self.motion_active() {
            self.fault_now(format!("link to the sidecar lost ({why})"), false);
        } else if was_up {
            self.report_always(
                Severity::Warning,
                "link",
                format!("link to the sidecar lost ({why})"),
            );
        }
        let _ = now;
    }

    /// A frame the link could not decode. Returns whether the link must be closed.
    pub fn on_bad_frame(&mut self, error: &ProtocolError, now: f64) -> bool {
        self.report(
            Severity::Warning,
            "bad_frame",
            format!("refused a frame from the sidecar: {error}"),
            now,
        );
        self.outbound.push(ToSidecar::Error {
            message: error.to_string(),
        });
        !error.recoverable()
    }

    /// A message from the sidecar. Returns whether the link must be closed.
    pub fn on_message(&mut self, msg: FromSidecar, now: f64) -> bool {
        if let FromSidecar::Hello {
            protocol,
            version,
            sidecar,
            sdk,
        } = msg
        {
            return self.on_hello(protocol, version, sidecar, sdk, now);
        }
        if !self.link_up() {
            self.outbound.push(ToSidecar::Error {
                message: "hello first".into(),
            });
            self.report_always(
                Severity::Warning,
                "handshake",
                "the sidecar sent a message before hello: closing the link".into(),
            );
            return true;
        }
        match msg {
            FromSidecar::Hello { .. } => unreachable!(),
            FromSidecar::Status(s) => self.on_status(s, now),
            FromSidecar::Feedback(f) => self.on_feedback(f.time, f.position, now),
            FromSidecar::Reply {
                request,
                ok,
                message,
            } => self.on_reply(&request, ok, &message, now),
            FromSidecar::Gripper { closed } => self.config.gripper.confirmed(closed),
            FromSidecar::Event { level, message } => {
                let severity = if level == "error" {
                    Severity::Error
                } else {
                    Severity::Warning
                };
                self.report(
                    severity,
                    "sidecar_event",
                    format!("sidecar: {message}"),
                    now,
                );
            }
        }
        false
    }

    fn on_hello(
        &mut self,
        protocol: String,
        version: u32,
        sidecar: String,
        sdk: String,
        now: f64,
    ) -> bool {
        if protocol != PROTOCOL_NAME || version != PROTOCOL_VERSION {
            let reason = format!(
                "protocol {protocol} v{version} is not {PROTOCOL_NAME} v{PROTOCOL_VERSION}"
            );
            self.outbound.push(ToSidecar::Reject {
                reason: reason.clone(),
            });
            self.report_always(
                Severity::Error,
                "handshake",
                format!("refused the sidecar: {reason}"),
            );
            return true;
        }
        self.report(
            Severity::Info,
            "hello",
            format!("sidecar {sidecar} up (SDK {sdk}), protocol v{version}"),
            now,
        );
        self.link = Link::Up { sidecar, sdk };
        self.outbound.push(ToSidecar::Welcome {
            version: PROTOCOL_VERSION,
        });
        self.outbound.push(ToSidecar::SpeedOverride {
            fraction: self.config.speed_override,
        });
        if self.config.servo_on_at_start {
            self.outbound.push(ToSidecar::ServoOn);
        }
        false
    }

    fn on_status(&mut self, s: ControllerStatus, now: f64) {
        let first = self.status.is_none();
        if first {
            self.report(
                Severity::Info,
                "controller",
                format!(
                    "controller {} software {}: {}, servo {}, mode {}",
                    s.model, s.controller_version, s.controller, s.servo, s.op_mode
                ),
                now,
            );
        }
        let new_alarms: Vec<String> = s
            .alarms
            .iter()
            .filter(|a| !self.known_alarms.contains(&a.code))
            .map(|a| format!("{} {}", a.code, a.message))
            .collect();
        self.known_alarms = s.alarms.iter().map(|a| a.code).collect();
        self.status = Some(s);
        if !new_alarms.is_empty() && !self.motion_active() {
            self.report_always(
                Severity::Error,
                "alarm",
                format!("controller alarm: {}", new_alarms.join("; ")),
            );
        }
        self.check_faults(now);
    }

    fn on_feedback(&mut self, time: f64, q: [f64; ARM_DOF], now: f64) {
        // Velocity over the last ≥ 20 ms of samples, in the sidecar's timestamps (its
        // clock sees them arrive with less jitter than the node does): smooth enough for
        // a settle check, 10 ms late.
        if self.history.back().is_some_and(|(t, _)| time < *t) {
            self.history.clear();
            self.velocity_valid = false;
        }
        self.history.push_back((time, q));
        while self.history.len() > 2 && time - self.history[1].0 >= VELOCITY_WINDOW {
            self.history.pop_front();
        }
        let (t0, q0) = self.history[0];
        if time - t0 >= VELOCITY_WINDOW * 0.5 {
            self.velocity_valid = true;
            for i in 0..ARM_DOF {
                let v = (q[i] - q0[i]) / (time - t0);
                self.qdot[i] = if v.abs() < 1e-6 { 0.0 } else { v };
            }
        }
        self.q = Some(q);
        self.feedback.feed(now);
    }

    fn on_reply(&mut self, request: &str, ok: bool, message: &str, now: f64) {
        if request == "enter_trajectory" {
            if let Motion::Entering { .. } = self.motion {
                if ok {
                    match self.q {
                        Some(q) if self.feedback.alive(now) => {
                            self.motion = Motion::Streaming {
                                streamer: Box::new(SetpointStreamer::new(
                                    self.config.motion.clone(),
                                    self.config.ramp_time,
                                    q,
                                )),
                                t0: now,
                                sent: 0,
                                rest_since: None,
                                was_moving: false,
                            };
                            self.report(
                                Severity::Info,
                                "trajectory",
                                "trajectory control entered: streaming".into(),
                                now,
                            );
                        }
                        _ => self.fault_now(
                            "trajectory control entered without fresh joint feedback".into(),
                            true,
                        ),
                    }
                } else {
                    self.motion = Motion::Idle;
                    self.report_always(
                        Severity::Error,
                        "refused_start",
                        format!("the controller refused trajectory control: {message}"),
                    );
                }
            }
            return;
        }
        if !ok {
            let kind = match request {
                "segment" => "segment_refused",
                "gripper" => "gripper_refused",
                _ => "request_refused",
            };
            self.report(
                Severity::Error,
                kind,
                format!("the controller refused {request}: {message}"),
                now,
            );
            if request == "segment" && self.is_streaming() {
                self.fault_now(format!("the controller refused a segment: {message}"), true);
            }
        } else if matches!(request, "servo_on" | "servo_reset" | "reset_alarms") {
            self.report(Severity::Info, "request", format!("{request}: done"), now);
        }
    }

    // ---- the graph ----

    /// A JointVelocity as received.
    pub fn on_joint_velocity(&mut self, names: &[String], velocity: &[f64], now: f64) {
        let names_ref: [&str; ARM_DOF] =
            std::array::from_fn(|i| self.config.joint_names[i].as_str());
        let limits: [f64; ARM_DOF] = std::array::from_fn(|i| self.config.joint_limits[i].velocity);
        let cmd = match validate_command(names, velocity, &names_ref, &limits) {
            Ok(c) => c,
            Err(e) => {
                self.report(
                    Severity::Error,
                    e.kind(),
                    format!("refused /joint_velocity_cmd: {e}; it counts as no command"),
                    now,
                );
                return;
            }
        };
        let moving = cmd.velocity.iter().any(|v| v.abs() > MOVING);
        match &self.motion {
            Motion::Streaming { .. } | Motion::Entering { .. } => {
                self.command = cmd.velocity;
                self.command_alive.feed(now);
            }
            Motion::Faulted { reason } => {
                if moving {
                    let reason = reason.clone();
                    self.report(
                        Severity::Error,
                        "refused_after_fault",
                        format!("refused /joint_velocity_cmd: motion is stopped ({reason})"),
                        now,
                    );
                }
            }
            Motion::Idle => {
                if !moving {
                    return;
                }
                let blockers = self.start_blockers(now);
                if !blockers.is_empty() {
                    self.report(
                        Severity::Error,
                        "refused_start",
                        format!("refused to start: {}", blockers.join("; ")),
                        now,
                    );
                    return;
                }
                self.command = cmd.velocity;
                self.command_alive.feed(now);
                self.outbound.push(ToSidecar::EnterTrajectory);
                self.motion = Motion::Entering { since: now };
            }
        }
    }

    /// Everything that keeps the arm from starting now (empty: it may start).
    pub fn start_blockers(&self, now: f64) -> Vec<String> {
        if !self.link_up() {
            return vec!["no sidecar connected".into()];
        }
        let fresh = self.feedback.alive(now);
        let mut why = self.config.readiness.blockers(self.status.as_ref(), fresh);
        if let (Some(q), Some(deg)) = (self.q, self.status.as_ref().and_then(|s| s.joint_deg)) {
            let from_deg = joints_deg_to_rad(&deg);
            if let Some(i) = (0..ARM_DOF)
                .find(|&i| (from_deg[i] - q[i]).abs() > self.config.unit_check_tolerance)
            {
                why.push(format!(
                    "{}: get_current_pose says {:.3}° but the joint subscription {:.4} rad",
                    self.config.joint_names[i], deg[i], q[i]
                ));
            }
        }
        if let Some(q) = self.q {
            if let Some(i) = self.config.motion.contains(&q) {
                why.push(format!(
                    "{} at {:.4} rad is outside its soft-limit margin [{:.4}, {:.4}]",
                    self.config.joint_names[i],
                    q[i],
                    self.config.motion.lower[i],
                    self.config.motion.upper[i]
                ));
            }
        }
        why
    }

    pub fn on_gripper(&mut self, close: bool, now: f64) {
        if !self.link_up() {
            self.report(
                Severity::Error,
                "gripper_refused",
                "refused /gripper_cmd: no sidecar connected".into(),
                now,
            );
            return;
        }
        self.outbound.push(ToSidecar::Gripper { close });
    }

    pub fn request_servo_on(&mut self) {
        if self.link_up() {
            self.outbound.push(ToSidecar::ServoOn);
        }
    }

    /// Clears a latched fault on the controller: servo_reset, then the alarms.
    pub fn request_reset(&mut self) {
        if self.link_up() {
            self.outbound.push(ToSidecar::ServoReset);
            self.outbound.push(ToSidecar::ResetAlarms);
        }
    }

    pub fn set_speed_override(&mut self, fraction: f64) {
        self.config.speed_override = fraction;
        if self.link_up() {
            self.outbound.push(ToSidecar::SpeedOverride { fraction });
        }
    }

    // ---- time ----

    fn motion_active(&self) -> bool {
        matches!(
            self.motion,
            Motion::Entering { .. } | Motion::Streaming { .. }
        )
    }

    fn fault_now(&mut self, reason: String, send_stop: bool) {
        if send_stop && self.link_up() {
            self.outbound.push(ToSidecar::Stop {
                reason: reason.clone(),
            });
        }
        self.report_always(
            Severity::Error,
            "stopped",
            format!("{reason}: motion stopped"),
        );
        self.motion = Motion::Faulted { reason };
        // Recovery needs a status and feedback from after the stop, not what was known
        // before it (the fault may not show in them yet).
        self.status = None;
        self.feedback.clear();
        self.history.clear();
        self.velocity_valid = false;
        self.command = [0.0; ARM_DOF];
        self.command_alive.clear();
        self.reported_ready = false;
    }

    fn check_faults(&mut self, now: f64) {
        if !self.motion_active() {
            return;
        }
        if self.feedback.expired(now) || (self.is_streaming() && !self.feedback.alive(now)) {
            let age = self.feedback.age(now).unwrap_or(f64::INFINITY);
            self.fault_now(
                format!(
                    "no joint feedback from the controller for {:.0} ms",
                    age * 1e3
                ),
                true,
            );
            return;
        }
        let blockers = self.config.readiness.blockers(self.status.as_ref(), true);
        if !blockers.is_empty() {
            self.fault_now(format!("controller: {}", blockers.join("; ")), true);
        }
    }

    /// Advance to `now`: watchdogs, segments, the gripper model.
    pub fn tick(&mut self, now: f64) {
        let dt = self.last_time.map_or(0.0, |t| (now - t).max(0.0));
        self.last_time = Some(now);
        self.config.gripper.advance(dt);
        self.check_faults(now);
        match self.motion {
            Motion::Entering { since } => {
                if now - since > self.config.enter_timeout {
                    let t = self.config.enter_timeout;
                    self.fault_now(
                        format!("enter_trajectory not confirmed within {t:.1} s"),
                        true,
                    );
                }
            }
            Motion::Faulted { .. } => {
                // Ready again (alarm reset, feedback back): new commands may start it.
                if self.link_up() && !self.reported_ready && self.start_blockers(now).is_empty() {
                    self.reported_ready = true;
                    self.motion = Motion::Idle;
                    self.report_always(
                        Severity::Info,
                        "ready",
                        "controller ready again; waiting for a new command".into(),
                    );
                }
            }
            Motion::Idle => {}
            Motion::Streaming { .. } => self.stream(now),
        }
    }

    fn stream(&mut self, now: f64) {
        let alive = self.command_alive.alive(now);
        let command = self.command;
        let lead = self.config.lead_segments as f64 * SEGMENT_SAMPLES as f64 * SAMPLE_PERIOD;
        let exit_idle = self.config.exit_idle_time;
        let timeout = self.config.command_timeout;
        let mut held_soft = [false; ARM_DOF];
        let mut leave = false;
        let mut tripped_moving = false;
        let mut guarded = None;
        let finger = self.config.gripper.position();
        let guard = self.guard.as_ref();
        let Motion::Streaming {
            streamer,
            t0,
            sent,
            rest_since,
            was_moving,
        } = &mut self.motion
        else {
            return;
        };
        let segment_time = SEGMENT_SAMPLES as f64 * SAMPLE_PERIOD;
        // After a stall, do not burst a backlog: restart the clock from here.
        let due = now - *t0 + lead;
        if due - *sent as f64 * segment_time > lead + 5.0 * segment_time {
            *t0 = now - *sent as f64 * segment_time;
        }
        let mut made = 0;
        while (*sent as f64) * segment_time < now - *t0 + lead && made < 8 {
            let target = if alive {
                match guard {
                    Some(g) => {
                        let (safe, verdict) =
                            g.filter(streamer.position(), streamer.velocity(), finger, &command);
                        if verdict.scale < 1.0 {
                            self.guard_interventions += 1;
                            guarded = Some(verdict);
                        }
                        Target::Velocity(safe)
                    }
                    None => Target::Velocity(command),
                }
            } else {
                if streamer.velocity().iter().any(|v| v.abs() > 0.0) && *was_moving {
                    tripped_moving = true;
                    *was_moving = false;
                }
                Target::Rest
            };
            let (segment, held) = streamer.next_segment(target);
            if alive {
                if command.iter().any(|v| v.abs() > MOVING) {
                    *was_moving = true;
                }
                for i in 0..ARM_DOF {
                    // A joint held at (or braking for) its margin while asked to go on.
                    held_soft[i] |= held.soft_limit[i] && command[i].abs() > MOVING;
                }
            }
            self.outbound.push(ToSidecar::Segment(segment));
            *sent += 1;
            made += 1;
        }
        if streamer.at_rest() && !alive {
            let since = *rest_since.get_or_insert(now);
            if now - since >= exit_idle {
                leave = true;
            }
        } else {
            *rest_since = None;
        }
        let q = *streamer.position();
        let lower = streamer.limits().lower;
        let upper = streamer.limits().upper;
        if tripped_moving {
            self.report_always(
                Severity::Error,
                "watchdog",
                format!(
                    "no valid /joint_velocity_cmd for {:.0} ms while moving: ramping to rest",
                    timeout * 1e3
                ),
            );
        }
        if let Some(verdict) = guarded {
            let message = format!("collision guard {verdict}");
            self.report(Severity::Warning, "collision_guard", message, now);
        }
        if let Some(i) = (0..ARM_DOF).find(|&i| held_soft[i]) {
            let name = self.config.joint_names[i].clone();
            self.report(
                Severity::Error,
                "soft_limit",
                format!(
                    "refused motion of {name} past its soft-limit margin: holding at {:.4} rad (margin [{:.4}, {:.4}])",
                    q[i], lower[i], upper[i]
                ),
                now,
            );
        }
        if leave {
            self.outbound.push(ToSidecar::ExitTrajectory);
            self.motion = Motion::Idle;
            self.report(
                Severity::Info,
                "trajectory",
                "at rest without commands: trajectory control left".into(),
                now,
            );
        }
    }

    /// The joint state to publish now; none when the controller's feedback is stale
    /// (publishing old positions would look like a stopped arm that may not be).
    pub fn joint_state(&self, now: f64) -> Option<JointStateOut> {
        // Also none until the velocity estimate spans enough samples again.
        if !self.feedback.alive(now) || !self.velocity_valid {
            return None;
        }
        Some(JointStateOut {
            position: self.q?,
            velocity: self.qdot,
            fingers: self.config.gripper.position(),
        })
    }

    pub fn drain_outbound(&mut self) -> Vec<ToSidecar> {
        std::mem::take(&mut self.outbound)
    }

    pub fn drain_reports(&mut self) -> Vec<Report> {
        std::mem::take(&mut self.reports)
    }
}
