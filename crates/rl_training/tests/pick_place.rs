//! The whole-task environment, training and physics entry point: a scripted pick-and-place
//! (IK waypoints, no RL) succeeds in the kinematic environment and collects the paper's
//! rewards, the failure rules fire, PPO learns a shortened task, and the shipped policy
//! runs closed loop in rapier.

use std::sync::Arc;

use arm_cell::{ObjectKind, Scene, SceneObject, HOME};
use arm_model::collision::ArmBody;
use arm_model::{ArmKinematics, IkOptions, RobotModel};
use nalgebra::Point3;
use rl_planner::ActorCritic;
use rl_training::pick_place::demonstration::{self, scripted_grasp};
use rl_training::pick_place::observation::observation;
use rl_training::pick_place::scenes::ClutteredScenes;
use rl_training::pick_place::{
    evaluation_layouts, layout_scene, EpisodeOutcome, LayoutPool, PickPlaceEnv, PickPlaceLayout,
    PickPlaceTaskConfig, PickPlaceTrainingConfig, BIN_ID, BLOCK_ID,
};
use rl_training::pick_place::{run_pick_place, PhysicsObserver, PickPlaceError};
use rl_training::ppo::DemonstrationConfig;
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
        others: Arc::from([]),
        start: HOME,
        holding: false,
        closed: false,
    }
}

fn env(model: &RobotModel, config: PickPlaceTaskConfig) -> PickPlaceEnv {
    let kin = ArmKinematics::new(model);
    let pool = Arc::new(LayoutPool::sample(&kin, &config, 8, 1));
    PickPlaceEnv::new(model, Arc::new(config), pool, Rng::new(0))
}

/// The scripted grasp's joint-space P control towards the tool-down IK solution of
/// `target`, with the gripper action `gripper`.
fn toward(kin: &ArmKinematics, env: &PickPlaceEnv, target: Point3<f64>, gripper: f32) -> Vec<f32> {
    demonstration::toward(kin, &env.state().q, &target, gripper)
        .expect("scripted waypoints are reachable")
        .to_vec()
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

/// A pillar `side` square and `height` tall at (x, y).
fn pillar(x: f64, y: f64, side: f64, height: f64) -> SceneObject {
    SceneObject {
        id: "pillar_1".into(),
        kind: ObjectKind::Obstacle,
        color: "grey".into(),
        position: [x, y, 0.5 * height],
        size: [side, side, height],
        yaw: 0.0,
    }
}

#[test]
fn a_pillar_under_the_tool_is_seen_coming_and_touching_it_ends_the_episode() {
    use rl_planner::policy::observation::pick_place_layout::OBSTACLES;
    let model = model();
    let kin = ArmKinematics::new(&model);
    let mut env = env(&model, PickPlaceTaskConfig::default());
    let home_tcp = kin.tcp_position(&HOME);
    let below = Point3::new(home_tcp.x, home_tcp.y, 0.12);
    // The tool's proximity and the vertical part of its direction, per step.
    let tool = |env: &PickPlaceEnv| {
        let o = env.observation();
        (o[OBSTACLES + 8 + 3], o[OBSTACLES + 8 + 2])
    };
    // Wider than the open fingers, so that they come down on it.
    let with_pillar = PickPlaceLayout {
        others: Arc::from([pillar(home_tcp.x, home_tcp.y, 0.12, 0.20)]),
        ..layout()
    };
    env.reset_to(&with_pillar);
    let mut seen = vec![tool(&env)];
    let mut ended = None;
    for _ in 0..300 {
        let r = env.step(&toward(&kin, &env, below, -1.0));
        seen.push(tool(&env));
        if r.terminated || r.truncated {
            ended = Some(env.outcome());
            break;
        }
    }
    assert_eq!(ended, Some(EpisodeOutcome::HitObstacle), "{seen:?}");
    // Faint at first (the fingertips 14 cm over its top of the 20 cm range: 0.3), then
    // nearer with every step down, straight down at the end.
    let last = seen[seen.len() - 2];
    assert!(last.0 > 0.95 && last.1 < -0.9, "{seen:?}");
    assert!(seen[0].0 < 0.5, "{seen:?}");
    assert!(
        seen.windows(2).filter(|w| w[1].0 < w[0].0 - 1e-4).count() <= 2,
        "the proximity fell on the way down: {seen:?}"
    );
    // The same descent without the pillar: nothing there, nothing seen, nothing hit.
    env.reset_to(&layout());
    for _ in 0..300 {
        let r = env.step(&toward(&kin, &env, below, -1.0));
        assert!(!r.terminated, "{:?}", env.outcome());
        assert_eq!(tool(&env).0, 0.0);
    }
}

#[test]
fn physics_shows_the_policy_what_training_showed_it() {
    let model = model();
    let kin = ArmKinematics::new(&model);
    let body = ArmBody::new(&model).unwrap();
    let config = PickPlaceTaskConfig::default();
    let mut env = env(&model, config.clone());
    let urdf = arm_cell::AssetRoot::locate().unwrap().urdf();
    let xml = std::fs::read_to_string(&urdf).unwrap();
    let l = PickPlaceLayout {
        others: Arc::from([pillar(0.40, 0.12, 0.05, 0.20)]),
        ..layout()
    };
    let scene = layout_scene(&config, &l);
    let mut world = SimWorld::new(&xml, "urdf", &model, &scene, PhysicsConfig::default()).unwrap();
    let block = scene.object(BLOCK_ID).unwrap().clone();
    // Beside the pillar, and over the block.
    for (k, target) in [
        Point3::new(0.40, 0.05, 0.18),
        Point3::new(0.45, -0.15, 0.08),
    ]
    .into_iter()
    .enumerate()
    {
        let q = kin
            .inverse_tcp_position(&target, &HOME, &IkOptions::pointing_down())
            .unwrap()
            .q;
        env.reset_to(&PickPlaceLayout {
            start: q,
            ..l.clone()
        });
        world.reset(&q).unwrap();
        let mut observer = PhysicsObserver::new(&world, &body, &block, BIN_ID);
        let physics = observation(&config, &observer.state(&world));
        let kinematic = env.observation();
        for (i, (a, b)) in kinematic.iter().zip(&physics).enumerate() {
            assert!(
                (a - b).abs() < 2e-3,
                "value {i}: {a} in training, {b} in physics"
            );
        }
        let seen = rl_planner::policy::observation::pick_place_layout::OBSTACLES;
        assert_eq!(
            kinematic[seen + 11] > 0.5,
            k == 0,
            "the tool's proximity: {kinematic:?}"
        );
    }
}

#[test]
fn a_cluttered_task_draws_the_experiments_cells_and_evaluates_on_them() {
    let model = model();
    let mut run = short_task(1024);
    run.task.clutter = Some(ClutteredScenes::default());
    let pool = LayoutPool::sample(&ArmKinematics::new(&model), &run.task, 100, 5);
    assert!(pool.placements.len() >= 80, "{}", pool.placements.len());
    // Every cell has a pillar at least, and the block stands where the experiment puts
    // blocks (0.30–0.60 m from the base axis, within 65° of +x), turned up to 0.5 rad.
    for p in &pool.placements {
        assert!(p.others.iter().any(|o| o.kind == ObjectKind::Obstacle));
        let r = p.block.x.hypot(p.block.y);
        assert!((0.30..=0.60).contains(&r), "{r}");
        assert!(p.block.y.atan2(p.block.x).abs() <= 65f64.to_radians() + 1e-9);
        assert!(p.block_yaw.abs() <= 0.5);
    }
    let layouts = evaluation_layouts(&run, &model);
    assert_eq!(layouts.len(), run.evaluation.episodes);
    assert!(layouts.iter().all(|l| !l.others.is_empty()));
}

#[test]
fn a_start_closed_on_nothing_is_a_third_of_the_pregrasp_starts_and_the_policy_can_open_and_grasp_from_it(
) {
    let model = model();
    let kin = ArmKinematics::new(&model);
    let config = PickPlaceTaskConfig {
        pregrasp_start_probability: 0.3,
        holding_start_probability: 0.2,
        ..Default::default()
    };
    let pool = LayoutPool::sample(&kin, &config, 64, 3);
    let mut rng = Rng::new(4);
    let n = 3000;
    let closed = (0..n)
        .filter(|_| {
            let l = pool.draw_training(&config, &model.arm_limits(), &mut rng);
            l.closed && !l.holding
        })
        .count();
    assert!(
        (0.07..0.13).contains(&(closed as f64 / n as f64)),
        "{closed} of {n}"
    );
    // Closed, empty, 5 cm over the block: open, come down, close.
    let mut env = env(&model, config);
    let l = layout();
    let above = |h: f64| l.block + nalgebra::Vector3::z() * h;
    let start = kin
        .inverse_tcp_position(&above(0.05), &HOME, &IkOptions::pointing_down())
        .unwrap()
        .q;
    env.reset_to(&PickPlaceLayout {
        start,
        closed: true,
        ..l.clone()
    });
    assert!(env.gripper().is_closed() && !env.gripper().is_holding());
    assert_eq!(
        env.observation()[rl_planner::policy::observation::pick_place_layout::CLOSED],
        1.0
    );
    let ended = follow(
        &kin,
        &mut env,
        &[above(0.05), above(0.0)],
        -1.0,
        &mut Vec::new(),
    );
    assert_eq!(ended, None, "{:?}", env.outcome());
    assert!(!env.gripper().is_closed());
    env.step(&toward(&kin, &env, l.block, 1.0));
    assert!(env.gripper().is_holding());
}

#[test]
fn approach_starts_spread_from_the_evaluation_starts_to_just_over_the_block_with_the_fingers_open()
{
    let model = model();
    let kin = ArmKinematics::new(&model);
    let config = PickPlaceTaskConfig {
        approach_start_probability: 1.0,
        ..Default::default()
    };
    let pool = LayoutPool::sample(&kin, &config, 64, 3);
    let mut rng = Rng::new(5);
    // How far (m) the TCP starts from where the segments end, over each block: the
    // segments' whole length is covered, near and far.
    let height = rl_training::pick_place::layout::PREGRASP_HEIGHTS[1];
    let offsets: Vec<f64> = (0..400)
        .map(|_| {
            let l = pool.draw_training(&config, &model.arm_limits(), &mut rng);
            assert!(!l.closed && !l.holding);
            let over = l.block + nalgebra::Vector3::z() * height;
            (kin.tcp_position(&l.start) - over).norm()
        })
        .collect();
    let near = offsets.iter().filter(|d| **d < 0.03).count();
    let far = offsets.iter().filter(|d| **d > 0.20).count();
    assert!(near > 20 && far > 100, "{near} near, {far} far of 400");
    let too_many = PickPlaceTaskConfig {
        pregrasp_start_probability: 0.5,
        holding_start_probability: 0.3,
        approach_start_probability: 0.3,
        ..Default::default()
    };
    assert!(too_many.problem().unwrap().contains("approach"));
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
    let body = ArmBody::new(&model).unwrap();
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
    let e = run_pick_place(&mut world, &policy, &body, BLOCK_ID, BIN_ID, 12.0).unwrap();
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
    let e = run_pick_place(&mut world, &policy, &body, "red_block", "red_bin", 12.0).unwrap();
    println!("default scene, red block to red bin: {e:?}");
    assert!(e.success, "{e:?}");
    // The scene's ids are checked.
    assert!(matches!(
        run_pick_place(&mut world, &policy, &body, "purple_block", "red_bin", 5.0),
        Err(PickPlaceError::MissingObject(id)) if id == "purple_block"
    ));
    assert!(matches!(
        run_pick_place(&mut world, &policy, &body, "red_bin", "red_bin", 5.0),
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
        approach_start_probability: defaults.approach_start_probability,
        max_steps: defaults.max_steps,
        clutter: defaults.clutter.clone(),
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
        ..l.clone()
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

/// The shipped whole-task config.
fn shipped_run() -> PickPlaceTrainingConfig {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../params/training/pick_place.yaml");
    PickPlaceTrainingConfig::from_yaml_file(&path).unwrap()
}

#[test]
fn the_scripted_grasp_grasps_in_most_held_out_cells_without_touching_anything() {
    let model = model();
    let run = shipped_run();
    let layouts = evaluation_layouts(&run, &model);
    let task = Arc::new(run.task.clone());
    let mut env = rl_training::pick_place::evaluation_envs(&model, &task, &layouts, 1)
        .pop()
        .unwrap();
    let mut outcomes = std::collections::BTreeMap::<_, usize>::new();
    for l in &layouts {
        env.reset_to(l);
        while let Some(a) = scripted_grasp(&env) {
            let r = env.step(&a);
            if r.terminated || r.truncated {
                break;
            }
        }
        *outcomes.entry((env.outcome(), env.grasped())).or_default() += 1;
    }
    // It knows nothing of the pillars and bins on its joint-space way (6 % of cells).
    let grasped = outcomes[&(EpisodeOutcome::Running, true)];
    assert!(grasped >= layouts.len() * 9 / 10, "{outcomes:?}");
}

#[test]
fn demonstrations_keep_grasping_episodes_only_with_the_scripted_actions_not_the_noisy_ones() {
    let model = model();
    let run = shipped_run();
    let pool = Arc::new(LayoutPool::sample(
        &ArmKinematics::new(&model),
        &run.task,
        64,
        9,
    ));
    let demonstrate = |noise: f64| {
        let mut env = PickPlaceEnv::new(
            &model,
            Arc::new(run.task.clone()),
            Arc::clone(&pool),
            Rng::new(1),
        );
        let config = DemonstrationConfig {
            episodes: 16,
            noise,
            ..Default::default()
        };
        demonstration::demonstrate(&mut env, &config, &mut Rng::new(2))
    };
    let (clean, noisy) = (demonstrate(0.0), demonstrate(0.2));
    let n = PickPlaceEnv::ACTION_SIZE;
    for shown in [&clean, &noisy] {
        assert_eq!(shown.episodes, 16, "of {} tried", shown.tried);
        let steps = shown.steps(n);
        assert_eq!(
            shown.observations.len(),
            steps * PickPlaceEnv::OBSERVATION_SIZE
        );
        let rows: Vec<&[f32]> = shown.actions.chunks(n).collect();
        // Every kept episode ends on the close that grasped; before it the gripper keeps
        // open fingers, or opens fingers closed on nothing.
        let count = |g: f32| rows.iter().filter(|a| a[6] == g).count();
        let closes = count(demonstration::CLOSE);
        assert!(
            (16..=32).contains(&closes),
            "{closes} closes in {steps} steps"
        );
        assert_eq!(
            count(demonstration::KEEP) + count(demonstration::OPEN) + closes,
            steps
        );
        assert!(count(demonstration::KEEP) > steps / 2);
        assert!(rows.iter().all(|a| a[..6].iter().all(|v| v.abs() <= 1.0)));
    }
    // From the same first start, the first action recorded is the same with noise and
    // without (the controller's, not what was executed); the next differ, as the noisy
    // step left the arm elsewhere.
    assert_eq!(clean.actions[..n], noisy.actions[..n]);
    assert_ne!(clean.actions[n..2 * n], noisy.actions[n..2 * n]);
}

#[test]
fn a_run_with_demonstrations_imitates_them_and_one_for_a_task_without_a_demonstrator_is_refused() {
    let model = model();
    let imitating = |pretrain_steps: usize| {
        let mut run = short_task(8 * 1024);
        run.task.max_steps = 120;
        run.demonstrations = Some(DemonstrationConfig {
            episodes: 32,
            pretrain_steps,
            weight: 1.0,
            until: 1.0,
            noise: 0.2,
        });
        let o = rl_training::train(&run, &model, |_| {}, |_, _| {}).unwrap();
        o.updates
            .iter()
            .map(|u| (u.imitation_weight, u.imitation_loss))
            .collect::<Vec<_>>()
    };
    let losses = imitating(0);
    let (first, last) = (losses[0], *losses.last().unwrap());
    assert!(first.0 == 1.0 && last.0 > 0.0, "{losses:?}");
    // The first update's loss is its epochs' mean, already partly learnt.
    assert!(
        last.1 < 0.6 * first.1,
        "imitation did not learn: {losses:?}"
    );
    // Cloned before the first rollout, the policy starts where the other ends.
    let pretrained = imitating(400);
    assert!(
        pretrained[0].1 < last.1,
        "pretraining did not clone: {pretrained:?} against {losses:?}"
    );
    // Without the section a run imitates nothing.
    let plain = rl_training::train(&short_task(1024), &model, |_| {}, |_, _| {}).unwrap();
    assert!(plain.updates.iter().all(|u| u.imitation_loss == 0.0));
    let reach = "demonstrations: { episodes: 8 }\n";
    let e = rl_training::ReachTrainingConfig::from_yaml_str(reach, "reach.yaml")
        .expect_err("a reach run with demonstrations is refused");
    assert!(e.to_string().contains("no demonstrator"), "{e}");
}
