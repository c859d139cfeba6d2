//! The motion a plan implies, found before the arm moves: the plan runs on a second
//! executor (the same policy, servo and configuration as the live one) against the
//! kinematic arm the policy was trained on, from the arm's current state, and every
//! control step's joint segment is swept through the collision model against the scene.
//! The first step that would bring a link within its margin refuses the plan, naming the
//! sub-goal, the link and the object — nothing has moved yet.
//!
//! The gripper and what it holds are modelled by [`PlanningScene`]. A preview that ends for another reason than a
//! predicted contact (a timeout, an empty grasp) does not refuse the plan: physics, not
//! this model, decides those, and the live executor reports them.
//!
//! [`MotionPreview::prepare`] is what a plan goes through on arrival: its grasps get their
//! poses ([`super::grasp`]), best first, and the first whose motion keeps clear is the
//! plan that runs — a repair before a refusal. When none does and the contact is on a
//! sideways move between two columns (a planner's low crossing the tool point clears but a
//! link does not), both ends of that crossing are raised a few centimetres and the poses
//! tried again, up to the workspace's top; on the move home, the retreat it starts from.

use arm_cell::planning_scene::{PlanningScene, FINGER_OPEN, FINGER_SPEED};
use arm_cell::{Scene, Workspace};
use arm_model::collision::{ArmBody, Clearance, ClearanceMargins};
use arm_model::{JointVector, KinematicArm, ARM_DOF};

use super::executor::{JointFeedback, StatusEvent, SubgoalExecutor, TaskOutcome};
use super::grasp::GraspPlanner;
use super::plan::{ExecutionPlan, PlannedStep};

/// A step of the previewed motion that comes within a margin.
#[derive(Clone, Debug, PartialEq)]
pub struct PredictedContact {
    /// The sub-goal (0-based) whose motion it is.
    pub index: usize,
    pub subgoal: String,
    pub clearance: Clearance,
    /// The configuration where it does.
    pub q: JointVector,
    /// When, from the start of the plan (s).
    pub at: f64,
    /// The grasp poses previewed, each with a contact (this one is the best-ranked's);
    /// 1 when the plan has no grasp to choose.
    pub poses_tried: usize,
}

impl std::fmt::Display for PredictedContact {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "sub-goal {} ({}): {} would come within {:.3} m of {} ({:.1} s into the plan; \
             margin {:.3} m)",
            self.index + 1,
            self.subgoal,
            self.clearance.link,
            self.clearance.distance,
            self.clearance.object,
            self.at,
            self.clearance.margin
        )?;
        if self.poses_tried > 1 {
            write!(
                f,
                "; so would the grasp's {} other poses",
                self.poses_tried - 1
            )?;
        }
        Ok(())
    }
}

/// How a previewed plan ended, when no contact was predicted.
#[derive(Clone, Debug, PartialEq)]
pub struct PreviewOutcome {
    /// The least clearance over the margin met (None: nothing came near).
    pub closest: Option<Clearance>,
    /// Simulated duration (s).
    pub duration: f64,
    /// The executor's verdict on the kinematic arm (None: the preview ran out of time).
    pub outcome: Option<TaskOutcome>,
    /// Where the motion leaves the arm: its joints and the fingers' opening (m).
    pub end: JointVector,
    pub end_finger: f64,
}

/// Fingers opened less than this (m) are a closed gripper.
const CLOSED_BELOW: f64 = FINGER_OPEN - 0.005;

/// How far a crossing's ends rise per repair (m), and how many repairs a plan gets.
const CROSSING_RAISE: f64 = 0.03;
const MAX_RAISES: usize = 5;

/// Two targets this close horizontally (m) are one vertical column.
const COLUMN_XY: f64 = 0.01;

pub struct MotionPreview {
    executor: SubgoalExecutor,
    cell: PlanningScene,
    /// Chooses the grasps' poses for [`Self::prepare`].
    pub grasps: GraspPlanner,
    arm: KinematicArm,
    pub margins: ClearanceMargins,
    /// Control period of the live executor (s).
    pub period: f64,
    /// Longest motion previewed (s).
    pub max_duration: f64,
    /// The highest a repair raises a crossing (m): the workspace's top.
    pub ceiling: f64,

    /// The preview's own clock, always increasing (the executor's acceleration limit
    /// looks at the time of its last command).
    clock: f64,
}

impl MotionPreview {
    pub fn new(
        executor: SubgoalExecutor,
        body: ArmBody,
        arm: KinematicArm,
        margins: ClearanceMargins,
        period: f64,
    ) -> Self {
        Self {
            executor,
            grasps: GraspPlanner::new(body.clone()),
            cell: PlanningScene::new(body, &Scene::default()),
            arm,
            margins,
            period,
            max_duration: 120.0,
            ceiling: Workspace::CELL.max[2],

            clock: 0.0,
        }
    }

    /// The plan as it will run from `start` in `scene`, and its previewed motion: each grasp
    /// taken in the best-ranked of its poses whose motion keeps clear, a crossing that comes
    /// too close raised. When nothing does, the contact of the plan as it came (its
    /// best-ranked poses).
    pub fn prepare(
        &mut self,
        plan: &ExecutionPlan,
        scene: &Scene,
        start: &JointFeedback,
    ) -> Result<(ExecutionPlan, PreviewOutcome), Box<PredictedContact>> {
        let mut refused: Option<Box<PredictedContact>> = None;
        let mut candidate = plan.clone();
        for raise in 0..=MAX_RAISES {
            let contact = match self.prepare_grasps(&candidate, scene, start) {
                // A raised plan runs only if its preview ends well: a raise may make a target
                // one the executor cannot reach, which the preview does not refuse.
                Ok((prepared, outcome))
                    if raise == 0 || outcome.outcome == Some(TaskOutcome::Succeeded) =>
                {
                    return Ok((prepared, outcome))
                }
                Ok(_) => break,
                Err(contact) => contact,
            };
            let raised = raise_crossing(&candidate, contact.index, CROSSING_RAISE, self.ceiling);
            refused.get_or_insert(contact);
            match raised {
                Some(raised) => candidate = raised,
                None => break,
            }
        }
        Err(refused.expect("at least one preview ran"))
    }

    /// [`Self::prepare`] without raising crossings: each grasp's poses, best first.
    fn prepare_grasps(
        &mut self,
        plan: &ExecutionPlan,
        scene: &Scene,
        start: &JointFeedback,
    ) -> Result<(ExecutionPlan, PreviewOutcome), Box<PredictedContact>> {
        let grasps = self.grasps.grasps(plan, scene, &start.q, &self.margins);
        let ranks = grasps.iter().map(|g| g.poses.len()).max().unwrap_or(1);
        let mut refused: Option<Box<PredictedContact>> = None;
        for rank in 0..ranks {
            let mut candidate = plan.clone();
            for grasp in &grasps {
                grasp.apply(&mut candidate, rank);
            }
            match self.run(&candidate, scene, start) {
                Ok(outcome) => return Ok((candidate, outcome)),
                Err(contact) => {
                    refused.get_or_insert(contact);
                }
            }
        }
        let mut contact = refused.expect("at least one preview ran");
        contact.poses_tried = ranks;
        Err(contact)
    }

    /// Runs `plan` from `start` (the arm's latest joint state) in `scene`.
    pub fn run(
        &mut self,
        plan: &ExecutionPlan,
        scene: &Scene,
        start: &JointFeedback,
    ) -> Result<PreviewOutcome, Box<PredictedContact>> {
        self.cell.reset(scene);
        let mut finger = start.fingers.first().copied().unwrap_or(FINGER_OPEN);
        // The gripper as the arm has it: closed, it holds the block between its pads from
        // the start (left open, that block would count as an obstacle touching the pads).
        let mut closing = finger < CLOSED_BELOW;
        if closing {
            self.cell.close_gripper(&start.q, finger, &self.margins);
        }
        if self.arm.set_state(&start.q, &start.qdot).is_err() {
            // A state out of the model's limits: the live executor will report it.
            return Ok(PreviewOutcome {
                closest: None,
                duration: 0.0,
                outcome: None,
                end: start.q,
                end_finger: finger,
            });
        }
        self.clock += 10.0;
        let t0 = self.clock;
        let _ = self.executor.cancel("preview", t0);
        let _ = self.executor.submit(plan.clone(), t0);
        let mut closest: Option<Clearance> = None;
        let mut index = 0;
        loop {
            let now = self.clock;
            let end = *self.arm.q();
            let ended = |outcome, closest| {
                Ok(PreviewOutcome {
                    closest,
                    duration: now - t0,
                    outcome,
                    end,
                    end_finger: finger,
                })
            };
            if now - t0 > self.max_duration {
                return ended(None, closest);
            }
            self.executor.on_feedback(JointFeedback {
                q: *self.arm.q(),
                qdot: *self.arm.qdot(),
                fingers: vec![finger; 2],
                time: now,
            });
            let tick = self.executor.tick(now);
            for event in &tick.events {
                match event {
                    StatusEvent::Executing { index: i, .. } => index = *i,
                    StatusEvent::Finished { outcome, .. } => {
                        return ended(Some(outcome.clone()), closest)
                    }
                }
            }
            if let Some(close) = tick.gripper {
                closing = close;
                if close {
                    self.cell.close_gripper(self.arm.q(), finger, &self.margins);
                } else {
                    self.cell.open_gripper();
                }
            }
            let dt = self.period;
            let target = self.cell.finger_target(closing);
            finger += (target - finger).clamp(-FINGER_SPEED * dt, FINGER_SPEED * dt);

            let from = *self.arm.q();
            self.arm.step(&tick.velocity.unwrap_or([0.0; ARM_DOF]), dt);
            let to: JointVector = *self.arm.q();
            match self.cell.check_step(&from, &to, finger, &self.margins) {
                Ok(step) => {
                    if let Some(c) = step.closest {
                        let excess = |c: &Clearance| c.distance - c.margin;
                        if closest.as_ref().is_none_or(|b| excess(&c) < excess(b)) {
                            closest = Some(c);
                        }
                    }
                }
                Err(contact) => {
                    return Err(Box::new(PredictedContact {
                        index,
                        subgoal: plan
                            .steps
                            .get(index)
                            .map_or_else(String::new, |s| s.describe()),
                        clearance: contact.clearance,
                        q: contact.q,
                        at: now - t0,
                        poses_tried: 1,
                    }));
                }
            }
            self.clock += dt;
        }
    }
}

/// `plan` with the crossing of step `index` raised by `by`: when that step is a move_cart
/// to another column than the move_cart before it, both targets rise (at most to
/// `ceiling`), so the columns stay vertical and the line between them moves up; when it is
/// the move home, the move_cart it starts from rises (a retreat, straight up). None when
/// the step is neither or its ends are at the ceiling already.
fn raise_crossing(
    plan: &ExecutionPlan,
    index: usize,
    by: f64,
    ceiling: f64,
) -> Option<ExecutionPlan> {
    let target = |i: usize| match plan.steps.get(i) {
        Some(PlannedStep::MoveCart { target, .. }) => Some(*target),
        _ => None,
    };
    let start_index = (0..index).rev().find(|&i| target(i).is_some())?;
    let start = target(start_index)?;
    let ends = match plan.steps.get(index)? {
        PlannedStep::MoveHome { .. } => vec![start_index],
        PlannedStep::MoveCart { target: end, .. } => {
            let apart = (end.x - start.x).hypot(end.y - start.y) > COLUMN_XY;
            if !apart {
                return None;
            }
            vec![start_index, index]
        }
        PlannedStep::Gripper { .. } => return None,
    };
    if ends
        .iter()
        .all(|&i| target(i).is_some_and(|t| t.z >= ceiling))
    {
        return None;
    }
    let mut raised = plan.clone();
    for i in ends {
        if let Some(PlannedStep::MoveCart { target, .. }) = raised.steps.get_mut(i) {
            target.z = (target.z + by).min(ceiling).max(target.z);
        }
    }
    Some(raised)
}
