//! The arm's collision parts: one per `<collision>` element of a chain link or a finger,
//! each fixed to the frame of the last arm joint above it (or to the base), the fingers
//! sliding along their prismatic axes.
//!
//! Besides posing the parts, the body knows, for each arm joint, how far from that joint's
//! axis any point of any part below it can be — whatever the configuration, since
//! rotations keep lengths. A joint-space step `Δq` therefore moves no point of the body
//! further than `Σ_j |Δq_j| · reach_j`, the bound the swept check steps by.

use nalgebra::{Isometry3, Translation3, Unit, UnitQuaternion, Vector3};
use parry3d::math::{Pose, Rot3, Vec3};
use parry3d::shape::SharedShape;
use thiserror::Error;

use crate::kinematics::{ArmKinematics, JointVector};
use crate::robot_model::{JointKind, LinkShape, RobotModel, ARM_DOF};

#[derive(Debug, Error, PartialEq)]
pub enum BodyError {
    #[error(
        "link `{link}`: mesh collision geometry ({filename}) is not supported by the collision \
         model; give the link primitive shapes (box, cylinder, capsule, sphere)"
    )]
    MeshGeometry { link: String, filename: String },
    #[error("the URDF gives no collision shape for any link of the arm")]
    NoShapes,
}

/// A prismatic finger: its slide along `axis` is `multiplier · finger + offset`, where
/// `finger` is the leading finger joint's position.
#[derive(Clone, Debug)]
struct Slide {
    axis: Unit<Vector3<f64>>,
    multiplier: f64,
    offset: f64,
}

/// One collision shape of the arm.
#[derive(Clone, Debug)]
pub(crate) struct Part {
    pub(crate) link: String,
    /// 0: the base; `i`: the child frame of arm joint `i - 1`.
    pub(crate) anchor: usize,
    /// From the anchor frame to the link's frame (fixed joints, a finger's joint origin).
    to_link: Isometry3<f64>,
    slide: Option<Slide>,
    /// From the link's (slid) frame to the shape's own frame (parry's axis conventions).
    to_shape: Isometry3<f64>,
    pub(crate) shape: SharedShape,
    /// Per arm joint: the furthest any point of the shape can be from that joint's axis
    /// (0 for joints above the anchor).
    pub(crate) reach: [f64; ARM_DOF],
}

/// Where a link frame sits: its anchor, the offset from it, and the bound on its origin's
/// distance from each arm joint's axis.
#[derive(Clone, Debug)]
struct Place {
    anchor: usize,
    to_link: Isometry3<f64>,
    reach: [f64; ARM_DOF],
}

/// The arm's collision parts and the kinematics that pose them.
#[derive(Clone, Debug)]
pub struct ArmBody {
    kinematics: ArmKinematics,
    parts: Vec<Part>,
    /// Where the TCP frame sits, for attached objects.
    tcp: Place,
    /// The largest finger slide, for the reach of attached objects' neighbours.
    max_slide: f64,
}

impl ArmBody {
    pub fn new(model: &RobotModel) -> Result<Self, BodyError> {
        let mut places: Vec<(String, Place)> = vec![(
            model.base_link().to_owned(),
            Place {
                anchor: 0,
                to_link: Isometry3::identity(),
                reach: [0.0; ARM_DOF],
            },
        )];
        let mut current = places[0].1.clone();
        for joint in model.chain() {
            let step = joint.origin.translation.vector.norm();
            // The joint's origin moves the link frame away from every axis above it.
            for j in 0..current.anchor {
                current.reach[j] += step;
            }
            match joint.kind {
                JointKind::Revolute => {
                    current.anchor += 1;
                    current.to_link = Isometry3::identity();
                }
                JointKind::Fixed | JointKind::Prismatic => current.to_link *= joint.origin,
            }
            places.push((joint.child_link.clone(), current.clone()));
        }
        let place_of = |link: &str| places.iter().find(|(l, _)| l == link).map(|(_, p)| p);
        let tcp = place_of(model.tip_link())
            .expect("the chain ends at the tip")
            .clone();

        let mut finger_places: Vec<(String, Place, Slide, f64)> = Vec::new();
        let mut max_slide = 0.0f64;
        for joint in model.gripper_joints() {
            let Some(parent) = place_of(&joint.parent_link) else {
                continue;
            };
            let (multiplier, offset) = joint
                .mimic
                .as_ref()
                .map_or((1.0, 0.0), |m| (m.multiplier, m.offset));
            let travel = [joint.limits.lower, joint.limits.upper]
                .map(|p| (multiplier * p + offset).abs())
                .into_iter()
                .fold(0.0, f64::max);
            // A leading joint's own limits bound its slide; a mimic's leader has the same.
            let travel = if travel.is_finite() { travel } else { 0.0 };
            max_slide = max_slide.max(travel);
            let mut place = parent.clone();
            let step = joint.origin.translation.vector.norm() + travel;
            for j in 0..place.anchor {
                place.reach[j] += step;
            }
            place.to_link *= joint.origin;
            let slide = Slide {
                axis: joint.axis,
                multiplier,
                offset,
            };
            finger_places.push((joint.child_link.clone(), place, slide, travel));
        }

        let mut parts = Vec::new();
        for collision in model.link_collisions() {
            let (place, slide) = match place_of(&collision.link) {
                Some(place) => (place.clone(), None),
                None => match finger_places.iter().find(|(l, ..)| *l == collision.link) {
                    Some((_, place, slide, _)) => (place.clone(), Some(slide.clone())),
                    None => continue,
                },
            };
            let (shape, axis_fix) = match &collision.shape {
                LinkShape::Box { size } => (
                    SharedShape::cuboid(
                        size[0] as f32 / 2.0,
                        size[1] as f32 / 2.0,
                        size[2] as f32 / 2.0,
                    ),
                    Isometry3::identity(),
                ),
                // parry's cylinders stand on their local y axis, URDF's on z.
                LinkShape::Cylinder { radius, length } => (
                    SharedShape::cylinder(*length as f32 / 2.0, *radius as f32),
                    Isometry3::from_parts(
                        Translation3::identity(),
                        UnitQuaternion::from_axis_angle(
                            &Vector3::x_axis(),
                            std::f64::consts::FRAC_PI_2,
                        ),
                    ),
                ),
                LinkShape::Capsule { radius, length } => (
                    SharedShape::capsule_z(*length as f32 / 2.0, *radius as f32),
                    Isometry3::identity(),
                ),
                LinkShape::Sphere { radius } => {
                    (SharedShape::ball(*radius as f32), Isometry3::identity())
                }
                LinkShape::Mesh { filename } => {
                    return Err(BodyError::MeshGeometry {
                        link: collision.link.clone(),
                        filename: filename.clone(),
                    })
                }
            };
            let to_shape = collision.origin * axis_fix;
            let sphere = shape.compute_local_bounding_sphere();
            let extent = to_shape.translation.vector.norm()
                + f64::from(sphere.center.length())
                + f64::from(sphere.radius);
            let mut reach = place.reach;
            for r in reach.iter_mut().take(place.anchor) {
                *r += extent;
            }
            parts.push(Part {
                link: collision.link.clone(),
                anchor: place.anchor,
                to_link: place.to_link,
                slide,
                to_shape,
                shape,
                reach,
            });
        }
        if parts.is_empty() {
            return Err(BodyError::NoShapes);
        }
        Ok(Self {
            kinematics: ArmKinematics::new(model),
            parts,
            tcp,
            max_slide,
        })
    }

    pub fn kinematics(&self) -> &ArmKinematics {
        &self.kinematics
    }

    /// The links that have collision shapes, in the URDF's order, each once.
    pub fn link_names(&self) -> Vec<&str> {
        let mut names: Vec<&str> = Vec::new();
        for part in &self.parts {
            if !names.contains(&part.link.as_str()) {
                names.push(&part.link);
            }
        }
        names
    }

    pub(crate) fn parts(&self) -> &[Part] {
        &self.parts
    }

    /// The reach of a box held at the TCP, per arm joint (see the module doc).
    pub(crate) fn attached_reach(
        &self,
        tcp_to_object: &Isometry3<f64>,
        half: &Vector3<f64>,
    ) -> [f64; ARM_DOF] {
        let mut reach = self.tcp.reach;
        let extent = tcp_to_object.translation.vector.norm() + half.norm();
        for r in reach.iter_mut().take(self.tcp.anchor) {
            *r += extent;
        }
        reach
    }

    /// The largest slide of a finger from its closed position (m).
    pub fn finger_travel(&self) -> f64 {
        self.max_slide
    }

    /// Poses (base frame) of every part at joint positions `q` with the leading finger
    /// joint at `finger` (m), written into `poses` (one per part), and the TCP's pose.
    pub(crate) fn pose_parts(
        &self,
        q: &JointVector,
        finger: f64,
        poses: &mut Vec<Pose>,
    ) -> Isometry3<f64> {
        let frames = self.kinematics.link_frames(q);
        let anchor_frame = |anchor: usize| {
            if anchor == 0 {
                Isometry3::identity()
            } else {
                frames[anchor - 1]
            }
        };
        poses.clear();
        for part in &self.parts {
            let mut link = anchor_frame(part.anchor) * part.to_link;
            if let Some(slide) = &part.slide {
                let s = slide.multiplier * finger + slide.offset;
                link *= Translation3::from(slide.axis.into_inner() * s);
            }
            poses.push(to_pose(&(link * part.to_shape)));
        }
        anchor_frame(self.tcp.anchor) * self.tcp.to_link
    }
}

/// nalgebra (f64) to parry (f32).
pub(crate) fn to_pose(iso: &Isometry3<f64>) -> Pose {
    let t = iso.translation.vector;
    let r = iso.rotation.coords;
    Pose::from_parts(
        Vec3::new(t.x as f32, t.y as f32, t.z as f32),
        Rot3::from_xyzw(r.x as f32, r.y as f32, r.z as f32, r.w as f32),
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::test_support::{project_urdf, TOOL_DOWN as HOME};

    fn body() -> ArmBody {
        ArmBody::new(&RobotModel::from_urdf_file(project_urdf()).unwrap()).unwrap()
    }

    #[test]
    fn every_link_of_the_urdf_with_a_collision_shape_is_a_part() {
        let body = body();
        assert_eq!(
            body.link_names(),
            [
                "base_link",
                "link1",
                "link2",
                "link3",
                "link4",
                "link5",
                "link6",
                "gripper_base",
                "gripper_finger_left",
                "gripper_finger_right"
            ]
        );
    }

    #[test]
    fn the_fingers_sit_on_either_side_of_the_tcp_and_open_apart() {
        let body = body();
        let mut poses = Vec::new();
        let tcp = body.pose_parts(&HOME, 0.0, &mut poses);
        let finger = |poses: &Vec<Pose>, name: &str| {
            let i = body.parts().iter().position(|p| p.link == name).unwrap();
            let p = poses[i].translation;
            nalgebra::Point3::new(f64::from(p.x), f64::from(p.y), f64::from(p.z))
        };
        let left_closed = finger(&poses, "gripper_finger_left");
        let right_closed = finger(&poses, "gripper_finger_right");
        body.pose_parts(&HOME, 0.04, &mut poses);
        let left_open = finger(&poses, "gripper_finger_left");
        let right_open = finger(&poses, "gripper_finger_right");
        let closed = (left_closed - right_closed).norm();
        let open = (left_open - right_open).norm();
        // Pad centres 2 × 8.5 mm apart when closed, 2 × 40 mm further when open.
        assert!((closed - 0.017).abs() < 1e-4, "closed {closed}");
        assert!((open - 0.097).abs() < 1e-4, "open {open}");
        // Both pads end 10 mm beyond the TCP along the tool axis (tips at 0.135 m).
        let tool_z = tcp.rotation * Vector3::z();
        let tcp_p = tcp.translation.vector;
        for pad in [left_closed, right_closed] {
            let along = (pad.coords - tcp_p).dot(&tool_z);
            assert!((along - (0.0375 + 0.06 - 0.125)).abs() < 1e-4, "{along}");
        }
    }

    #[test]
    fn a_joint_step_moves_no_point_further_than_the_reach_bound() {
        // Sample points on each part's bounding box corners: their displacement over a
        // small step never exceeds Σ |Δq_j| reach_j.
        let body = body();
        let mut a = Vec::new();
        let mut b = Vec::new();
        let mut rng = 12345u64;
        let mut next = || {
            rng = rng
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            ((rng >> 11) as f64 / (1u64 << 53) as f64) * 2.0 - 1.0
        };
        for _ in 0..200 {
            let q0: JointVector = std::array::from_fn(|_| next() * 2.5);
            let dq: JointVector = std::array::from_fn(|_| next() * 0.05);
            let q1: JointVector = std::array::from_fn(|j| q0[j] + dq[j]);
            body.pose_parts(&q0, 0.04, &mut a);
            body.pose_parts(&q1, 0.04, &mut b);
            for (k, part) in body.parts().iter().enumerate() {
                let aabb = part.shape.compute_local_aabb();
                let bound: f64 = (0..ARM_DOF).map(|j| dq[j].abs() * part.reach[j]).sum();
                for corner in aabb.vertices() {
                    let moved =
                        (b[k].transform_point(corner) - a[k].transform_point(corner)).length();
                    assert!(
                        f64::from(moved) <= bound + 1e-5,
                        "{}: moved {moved} > bound {bound}",
                        part.link
                    );
                }
            }
        }
    }

    #[test]
    fn a_mesh_collision_shape_is_refused_with_the_link_named() {
        let urdf = std::fs::read_to_string(project_urdf()).unwrap().replacen(
            r#"<geometry><cylinder radius="0.05" length="0.385"/></geometry>
    </collision>"#,
            r#"<geometry><mesh filename="package://forearm.stl"/></geometry>
    </collision>"#,
            1,
        );
        let model = RobotModel::from_urdf_str(&urdf, "test", "base_link", "tcp").unwrap();
        assert_eq!(
            ArmBody::new(&model).unwrap_err(),
            BodyError::MeshGeometry {
                link: "link3".into(),
                filename: "package://forearm.stl".into()
            }
        );
    }
}
