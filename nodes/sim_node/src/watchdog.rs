//! The command watchdog: when no valid command has arrived for `timeout`, the arm is
//! brought to rest. Refused commands do not feed it.

#[derive(Debug, Clone)]
pub struct Watchdog {
    timeout: f64,
    last_feed: Option<f64>,
    tripped: bool,
}

/// What the watchdog says at a moment.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum WatchdogState {
    /// No command yet since start (the arm is at rest).
    Idle,
    /// Commands are arriving in time.
    Fed,
    /// Commands stopped: it just tripped (reported once).
    JustTripped,
    /// Still tripped.
    Tripped,
}

impl Watchdog {
    pub fn new(timeout: f64) -> Self {
        Watchdog {
            timeout,
            last_feed: None,
            tripped: false,
        }
    }

    pub fn timeout(&self) -> f64 {
        self.timeout
    }

    pub fn feed(&mut self, now: f64) {
        self.last_feed = Some(now);
        self.tripped = false;
    }

    pub fn check(&mut self, now: f64) -> WatchdogState {
        match self.last_feed {
            None => WatchdogState::Idle,
            Some(t) if now - t <= self.timeout => WatchdogState::Fed,
            Some(_) if self.tripped => WatchdogState::Tripped,
            Some(_) => {
                self.tripped = true;
                WatchdogState::JustTripped
            }
        }
    }

    /// Whether a command came within the timeout before `now` (without tripping).
    pub fn is_fed(&self, now: f64) -> bool {
        self.last_feed.is_some_and(|t| now - t <= self.timeout)
    }

    /// Whether the last command may still drive the arm at `now`.
    pub fn allows_motion(&mut self, now: f64) -> bool {
        self.check(now) == WatchdogState::Fed
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn trips_once_after_the_timeout_and_recovers_on_feed() {
        let mut w = Watchdog::new(0.1);
        assert_eq!(w.check(0.0), WatchdogState::Idle);
        w.feed(1.0);
        assert_eq!(w.check(1.05), WatchdogState::Fed);
        assert_eq!(w.check(1.099), WatchdogState::Fed);
        assert_eq!(w.check(1.11), WatchdogState::JustTripped);
        assert_eq!(w.check(1.5), WatchdogState::Tripped);
        assert!(!w.allows_motion(1.6));
        w.feed(2.0);
        assert!(w.allows_motion(2.05));
    }
}
