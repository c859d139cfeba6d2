//! The whole pick-and-place as one RL task (the paper's pure-RL baseline): where blocks,
//! bins and start poses come from, the gripper's action thresholds, the episode limits and
//! the composite reward r = w_target·r_target + w_dist·r_dist + w_place·r_place.

use serde::Deserialize;

use arm_cell::Workspace;

use super::scenes::ClutteredScenes;

/// An axis-aligned rectangle on the table (base frame, m).
#[derive(Clone, Copy, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TableRegion {
    pub min: [f64; 2],
    pub max: [f64; 2],
}

impl TableRegion {
    fn problem(&self, name: &str) -> Option<String> {
        (0..2)
            .find(|&k| {
                !(self.min[k].is_finite() && self.max[k].is_finite() && self.min[k] < self.max[k])
            })
            .map(|k| format!("task.{name} axis {k}: min must be below max"))
    }
}

/// Everything that defines the pick-and-place task; the training config's `task:` section.
/// The observation and the gripper thresholds depend on it too, so the config a policy was
/// trained with is the one to run it with.
#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct PickPlaceTaskConfig {
    /// Control rate (Hz): one action per 1/rate s.
    pub control_rate: f64,
    /// Episode limit in control steps (time-limit truncation, not failure).
    pub max_steps: usize,
    /// r_target: the bonus on the step the block is grasped, and its weight.
    pub target_bonus: f64,
    pub target_weight: f64,
    /// r_dist = −(distance of the TCP to the grasp goal) per step of the grasp phase.
    pub distance_weight: f64,
    /// r_place = place_bonus on a release over the bin − place_distance_coef·(distance of
    /// the held block to the place goal) per step of the place phase; and its weight.
    pub place_bonus: f64,
    pub place_distance_coef: f64,
    pub place_weight: f64,
    /// Potential-based shaping (Ng et al. 1999) on the phase's goal distance, per step:
    /// progress_weight·(d_before − d_after), within one phase; 0 is the paper's reward.
    pub progress_weight: f64,
    /// Weight of −(1 − cos tilt) per step: keeps the tool pointing down.
    pub orientation_weight: f64,
    /// Cost of every control step, in both phases; 0 is the paper's reward. It makes
    /// hovering over the block until the time limit (a few reward points otherwise) cost
    /// more than a try at the grasp, which risks the failure penalty.
    pub time_weight: f64,
    /// Cost of closing the gripper on nothing.
    pub empty_close_penalty: f64,
    /// Cost of an episode-ending failure: a collision with the table or a bin, knocking
    /// the block with the fingers, or letting the block go outside the bin.
    pub failure_penalty: f64,
    /// The gripper action closes above this value and opens below `open_threshold`; in
    /// between the gripper keeps its state, so exploration noise does not drop a block.
    pub close_threshold: f64,
    pub open_threshold: f64,
    /// Action 1.0 commands this fraction of each joint's velocity limit.
    pub action_scale: f64,
    /// Joint acceleration limit of the kinematic training model (rad/s²).
    pub acceleration_limit: f64,
    /// When set, each episode's block and bin come from a cluttered cell of this
    /// distribution (the experiment's), with the other blocks, bins and pillars standing
    /// around them as obstacles; the regions, separation and yaw range below are unused.
    pub clutter: Option<ClutteredScenes>,
    /// Where block centres are drawn (on the table) and where bin centres are drawn.
    pub block_region: TableRegion,
    pub bin_region: TableRegion,
    /// Least distance between the block and the bin centre along either table axis
    /// (Chebyshev, m): the fingers must fit beside the bin wall.
    pub min_separation: f64,
    /// Block yaw drawn uniformly in ±this (rad).
    pub block_yaw_range: f64,
    /// Edge of the cube block, full extents of the bin and its wall thickness (m); the
    /// rapier scenes are built with the same.
    pub block_size: f64,
    pub bin_size: [f64; 3],
    pub bin_wall: f64,
    /// Grasp goal funnel: far from the block (horizontally) the grasp goal is this high
    /// above it, and it comes down `funnel_slope` m per m of horizontal approach, so the
    /// fingers come down over the block instead of sweeping into it.
    pub approach_height: f64,
    pub funnel_slope: f64,
    /// Place goal: the block's bottom this far above the bin's rim, higher while far
    /// (the same funnel, so the carry lifts the block over the rim first).
    pub place_clearance: f64,
    /// A release counts as a placement when the block's centre is within this of the bin
    /// centre horizontally and its bottom at most `release_max_height` above the rim.
    pub place_tolerance: f64,
    pub release_max_height: f64,
    /// Start poses: HOME plus uniform noise of this amplitude (rad) ...
    pub home_noise: f64,
    /// ... or, with this probability, a tool-down pose over a point of this region.
    pub random_start_probability: f64,
    pub start_region: Workspace,
    /// Training only (evaluation always starts as above): with this probability an
    /// episode starts with the fingers a few cm over the block (open, or a third of the
    /// time closed on nothing, as a close too early leaves them), and with
    /// `holding_start_probability` with the block already in the closed gripper over the
    /// workspace. The policy, reward and task are unchanged; the starts only let PPO see
    /// grasps and releases early instead of waiting for random exploration to find them.
    pub pregrasp_start_probability: f64,
    pub holding_start_probability: f64,
    /// Training only: with this probability an episode starts on the way to the block, at
    /// a uniform fraction of the joint-space segment from an evaluation start to the pose
    /// 5 cm over the block, gripper open. Why: the grasp's reward then reaches the far
    /// starts' value in steps, instead of waiting for a lucky approach.
    pub approach_start_probability: f64,
}

impl Default for PickPlaceTaskConfig {
    fn default() -> Self {
        PickPlaceTaskConfig {
            control_rate: 60.0,
            max_steps: 450,
            target_bonus: 100.0,
            target_weight: 10.0,
            distance_weight: 1.0,
            place_bonus: 100.0,
            place_distance_coef: 0.1,
            place_weight: 10.0,
            progress_weight: 100.0,
            orientation_weight: 0.5,
            time_weight: 0.0,
            empty_close_penalty: 1.0,
            failure_penalty: 200.0,
            close_threshold: 0.5,
            open_threshold: -0.5,
            action_scale: 1.0,
            acceleration_limit: arm_model::DEFAULT_ACCELERATION_LIMIT,
            clutter: None,
            // The default scenes' blocks (x 0.40–0.52, |y| ≤ 0.20) and bins (x 0.28–0.62,
            // |y| ≤ 0.40) with a margin.
            block_region: TableRegion {
                min: [0.32, -0.28],
                max: [0.58, 0.28],
            },
            bin_region: TableRegion {
                min: [0.26, -0.40],
                max: [0.64, 0.40],
            },
            min_separation: 0.17,
            block_yaw_range: 0.3,
            block_size: arm_cell::DEFAULT_BLOCK_SIZE,
            bin_size: [0.16, 0.16, 0.08],
            bin_wall: 0.01,
            approach_height: 0.10,
            funnel_slope: 3.0,
            place_clearance: 0.04,
            place_tolerance: 0.04,
            release_max_height: 0.15,
            home_noise: 0.05,
            random_start_probability: 0.5,
            // Above the bins' rims with the gripper's length to spare.
            start_region: Workspace {
                min: [0.25, -0.40, 0.16],
                max: [0.62, 0.40, 0.38],
            },
            pregrasp_start_probability: 0.0,
            holding_start_probability: 0.0,
            approach_start_probability: 0.0,
        }
    }
}

/// The phase of an episode, switched by the gripper state (holding or not).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Phase {
    /// Bring the open fingers around the block and close.
    Grasp,
    /// Carry the held block over the bin and open.
    Place,
}

/// What happened on one control step, for the reward.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct StepEvents {
    /// Distance to the phase goal before and after the step (the phase at the step start).
    pub distance_before: f64,
    pub distance_after: f64,
    /// The phase changed on this step (a grasp): no progress term across the switch.
    pub phase_changed: bool,
    pub grasped: bool,
    pub empty_close: bool,
    pub placed: bool,
    pub failed: bool,
    /// 1 − cos of the tool axis' angle to straight down.
    pub tilt_cost: f64,
}

impl PickPlaceTaskConfig {
    pub fn dt(&self) -> f64 {
        1.0 / self.control_rate
    }

    /// Height of the bin's rim above the table.
    pub fn bin_top(&self, bin_centre_z: f64) -> f64 {
        bin_centre_z + 0.5 * self.bin_size[2]
    }

    /// The first thing wrong with the config, if any.
    pub fn problem(&self) -> Option<String> {
        let positive = [
            ("control_rate", self.control_rate),
            ("action_scale", self.action_scale),
            ("acceleration_limit", self.acceleration_limit),
            ("block_size", self.block_size),
            ("bin_wall", self.bin_wall),
            ("place_tolerance", self.place_tolerance),
            ("release_max_height", self.release_max_height),
            ("min_separation", self.min_separation),
        ];
        if let Some((name, v)) = positive.iter().find(|(_, v)| !(v.is_finite() && *v > 0.0)) {
            return Some(format!("task.{name} = {v} must be finite and positive"));
        }
        if self.max_steps == 0 {
            return Some("task.max_steps must be at least 1".into());
        }
        let p = [
            self.random_start_probability,
            self.pregrasp_start_probability,
            self.holding_start_probability,
            self.approach_start_probability,
        ];
        if p.iter().any(|v| !(0.0..=1.0).contains(v)) || p[1] + p[2] + p[3] > 1.0 {
            return Some(
                "task start probabilities must be in [0, 1], pregrasp + holding + approach at most 1"
                    .into(),
            );
        }
        if !(self.open_threshold < self.close_threshold
            && (-1.0..=1.0).contains(&self.open_threshold)
            && (-1.0..=1.0).contains(&self.close_threshold))
        {
            return Some(
                "task.open_threshold must be below task.close_threshold, both in [-1, 1]".into(),
            );
        }
        if self.bin_size.iter().any(|v| !(v.is_finite() && *v > 0.0))
            || 2.0 * self.bin_wall >= self.bin_size[0].min(self.bin_size[1])
        {
            return Some("task.bin_size must be positive and wider than two walls".into());
        }
        let finite = [
            self.target_bonus,
            self.target_weight,
            self.distance_weight,
            self.place_bonus,
            self.place_distance_coef,
            self.place_weight,
            self.progress_weight,
            self.orientation_weight,
            self.time_weight,
            self.empty_close_penalty,
            self.failure_penalty,
            self.block_yaw_range,
            self.approach_height,
            self.funnel_slope,
            self.place_clearance,
            self.home_noise,
        ];
        if finite.iter().any(|v| !v.is_finite()) {
            return Some("task weights, penalties and funnel values must be finite".into());
        }
        if let Some(p) = self.clutter.as_ref().and_then(ClutteredScenes::problem) {
            return Some(format!("task.{p}"));
        }
        self.block_region
            .problem("block_region")
            .or_else(|| self.bin_region.problem("bin_region"))
            .or_else(|| self.start_region.problem())
    }

    /// The per-step reward: the paper's composite (10·r_target + 1·r_dist + 10·r_place
    /// with the default weights) plus the shaping and penalty terms above.
    pub fn reward(&self, phase: Phase, e: &StepEvents) -> f64 {
        let mut r = -self.orientation_weight * e.tilt_cost - self.time_weight;
        if !e.phase_changed {
            r += self.progress_weight * (e.distance_before - e.distance_after);
        }
        match phase {
            Phase::Grasp => {
                let r_dist = -e.distance_after;
                let r_target = if e.grasped { self.target_bonus } else { 0.0 };
                r += self.distance_weight * r_dist + self.target_weight * r_target;
                if e.empty_close {
                    r -= self.empty_close_penalty;
                }
            }
            Phase::Place => {
                let mut r_place = -self.place_distance_coef * e.distance_after;
                if e.placed {
                    r_place += self.place_bonus;
                }
                r += self.place_weight * r_place;
            }
        }
        if e.failed {
            r -= self.failure_penalty;
        }
        r
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_composite_reward_has_the_papers_terms_per_phase() {
        let c = PickPlaceTaskConfig {
            progress_weight: 0.0,
            orientation_weight: 0.0,
            ..Default::default()
        };
        let e = StepEvents {
            distance_after: 0.3,
            ..Default::default()
        };
        // Grasp phase: 1·r_dist.
        assert!((c.reward(Phase::Grasp, &e) + 0.3).abs() < 1e-12);
        // Place phase: 10·r_place = 10·(−0.1·d).
        assert!((c.reward(Phase::Place, &e) + 0.3).abs() < 1e-12);
        // The grasp is worth 10·100 on its step; the placement 10·100.
        let g = StepEvents { grasped: true, ..e };
        assert!((c.reward(Phase::Grasp, &g) - (1000.0 - 0.3)).abs() < 1e-9);
        let p = StepEvents { placed: true, ..e };
        assert!((c.reward(Phase::Place, &p) - (1000.0 - 0.3)).abs() < 1e-9);
        // Failures and empty closes cost.
        let f = StepEvents { failed: true, ..e };
        assert!((c.reward(Phase::Place, &f) + 200.3).abs() < 1e-9);
        let x = StepEvents {
            empty_close: true,
            ..e
        };
        assert!((c.reward(Phase::Grasp, &x) + 1.3).abs() < 1e-9);
    }

    #[test]
    fn every_step_costs_the_time_weight_in_either_phase() {
        let c = PickPlaceTaskConfig {
            orientation_weight: 0.0,
            distance_weight: 0.0,
            place_distance_coef: 0.0,
            time_weight: 0.2,
            ..Default::default()
        };
        let e = StepEvents::default();
        assert!((c.reward(Phase::Grasp, &e) + 0.2).abs() < 1e-12);
        assert!((c.reward(Phase::Place, &e) + 0.2).abs() < 1e-12);
    }

    #[test]
    fn progress_counts_within_a_phase_only() {
        let c = PickPlaceTaskConfig {
            orientation_weight: 0.0,
            distance_weight: 0.0,
            place_distance_coef: 0.0,
            ..Default::default()
        };
        let e = StepEvents {
            distance_before: 0.30,
            distance_after: 0.29,
            ..Default::default()
        };
        assert!((c.reward(Phase::Grasp, &e) - 1.0).abs() < 1e-9);
        let switched = StepEvents {
            phase_changed: true,
            ..e
        };
        assert_eq!(c.reward(Phase::Grasp, &switched), 0.0);
    }

    #[test]
    fn bad_configs_are_named() {
        let c = PickPlaceTaskConfig {
            open_threshold: 0.6,
            ..Default::default()
        };
        assert!(c.problem().unwrap().contains("open_threshold"));
        let c = PickPlaceTaskConfig {
            bin_size: [0.01, 0.16, 0.08],
            ..Default::default()
        };
        assert!(c.problem().unwrap().contains("bin_size"));
        assert_eq!(PickPlaceTaskConfig::default().problem(), None);
    }
}
