//! The experiment: draws the scenarios, plans each with the offline planner (the scene and
//! instruction the LLM would get; offline so runs are deterministic and need no key),
//! runs every method on a fresh physics world per scenario, and judges the outcome the
//! same way for all: the plan-following methods through sim_node's executor, the pure-RL
//! policy (which has no plan) on the world directly.

use std::path::{Path, PathBuf};

use arm_cell::task::DEFAULT_TOLERANCE;
use arm_cell::Workspace;
use arm_cell::{ObjectKind, Scene};
use arm_model::collision::ArmBody;
use arm_model::{ArmKinematics, RobotModel};
use arm_planner_msgs::convert::subgoal_array;
use arm_planner_msgs::std_msgs;
use rl_planner::execution::{ExecutionConfig, ExecutionPlan, PlanChecker};
use rl_planner::ActorCritic;
use rl_training::pick_place::run_pick_place;
use serde::{Deserialize, Serialize};
use sim_node::{PhysicsConfig, SimWorld};
use task_planner::{OfflinePlanner, SafetyLimits};

use crate::bounds::{lower_bounds, LowerBounds};
use crate::methods::{Fusion, PureLlm};
use crate::scenario::{draw, scenario_seed, Scenario, ScenarioConfig};
use crate::trial::{placement, Placement, Trial};

#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize, PartialOrd, Ord)]
#[serde(rename_all = "snake_case")]
pub enum Method {
    PureLlm,
    PureRl,
    Fusion,
}

impl Method {
    pub fn label(self) -> &'static str {
        match self {
            Method::PureLlm => "Pure LLM",
            Method::PureRl => "Pure RL",
            Method::Fusion => "LLM-RL fusion",
        }
    }
}

#[derive(Clone, Debug, Serialize)]
pub struct ExperimentConfig {
    pub scenes: usize,
    pub seed: u64,
    pub scenario: ScenarioConfig,
    /// Longest one method may take on one scene (simulated s).
    pub time_limit: f64,
    /// Time the world gets to come to rest before the block is looked at (s).
    pub settle: f64,
    pub methods: Vec<Method>,
    pub urdf: PathBuf,
    pub reach_policy: PathBuf,
    /// The whole-task policy of the pure-RL method.
    pub pick_place_policy: PathBuf,
}

#[derive(Clone, Debug, Serialize)]
pub struct ScenarioRecord {
    pub index: usize,
    pub seed: u64,
    pub instruction: String,
    pub block: String,
    pub bin: String,
    pub obstacles: usize,
    pub subgoals: usize,
    pub bounds: LowerBounds,
    /// The scene as a sim_node scene file.
    pub scene_yaml: String,
}

#[derive(Clone, Debug, Serialize)]
pub struct TrialResult {
    pub method: Method,
    pub scenario: usize,
    pub success: bool,
    /// Why it failed (empty on success).
    pub failure: String,
    /// To the block's release (or the run's end if it never let go): m and s.
    pub path_length: f64,
    pub elapsed: f64,
    /// The whole run, the retreat and return home included.
    pub path_total: f64,
    pub elapsed_total: f64,
    pub collided: bool,
    pub dropped: bool,
    pub refused_commands: u64,
    /// Physics steps whose command sim_node's collision guard scaled down (the methods
    /// that run on the graph; pure RL runs without it).
    pub guard_interventions: u64,
    /// Time spent in each plan step (s), in plan order.
    pub step_durations: Vec<f64>,
    /// The tool's path in each plan step (m), in plan order.
    pub step_paths: Vec<f64>,
}

#[derive(Clone, Debug, Serialize)]
pub struct Rejection {
    pub seed: u64,
    pub reason: String,
}

#[derive(Clone, Debug, Serialize)]
pub struct ExperimentRun {
    pub config: ExperimentConfig,
    pub scenarios: Vec<ScenarioRecord>,
    pub trials: Vec<TrialResult>,
    /// Draws that did not become scenarios, and why (kept so the filter is visible).
    pub rejected: Vec<Rejection>,
}

#[derive(Debug, thiserror::Error)]
pub enum ExperimentError {
    #[error("reading {path}: {message}")]
    Load { path: PathBuf, message: String },
    #[error("no acceptable scene for scenario {index} in {attempts} draws (last: {last})")]
    NoScene {
        index: usize,
        attempts: u32,
        last: String,
    },
}

/// The scene as the planner gets it from /scene (colours in their canonical spelling).
pub fn planning_scene(scenario: &Scenario) -> Scene {
    let mut scene = scenario.scene.clone();
    scene.canonicalize_colors();
    scene
}

/// rl_planner's checks with its default parameters.
pub fn plan_checker(model: &RobotModel) -> PlanChecker {
    PlanChecker {
        workspace: Workspace::CELL,
        default_tolerance: DEFAULT_TOLERANCE,
        max_subgoals: 64,
        kinematics: ArmKinematics::new(model),
    }
}

/// Scenario `index` with its checked plan: the first draw the planner and rl_planner
/// both accept.
pub fn prepare(
    index: usize,
    config: &ExperimentConfig,
    model: &RobotModel,
    checker: &PlanChecker,
    rejected: &mut Vec<Rejection>,
) -> Result<(Scenario, ExecutionPlan, LowerBounds), ExperimentError> {
    let planner = OfflinePlanner::new(SafetyLimits::default());
    let kinematics = ArmKinematics::new(model);
    const ATTEMPTS: u32 = 50;
    let mut last = String::new();
    for attempt in 0..ATTEMPTS {
        let seed = scenario_seed(config.seed, index, attempt);
        let mut reject = |reason: String| {
            last = reason.clone();
            rejected.push(Rejection { seed, reason });
        };
        let Some((scene, instruction, block, bin)) = draw(seed, &config.scenario) else {
            reject("could not place every object".into());
            continue;
        };
        let scenario = Scenario {
            index,
            seed,
            scene,
            instruction,
            block,
            bin,
        };
        let plan = match planner.plan(&scenario.instruction, &planning_scene(&scenario)) {
            Ok(p) => p,
            Err(e) => {
                reject(format!("planner: {e}"));
                continue;
            }
        };
        let msg = subgoal_array(
            std_msgs::Header::default(),
            &format!("experiment-{index}"),
            &scenario.instruction,
            "offline",
            &plan.subgoals,
        );
        let checked = match checker.check(&msg) {
            Ok(p) => p,
            Err(e) => {
                reject(format!("rl_planner: {e}"));
                continue;
            }
        };
        let bounds = match lower_bounds(
            model,
            &kinematics,
            &scenario,
            PhysicsConfig::default().finger_open,
        ) {
            Ok(b) => b,
            Err(e) => {
                reject(format!("bounds: {e}"));
                continue;
            }
        };
        return Ok((scenario, checked, bounds));
    }
    Err(ExperimentError::NoScene {
        index,
        attempts: ATTEMPTS,
        last,
    })
}

/// What each step added to a running total, from the totals at the steps' starts and at the
/// end.
fn differences(starts: &[f64], end: f64) -> Vec<f64> {
    starts
        .iter()
        .enumerate()
        .map(|(i, t)| starts.get(i + 1).copied().unwrap_or(end) - t)
        .collect()
}

/// The verdict, the same for every method: the run finished, nothing was hit, and the
/// block rests in the bin.
fn judge(
    method: Method,
    scenario: &Scenario,
    mut trial: Trial,
    run: Result<(), String>,
    settle: f64,
) -> TrialResult {
    let total = trial.measurements.clone();
    trial.settle(settle);
    let m = &trial.measurements;
    let placement = trial.placement(scenario);
    let released = total.release.is_some();
    let dropped = released && placement != Placement::InBin;
    let failure = if let Err(why) = &run {
        why.clone()
    } else if let Some(c) = &m.collision {
        format!("collision: {c}")
    } else {
        match &placement {
            Placement::InBin => String::new(),
            Placement::Held => "still holding the block".into(),
            Placement::Elsewhere(p) if released => {
                format!("dropped: block at ({:.3}, {:.3}, {:.3})", p[0], p[1], p[2])
            }
            Placement::Elsewhere(p) => format!(
                "never released the block; it is at ({:.3}, {:.3}, {:.3})",
                p[0], p[1], p[2]
            ),
        }
    };
    let (path_length, elapsed) = total.release.unwrap_or((total.path_length, total.elapsed));
    TrialResult {
        method,
        scenario: scenario.index,
        success: failure.is_empty(),
        failure,
        path_length,
        elapsed,
        path_total: total.path_length,
        elapsed_total: total.elapsed,
        collided: m.collision.is_some(),
        dropped,
        refused_commands: total.refused_commands,
        guard_interventions: total.guard_interventions,
        step_durations: differences(&total.step_starts, total.elapsed),
        step_paths: differences(&total.step_path_starts, total.path_length),
    }
}

/// Pure RL: the whole-task policy closed loop on the scene from the start pose
/// (rl_planner's `run_pick_place`, which commands the world directly at the control rate,
/// velocities within the limits), judged like the others after the world settles.
fn run_pure_rl(
    mut world: SimWorld,
    policy: &ActorCritic,
    body: &ArmBody,
    scenario: &Scenario,
    time_limit: f64,
    settle: f64,
) -> TrialResult {
    let run = run_pick_place(
        &mut world,
        policy,
        body,
        &scenario.block,
        &scenario.bin,
        time_limit,
    );
    let steps = (settle / world.physics_dt()).ceil() as usize;
    for _ in 0..steps {
        world.step(&[0.0; arm_model::ARM_DOF]);
    }
    let placement = placement(&world, scenario);
    let (episode, failure) = match run {
        Ok(e) => {
            let failure = if e.collided {
                format!("collision: {}", e.reason)
            } else if placement == Placement::InBin {
                String::new()
            } else if e.dropped {
                format!("dropped: {}", e.reason)
            } else {
                match &placement {
                    Placement::Held => format!("still holding the block: {}", e.reason),
                    Placement::Elsewhere(p) => format!(
                        "{}; block at ({:.3}, {:.3}, {:.3})",
                        e.reason, p[0], p[1], p[2]
                    ),
                    Placement::InBin => unreachable!("handled above"),
                }
            };
            (Some(e), failure)
        }
        Err(e) => (None, format!("pure RL: {e}")),
    };
    let (path, elapsed, collided, dropped) =
        episode.as_ref().map_or((0.0, 0.0, false, false), |e| {
            (e.path_length, e.elapsed, e.collided, e.dropped)
        });
    TrialResult {
        method: Method::PureRl,
        scenario: scenario.index,
        success: failure.is_empty(),
        failure,
        path_length: path,
        elapsed,
        path_total: path,
        elapsed_total: elapsed,
        collided,
        dropped,
        refused_commands: 0,
        guard_interventions: 0,
        step_durations: Vec::new(),
        step_paths: Vec::new(),
    }
}

fn load_text(path: &Path) -> Result<String, ExperimentError> {
    std::fs::read_to_string(path).map_err(|e| ExperimentError::Load {
        path: path.into(),
        message: e.to_string(),
    })
}

/// Runs the whole experiment; `progress` hears each finished trial.
pub fn run(
    config: ExperimentConfig,
    mut progress: impl FnMut(&ScenarioRecord, &TrialResult),
) -> Result<ExperimentRun, ExperimentError> {
    let urdf_xml = load_text(&config.urdf)?;
    let model = RobotModel::from_urdf_str(
        &urdf_xml,
        &config.urdf.display().to_string(),
        arm_model::BASE_LINK,
        arm_model::TCP_LINK,
    )
    .map_err(|e| ExperimentError::Load {
        path: config.urdf.clone(),
        message: e.to_string(),
    })?;
    let load_policy = |path: &Path| {
        ActorCritic::load_with_card(&model, path).map_err(|e| ExperimentError::Load {
            path: path.into(),
            message: e.to_string(),
        })
    };
    let checker = plan_checker(&model);
    let assets = arm_cell::AssetRoot::locate().map_err(|e| ExperimentError::Load {
        path: config.urdf.clone(),
        message: e.to_string(),
    })?;
    let mut fusion = if config.methods.contains(&Method::Fusion) {
        // rl_planner's own defaults for what the node configures: the preview's margins,
        // control period and largest grasp lean.
        let params = rl_planner::RlPlannerParams::defaults(&assets);
        let preview = params
            .motion_preview(&model, load_policy(&config.reach_policy)?)
            .map_err(|e| ExperimentError::Load {
                path: config.urdf.clone(),
                message: e.to_string(),
            })?;
        Some(Fusion::new(
            &model,
            load_policy(&config.reach_policy)?,
            ExecutionConfig::default(),
            preview,
        ))
    } else {
        None
    };
    let pure_llm = PureLlm::new(&model);
    // sim_node's own guard settings, as the graph runs the methods that go through it.
    let sim_params = sim_node::SimNodeParams::defaults(&assets, &config.urdf, &model);
    let pure_rl = if config.methods.contains(&Method::PureRl) {
        let body = ArmBody::new(&model).map_err(|e| ExperimentError::Load {
            path: config.urdf.clone(),
            message: e.to_string(),
        })?;
        Some((load_policy(&config.pick_place_policy)?, body))
    } else {
        None
    };

    let mut out = ExperimentRun {
        config: config.clone(),
        scenarios: Vec::new(),
        trials: Vec::new(),
        rejected: Vec::new(),
    };
    for index in 0..config.scenes {
        let (scenario, plan, bounds) =
            prepare(index, &config, &model, &checker, &mut out.rejected)?;
        let record = ScenarioRecord {
            index,
            seed: scenario.seed,
            instruction: scenario.instruction.clone(),
            block: scenario.block.clone(),
            bin: scenario.bin.clone(),
            obstacles: scenario.scene.objects_of_kind(ObjectKind::Obstacle).count(),
            subgoals: plan.steps.len(),
            bounds,
            scene_yaml: scenario.scene_yaml(),
        };
        for &method in &config.methods {
            let world_error = |e: String| ExperimentError::Load {
                path: config.urdf.clone(),
                message: e,
            };
            let result = if method == Method::PureRl {
                let (policy, body) = pure_rl
                    .as_ref()
                    .expect("loaded when the method is asked for");
                let world = SimWorld::new(
                    &urdf_xml,
                    "experiment",
                    &model,
                    &scenario.scene,
                    PhysicsConfig::default(),
                )
                .map_err(|e| world_error(e.to_string()))?;
                run_pure_rl(
                    world,
                    policy,
                    body,
                    &scenario,
                    config.time_limit,
                    config.settle,
                )
            } else {
                let mut trial = Trial::new(&urdf_xml, &model, &scenario)
                    .map_err(|e| world_error(e.to_string()))?;
                let dt = PhysicsConfig::default().dt;
                if let Some(guard) = sim_params
                    .collision_guard(&model, &scenario.scene, dt)
                    .map_err(|e| world_error(e.to_string()))?
                {
                    trial.set_guard(guard);
                }
                let outcome = match method {
                    Method::PureLlm => pure_llm.run(&mut trial, &plan, config.time_limit),
                    _ => fusion
                        .as_mut()
                        .expect("built when the method is asked for")
                        .run(&mut trial, plan.clone(), &scenario.scene, config.time_limit),
                };
                judge(method, &scenario, trial, outcome, config.settle)
            };
            progress(&record, &result);
            out.trials.push(result);
        }
        out.scenarios.push(record);
    }
    Ok(out)
}
