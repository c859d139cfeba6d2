//! Training benchmark: PPO on the kinematic GBT-C5A against the SB3 + PyBullet baseline,
//! side by side in one run (this machine is shared; compare the ratios), and the policy's
//! single-observation inference latency.
//!
//!   cargo bench --workspace --profile dev --bench training
//!
//! Environment: BENCH_CONFIG (default params/training/reach_fast.yaml, the shipped recipe; several, comma-separated, share one baseline run), BENCH_SEEDS (default "1"), BENCH_MAX_STEPS (default: the config's budget),
//! BENCH_BASELINE=0 skips the baseline, BASELINE_ARGS adds to `run.sh train`,
//! ARM_PLANNER_BASELINE_DIR names the baseline's folder (the one holding run.sh; unset:
//! the baseline is skipped).

use std::path::PathBuf;
use std::process::Command;
use std::time::Instant;

use arm_model::RobotModel;
use rl_planner::ActorCritic;
use rl_training::training::train;
use rl_training::ReachTrainingConfig as TrainingConfig;

fn repo() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../..")
}

fn percentile(sorted: &[f64], p: f64) -> f64 {
    sorted[((sorted.len() - 1) as f64 * p).round() as usize]
}

fn main() {
    let model =
        RobotModel::from_urdf_file(arm_cell::AssetRoot::locate().unwrap().urdf()).expect("URDF");
    let seeds: Vec<u64> = std::env::var("BENCH_SEEDS")
        .unwrap_or_else(|_| "1".into())
        .split(',')
        .map(|s| {
            s.trim()
                .parse()
                .expect("BENCH_SEEDS: comma-separated integers")
        })
        .collect();
    // Several configs (comma-separated) run in the same session as the one baseline run,
    // so every ratio below is side by side.
    let config_paths: Vec<PathBuf> = std::env::var("BENCH_CONFIG")
        .map(|v| {
            // cargo bench runs in the crate's folder: relative paths are from the repository.
            v.split(',').map(|p| repo().join(p.trim())).collect()
        })
        .unwrap_or_else(|_| vec![repo().join("params/training/reach_fast.yaml")]);
    let mut ours = Vec::new();
    let mut max_steps = 0;
    for config_path in &config_paths {
        let base = TrainingConfig::from_yaml_file(config_path).expect("training config");
        // The config's budget also sets the learning-rate schedule: keep it unless asked.
        let budget: u64 = std::env::var("BENCH_MAX_STEPS")
            .ok()
            .and_then(|v| v.parse().ok())
            .unwrap_or(base.total_steps);
        max_steps = max_steps.max(budget);
        let label = config_path
            .file_stem()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_default();
        println!(
            "== ours: PPO (tch) on the kinematic GBT-C5A, {}",
            config_path.display()
        );
        println!(
            "   evaluation: every {} steps, {} deterministic episodes (the baseline's protocol)",
            base.evaluation.every, base.evaluation.episodes
        );
        for &seed in &seeds {
            let mut c = base.clone();
            c.seed = seed;
            c.total_steps = budget;
            c.evaluation.stop_at_success = Some(0.95);
            let cpu0 = cpu_seconds();
            let t = Instant::now();
            let o = train(&c, &model, |_| {}, |_, _| {}).expect("training");
            let wall = t.elapsed().as_secs_f64();
            let cpu = cpu_seconds() - cpu0;
            let at = |th: f64| {
                o.reached
                    .iter()
                    .find(|r| r.success == th)
                    .map(|r| (r.env_steps, r.wall_s))
            };
            let train_sps = o.env_steps as f64 / (wall - o.evaluation_s);
            println!(
                "   seed {seed}: steps/s {:.0} (training only), to 90%: {}, to 95%: {}, final success {:.2}, cpu-ms/step {:.3}",
                train_sps,
                fmt(at(0.90)),
                fmt(at(0.95)),
                o.evaluations.last().map(|e| e.success_rate).unwrap_or(0.0),
                1000.0 * cpu / o.env_steps as f64
            );
            // Where the time went: the parts of every iteration, and evaluation.
            let part =
                |f: fn(&rl_training::UpdateStats) -> f64| o.updates.iter().map(f).sum::<f64>();
            let (env_s, sampling_s, update_s) = (
                part(|u| u.environment_s),
                part(|u| u.sampling_s),
                part(|u| u.update_s),
            );
            let share = |x: f64| 100.0 * x / wall;
            println!(
                "      time: environments {env_s:.1} s ({:.0} %), sampling and advantages {sampling_s:.1} s ({:.0} %), PPO epochs {update_s:.1} s ({:.0} %), evaluation {:.1} s ({:.0} %)",
                share(env_s),
                share(sampling_s),
                share(update_s),
                o.evaluation_s,
                share(o.evaluation_s)
            );
            ours.push((
                format!("{label} seed {seed}"),
                train_sps,
                at(0.90),
                at(0.95),
            ));
        }
    }

    println!("== inference: one observation through the shipped reach policy");
    let policy =
        ActorCritic::load_with_card(&model, &repo().join("assets/policies/reach.safetensors"))
            .expect("shipped policy");
    tch::set_num_threads(1);
    let obs: Vec<f32> = vec![
        -0.31, 1.87, -1.97, 1.67, -1.57, -0.27, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.40, 0.0, 0.35, 0.5,
        -0.15, 0.2,
    ];
    for _ in 0..200 {
        policy.act(&obs).unwrap();
    }
    let mut lat: Vec<f64> = (0..10_000)
        .map(|_| {
            let t = Instant::now();
            std::hint::black_box(policy.act(std::hint::black_box(&obs)).unwrap());
            t.elapsed().as_secs_f64() * 1e6
        })
        .collect();
    lat.sort_by(f64::total_cmp);
    println!(
        "   act(): median {:.1} µs, p99 {:.1} µs, max {:.1} µs over {} calls (target p99 ≤ 1000 µs)",
        percentile(&lat, 0.5),
        percentile(&lat, 0.99),
        lat[lat.len() - 1],
        lat.len()
    );

    if std::env::var("BENCH_BASELINE").as_deref() == Ok("0") {
        return;
    }
    let Some(dir) = std::env::var_os("ARM_PLANNER_BASELINE_DIR").map(PathBuf::from) else {
        println!("== baseline: ARM_PLANNER_BASELINE_DIR is not set (the folder with the SB3 + PyBullet run.sh), skipped");
        return;
    };
    println!(
        "== baseline: SB3 PPO (defaults) on PyBullet, {}/run.sh train",
        dir.display()
    );
    let extra = std::env::var("BASELINE_ARGS").unwrap_or_default();
    let out = Command::new("bash")
        .arg(dir.join("run.sh"))
        .arg("train")
        .args([
            "--max-steps",
            &max_steps.max(500_000).to_string(),
            "--max-wall",
            "1500",
        ])
        .args(extra.split_whitespace())
        .output()
        .expect("running the baseline");
    let stdout = String::from_utf8_lossy(&out.stdout);
    let Some(json) = stdout
        .lines()
        .find_map(|l| serde_json::from_str::<serde_json::Value>(l).ok())
    else {
        println!(
            "   baseline gave no result: {}",
            String::from_utf8_lossy(&out.stderr)
                .lines()
                .last()
                .unwrap_or("")
        );
        return;
    };
    let b_sps = json["steps_per_s"].as_f64().unwrap_or(f64::NAN);
    let b_steps = json["steps_to_90"].as_u64();
    let b_wall = json["wall_s_to_90"].as_f64();
    println!(
        "   seed {}: steps/s {:.0}, to 90%: {} steps in {} s, env {}",
        json["seed"],
        b_sps,
        b_steps
            .map(|s| s.to_string())
            .unwrap_or("not reached".into()),
        b_wall.map(|w| format!("{w:.1}")).unwrap_or("-".into()),
        json["env"]
    );
    println!("== ratios (ours / baseline; >1 means ours is faster)");
    for (run, sps, at90, _) in &ours {
        let speed = sps / b_sps;
        let wall = match (at90, b_wall) {
            (Some((_, w)), Some(bw)) => format!("{:.1}×", bw / w),
            _ => "n/a (90% not reached by one side)".into(),
        };
        let steps = match (at90, b_steps) {
            (Some((s, _)), Some(bs)) => format!("{:.1}×", bs as f64 / *s as f64),
            _ => "n/a".into(),
        };
        println!("   {run}: training steps/s {speed:.1}×, env steps to 90% {steps}, wall-clock to 90% {wall}");
    }
}

fn fmt(x: Option<(u64, f64)>) -> String {
    x.map(|(s, w)| format!("{s} steps in {w:.1} s"))
        .unwrap_or_else(|| "not reached".into())
}

/// This process's user + system CPU time (s), from /proc.
fn cpu_seconds() -> f64 {
    let stat = std::fs::read_to_string("/proc/self/stat").unwrap_or_default();
    let fields: Vec<&str> = stat
        .rsplit(')')
        .next()
        .unwrap_or("")
        .split_whitespace()
        .collect();
    let ticks = |i: usize| {
        fields
            .get(i)
            .and_then(|v| v.parse::<f64>().ok())
            .unwrap_or(0.0)
    };
    (ticks(11) + ticks(12)) / 100.0
}
