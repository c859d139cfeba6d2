//! `evaluate`: deterministic success of a saved policy on held-out episodes of its task,
//! on the kinematic training model and in rapier physics (the arm on the empty table).

use std::path::PathBuf;
use std::sync::Arc;

use anyhow::{Context, Result};
use clap::Parser;
use rl_planner::training::{evaluation_episodes, TrainingConfig};
use rl_planner::{evaluate, kinematic_env, ActorCritic, ReachEnv, ReachablePool, Rng};
use sim_node::{default_urdf_path, scenes_dir, PhysicsConfig, RobotModel, Scene, SimWorld};

#[derive(Parser, Debug)]
#[command(about = "Evaluate a sub-goal policy on the kinematic model and in rapier physics")]
struct Args {
    /// Policy (safetensors with its .json card).
    #[arg(long)]
    policy: PathBuf,
    /// The training config whose task the episodes come from.
    #[arg(long)]
    config: PathBuf,
    #[arg(long, default_value_t = 200)]
    episodes: usize,
    #[arg(long, default_value_t = 2_000)]
    seed: u64,
    /// Skip rapier (kinematic only).
    #[arg(long)]
    kinematic_only: bool,
}

fn main() -> Result<()> {
    let args = Args::parse();
    tch::set_num_threads(1);
    let mut config = TrainingConfig::from_yaml_file(&args.config)?;
    config.evaluation.episodes = args.episodes;
    config.evaluation.seed = args.seed;
    let urdf = default_urdf_path();
    let urdf_xml = std::fs::read_to_string(&urdf)?;
    let model = RobotModel::from_urdf_file(&urdf)?;
    let policy = ActorCritic::load_with_card(&model, &args.policy)?;
    let episodes = evaluation_episodes(&config, &model);
    let task = Arc::new(config.task.clone());
    let pool = Arc::new(ReachablePool {
        points: episodes.iter().map(|e| e.target).collect(),
        configurations: episodes.iter().map(|e| e.start).collect(),
    });
    let mut envs: Vec<_> = (0..32)
        .map(|i| kinematic_env(&model, Arc::clone(&task), Arc::clone(&pool), Rng::new(i)))
        .collect();
    let kinematic = evaluate(&policy, &mut envs, &episodes);
    let mut report = serde_json::json!({
        "policy": args.policy,
        "episodes": episodes.len(),
        "seed": args.seed,
        "kinematic": {
            "success_rate": kinematic.success_rate,
            "mean_steps_to_success": kinematic.mean_steps_to_success,
            "mean_path_length_m": kinematic.mean_path_length,
            "mean_final_distance_m": kinematic.mean_final_distance,
        },
    });
    if !args.kinematic_only {
        let scene_path = scenes_dir().join("empty_table.yaml");
        let scene = Scene::from_yaml_file(&scene_path)?;
        let world = SimWorld::new(
            &urdf_xml,
            &urdf.display().to_string(),
            &model,
            &scene,
            PhysicsConfig::default(),
        )
        .context("building the physics world")?;
        let mut physics = vec![ReachEnv::new(
            world,
            Arc::clone(&task),
            Arc::clone(&pool),
            Rng::new(0),
        )];
        let r = evaluate(&policy, &mut physics, &episodes);
        report["rapier"] = serde_json::json!({
            "success_rate": r.success_rate,
            "mean_steps_to_success": r.mean_steps_to_success,
            "mean_path_length_m": r.mean_path_length,
            "mean_final_distance_m": r.mean_final_distance,
        });
    }
    println!("{}", serde_json::to_string_pretty(&report)?);
    Ok(())
}
