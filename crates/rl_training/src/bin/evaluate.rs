//! `evaluate`: deterministic success of a saved policy on held-out episodes of its task,
//! on the kinematic training model and in rapier physics (the arm on the empty table; for
//! the whole pick-and-place task, a scene per episode holding its block and bin).

use std::path::PathBuf;
use std::sync::Arc;

use anyhow::{Context, Result};
use arm_cell::{AssetRoot, Scene};
use arm_model::collision::ArmBody;
use arm_model::RobotModel;
use clap::Parser;
use rl_planner::ActorCritic;
use rl_training::pick_place::{
    evaluate_kinematic, evaluation_envs, evaluation_layouts, layout_scene, run_pick_place_with,
    PickPlaceTrainingConfig, BIN_ID, BLOCK_ID, PICK_PLACE_KIND,
};
use rl_training::reach::{kinematic_env, ReachEnv, ReachTrainingConfig, ReachablePool};
use rl_training::{config_kind, evaluate, Rng, TrainingTask};
use sim_node::{AccelerationLimited, PhysicsConfig, SimWorld};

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
    /// Whole task: simulated seconds before a rapier episode counts as failed.
    #[arg(long, default_value_t = 15.0)]
    timeout: f64,
}

fn main() -> Result<()> {
    let args = Args::parse();
    tch::set_num_threads(1);
    arm_planner_runtime::logging::init(None, true);
    let text = std::fs::read_to_string(&args.config)
        .with_context(|| format!("reading {}", args.config.display()))?;
    if config_kind(&text) == PICK_PLACE_KIND {
        return evaluate_whole_task(&args, &text);
    }
    let assets = AssetRoot::locate()?;
    let mut config = ReachTrainingConfig::from_yaml_file(&args.config)?;
    config.evaluation.episodes = args.episodes;
    config.evaluation.seed = args.seed;
    let urdf = assets.urdf();
    let urdf_xml = std::fs::read_to_string(&urdf)?;
    let model = RobotModel::from_urdf_file(&urdf)?;
    let policy = ActorCritic::load_with_card(&model, &args.policy)?;
    let episodes = rl_training::ReachTaskConfig::evaluation_episodes(&config, &model);
    let task = Arc::new(config.task.clone());
    let pool = Arc::new(ReachablePool::of_episodes(&episodes));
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
        let scene_path = assets.scene("empty_table");
        let scene = Scene::from_yaml_file(&scene_path)?;
        let world = SimWorld::new(
            &urdf_xml,
            &urdf.display().to_string(),
            &model,
            &scene,
            PhysicsConfig::default(),
        )
        .context("building the physics world")?;
        let world = AccelerationLimited::new(world, task.acceleration_limit);
        let mut physics: Vec<ReachEnv<AccelerationLimited<SimWorld>>> = vec![ReachEnv::new(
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

/// The whole task: the kinematic evaluation, then every episode closed loop in rapier
/// (its own world: the table, the block and the bin of the layout, the arm at its start).
fn evaluate_whole_task(args: &Args, text: &str) -> Result<()> {
    let mut config =
        PickPlaceTrainingConfig::from_yaml_str(text, &args.config.display().to_string())?;
    config.evaluation.episodes = args.episodes;
    config.evaluation.seed = args.seed;
    let urdf = AssetRoot::locate()?.urdf();
    let urdf_xml = std::fs::read_to_string(&urdf)?;
    let model = RobotModel::from_urdf_file(&urdf)?;
    let policy = ActorCritic::load_with_card(&model, &args.policy)?;
    let body = ArmBody::new(&model)?;
    let layouts = evaluation_layouts(&config, &model);
    let task = Arc::new(config.task.clone());
    let mut envs = evaluation_envs(&model, &task, &layouts, 32);
    let kinematic = evaluate_kinematic(&policy, &mut envs, &layouts);
    let mut report = serde_json::json!({
        "policy": args.policy,
        "episodes": layouts.len(),
        "seed": args.seed,
        "kinematic": kinematic,
    });
    if !args.kinematic_only {
        let (mut successes, mut collisions, mut drops) = (0usize, 0usize, 0usize);
        let (mut path_sum, mut time_sum) = (0.0, 0.0);
        let (mut path_all, mut time_all) = (0.0, 0.0);
        let mut reasons = std::collections::BTreeMap::<String, usize>::new();
        for (i, layout) in layouts.iter().enumerate() {
            let scene = layout_scene(&config.task, layout);
            let mut world = SimWorld::new(
                &urdf_xml,
                &urdf.display().to_string(),
                &model,
                &scene,
                PhysicsConfig::default(),
            )
            .context("building the physics world")?;
            world.reset(&layout.start)?;
            let e = run_pick_place_with(
                &mut world,
                &policy,
                &body,
                BLOCK_ID,
                BIN_ID,
                args.timeout,
                &config.task,
            )?;
            tracing::debug!(episode = i, ?e, "rapier pick-and-place");
            successes += e.success as usize;
            collisions += e.collided as usize;
            drops += e.dropped as usize;
            path_all += e.path_length;
            time_all += e.elapsed;
            if e.success {
                path_sum += e.path_length;
                time_sum += e.elapsed;
            }
            // Reasons without their positions, so that like failures count together.
            let kind = e
                .reason
                .split([',', '('])
                .next()
                .unwrap_or_default()
                .trim()
                .to_string();
            *reasons.entry(kind).or_default() += 1;
        }
        let n = layouts.len().max(1) as f64;
        let s = successes.max(1) as f64;
        report["rapier"] = serde_json::json!({
            "success_rate": successes as f64 / n,
            "successes": successes,
            "collisions": collisions,
            "drops": drops,
            "mean_path_length_m": path_sum / s,
            "mean_time_s": time_sum / s,
            "mean_path_length_all_episodes_m": path_all / n,
            "mean_time_all_episodes_s": time_all / n,
            "timeout_s": args.timeout,
            "reasons": reasons,
        });
    }
    println!("{}", serde_json::to_string_pretty(&report)?);
    Ok(())
}
