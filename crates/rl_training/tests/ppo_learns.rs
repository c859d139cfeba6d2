//! PPO learns a small reach task in seconds, and a policy that did not learn fails the
//! same check: the untrained policy's success is measured on the same episodes.

use arm_model::RobotModel;
use rl_training::training::train;
use rl_training::ReachTrainingConfig as TrainingConfig;

fn tiny_task(total_steps: u64) -> TrainingConfig {
    let yaml = format!(
        r#"
name: tiny_reach
seed: 3
total_steps: {total_steps}
pool_size: 256
evaluation: {{ every: 4096, episodes: 32, seed: 77 }}
task:
  # Targets in a 5 cm cube 0.2 m from the start: the policy must learn where to go.
  workspace: {{ min: [0.45, 0.12, 0.18], max: [0.50, 0.17, 0.23] }}
  random_start_probability: 0.0
  home_noise: 0.02
  max_steps: 120
  progress_weight: 100.0
ppo:
  n_envs: 8
  n_steps: 64
  minibatch_size: 64
  hidden: 64
  initial_log_std: -1.0
  features: kinematic
"#
    );
    TrainingConfig::from_yaml_str(&yaml, "tiny_reach").unwrap()
}

#[test]
fn ppo_learns_a_tiny_reach_task_and_an_untrained_policy_does_not_pass() {
    let model = RobotModel::from_urdf_file(arm_cell::AssetRoot::locate().unwrap().urdf()).unwrap();
    let untrained = train(&tiny_task(512), &model, |_| {}, |_, _| {}).unwrap();
    let before = untrained.evaluations.last().unwrap().success_rate;
    assert!(
        before < 0.5,
        "the untrained policy already succeeds {before}: the check could not fail"
    );
    let trained = train(&tiny_task(24_576), &model, |_| {}, |_, _| {}).unwrap();
    let after = trained.evaluations.last().unwrap().success_rate;
    let history: Vec<_> = trained
        .evaluations
        .iter()
        .map(|e| (e.env_steps, e.success_rate))
        .collect();
    assert!(
        after >= 0.9,
        "PPO reached only {after} success: {history:?}"
    );
}

#[test]
fn same_seed_same_training() {
    let model = RobotModel::from_urdf_file(arm_cell::AssetRoot::locate().unwrap().urdf()).unwrap();
    let a = train(&tiny_task(1024), &model, |_| {}, |_, _| {}).unwrap();
    let b = train(&tiny_task(1024), &model, |_| {}, |_, _| {}).unwrap();
    let returns = |o: &rl_training::TrainingOutcome| {
        o.updates
            .iter()
            .map(|u| (u.policy_loss, u.value_loss))
            .collect::<Vec<_>>()
    };
    assert_eq!(
        returns(&a),
        returns(&b),
        "training is not reproducible from its seed"
    );
    let obs = [0.1f32; 18];
    assert_eq!(a.policy.act(&obs).unwrap(), b.policy.act(&obs).unwrap());
}

#[test]
fn every_iteration_says_where_its_time_went_and_the_parts_fit_in_the_run() {
    let model = RobotModel::from_urdf_file(arm_cell::AssetRoot::locate().unwrap().urdf()).unwrap();
    let o = train(&tiny_task(2048), &model, |_| {}, |_, _| {}).unwrap();
    for u in &o.updates {
        assert!(
            u.environment_s > 0.0 && u.sampling_s > 0.0 && u.update_s > 0.0,
            "update {} did not time its parts: {u:?}",
            u.update
        );
    }
    let parts: f64 = o
        .updates
        .iter()
        .map(|u| u.environment_s + u.sampling_s + u.update_s)
        .sum();
    assert!(
        parts + o.evaluation_s <= o.wall_s,
        "the parts ({parts} s + evaluation {} s) exceed the run's {} s",
        o.evaluation_s,
        o.wall_s
    );
}
