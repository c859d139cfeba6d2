//! Per-method figures, side by side with the paper's Table 1, as JSON and markdown.

use std::fmt::Write as _;
use std::path::Path;

use serde::Serialize;

use crate::runner::{ExperimentRun, Method, TrialResult};

/// The paper's Table 1 and its training steps (Zhe, Tongji; reference/paper.txt).
#[derive(Clone, Copy, Debug, Serialize)]
pub struct PaperRow {
    pub path_length: f64,
    pub elapsed: f64,
    /// Not every method's success rate is given.
    pub success_rate: Option<f64>,
    pub training_steps: Option<u64>,
}

pub fn paper(method: Method) -> PaperRow {
    match method {
        Method::PureLlm => PaperRow {
            path_length: 1.92,
            elapsed: 25.5,
            success_rate: Some(0.82),
            training_steps: None,
        },
        Method::PureRl => PaperRow {
            path_length: 1.55,
            elapsed: 20.1,
            success_rate: None,
            training_steps: Some(1_700_000),
        },
        Method::Fusion => PaperRow {
            path_length: 1.38,
            elapsed: 16.5,
            success_rate: Some(0.93),
            training_steps: Some(380_000),
        },
    }
}

/// The experiment's targets (issue 15), on 200 scenes of a seed no test uses: fusion's
/// success, its tool path against the straight lines, its time against the
/// acceleration-aware bound; pure RL's success.
pub const TARGET_SUCCESS: f64 = 0.995;
pub const TARGET_PATH_RATIO: f64 = 1.20;
pub const TARGET_TIME_RATIO_ACCEL: f64 = 2.0;
pub const TARGET_PURE_RL_SUCCESS: f64 = 0.90;

/// Training cost of a method's policies: env steps to the 90 % / 95 % evaluation
/// thresholds, from the shipped policies' cards.
#[derive(Clone, Debug, Default, Serialize)]
pub struct TrainingCost {
    pub policies: Vec<String>,
    pub steps_to_90: Option<u64>,
    pub steps_to_95: Option<u64>,
    pub note: String,
}

#[derive(Clone, Debug, Serialize)]
pub struct Stats {
    pub mean: f64,
    pub std: f64,
    pub median: f64,
    pub max: f64,
}

impl Stats {
    fn of(values: &[f64]) -> Option<Stats> {
        if values.is_empty() {
            return None;
        }
        let n = values.len() as f64;
        let mean = values.iter().sum::<f64>() / n;
        let var = values.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / n;
        let mut sorted = values.to_vec();
        sorted.sort_by(f64::total_cmp);
        Some(Stats {
            mean,
            std: var.sqrt(),
            median: sorted[sorted.len() / 2],
            max: sorted[sorted.len() - 1],
        })
    }
}

#[derive(Clone, Debug, Serialize)]
pub struct MethodSummary {
    pub method: Method,
    pub label: String,
    pub trials: usize,
    pub successes: usize,
    pub success_rate: f64,
    /// Wilson 95 % interval of the success rate.
    pub success_interval: (f64, f64),
    pub collisions: usize,
    pub drops: usize,
    /// Control steps the collision guard scaled down, and in how many trials.
    pub guard_interventions: u64,
    pub guarded_trials: usize,
    /// Over the successful trials (a failed run's path says nothing about the method's
    /// paths), to the block's release.
    pub path_length: Option<Stats>,
    pub elapsed: Option<Stats>,
    pub path_ratio: Option<Stats>,
    pub time_ratio: Option<Stats>,
    /// Time over the acceleration-aware bound.
    pub time_ratio_accel: Option<Stats>,
    /// The whole run, return home included (successful trials).
    pub path_total: Option<Stats>,
    pub elapsed_total: Option<Stats>,
    /// Failure reasons with their counts, most frequent first.
    pub failures: Vec<(String, usize)>,
    pub training: TrainingCost,
    pub paper: PaperRow,
}

#[derive(Clone, Debug, Serialize)]
pub struct Report {
    pub summaries: Vec<MethodSummary>,
    /// Mean lower bounds over the scenarios.
    pub straight_line: f64,
    pub time_optimal: f64,
    pub time_with_acceleration: f64,
    pub fusion_targets: Option<TargetCheck>,
}

/// Each target's measured value and whether it is met; the comparisons with the other
/// methods are there when those ran.
#[derive(Clone, Debug, Serialize)]
pub struct TargetCheck {
    pub success: (f64, bool),
    pub path_ratio: (f64, bool),
    pub time_ratio_accel: (f64, bool),
    /// Fusion's and pure LLM's mean path and time (the paper's ordering: fusion better).
    pub shorter_than_pure_llm: Option<(f64, f64, bool)>,
    pub faster_than_pure_llm: Option<(f64, f64, bool)>,
    /// Fusion's and pure RL's success.
    pub more_successful_than_pure_rl: Option<(f64, f64, bool)>,
    pub pure_rl_success: Option<(f64, bool)>,
}

fn wilson(successes: usize, n: usize) -> (f64, f64) {
    if n == 0 {
        return (0.0, 1.0);
    }
    let (k, n, z) = (successes as f64, n as f64, 1.96f64);
    let p = k / n;
    let d = 1.0 + z * z / n;
    let c = (p + z * z / (2.0 * n)) / d;
    let h = z * (p * (1.0 - p) / n + z * z / (4.0 * n * n)).sqrt() / d;
    ((c - h).max(0.0), (c + h).min(1.0))
}

/// The failure's kind, for counting: numbers become `#` and parenthesised details go.
fn failure_kind(f: &str) -> String {
    let mut out = String::new();
    let mut depth = 0usize;
    let mut in_number = false;
    for c in f.chars() {
        match c {
            '(' => depth += 1,
            ')' => depth = depth.saturating_sub(1),
            _ if depth > 0 => {}
            c if c.is_ascii_digit() || (in_number && c == '.') => {
                if !in_number {
                    out.push('#');
                }
                in_number = true;
                continue;
            }
            c => out.push(c),
        }
        in_number = false;
    }
    out.split_whitespace().collect::<Vec<_>>().join(" ")
}

pub fn summarise(run: &ExperimentRun, training: impl Fn(Method) -> TrainingCost) -> Report {
    let bounds = |t: &TrialResult| &run.scenarios[t.scenario].bounds;
    let mut summaries = Vec::new();
    for &method in &run.config.methods {
        let trials: Vec<&TrialResult> = run.trials.iter().filter(|t| t.method == method).collect();
        let ok: Vec<&&TrialResult> = trials.iter().filter(|t| t.success).collect();
        let collect =
            |f: &dyn Fn(&TrialResult) -> f64| -> Vec<f64> { ok.iter().map(|t| f(t)).collect() };
        let mut failures: Vec<(String, usize)> = Vec::new();
        for t in trials.iter().filter(|t| !t.success) {
            let kind = failure_kind(&t.failure);
            match failures.iter_mut().find(|(k, _)| *k == kind) {
                Some((_, n)) => *n += 1,
                None => failures.push((kind, 1)),
            }
        }
        failures.sort_by(|a, b| b.1.cmp(&a.1).then(a.0.cmp(&b.0)));
        let successes = ok.len();
        summaries.push(MethodSummary {
            method,
            label: method.label().into(),
            trials: trials.len(),
            successes,
            success_rate: if trials.is_empty() {
                0.0
            } else {
                successes as f64 / trials.len() as f64
            },
            success_interval: wilson(successes, trials.len()),
            collisions: trials.iter().filter(|t| t.collided).count(),
            drops: trials.iter().filter(|t| t.dropped).count(),
            guard_interventions: trials.iter().map(|t| t.guard_interventions).sum(),
            guarded_trials: trials.iter().filter(|t| t.guard_interventions > 0).count(),
            path_length: Stats::of(&collect(&|t| t.path_length)),
            elapsed: Stats::of(&collect(&|t| t.elapsed)),
            path_ratio: Stats::of(&collect(&|t| t.path_length / bounds(t).straight_line)),
            time_ratio: Stats::of(&collect(&|t| t.elapsed / bounds(t).time_optimal)),
            time_ratio_accel: Stats::of(&collect(&|t| {
                t.elapsed / bounds(t).time_with_acceleration
            })),
            path_total: Stats::of(&collect(&|t| t.path_total)),
            elapsed_total: Stats::of(&collect(&|t| t.elapsed_total)),
            failures,
            training: training(method),
            paper: paper(method),
        });
    }
    let n = run.scenarios.len().max(1) as f64;
    let fusion_targets = summaries
        .iter()
        .find(|s| s.method == Method::Fusion)
        .map(|s| {
            let path = s.path_ratio.as_ref().map_or(f64::NAN, |r| r.mean);
            let accel = s.time_ratio_accel.as_ref().map_or(f64::NAN, |r| r.mean);
            let other = |m: Method| summaries.iter().find(|o| o.method == m);
            let mean = |st: &Option<Stats>| st.as_ref().map_or(f64::NAN, |r| r.mean);
            let lower = |ours: f64, theirs: f64| (ours, theirs, ours < theirs);
            let llm = other(Method::PureLlm);
            let rl = other(Method::PureRl);
            TargetCheck {
                success: (s.success_rate, s.success_rate >= TARGET_SUCCESS),
                path_ratio: (path, path <= TARGET_PATH_RATIO),
                time_ratio_accel: (accel, accel <= TARGET_TIME_RATIO_ACCEL),
                shorter_than_pure_llm: llm
                    .map(|l| lower(mean(&s.path_length), mean(&l.path_length))),
                faster_than_pure_llm: llm.map(|l| lower(mean(&s.elapsed), mean(&l.elapsed))),
                more_successful_than_pure_rl: rl.map(|r| {
                    (
                        s.success_rate,
                        r.success_rate,
                        s.success_rate > r.success_rate,
                    )
                }),
                pure_rl_success: rl
                    .map(|r| (r.success_rate, r.success_rate >= TARGET_PURE_RL_SUCCESS)),
            }
        });
    Report {
        summaries,
        straight_line: run
            .scenarios
            .iter()
            .map(|s| s.bounds.straight_line)
            .sum::<f64>()
            / n,
        time_optimal: run
            .scenarios
            .iter()
            .map(|s| s.bounds.time_optimal)
            .sum::<f64>()
            / n,
        time_with_acceleration: run
            .scenarios
            .iter()
            .map(|s| s.bounds.time_with_acceleration)
            .sum::<f64>()
            / n,
        fusion_targets,
    }
}

fn mean_or_dash(s: &Option<Stats>, digits: usize) -> String {
    s.as_ref()
        .map(|s| format!("{:.*}", digits, s.mean))
        .unwrap_or_else(|| "—".into())
}

fn steps(n: Option<u64>) -> String {
    match n {
        Some(n) if n >= 1_000_000 => format!("{:.2} M", n as f64 / 1e6),
        Some(n) => format!("{:.0} k", n as f64 / 1e3),
        None => "—".into(),
    }
}

pub fn markdown(run: &ExperimentRun, report: &Report) -> String {
    let mut s = String::new();
    let c = &run.config;
    let _ = writeln!(
        s,
        "## Table 1 in simulation: {} seeded scenes (seed {}), rapier physics\n",
        run.scenarios.len(),
        c.seed
    );
    let _ = writeln!(
        s,
        "Path and time are to the block's release in the bin, means over successful runs; ratios are to each scene's lower bounds (straight lines start → block → bin; every joint at its velocity limit; and, acceleration-aware, every joint bang-bang at its velocity and acceleration limits, at rest at the grasp and the release). Paper values in parentheses.\n"
    );
    let _ = writeln!(
        s,
        "| Method | Path (m) | Path / straight line | Time (s) | Time / time-optimal | Time / accel-aware | Success | Training steps to 95 % (90 %) |"
    );
    let _ = writeln!(s, "|---|---|---|---|---|---|---|---|");
    for m in &report.summaries {
        let p = &m.paper;
        let (lo, hi) = m.success_interval;
        let _ = writeln!(
            s,
            "| {} | {} ({:.2}) | {} | {} ({:.1}) | {} | {} | {:.1} % [{:.0}–{:.0}] ({}) | {} ({}){} |",
            m.label,
            mean_or_dash(&m.path_length, 2),
            p.path_length,
            mean_or_dash(&m.path_ratio, 2),
            mean_or_dash(&m.elapsed, 1),
            p.elapsed,
            mean_or_dash(&m.time_ratio, 2),
            mean_or_dash(&m.time_ratio_accel, 2),
            100.0 * m.success_rate,
            100.0 * lo,
            100.0 * hi,
            p.success_rate
                .map(|r| format!("{:.0} %", 100.0 * r))
                .unwrap_or_else(|| "n/a".into()),
            steps(m.training.steps_to_95),
            steps(m.training.steps_to_90),
            p.training_steps
                .map(|n| format!("; paper {}", steps(Some(n))))
                .unwrap_or_default(),
        );
    }
    let _ = writeln!(
        s,
        "| Lower bound | {:.2} | 1.00 | {:.2} ({:.2} accel-aware) | 1.00 | 1.00 | — | — |\n",
        report.straight_line, report.time_optimal, report.time_with_acceleration
    );
    if let Some(t) = &report.fusion_targets {
        let mark = |ok: bool| if ok { "met" } else { "NOT met" };
        let mut line = format!(
            "Targets: fusion success {:.1} % (≥ {:.1} %: {}), path {:.2}× straight line (≤ {:.2}×: {}), time {:.2}× acceleration-aware (≤ {:.1}×: {})",
            100.0 * t.success.0,
            100.0 * TARGET_SUCCESS,
            mark(t.success.1),
            t.path_ratio.0,
            TARGET_PATH_RATIO,
            mark(t.path_ratio.1),
            t.time_ratio_accel.0,
            TARGET_TIME_RATIO_ACCEL,
            mark(t.time_ratio_accel.1)
        );
        if let Some((ours, theirs, ok)) = t.shorter_than_pure_llm {
            let _ = write!(
                line,
                "; path {ours:.3} m against pure LLM's {theirs:.3} ({})",
                mark(ok)
            );
        }
        if let Some((ours, theirs, ok)) = t.faster_than_pure_llm {
            let _ = write!(
                line,
                ", time {ours:.2} s against {theirs:.2} ({})",
                mark(ok)
            );
        }
        if let Some((ours, theirs, ok)) = t.more_successful_than_pure_rl {
            let _ = write!(
                line,
                "; success {:.1} % against pure RL's {:.1} % ({})",
                100.0 * ours,
                100.0 * theirs,
                mark(ok)
            );
        }
        if let Some((rate, ok)) = t.pure_rl_success {
            let _ = write!(
                line,
                "; pure RL {:.1} % (≥ {:.0} %: {})",
                100.0 * rate,
                100.0 * TARGET_PURE_RL_SUCCESS,
                mark(ok)
            );
        }
        let _ = writeln!(s, "{line}.\n");
    }
    for m in report
        .summaries
        .iter()
        .filter(|m| m.method != Method::PureRl)
    {
        let _ = writeln!(
            s,
            "- {} behind sim_node's collision guard: {} physics steps scaled down, in {} of {} trials",
            m.label, m.guard_interventions, m.guarded_trials, m.trials
        );
    }
    for m in &report.summaries {
        if m.failures.is_empty() {
            continue;
        }
        let list: Vec<String> = m
            .failures
            .iter()
            .map(|(k, n)| format!("{k} ×{n}"))
            .collect();
        let _ = writeln!(s, "- {} failures: {}", m.label, list.join("; "));
    }
    for m in &report.summaries {
        if !m.training.note.is_empty() {
            let _ = writeln!(s, "- {} training: {}", m.label, m.training.note);
        }
    }
    s
}

pub fn write_json(path: &Path, run: &ExperimentRun, report: &Report) -> std::io::Result<()> {
    #[derive(Serialize)]
    struct Out<'a> {
        report: &'a Report,
        run: &'a ExperimentRun,
    }
    let text = serde_json::to_string_pretty(&Out { report, run }).map_err(std::io::Error::other)?;
    std::fs::write(path, text)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn wilson_interval_brackets_the_rate() {
        let (lo, hi) = wilson(93, 100);
        assert!(
            lo < 0.93 && hi > 0.93 && lo > 0.85 && hi < 0.97,
            "{lo} {hi}"
        );
        assert_eq!(wilson(0, 0), (0.0, 1.0));
    }

    #[test]
    fn failures_group_by_kind() {
        assert_eq!(
            failure_kind("dropped: block at (0.1, 0.2, 0.0)"),
            "dropped: block at"
        );
        assert_eq!(
            failure_kind("collision: link4 touched pillar_1"),
            "collision: link# touched pillar_#"
        );
        assert_eq!(
            failure_kind("sub-goal 2: did not reach the target within 10.0 s (distance 0.034 m) (no contacts)"),
            "sub-goal #: did not reach the target within # s"
        );
    }
}
