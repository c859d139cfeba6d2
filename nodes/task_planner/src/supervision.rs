//! Watching the tasks handed to execution. Once a plan is on /subgoals, only the executor
//! (rl_planner) reports on the task, and it repeats its status while a task runs. An
//! executor killed mid-motion says nothing at all: without this watch its task would stay
//! EXECUTING forever. (Its arm is stopped by the arm's own command watchdog; this is about
//! telling the operator.)
//!
//! A plan can also be lost on the way: /subgoals is volatile, and a writer can count an
//! executor as matched before a secured reader can decrypt what it sends. Until the executor
//! first reports on the task, the plan is re-sent every `resend_period`; the executor takes
//! each task id once (`rl_planner::execution::TakenTasks`), so a copy never restarts a task.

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
    /// How many times the plan was sent.
    pub sends: u32,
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
                "the executor (rl_planner) never acknowledged the plan within {:.1} s (sent {} \
                 time{}): it was lost on the way or the executor is gone; nothing was executed",
                self.silent_for.as_secs_f64(),
                self.sends,
                if self.sends == 1 { "" } else { "s" }
            )
        }
    }
}

/// What is known of one handed-over task, and its plan (to send again).
#[derive(Clone, Debug)]
struct Watch<P> {
    plan: P,
    /// When the executor last reported on it (when it was first sent, before that).
    last_heard: Instant,
    acknowledged: bool,
    last_sent: Instant,
    sends: u32,
}

/// Tasks handed to an executor and not yet finished, with when each was last heard of;
/// `P` is what is sent to the executor (the node's SubgoalArray).
#[derive(Debug)]
pub struct ExecutionSupervisor<P = ()> {
    silence_timeout: Duration,
    resend_period: Option<Duration>,
    watched: BTreeMap<String, Watch<P>>,
}

impl<P> ExecutionSupervisor<P> {
    /// `silence_timeout` must exceed the executor's status period by a safe margin. Plans
    /// are sent once; see [`ExecutionSupervisor::resending_every`].
    pub fn new(silence_timeout: Duration) -> Self {
        ExecutionSupervisor {
            silence_timeout,
            resend_period: None,
            watched: BTreeMap::new(),
        }
    }

    /// Re-send an unacknowledged plan every `period` until the executor reports on it or
    /// the silence timeout ends the task. A zero period means never.
    pub fn resending_every(mut self, period: Duration) -> Self {
        self.resend_period = (!period.is_zero()).then_some(period);
        self
    }

    /// The plan of `task_id` was published to the executor at `now`.
    pub fn handed(&mut self, task_id: &str, plan: P, now: Instant) {
        self.watched.insert(
            task_id.to_string(),
            Watch {
                plan,
                last_heard: now,
                acknowledged: false,
                last_sent: now,
                sends: 1,
            },
        );
    }

    /// A status from the executor; `finished` when it is SUCCEEDED, FAILED or CANCELLED.
    /// Statuses of tasks not handed over (or already finished) are ignored.
    pub fn on_executor_status(&mut self, task_id: &str, finished: bool, now: Instant) {
        if finished {
            self.watched.remove(task_id);
        } else if let Some(w) = self.watched.get_mut(task_id) {
            w.last_heard = now;
            w.acknowledged = true;
        }
    }

    /// Stops watching `task_id` (it was cancelled here): no re-sends, no silence failure.
    pub fn forget(&mut self, task_id: &str) {
        self.watched.remove(task_id);
    }

    /// Whether the executor has not yet reported on `task_id` (handed over, not finished).
    pub fn awaits_acknowledgement(&self, task_id: &str) -> bool {
        self.watched.get(task_id).is_some_and(|w| !w.acknowledged)
    }

    /// The unacknowledged tasks whose plan is due to be sent again at `now`, with their
    /// plans; each is counted as sent.
    pub fn due_for_resend(&mut self, now: Instant) -> Vec<(&str, &P)> {
        let Some(period) = self.resend_period else {
            return Vec::new();
        };
        let mut due = Vec::new();
        for (id, w) in self.watched.iter_mut() {
            if !w.acknowledged && now.saturating_duration_since(w.last_sent) >= period {
                w.last_sent = now;
                w.sends += 1;
                due.push((id.as_str(), &w.plan));
            }
        }
        due
    }

    /// Tasks silent for longer than the timeout; they are no longer watched.
    pub fn silent(&mut self, now: Instant) -> Vec<SilentExecutor> {
        let timeout = self.silence_timeout;
        let lost: Vec<SilentExecutor> = self
            .watched
            .iter()
            .filter_map(|(id, w)| {
                let silent_for = now.saturating_duration_since(w.last_heard);
                (silent_for > timeout).then(|| SilentExecutor {
                    task_id: id.clone(),
                    silent_for,
                    acknowledged: w.acknowledged,
                    sends: w.sends,
                })
            })
            .collect();
        for l in &lost {
            self.watched.remove(&l.task_id);
        }
        lost
    }

    /// How many tasks are being watched.
    pub fn len(&self) -> usize {
        self.watched.len()
    }

    pub fn is_empty(&self) -> bool {
        self.watched.is_empty()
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
        s.handed("a", (), t0);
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
        s.handed("a", (), t0);
        s.handed("b", (), t0);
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
        s.handed("a", (), t0);
        s.on_executor_status("a", true, t0);
        s.on_executor_status("stranger", false, t0);
        assert!(s.is_empty());
        assert!(s.silent(t0 + 5 * S).is_empty());
    }

    #[test]
    fn an_unacknowledged_plan_is_resent_each_period_until_the_executor_reports() {
        let t0 = Instant::now();
        let ms = Duration::from_millis;
        let mut s = ExecutionSupervisor::new(2 * S).resending_every(ms(500));
        s.handed("a", (), t0);
        assert!(s.due_for_resend(t0 + ms(499)).is_empty());
        assert_eq!(s.due_for_resend(t0 + ms(500)), vec![("a", &())]);
        assert!(
            s.due_for_resend(t0 + ms(600)).is_empty(),
            "counted from the last send"
        );
        assert_eq!(s.due_for_resend(t0 + ms(1000)), vec![("a", &())]);
        assert!(s.awaits_acknowledgement("a"));
        s.on_executor_status("a", false, t0 + ms(1100));
        assert!(!s.awaits_acknowledgement("a"));
        assert!(
            s.due_for_resend(t0 + 10 * S).is_empty(),
            "acknowledged: never again"
        );
    }

    #[test]
    fn a_plan_never_acknowledged_fails_with_the_number_of_sends() {
        let t0 = Instant::now();
        let ms = Duration::from_millis;
        let mut s = ExecutionSupervisor::new(2 * S).resending_every(ms(500));
        s.handed("a", (), t0);
        for k in 1..=4 {
            s.due_for_resend(t0 + k * ms(500));
        }
        let lost = s.silent(t0 + ms(2100));
        assert_eq!(lost.len(), 1);
        assert_eq!(lost[0].sends, 5);
        assert!(
            lost[0].reason().contains("sent 5 times"),
            "{}",
            lost[0].reason()
        );
        assert!(!s.awaits_acknowledgement("a"));
    }

    #[test]
    fn without_a_resend_period_a_plan_is_sent_once() {
        let t0 = Instant::now();
        let mut s = ExecutionSupervisor::new(2 * S).resending_every(Duration::ZERO);
        s.handed("a", (), t0);
        assert!(s.due_for_resend(t0 + 5 * S).is_empty());
        assert!(s.silent(t0 + 3 * S)[0].reason().contains("sent 1 time)"));
    }
}
