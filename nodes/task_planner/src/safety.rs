//! Safety validation of a plan against the scene, whoever wrote it (LLM or offline planner).
//! The plan is simulated step by step (tool position, gripper state, held block, where placed
//! blocks end up) and every violation is reported with its step index, so that one repair
//! round can fix them all.

use serde::{Deserialize, Serialize};
use thiserror::Error;

use arm_cell::{ActionType, Workspace};

use crate::clearance::KeepOut;
use crate::plan::Plan;
use arm_cell::{ObjectKind, Scene, SceneObject};

/// Slack for comparisons against limits, so that a plan at exactly the limit passes.
const EPS: f64 = 1e-6;

/// Limits a plan must respect. Defaults fit a GBT-C5A on a table (base frame at the table
/// surface, reach ≈ 0.8 m, 4 cm blocks, bins ≈ 8 cm tall); deployments override them in params.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct SafetyLimits {
    /// Box every move_cart target must lie in (m, base frame); its lower z is the lowest
    /// tool-centre-point z, which keeps the fingers off the table.
    pub workspace: Workspace,
    /// Horizontal distance from the base axis: not closer (the arm's own column) ...
    pub min_radius: f64,
    /// ... and not farther (the reach with the tool pointing down).
    pub max_reach: f64,
    /// Table surface z, used when the scene has no table object.
    pub table_z: f64,
    /// Every grasp and release is approached vertically from at least this far above it, and
    /// left vertically as far (m); sideways moves elsewhere go as low as clearance allows.
    pub approach_depth: f64,
    /// Two points closer than this horizontally are "above each other" (m).
    pub xy_tolerance: f64,
    /// A grasp must be this close to a block's centre (m).
    pub grasp_tolerance: f64,
    /// Largest sub-goal success radius accepted (m); the PPO target radius is 0.05.
    pub max_tolerance: f64,
    /// Largest fall of a released block: its bottom above the surface below (m).
    pub max_drop_height: f64,
    /// Free space kept around a block placed on the table (m).
    pub placement_clearance: f64,
    /// Free space kept around every object (but a block being grasped or released, and the bin
    /// it goes into) along every motion, more by the size of a held block (m).
    pub obstacle_clearance: f64,
    pub max_steps: usize,
}

impl Default for SafetyLimits {
    fn default() -> Self {
        Self {
            workspace: Workspace::CELL,
            min_radius: 0.15,
            max_reach: 0.80,
            table_z: 0.0,
            approach_depth: 0.03,
            xy_tolerance: 0.01,
            grasp_tolerance: 0.02,
            max_tolerance: 0.05,
            max_drop_height: 0.10,
            placement_clearance: 0.01,
            obstacle_clearance: 0.02,
            max_steps: 64,
        }
    }
}

impl SafetyLimits {
    /// The lowest tool-centre-point z.
    pub fn min_z(&self) -> f64 {
        self.workspace.min_z()
    }
}

/// Formats a point as "(0.400, -0.100, 0.020)".
pub(crate) fn fmt_point(p: [f64; 3]) -> String {
    format!("({:.3}, {:.3}, {:.3})", p[0], p[1], p[2])
}

fn fmt_from(p: &Option<[f64; 3]>) -> String {
    p.map_or_else(|| "home".to_owned(), fmt_point)
}

/// One thing wrong with a plan. `index` is the 0-based step (`steps[index]`); the messages are
/// written to be fed back to the LLM as they are.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum PlanViolation {
    #[error("the plan has no steps")]
    EmptyPlan,
    #[error("the plan has {count} steps; at most {max} are allowed")]
    TooManySteps { count: usize, max: usize },
    #[error("steps[{index}]: position is not finite (NaN or infinity)")]
    NonFinitePosition { index: usize },
    #[error("steps[{index}]: speed_scale {value} must be in (0, 1]")]
    InvalidSpeedScale { index: usize, value: f64 },
    #[error("steps[{index}]: tolerance {value} m must be positive and at most {max} m")]
    InvalidTolerance { index: usize, value: f64, max: f64 },
    #[error(
        "steps[{index}]: z = {z:.3} m is below the minimum z {min_z:.3} m (the table is \
         near z = 0)"
    )]
    BelowMinZ { index: usize, z: f64, min_z: f64 },
    #[error(
        "steps[{index}]: {} is outside the workspace x {:.2}..{:.2}, y {:.2}..{:.2}, \
         z {:.2}..{:.2} m", fmt_point(*position), min[0], max[0], min[1], max[1], min[2], max[2]
    )]
    OutsideWorkspace {
        index: usize,
        position: [f64; 3],
        min: [f64; 3],
        max: [f64; 3],
    },
    #[error(
        "steps[{index}]: {} is {radius:.3} m from the base axis; the arm reaches \
         {min:.2}..{max:.2} m", fmt_point(*position)
    )]
    OutOfReach {
        index: usize,
        position: [f64; 3],
        radius: f64,
        min: f64,
        max: f64,
    },
    #[error(
        "steps[{index}]: moves sideways from {} to {} right after the gripper acted there; \
         rise vertically to z >= {min_z:.3} m first",
        fmt_point(*from),
        fmt_from(to)
    )]
    NotLeftVertically {
        index: usize,
        from: [f64; 3],
        to: Option<[f64; 3]>,
        min_z: f64,
    },
    #[error(
        "steps[{index}]: the path from {} to {} passes through {object:?} (keep {clearance:.2} m \
         away, more with a block in the gripper; go over it)", fmt_from(from), fmt_point(*to)
    )]
    Collision {
        index: usize,
        from: Option<[f64; 3]>,
        to: [f64; 3],
        object: String,
        clearance: f64,
    },
    #[error("steps[{index}] ({action}): no move_cart before it, so the tool position is unknown")]
    GripperWithoutPosition { index: usize, action: ActionType },
    #[error(
        "steps[{index}]: close_gripper at {} but no block of the scene is within \
         {tolerance:.3} m{}; grasp only blocks listed in the scene, at their centre",
        fmt_point(*position),
        nearest.as_ref().map_or_else(String::new, |(id, d)| format!(" (nearest: {id} at {d:.3} m)"))
    )]
    GraspWithoutObject {
        index: usize,
        position: [f64; 3],
        tolerance: f64,
        nearest: Option<(String, f64)>,
    },
    #[error("steps[{index}]: close_gripper while the gripper is already closed")]
    CloseWhileClosed { index: usize },
    #[error("steps[{index}]: open_gripper while the gripper holds nothing (it is already open)")]
    OpenWithoutHolding { index: usize },
    #[error(
        "steps[{index}]: {action} at {object:?} is not approached from above; first \
         move_cart to the same x, y at z >= {from_z:.3} m, then descend vertically"
    )]
    NotApproachedFromAbove {
        index: usize,
        action: ActionType,
        object: String,
        from_z: f64,
    },
    #[error(
        "steps[{index}]: cannot release the block at {}: it would land on {blocker:?}; \
         release over a bin or a free spot of the table", fmt_point(*position)
    )]
    PlacementBlocked {
        index: usize,
        position: [f64; 3],
        blocker: String,
    },
    #[error("steps[{index}]: release at {} is off the table", fmt_point(*position))]
    PlacementOffTable { index: usize, position: [f64; 3] },
    #[error(
        "steps[{index}]: releasing at z = {z:.3} m pushes the block {depth:.3} m into \
         {surface}; release higher"
    )]
    PlacementTooLow {
        index: usize,
        z: f64,
        depth: f64,
        surface: String,
    },
    #[error(
        "steps[{index}]: releasing at z = {z:.3} m drops the block {drop:.3} m onto \
         {surface} (at most {max:.3} m); descend before open_gripper"
    )]
    PlacementTooHigh {
        index: usize,
        z: f64,
        drop: f64,
        max: f64,
        surface: String,
    },
    #[error("the plan ends while still holding {object:?}; place it and open the gripper")]
    EndsHolding { object: String },
}

/// A block as the simulation of the plan moves it around.
struct BlockState<'a> {
    object: &'a SceneObject,
    position: [f64; 3],
}

fn dist_xy(a: [f64; 3], b: [f64; 3]) -> f64 {
    (a[0] - b[0]).hypot(a[1] - b[1])
}

fn dist(a: [f64; 3], b: [f64; 3]) -> f64 {
    (0..3).map(|i| (a[i] - b[i]).powi(2)).sum::<f64>().sqrt()
}

/// Checks a plan against the scene and the limits; `Err` holds every violation found.
pub fn validate(
    plan: &Plan,
    scene: &Scene,
    limits: &SafetyLimits,
) -> Result<(), Vec<PlanViolation>> {
    let mut out = Vec::new();
    if plan.is_empty() {
        return Err(vec![PlanViolation::EmptyPlan]);
    }
    if plan.len() > limits.max_steps {
        out.push(PlanViolation::TooManySteps {
            count: plan.len(),
            max: limits.max_steps,
        });
    }
    let depth = limits.approach_depth;
    let table_z = scene.table_top().unwrap_or(limits.table_z);
    let mut blocks: Vec<BlockState> = scene
        .blocks()
        .map(|o| BlockState {
            object: o,
            position: o.position,
        })
        .collect();
    // None: at home (or unknown after a bad step), which counts as high and far away.
    let mut tool: Option<[f64; 3]> = None;
    // Highest z of the vertical column the tool has been moving in since its last sideways
    // move: "approached from above" means this reached the approach depth above the target.
    let mut column_top = f64::NEG_INFINITY;
    // Set where the gripper acted: the height the tool must rise to before it moves sideways.
    let mut leave_above: Option<f64> = None;
    let mut closed = false;
    let mut holding: Option<usize> = None;

    for (index, s) in plan.subgoals.iter().enumerate() {
        if !(s.speed_scale > 0.0 && s.speed_scale <= 1.0) {
            out.push(PlanViolation::InvalidSpeedScale {
                index,
                value: s.speed_scale,
            });
        }
        if !(s.tolerance > 0.0 && s.tolerance <= limits.max_tolerance) {
            out.push(PlanViolation::InvalidTolerance {
                index,
                value: s.tolerance,
                max: limits.max_tolerance,
            });
        }
        if s.position.iter().any(|v| !v.is_finite()) {
            out.push(PlanViolation::NonFinitePosition { index });
            if s.action_type == ActionType::MoveCart {
                tool = None;
                column_top = f64::NEG_INFINITY;
            }
            continue;
        }
        let held_half = holding.map_or(0.0, |b| {
            let h = blocks[b].object.half_size();
            h[0].max(h[1]).max(h[2])
        });
        match s.action_type {
            ActionType::MoveCart => {
                let p = s.position;
                check_workspace(index, p, limits, &mut out);
                let from = tool.unwrap_or(p);
                let vertical = dist_xy(from, p) <= limits.xy_tolerance;
                if vertical && tool.is_some() {
                    column_top = column_top.max(p[2]);
                } else {
                    if let (Some(q), Some(z)) = (tool, leave_above) {
                        if q[2] < z - EPS {
                            out.push(PlanViolation::NotLeftVertically {
                                index,
                                from: q,
                                to: Some(p),
                                min_z: z,
                            });
                        }
                    }
                    leave_above = None;
                    column_top = p[2];
                }
                let held = holding.map(|b| blocks[b].object);
                let margin = limits.obstacle_clearance + held_half;
                let hit = |o: &SceneObject, at: [f64; 3]| {
                    KeepOut::around(o, at, margin, margin).hit_by(from, p)
                };
                // A vertical move may reach into what it grasps, releases or lowers into.
                let mut near = scene
                    .obstacles()
                    .map(|o| (o, o.position))
                    .chain(
                        scene
                            .bins()
                            .filter(|o| !(vertical && o.footprint_contains(p, -held_half)))
                            .map(|o| (o, o.position)),
                    )
                    .chain(
                        blocks
                            .iter()
                            .filter(|b| held.is_none_or(|h| !std::ptr::eq(h, b.object)))
                            .filter(|b| {
                                !(vertical && dist_xy(b.position, p) <= limits.grasp_tolerance)
                            })
                            .map(|b| (b.object, b.position)),
                    )
                    .filter(|(o, at)| hit(o, *at))
                    .map(|(o, _)| o.id.clone())
                    .collect::<Vec<_>>();
                let low = from[2].min(p[2]) - held_half;
                if !vertical && low < table_z + limits.obstacle_clearance - EPS {
                    near.push(table_name(scene));
                }
                for object in near {
                    out.push(PlanViolation::Collision {
                        index,
                        from: tool,
                        to: p,
                        object,
                        clearance: limits.obstacle_clearance,
                    });
                }
                tool = Some(p);
            }
            ActionType::CloseGripper => {
                if closed {
                    out.push(PlanViolation::CloseWhileClosed { index });
                    continue;
                }
                closed = true;
                let Some(p) = tool else {
                    out.push(PlanViolation::GripperWithoutPosition {
                        index,
                        action: s.action_type,
                    });
                    continue;
                };
                leave_above = Some(p[2] + depth);
                // Blocks thinner than 2·min_z are grasped at min_z, not at their centre.
                let nearest = blocks
                    .iter()
                    .enumerate()
                    .map(|(i, b)| {
                        let g = [
                            b.position[0],
                            b.position[1],
                            b.position[2].max(limits.min_z()),
                        ];
                        (i, dist(p, g))
                    })
                    .min_by(|a, b| a.1.total_cmp(&b.1));
                match nearest {
                    Some((b, d)) if d <= limits.grasp_tolerance + EPS => {
                        holding = Some(b);
                        if column_top < p[2] + depth - EPS {
                            out.push(PlanViolation::NotApproachedFromAbove {
                                index,
                                action: s.action_type,
                                object: blocks[b].object.id.clone(),
                                from_z: p[2] + depth,
                            });
                        }
                    }
                    _ => out.push(PlanViolation::GraspWithoutObject {
                        index,
                        position: p,
                        tolerance: limits.grasp_tolerance,
                        nearest: nearest.map(|(b, d)| (blocks[b].object.id.clone(), d)),
                    }),
                }
            }
            ActionType::OpenGripper => {
                if !closed {
                    out.push(PlanViolation::OpenWithoutHolding { index });
                    continue;
                }
                closed = false;
                let held = holding.take();
                let Some(p) = tool else {
                    out.push(PlanViolation::GripperWithoutPosition {
                        index,
                        action: s.action_type,
                    });
                    continue;
                };
                leave_above = Some(p[2] + depth);
                // A closed gripper holding nothing is an already reported bad grasp.
                let Some(b) = held else { continue };
                let landing =
                    check_placement(index, p, b, &blocks, scene, table_z, limits, &mut out);
                if column_top < p[2] + depth - EPS {
                    out.push(PlanViolation::NotApproachedFromAbove {
                        index,
                        action: s.action_type,
                        object: landing.1,
                        from_z: p[2] + depth,
                    });
                }
                blocks[b].position = landing.0;
            }
            ActionType::MoveHome => {
                if let (Some(q), Some(z)) = (tool, leave_above) {
                    if q[2] < z - EPS {
                        out.push(PlanViolation::NotLeftVertically {
                            index,
                            from: q,
                            to: None,
                            min_z: z,
                        });
                    }
                }
                leave_above = None;
                tool = None;
                column_top = f64::NEG_INFINITY;
            }
        }
    }
    if let Some(b) = holding {
        out.push(PlanViolation::EndsHolding {
            object: blocks[b].object.id.clone(),
        });
    }
    if out.is_empty() {
        Ok(())
    } else {
        Err(out)
    }
}

/// How messages name the table: its id, or "table" when the scene has none.
fn table_name(scene: &Scene) -> String {
    scene
        .objects_of_kind(ObjectKind::Table)
        .next()
        .map_or_else(|| "table".to_owned(), |t| t.id.clone())
}

fn check_workspace(index: usize, p: [f64; 3], limits: &SafetyLimits, out: &mut Vec<PlanViolation>) {
    let below_min_z = p[2] < limits.min_z() - EPS;
    if below_min_z {
        out.push(PlanViolation::BelowMinZ {
            index,
            z: p[2],
            min_z: limits.min_z(),
        });
    }
    let (lo, hi) = (limits.workspace.min, limits.workspace.max);
    // z below the workspace is already reported as BelowMinZ when min_z is the higher bound.
    let outside =
        (0..3).any(|i| (p[i] < lo[i] - EPS && !(i == 2 && below_min_z)) || p[i] > hi[i] + EPS);
    if outside {
        out.push(PlanViolation::OutsideWorkspace {
            index,
            position: p,
            min: lo,
            max: hi,
        });
    }
    let r = p[0].hypot(p[1]);
    if r < limits.min_radius - EPS || r > limits.max_reach + EPS {
        out.push(PlanViolation::OutOfReach {
            index,
            position: p,
            radius: r,
            min: limits.min_radius,
            max: limits.max_reach,
        });
    }
}

/// Checks a release of block `b` at `p`; returns where the block comes to rest and what it
/// was placed on (bin id or "table").
#[allow(clippy::too_many_arguments)]
fn check_placement(
    index: usize,
    p: [f64; 3],
    b: usize,
    blocks: &[BlockState],
    scene: &Scene,
    table_z: f64,
    limits: &SafetyLimits,
    out: &mut Vec<PlanViolation>,
) -> ([f64; 3], String) {
    let half = blocks[b].object.half_size();
    let half_xy = half[0].max(half[1]);
    let mut surface_check = |surface_z: f64, surface: &str| {
        let bottom = p[2] - half[2];
        if bottom < surface_z - EPS {
            out.push(PlanViolation::PlacementTooLow {
                index,
                z: p[2],
                depth: surface_z - bottom,
                surface: surface.to_owned(),
            });
        } else if bottom - surface_z > limits.max_drop_height + EPS {
            out.push(PlanViolation::PlacementTooHigh {
                index,
                z: p[2],
                drop: bottom - surface_z,
                max: limits.max_drop_height,
                surface: surface.to_owned(),
            });
        }
    };
    // Wholly inside a bin's footprint: it falls in. The drop is measured from the rim, since
    // the bin may already hold blocks; the floor is the lowest a release may go.
    if let Some(bin) = scene.bins().find(|bin| bin.footprint_contains(p, -half_xy)) {
        let bottom = p[2] - half[2];
        if bottom < bin.bottom_z() - EPS {
            out.push(PlanViolation::PlacementTooLow {
                index,
                z: p[2],
                depth: bin.bottom_z() - bottom,
                surface: format!("the floor of {}", bin.id),
            });
        } else if bottom - bin.top_z() > limits.max_drop_height + EPS {
            out.push(PlanViolation::PlacementTooHigh {
                index,
                z: p[2],
                drop: bottom - bin.top_z(),
                max: limits.max_drop_height,
                surface: bin.id.clone(),
            });
        }
        return ([p[0], p[1], bin.bottom_z() + half[2]], bin.id.clone());
    }
    let margin = half_xy + limits.placement_clearance;
    let blocker = scene
        .bins()
        .chain(scene.obstacles())
        .find(|o| o.footprint_contains(p, margin))
        .map(|o| o.id.clone())
        .or_else(|| {
            blocks
                .iter()
                .enumerate()
                .filter(|(i, _)| *i != b)
                .find(|(_, o)| {
                    let h = o.object.half_size();
                    (0..2).all(|k| (p[k] - o.position[k]).abs() <= h[k] + margin)
                })
                .map(|(_, o)| o.object.id.clone())
        });
    if let Some(blocker) = blocker {
        out.push(PlanViolation::PlacementBlocked {
            index,
            position: p,
            blocker,
        });
    } else if scene
        .table()
        .is_some_and(|t| !t.footprint_contains(p, -half_xy))
    {
        out.push(PlanViolation::PlacementOffTable { index, position: p });
    } else {
        surface_check(table_z, "the table");
    }
    ([p[0], p[1], table_z + half[2]], table_name(scene))
}

#[cfg(test)]
mod tests {
    use super::*;
    use arm_cell::Subgoal;

    fn scene() -> Scene {
        Scene::new(vec![
            SceneObject::new(
                "block_red",
                ObjectKind::Block,
                "red",
                [0.4, -0.1, 0.02],
                [0.04; 3],
            ),
            SceneObject::new(
                "bin_1",
                ObjectKind::Bin,
                "blue",
                [0.6, 0.3, 0.04],
                [0.16, 0.16, 0.08],
            ),
            SceneObject::new(
                "post",
                ObjectKind::Obstacle,
                "gray",
                [0.5, 0.1, 0.15],
                [0.05, 0.05, 0.3],
            ),
        ])
    }

    fn good_plan() -> Vec<Subgoal> {
        vec![
            Subgoal::move_cart("above red block", [0.4, -0.1, 0.2]),
            Subgoal::move_cart("red block", [0.4, -0.1, 0.02]),
            Subgoal::close_gripper("red block", [0.4, -0.1, 0.02]),
            Subgoal::move_cart("lift", [0.4, -0.1, 0.4]),
            Subgoal::move_cart("above blue bin", [0.6, 0.3, 0.4]),
            Subgoal::move_cart("into blue bin", [0.6, 0.3, 0.12]),
            Subgoal::open_gripper("blue bin", [0.6, 0.3, 0.12]),
            Subgoal::move_cart("retreat", [0.6, 0.3, 0.4]),
            Subgoal::move_home(),
        ]
    }

    fn check(steps: Vec<Subgoal>) -> Vec<PlanViolation> {
        validate(&Plan::new(steps), &scene(), &SafetyLimits::default())
            .err()
            .unwrap_or_default()
    }

    #[test]
    fn a_safe_plan_passes() {
        assert_eq!(check(good_plan()), vec![]);
    }

    #[test]
    fn reports_every_violation_with_its_step() {
        let mut p = good_plan();
        p[0].speed_scale = 0.0;
        p[1].tolerance = 0.5;
        p[5].position[2] = 0.3; // released 0.2 m above the rim
        let v = check(p);
        assert!(
            v.contains(&PlanViolation::InvalidSpeedScale {
                index: 0,
                value: 0.0
            }),
            "{v:?}"
        );
        assert!(v
            .iter()
            .any(|x| matches!(x, PlanViolation::InvalidTolerance { index: 1, .. })));
        assert!(v
            .iter()
            .any(|x| matches!(x, PlanViolation::PlacementTooHigh { index: 6, .. })));
        assert_eq!(v.len(), 3, "{v:?}");
    }

    #[test]
    fn placement_on_another_object_is_blocked() {
        let mut p = good_plan();
        // Put it back down next to the post instead of in the bin.
        p[4].position = [0.5, 0.12, 0.4];
        p[5].position = [0.5, 0.12, 0.025];
        p[7].position = [0.5, 0.12, 0.4];
        let v = check(p);
        assert!(
            v.iter().any(|x| matches!(x, PlanViolation::PlacementBlocked { index: 6, blocker, .. } if blocker == "post")),
            "{v:?}"
        );
    }

    #[test]
    fn holding_at_the_end_and_missing_position() {
        let v = check(vec![
            Subgoal::close_gripper("x", [0.0; 3]),
            Subgoal::move_home(),
        ]);
        assert_eq!(
            v,
            vec![PlanViolation::GripperWithoutPosition {
                index: 0,
                action: ActionType::CloseGripper
            }]
        );
        let mut p = good_plan();
        p.truncate(4);
        assert_eq!(
            check(p),
            vec![PlanViolation::EndsHolding {
                object: "block_red".into()
            }]
        );
    }
}
