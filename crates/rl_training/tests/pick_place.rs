//! The whole-task environment, training and physics entry point: a scripted pick-and-place
//! (IK waypoints, no RL) succeeds in the kinematic environment and collects the paper's
//! rewards, the failure rules fire, PPO learns a shortened task, and the shipped policy
//! runs closed loop in rapier.

use std::sync::Arc;

use arm_cell::{Scene, HOME};
use arm_model::{ArmKinematics, IkOptions, RobotModel};
use nalgebra::Point3;
use rl_planner::ActorCritic;
use rl_training::pick_place::{
    layout_scene, EpisodeOutcome, LayoutPool, PickPlaceEnv, PickPlaceLayout, PickPlaceTaskConfig,
    PickPlaceTrainingConfig, BIN_ID, BLOCK_ID,
};
use rl_training::pick_place::{run_pick_place, PickPlaceError};
use rl_training::{Environment, Rng};
use sim_node::{PhysicsConfig, SimWorld};

fn model() -> RobotModel {
    RobotModel::from_urdf_file(arm_cell::AssetRoot::locate().unwrap().urdf()).unwrap()
}

fn layout() -> PickPlaceLayout {
    PickPlaceLayout {
        block: Point3::new(0.45, -0.15, 0.02),
        block_yaw: 0.2,
        bin: Point3::new(0.30, 0.30, 0.04),
        start: HOME,
        holding: false,
    }
}

fn env(model: &RobotModel, config: PickPlaceTaskConfig) -> PickPlaceEnv {
    let kin = ArmKinematics::new(model);
    let pool = Arc::new(LayoutPool::sample(&kin, &config, 8, 1));
    PickPlaceEnv::new(model, Arc::new(config), pool, Rng::new(0))
}

/// Joint-space P control towards the tool-down IK solution of `target`, as normalised
/// actions, with the gripper action `gripper`.
fn toward(kin: &ArmKinematics, env: &PickPlaceEnv, target: Point3<f64>, gripper: f32) -> Vec<f32> {
    let q = env.state().q;
    let goal = kin
        .inverse_tcp_position(&target, &q, &IkOptions::pointing_down())
        .expect("scripted waypoints are reachable")
        .q;
    let mut a: Vec<f32> = (0..6)
        .map(|i| ((goal[i] - q[i]) * 3.0).clamp(-1.0, 1.0) as f32)
        .collect();
    a.push(gripper);
    a
}

/// Drives the TCP through `waypoints` (each until within 3 mm), holding `gripper`.
fn follow(
    kin: &ArmKinematics,
    env: &mut PickPlaceEnv,
    waypoints: &[Point3<f64>],
    gripper: f32,
    rewards: &mut Vec<f64>,
) -> Option<EpisodeOutcome> {
    for &w in waypoints {
        for _ in 0..400 {
            if (env.state().tcp_position() - w).norm() < 3e-3 {
                break;
            }
            let r = env.step(&toward(kin, env, w, gripper));
            rewards.push(r.reward);
            if r.terminated || r.truncated {
                return Some(env.outcome());
            }
        }
    }
    None
}

#[test]
fn a_scripted_pick_and_place_succeeds_and_earns_both_bonuses() {
    let model = model();
    let kin = ArmKinematics::new(&model);
    let config = PickPlaceTaskConfig {
        max_steps: 5_000,
        ..Default::default()
    };
    let mut env = env(&model, config.clone());
    let l = layout();
    env.reset_to(&l);
    let mut rewards = Vec::new();
    let above = |p: Point3<f64>, h: f64| Point3::new(p.x, p.y, p.z + h);
    // Down over the block with the fingers open, then close.
    let ended = follow(
        &kin,
        &mut env,
        &[above(l.block, 0.12), l.block],
        -1.0,
        &mut rewards,
    );
    assert_eq!(
        ended,
        None,
        "the approach ended the episode: {:?}",
        env.outcome()
    );
    let r = env.step(&toward(&kin, &env, l.block, 1.0));
    assert!(env.gripper().is_holding(), "the close did not grasp");
    assert!(
        r.reward > 0.9 * config.target_weight * config.target_bonus,
        "grasp step reward {}",
        r.reward
    );
    // Carry over the bin, holding (gripper action 0 keeps the state), and release.
    let release = Point3::new(l.bin.x, l.bin.y, 0.16);
    let ended = follow(
        &kin,
        &mut env,
        &[above(l.block, 0.2), above(release, 0.08), release],
        0.0,
        &mut rewards,
    );
    assert_eq!(
        ended,
        None,
        "the carry ended the episode: {:?}",
        env.outcome()
    );
    assert!(env.gripper().is_holding());
    let held = env.block_position();
    assert!(
        (held - release).norm() < 0.01,
        "the block moved with the TCP: {held}"
    );
    let r = env.step(&toward(&kin, &env, release, -1.0));
    assert!(r.terminated && r.success, "{r:?}");
    assert_eq!(env.outcome(), EpisodeOutcome::Placed);
    assert!(
        r.reward > 0.9 * config.place_weight * config.place_bonus,
        "{}",
        r.reward
    );
}

#[test]
fn knocking_dropping_and_hitting_end_the_episode_as_failures() {
    let model = model();
    let kin = ArmKinematics::new(&model);
    let config = PickPlaceTaskConfig {
        max_steps: 5_000,
        ..Default::default()
    };
    let mut rewards = Vec::new();
    let l = layout();
    let mut e = env(&model, config.clone());

    // Coming down 3 cm off along the finger travel: a pad meets the block.
    e.reset_to(&l);
    let tcp_y = (e.state().tcp.rotation * nalgebra::Vector3::y()).normalize();
    let off = l.block + tcp_y * 0.03;
    let ended = follow(
        &kin,
        &mut e,
        &[Point3::new(off.x, off.y, 0.15), off],
        -1.0,
        &mut rewards,
    );
    assert_eq!(ended, Some(EpisodeOutcome::KnockedBlock));
    assert!(*rewards.last().unwrap() < -config.failure_penalty * 0.9);

    // Grasped, lifted and let go beside the bin: a drop.
    e.reset_to(&l);
    let above = |p: Point3<f64>, h: f64| Point3::new(p.x, p.y, p.z + h);
    assert_eq!(
        follow(
            &kin,
            &mut e,
            &[above(l.block, 0.12), l.block],
            -1.0,
            &mut rewards
        ),
        None
    );
    e.step(&toward(&kin, &e, l.block, 1.0));
    assert!(e.gripper().is_holding());
    assert_eq!(
        follow(&kin, &mut e, &[above(l.block, 0.15)], 0.0, &mut rewards),
        None
    );
    let r = e.step(&toward(&kin, &e, above(l.block, 0.15), -1.0));
    assert!(r.terminated && !r.success);
    assert_eq!(e.outcome(), EpisodeOutcome::Dropped);

    // Carried low into the bin's wall.
    e.reset_to(&l);
    follow(
        &kin,
        &mut e,
        &[above(l.block, 0.12), l.block],
        -1.0,
        &mut rewards,
    );
    e.step(&toward(&kin, &e, l.block, 1.0));
    let ended = follow(
        &kin,
        &mut e,
        &[above(l.block, 0.03), Point3::new(l.bin.x, l.bin.y, 0.05)],
        0.0,
        &mut rewards,
    );
    assert_eq!(ended, Some(EpisodeOutcome::HitBin));

    // The fingertips into the table.
    e.reset_to(&l);
    let ended = follow(
        &kin,
        &mut e,
        &[Point3::new(0.4, 0.1, 0.1), Point3::new(0.4, 0.1, -0.01)],
        -1.0,
        &mut rewards,
    );
    assert_eq!(ended, Some(EpisodeOutcome::HitTable));

    // An empty close costs and leaves the gripper closed on nothing.
    e.reset_to(&l);
    let r = e.step(&toward(&kin, &e, Point3::new(0.4, 0.0, 0.3), 1.0));
    assert!(e.gripper().is_closed() && !e.gripper().is_holding());
    assert!(!r.terminated);
    let r2 = {
        e.reset_to(&l);
        e.step(&toward(&kin, &e, Point3::new(0.4, 0.0, 0.3), 0.0))
    };
    assert!(
        (r2.reward - r.reward - config.empty_close_penalty).abs() < 1e-6,
        "{} vs {}",
        r.reward,
        r2.reward
    );
}

/// A shortened task: the block right below a start above it (reach down and grasp), a
/// short episode; learning shows as the grasp goal distance at the episode end.
fn short_task(total_steps: u64) -> PickPlaceTrainingConfig {
    let yaml = format!(
        r#"
kind: pick_place
name: tiny_pick_place
seed: 3
total_steps: {total_steps}
pool_size: 64
evaluation: {{ every: 100000, episodes: 32, seed: 77 }}
task:
  max_steps: 60
  block_region: {{ min: [0.38, -0.08], max: [0.42, -0.04] }}
  bin_region: {{ min: [0.30, 0.30], max: [0.34, 0.34] }}
  random_start_probability: 0.0
  home_noise: 0.02
ppo:
  n_envs: 16
  n_steps: 64
  epochs: 5
  minibatch_size: 256
  hidden: 64
  initial_log_std: -1.0
  features: pick_place
"#
    );
    PickPlaceTrainingConfig::from_yaml_str(&yaml, "tiny_pick_place").unwrap()
}

#[test]
fn ppo_learns_a_shortened_pick_and_place_and_an_untrained_policy_does_not() {
    let model = model();
    let untrained = rl_training::train(&short_task(1024), &model, |_| {}, |_, _| {}).unwrap();
    let before = untrained.evaluations.last().unwrap().mean_final_distance;
    let trained = rl_training::train(&short_task(40_960), &model, |_| {}, |_, _| {}).unwrap();
    let after = trained.evaluations.last().unwrap().mean_final_distance;
    println!(
        "grasp-goal distance at the episode end: untrained {before:.3} m, trained {after:.3} m"
    );
    assert!(
        after < 0.5 * before,
        "training did not bring the TCP to the block: {before:.3} m → {after:.3} m"
    );
}

fn shipped_policy(model: &RobotModel) -> ActorCritic {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../assets/policies/pick_place.safetensors");
    ActorCritic::load_with_card(model, &path).expect("the shipped whole-task policy loads")
}

#[test]
fn the_shipped_policy_runs_a_pick_and_place_in_rapier() {
    let model = model();
    let policy = shipped_policy(&model);
    let urdf = arm_cell::AssetRoot::locate().unwrap().urdf();
    let xml = std::fs::read_to_string(&urdf).unwrap();
    let scene = layout_scene(&PickPlaceTaskConfig::default(), &layout());
    let mut world = SimWorld::new(
        &xml,
        &urdf.display().to_string(),
        &model,
        &scene,
        PhysicsConfig::default(),
    )
    .unwrap();
    world.reset(&HOME).unwrap();
    let e = run_pick_place(&mut world, &policy, BLOCK_ID, BIN_ID, 12.0).unwrap();
    println!("{e:?}");
    assert!(e.elapsed > 0.0 && e.elapsed <= 12.0 + 2.1, "{e:?}");
    assert!(e.path_length > 0.05, "the arm did not move: {e:?}");
    assert!(!e.reason.is_empty());
    assert_eq!(
        e.success,
        !e.collided && !e.dropped && e.reason.contains("in the bin")
    );
    // The shipped policy places this layout's block (its rapier evaluation: 199 of 200).
    assert!(e.success, "{e:?}");

    // The default scene, as the experiment harness uses it: three blocks and three bins.
    let default =
        Scene::from_yaml_file(arm_cell::AssetRoot::locate().unwrap().default_scene()).unwrap();
    let mut world =
        SimWorld::new(&xml, "urdf", &model, &default, PhysicsConfig::default()).unwrap();
    world.reset(&HOME).unwrap();
    let e = run_pick_place(&mut world, &policy, "red_block", "red_bin", 12.0).unwrap();
    println!("default scene, red block to red bin: {e:?}");
    assert!(e.success, "{e:?}");
    // The scene's ids are checked.
    assert!(matches!(
        run_pick_place(&mut world, &policy, "purple_block", "red_bin", 5.0),
        Err(PickPlaceError::MissingObject(id)) if id == "purple_block"
    ));
    assert!(matches!(
        run_pick_place(&mut world, &policy, "red_bin", "red_bin", 5.0),
        Err(PickPlaceError::WrongKind { .. })
    ));
}

#[test]
fn the_emulated_grasp_agrees_with_simworlds() {
    use rl_training::pick_place::gripper::{BlockGeometry, CloseOutcome, EmulatedGripper};
    let model = model();
    let kin = ArmKinematics::new(&model);
    let urdf = arm_cell::AssetRoot::locate().unwrap().urdf();
    let xml = std::fs::read_to_string(&urdf).unwrap();
    let l = layout();
    let scene = layout_scene(&PickPlaceTaskConfig::default(), &l);
    let mut world = SimWorld::new(&xml, "urdf", &model, &scene, PhysicsConfig::default()).unwrap();
    let mut grasps = 0;
    // TCP offsets from the block centre (base frame, m): inside and outside the grasp box.
    for offset in [
        [0.0, 0.0, 0.0],
        [0.012, -0.01, 0.015],
        [-0.015, 0.015, -0.01],
        [0.0, 0.0, 0.035],
        [0.035, 0.0, 0.005],
        [0.0, -0.035, 0.005],
        [0.024, 0.024, 0.0],
    ] {
        let target = l.block + nalgebra::Vector3::from(offset);
        let q = kin
            .inverse_tcp_position(&target, &HOME, &IkOptions::pointing_down())
            .unwrap()
            .q;
        world.reset(&q).unwrap();
        let block = world.object_pose(BLOCK_ID).unwrap();
        let geometry = BlockGeometry {
            pose: block,
            half: nalgebra::Vector3::repeat(0.02),
        };
        let emulated = EmulatedGripper::default().close(&world.tcp_pose(), &geometry);
        let physics = world.close_gripper();
        assert_eq!(
            emulated == CloseOutcome::Grasped,
            physics.held_object() == Some(BLOCK_ID),
            "offset {offset:?}: emulated {emulated:?}, SimWorld {physics:?}"
        );
        grasps += (emulated == CloseOutcome::Grasped) as usize;
    }
    assert_eq!(grasps, 3, "the offsets were meant to give three grasps");
}

#[test]
fn the_shipped_config_differs_from_the_defaults_in_training_starts_only() {
    // run_pick_place observes with the default task config, so the shipped policy must
    // have been trained with it.
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../params/training/pick_place.yaml");
    let shipped = PickPlaceTrainingConfig::from_yaml_file(&path).unwrap().task;
    let defaults = PickPlaceTaskConfig::default();
    let normalised = PickPlaceTaskConfig {
        pregrasp_start_probability: defaults.pregrasp_start_probability,
        holding_start_probability: defaults.holding_start_probability,
        max_steps: defaults.max_steps,
        ..shipped
    };
    assert_eq!(normalised, defaults);
}

#[test]
fn a_block_let_go_on_the_move_flies_past_the_bin() {
    let model = model();
    let kin = ArmKinematics::new(&model);
    let mut e = env(&model, PickPlaceTaskConfig::default());
    let l = layout();
    let release = Point3::new(l.bin.x, l.bin.y, 0.14);
    let over_bin = kin
        .inverse_tcp_position(&release, &HOME, &IkOptions::pointing_down())
        .unwrap()
        .q;
    let holding = PickPlaceLayout {
        start: over_bin,
        holding: true,
        ..l
    };
    let swing = |a: f32| vec![a, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0];
    let let_go = vec![0.0, 0.0, 0.0, 0.0, 0.0, 0.0, -1.0];
    // Swinging the base up to 1 rad/s (≈ 0.4 m/s at the bin) and opening: the block
    // lands beyond the floor.
    e.reset_to(&holding);
    assert!(e.gripper().is_holding());
    for _ in 0..6 {
        assert!(!e.step(&swing(1.0)).terminated);
    }
    let r = e.step(&let_go);
    assert!(r.terminated && !r.success, "{r:?}");
    assert_eq!(e.outcome(), EpisodeOutcome::Dropped);
    // The same swing, stopped before opening: it drops into the bin.
    e.reset_to(&holding);
    for a in [
        1.0, 1.0, 1.0, 1.0, 1.0, 1.0, -1.0, -1.0, -1.0, -1.0, -1.0, -1.0,
    ] {
        assert!(!e.step(&swing(a)).terminated);
    }
    let r = e.step(&let_go);
    assert!(r.terminated && r.success, "{r:?} at {}", e.block_position());
    assert_eq!(e.outcome(), EpisodeOutcome::Placed);
}
