//! The gripper: a weld on close, released on open.

use nalgebra::Vector3;
use rapier3d::prelude::*;

use super::build::{groups, BLOCK, FINGER_DAMPING, FINGER_STIFFNESS, HELD_BLOCK};
use super::convert::isometry_from_pose;
use super::{SimWorld, Weld};
use arm_cell::ObjectKind;

use crate::arm_backend::GraspOutcome;

/// Inner face of a closed finger pad off the gripper's centre plane (m, from the URDF).
const PAD_OFFSET: f64 = 0.001;

impl SimWorld {
    /// Closes the gripper. The nearest block whose centre lies in the grasp box around the
    /// TCP and that fits between the open fingers is welded to the TCP where it is; without
    /// one the gripper closes on nothing and says so.
    pub fn close_gripper(&mut self) -> GraspOutcome {
        if let Some(w) = self.weld {
            return GraspOutcome::AlreadyHolding {
                object_id: self.objects[w.object].spec.id.clone(),
            };
        }
        self.closed = true;
        let tcp = self.tcp_pose();
        let half = Vector3::from(self.config.grasp_half_extents);
        let open_gap = 2.0 * (self.config.finger_open + PAD_OFFSET);
        let finger_axis = tcp.rotation * Vector3::y();
        let mut best: Option<(usize, f64, f64)> = None;
        for (i, o) in self.objects.iter().enumerate() {
            if o.spec.kind != ObjectKind::Block {
                continue;
            }
            let pose = isometry_from_pose(self.rapier.bodies[o.body].position());
            let local = tcp.inverse_transform_point(&pose.translation.vector.into());
            if (0..3).any(|k| local[k].abs() > half[k]) {
                continue;
            }
            // The block's extent along the finger travel must fit between the open pads.
            let axis_in_block = pose.rotation.inverse() * finger_axis;
            let width = 2.0 * axis_in_block.abs().dot(&o.spec.half_extents());
            if width >= open_gap {
                continue;
            }
            let d = local.coords.norm();
            if best.is_none_or(|(_, bd, _)| d < bd) {
                best = Some((i, d, width));
            }
        }
        let Some((object, _, width)) = best else {
            self.set_finger_targets(0.0);
            return GraspOutcome::Empty;
        };
        let body = self.objects[object].body;
        let r = &mut self.rapier;
        let tcp_pose = *r.bodies[self.arm.tcp_body].position();
        let block_pose = *r.bodies[body].position();
        // Weld where the block is now, so closing never yanks it.
        let weld = FixedJointBuilder::new()
            .local_frame1(tcp_pose.inverse() * block_pose)
            .local_frame2(Pose::IDENTITY)
            .contacts_enabled(false);
        let joint = r.impulse_joints.insert(self.arm.tcp_body, body, weld, true);
        for &c in &self.objects[object].colliders {
            r.colliders[c].set_collision_groups(groups(HELD_BLOCK));
        }
        self.weld = Some(Weld { object, joint });
        // Fingers close onto the block's faces.
        self.set_finger_targets(width / 2.0 - PAD_OFFSET);
        GraspOutcome::Grasped {
            object_id: self.objects[object].spec.id.clone(),
        }
    }

    /// Opens the gripper and releases the held block, if any (returning its id).
    pub fn open_gripper(&mut self) -> Option<String> {
        self.closed = false;
        self.set_finger_targets(self.config.finger_open);
        let w = self.weld.take()?;
        self.rapier.impulse_joints.remove(w.joint, true);
        for &c in &self.objects[w.object].colliders {
            self.rapier.colliders[c].set_collision_groups(groups(BLOCK));
        }
        if let Some(b) = self.rapier.bodies.get_mut(self.objects[w.object].body) {
            b.wake_up(true);
        }
        Some(self.objects[w.object].spec.id.clone())
    }

    fn set_finger_targets(&mut self, position: f64) {
        let mb = self
            .rapier
            .multibody_joints
            .get_multibody_mut(self.arm.multibody)
            .expect("arm multibody");
        for (&id, l) in self.arm.finger_links.iter().zip(&self.arm.finger_limits) {
            let target = position.clamp(l.lower, l.upper) as Real;
            mb.link_mut(id)
                .expect("finger link")
                .joint
                .data
                .set_motor_position(JointAxis::LinX, target, FINGER_STIFFNESS, FINGER_DAMPING);
        }
    }

    /// Puts the fingers at `position` at once (used when building the world).
    pub(super) fn set_finger_positions_now(&mut self, position: f64) {
        let r = &mut self.rapier;
        let mb = r
            .multibody_joints
            .get_multibody_mut(self.arm.multibody)
            .expect("arm multibody");
        self.displacement.clear();
        self.displacement.resize(self.arm.ndofs, 0.0);
        for (&id, l) in self.arm.finger_links.iter().zip(&self.arm.finger_limits) {
            let link = mb.link(id).expect("finger link");
            let target = position.clamp(l.lower, l.upper) as Real;
            self.displacement[link.assembly_id()] = target - link.joint().coords()[0];
        }
        mb.apply_displacements(&self.displacement);
        mb.forward_kinematics(&r.bodies, false);
        mb.update_rigid_bodies(&mut r.bodies, true);
    }
}
