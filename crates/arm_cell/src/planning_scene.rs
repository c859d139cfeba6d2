//! The cell as a motion is checked against it, step by step (MoveIt's planning scene): the
//! scene's solids, the block the gripper holds, and the contacts a pick and place needs —
//! the pads on the block they close on, the held block on what it rested on until it has
//! been lifted clear, the base on the table.
//!
//! The gripper is modelled as the URDF has it: the fingers move at their speed limit and
//! stop on a block whose centre is between the pads; that block is then carried (checked
//! like a link) and, when the gripper opens, taken out of the scene — it falls where it is,
//! and the check does not follow it.

use arm_model::collision::{
    ArmBody, AttachedObject, ClearanceMargins, CollisionChecker, MotionClearance, MotionContact,
};
use arm_model::{ArmKinematics, JointVector};
use nalgebra::Point3;

use crate::collision_scene::update_collision_checker;
use crate::scene::Scene;

/// Finger joint position when open (m; the URDF's limit).
pub const FINGER_OPEN: f64 = 0.04;
/// Finger speed (m/s; the URDF's limit).
pub const FINGER_SPEED: f64 = 0.1;
/// A closed finger's pad sits this far off the centre plane at position 0 (m).
const PAD_OFFSET: f64 = 0.001;
/// An object nearer than the tool margin plus this to a block as it is grasped is what
/// the block rests on (m).
const SUPPORT_GAP: f64 = 0.002;

pub struct PlanningScene {
    checker: CollisionChecker,
    kinematics: ArmKinematics,
    scene: Scene,
    held: Option<String>,
    supports: HeldSupports,
}

impl PlanningScene {
    pub fn new(body: ArmBody, scene: &Scene) -> Self {
        let kinematics = body.kinematics().clone();
        let mut s = Self {
            checker: CollisionChecker::new(body),
            kinematics,
            scene: Scene::default(),
            held: None,
            supports: HeldSupports::default(),
        };
        s.reset(scene);
        s
    }

    /// Starts over in `scene`, nothing held.
    pub fn reset(&mut self, scene: &Scene) {
        self.scene = scene.clone();
        self.held = None;
        self.supports = HeldSupports::default();
        self.rebuild();
    }

    fn rebuild(&mut self) {
        self.checker.set_held(None);
        self.checker.forbid_contacts(None);
        update_collision_checker(&mut self.checker, &self.scene);
    }

    pub fn checker(&self) -> &CollisionChecker {
        &self.checker
    }

    pub fn held(&self) -> Option<&str> {
        self.held.as_deref()
    }

    /// The finger position the gripper settles at: open, or closed on the held block.
    pub fn finger_target(&self, closing: bool) -> f64 {
        if !closing {
            return FINGER_OPEN;
        }
        self.held
            .as_ref()
            .and_then(|id| self.scene.object(id))
            .map_or(0.0, |b| (b.half_extents().min() - PAD_OFFSET).max(0.0))
    }

    /// The gripper closes at `q` with the fingers at `finger`: the block whose centre is
    /// between the pads, if any, is held from now on (its id is returned).
    pub fn close_gripper(
        &mut self,
        q: &JointVector,
        finger: f64,
        margins: &ClearanceMargins,
    ) -> Option<String> {
        let tcp = self.kinematics.tcp_pose(q);
        let block = self.scene.blocks().find(|b| {
            let local = tcp.inverse_transform_point(&Point3::from(b.position));
            let h = b.half_extents();
            local.x.abs() < h.x && local.y.abs() < FINGER_OPEN && local.z.abs() < h.z
        })?;
        let id = block.id.clone();
        let attached = AttachedObject {
            name: id.clone(),
            tcp_to_object: tcp.inverse() * block.pose(),
            half_extents: block.half_extents(),
        };
        // The pads close onto it.
        self.checker
            .allow_contact(None, &id)
            .expect("the block is in the checker's scene");
        self.checker.set_held(Some(&attached));
        self.supports = HeldSupports::grasped(&mut self.checker, q, finger, margins);
        self.held = Some(id.clone());
        Some(id)
    }

    /// The gripper opens: a held block is released and leaves the scene.
    pub fn open_gripper(&mut self) {
        if let Some(id) = self.held.take() {
            self.scene.objects.retain(|o| o.id != id);
            self.supports = HeldSupports::default();
            self.rebuild();
        }
    }

    /// Checks the joint-space step `from` → `to` with the fingers at `finger`. A support
    /// the held block has been lifted clear of (at `from`) is checked again from now on.
    pub fn check_step(
        &mut self,
        from: &JointVector,
        to: &JointVector,
        finger: f64,
        margins: &ClearanceMargins,
    ) -> Result<MotionClearance, MotionContact> {
        self.supports
            .release_lifted(&mut self.checker, from, finger, margins);
        self.checker.check_motion(from, to, finger, margins)
    }
}

/// What a held block rested on when it was picked: it may touch those (MoveIt's
/// attached-object touch links, for the support) until it has been lifted clear of them.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct HeldSupports {
    held: Option<String>,
    objects: Vec<String>,
}

impl HeldSupports {
    /// The checker's held object has just been grasped at `q`: the objects within the
    /// tool margin of it (and a little more) are its supports, and may touch it.
    pub fn grasped(
        checker: &mut CollisionChecker,
        q: &JointVector,
        finger: f64,
        margins: &ClearanceMargins,
    ) -> Self {
        let Some(held) = checker.held().map(str::to_owned) else {
            return Self::default();
        };
        let names: Vec<String> = checker
            .object_names()
            .iter()
            .map(|n| (*n).to_owned())
            .collect();
        let objects: Vec<String> = names
            .into_iter()
            .filter(|o| {
                checker
                    .distance_between(q, finger, &held, o)
                    .is_some_and(|d| d < margins.tool + SUPPORT_GAP)
            })
            .collect();
        for o in &objects {
            checker
                .allow_contact(Some(&held), o)
                .expect("the held block and its support are in the model");
        }
        Self {
            held: Some(held),
            objects,
        }
    }

    /// At `q`, a support the held block has been lifted clear of is checked again.
    pub fn release_lifted(
        &mut self,
        checker: &mut CollisionChecker,
        q: &JointVector,
        finger: f64,
        margins: &ClearanceMargins,
    ) {
        let Some(held) = &self.held else {
            return;
        };
        let lifted: Vec<String> = self
            .objects
            .iter()
            .filter(|o| {
                checker
                    .distance_between(q, finger, held, o)
                    .is_some_and(|d| d > margins.tool + SUPPORT_GAP)
            })
            .cloned()
            .collect();
        for o in lifted {
            checker.forbid_contact(Some(held), &o);
            self.objects.retain(|s| *s != o);
        }
    }
}
