//! Every parameter file in params/ loads against the parameter struct of its node (an
//! unknown or misspelt key is an error), and every training config against its task.

use std::path::{Path, PathBuf};

use agilebot_bridge::AgilebotBridgeParams;
use arm_cell::AssetRoot;
use arm_model::RobotModel;
use arm_planner_runtime::{NodeConfig, NodeParameters, RosArgs};
use mcp_server::McpServerParams;
use rl_planner::RlPlannerParams;
use rl_training::pick_place::PickPlaceTaskConfig;
use rl_training::{config_kind, ReachTaskConfig, TrainingConfig};
use sim_node::SimNodeParams;
use task_planner::TaskPlannerParams;
use visualization::{CellMarkersParams, RobotStatePublisherParams};

fn params_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("params")
}

fn yaml_files(dir: &Path) -> Vec<PathBuf> {
    let mut files: Vec<PathBuf> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|x| x == "yaml"))
        .collect();
    files.sort();
    files
}

/// `file` as the node `name` would read it at start-up, read back as `T`.
fn load<T: NodeParameters>(name: &str, defaults: &T, file: &Path) -> Result<T, String> {
    let args = RosArgs::parse([
        "node",
        "--ros-args",
        "--params-file",
        file.to_str().unwrap(),
    ])
    .map_err(|e| e.to_string())?;
    let config = NodeConfig::typed(name, defaults, args).map_err(|e| e.to_string())?;
    config.parameters::<T>().map_err(|e| e.to_string())
}

/// Loads the node's own file from `params/` (or the given copy) against its struct.
fn load_node_file(node: &str, file: &Path) -> Result<(), String> {
    let assets = AssetRoot::locate().unwrap();
    let urdf = assets.urdf();
    let model = RobotModel::from_urdf_file(&urdf).unwrap();
    match node {
        "sim_node" => load(node, &SimNodeParams::defaults(&assets, &urdf, &model), file).map(drop),
        "rl_planner" => load(node, &RlPlannerParams::defaults(&assets), file).map(drop),
        "task_planner" => load(node, &TaskPlannerParams::default(), file).map(drop),
        "mcp_server" => load(node, &McpServerParams::default(), file).map(drop),
        "robot_state_publisher" => {
            load(node, &RobotStatePublisherParams::default(), file).map(drop)
        }
        "cell_markers" => load(node, &CellMarkersParams::default(), file).map(drop),
        "agilebot_bridge" => load(
            node,
            &AgilebotBridgeParams::defaults(&assets, &urdf, &model),
            file,
        )
        .map(drop),
        other => panic!("params/{other}.yaml: no node of that name has a parameter struct"),
    }
}

#[test]
fn every_node_parameter_file_loads_against_its_struct() {
    let mut checked = Vec::new();
    for file in yaml_files(&params_dir()) {
        let node = file.file_stem().unwrap().to_str().unwrap().to_string();
        // The interop test's scaffolding node declares its parameters one by one; its file
        // is loaded by tests/interop.rs.
        if node == "interop_node" {
            continue;
        }
        load_node_file(&node, &file).unwrap_or_else(|e| panic!("{}: {e}", file.display()));
        checked.push(node);
    }
    assert_eq!(
        checked,
        [
            "agilebot_bridge",
            "cell_markers",
            "mcp_server",
            "rl_planner",
            "robot_state_publisher",
            "sim_node",
            "task_planner"
        ]
    );
}

#[test]
fn a_misspelt_key_in_a_parameter_file_is_refused_naming_it() {
    let dir = std::env::temp_dir().join(format!("arm_planner_params_{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    for (node, good, bad) in [
        ("rl_planner", "control_rate:", "control_rat:"),
        ("task_planner", "approach_depth:", "aproach_depth:"),
        ("sim_node", "watchdog_timeout:", "watchdog_timout:"),
        ("agilebot_bridge", "ramp_time:", "ramptime:"),
        ("mcp_server", "read_only:", "readonly:"),
    ] {
        let text = std::fs::read_to_string(params_dir().join(format!("{node}.yaml"))).unwrap();
        assert!(text.contains(good), "{node}.yaml has {good}");
        let copy = dir.join(format!("{node}.yaml"));
        std::fs::write(&copy, text.replacen(good, bad, 1)).unwrap();
        let err = load_node_file(node, &copy).expect_err(bad);
        let key = bad.trim_end_matches(':');
        assert!(err.contains(key), "{node}: {err}");
    }
    std::fs::remove_dir_all(dir).ok();
}

#[test]
fn every_training_config_loads_against_its_task() {
    let mut kinds = Vec::new();
    for file in yaml_files(&params_dir().join("training")) {
        let text = std::fs::read_to_string(&file).unwrap();
        let origin = file.display().to_string();
        let kind = config_kind(&text);
        let loaded = match kind.as_str() {
            "reach" => TrainingConfig::<ReachTaskConfig>::from_yaml_str(&text, &origin).map(drop),
            "pick_place" => {
                TrainingConfig::<PickPlaceTaskConfig>::from_yaml_str(&text, &origin).map(drop)
            }
            other => panic!("{origin}: unknown kind {other}"),
        };
        loaded.unwrap_or_else(|e| panic!("{e}"));
        // The wrong task for the file is refused, not half-read.
        let wrong = match kind.as_str() {
            "reach" => {
                TrainingConfig::<PickPlaceTaskConfig>::from_yaml_str(&text, &origin).map(drop)
            }
            _ => TrainingConfig::<ReachTaskConfig>::from_yaml_str(&text, &origin).map(drop),
        };
        assert!(wrong.is_err(), "{origin} loaded as the other task");
        kinds.push(kind);
    }
    assert_eq!(kinds.len(), 3, "{kinds:?}");
}
