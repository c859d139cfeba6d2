//! Where an episode's block, bin and start pose come from: block and bin centres drawn
//! over the task's table regions (or a cluttered cell's block and bin, with what else
//! stands on its table), kept when the arm reaches them with the tool pointing down (the
//! grasp, the approach above it and the release point over the bin) and when they stand
//! apart; start poses near HOME or over the workspace.

use std::sync::Arc;

use arm_cell::{cell_table, ObjectKind, Scene, SceneObject, HOME};
use arm_model::{ArmKinematics, JointLimits, JointVector, ARM_DOF};
use nalgebra::Point3;

use super::scenes::draw_scene;
use super::task::PickPlaceTaskConfig;
use crate::reach::targets::reach_down;
use crate::reach::ReachablePool;
use crate::rng::Rng;

/// One episode's set-up.
#[derive(Clone, Debug, PartialEq)]
pub struct PickPlaceLayout {
    pub block: Point3<f64>,
    pub block_yaw: f64,
    pub bin: Point3<f64>,
    /// What else stands on the table (other blocks and bins, pillars): obstacles.
    pub others: Arc<[SceneObject]>,
    pub start: JointVector,
    /// The episode starts with the block in the closed gripper (a training start).
    pub holding: bool,
    /// The episode starts with the gripper closed on nothing over the block (a training
    /// start: where a close too early leaves the policy, which has to open again).
    pub closed: bool,
}

/// A block and a bin that the arm can work with.
#[derive(Clone, Debug, PartialEq)]
pub struct Placement {
    pub block: Point3<f64>,
    pub block_yaw: f64,
    pub bin: Point3<f64>,
    pub others: Arc<[SceneObject]>,
    /// Tool down with the TCP at each of [`PREGRASP_HEIGHTS`] over the block centre
    /// (training starts).
    pub pregrasp: [JointVector; 2],
    /// Tool down with the TCP at the release point over the bin (training starts).
    pub release: JointVector,
}

/// Heights of the TCP over the block centre in pre-grasp training starts (m): inside the
/// grasp box, and with the fingertips 1 cm over the block's top.
pub const PREGRASP_HEIGHTS: [f64; 2] = [0.015, 0.05];
/// Joint noise of a training start near the block or the bin (rad).
const START_NOISE: f64 = 0.01;

/// Reachable placements and start poses to draw episodes from.
#[derive(Clone, Debug)]
pub struct LayoutPool {
    pub placements: Vec<Placement>,
    pub starts: Arc<ReachablePool>,
}

impl LayoutPool {
    /// Samples `n` placements (giving up after 20·n tries, so a region out of reach gives
    /// a small or empty pool) and `n` start poses.
    pub fn sample(
        kinematics: &ArmKinematics,
        config: &PickPlaceTaskConfig,
        n: usize,
        seed: u64,
    ) -> Self {
        let mut rng = Rng::new(seed);
        let reaches = |p: Point3<f64>| reach_down(kinematics, &p).is_some();
        let mut placements = Vec::with_capacity(n);
        let mut tries = 0;
        while placements.len() < n && tries < 20 * n {
            tries += 1;
            let Some(BlockAndBin {
                block,
                block_yaw,
                bin,
                others,
            }) = draw_block_and_bin(config, &mut rng)
            else {
                continue;
            };
            let release = Point3::new(
                bin.x,
                bin.y,
                config.bin_top(bin.z) + config.place_clearance + 0.5 * config.block_size,
            );
            let above = block + nalgebra::Vector3::z() * config.approach_height;
            let solve = |p: Point3<f64>| reach_down(kinematics, &p);
            let pre = PREGRASP_HEIGHTS.map(|h| solve(block + nalgebra::Vector3::z() * h));
            if !(reaches(block) && reaches(above)) {
                continue;
            }
            if let (Some(release), [Some(low), Some(high)]) = (solve(release), pre) {
                placements.push(Placement {
                    block,
                    block_yaw,
                    bin,
                    others,
                    pregrasp: [low, high],
                    release,
                });
            }
        }
        let starts = ReachablePool::sample(kinematics, &config.start_region, n, seed ^ 0x57a7);
        LayoutPool {
            placements,
            starts: Arc::new(starts),
        }
    }

    pub fn is_usable(&self) -> bool {
        !self.placements.is_empty() && !self.starts.is_empty()
    }

    /// An episode as training draws it: the evaluation starts, or with the config's
    /// probabilities a pre-grasp, holding or approach start.
    pub fn draw_training(
        &self,
        config: &PickPlaceTaskConfig,
        limits: &[JointLimits; ARM_DOF],
        rng: &mut Rng,
    ) -> PickPlaceLayout {
        let mut l = self.draw(config, limits, rng);
        let u = rng.uniform();
        let near = |q: &JointVector, rng: &mut Rng| -> JointVector {
            std::array::from_fn(|i| {
                limits[i].clamp_position(q[i] + rng.range(-START_NOISE, START_NOISE))
            })
        };
        let p = &self.placements[rng.index(self.placements.len())];
        let pregrasp = config.pregrasp_start_probability;
        let holding = pregrasp + config.holding_start_probability;
        let approach = holding + config.approach_start_probability;
        // (start, holding, closed) of a training start on this placement.
        let start = if u < pregrasp {
            // Inside the grasp box or just above the block, fingers open; or just above
            // with the fingers closed on nothing.
            let k = rng.index(3);
            Some((near(&p.pregrasp[k.min(1)], rng), false, k == 2))
        } else if u < holding {
            // Half over the bin, ready to let go; half anywhere, to carry.
            let start = if rng.uniform() < 0.5 {
                near(&p.release, rng)
            } else {
                self.starts.configurations[rng.index(self.starts.len())]
            };
            Some((start, true, true))
        } else if u < approach {
            // Somewhere between where evaluation starts and just over this block.
            let (t, from, to) = (rng.uniform(), l.start, p.pregrasp[1]);
            let start = std::array::from_fn(|i| from[i] + t * (to[i] - from[i]));
            Some((start, false, false))
        } else {
            None
        };
        if let Some((start, holding, closed)) = start {
            l = PickPlaceLayout {
                block: p.block,
                block_yaw: p.block_yaw,
                bin: p.bin,
                others: p.others.clone(),
                start,
                holding,
                closed,
            };
        }
        l
    }

    /// An episode as evaluation draws it: a block, a bin, and a start near HOME or over
    /// the workspace, the gripper open.
    pub fn draw(
        &self,
        config: &PickPlaceTaskConfig,
        limits: &[JointLimits; ARM_DOF],
        rng: &mut Rng,
    ) -> PickPlaceLayout {
        let p = &self.placements[rng.index(self.placements.len())];
        let start = if rng.uniform() < config.random_start_probability {
            self.starts.configurations[rng.index(self.starts.len())]
        } else {
            let n = config.home_noise;
            std::array::from_fn(|i| limits[i].clamp_position(HOME[i] + rng.range(-n, n)))
        };
        PickPlaceLayout {
            block: p.block,
            block_yaw: p.block_yaw,
            bin: p.bin,
            others: p.others.clone(),
            start,
            holding: false,
            closed: false,
        }
    }

    /// `n` episodes from their own seed (evaluation).
    pub fn episodes(
        &self,
        config: &PickPlaceTaskConfig,
        limits: &[JointLimits; ARM_DOF],
        n: usize,
        seed: u64,
    ) -> Vec<PickPlaceLayout> {
        let mut rng = Rng::new(seed);
        (0..n)
            .map(|_| self.draw(config, limits, &mut rng))
            .collect()
    }
}

/// A drawn block (centre, yaw), bin centre and what else stands on the table.
struct BlockAndBin {
    block: Point3<f64>,
    block_yaw: f64,
    bin: Point3<f64>,
    others: Arc<[SceneObject]>,
}

/// A block (centre, yaw), a bin centre and what else stands on the table: from a cluttered
/// cell when the task has one, else from the task's regions (None: a draw to discard).
fn draw_block_and_bin(config: &PickPlaceTaskConfig, rng: &mut Rng) -> Option<BlockAndBin> {
    if let Some(clutter) = &config.clutter {
        let cell = draw_scene(rng, clutter)?;
        let centre = |id: &str| {
            cell.scene
                .object(id)
                .map(|o| (Point3::from(o.position), o.yaw))
                .expect("a drawn cell has its block and bin")
        };
        let ((block, block_yaw), (bin, _)) = (centre(&cell.block), centre(&cell.bin));
        let others: Vec<SceneObject> = cell
            .scene
            .objects
            .into_iter()
            .filter(|o| o.kind != ObjectKind::Table && o.id != cell.block && o.id != cell.bin)
            .collect();
        return Some(BlockAndBin {
            block,
            block_yaw,
            bin,
            others: others.into(),
        });
    }
    let (b, c) = (&config.block_region, &config.bin_region);
    let block = Point3::new(
        rng.range(b.min[0], b.max[0]),
        rng.range(b.min[1], b.max[1]),
        0.5 * config.block_size,
    );
    let block_yaw = rng.range(-config.block_yaw_range, config.block_yaw_range);
    let bin = Point3::new(
        rng.range(c.min[0], c.max[0]),
        rng.range(c.min[1], c.max[1]),
        0.5 * config.bin_size[2],
    );
    let apart = (block.x - bin.x).abs().max((block.y - bin.y).abs()) >= config.min_separation;
    apart.then(|| BlockAndBin {
        block,
        block_yaw,
        bin,
        others: Arc::from([]),
    })
}

/// Scene object ids of [`layout_scene`].
pub const BLOCK_ID: &str = "block";
pub const BIN_ID: &str = "bin";

/// The layout's bin as a scene object.
fn bin_object(config: &PickPlaceTaskConfig, layout: &PickPlaceLayout) -> SceneObject {
    SceneObject {
        id: BIN_ID.into(),
        kind: ObjectKind::Bin,
        color: "red".into(),
        position: layout.bin.coords.into(),
        size: config.bin_size,
        yaw: 0.0,
    }
}

/// The rapier scene of a layout: the default scenes' table, the block, the bin and the
/// others.
pub fn layout_scene(config: &PickPlaceTaskConfig, layout: &PickPlaceLayout) -> Scene {
    let mut objects = vec![
        cell_table(),
        SceneObject {
            id: BLOCK_ID.into(),
            kind: ObjectKind::Block,
            color: "red".into(),
            position: layout.block.coords.into(),
            size: [config.block_size; 3],
            yaw: layout.block_yaw,
        },
    ];
    objects.extend(obstacle_scene(config, layout).objects);
    Scene { objects }
}

/// What the arm's body must keep clear of in a layout, as the policy sees it: the bin and
/// the others (the table and the block to grasp are the task's own business).
pub fn obstacle_scene(config: &PickPlaceTaskConfig, layout: &PickPlaceLayout) -> Scene {
    let mut objects = vec![bin_object(config, layout)];
    objects.extend(layout.others.iter().cloned());
    Scene { objects }
}
