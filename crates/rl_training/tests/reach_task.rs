//! The reach task is solvable as posed: a resolved-rate controller (the Jacobian
//! pseudo-inverse on the position error) reaches the targets within the episode limit, so
//! a policy that fails to learn it fails on its own account.

use std::sync::Arc;

use arm_model::{ArmKinematics, RobotModel};
use nalgebra::{Matrix3x6, Vector3};
use rl_training::reach::kinematic_env;
use rl_training::{Environment, ReachTaskConfig as TaskConfig, ReachablePool, Rng};
use sim_node::ArmBackend;

#[test]
fn a_jacobian_controller_solves_the_reach_task_within_the_episode_limit() {
    let model = RobotModel::from_urdf_file(arm_cell::AssetRoot::locate().unwrap().urdf()).unwrap();
    let kin = ArmKinematics::new(&model);
    let task = Arc::new(TaskConfig::default());
    let pool = Arc::new(ReachablePool::sample(&kin, &task.workspace, 200, 3));
    assert!(pool.len() > 150, "pool {}", pool.len());
    let mut env = kinematic_env(&model, Arc::clone(&task), pool, Rng::new(5));
    let mut successes = 0;
    let mut steps_total = 0;
    for _ in 0..50 {
        env.reset();
        loop {
            let q = env.backend.joint_positions();
            let j = kin.tcp_jacobian(&q);
            let jp: Matrix3x6<f64> = j.fixed_rows::<3>(0).into();
            let err: Vector3<f64> = env.target() - env.backend.tcp_position();
            let dq = jp.transpose()
                * (jp * jp.transpose() + nalgebra::Matrix3::identity() * 1e-3)
                    .try_inverse()
                    .unwrap()
                * (err * 3.0);
            let a: Vec<f32> = dq.iter().map(|v| v.clamp(-1.0, 1.0) as f32).collect();
            let r = env.step(&a);
            steps_total += 1;
            if r.terminated || r.truncated {
                successes += r.success as usize;
                break;
            }
        }
    }
    assert!(successes >= 48, "{successes}/50 in {steps_total} steps");
}
