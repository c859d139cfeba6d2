//! What the whole-task policy sees, computed alike from the kinematic model and from
//! rapier: the paper's state (q, q̇, end effector) with the block, the bin and the gripper
//! in place of the one target, and the phase's goal (the phase switched by the gripper
//! state, the goal by proximity: a funnel that brings the fingers down over the block, and
//! lifts the block over the bin's rim before it comes down to the release point), and the
//! obstacle nearest each stretch of the arm, from the collision model.

use arm_model::collision::{CollisionChecker, NearestPoints};
use arm_model::{JointVector, ARM_DOF};
use nalgebra::{Isometry3, Point3, Vector3};

use rl_planner::policy::observation::pick_place_layout as layout;
use rl_planner::policy::{
    obstacle_proximity, OBSTACLE_GROUPS, OBSTACLE_RANGE, PICK_PLACE_OBSERVATION_SIZE,
};

use super::task::{Phase, PickPlaceTaskConfig};

/// The state of one pick-and-place, whichever backend it comes from.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TaskState {
    pub q: JointVector,
    pub qdot: JointVector,
    pub tcp: Isometry3<f64>,
    /// Block centre.
    pub block: Point3<f64>,
    /// Bin centre (of its bounding box).
    pub bin: Point3<f64>,
    pub closed: bool,
    pub holding: bool,
    /// The obstacle nearest each of [`OBSTACLE_GROUPS`].
    pub nearest: Nearest,
}

/// The nearest obstacle to each stretch of the arm.
pub type Nearest = [Option<NearestPoints>; OBSTACLE_GROUPS.len()];

/// The nearest obstacles of `checker` (which holds the obstacles and the held block) at
/// `q` with the leading finger at `finger`, as far as the policy sees.
pub fn nearest_obstacles(checker: &CollisionChecker, q: &JointVector, finger: f64) -> Nearest {
    checker.nearest_points_by_anchor(q, finger, &OBSTACLE_GROUPS, OBSTACLE_RANGE)
}

impl TaskState {
    pub fn phase(&self) -> Phase {
        if self.holding {
            Phase::Place
        } else {
            Phase::Grasp
        }
    }

    pub fn tcp_position(&self) -> Point3<f64> {
        Point3::from(self.tcp.translation.vector)
    }
}

/// The phase's goal and the point that must reach it.
pub fn goal(config: &PickPlaceTaskConfig, s: &TaskState) -> (Point3<f64>, Point3<f64>) {
    let horizontal = |a: &Point3<f64>, b: &Point3<f64>| (a.x - b.x).hypot(a.y - b.y);
    let lift = |d: f64| {
        (config.funnel_slope * d)
            .min(config.approach_height)
            .max(0.0)
    };
    match s.phase() {
        Phase::Grasp => {
            let tcp = s.tcp_position();
            let d = horizontal(&tcp, &s.block);
            (s.block + Vector3::z() * lift(d), tcp)
        }
        Phase::Place => {
            let release_z =
                config.bin_top(s.bin.z) + config.place_clearance + 0.5 * config.block_size;
            let d = horizontal(&s.block, &s.bin);
            (Point3::new(s.bin.x, s.bin.y, release_z + lift(d)), s.block)
        }
    }
}

/// Distance of the controlled point to the phase's goal.
pub fn goal_distance(config: &PickPlaceTaskConfig, s: &TaskState) -> f64 {
    let (g, p) = goal(config, s);
    (g - p).norm()
}

pub fn observation(
    config: &PickPlaceTaskConfig,
    s: &TaskState,
) -> [f32; PICK_PLACE_OBSERVATION_SIZE] {
    use layout::*;
    let mut o = [0f32; PICK_PLACE_OBSERVATION_SIZE];
    for i in 0..ARM_DOF {
        o[Q + i] = s.q[i] as f32;
        o[QDOT + i] = s.qdot[i] as f32;
    }
    let tcp = s.tcp_position();
    let (g, p) = goal(config, s);
    let tool_z = s.tcp.rotation * Vector3::z();
    let block_local = s.tcp.inverse_transform_point(&s.block);
    for k in 0..3 {
        o[TCP + k] = tcp[k] as f32;
        o[BLOCK + k] = s.block[k] as f32;
        o[BIN + k] = s.bin[k] as f32;
        o[GOAL_ERROR + k] = (g[k] - p[k]) as f32;
        o[TOOL_Z + k] = tool_z[k] as f32;
        o[BLOCK_IN_TCP + k] = block_local[k] as f32;
    }
    o[CLOSED] = s.closed as u8 as f32;
    o[HOLDING] = s.holding as u8 as f32;
    let near = obstacle_proximity(&s.nearest);
    o[OBSTACLES..OBSTACLES + near.len()].copy_from_slice(&near);
    o
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{Translation3, UnitQuaternion};

    fn state(tcp: [f64; 3], holding: bool) -> TaskState {
        TaskState {
            q: [0.0; 6],
            qdot: [0.0; 6],
            tcp: Isometry3::from_parts(
                Translation3::new(tcp[0], tcp[1], tcp[2]),
                UnitQuaternion::from_axis_angle(&Vector3::x_axis(), std::f64::consts::PI),
            ),
            block: if holding {
                Point3::new(tcp[0], tcp[1], tcp[2])
            } else {
                Point3::new(0.45, 0.0, 0.02)
            },
            bin: Point3::new(0.3, 0.35, 0.04),
            closed: holding,
            holding,
            nearest: [None; 3],
        }
    }

    #[test]
    fn the_grasp_goal_funnels_down_onto_the_block() {
        let c = PickPlaceTaskConfig::default();
        // Far away: the goal is approach_height above the block.
        let (g, _) = goal(&c, &state([0.3, -0.2, 0.3], false));
        assert!((g - Point3::new(0.45, 0.0, 0.12)).norm() < 1e-12, "{g}");
        // Right above it: the goal is the block centre.
        let (g, p) = goal(&c, &state([0.45, 0.0, 0.15], false));
        assert!((g - Point3::new(0.45, 0.0, 0.02)).norm() < 1e-12, "{g}");
        assert!((p.z - 0.15).abs() < 1e-12);
        // 1 cm off: 3 cm up.
        let (g, _) = goal(&c, &state([0.46, 0.0, 0.15], false));
        assert!((g.z - 0.05).abs() < 1e-9, "{g}");
    }

    #[test]
    fn the_place_goal_is_over_the_bin_and_the_observation_has_the_phase() {
        let c = PickPlaceTaskConfig::default();
        let s = state([0.3, 0.35, 0.25], true);
        let (g, p) = goal(&c, &s);
        // Rim 0.08 + clearance 0.04 + half block 0.02.
        assert!((g - Point3::new(0.3, 0.35, 0.14)).norm() < 1e-12, "{g}");
        assert_eq!(p, s.block);
        let o = observation(&c, &s);
        assert_eq!(o[layout::HOLDING], 1.0);
        assert_eq!(o[layout::CLOSED], 1.0);
        assert!((o[layout::GOAL_ERROR + 2] + 0.11).abs() < 1e-6);
        // Tool down: its axis is −z.
        assert!((o[layout::TOOL_Z + 2] + 1.0).abs() < 1e-6);
        let o = observation(&c, &state([0.45, 0.0, 0.12], false));
        assert_eq!(o[layout::HOLDING], 0.0);
        // The block 10 cm below the TCP, along the tool axis.
        assert!((o[layout::BLOCK_IN_TCP + 2] - 0.10).abs() < 1e-6);
    }
}
