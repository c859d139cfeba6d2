//! The grasp's orientation, chosen before the arm moves.
//!
//! With the tool straight down, the arm's links at a grasp are fixed by where the block
//! is: turning the tool about its axis moves only the last joint, so a forearm that meets
//! a pillar next to the block meets it at every yaw (the soak's refused tasks). What moves
//! the wrist away is a tool that leans: tilted about the fingers' own axis, so that the
//! pads still meet two of the block's faces flat, the wrist shifts a few centimetres
//! across. A parallel gripper meets a cube's faces at four yaws (the block's own and its
//! quarter turns), and each yaw and lean towards its heading is a grasp. Its fingers are
//! alike, so a leaning grasp is also taken at the yaw half a turn round, leaning back: the
//! one nearer the arm's arrival is tried, the wrist turning at most a quarter turn.
//!
//! Each grasp is ranked by the clearance over the margins of the arm's configurations
//! along the approach and the descent (inverse kinematics, seeded along the path as the
//! servo moves): plenty of clearance first, then the least tilt, then the least turn from
//! the orientation the arm would arrive with. The preview then decides, trying the next
//! grasp when one's motion would come within a margin. The executor turns the tool to the
//! chosen orientation on the way to the block and holds it on the descent, so the grasp's
//! configuration is the planned one — and the fingers close across the block's faces
//! rather than wherever the reach policy's path left the tool's yaw.

use arm_cell::planning_scene::FINGER_OPEN;
use arm_cell::{collision_scene::collision_checker, ObjectKind, Scene};
use arm_model::collision::{ArmBody, Clearance, ClearanceMargins};
use arm_model::{tool_yaw, yaw_difference, ArmKinematics, IkOptions, JointVector, ARM_DOF};
use nalgebra::Point3;

use super::plan::{ExecutionPlan, PlannedStep, ToolOrientation};
use super::precision::roll_yaw_rate;

/// A block is the one a descent grasps when its centre is this close to the descent's
/// target horizontally (m).
const GRASPED_BLOCK_RADIUS: f64 = 0.03;
/// Clearance beyond the margins that counts as plenty (m): among grasps with this much,
/// the least tilt and turn win; below it, the larger clearance.
const AMPLE_CLEARANCE: f64 = 0.02;
/// Configurations checked along the descent, its ends included.
const DESCENT_SAMPLES: usize = 4;
/// The tool's leans tried, up to the planner's `max_tilt` (°).
const TILTS_DEG: [f64; 4] = [0.0, 10.0, 20.0, 30.0];
/// The largest lean tried by default (rad): 30°.
pub const DEFAULT_MAX_TILT: f64 = 30.0 * std::f64::consts::PI / 180.0;

/// One way to take a grasp and what the arm's body keeps from the scene with it.
#[derive(Clone, Debug, PartialEq)]
pub struct GraspPose {
    pub tool: ToolOrientation,
    /// The closest pair along the approach and descent; None when nothing is near
    /// enough to measure.
    pub clearance: Option<Clearance>,
    /// The rotation from the orientation the arm would arrive with (rad).
    pub turn: f64,
}

impl GraspPose {
    /// Clearance over the margin (m): infinite when nothing is checked.
    pub fn excess(&self) -> f64 {
        self.clearance
            .as_ref()
            .map_or(f64::INFINITY, |c| c.distance - c.margin)
    }
}

/// A grasp in a plan: the moves that carry it and its reachable poses, best first.
#[derive(Clone, Debug, PartialEq)]
pub struct Grasp {
    /// The block it grasps.
    pub block: String,
    /// The plan's move to above the block (if the descent follows one), the descent, and
    /// the lift straight up after the close (if the plan has one): the tool keeps the
    /// grasp's lean until the block is up, rather than swinging the wrist back towards what
    /// it leaned away from.
    pub approach: Option<usize>,
    pub descent: usize,
    pub lift: Option<usize>,
    pub poses: Vec<GraspPose>,
}

/// Finds and ranks the grasps of plans against a scene.
pub struct GraspPlanner {
    body: ArmBody,
    kinematics: ArmKinematics,
    /// The largest lean of the tool a grasp may take (rad); 0 keeps every grasp straight
    /// down (its yaw still meets the block's faces).
    pub max_tilt: f64,
}

impl GraspPlanner {
    pub fn new(body: ArmBody) -> Self {
        let kinematics = body.kinematics().clone();
        Self {
            body,
            kinematics,
            max_tilt: DEFAULT_MAX_TILT,
        }
    }

    /// The grasps of `plan` in `scene`, the arm at `start`: each descent followed by a
    /// close_gripper whose target is at a block, with the poses the arm can take it in,
    /// ranked.
    pub fn grasps(
        &self,
        plan: &ExecutionPlan,
        scene: &Scene,
        start: &JointVector,
        margins: &ClearanceMargins,
    ) -> Vec<Grasp> {
        let mut grasps = Vec::new();
        for (close, step) in plan.steps.iter().enumerate() {
            if !matches!(step, PlannedStep::Gripper { close: true }) || close == 0 {
                continue;
            }
            let descent = close - 1;
            let Some(grasp_point) = move_target(&plan.steps[descent]) else {
                continue;
            };
            let Some(block) = scene
                .blocks()
                .map(|b| {
                    let d = (Point3::from(b.position).xy() - grasp_point.xy()).norm();
                    (d, b)
                })
                .filter(|(d, _)| *d <= GRASPED_BLOCK_RADIUS)
                .min_by(|a, b| a.0.total_cmp(&b.0))
                .map(|(_, b)| b)
            else {
                continue;
            };
            let approach = descent
                .checked_sub(1)
                .filter(|&i| move_target(&plan.steps[i]).is_some());
            let lift = Some(close + 1).filter(|&i| {
                plan.steps.get(i).and_then(move_target).is_some_and(|p| {
                    (p.xy() - grasp_point.xy()).norm() <= GRASPED_BLOCK_RADIUS
                        && p.z > grasp_point.z
                })
            });
            let above = approach.and_then(|i| move_target(&plan.steps[i]));
            // The checks are of the arm's links against the obstacles: the fingers close
            // around this block and the table is under it at every yaw alike.
            let mut checker = collision_checker(self.body.clone(), scene);
            let allowed = std::iter::once(block.id.as_str()).chain(
                scene
                    .objects_of_kind(ObjectKind::Table)
                    .map(|t| t.id.as_str()),
            );
            for id in allowed {
                checker
                    .allow_contact(None, id)
                    .expect("the scene's objects are in its checker");
            }
            let path = descent_path(above.as_ref(), &grasp_point);
            // The yaw the arm would come with: the tool down at the first point of the path,
            // its yaw free, from the arm's configuration now.
            let Ok(arrival) =
                self.kinematics
                    .inverse_tcp_position(&path[0], start, &IkOptions::pointing_down())
            else {
                continue;
            };
            let arrival_pose = self.kinematics.tcp_pose(&arrival.q);
            let natural = arrival_pose.rotation;
            let roll = roll_yaw_rate(&self.kinematics, &arrival.q, ARM_DOF - 1);
            let mut poses = Vec::new();
            for k in 0..4 {
                let yaw =
                    yaw_difference(block.yaw + f64::from(k) * std::f64::consts::FRAC_PI_2, 0.0);
                let tilts = TILTS_DEG
                    .iter()
                    .map(|d| d.to_radians())
                    .filter(|t| *t <= self.max_tilt + 1e-9);
                for tilt in tilts {
                    // The fingers are alike: leaning this way at this yaw is the same grasp as
                    // leaning back at the yaw half a turn round, the roll joint half a turn
                    // apart. The one nearer the arrival is taken (the other cost up to a
                    // further half turn of the wrist, at 1 rad/s, there and back home).
                    // Upright, both stay: each yaw is tried, and the roll joint half a turn
                    // round is a fallback that changes what the policy does on the transit
                    // after the lift (the policy sees that joint; seed 31, scene 148 was
                    // refused without it).
                    let (tool, turn) = [
                        ToolOrientation { yaw, tilt },
                        ToolOrientation {
                            yaw: yaw_difference(yaw + std::f64::consts::PI, 0.0),
                            tilt: -tilt,
                        },
                    ]
                    .into_iter()
                    .take(if tilt > 0.0 { 2 } else { 1 })
                    .map(|t| (t, natural.angle_to(&t.rotation())))
                    .min_by(|a, b| a.1.total_cmp(&b.1))
                    .expect("one orientation at least");
                    // Straight down at another yaw is the arrival turned by the last joint
                    // alone: the IK's seed.
                    let mut seed = arrival.q;
                    seed[ARM_DOF - 1] = self.roll_within_limits(
                        arrival.q[ARM_DOF - 1]
                            + yaw_difference(tool.yaw, tool_yaw(&arrival_pose)) / roll,
                    );
                    let Some(clearance) = self.along(&path, seed, &tool, &checker, margins) else {
                        continue;
                    };
                    poses.push(GraspPose {
                        tool,
                        clearance,
                        turn,
                    });
                }
            }
            poses.sort_by(|a, b| {
                let ample = |p: &GraspPose| p.excess().min(AMPLE_CLEARANCE);
                ample(b)
                    .total_cmp(&ample(a))
                    .then(a.tool.tilt.abs().total_cmp(&b.tool.tilt.abs()))
                    .then(a.turn.total_cmp(&b.turn))
            });
            if !poses.is_empty() {
                grasps.push(Grasp {
                    block: block.id.clone(),
                    approach,
                    descent,
                    lift,
                    poses,
                });
            }
        }
        grasps
    }

    /// The closest pair over the configurations along `path` with the tool at `tool`
    /// (Some(None): nothing near), or None if the arm cannot hold it somewhere on the way.
    fn along(
        &self,
        path: &[Point3<f64>],
        mut seed: JointVector,
        tool: &ToolOrientation,
        checker: &arm_model::collision::CollisionChecker,
        margins: &ClearanceMargins,
    ) -> Option<Option<Clearance>> {
        // The plan checker's tolerances; no restarts: a solution elsewhere is not the
        // configuration the servo moves through.
        let options = IkOptions {
            position_tolerance: 1e-3,
            orientation_tolerance: 1e-2,
            restarts: 0,
            ..IkOptions::oriented(&tool.rotation())
        };
        let mut closest: Option<Clearance> = None;
        for point in path {
            seed = self
                .kinematics
                .inverse_tcp_position(point, &seed, &options)
                .ok()?
                .q;
            if let Some(c) = checker.clearance_over_margins(&seed, FINGER_OPEN, margins) {
                let excess = |c: &Clearance| c.distance - c.margin;
                if closest.as_ref().is_none_or(|b| excess(&c) < excess(b)) {
                    closest = Some(c);
                }
            }
        }
        Some(closest)
    }

    /// `q` for the last joint moved by whole turns into its limits, if that is possible.
    fn roll_within_limits(&self, q: f64) -> f64 {
        let limits = &self.kinematics.limits()[ARM_DOF - 1];
        [q, q - std::f64::consts::TAU, q + std::f64::consts::TAU]
            .into_iter()
            .find(|v| limits.contains(*v))
            .unwrap_or(q)
    }
}

fn move_target(step: &PlannedStep) -> Option<Point3<f64>> {
    match step {
        PlannedStep::MoveCart { target, .. } => Some(*target),
        _ => None,
    }
}

/// Points from above the block (when the plan has that move) down to the grasp.
fn descent_path(above: Option<&Point3<f64>>, grasp: &Point3<f64>) -> Vec<Point3<f64>> {
    match above {
        Some(top) => (0..DESCENT_SAMPLES)
            .map(|k| top + (grasp - top) * (k as f64 / (DESCENT_SAMPLES - 1) as f64))
            .collect(),
        None => vec![*grasp],
    }
}

impl Grasp {
    /// Sets the `rank`-th pose's tool orientation (the last one's past the end) on the
    /// grasp's moves: the approach, the descent and the lift.
    pub fn apply(&self, plan: &mut ExecutionPlan, rank: usize) {
        let Some(chosen) = self.poses.get(rank.min(self.poses.len().saturating_sub(1))) else {
            return;
        };
        for index in self
            .approach
            .into_iter()
            .chain([self.descent])
            .chain(self.lift)
        {
            if let Some(PlannedStep::MoveCart { tool, .. }) = plan.steps.get_mut(index) {
                *tool = Some(chosen.tool);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::execution::plan::PlannedStep;
    use arm_cell::{AssetRoot, HOME};
    use arm_model::RobotModel;

    fn body() -> ArmBody {
        let model = RobotModel::from_urdf_file(AssetRoot::locate().unwrap().urdf()).unwrap();
        ArmBody::new(&model).unwrap()
    }

    fn grasp_plan(x: f64, y: f64) -> ExecutionPlan {
        let mv = |z: f64| PlannedStep::MoveCart {
            target: Point3::new(x, y, z),
            tolerance: 0.005,
            speed_scale: 1.0,
            description: "block".into(),
            tool: None,
        };
        ExecutionPlan {
            task_id: "grasp".into(),
            steps: vec![
                mv(0.25),
                mv(0.02),
                PlannedStep::Gripper { close: true },
                mv(0.25),
            ],
        }
    }

    fn scene(pillar: Option<(f64, f64)>) -> Scene {
        let mut yaml = String::from(
            "objects:\n  \
             - { id: table, kind: table, color: grey, position: [0.35, 0.0, -0.025], size: [1.2, 1.4, 0.05] }\n  \
             - { id: red_block, kind: block, color: red, position: [0.45, 0.0, 0.02], yaw: 0.2 }\n",
        );
        if let Some((x, height)) = pillar {
            yaml += &format!(
                "  - {{ id: pillar_1, kind: obstacle, color: grey, position: [{x}, 0.0, {}], size: [0.045, 0.045, {height}] }}\n",
                height / 2.0
            );
        }
        Scene::from_yaml_str(&yaml, "test").unwrap()
    }

    const MARGINS: ClearanceMargins = ClearanceMargins {
        arm: 0.01,
        tool: 0.003,
    };

    #[test]
    fn every_grasp_pose_meets_the_blocks_faces_and_in_the_open_the_least_turn_upright_wins() {
        let planner = GraspPlanner::new(body());
        let grasps = planner.grasps(&grasp_plan(0.45, 0.0), &scene(None), &HOME, &MARGINS);
        assert_eq!(grasps.len(), 1);
        let g = &grasps[0];
        assert_eq!(
            (g.block.as_str(), g.approach, g.descent, g.lift),
            ("red_block", Some(0), 1, Some(3))
        );
        // Four yaws a quarter turn apart from the block's, each at every lean.
        assert_eq!(g.poses.len(), 4 * TILTS_DEG.len(), "{g:#?}");
        for p in &g.poses {
            let off = yaw_difference(p.tool.yaw, 0.2).rem_euclid(std::f64::consts::FRAC_PI_2);
            assert!(
                off < 1e-9 || std::f64::consts::FRAC_PI_2 - off < 1e-9,
                "{p:?}"
            );
        }
        let best = &g.poses[0];
        assert_eq!(best.tool.tilt, 0.0, "{best:?}");
        let least = g.poses.iter().map(|p| p.turn).fold(f64::INFINITY, f64::min);
        assert_eq!(best.turn, least, "{g:#?}");
        assert!(best.turn <= std::f64::consts::FRAC_PI_4 + 1e-9);
    }

    /// The grasp of a block with a 20 cm pillar between it and the base: straight down, the
    /// forearm passes through the pillar at every yaw.
    fn grasp_beside_a_pillar() -> Grasp {
        let planner = GraspPlanner::new(body());
        let mut grasps = planner.grasps(
            &grasp_plan(0.45, 0.0),
            &scene(Some((0.30, 0.2))),
            &HOME,
            &MARGINS,
        );
        grasps.remove(0)
    }

    #[test]
    fn next_to_a_pillar_the_best_grasp_leans_so_the_wrist_clears_it() {
        let g = &grasp_beside_a_pillar();
        for upright in g.poses.iter().filter(|p| p.tool.tilt == 0.0) {
            assert!(upright.excess() < 0.0, "{upright:?}");
        }
        let best = &g.poses[0];
        assert!(best.tool.tilt != 0.0 && best.excess() > 0.0, "{best:?}");
        // The tool's axis leans towards the pillar, so the wrist above it stands back.
        let axis = best.tool.rotation() * nalgebra::Vector3::z();
        assert!(axis.x < -0.1, "{axis:?}");
    }

    /// Regression: a lean was tried towards each yaw's heading only, so leaning one way could
    /// cost the wrist a further half turn (experiment seed 31, scene 2: 1.94 rad to turn
    /// where the same lean at the yaw half a turn round needed 1.20; the approach and the
    /// return home took ~2 s longer each). The fingers are alike: of the two, the nearer.
    #[test]
    fn a_leaning_grasp_is_taken_at_the_yaw_nearer_the_arms_arrival() {
        let poses = &grasp_beside_a_pillar().poses;
        assert!(poses.iter().any(|p| p.tool.tilt < 0.0) && poses.iter().any(|p| p.tool.tilt > 0.0));
        for p in poses.iter().filter(|p| p.tool.tilt != 0.0) {
            // At most a quarter turn of yaw from the arrival, and the lean.
            assert!(
                p.turn <= std::f64::consts::FRAC_PI_2 + p.tool.tilt.abs() + 1e-6,
                "{p:?}"
            );
        }
    }

    #[test]
    fn with_no_lean_allowed_every_pose_is_straight_down() {
        let mut planner = GraspPlanner::new(body());
        planner.max_tilt = 0.0;
        let grasps = planner.grasps(
            &grasp_plan(0.45, 0.0),
            &scene(Some((0.30, 0.2))),
            &HOME,
            &MARGINS,
        );
        assert_eq!(grasps[0].poses.len(), 4);
        assert!(grasps[0].poses.iter().all(|p| p.tool.tilt == 0.0));
    }

    #[test]
    fn a_chosen_pose_is_set_on_the_approach_the_descent_and_the_lift() {
        let planner = GraspPlanner::new(body());
        let plan = grasp_plan(0.45, 0.0);
        let grasps = planner.grasps(&plan, &scene(None), &HOME, &MARGINS);
        let mut chosen = plan.clone();
        grasps[0].apply(&mut chosen, 1);
        let tools: Vec<_> = chosen
            .steps
            .iter()
            .map(|s| match s {
                PlannedStep::MoveCart { tool, .. } => *tool,
                _ => None,
            })
            .collect();
        let want = Some(grasps[0].poses[1].tool);
        assert_eq!(tools, vec![want, want, None, want]);
        // A descent to where no block is, or no close after it: no grasp to choose.
        assert!(planner
            .grasps(&grasp_plan(0.30, 0.2), &scene(None), &HOME, &MARGINS)
            .is_empty());
        let mut no_close = plan.clone();
        no_close.steps.remove(2);
        assert!(planner
            .grasps(&no_close, &scene(None), &HOME, &MARGINS)
            .is_empty());
    }
}
