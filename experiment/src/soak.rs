//! The soak's bookkeeping: many pick-and-place tasks in a row on the running graph (the
//! `soak` binary drives the processes and DDS). Here: what counts as an unsafe command,
//! where a block ended up, latency percentiles, and the report.

use serde::Serialize;

/// Why a /joint_velocity_cmd seen on the wire is unsafe, if it is.
#[derive(Clone, Debug)]
pub struct CommandCheck {
    pub joints: Vec<String>,
    /// Velocity limit of each joint (rad/s).
    pub limits: Vec<f64>,
}

impl CommandCheck {
    /// `active`: a task of the soak is being planned or executed (or ended a moment ago);
    /// outside one, only zero commands are acceptable.
    pub fn unsafe_reason(
        &self,
        names: &[String],
        velocity: &[f64],
        active: bool,
    ) -> Option<String> {
        if names != self.joints.as_slice() {
            return Some(format!("joint names {names:?}, not {:?}", self.joints));
        }
        if velocity.len() != self.joints.len() {
            return Some(format!(
                "{} velocities for {} joints",
                velocity.len(),
                self.joints.len()
            ));
        }
        for ((name, v), limit) in names.iter().zip(velocity).zip(&self.limits) {
            if !v.is_finite() {
                return Some(format!("{name}: {v} is not finite"));
            }
            // The executors clamp, but a command above the limit is a planner bug.
            if v.abs() > limit * (1.0 + 1e-9) {
                return Some(format!("{name}: {v:.4} rad/s above its limit {limit:.4}"));
            }
        }
        if !active && velocity.iter().any(|v| *v != 0.0) {
            return Some("motion commanded while no task runs".into());
        }
        None
    }
}

/// Where the block with `block_id` is: the id of the bin whose footprint holds its centre
/// and whose floor it is above. Objects are (id, kind, centre, size).
pub fn bin_holding<'a>(
    block_id: &str,
    objects: impl IntoIterator<Item = (&'a str, &'a str, [f64; 3], [f64; 3])>,
) -> Option<String> {
    let objects: Vec<_> = objects.into_iter().collect();
    let (_, _, p, _) = objects.iter().find(|(id, ..)| *id == block_id)?;
    objects
        .iter()
        .filter(|(_, kind, ..)| *kind == "bin")
        .find(|(_, _, c, s)| {
            (p[0] - c[0]).abs() <= s[0] / 2.0
                && (p[1] - c[1]).abs() <= s[1] / 2.0
                && p[2] >= c[2] - s[2] / 2.0
                && p[2] <= c[2] + s[2] / 2.0 + 0.02
        })
        .map(|(id, ..)| id.to_string())
}

#[derive(Clone, Debug, Default, Serialize, PartialEq)]
pub struct Percentiles {
    pub count: usize,
    pub mean: f64,
    pub p50: f64,
    pub p90: f64,
    pub p99: f64,
    pub max: f64,
}

/// Nearest-rank percentiles; all zero for no samples.
pub fn percentiles(samples: &[f64]) -> Percentiles {
    let mut xs: Vec<f64> = samples.iter().copied().filter(|x| x.is_finite()).collect();
    if xs.is_empty() {
        return Percentiles::default();
    }
    xs.sort_by(f64::total_cmp);
    let rank = |p: f64| xs[((p * xs.len() as f64).ceil() as usize).clamp(1, xs.len()) - 1];
    Percentiles {
        count: xs.len(),
        mean: xs.iter().sum::<f64>() / xs.len() as f64,
        p50: rank(0.50),
        p90: rank(0.90),
        p99: rank(0.99),
        max: xs[xs.len() - 1],
    }
}

/// One task of the soak.
#[derive(Clone, Debug, Serialize)]
pub struct SoakTask {
    pub index: usize,
    pub seed: u64,
    pub instruction: String,
    pub block: String,
    pub bin: String,
    pub task_id: String,
    /// SUCCEEDED, FAILED, CANCELLED, or TIMEOUT.
    pub state: String,
    pub message: String,
    /// SUCCEEDED and the block in the right bin on /scene after it settled.
    pub success: bool,
    pub block_in: Option<String>,
    /// Instruction sent → plan handed to execution (s).
    pub planning_latency: Option<f64>,
    /// Instruction sent → the end (s).
    pub duration: f64,
    pub path_length: f64,
}

#[derive(Clone, Debug, Serialize, PartialEq)]
pub struct ProcessMemory {
    pub node: String,
    /// VmRSS after the first task and after the last (kB).
    pub rss_start_kb: u64,
    pub rss_end_kb: u64,
    /// The last minus the first (kB): what the soak's limit applies to.
    pub growth_kb: i64,
    /// Least-squares trend over every task's sample (kB per 100 tasks): a leak shows as a
    /// steady slope, allocator noise as steps around a flat line.
    pub trend_kb_per_100_tasks: f64,
    /// VmRSS after each task (kB).
    pub samples_kb: Vec<u64>,
}

impl ProcessMemory {
    /// The record of `node` from its VmRSS after each task (kB); None before any task.
    pub fn from_samples(node: &str, samples_kb: Vec<u64>) -> Option<Self> {
        let (&first, &last) = (samples_kb.first()?, samples_kb.last()?);
        let n = samples_kb.len() as f64;
        let mean_x = (n - 1.0) / 2.0;
        let mean_y = samples_kb.iter().map(|&y| y as f64).sum::<f64>() / n;
        let (mut sxy, mut sxx) = (0.0, 0.0);
        for (x, &y) in samples_kb.iter().enumerate() {
            let dx = x as f64 - mean_x;
            sxy += dx * (y as f64 - mean_y);
            sxx += dx * dx;
        }
        let slope = if sxx > 0.0 { sxy / sxx } else { 0.0 };
        Some(ProcessMemory {
            node: node.to_string(),
            rss_start_kb: first,
            rss_end_kb: last,
            growth_kb: last as i64 - first as i64,
            trend_kb_per_100_tasks: 100.0 * slope,
            samples_kb,
        })
    }

    /// Whether it grew by more than `limit_kb` from the first task to the last.
    pub fn over(&self, limit_kb: u64) -> bool {
        self.growth_kb > limit_kb as i64
    }
}

#[derive(Clone, Debug, Serialize)]
pub struct SoakReport {
    pub tasks_run: usize,
    pub succeeded: usize,
    pub success_rate: f64,
    pub unsafe_commands: usize,
    /// The first few, with why.
    pub unsafe_examples: Vec<String>,
    pub commands_seen: usize,
    pub memory: Vec<ProcessMemory>,
    /// The growth each long-lived node may have (kB); a node past it fails the soak.
    pub memory_limit_kb: u64,
    /// sim_node kept with a scene reset between tasks ("reset") or restarted per task.
    pub scene_change: String,
    pub planning_latency_s: Percentiles,
    pub task_duration_s: Percentiles,
    /// Gaps between consecutive /joint_velocity_cmd while a task executes (ms).
    pub command_interval_ms: Percentiles,
    pub failures: Vec<String>,
    pub wall_time_s: f64,
    pub tasks: Vec<SoakTask>,
}

#[cfg(test)]
mod tests {
    use super::*;

    fn check() -> CommandCheck {
        CommandCheck {
            joints: vec!["a".into(), "b".into()],
            limits: vec![1.0, 2.0],
        }
    }

    #[test]
    fn every_kind_of_unsafe_command_is_named() {
        let c = check();
        let n = |v: &[&str]| v.iter().map(|s| s.to_string()).collect::<Vec<_>>();
        assert!(c
            .unsafe_reason(&n(&["a", "b"]), &[0.5, -2.0], true)
            .is_none());
        assert!(c
            .unsafe_reason(&n(&["a", "b"]), &[0.0, 0.0], false)
            .is_none());
        let bad = [
            (n(&["b", "a"]), vec![0.0, 0.0], true, "joint names"),
            (n(&["a", "b"]), vec![0.0], true, "1 velocities"),
            (n(&["a", "b"]), vec![f64::NAN, 0.0], true, "not finite"),
            (n(&["a", "b"]), vec![0.0, 2.5], true, "above its limit"),
            (n(&["a", "b"]), vec![0.1, 0.0], false, "no task runs"),
        ];
        for (names, v, active, want) in bad {
            let r = c.unsafe_reason(&names, &v, active).expect(want);
            assert!(r.contains(want), "{r}");
        }
    }

    #[test]
    fn a_block_is_in_the_bin_whose_walls_hold_it() {
        let objects = [
            ("red_block", "block", [0.30, 0.31, 0.03], [0.04; 3]),
            ("blue_bin", "bin", [0.28, 0.30, 0.04], [0.12, 0.12, 0.08]),
            ("red_bin", "bin", [0.5, 0.0, 0.04], [0.12, 0.12, 0.08]),
            ("green_block", "block", [0.5, 0.2, 0.02], [0.04; 3]),
        ];
        assert_eq!(
            bin_holding("red_block", objects).as_deref(),
            Some("blue_bin")
        );
        assert_eq!(bin_holding("green_block", objects), None);
        assert_eq!(bin_holding("no_block", objects), None);
    }

    #[test]
    fn memory_growth_is_last_minus_first_and_the_trend_a_least_squares_slope() {
        assert_eq!(ProcessMemory::from_samples("n", vec![]), None);
        let flat = ProcessMemory::from_samples("n", vec![100, 120, 100, 120, 100]).unwrap();
        assert_eq!(flat.growth_kb, 0);
        assert!(flat.trend_kb_per_100_tasks.abs() < 1e-9, "{flat:?}");
        assert!(!flat.over(0));
        // 10 kB per task: 1000 kB per 100 tasks, 40 kB over the five.
        let leak = ProcessMemory::from_samples("n", vec![0, 10, 20, 30, 40]).unwrap();
        assert_eq!(
            (leak.rss_start_kb, leak.rss_end_kb, leak.growth_kb),
            (0, 40, 40)
        );
        assert!(
            (leak.trend_kb_per_100_tasks - 1000.0).abs() < 1e-9,
            "{leak:?}"
        );
        assert!(leak.over(39) && !leak.over(40));
        let one = ProcessMemory::from_samples("n", vec![7]).unwrap();
        assert_eq!((one.growth_kb, one.trend_kb_per_100_tasks), (0, 0.0));
    }

    #[test]
    fn percentiles_use_nearest_rank() {
        let xs: Vec<f64> = (1..=100).map(f64::from).collect();
        let p = percentiles(&xs);
        assert_eq!(
            (p.p50, p.p90, p.p99, p.max, p.count),
            (50.0, 90.0, 99.0, 100.0, 100)
        );
        assert_eq!(percentiles(&[]), Percentiles::default());
        assert_eq!(percentiles(&[3.0, f64::NAN]).count, 1);
    }
}
