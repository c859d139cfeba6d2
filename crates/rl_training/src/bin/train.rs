//! `train`: trains one policy from a config file (params/training/*.yaml): a sub-goal
//! policy, or with `kind: pick_place` the whole-task policy; writes the policy,
//! checkpoints, the training curve (CSV and PNG) and the metrics.

use std::io::{IsTerminal, Write};
use std::path::PathBuf;

use anyhow::{Context, Result};
use arm_cell::AssetRoot;
use arm_model::RobotModel;
use clap::Parser;
use rl_planner::ActorCritic;
use rl_training::pick_place::{PickPlaceTaskConfig, PICK_PLACE_KIND};
use rl_training::training::{config_kind, train, Progress, TrainingConfig, TrainingOutcome};
use rl_training::{ReachTaskConfig, TrainingTask};

#[derive(Parser, Debug)]
#[command(about = "Train a sub-goal or whole-task policy with PPO on the kinematic GBT-C5A")]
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

/// The config of one task, with the command line's overrides.
fn load<T: TrainingTask>(text: &str, args: &Args) -> Result<TrainingConfig<T>> {
    let mut c = TrainingConfig::<T>::from_yaml_str(text, &args.config.display().to_string())?;
    if let Some(s) = args.seed {
        c.seed = s;
    }
    if let Some(t) = args.total_steps {
        c.total_steps = t;
    }
    Ok(c)
}

fn main() -> Result<()> {
    let args = Args::parse();
    arm_planner_runtime::logging::init(None, true);
    let text = std::fs::read_to_string(&args.config)
        .with_context(|| format!("reading {}", args.config.display()))?;
    let urdf = match &args.urdf {
        Some(u) => u.clone(),
        None => AssetRoot::locate()?.urdf(),
    };
    let model =
        RobotModel::from_urdf_file(&urdf).with_context(|| format!("loading {}", urdf.display()))?;
    if config_kind(&text) == PICK_PLACE_KIND {
        run(&load::<PickPlaceTaskConfig>(&text, &args)?, &model, &args)
    } else {
        run(&load::<ReachTaskConfig>(&text, &args)?, &model, &args)
    }
}

fn run<T: TrainingTask>(config: &TrainingConfig<T>, model: &RobotModel, args: &Args) -> Result<()> {
    let (name, seed) = (config.name.clone(), config.seed);
    std::fs::create_dir_all(args.out.join("checkpoints"))
        .with_context(|| format!("creating {}", args.out.display()))?;
    let tty = std::io::stderr().is_terminal();
    let checkpoints = args.out.join("checkpoints");
    let on_update = |p: &Progress| {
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
    };
    let on_checkpoint = |policy: &ActorCritic, steps: u64| {
        let path = checkpoints.join(format!("step_{steps:08}.safetensors"));
        if let Err(e) = policy.save(&path) {
            eprintln!("checkpoint {}: {e}", path.display());
        }
    };
    let outcome = train(config, model, on_update, on_checkpoint)?;
    write_outputs(&outcome, &name, seed, args)
}

fn write_outputs(outcome: &TrainingOutcome, name: &str, seed: u64, args: &Args) -> Result<()> {
    let policy_path = args.out.join("policy.safetensors");
    outcome.policy.save(&policy_path)?;
    rl_training::curve::write_csv(
        &args.out.join("curve.csv"),
        &outcome.updates,
        &outcome.evaluations,
    )?;
    if let Err(e) = rl_training::curve::draw_png(
        &args.out.join("curve.png"),
        name,
        &outcome.updates,
        &outcome.evaluations,
    ) {
        eprintln!("curve.png not drawn: {e}");
    }
    let spec = outcome.policy.spec;
    let card = serde_json::json!({
        "name": name,
        "spec": spec,
        "seed": seed,
        "command": format!(
            "cargo run {}-p rl_training --bin train -- {}",
            if cfg!(debug_assertions) { "" } else { "--release " },
            std::env::args().skip(1).collect::<Vec<_>>().join(" ")
        ),
        "config": std::fs::read_to_string(&args.config).unwrap_or_default(),
        "training": {
            "env_steps": outcome.env_steps,
            "wall_s": (outcome.wall_s * 10.0).round() / 10.0,
            "reached": outcome.reached,
            "final_success": outcome.evaluations.last().map(|e| e.success_rate),
        },
    });
    std::fs::write(
        ActorCritic::card_path(&policy_path),
        serde_json::to_string_pretty(&card)?,
    )?;
    let metrics = serde_json::json!({
        "name": name,
        "seed": seed,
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
