//! Watching the tasks handed to execution. Once a plan is on /subgoals, only the executor
//! (rl_planner) reports on the task, and it repeats its status while a task runs. An
//! executor killed mid-motion says nothing at all: without this watch its task would stay
//! EXECUTING forever. (Its arm is stopped by the arm's own command watchdog; this is about
//! telling the operator.)

use std::collections::BTreeMap;
use std::time::{Duration, Instant};

/// A handed-over task the executor stopped reporting on.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct SilentExecutor {
    pub task_id: String,
    /// How long nothing was heard about the task.
    pub silent_for: Duration,
    /// Whether the executor ever reported on it (it may never have received the plan).
    pub acknowledged: bool,
}

impl SilentExecutor {
    /// The /task_status message for it.
    pub fn reason(&self) -> String {
        if self.acknowledged {
            format!(
                "the executor (rl_planner) stopped reporting on this task: nothing for {:.1} s; \
                 it is presumed lost (the arm stops on its command watchdog; an executor that \
                 is only late ends the task when it sees this)",
                self.silent_for.as_secs_f64()
            )
        } else {
            format!(
                "the executor (rl_planner) never acknowledged the plan within {:.1} s: it was \
                 lost on the way or the executor is gone; nothing was executed",
                self.silent_for.as_secs_f64()
            )
        }
    }
}

/// Tasks handed to an executor and not yet finished, with when each was last heard of.
#[derive(Debug)]
pub struct ExecutionSupervisor {
    silence_timeout: Duration,
    /// Task → when it was last heard of, and whether the executor ever spoke of it.
    last_heard: BTreeMap<String, (Instant, bool)>,
}

impl ExecutionSupervisor {
    /// `silence_timeout` must exceed the executor's status period by a safe margin.
    pub fn new(silence_timeout: Duration) -> Self {
        ExecutionSupervisor {
            silence_timeout,
            last_heard: BTreeMap::new(),
        }
    }

    /// The plan of `task_id` was published to the executor at `now`.
    pub fn handed(&mut self, task_id: &str, now: Instant) {
        self.last_heard.insert(task_id.to_string(), (now, false));
    }

    /// A status from the executor; `finished` when it is SUCCEEDED, FAILED or CANCELLED.
    /// Statuses of tasks not handed over (or already finished) are ignored.
    pub fn on_executor_status(&mut self, task_id: &str, finished: bool, now: Instant) {
        if finished {
            self.last_heard.remove(task_id);
        } else if let Some(t) = self.last_heard.get_mut(task_id) {
            *t = (now, true);
        }
    }

    /// Tasks silent for longer than the timeout; they are no longer watched.
    pub fn silent(&mut self, now: Instant) -> Vec<SilentExecutor> {
        let timeout = self.silence_timeout;
        let lost: Vec<SilentExecutor> = self
            .last_heard
            .iter()
            .filter_map(|(id, (t, acknowledged))| {
                let silent_for = now.saturating_duration_since(*t);
                (silent_for > timeout).then(|| SilentExecutor {
                    task_id: id.clone(),
                    silent_for,
                    acknowledged: *acknowledged,
                })
            })
            .collect();
        for l in &lost {
            self.last_heard.remove(&l.task_id);
        }
        lost
    }

    /// How many tasks are being watched.
    pub fn len(&self) -> usize {
        self.last_heard.len()
    }

    pub fn is_empty(&self) -> bool {
        self.last_heard.is_empty()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const S: Duration = Duration::from_secs(1);

    #[test]
    fn a_task_the_executor_keeps_reporting_on_is_never_declared_lost() {
        let t0 = Instant::now();
        let mut s = ExecutionSupervisor::new(2 * S);
        s.handed("a", t0);
        for k in 1..10 {
            s.on_executor_status("a", false, t0 + k * S);
            assert!(s.silent(t0 + k * S + S).is_empty());
        }
        assert_eq!(s.len(), 1);
    }

    #[test]
    fn a_silent_task_is_reported_once_with_how_long_it_was_silent() {
        let t0 = Instant::now();
        let mut s = ExecutionSupervisor::new(2 * S);
        s.handed("a", t0);
        s.handed("b", t0);
        s.on_executor_status("b", false, t0 + S);
        let lost = s.silent(t0 + 2 * S + Duration::from_millis(500));
        assert_eq!(lost.len(), 1);
        assert_eq!(lost[0].task_id, "a");
        assert_eq!(lost[0].silent_for, 2 * S + Duration::from_millis(500));
        assert!(
            lost[0].reason().contains("never acknowledged"),
            "{}",
            lost[0].reason()
        );
        assert!(lost[0].reason().contains("2.5 s"), "{}", lost[0].reason());
        let b = s.silent(t0 + 10 * S);
        assert_eq!(b.len(), 1);
        assert!(b[0].acknowledged && b[0].reason().contains("stopped reporting"));
        assert!(s.is_empty());
    }

    #[test]
    fn a_finished_task_and_unknown_tasks_are_not_watched() {
        let t0 = Instant::now();
        let mut s = ExecutionSupervisor::new(S);
        s.handed("a", t0);
        s.on_executor_status("a", true, t0);
        s.on_executor_status("stranger", false, t0);
        assert!(s.is_empty());
        assert!(s.silent(t0 + 5 * S).is_empty());
    }
}
