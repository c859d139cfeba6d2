//! The RL environment of one sub-goal: the paper's 18-value state (q, q̇, TCP xyz, target
//! xyz), 6 normalised joint-velocity actions, the [`ReachTaskConfig`] reward, on any
//! [`ArmBackend`]: the kinematic model for training, rapier physics for evaluation.

use std::sync::Arc;

use arm_cell::HOME;
use arm_model::{JointLimits, JointVector, RobotModel, ARM_DOF};
use nalgebra::{Point3, Vector3};
use rl_planner::policy::{joint_velocities, observation, ACTION_SIZE, OBSERVATION_SIZE};
use sim_node::{ArmBackend, KinematicArmBackend};

use super::targets::ReachablePool;
use super::task::ReachTaskConfig;
use crate::environment::{Environment, StepResult};
use crate::rng::Rng;

/// One reach episode: where the arm starts and where the tool must go.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ReachEpisode {
    pub start: JointVector,
    pub target: Point3<f64>,
}

/// How a reach episode ended.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum ReachEnding {
    Running,
    Reached,
    /// The TCP went below the floor height.
    HitFloor,
    TimeLimit,
}

/// A start pose and a target as the task draws them: HOME plus noise or, with the task's
/// probability, a reachable pose of the workspace; the target from the pool.
pub fn draw_episode(
    config: &ReachTaskConfig,
    pool: &ReachablePool,
    limits: &[JointLimits; ARM_DOF],
    rng: &mut Rng,
) -> ReachEpisode {
    let start = if rng.uniform() < config.random_start_probability {
        pool.configurations[rng.index(pool.len())]
    } else {
        let n = config.home_noise;
        std::array::from_fn(|i| limits[i].clamp_position(HOME[i] + rng.range(-n, n)))
    };
    ReachEpisode {
        start,
        target: pool.points[rng.index(pool.len())],
    }
}

pub struct ReachEnv<B: ArmBackend> {
    pub backend: B,
    config: Arc<ReachTaskConfig>,
    targets: Arc<ReachablePool>,
    velocity_limits: JointVector,
    target: Point3<f64>,
    steps: usize,
    ending: ReachEnding,
    rng: Rng,
}

impl<B: ArmBackend> ReachEnv<B> {
    pub fn new(
        backend: B,
        config: Arc<ReachTaskConfig>,
        targets: Arc<ReachablePool>,
        rng: Rng,
    ) -> Self {
        assert!(!targets.is_empty(), "the target pool is empty");
        let velocity_limits = backend.joint_limits().map(|l| l.velocity);
        let mut env = ReachEnv {
            backend,
            config,
            targets,
            velocity_limits,
            target: Point3::origin(),
            steps: 0,
            ending: ReachEnding::Running,
            rng,
        };
        Environment::reset(&mut env);
        env
    }

    pub fn config(&self) -> &ReachTaskConfig {
        &self.config
    }

    pub fn target(&self) -> Point3<f64> {
        self.target
    }

    pub fn observation(&self) -> [f32; OBSERVATION_SIZE] {
        observation(
            &self.backend.joint_positions(),
            &self.backend.joint_velocities(),
            &self.backend.tcp_position(),
            &self.target,
        )
    }

    fn tool_z_z(&self) -> f64 {
        (self.backend.tcp_pose().rotation * Vector3::z()).z
    }

    pub fn distance(&self) -> f64 {
        (self.backend.tcp_position() - self.target).norm()
    }
}

impl<B: ArmBackend> Environment for ReachEnv<B> {
    type Episode = ReachEpisode;
    type Ending = ReachEnding;
    const OBSERVATION_SIZE: usize = OBSERVATION_SIZE;
    const ACTION_SIZE: usize = ACTION_SIZE;

    fn reset(&mut self) {
        let episode = draw_episode(
            &self.config,
            &self.targets,
            self.backend.joint_limits(),
            &mut self.rng,
        );
        self.reset_to(&episode);
    }

    fn reset_to(&mut self, episode: &ReachEpisode) {
        self.backend
            .reset(&episode.start)
            .expect("start poses come from within the joint limits");
        self.target = episode.target;
        self.steps = 0;
        self.ending = ReachEnding::Running;
    }

    fn observe(&self, out: &mut [f32]) {
        out.copy_from_slice(&self.observation());
    }

    fn step(&mut self, action: &[f32]) -> StepResult {
        let cmd = joint_velocities(action, &self.velocity_limits, self.config.action_scale);
        let previous_distance = self.distance();
        self.backend.advance(&cmd, self.config.dt());
        self.steps += 1;
        let tcp = self.backend.tcp_position();
        let distance = (tcp - self.target).norm();
        let tz = self.tool_z_z();
        let success = self.config.success(distance, tz);
        let hit_floor = tcp.z < self.config.floor_z;
        let truncated = !(success || hit_floor) && self.steps >= self.config.max_steps;
        self.ending = if success {
            ReachEnding::Reached
        } else if hit_floor {
            ReachEnding::HitFloor
        } else if truncated {
            ReachEnding::TimeLimit
        } else {
            ReachEnding::Running
        };
        StepResult {
            reward: self
                .config
                .reward(previous_distance, distance, tz, success, hit_floor),
            terminated: success || hit_floor,
            truncated,
            success,
            distance,
        }
    }

    fn ending(&self) -> ReachEnding {
        self.ending
    }

    fn tcp_position(&self) -> Point3<f64> {
        self.backend.tcp_position()
    }

    fn dt(&self) -> f64 {
        self.config.dt()
    }
}

/// The kinematic training environment of `model` with the task's acceleration limit.
pub fn kinematic_env(
    model: &RobotModel,
    config: Arc<ReachTaskConfig>,
    targets: Arc<ReachablePool>,
    rng: Rng,
) -> ReachEnv<KinematicArmBackend> {
    let mut backend = KinematicArmBackend::new(model);
    backend
        .arm_mut()
        .set_acceleration_limits([config.acceleration_limit; ARM_DOF])
        .expect("ReachTaskConfig::problem checks the acceleration limit");
    ReachEnv::new(backend, config, targets, rng)
}
