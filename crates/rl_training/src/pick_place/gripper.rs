//! The gripper as the kinematic training model emulates it, mirroring rapier's
//! [`SimWorld`](sim_node::SimWorld) so that what trains without physics transfers:
//!
//! - a close grasps the block when its centre lies in the grasp box around the TCP (the
//!   same half extents, in the TCP frame) and its extent along the finger travel fits
//!   between the open pads (SimWorld's two conditions, `physics/gripper.rs`); otherwise
//!   the gripper closes on nothing and stays closed until opened;
//! - the fingers travel like SimWorld's finger servo (critically damped, ω = 20 rad/s), so
//!   fingers still closing or opening are where they would be in physics;
//! - rapier has contacts and the kinematic model has none, so the contacts that matter
//!   are checked geometrically: finger pads or the gripper body overlapping the free
//!   block (in physics they would shove it away), and the gripper, the held block or the
//!   wrist meeting the table or a bin wall (a collision in physics).
//!
//! Geometry is the URDF's (assets/urdf/gbt_c5a.urdf): pads 20 × 15 × 75 mm whose inner
//! faces sit 1 mm off the centre plane when closed, the gripper body 50 × 110 × 60 mm, the
//! TCP 10 mm inside the fingertips.

use nalgebra::{Isometry3, Point3, Rotation3, UnitQuaternion, Vector3};

/// Grasp box half extents (TCP frame, m): SimWorld's default
/// ([`sim_node::arm_backend::DEFAULT_GRASP_HALF_EXTENTS`]).
pub const GRASP_HALF_EXTENTS: [f64; 3] = sim_node::arm_backend::DEFAULT_GRASP_HALF_EXTENTS;
/// Finger joint position when open (m): SimWorld's `PhysicsConfig::finger_open`.
pub const FINGER_OPEN: f64 = 0.04;
/// Inner face of a closed pad off the centre plane (m).
const PAD_OFFSET: f64 = 0.001;
/// Pad thickness along the finger travel, half width across it (m).
const PAD_THICKNESS: f64 = 0.015;
const PAD_HALF_WIDTH: f64 = 0.01;
/// Pads span this range along the tool axis in the TCP frame (m): from the finger joint
/// (60 mm below the flange) to the tips, 10 mm beyond the TCP.
const PAD_Z: [f64; 2] = [-0.065, 0.010];
/// The gripper body, TCP frame (m): the flange face is 125 mm above the TCP.
const BODY_HALF: [f64; 2] = [0.025, 0.055];
const BODY_Z: [f64; 2] = [-0.125, -0.065];
/// SimWorld's finger servo: ω (rad/s) of a critically damped position servo.
const FINGER_OMEGA: f64 = 20.0;

/// An axis-aligned box.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Aabb {
    pub min: Vector3<f64>,
    pub max: Vector3<f64>,
}

impl Aabb {
    pub fn new(min: Vector3<f64>, max: Vector3<f64>) -> Self {
        Aabb { min, max }
    }

    pub fn centred(centre: Vector3<f64>, half: Vector3<f64>) -> Self {
        Aabb {
            min: centre - half,
            max: centre + half,
        }
    }

    pub fn overlaps(&self, other: &Aabb) -> bool {
        (0..3).all(|k| self.min[k] < other.max[k] && other.min[k] < self.max[k])
    }

    pub fn contains(&self, p: &Vector3<f64>) -> bool {
        (0..3).all(|k| p[k] >= self.min[k] && p[k] <= self.max[k])
    }

    /// The world box around this box (given in `pose`'s frame) placed at `pose`.
    pub fn transformed(&self, pose: &Isometry3<f64>) -> Aabb {
        let centre = pose * Point3::from((self.min + self.max) * 0.5);
        let half = abs_rotate(
            pose.rotation.to_rotation_matrix(),
            &((self.max - self.min) * 0.5),
        );
        Aabb::centred(centre.coords, half)
    }
}

/// Half extents of a box with `half` rotated by `r`, along the frame's axes.
fn abs_rotate(r: Rotation3<f64>, half: &Vector3<f64>) -> Vector3<f64> {
    let m = r.matrix().abs();
    m * half
}

/// A cube block: its pose (centre, yaw) and half extents.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BlockGeometry {
    pub pose: Isometry3<f64>,
    pub half: Vector3<f64>,
}

impl BlockGeometry {
    pub fn world_aabb(&self) -> Aabb {
        Aabb::centred(self.pose.translation.vector, Vector3::zeros())
            .grow_rotated(self.pose.rotation, &self.half)
    }
}

impl Aabb {
    fn grow_rotated(self, rotation: UnitQuaternion<f64>, half: &Vector3<f64>) -> Aabb {
        let h = abs_rotate(rotation.to_rotation_matrix(), half);
        Aabb::new(self.min - h, self.max + h)
    }
}

/// What a close did.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum CloseOutcome {
    Grasped,
    AlreadyHolding,
    Empty,
}

/// The emulated gripper: open/closed, the finger position, and the held block's pose in
/// the TCP frame.
#[derive(Clone, Debug, PartialEq)]
pub struct EmulatedGripper {
    closed: bool,
    held: Option<Isometry3<f64>>,
    finger: f64,
    finger_velocity: f64,
    finger_target: f64,
}

impl Default for EmulatedGripper {
    fn default() -> Self {
        EmulatedGripper {
            closed: false,
            held: None,
            finger: FINGER_OPEN,
            finger_velocity: 0.0,
            finger_target: FINGER_OPEN,
        }
    }
}

impl EmulatedGripper {
    pub fn is_closed(&self) -> bool {
        self.closed
    }

    pub fn is_holding(&self) -> bool {
        self.held.is_some()
    }

    /// Finger joint position (m; 0 closed, 0.04 open).
    pub fn finger(&self) -> f64 {
        self.finger
    }

    /// SimWorld's close: the block centre in the grasp box and its width along the finger
    /// travel less than the open gap. A grasp holds the block where it is.
    pub fn close(&mut self, tcp: &Isometry3<f64>, block: &BlockGeometry) -> CloseOutcome {
        if self.held.is_some() {
            return CloseOutcome::AlreadyHolding;
        }
        self.closed = true;
        let local = tcp.inverse_transform_point(&Point3::from(block.pose.translation.vector));
        let inside = (0..3).all(|k| local[k].abs() <= GRASP_HALF_EXTENTS[k]);
        let finger_axis = tcp.rotation * Vector3::y();
        let axis_in_block = block.pose.rotation.inverse() * finger_axis;
        let width = 2.0 * axis_in_block.abs().dot(&block.half);
        let open_gap = 2.0 * (FINGER_OPEN + PAD_OFFSET);
        if inside && width < open_gap {
            self.held = Some(tcp.inverse() * block.pose);
            self.finger_target = width / 2.0 - PAD_OFFSET;
            CloseOutcome::Grasped
        } else {
            self.finger_target = 0.0;
            CloseOutcome::Empty
        }
    }

    /// Opens; true when a block was released.
    pub fn open(&mut self) -> bool {
        self.closed = false;
        self.finger_target = FINGER_OPEN;
        self.held.take().is_some()
    }

    /// The finger servo over `dt` (exact solution of the critically damped servo).
    pub fn advance(&mut self, dt: f64) {
        let w = FINGER_OMEGA;
        let x0 = self.finger - self.finger_target;
        let v0 = self.finger_velocity;
        let e = (-w * dt).exp();
        let x = (x0 + (v0 + w * x0) * dt) * e;
        let v = (v0 - (v0 + w * x0) * w * dt) * e;
        self.finger = (self.finger_target + x).clamp(0.0, FINGER_OPEN);
        self.finger_velocity = v;
    }

    /// The held block's pose for a TCP pose.
    pub fn held_pose(&self, tcp: &Isometry3<f64>) -> Option<Isometry3<f64>> {
        self.held.map(|h| tcp * h)
    }

    /// Whether a pad or the gripper body overlaps the (free) block: in physics the
    /// fingers would shove it. Boxes are compared in the TCP frame, the block by its
    /// bounding box there.
    pub fn knocks(&self, tcp: &Isometry3<f64>, block: &BlockGeometry) -> bool {
        let local = tcp.inverse() * block.pose;
        let block_box = Aabb::centred(local.translation.vector, Vector3::zeros())
            .grow_rotated(local.rotation, &block.half);
        let inner = self.finger + PAD_OFFSET;
        let outer = inner + PAD_THICKNESS;
        let pad = |sign: f64| {
            let (a, b) = (sign * inner, sign * outer);
            Aabb::new(
                Vector3::new(-PAD_HALF_WIDTH, a.min(b), PAD_Z[0]),
                Vector3::new(PAD_HALF_WIDTH, a.max(b), PAD_Z[1]),
            )
        };
        let body = Aabb::new(
            Vector3::new(-BODY_HALF[0], -BODY_HALF[1], BODY_Z[0]),
            Vector3::new(BODY_HALF[0], BODY_HALF[1], BODY_Z[1]),
        );
        [pad(1.0), pad(-1.0), body]
            .iter()
            .any(|b| b.overlaps(&block_box))
    }

    /// The whole gripper's bounding box in the world (fingers fully open: conservative).
    pub fn world_aabb(tcp: &Isometry3<f64>) -> Aabb {
        let outer = FINGER_OPEN + PAD_OFFSET + PAD_THICKNESS;
        Aabb::new(
            Vector3::new(-BODY_HALF[0], -outer.max(BODY_HALF[1]), BODY_Z[0]),
            Vector3::new(BODY_HALF[0], outer.max(BODY_HALF[1]), PAD_Z[1]),
        )
        .transformed(tcp)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Translation3;

    /// Tool pointing down at `p`, fingers along the base y axis.
    fn tool_down(p: [f64; 3]) -> Isometry3<f64> {
        Isometry3::from_parts(
            Translation3::new(p[0], p[1], p[2]),
            UnitQuaternion::from_axis_angle(&Vector3::x_axis(), std::f64::consts::PI),
        )
    }

    fn block(p: [f64; 3], yaw: f64) -> BlockGeometry {
        BlockGeometry {
            pose: Isometry3::from_parts(
                Translation3::new(p[0], p[1], p[2]),
                UnitQuaternion::from_axis_angle(&Vector3::z_axis(), yaw),
            ),
            half: Vector3::repeat(0.02),
        }
    }

    #[test]
    fn grasps_inside_the_box_and_closes_empty_outside_it() {
        let b = block([0.4, 0.0, 0.02], 0.2);
        let mut g = EmulatedGripper::default();
        assert_eq!(
            g.close(&tool_down([0.4, 0.03, 0.02]), &b),
            CloseOutcome::Empty
        );
        assert!(g.is_closed() && !g.is_holding());
        assert!(!g.open());
        assert_eq!(
            g.close(&tool_down([0.41, 0.01, 0.03]), &b),
            CloseOutcome::Grasped
        );
        assert_eq!(
            g.close(&tool_down([0.41, 0.01, 0.03]), &b),
            CloseOutcome::AlreadyHolding
        );
        // The held block keeps its pose relative to the TCP.
        let moved = tool_down([0.3, 0.2, 0.2]);
        let held = g.held_pose(&moved).unwrap();
        assert!((held.translation.vector - Vector3::new(0.29, 0.19, 0.19)).norm() < 1e-9);
        assert!(g.open());
        assert!(!g.is_holding());
    }

    #[test]
    fn centred_open_fingers_do_not_knock_but_off_centre_or_closed_ones_do() {
        let b = block([0.4, 0.0, 0.02], 0.0);
        let mut g = EmulatedGripper::default();
        assert!(!g.knocks(&tool_down([0.4, 0.0, 0.02]), &b));
        // 25 mm off along the finger travel: the pad (inner face 41 mm) meets the block.
        assert!(g.knocks(&tool_down([0.4, 0.025, 0.02]), &b));
        // Off along the pad width, the block slides between the pads.
        assert!(!g.knocks(&tool_down([0.425, 0.0, 0.02]), &b));
        // High above: nothing.
        assert!(!g.knocks(&tool_down([0.4, 0.025, 0.2]), &b));
        // Fingers closed on nothing, coming down on the block: they hit it.
        g.close(&tool_down([0.4, 0.0, 0.2]), &b);
        for _ in 0..30 {
            g.advance(1.0 / 60.0);
        }
        assert!(g.finger() < 1e-3, "{}", g.finger());
        assert!(g.knocks(&tool_down([0.4, 0.0, 0.05]), &b));
        // Opened again, the fingers take about a quarter second to clear.
        g.open();
        g.advance(1.0 / 60.0);
        assert!(g.knocks(&tool_down([0.4, 0.0, 0.05]), &b));
        for _ in 0..30 {
            g.advance(1.0 / 60.0);
        }
        assert!((g.finger() - FINGER_OPEN).abs() < 1e-3);
        assert!(!g.knocks(&tool_down([0.4, 0.0, 0.02]), &b));
    }

    #[test]
    fn the_gripper_box_reaches_from_the_flange_to_the_tips() {
        let a = EmulatedGripper::world_aabb(&tool_down([0.4, 0.0, 0.1]));
        assert!((a.min.z - 0.09).abs() < 1e-9 && (a.max.z - 0.225).abs() < 1e-9);
    }
}
