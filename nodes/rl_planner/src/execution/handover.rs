//! Taking a plan once. The same plan can reach /subgoals more than once: task_planner
//! re-sends a plan until the executor acknowledges it (a first copy can be lost while a
//! secured participant is still exchanging keys), and `ros2 topic pub` repeats its message
//! at 1 Hz. A new plan pre-empts the running one, so executing every copy would restart a
//! task mid-motion; each task id is taken once and its later copies are ignored.

use std::collections::{HashSet, VecDeque};

/// The task ids this executor has already taken, the most recent `capacity` of them.
#[derive(Debug)]
pub struct TakenTasks {
    capacity: usize,
    order: VecDeque<String>,
    ids: HashSet<String>,
}

impl TakenTasks {
    /// Remembers the last `capacity` task ids (at least one). A copy of a task arriving
    /// after `capacity` newer tasks would be taken again: the re-sends of a hand-over last
    /// seconds, so a few hundred is ample.
    pub fn new(capacity: usize) -> Self {
        TakenTasks {
            capacity: capacity.max(1),
            order: VecDeque::new(),
            ids: HashSet::new(),
        }
    }

    /// Whether a plan for `task_id` is the first one seen (it is then remembered). An empty
    /// id is never remembered: such a plan is refused by the checker, every time.
    pub fn take(&mut self, task_id: &str) -> bool {
        if task_id.is_empty() {
            return true;
        }
        if self.ids.contains(task_id) {
            return false;
        }
        if self.order.len() == self.capacity {
            if let Some(old) = self.order.pop_front() {
                self.ids.remove(&old);
            }
        }
        self.order.push_back(task_id.to_string());
        self.ids.insert(task_id.to_string());
        true
    }

    /// How many ids are remembered.
    pub fn len(&self) -> usize {
        self.order.len()
    }

    pub fn is_empty(&self) -> bool {
        self.order.is_empty()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_repeated_plan_is_taken_once() {
        let mut t = TakenTasks::new(8);
        assert!(t.take("task-1"));
        assert!(!t.take("task-1"));
        assert!(t.take("task-2"));
        assert!(!t.take("task-1"));
        assert_eq!(t.len(), 2);
    }

    #[test]
    fn plans_without_an_id_are_always_passed_on_to_be_refused() {
        let mut t = TakenTasks::new(8);
        assert!(t.take(""));
        assert!(t.take(""));
        assert!(t.is_empty());
    }

    #[test]
    fn memory_is_bounded_and_forgets_the_oldest_first() {
        let mut t = TakenTasks::new(3);
        for id in ["a", "b", "c", "d"] {
            assert!(t.take(id));
        }
        assert_eq!(t.len(), 3);
        assert!(t.take("a"), "the oldest was forgotten");
        assert!(!t.take("d"), "a recent one is still known");
        assert_eq!(t.len(), 3);
    }
}
