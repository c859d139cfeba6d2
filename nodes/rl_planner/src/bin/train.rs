//! `train`: trains one sub-goal policy from a config file (params/training/*.yaml) and
//! writes the policy, checkpoints, the training curve (CSV and PNG) and the metrics.

use std::io::{IsTerminal, Write};
use std::path::PathBuf;

use anyhow::{Context, Result};
use clap::Parser;
use rl_planner::training::{train, Progress, TrainingConfig};
use sim_node::{default_urdf_path, RobotModel};

#[derive(Parser, Debug)]
#[command(about = "Train a sub-goal policy with PPO on the kinematic GBT-C5A")]
struct Args {
    /// Training config (YAML).
    #[arg(long)]
    config: PathBuf,
    /// Output folder (policy.safetensors, checkpoints/, curve.csv, curve.png, metrics.json).
    #[arg(long)]
    out: PathBuf,
    /// Overrides the config's seed.
    #[arg(long)]
    seed: Option<u64>,
    /// Overrides the config's step budget.
    #[arg(long)]
    total_steps: Option<u64>,
    /// The robot's URDF.
    #[arg(long)]
    urdf: Option<PathBuf>,
}

fn progress_line(p: &Progress) -> String {
    let frac = (p.stats.env_steps as f64 / p.total_steps as f64).min(1.0);
    let filled = (frac * 30.0) as usize;
    format!(
        "[{}{}] {:>3.0}% {}/{} steps {:.0} steps/s success {:.2} return {:.1}",
        "#".repeat(filled),
        ".".repeat(30 - filled),
        frac * 100.0,
        p.stats.env_steps,
        p.total_steps,
        p.stats.env_steps as f64 / p.wall_s.max(1e-9),
        p.stats.success_rate,
        p.stats.mean_return,
    )
}

fn main() -> Result<()> {
    let args = Args::parse();
    let mut config = TrainingConfig::from_yaml_file(&args.config)?;
    if let Some(s) = args.seed {
        config.seed = s;
    }
    if let Some(t) = args.total_steps {
        config.total_steps = t;
    }
    let urdf = args.urdf.unwrap_or_else(default_urdf_path);
    let model =
        RobotModel::from_urdf_file(&urdf).with_context(|| format!("loading {}", urdf.display()))?;
    std::fs::create_dir_all(args.out.join("checkpoints"))
        .with_context(|| format!("creating {}", args.out.display()))?;
    let tty = std::io::stderr().is_terminal();
    let checkpoints = args.out.join("checkpoints");
    let outcome = train(
        &config,
        &model,
        |p| {
            let line = progress_line(p);
            if tty {
                eprint!("\r{line}");
            } else if p.evaluation.is_some() {
                eprintln!("{line}");
            }
            if let Some(e) = p.evaluation {
                if tty {
                    eprintln!();
                }
                eprintln!(
                    "eval steps={} success={:.3} final_distance={:.3} m wall={:.1} s",
                    e.env_steps, e.success_rate, e.mean_final_distance, e.wall_s
                );
            }
            std::io::stderr().flush().ok();
        },
        |policy, steps| {
            let path = checkpoints.join(format!("step_{steps:08}.safetensors"));
            if let Err(e) = policy.save(&path) {
                eprintln!("checkpoint {}: {e}", path.display());
            }
        },
    )?;
    let policy_path = args.out.join("policy.safetensors");
    outcome.policy.save(&policy_path)?;
    rl_planner::curve::write_csv(
        &args.out.join("curve.csv"),
        &outcome.updates,
        &outcome.evaluations,
    )?;
    if let Err(e) = rl_planner::curve::draw_png(
        &args.out.join("curve.png"),
        &config.name,
        &outcome.updates,
        &outcome.evaluations,
    ) {
        eprintln!("curve.png not drawn: {e}");
    }
    let spec = outcome.policy.spec;
    let card = serde_json::json!({
        "name": config.name,
        "spec": spec,
        "seed": config.seed,
        "command": format!("cargo run --release -p rl_planner --bin train -- --config {} --out {}", args.config.display(), args.out.display()),
        "config": std::fs::read_to_string(&args.config).unwrap_or_default(),
        "training": {
            "env_steps": outcome.env_steps,
            "wall_s": (outcome.wall_s * 10.0).round() / 10.0,
            "reached": outcome.reached,
            "final_success": outcome.evaluations.last().map(|e| e.success_rate),
        },
    });
    std::fs::write(
        rl_planner::ActorCritic::card_path(&policy_path),
        serde_json::to_string_pretty(&card)?,
    )?;
    let metrics = serde_json::json!({
        "name": config.name,
        "seed": config.seed,
        "command": std::env::args().collect::<Vec<_>>().join(" "),
        "env_steps": outcome.env_steps,
        "wall_s": outcome.wall_s,
        "evaluation_s": outcome.evaluation_s,
        "reached": outcome.reached,
        "evaluations": outcome.evaluations,
    });
    std::fs::write(
        args.out.join("metrics.json"),
        serde_json::to_string_pretty(&metrics)?,
    )?;
    println!(
        "{}",
        serde_json::to_string(&serde_json::json!({
            "policy": policy_path,
            "env_steps": outcome.env_steps,
            "wall_s": (outcome.wall_s * 10.0).round() / 10.0,
            "reached": outcome.reached,
            "final_success": outcome.evaluations.last().map(|e| e.success_rate),
        }))?
    );
    Ok(())
}
