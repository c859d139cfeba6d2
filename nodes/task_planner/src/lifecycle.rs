//! The life of a task in task_planner, without DDS: an instruction is accepted (or
//! refused), queued for the planner, planned (or failed), held until an executor is there
//! to take it, handed over, and then supervised until the executor ends it. Time is passed
//! in, statuses come out as [`Output`]s and a hand-over goes through the `send` the caller
//! passes, so the node's main only wires topics.
//!
//! `P` is the plan as handed over (the node's `SubgoalArray`), kept for its re-sends.
//!
//! The same instruction while its task is still going is the same request: `ros2 topic
//! pub /instruction ...` repeats it every second, and each copy must not start a task that
//! pre-empts the last.

use std::collections::{BTreeMap, BTreeSet, VecDeque};
use std::time::{Duration, Instant};

use arm_cell::TaskState;

use crate::supervision::ExecutionSupervisor;

/// The timing and limits of the life cycle (the node's parameters).
#[derive(Clone, Debug, PartialEq)]
pub struct LifecycleConfig {
    /// Instructions waiting to be planned, besides the one being planned; more are refused.
    pub queue_size: usize,
    /// Longest instruction accepted (characters).
    pub max_instruction_length: usize,
    /// How long a finished plan waits for an executor on /subgoals.
    pub executor_wait: Duration,
    /// A handed-over task fails when its executor says nothing about it for this long.
    pub execution_silence_timeout: Duration,
    /// An unacknowledged plan is sent again this often (zero: once).
    pub handover_resend_period: Duration,
}

/// What the node must do besides sending plans.
#[derive(Clone, Debug, PartialEq)]
pub enum Output {
    /// Publish a /task_status.
    Status {
        task_id: String,
        state: TaskState,
        total_subgoals: u32,
        message: String,
    },
    /// Give the planner this instruction.
    Plan {
        task_id: String,
        instruction: String,
    },
}

/// A plan waiting for an executor.
#[derive(Debug)]
struct Pending<P> {
    deadline: Instant,
    task_id: String,
    plan: P,
    total: u32,
    by: String,
}

/// Every task task_planner knows of that has not ended.
#[derive(Debug)]
pub struct TaskLifecycle<P> {
    config: LifecycleConfig,
    /// Names the node's run, so task ids from two runs differ.
    session: u64,
    count: u64,
    /// Accepted and not yet planned (queued or being planned).
    planning: BTreeSet<String>,
    /// Every task not ended yet, with its instruction.
    active: BTreeMap<String, String>,
    pending: VecDeque<Pending<P>>,
    supervisor: ExecutionSupervisor<P>,
}

impl<P> TaskLifecycle<P> {
    pub fn new(config: LifecycleConfig, session: u64) -> Self {
        let supervisor = ExecutionSupervisor::new(config.execution_silence_timeout)
            .resending_every(config.handover_resend_period);
        TaskLifecycle {
            config,
            session,
            count: 0,
            planning: BTreeSet::new(),
            active: BTreeMap::new(),
            pending: VecDeque::new(),
            supervisor,
        }
    }

    pub fn config(&self) -> &LifecycleConfig {
        &self.config
    }

    /// Takes a live change of the executor wait (the only live-tunable part).
    pub fn set_executor_wait(&mut self, wait: Duration) {
        self.config.executor_wait = wait;
    }

    /// Whether anything is in flight (the node then polls without sleeping long).
    pub fn is_busy(&self) -> bool {
        !self.pending.is_empty()
    }

    /// An instruction arrived: a new task, PLANNING, then queued for the planner — or
    /// FAILED at once when it is too long or the queue is full.
    pub fn on_instruction(&mut self, text: &str) -> Vec<Output> {
        let text = text.trim().to_string();
        if let Some((task_id, _)) = self.active.iter().find(|(_, t)| **t == text) {
            tracing::info!(
                "{task_id}: instruction {:?} again while it runs: the same request",
                truncate(&text, 120)
            );
            return Vec::new();
        }
        self.count += 1;
        let task_id = format!("task-{}-{}", self.session, self.count);
        tracing::info!("{task_id}: instruction {:?}", truncate(&text, 120));
        let mut out = vec![status(
            &task_id,
            TaskState::Planning,
            0,
            format!("planning: {}", truncate(&text, 120)),
        )];
        let length = text.chars().count();
        if length > self.config.max_instruction_length {
            let reason = format!(
                "instruction is {length} characters long; at most {} are accepted",
                self.config.max_instruction_length
            );
            out.push(status(&task_id, TaskState::Failed, 0, reason));
            return out;
        }
        // One being planned and queue_size waiting, as a bounded channel of queue_size holds.
        if self.planning.len() > self.config.queue_size {
            let reason = format!(
                "planner busy: {} instructions already waiting",
                self.config.queue_size
            );
            out.push(status(&task_id, TaskState::Failed, 0, reason));
            return out;
        }
        self.planning.insert(task_id.clone());
        self.active.insert(task_id.clone(), text.clone());
        out.push(Output::Plan {
            task_id,
            instruction: text,
        });
        out
    }

    /// The planner failed the task.
    pub fn on_planning_failed(&mut self, task_id: &str, reason: String) -> Vec<Output> {
        self.planning.remove(task_id);
        self.active.remove(task_id);
        vec![status(task_id, TaskState::Failed, 0, reason)]
    }

    /// The instruction's goal holds already: the task succeeds at once, nothing moves.
    pub fn on_already_done(&mut self, task_id: &str, what_holds: &str) -> Vec<Output> {
        self.planning.remove(task_id);
        self.active.remove(task_id);
        tracing::info!("{task_id}: nothing to do: {what_holds}");
        vec![status(
            task_id,
            TaskState::Succeeded,
            0,
            format!("nothing to do: {what_holds} already; the arm did not move"),
        )]
    }

    /// The planner made a plan of `total` sub-goals (`by` names the planner); it waits for
    /// an executor from `now` on.
    pub fn on_planned(&mut self, task_id: &str, plan: P, total: u32, by: String, now: Instant) {
        self.planning.remove(task_id);
        tracing::info!("{task_id}: {total} sub-goals from {by}");
        self.pending.push_back(Pending {
            deadline: now + self.config.executor_wait,
            task_id: task_id.to_string(),
            plan,
            total,
            by,
        });
    }

    /// A /task_status from anyone. Only the executor reports EXECUTING or an end; this
    /// node's own statuses about a handed-over task are PLANNING.
    pub fn on_task_status(&mut self, task_id: &str, state: Option<TaskState>, now: Instant) {
        if state.is_some_and(TaskState::is_terminal) {
            self.active.remove(task_id);
        }
        match state {
            Some(TaskState::Planning) => {}
            Some(s) => self
                .supervisor
                .on_executor_status(task_id, s.is_terminal(), now),
            // An unknown state still says the executor is alive.
            None => self.supervisor.on_executor_status(task_id, false, now),
        }
    }

    /// The periodic work at `now`: plans handed over through `send` once an executor is
    /// matched (or failed when none came in time), silent executors' tasks failed, plans
    /// sent again.
    pub fn tick(
        &mut self,
        now: Instant,
        executor_matched: bool,
        mut send: impl FnMut(&P) -> Result<(), String>,
    ) -> Vec<Output> {
        let mut out = Vec::new();
        while let Some(p) = self.pending.front() {
            if !executor_matched && now < p.deadline {
                break;
            }
            let p = self.pending.pop_front().expect("front exists");
            if !executor_matched {
                self.active.remove(&p.task_id);
                out.push(status(
                    &p.task_id,
                    TaskState::Failed,
                    p.total,
                    "no executor (rl_planner) is subscribed to /subgoals: nothing was executed"
                        .into(),
                ));
                continue;
            }
            if let Err(e) = send(&p.plan) {
                self.active.remove(&p.task_id);
                out.push(status(
                    &p.task_id,
                    TaskState::Failed,
                    p.total,
                    format!("cannot publish /subgoals: {e}"),
                ));
                continue;
            }
            self.supervisor.handed(&p.task_id, p.plan, now);
            // Still PLANNING with the count: the executor reports EXECUTING from here.
            out.push(status(
                &p.task_id,
                TaskState::Planning,
                p.total,
                format!(
                    "planned {} sub-goals with {}; handed to execution",
                    p.total, p.by
                ),
            ));
        }
        for lost in self.supervisor.silent(now) {
            self.active.remove(&lost.task_id);
            out.push(status(&lost.task_id, TaskState::Failed, 0, lost.reason()));
        }
        for (task_id, plan) in self.supervisor.due_for_resend(now) {
            tracing::info!("{task_id}: no word from the executor yet; plan sent again");
            if let Err(e) = send(plan) {
                tracing::warn!("/subgoals: {e}");
            }
        }
        out
    }

    /// The node stops: every task not yet handed over fails, saying nothing was executed.
    pub fn shut_down(&mut self) -> Vec<Output> {
        self.active.clear();
        let planning = std::mem::take(&mut self.planning)
            .into_iter()
            .map(|id| (id, 0));
        let pending = std::mem::take(&mut self.pending)
            .into_iter()
            .map(|p| (p.task_id, p.total));
        planning
            .chain(pending)
            .map(|(task_id, total)| {
                status(
                    &task_id,
                    TaskState::Failed,
                    total,
                    "task_planner stopped before the plan was handed to execution: nothing was \
                     executed"
                        .into(),
                )
            })
            .collect()
    }
}

fn status(task_id: &str, state: TaskState, total_subgoals: u32, message: String) -> Output {
    Output::Status {
        task_id: task_id.to_string(),
        state,
        total_subgoals,
        message,
    }
}

/// At most `n` characters, with an ellipsis when cut.
pub fn truncate(s: &str, n: usize) -> String {
    if s.chars().count() <= n {
        s.to_string()
    } else {
        s.chars().take(n).chain("…".chars()).collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn config() -> LifecycleConfig {
        LifecycleConfig {
            queue_size: 2,
            max_instruction_length: 40,
            executor_wait: Duration::from_secs(5),
            execution_silence_timeout: Duration::from_secs(2),
            handover_resend_period: Duration::from_millis(500),
        }
    }

    fn states(out: &[Output]) -> Vec<(String, TaskState)> {
        out.iter()
            .filter_map(|o| match o {
                Output::Status { task_id, state, .. } => Some((task_id.clone(), *state)),
                _ => None,
            })
            .collect()
    }

    fn planned_id(out: &[Output]) -> String {
        out.iter()
            .find_map(|o| match o {
                Output::Plan { task_id, .. } => Some(task_id.clone()),
                _ => None,
            })
            .expect("queued for planning")
    }

    #[test]
    fn an_instruction_is_planned_handed_over_once_an_executor_is_there_and_supervised() {
        let mut life = TaskLifecycle::new(config(), 7);
        let t0 = Instant::now();
        let out = life.on_instruction("  put the red block in the blue bin ");
        let id = planned_id(&out);
        assert_eq!(id, "task-7-1");
        assert_eq!(states(&out), [(id.clone(), TaskState::Planning)]);
        life.on_planned(&id, "plan", 9, "the offline planner".into(), t0);
        let mut sent = Vec::new();
        let mut send = |p: &&'static str| {
            sent.push(*p);
            Ok(())
        };
        assert!(
            life.tick(t0, false, &mut send).is_empty(),
            "waits for an executor"
        );
        let out = life.tick(t0 + Duration::from_secs(1), true, &mut send);
        assert!(
            matches!(&out[..], [Output::Status { state: TaskState::Planning, total_subgoals: 9, message, .. }] if message.contains("handed to execution")),
            "{out:?}"
        );
        // Unacknowledged: sent again after the resend period, then not once acknowledged.
        assert!(life
            .tick(t0 + Duration::from_millis(1600), true, &mut send)
            .is_empty());
        life.on_task_status(
            &id,
            Some(TaskState::Executing),
            t0 + Duration::from_millis(1700),
        );
        assert!(life
            .tick(t0 + Duration::from_millis(2500), true, &mut send)
            .is_empty());
        life.on_task_status(&id, Some(TaskState::Succeeded), t0 + Duration::from_secs(3));
        assert!(
            life.tick(t0 + Duration::from_secs(30), true, &mut send)
                .is_empty(),
            "nothing left to watch"
        );
        assert_eq!(sent, ["plan", "plan"], "handed over once, sent again once");
    }

    #[test]
    fn the_same_instruction_while_its_task_runs_is_the_same_request() {
        let mut life = TaskLifecycle::new(config(), 1);
        let t0 = Instant::now();
        let id = planned_id(&life.on_instruction("put the red block in the blue bin"));
        // ros2 topic pub repeats it every second: planning, handed over, executing.
        assert!(life
            .on_instruction("put the red block in the blue bin ")
            .is_empty());
        life.on_planned(&id, "plan", 9, "x".into(), t0);
        assert!(life
            .on_instruction("put the red block in the blue bin")
            .is_empty());
        life.tick(t0, true, |_| Ok(()));
        life.on_task_status(&id, Some(TaskState::Executing), t0);
        assert!(life
            .on_instruction("put the red block in the blue bin")
            .is_empty());
        // Another instruction is another task; the same one after the end is a new task.
        assert_eq!(
            planned_id(&life.on_instruction("put the green block in the red bin")),
            "task-1-2"
        );
        life.on_task_status(&id, Some(TaskState::Succeeded), t0);
        assert_eq!(
            planned_id(&life.on_instruction("put the red block in the blue bin")),
            "task-1-3"
        );
    }

    #[test]
    fn an_instruction_whose_goal_holds_succeeds_at_once_saying_so() {
        let mut life: TaskLifecycle<&str> = TaskLifecycle::new(config(), 1);
        let id = planned_id(&life.on_instruction("put the red block in the blue bin"));
        let out = life.on_already_done(&id, "the red block is in the blue bin");
        assert!(
            matches!(&out[..], [Output::Status { state: TaskState::Succeeded, message, .. }] if message.contains("the red block is in the blue bin") && message.contains("did not move")),
            "{out:?}"
        );
        assert!(!life.is_busy());
        planned_id(&life.on_instruction("put the red block in the blue bin"));
    }

    #[test]
    fn a_plan_with_no_executor_fails_after_the_wait() {
        let mut life = TaskLifecycle::new(config(), 1);
        let t0 = Instant::now();
        let id = planned_id(&life.on_instruction("go"));
        life.on_planned(&id, "plan", 3, "x".into(), t0);
        let never = |_: &&'static str| -> Result<(), String> { panic!("nothing is sent") };
        assert!(life
            .tick(t0 + Duration::from_millis(4900), false, never)
            .is_empty());
        let out = life.tick(t0 + Duration::from_secs(5), false, never);
        assert_eq!(states(&out), [(id, TaskState::Failed)]);
        assert!(!life.is_busy());
    }

    #[test]
    fn a_plan_that_cannot_be_published_fails_and_is_not_supervised() {
        let mut life = TaskLifecycle::new(config(), 1);
        let t0 = Instant::now();
        let id = planned_id(&life.on_instruction("go"));
        life.on_planned(&id, "plan", 3, "x".into(), t0);
        let out = life.tick(t0, true, |_| Err("writer gone".into()));
        assert!(
            matches!(&out[..], [Output::Status { state: TaskState::Failed, message, .. }] if message.contains("writer gone"))
        );
        assert!(life
            .tick(t0 + Duration::from_secs(10), true, |_| Ok(()))
            .is_empty());
    }

    #[test]
    fn a_long_instruction_and_a_full_queue_fail_at_once() {
        let mut life: TaskLifecycle<&str> = TaskLifecycle::new(config(), 1);
        let out = life.on_instruction("x".repeat(41).as_str());
        assert_eq!(states(&out)[1].1, TaskState::Failed);
        assert!(!out.iter().any(|o| matches!(o, Output::Plan { .. })));
        // One being planned plus queue_size (2) waiting; the fourth is refused.
        for i in 0..3 {
            planned_id(&life.on_instruction(&format!("go {i}")));
        }
        let out = life.on_instruction("go 3");
        assert!(
            matches!(&out[1], Output::Status { state: TaskState::Failed, message, .. } if message.contains("planner busy"))
        );
        // A planning failure frees a place.
        life.on_planning_failed("task-1-2", "no such block".into());
        planned_id(&life.on_instruction("go 4"));
    }

    #[test]
    fn a_silent_executor_fails_its_task_and_a_stop_fails_what_was_not_handed_over() {
        let mut life = TaskLifecycle::new(config(), 1);
        let t0 = Instant::now();
        let a = planned_id(&life.on_instruction("a"));
        life.on_planned(&a, "plan a", 1, "x".into(), t0);
        life.tick(t0, true, |_| Ok(()));
        life.on_task_status(&a, Some(TaskState::Executing), t0);
        let out = life.tick(t0 + Duration::from_millis(2100), true, |_| Ok(()));
        assert!(
            matches!(&out[..], [Output::Status { state: TaskState::Failed, message, .. }] if message.contains("stopped reporting"))
        );
        let b = planned_id(&life.on_instruction("b"));
        let c = planned_id(&life.on_instruction("c"));
        life.on_planned(&c, "plan c", 4, "x".into(), t0);
        let out = life.shut_down();
        let failed: Vec<_> = states(&out);
        assert_eq!(failed, [(b, TaskState::Failed), (c, TaskState::Failed)]);
    }
}
