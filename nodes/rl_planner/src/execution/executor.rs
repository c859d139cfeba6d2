//! The sub-goal executor as a state machine driven by joint feedback and a clock.

use arm_cell::HOME;
use arm_model::{ArmKinematics, JointVector, RobotModel, ARM_DOF};
use nalgebra::Point3;
use serde::Deserialize;

use super::joint_move::JointMove;
use super::plan::{ExecutionPlan, PlannedStep};
use super::precision::{scale_to_limits, PrecisionServo};
use crate::policy::{observation, ActorCritic};

#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ExecutionConfig {
    /// Inside this distance of a move_cart target the precision servo takes over from
    /// the policy (m); 0 leaves the whole move to the policy.
    pub precision_radius: f64,
    pub precision: PrecisionServo,
    /// A policy that gets no closer than `stall_progress` (m) for `stall_timeout` (s) hands
    /// the rest of the move to the precision servo (a learned policy can have dead spots;
    /// the arm must still get there).
    pub stall_timeout: f64,
    pub stall_progress: f64,
    /// A move_cart whose target is within this horizontal distance of the TCP when it
    /// starts is a vertical move and runs in the precision mode throughout (m); 0 turns
    /// this off.
    pub vertical_move_radius: f64,
    /// A move_cart ends when the TCP is within tolerance and no joint moves faster than this (rad/s).
    pub settle_speed: f64,
    /// ... and, when it has a planned tool orientation, the tool is within this of it (rad).
    pub orientation_tolerance: f64,
    /// A move_cart followed by another move_cart ends as soon as the TCP is within
    /// tolerance, without coming to rest there.
    pub blend_waypoints: bool,
    /// Under the reach policy, the precision servo turns the tool towards straight down
    /// without moving the TCP, so the vertical move that follows starts with it down.
    pub tool_down_in_free_space: bool,
    /// Largest change of a commanded joint velocity per second (rad/s²): the training
    /// model's limit; 0 turns it off.
    pub acceleration_limit: f64,
    /// Longest a move_cart or move_home may take (s).
    pub move_timeout: f64,
    /// Joint feedback older than this stops the motion and fails the task (s).
    pub feedback_timeout: f64,
    /// A task that arrives before the first joint state ever waits this long for it, then
    /// fails (s): a node just started may still be matching the arm's publisher (under DDS
    /// Security a handshake of its own), and nothing moves meanwhile.
    pub first_feedback_timeout: f64,
    /// Longest a gripper step may take (s).
    pub gripper_timeout: f64,
    /// A gripper step ends when the fingers moved less than this for `gripper_settle` s (m).
    pub finger_still: f64,
    pub gripper_settle: f64,
    /// A closed gripper whose fingers are nearer than this to closed holds nothing (m).
    pub empty_grasp_gap: f64,
    /// Largest change of the joint acceleration per second on joint-space moves
    /// (rad/s³); their acceleration is `acceleration_limit`.
    pub jerk_limit: f64,
    /// move_home follows a time-optimal joint trajectory to HOME: the position correction
    /// gain while tracking it (1/s), and the end tolerance (rad).
    pub home_gain: f64,
    pub home_tolerance: f64,
}

impl Default for ExecutionConfig {
    fn default() -> Self {
        ExecutionConfig {
            precision_radius: 0.10,
            precision: PrecisionServo::default(),
            stall_timeout: 0.5,
            stall_progress: 0.005,
            vertical_move_radius: 0.05,
            settle_speed: 0.05,
            orientation_tolerance: 0.02,
            blend_waypoints: true,
            tool_down_in_free_space: true,
            acceleration_limit: arm_model::DEFAULT_ACCELERATION_LIMIT,
            move_timeout: 10.0,
            feedback_timeout: 0.2,
            first_feedback_timeout: 3.0,
            gripper_timeout: 3.0,
            finger_still: 2e-4,
            gripper_settle: 0.15,
            empty_grasp_gap: 0.003,
            // The acceleration may swing fully in one control period at 60 Hz.
            jerk_limit: arm_model::DEFAULT_ACCELERATION_LIMIT * 60.0,
            home_gain: 5.0,
            home_tolerance: 0.01,
        }
    }
}

/// One /joint_states sample, arm joints in model order.
#[derive(Clone, Debug, PartialEq)]
pub struct JointFeedback {
    pub q: JointVector,
    pub qdot: JointVector,
    /// Finger positions (m), empty when the executor reports none.
    pub fingers: Vec<f64>,
    /// When it arrived (s, the executor's clock).
    pub time: f64,
}

#[derive(Clone, Debug, PartialEq)]
pub enum TaskOutcome {
    Succeeded,
    Failed(String),
    Cancelled(String),
}

/// What the node turns into /task_status.
#[derive(Clone, Debug, PartialEq)]
pub enum StatusEvent {
    Executing {
        task_id: String,
        index: usize,
        total: usize,
        message: String,
        path_length: f64,
        elapsed: f64,
        /// The TCP in base_link (none before the first joint state).
        tool: Option<Point3<f64>>,
    },
    Finished {
        task_id: String,
        outcome: TaskOutcome,
        index: usize,
        total: usize,
        path_length: f64,
        elapsed: f64,
        tool: Option<Point3<f64>>,
    },
}

/// What one tick asks the node to publish.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct ExecutorTick {
    /// Joint velocities to command (zeros to hold still); none: publish nothing.
    pub velocity: Option<JointVector>,
    pub gripper: Option<bool>,
    pub events: Vec<StatusEvent>,
    /// The events only repeat the running task's progress (nothing new happened).
    pub repeated: bool,
}

#[derive(Clone, Debug)]
enum StepState {
    Starting,
    Moving {
        since: f64,
        /// Closest the TCP came so far, and when it last got closer by stall_progress.
        best: f64,
        improved: f64,
        /// The precision servo took over from a stalled policy.
        servo: bool,
        /// The roll joint's position when the move began: what the policy is shown of
        /// it while the roll joint turns the tool to a planned yaw (the TCP does not
        /// depend on it; the policy, which never drove it, stalls when it sees it move).
        roll_seen: f64,
    },
    Gripping {
        since: f64,
        last_fingers: Vec<f64>,
        still_since: f64,
    },
    Homing {
        since: f64,
        trajectory: Box<JointMove>,
    },
}

struct ActiveTask {
    plan: ExecutionPlan,
    index: usize,
    state: StepState,
    started: f64,
    path_length: f64,
    last_tcp: Option<Point3<f64>>,
}

pub struct SubgoalExecutor {
    pub config: ExecutionConfig,
    policy: ActorCritic,
    kinematics: ArmKinematics,
    velocity_limits: JointVector,
    /// The tool-roll joint (its axis runs through the TCP), held still under the policy.
    roll_joint: Option<usize>,
    /// The last velocity commanded and when (for the acceleration limit).
    last_command: Option<(JointVector, f64)>,
    feedback: Option<JointFeedback>,
    task: Option<ActiveTask>,
    /// Moves the precision servo finished after the policy stalled (since start).
    pub servo_fallbacks: u64,
}

/// The last joint when turning it leaves the TCP where it is: the reach policy cannot see
/// what it does (the target is a point), so whatever it commands there is drift — left
/// alone, the wrist wound up by several radians over a task and move_home ran out of time.
fn tool_roll_joint(kinematics: &ArmKinematics) -> Option<usize> {
    let last = ARM_DOF - 1;
    let mut turned = HOME;
    turned[last] += 1.0;
    let moved = (kinematics.tcp_position(&turned) - kinematics.tcp_position(&HOME)).norm();
    (moved < 1e-9).then_some(last)
}

/// The policy's command at the speed the move allows: the fastest joint at its limit
/// (times `fraction`), every joint in the proportion the policy chose. The policy decides
/// where the arm goes; how fast is the executor's (a time scaling, as a planner's path gets
/// one): as trained, the reach policy slows down from 15 cm out, which is right for the
/// last centimetres and the servo takes those. A command too small to carry a direction
/// is left as it is.
fn at_full_speed(v: &JointVector, limits: &JointVector, fraction: f64) -> JointVector {
    let worst = (0..ARM_DOF)
        .map(|i| v[i].abs() / (limits[i] * fraction))
        .fold(0.0, f64::max);
    if worst >= MIN_POLICY_SPEED {
        v.map(|x| x / worst)
    } else {
        *v
    }
}

/// The smallest policy command (as a fraction of the joint limits) that is scaled up to full
/// speed.
const MIN_POLICY_SPEED: f64 = 0.05;

fn max_abs(v: &JointVector) -> f64 {
    v.iter().fold(0.0, |m, x| m.max(x.abs()))
}

impl SubgoalExecutor {
    pub fn new(config: ExecutionConfig, policy: ActorCritic, model: &RobotModel) -> Self {
        let kinematics = ArmKinematics::new(model);
        SubgoalExecutor {
            config,
            policy,
            roll_joint: tool_roll_joint(&kinematics),
            last_command: None,
            kinematics,
            velocity_limits: model.arm_limits().map(|l| l.velocity),
            feedback: None,
            task: None,
            servo_fallbacks: 0,
        }
    }

    pub fn is_busy(&self) -> bool {
        self.task.is_some()
    }

    pub fn task_id(&self) -> Option<&str> {
        self.task.as_ref().map(|t| t.plan.task_id.as_str())
    }

    pub fn on_feedback(&mut self, feedback: JointFeedback) {
        if let Some(t) = &mut self.task {
            let tcp = self.kinematics.tcp_position(&feedback.q);
            if let Some(last) = t.last_tcp {
                t.path_length += (tcp - last).norm();
            }
            t.last_tcp = Some(tcp);
        }
        self.feedback = Some(feedback);
    }

    fn finish(&mut self, outcome: TaskOutcome, now: f64) -> StatusEvent {
        let tool = self.tool();
        let t = self.task.take().expect("finish with a task");
        StatusEvent::Finished {
            task_id: t.plan.task_id,
            outcome,
            index: t.index,
            total: t.plan.steps.len(),
            path_length: t.path_length,
            elapsed: now - t.started,
            tool,
        }
    }

    /// Starts `plan`, cancelling a running one (the arm is told to hold still first).
    pub fn submit(&mut self, plan: ExecutionPlan, now: f64) -> ExecutorTick {
        let mut tick = ExecutorTick::default();
        if self.task.is_some() {
            let reason = format!("pre-empted by task {}", plan.task_id);
            tick.events
                .push(self.finish(TaskOutcome::Cancelled(reason), now));
            tick.velocity = Some([0.0; ARM_DOF]);
            self.last_command = Some(([0.0; ARM_DOF], now));
        }
        self.task = Some(ActiveTask {
            plan,
            index: 0,
            state: StepState::Starting,
            started: now,
            path_length: 0.0,
            last_tcp: None,
        });
        tick
    }

    /// Stops whatever runs (node shutdown, an operator's cancel).
    pub fn cancel(&mut self, reason: &str, now: f64) -> ExecutorTick {
        let mut tick = ExecutorTick::default();
        if self.task.is_some() {
            tick.events
                .push(self.finish(TaskOutcome::Cancelled(reason.into()), now));
            tick.velocity = Some([0.0; ARM_DOF]);
            self.last_command = Some(([0.0; ARM_DOF], now));
        }
        tick
    }

    /// The running task's progress, as the node republishes it while nothing changes: a
    /// long move is otherwise silent, and a supervisor cannot tell it from a dead executor.
    pub fn progress(&self, now: f64) -> Option<StatusEvent> {
        let t = self.task.as_ref()?;
        let step = t.plan.steps.get(t.index)?;
        let msg = format!(
            "sub-goal {}/{}: {} (in progress)",
            t.index + 1,
            t.plan.steps.len(),
            step.describe()
        );
        Some(self.executing(msg, now))
    }

    fn executing(&self, message: String, now: f64) -> StatusEvent {
        let t = self.task.as_ref().expect("a task");
        StatusEvent::Executing {
            task_id: t.plan.task_id.clone(),
            index: t.index,
            total: t.plan.steps.len(),
            message,
            path_length: t.path_length,
            elapsed: now - t.started,
            tool: self.tool(),
        }
    }

    /// Where the TCP is, from the latest joint state.
    fn tool(&self) -> Option<Point3<f64>> {
        let q = self.feedback.as_ref()?.q;
        Some(self.kinematics.tcp_position(&q))
    }

    fn fail(&mut self, reason: String, now: f64) -> ExecutorTick {
        ExecutorTick {
            velocity: Some([0.0; ARM_DOF]),
            gripper: None,
            events: vec![self.finish(TaskOutcome::Failed(reason), now)],
            ..Default::default()
        }
    }

    /// One control step at time `now` (s).
    pub fn tick(&mut self, now: f64) -> ExecutorTick {
        let mut tick = self.step(now);
        if let Some(v) = tick.velocity {
            tick.velocity = Some(self.limit_acceleration(v, now));
        }
        tick
    }

    /// Commands change by at most `acceleration_limit · Δt` from the last one: the policy was
    /// trained on an arm with that limit, and rapier's velocity motors (like sim_node) have
    /// none — unlimited, the reach policy placed 92 % in rapier, limited 98 %. A stop
    /// (all zeros) is never delayed.
    fn limit_acceleration(&mut self, v: JointVector, now: f64) -> JointVector {
        let is_stop = v.iter().all(|x| *x == 0.0);
        let limited = if is_stop || self.config.acceleration_limit <= 0.0 {
            v
        } else {
            // Without an earlier command, start from how the arm moves now.
            let (last, at) = self.last_command.unwrap_or_else(|| {
                (
                    self.feedback.as_ref().map_or([0.0; ARM_DOF], |f| f.qdot),
                    now,
                )
            });
            // A gap in the ticks (a stall of the node) does not buy a bigger jump.
            let dt = (now - at).clamp(0.0, 0.1);
            let step = self.config.acceleration_limit * dt;
            std::array::from_fn(|i| last[i] + (v[i] - last[i]).clamp(-step, step))
        };
        self.last_command = Some((limited, now));
        limited
    }

    fn step(&mut self, now: f64) -> ExecutorTick {
        let Some(task) = &self.task else {
            return ExecutorTick::default();
        };
        let fb = match &self.feedback {
            Some(f) if now - f.time <= self.config.feedback_timeout => f.clone(),
            Some(f) => {
                let age = now - f.time;
                return self.fail(
                    format!(
                        "joint states stale for {age:.2} s (limit {:.2} s): motion stopped",
                        self.config.feedback_timeout
                    ),
                    now,
                );
            }
            None if now - task.started > self.config.first_feedback_timeout => {
                return self.fail(
                    format!(
                        "no joint states received in {:.1} s: motion not started",
                        self.config.first_feedback_timeout
                    ),
                    now,
                );
            }
            None => {
                return ExecutorTick {
                    velocity: None,
                    ..Default::default()
                }
            }
        };
        let (index, total) = (task.index, task.plan.steps.len());
        let step = task.plan.steps[index].clone();
        let mut tick = ExecutorTick::default();
        let state = task.state.clone();
        match (&step, state) {
            (_, StepState::Starting) => {
                let msg = format!("sub-goal {}/{}: {}", index + 1, total, step.describe());
                tick.events.push(self.executing(msg, now));
                let t = self.task.as_mut().expect("task");
                match &step {
                    PlannedStep::Gripper { close } => {
                        tick.gripper = Some(*close);
                        tick.velocity = Some([0.0; ARM_DOF]);
                        t.state = StepState::Gripping {
                            since: now,
                            last_fingers: fb.fingers.clone(),
                            still_since: now,
                        };
                    }
                    PlannedStep::MoveHome { speed_scale } => {
                        let trajectory = match self.home_trajectory(&fb, *speed_scale, now) {
                            Ok(t) => t,
                            Err(e) => {
                                return self.fail(format!("sub-goal {}: {e}", index + 1), now)
                            }
                        };
                        let t = self.task.as_mut().expect("task");
                        t.state = StepState::Homing {
                            since: now,
                            trajectory: Box::new(trajectory),
                        };
                        let mut rest = self.step(now);
                        tick.events.append(&mut rest.events);
                        tick.velocity = rest.velocity;
                    }
                    _ => {
                        // A vertical move (the approach to a grasp, a lift, lowering into
                        // a bin) runs near objects: straight, tool vertical, in the precision
                        // mode. The policy's curved paths are for free space.
                        let servo = match &step {
                            PlannedStep::MoveCart { target, .. } => {
                                let tcp = self.kinematics.tcp_position(&fb.q);
                                (target.xy() - tcp.xy()).norm() <= self.config.vertical_move_radius
                            }
                            _ => false,
                        };
                        t.state = StepState::Moving {
                            since: now,
                            best: f64::INFINITY,
                            improved: now,
                            servo,
                            roll_seen: self.roll_joint.map_or(0.0, |r| fb.q[r]),
                        };
                        let mut rest = self.step(now);
                        tick.events.append(&mut rest.events);
                        tick.velocity = rest.velocity;
                        tick.gripper = rest.gripper;
                    }
                }
            }
            (
                PlannedStep::MoveCart {
                    target,
                    tolerance,
                    speed_scale,
                    tool,
                    ..
                },
                StepState::Moving {
                    since,
                    mut best,
                    mut improved,
                    mut servo,
                    roll_seen,
                },
            ) => {
                let tcp = self.kinematics.tcp_position(&fb.q);
                let d = (tcp - target).norm();
                if d < best - self.config.stall_progress {
                    best = d;
                    improved = now;
                }
                if !servo
                    && d >= self.config.precision_radius
                    && now - improved > self.config.stall_timeout
                {
                    servo = true;
                    self.servo_fallbacks += 1;
                    tracing::warn!(
                        "sub-goal {}: the policy made no progress for {:.1} s at {d:.3} m; the precision servo finishes the move",
                        index + 1,
                        self.config.stall_timeout
                    );
                }
                if let Some(t) = self.task.as_mut() {
                    t.state = StepState::Moving {
                        since,
                        best,
                        improved,
                        servo,
                        roll_seen,
                    };
                }
                // A waypoint followed by another move is passed through, not stopped at:
                // only a gripper step (or the end) needs the arm at rest.
                let pass_through = self.config.blend_waypoints
                    && matches!(
                        self.task.as_ref().and_then(|t| t.plan.steps.get(index + 1)),
                        Some(PlannedStep::MoveCart { .. } | PlannedStep::MoveHome { .. })
                    );
                // A planned orientation is reached too where the arm comes to rest (the
                // grasp), and before passing on when it leans: a lean moves the arm's links,
                // and the grasp's descent was checked with all of it. A yaw turns the roll
                // joint alone, which the descent leaves free to finish it.
                let oriented = || {
                    tool.is_none_or(|t| {
                        if pass_through && t.tilt == 0.0 {
                            return true;
                        }
                        let pose = self.kinematics.tcp_pose(&fb.q);
                        pose.rotation.angle_to(&t.rotation()) < self.config.orientation_tolerance
                    })
                };
                if d < *tolerance
                    && (pass_through || max_abs(&fb.qdot) < self.config.settle_speed)
                    && oriented()
                {
                    return self.advance(now);
                }
                if now - since > self.config.move_timeout {
                    return self.fail(format!("sub-goal {}: did not reach the target within {:.1} s (distance {:.3} m)", index + 1, self.config.move_timeout, d), now);
                }
                let v = if servo || d < self.config.precision_radius {
                    let orientation = tool.map(|t| t.rotation());
                    self.config
                        .precision
                        .command(
                            &self.kinematics,
                            &fb.q,
                            target,
                            orientation.as_ref(),
                            self.roll_joint,
                        )
                        .within_limits(&self.velocity_limits, *speed_scale)
                } else {
                    let (mut seen, mut seen_rate) = (fb.q, fb.qdot);
                    if let (Some(r), Some(_)) = (self.roll_joint, tool) {
                        seen[r] = roll_seen;
                        seen_rate[r] = 0.0;
                    }
                    let obs = observation(&seen, &seen_rate, &tcp, target);
                    let a = match self.policy.act(&obs) {
                        Ok(a) => a,
                        Err(e) => return self.fail(format!("policy: {e}"), now),
                    };
                    let keep = |i: usize, v: f64| if Some(i) == self.roll_joint { 0.0 } else { v };
                    let policy = at_full_speed(
                        &std::array::from_fn(|i| keep(i, a[i] as f64 * self.velocity_limits[i])),
                        &self.velocity_limits,
                        *speed_scale,
                    );
                    if self.config.tool_down_in_free_space {
                        let down = self
                            .config
                            .precision
                            .turn_tool_down(&self.kinematics, &fb.q);
                        // The tool-down turn shares the speed with the policy's motion (scaled
                        // together): held back until the policy slowed, as it was, the tilt the
                        // policy's wrist builds up on a transit was undone only at its end —
                        // the TCP all but still for up to 0.5 s, every joint busy turning.
                        // (The sum again at full speed: a turn against the policy's fastest
                        // joint would otherwise slow the whole move.)
                        let mut v = at_full_speed(
                            &std::array::from_fn(|i| keep(i, policy[i] + down[i])),
                            &self.velocity_limits,
                            *speed_scale,
                        );
                        // A planned grasp's yaw with the roll joint, which the policy leaves
                        // idle and the TCP does not depend on: at that joint's own limit,
                        // whatever the others do. The rest of the grasp's orientation is the
                        // servo's, near the block (the policy, trained with the wrist as the
                        // tool-down turn leaves it, stalls when the wrist leans under it).
                        if let (Some(t), Some(r)) = (tool, self.roll_joint) {
                            let limit = self.velocity_limits[r] * *speed_scale;
                            v[r] = self.config.precision.turn_roll_to_yaw(
                                &self.kinematics,
                                &fb.q,
                                r,
                                t.yaw,
                            )[r]
                                .clamp(-limit, limit);
                        }
                        v
                    } else {
                        policy
                    }
                };
                tick.velocity = Some(scale_to_limits(&v, &self.velocity_limits, *speed_scale));
            }
            (PlannedStep::MoveHome { .. }, StepState::Homing { since, trajectory }) => {
                let t = now - since;
                let err: JointVector = std::array::from_fn(|i| HOME[i] - fb.q[i]);
                if t >= trajectory.duration
                    && max_abs(&err) < self.config.home_tolerance
                    && max_abs(&fb.qdot) < self.config.settle_speed
                {
                    return self.advance(now);
                }
                if now - since > self.config.move_timeout {
                    return self.fail(
                        format!(
                            "sub-goal {}: home not reached within {:.1} s",
                            index + 1,
                            self.config.move_timeout
                        ),
                        now,
                    );
                }
                let (q_ref, v_ref) = trajectory.sample(t);
                let v: JointVector = std::array::from_fn(|i| {
                    v_ref[i] + self.config.home_gain * (q_ref[i] - fb.q[i])
                });
                tick.velocity = Some(scale_to_limits(&v, &self.velocity_limits, 1.0));
            }
            (
                PlannedStep::Gripper { close },
                StepState::Gripping {
                    since,
                    last_fingers,
                    still_since,
                },
            ) => {
                tick.velocity = Some([0.0; ARM_DOF]);
                let moved = fb.fingers.len() != last_fingers.len()
                    || fb
                        .fingers
                        .iter()
                        .zip(&last_fingers)
                        .any(|(a, b)| (a - b).abs() > self.config.finger_still);
                let still_since = if moved { now } else { still_since };
                if now - still_since >= self.config.gripper_settle
                    && now - since >= self.config.gripper_settle
                {
                    if *close
                        && !fb.fingers.is_empty()
                        && fb.fingers.iter().all(|&f| f < self.config.empty_grasp_gap)
                    {
                        return self.fail(
                            format!("sub-goal {}: the gripper closed on nothing", index + 1),
                            now,
                        );
                    }
                    return self.advance(now);
                }
                if now - since > self.config.gripper_timeout {
                    return self.fail(
                        format!(
                            "sub-goal {}: the gripper did not settle within {:.1} s",
                            index + 1,
                            self.config.gripper_timeout
                        ),
                        now,
                    );
                }
                let t = self.task.as_mut().expect("task");
                t.state = StepState::Gripping {
                    since,
                    last_fingers: fb.fingers.clone(),
                    still_since,
                };
            }
            (
                PlannedStep::Gripper { .. } | PlannedStep::MoveHome { .. },
                StepState::Moving { .. },
            )
            | (_, StepState::Gripping { .. } | StepState::Homing { .. }) => {
                unreachable!("a step's state matches its kind")
            }
        }
        tick
    }

    /// The time-optimal joint trajectory home from the arm's state: it starts at the
    /// velocity last commanded (a blended waypoint hands over in motion), at `speed_scale`
    /// of the joint velocity limits.
    fn home_trajectory(
        &self,
        fb: &JointFeedback,
        speed_scale: f64,
        now: f64,
    ) -> Result<JointMove, super::joint_move::JointMoveError> {
        let velocity = match self.last_command {
            Some((v, at)) if now - at <= self.config.feedback_timeout => v,
            _ => [0.0; ARM_DOF],
        };
        let acceleration = if self.config.acceleration_limit > 0.0 {
            self.config.acceleration_limit
        } else {
            arm_model::DEFAULT_ACCELERATION_LIMIT
        };
        let vmax: JointVector = std::array::from_fn(|i| self.velocity_limits[i] * speed_scale);
        JointMove::from_motion(
            fb.q,
            velocity,
            HOME,
            &vmax,
            acceleration,
            self.config.jerk_limit,
        )
    }

    fn advance(&mut self, now: f64) -> ExecutorTick {
        let t = self.task.as_mut().expect("task");
        t.index += 1;
        t.state = StepState::Starting;
        if t.index == t.plan.steps.len() {
            return ExecutorTick {
                velocity: Some([0.0; ARM_DOF]),
                gripper: None,
                events: vec![self.finish(TaskOutcome::Succeeded, now)],
                ..Default::default()
            };
        }
        let mut tick = self.step(now);
        if tick.velocity.is_none() {
            tick.velocity = Some([0.0; ARM_DOF]);
        }
        tick
    }
}
