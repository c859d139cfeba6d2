//! The last line of defence on the command path, as MoveIt Servo has it: a joint velocity
//! command reaches the arm changing by at most the acceleration limit per guard period (so
//! the arm follows it, and its motion can be foreseen), and before it is applied the
//! motion it implies — one period, then braking to rest at that limit — is swept through
//! the collision model; the command is scaled down until that motion keeps every link its
//! margin from the cell's solids (the table, bins, obstacles; blocks are what the gripper
//! handles, and are left out, but a held block is checked like a link). The drivers (sim_node, the real-arm
//! bridge) run it on every command; it is sans-IO, with the state passed in.
//!
//! An arm already within its margin (a plan that went wrong, a person who moved a bin) may
//! still move, but only in ways that never bring it closer than it is: the guard's margin
//! becomes the present clearance.

use arm_model::collision::{
    ArmBody, AttachedObject, BodyError, Clearance, ClearanceMargins, CollisionChecker,
    MotionContact,
};
use arm_model::{JointVector, RobotModel, ARM_DOF};

use crate::collision_scene::update_collision_checker;
use crate::planning_scene::HeldSupports;
use crate::scene::{ObjectKind, Scene};

/// What the guard needs besides the scene.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GuardConfig {
    pub margins: ClearanceMargins,
    /// Per joint (rad/s²): how hard the arm can brake.
    pub acceleration: JointVector,
    /// How long a command runs before the guard looks again (s).
    pub period: f64,
}

/// What the guard did to a command.
#[derive(Clone, Debug, PartialEq)]
pub struct GuardVerdict {
    /// The factor the command was scaled by (1: untouched, 0: stopped).
    pub scale: f64,
    /// When scaled: the pair that would have come too close at the next larger scale.
    pub limiting: Option<Clearance>,
}

/// "scaled /joint_velocity_cmd by 0.25: link4 would come within 0.004 m of pillar_1", as
/// the drivers log it.
impl std::fmt::Display for GuardVerdict {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "scaled /joint_velocity_cmd by {:.2}", self.scale)?;
        if let Some(c) = &self.limiting {
            write!(
                f,
                ": {} would come within {:.3} m of {}",
                c.link, c.distance, c.object
            )?;
        }
        Ok(())
    }
}

pub struct CollisionGuard {
    checker: CollisionChecker,
    pub config: GuardConfig,
    supports: HeldSupports,
}

/// Scales tried, largest first; when none is safe the arm is stopped.
const SCALES: [f64; 5] = [1.0, 0.5, 0.25, 0.125, 0.0625];
/// How far below the present clearance a motion of an arm already within its margin may
/// dip on the way (m); it must end no nearer than it started.
const ESCAPE_SLACK: f64 = 5e-4;

impl CollisionGuard {
    /// A guard on `model`'s body in `scene`, keeping `margins`, checking every `period` (s),
    /// braking at `acceleration` (rad/s², every joint): how sim_node and the bridge make
    /// theirs from their parameters.
    pub fn for_model(
        model: &RobotModel,
        scene: &Scene,
        margins: ClearanceMargins,
        acceleration: f64,
        period: f64,
    ) -> Result<Self, BodyError> {
        let config = GuardConfig {
            margins,
            acceleration: [acceleration; ARM_DOF],
            period,
        };
        Ok(Self::new(ArmBody::new(model)?, scene, config))
    }

    pub fn new(body: ArmBody, scene: &Scene, config: GuardConfig) -> Self {
        let mut guard = Self {
            checker: CollisionChecker::new(body),
            config,
            supports: HeldSupports::default(),
        };
        guard.set_scene(scene);
        guard
    }

    /// The cell's solids from `scene` (its blocks are left out).
    pub fn set_scene(&mut self, scene: &Scene) {
        let solids = Scene {
            objects: scene
                .objects
                .iter()
                .filter(|o| o.kind != ObjectKind::Block)
                .cloned()
                .collect(),
        };
        update_collision_checker(&mut self.checker, &solids);
    }

    /// The block the gripper holds from now on, if any (in the TCP frame), grasped at `q`
    /// with the leading finger at `finger`: it may touch what it rests on until lifted clear.
    pub fn set_held(&mut self, held: Option<&AttachedObject>, q: &JointVector, finger: f64) {
        if let Some(old) = self.checker.held().map(str::to_owned) {
            self.checker.forbid_contacts_of(&old);
        }
        self.checker.set_held(held);
        self.supports = HeldSupports::grasped(&mut self.checker, q, finger, &self.config.margins);
    }

    /// The arm is at `q`: supports the held block has been lifted clear of count again.
    pub fn update(&mut self, q: &JointVector, finger: f64) {
        let margins = self.config.margins;
        self.supports
            .release_lifted(&mut self.checker, q, finger, &margins);
    }

    pub fn checker(&self) -> &CollisionChecker {
        &self.checker
    }

    /// The command to apply instead of `cmd`, at joint positions `q` and velocities
    /// `qdot`, the leading finger joint at `finger`.
    pub fn filter(
        &self,
        q: &JointVector,
        qdot: &JointVector,
        finger: f64,
        cmd: &JointVector,
    ) -> (JointVector, GuardVerdict) {
        // A stop is never delayed (nor ramped).
        if cmd.iter().all(|v| *v == 0.0) {
            return (
                [0.0; ARM_DOF],
                GuardVerdict {
                    scale: 1.0,
                    limiting: None,
                },
            );
        }
        let mut margins = self.config.margins;
        // Within the margin already: the arm may move, but never nearer than it is.
        let mut floor = None;
        if let Err(inside) = self.checker.check_motion(q, q, finger, &margins) {
            let now = inside.clearance.distance;
            let keep = (now - ESCAPE_SLACK).max(0.0);
            margins = ClearanceMargins {
                arm: margins.arm.min(keep),
                tool: margins.tool.min(keep),
            };
            floor = Some(now);
        }
        let mut limiting = None;
        for scale in SCALES {
            let v: JointVector = std::array::from_fn(|j| cmd[j] * scale);
            match self.predicted_motion_is_clear(q, qdot, &v, finger, &margins) {
                Ok((out, ends)) => {
                    let nearer = floor.and_then(|now| {
                        ends.iter()
                            .filter_map(|e| self.checker.clearance(e, finger))
                            .find(|c| c.distance < now)
                    });
                    match nearer {
                        Some(c) => limiting = Some(c),
                        None => return (out, GuardVerdict { scale, limiting }),
                    }
                }
                Err(contact) => limiting = Some(contact.clearance),
            }
        }
        // Nothing slower is safe either: stop as hard as the arm can.
        (
            [0.0; ARM_DOF],
            GuardVerdict {
                scale: 0.0,
                limiting,
            },
        )
    }

    /// The command that follows `v` from `qdot` at the acceleration limit, and the motion
    /// it implies: one period at it, then braking to rest at that limit; where the period
    /// ends and where the arm comes to rest. (An arm that brakes harder stops sooner: the
    /// prediction is conservative.)
    fn predicted_motion_is_clear(
        &self,
        q: &JointVector,
        qdot: &JointVector,
        v: &JointVector,
        finger: f64,
        margins: &ClearanceMargins,
    ) -> Result<(JointVector, [JointVector; 2]), MotionContact> {
        let t = self.config.period;
        let a: JointVector = self.config.acceleration.map(|a| a.max(1e-6));
        let out: JointVector =
            std::array::from_fn(|j| qdot[j] + (v[j] - qdot[j]).clamp(-a[j] * t, a[j] * t));
        let q1: JointVector = std::array::from_fn(|j| q[j] + 0.5 * (qdot[j] + out[j]) * t);
        let q2: JointVector = std::array::from_fn(|j| q1[j] + out[j] * out[j].abs() / (2.0 * a[j]));
        self.checker.check_motion(q, &q1, finger, margins)?;
        self.checker.check_motion(&q1, &q2, finger, margins)?;
        Ok((out, [q1, q2]))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::poses::HOME;
    use arm_model::RobotModel;

    fn assets() -> std::path::PathBuf {
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../assets")
    }

    fn guard(scene: &Scene) -> CollisionGuard {
        let model = RobotModel::from_urdf_file(assets().join("urdf/gbt_c5a.urdf")).unwrap();
        CollisionGuard::new(
            ArmBody::new(&model).unwrap(),
            scene,
            GuardConfig {
                margins: ClearanceMargins {
                    arm: 0.01,
                    tool: 0.003,
                },
                acceleration: [10.0; ARM_DOF],
                period: 1.0 / 60.0,
            },
        )
    }

    /// HOME with the tool lowered by joint 2 until the arm is `clearance` over the table
    /// (within 0.5 mm), and the sign of joint 2's velocity that lowers it.
    fn lowered_to(g: &CollisionGuard, clearance: f64) -> (JointVector, f64) {
        let k = g.checker().body().kinematics();
        let mut probe = HOME;
        probe[1] -= 0.01;
        let lower = if k.tcp_position(&probe).z < k.tcp_position(&HOME).z {
            -1.0
        } else {
            1.0
        };
        let mut q = HOME;
        while g.checker().clearance(&q, 0.04).unwrap().distance > clearance {
            q[1] += 0.0005 * lower;
        }
        (q, lower)
    }

    #[test]
    fn a_command_with_room_to_stop_passes_at_full_scale_ramped_to_the_acceleration_limit() {
        let scene = Scene::from_yaml_file(assets().join("scenes/default.yaml")).unwrap();
        let g = guard(&scene);
        let cmd = [0.3, 0.0, 0.0, 0.0, 0.0, 0.0];
        let (out, verdict) = g.filter(&HOME, &[0.0; ARM_DOF], 0.04, &cmd);
        assert_eq!(verdict.scale, 1.0);
        // 10 rad/s² for 1/60 s.
        assert!((out[0] - 10.0 / 60.0).abs() < 1e-12, "{out:?}");
        let (out, _) = g.filter(&HOME, &cmd, 0.04, &cmd);
        assert_eq!(out, cmd);
    }

    #[test]
    fn an_arm_moving_into_the_table_is_stopped_and_one_moving_away_is_not() {
        let scene = Scene::from_yaml_file(assets().join("scenes/empty_table.yaml")).unwrap();
        let g = guard(&scene);
        let (q, lower) = lowered_to(&g, 0.01);
        // At 1 rad/s towards the table it cannot stop in time at any speed: a stop.
        let mut towards = [0.0; ARM_DOF];
        towards[1] = lower;
        let (out, verdict) = g.filter(&q, &towards, 0.04, &towards);
        assert_eq!((out, verdict.scale), ([0.0; ARM_DOF], 0.0), "{verdict:?}");
        assert_eq!(verdict.limiting.as_ref().unwrap().object, "table");
        // Moving away, the command goes through.
        let away = towards.map(|v| -v);
        let (out, verdict) = g.filter(&q, &away, 0.04, &away);
        assert_eq!((out, verdict.scale), (away, 1.0));
    }

    #[test]
    fn an_arm_already_inside_its_margin_may_leave_but_not_come_nearer() {
        let scene = Scene::from_yaml_file(assets().join("scenes/empty_table.yaml")).unwrap();
        let g = guard(&scene);
        // The fingers 2 mm over the table: inside the tool's 3 mm margin.
        let (q, lower) = lowered_to(&g, 0.002);
        let mut towards = [0.0; ARM_DOF];
        towards[1] = 0.2 * lower;
        let (out, verdict) = g.filter(&q, &[0.0; ARM_DOF], 0.04, &towards);
        assert_eq!((out, verdict.scale), ([0.0; ARM_DOF], 0.0), "{verdict:?}");
        let away = towards.map(|v| -v);
        let (out, verdict) = g.filter(&q, &[0.0; ARM_DOF], 0.04, &away);
        assert_eq!(verdict.scale, 1.0);
        assert!(out[1] * away[1] > 0.0);
    }

    #[test]
    fn a_held_block_resting_on_the_table_can_be_lifted_and_then_not_driven_back_into_it() {
        use arm_model::IkOptions;
        use nalgebra::{Isometry3, Point3, Vector3};
        let scene = Scene::from_yaml_file(assets().join("scenes/empty_table.yaml")).unwrap();
        let mut g = guard(&scene);
        let k = g.checker().body().kinematics().clone();
        let ik = |z: f64, seed: &JointVector| {
            k.inverse_tcp_position(
                &Point3::new(0.45, -0.15, z),
                seed,
                &IkOptions::pointing_down(),
            )
            .unwrap()
            .q
        };
        // The block's centre at the TCP, its bottom on the table.
        let grasp = ik(0.02, &HOME);
        let lifted = ik(0.08, &grasp);
        g.set_held(
            Some(&AttachedObject {
                name: "red_block".into(),
                tcp_to_object: Isometry3::identity(),
                half_extents: Vector3::new(0.02, 0.02, 0.02),
            }),
            &grasp,
            0.019,
        );
        let up: JointVector = std::array::from_fn(|j| (lifted[j] - grasp[j]) * 2.0);
        let (out, verdict) = g.filter(&grasp, &up, 0.019, &up);
        assert_eq!(verdict.scale, 1.0, "{verdict:?}");
        assert_eq!(out, up);
        // Lifted clear, the table counts again: driving the block back down is stopped.
        g.update(&lifted, 0.019);
        let low = ik(0.026, &lifted);
        g.update(&low, 0.019);
        let down = up.map(|v| -v);
        let (_, verdict) = g.filter(&low, &down, 0.019, &down);
        assert!(verdict.scale < 1.0, "{verdict:?}");
        let limiting = verdict.limiting.unwrap();
        assert_eq!(
            (limiting.link.as_str(), limiting.object.as_str()),
            ("red_block", "table")
        );
    }
}
