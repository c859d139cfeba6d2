//! The collision queries: the clearance of one configuration and the swept check of a
//! joint-space segment, over the arm's parts, the held object and the cell's objects,
//! skipping the contacts the caller allows (the base on the table, the fingers on the
//! block they are about to grasp).
//!
//! A clearance query poses the parts, bounds each (part, object) pair from below by the
//! gap between their bounding boxes and asks parry only for the pairs whose bound is below
//! the best distance found so far, nearest first; in the cell most pairs never reach parry.

use std::cell::RefCell;
use std::ops::RangeInclusive;

use nalgebra::{Isometry3, Point3, Vector3};
use parry3d::bounding_volume::Aabb;
use parry3d::math::Pose;
use parry3d::query::ClosestPoints;
use parry3d::shape::SharedShape;
use thiserror::Error;

use super::body::{to_pose, ArmBody};
use super::objects::{AttachedObject, CollisionObject};
use crate::kinematics::JointVector;
use crate::robot_model::ARM_DOF;

/// How close a link (or the held object) comes to an object, and which ones.
#[derive(Clone, Debug, PartialEq)]
pub struct Clearance {
    /// Distance between the two shapes (m); 0 when they touch or overlap.
    pub distance: f64,
    /// The link, or the held object's name.
    pub link: String,
    pub object: String,
    /// The clearance this pair had to keep (0 for a plain clearance query).
    pub margin: f64,
}

/// A segment that stays clear, and its closest approach.
#[derive(Clone, Debug, PartialEq)]
pub struct MotionClearance {
    /// The smallest clearance met along the segment (None: nothing to check against).
    pub closest: Option<Clearance>,
    /// Clearance queries the check took.
    pub queries: usize,
}

/// Where along a segment the body first comes within the required clearance.
#[derive(Clone, Debug, PartialEq)]
pub struct MotionContact {
    /// Fraction of the segment (0 = start).
    pub at: f64,
    pub q: JointVector,
    pub clearance: Clearance,
}

/// The closest points between a group of the arm's parts and the nearest object.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct NearestPoints {
    /// Distance between the two (m); 0 when they touch or overlap.
    pub distance: f64,
    /// The closest point on the group's parts and on the object (base frame); both the
    /// part's origin when they touch, where no direction is defined.
    pub on_body: Point3<f64>,
    pub on_object: Point3<f64>,
}

#[derive(Debug, Error, PartialEq)]
#[error("no {what} named `{name}` in the collision model")]
pub struct UnknownName {
    pub what: &'static str,
    pub name: String,
}

/// A contact the caller allows: `link` None means every link and the held object.
#[derive(Clone, Debug, PartialEq)]
struct Allowed {
    link: Option<String>,
    object: String,
}

#[derive(Clone)]
struct Object {
    name: String,
    pose: Pose,
    shape: SharedShape,
    aabb: Aabb,
}

#[derive(Clone)]
struct Held {
    name: String,
    tcp_to_object: Isometry3<f64>,
    shape: SharedShape,
    reach: [f64; ARM_DOF],
}

/// Scratch buffers, so a query does not allocate.
#[derive(Clone, Default)]
struct Scratch {
    poses: Vec<Pose>,
    aabbs: Vec<Aabb>,
    pairs: Vec<(f32, u16, u16)>,
}

/// The arm's body against a set of objects. Not `Sync` (its scratch buffers); clone it
/// per thread.
#[derive(Clone)]
pub struct CollisionChecker {
    body: ArmBody,
    objects: Vec<Object>,
    held: Option<Held>,
    allowed: Vec<Allowed>,
    /// `[part][object]`, the held object as the last part: whether the pair is skipped.
    skip: Vec<Vec<bool>>,
    /// Per arm joint: the largest reach of any part (the held object included).
    reach: [f64; ARM_DOF],
    scratch: RefCell<Scratch>,
}

impl std::fmt::Debug for CollisionChecker {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("CollisionChecker")
            .field("links", &self.body.link_names())
            .field(
                "objects",
                &self.objects.iter().map(|o| &o.name).collect::<Vec<_>>(),
            )
            .field("held", &self.held.as_ref().map(|h| &h.name))
            .field("allowed", &self.allowed)
            .finish()
    }
}

fn cuboid(half: &Vector3<f64>) -> SharedShape {
    SharedShape::cuboid(half.x as f32, half.y as f32, half.z as f32)
}

/// Euclidean gap between two boxes: a lower bound on the distance of what they hold.
fn aabb_gap(a: &Aabb, b: &Aabb) -> f32 {
    let gap = (a.mins - b.maxs)
        .max(b.mins - a.maxs)
        .max(parry3d::math::Vec3::ZERO);
    gap.length()
}

impl CollisionChecker {
    pub fn new(body: ArmBody) -> Self {
        let mut c = Self {
            body,
            objects: Vec::new(),
            held: None,
            allowed: Vec::new(),
            skip: Vec::new(),
            reach: [0.0; ARM_DOF],
            scratch: RefCell::default(),
        };
        c.rebuild();
        c
    }

    pub fn body(&self) -> &ArmBody {
        &self.body
    }

    /// Replaces the objects; allowed contacts naming objects no longer there lapse.
    pub fn set_objects(&mut self, objects: &[CollisionObject]) {
        self.objects = objects
            .iter()
            .map(|o| {
                let pose = to_pose(&o.pose);
                let shape = cuboid(&o.half_extents);
                let aabb = shape.compute_aabb(&pose);
                Object {
                    name: o.name.clone(),
                    pose,
                    shape,
                    aabb,
                }
            })
            .collect();
        self.allowed
            .retain(|a| objects.iter().any(|o| o.name == a.object));
        self.rebuild();
    }

    pub fn object_names(&self) -> Vec<&str> {
        let mut names: Vec<&str> = Vec::new();
        for o in &self.objects {
            if !names.contains(&o.name.as_str()) {
                names.push(&o.name);
            }
        }
        names
    }

    /// The object the gripper holds (None: nothing). An object of the same name among the
    /// cell's objects is then not checked: it is the held one, where it was picked.
    pub fn set_held(&mut self, held: Option<&AttachedObject>) {
        self.held = held.map(|h| Held {
            name: h.name.clone(),
            tcp_to_object: h.tcp_to_object,
            shape: cuboid(&h.half_extents),
            reach: self.body.attached_reach(&h.tcp_to_object, &h.half_extents),
        });
        self.rebuild();
    }

    pub fn held(&self) -> Option<&str> {
        self.held.as_ref().map(|h| h.name.as_str())
    }

    /// Lets `link` (a link or the held object's name; None: all of them) touch `object`.
    pub fn allow_contact(&mut self, link: Option<&str>, object: &str) -> Result<(), UnknownName> {
        if let Some(link) = link {
            if !self.body.link_names().contains(&link) && self.held() != Some(link) {
                return Err(UnknownName {
                    what: "link",
                    name: link.to_owned(),
                });
            }
        }
        if !self.objects.iter().any(|o| o.name == object) {
            return Err(UnknownName {
                what: "object",
                name: object.to_owned(),
            });
        }
        let allowed = Allowed {
            link: link.map(str::to_owned),
            object: object.to_owned(),
        };
        if !self.allowed.contains(&allowed) {
            self.allowed.push(allowed);
            self.rebuild();
        }
        Ok(())
    }

    /// Withdraws the one allowed contact of `link` (None: the every-link entry) on `object`.
    pub fn forbid_contact(&mut self, link: Option<&str>, object: &str) {
        self.allowed
            .retain(|a| !(a.link.as_deref() == link && a.object == object));
        self.rebuild();
    }

    /// Withdraws every allowed contact of `link` (a link or a held object's name).
    pub fn forbid_contacts_of(&mut self, link: &str) {
        self.allowed.retain(|a| a.link.as_deref() != Some(link));
        self.rebuild();
    }

    /// The distance between `link` (a link or the held object) and `object`, every pair
    /// of their shapes measured, whether or not the contact is allowed (None: no such pair).
    pub fn distance_between(
        &self,
        q: &JointVector,
        finger: f64,
        link: &str,
        object: &str,
    ) -> Option<f64> {
        let mut best: Option<f64> = None;
        for (pose, _, shape) in self
            .posed_shapes(q, finger)
            .iter()
            .filter(|(_, name, _)| *name == link)
        {
            for o in self.objects.iter().filter(|o| o.name == object) {
                let d = parry3d::query::distance(pose, &***shape, &o.pose, &*o.shape)
                    .map_or(0.0, |d| f64::from(d.distance));
                best = Some(best.map_or(d, |b| b.min(d)));
            }
        }
        best
    }

    /// Every part and the held object at `q`: pose, link (or held object) name, shape; in
    /// the order of the skip matrix. For the queries that measure pairs one by one.
    fn posed_shapes(&self, q: &JointVector, finger: f64) -> Vec<(Pose, &str, &SharedShape)> {
        let mut poses = Vec::new();
        let tcp = self.body.pose_parts(q, finger, &mut poses);
        let mut posed: Vec<(Pose, &str, &SharedShape)> = poses
            .into_iter()
            .zip(self.body.parts())
            .map(|(pose, p)| (pose, p.link.as_str(), &p.shape))
            .collect();
        if let Some(held) = &self.held {
            posed.push((
                to_pose(&(tcp * held.tcp_to_object)),
                held.name.as_str(),
                &held.shape,
            ));
        }
        posed
    }

    /// Withdraws every allowed contact on `object` (every one when None).
    pub fn forbid_contacts(&mut self, object: Option<&str>) {
        self.allowed
            .retain(|a| object.is_some_and(|o| o != a.object));
        self.rebuild();
    }

    fn rebuild(&mut self) {
        let parts = self.body.parts();
        let held_name = self.held.as_ref().map(|h| h.name.as_str());
        let skipped = |link: Option<&str>, object: &str| {
            held_name == Some(object)
                || self
                    .allowed
                    .iter()
                    .any(|a| a.object == object && (a.link.is_none() || a.link.as_deref() == link))
        };
        let mut skip: Vec<Vec<bool>> = parts
            .iter()
            .map(|p| {
                self.objects
                    .iter()
                    .map(|o| skipped(Some(&p.link), &o.name))
                    .collect()
            })
            .collect();
        if self.held.is_some() {
            skip.push(
                self.objects
                    .iter()
                    .map(|o| skipped(held_name, &o.name))
                    .collect(),
            );
        }
        self.skip = skip;
        let mut reach = [0.0; ARM_DOF];
        for r in parts
            .iter()
            .map(|p| p.reach)
            .chain(self.held.as_ref().map(|h| h.reach))
        {
            for j in 0..ARM_DOF {
                reach[j] = f64::max(reach[j], r[j]);
            }
        }
        self.reach = reach;
    }

    /// The smallest clearance over every checked pair at `q` with the leading finger joint
    /// at `finger` (m); None when nothing is checked.
    pub fn clearance(&self, q: &JointVector, finger: f64) -> Option<Clearance> {
        self.closest(q, finger, None, f32::INFINITY)
            .map(|c| self.name(&c))
    }

    /// The checked pair with the least excess over its margin at `q` (its `distance` minus
    /// its `margin`); None when nothing is checked.
    pub fn clearance_over_margins(
        &self,
        q: &JointVector,
        finger: f64,
        margins: &ClearanceMargins,
    ) -> Option<Clearance> {
        self.closest(q, finger, Some(margins), f32::INFINITY)
            .map(|c| self.name(&c))
    }

    /// The same as [`Self::clearance`], measuring every checked pair with parry, without
    /// the bounding-box pruning: the reference the benchmark compares with.
    pub fn clearance_every_pair(&self, q: &JointVector, finger: f64) -> Option<Clearance> {
        let posed = self.posed_shapes(q, finger);
        let mut best: Option<(f32, usize, usize)> = None;
        for (k, (pose, _, shape)) in posed.iter().enumerate() {
            for (o, object) in self.objects.iter().enumerate() {
                if self.skip[k][o] {
                    continue;
                }
                let d = parry3d::query::distance(pose, &***shape, &object.pose, &*object.shape)
                    .map_or(0.0, |d| d.distance);
                if best.is_none_or(|b| d < b.0) {
                    best = Some((d, k, o));
                }
            }
        }
        best.map(|(distance, part, object)| {
            self.name(&Closest {
                distance,
                excess: distance,
                margin: 0.0,
                part,
                object,
            })
        })
    }

    fn name(&self, c: &Closest) -> Clearance {
        let link = match self.body.parts().get(c.part) {
            Some(p) => p.link.clone(),
            None => self.held.as_ref().expect("the held part").name.clone(),
        };
        Clearance {
            distance: f64::from(c.distance),
            link,
            object: self.objects[c.object].name.clone(),
            margin: c.margin,
        }
    }

    /// Part `k`'s shape, the held object's after the parts.
    fn shape_of(&self, k: usize) -> &SharedShape {
        self.body
            .parts()
            .get(k)
            .map(|p| &p.shape)
            .or(self.held.as_ref().map(|h| &h.shape))
            .expect("a part or the held object")
    }

    /// Poses every part and the held object at `q` into `poses` and their bounding boxes
    /// into `aabbs`, in the order of the skip matrix.
    fn pose_with_bounds(
        &self,
        q: &JointVector,
        finger: f64,
        poses: &mut Vec<Pose>,
        aabbs: &mut Vec<Aabb>,
    ) {
        let tcp = self.body.pose_parts(q, finger, poses);
        if let Some(held) = &self.held {
            poses.push(to_pose(&(tcp * held.tcp_to_object)));
        }
        aabbs.clear();
        aabbs.extend(
            poses
                .iter()
                .enumerate()
                .map(|(k, pose)| self.shape_of(k).compute_aabb(pose)),
        );
    }

    /// The checked pair with the least excess clearance (distance minus the pair's
    /// margin), looking no further than `horizon` (m of excess): a pair whose bounding
    /// boxes say it cannot be nearer is not measured, and if none can, None.
    fn closest(
        &self,
        q: &JointVector,
        finger: f64,
        margins: Option<&ClearanceMargins>,
        horizon: f32,
    ) -> Option<Closest> {
        let mut scratch = self.scratch.borrow_mut();
        let Scratch {
            poses,
            aabbs,
            pairs,
        } = &mut *scratch;
        self.pose_with_bounds(q, finger, poses, aabbs);
        let parts = self.body.parts();
        let shape_of = |k: usize| self.shape_of(k);
        // The tool is what rides on the flange: the flange itself, the gripper, the fingers
        // and what they hold.
        let margin_of = |k: usize| -> f64 {
            margins.map_or(0.0, |m| {
                let tool = parts.get(k).is_none_or(|p| p.anchor == ARM_DOF);
                if tool {
                    m.tool
                } else {
                    m.arm
                }
            })
        };
        pairs.clear();
        for (k, aabb) in aabbs.iter().enumerate() {
            let margin = margin_of(k) as f32;
            for (o, object) in self.objects.iter().enumerate() {
                if self.skip[k][o] {
                    continue;
                }
                let bound = aabb_gap(aabb, &object.aabb) - margin;
                if bound < horizon {
                    pairs.push((bound, k as u16, o as u16));
                }
            }
        }
        pairs.sort_unstable_by(|a, b| a.0.total_cmp(&b.0));
        let mut best: Option<Closest> = None;
        for &(bound, k, o) in pairs.iter() {
            let limit = best.map_or(horizon, |b| b.excess);
            if bound >= limit {
                break;
            }
            let (k, o) = (usize::from(k), usize::from(o));
            let object = &self.objects[o];
            // Every shape here is convex and primitive: parry supports each pair.
            let distance =
                parry3d::query::distance(&poses[k], &**shape_of(k), &object.pose, &*object.shape)
                    .map_or(0.0, |d| d.distance);
            let margin = margin_of(k);
            let excess = distance - margin as f32;
            if excess < limit {
                best = Some(Closest {
                    distance,
                    excess,
                    margin,
                    part: k,
                    object: o,
                });
            }
        }
        best
    }

    /// For each group of anchors, the nearest checked object to the parts riding on them
    /// and the closest points, looking no further than `horizon` (m): None where nothing
    /// is that near. A part rides on anchor `i` (0 the base, `i` the child frame of arm
    /// joint `i − 1`); the held object rides on [`ARM_DOF`], with the tool. What a policy
    /// sees of the obstacles around each stretch of the arm.
    pub fn nearest_points_by_anchor<const N: usize>(
        &self,
        q: &JointVector,
        finger: f64,
        groups: &[RangeInclusive<usize>; N],
        horizon: f64,
    ) -> [Option<NearestPoints>; N] {
        let mut scratch = self.scratch.borrow_mut();
        let Scratch {
            poses,
            aabbs,
            pairs,
        } = &mut *scratch;
        self.pose_with_bounds(q, finger, poses, aabbs);
        let parts = self.body.parts();
        let shape_of = |k: usize| self.shape_of(k);
        let anchor_of = |k: usize| parts.get(k).map_or(ARM_DOF, |p| p.anchor);
        let horizon = horizon as f32;
        std::array::from_fn(|g| {
            pairs.clear();
            for (k, aabb) in aabbs.iter().enumerate() {
                if !groups[g].contains(&anchor_of(k)) {
                    continue;
                }
                for (o, object) in self.objects.iter().enumerate() {
                    let bound = aabb_gap(aabb, &object.aabb);
                    if !self.skip[k][o] && bound < horizon {
                        pairs.push((bound, k as u16, o as u16));
                    }
                }
            }
            pairs.sort_unstable_by(|a, b| a.0.total_cmp(&b.0));
            let mut best: Option<NearestPoints> = None;
            for &(bound, k, o) in pairs.iter() {
                let limit = best.map_or(horizon, |b| b.distance as f32);
                if bound >= limit {
                    break;
                }
                let (k, o) = (usize::from(k), usize::from(o));
                let object = &self.objects[o];
                let point = |v: parry3d::math::Vec3| {
                    Point3::new(f64::from(v.x), f64::from(v.y), f64::from(v.z))
                };
                // Every shape here is convex and primitive: parry supports each pair.
                match parry3d::query::closest_points(
                    &poses[k],
                    &**shape_of(k),
                    &object.pose,
                    &*object.shape,
                    limit,
                ) {
                    Ok(ClosestPoints::WithinMargin(a, b)) => {
                        let (on_body, on_object) = (point(a), point(b));
                        let distance = (on_object - on_body).norm();
                        if distance < f64::from(limit) {
                            best = Some(NearestPoints {
                                distance,
                                on_body,
                                on_object,
                            });
                        }
                    }
                    Ok(ClosestPoints::Intersecting) | Err(_) => {
                        let origin = point(poses[k].translation);
                        return Some(NearestPoints {
                            distance: 0.0,
                            on_body: origin,
                            on_object: origin,
                        });
                    }
                    Ok(ClosestPoints::Disjoint) => {}
                }
            }
            best
        })
    }

    /// Checks the straight joint-space segment `from` → `to` (the finger held at
    /// `finger`): Ok when every configuration on it keeps every checked pair at least its
    /// margin apart, with the closest approach (least excess over the margin); otherwise
    /// the first configuration found within a margin.
    ///
    /// Conservative advancement: at an excess `e` no point of the body moves more than
    /// `Σ_j |Δq_j| reach_j` per unit of the segment, so the next `e` of displacement is
    /// certified without looking. A segment that grazes a margin within `GRAZE` is
    /// reported as a contact rather than stepped through in ever smaller steps.
    pub fn check_motion(
        &self,
        from: &JointVector,
        to: &JointVector,
        finger: f64,
        margins: &ClearanceMargins,
    ) -> Result<MotionClearance, MotionContact> {
        const GRAZE: f32 = 1e-4;
        // Past this many queries the segment is refused: it would be crawling along the
        // margin, which a plan should not do anyway.
        const MAX_QUERIES: usize = 20_000;
        let dq: JointVector = std::array::from_fn(|j| to[j] - from[j]);
        let sweep: f64 = (0..ARM_DOF).map(|j| dq[j].abs() * self.reach[j]).sum();
        let at = |s: f64| -> JointVector { std::array::from_fn(|j| from[j] + s * dq[j]) };
        // Pairs with more excess than this cannot lose it all on the segment; they are
        // never measured.
        let horizon = (sweep + 0.05) as f32;
        let mut s = 0.0f64;
        let mut closest: Option<Closest> = None;
        let mut queries = 0;
        loop {
            let q = at(s);
            queries += 1;
            let Some(c) = self.closest(&q, finger, Some(margins), horizon) else {
                // Nothing within the horizon anywhere on the segment.
                return Ok(MotionClearance {
                    closest: closest.map(|c| self.name(&c)),
                    queries,
                });
            };
            if closest.is_none_or(|b| c.excess < b.excess) {
                closest = Some(c);
            }
            if c.excess < GRAZE || queries >= MAX_QUERIES {
                return Err(MotionContact {
                    at: s,
                    q,
                    clearance: self.name(&c),
                });
            }
            if s >= 1.0 || sweep == 0.0 {
                return Ok(MotionClearance {
                    closest: closest.map(|c| self.name(&c)),
                    queries,
                });
            }
            s = (s + f64::from(c.excess) / sweep).min(1.0);
        }
    }
}

/// The clearance a motion must keep (m): `arm` for the links up to the wrist, `tool` for
/// what rides on the flange (the flange, the gripper, the fingers, the held object), which
/// has to work close to blocks, bin walls and the table.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ClearanceMargins {
    pub arm: f64,
    pub tool: f64,
}

impl ClearanceMargins {
    pub fn uniform(margin: f64) -> Self {
        Self {
            arm: margin,
            tool: margin,
        }
    }
}

#[derive(Clone, Copy, Debug)]
struct Closest {
    distance: f32,
    excess: f32,
    margin: f64,
    part: usize,
    object: usize,
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::test_support::{project_urdf, TOOL_DOWN as HOME};
    use crate::RobotModel;
    use nalgebra::Translation3;

    fn checker() -> CollisionChecker {
        let model = RobotModel::from_urdf_file(project_urdf()).unwrap();
        CollisionChecker::new(ArmBody::new(&model).unwrap())
    }

    fn slab(name: &str, centre: [f64; 3], half: [f64; 3]) -> CollisionObject {
        CollisionObject {
            name: name.into(),
            pose: Isometry3::from_parts(
                Translation3::new(centre[0], centre[1], centre[2]),
                nalgebra::UnitQuaternion::identity(),
            ),
            half_extents: Vector3::from(half),
        }
    }

    #[test]
    fn the_clearance_names_the_closest_link_and_object() {
        let mut c = checker();
        let tcp = c.body().kinematics().tcp_position(&HOME);
        // A plate 5 cm below the TCP: the finger tips (1 cm beyond the TCP) are closest.
        c.set_objects(&[
            slab(
                "plate",
                [tcp.x, tcp.y, tcp.z - 0.05 - 0.005],
                [0.1, 0.1, 0.005],
            ),
            slab("far_wall", [tcp.x + 2.0, tcp.y, tcp.z], [0.01, 0.5, 0.5]),
        ]);
        let near = c.clearance(&HOME, 0.04).unwrap();
        assert_eq!(near.object, "plate");
        assert!(near.link.starts_with("gripper_finger"), "{near:?}");
        assert!((near.distance - 0.04).abs() < 1e-3, "{near:?}");
    }

    #[test]
    fn the_nearest_points_of_each_stretch_of_the_arm_lie_on_the_shapes_and_agree_with_the_clearance(
    ) {
        let mut c = checker();
        let tcp = c.body().kinematics().tcp_position(&HOME);
        let top = tcp.z - 0.05;
        c.set_objects(&[
            slab("plate", [tcp.x, tcp.y, top - 0.005], [0.1, 0.1, 0.005]),
            slab("pillar", [tcp.x, tcp.y - 0.3, 0.2], [0.02, 0.02, 0.2]),
        ]);
        let groups = [1..=3, 4..=5, ARM_DOF..=ARM_DOF, 0..=ARM_DOF];
        let [arm, wrist, tool, all] = c.nearest_points_by_anchor(&HOME, 0.04, &groups, 1.0);
        let clearance = c.clearance(&HOME, 0.04).unwrap();
        let all = all.unwrap();
        assert!(
            (all.distance - clearance.distance).abs() < 1e-4,
            "{all:?} {clearance:?}"
        );
        // The tool's nearest object is the plate under it, 4 cm below the fingertips.
        let tool = tool.unwrap();
        assert!((tool.distance - 0.04).abs() < 1e-3, "{tool:?}");
        assert!((tool.on_object.z - top).abs() < 1e-4, "{tool:?}");
        assert!((tool.on_body.z - (top + 0.04)).abs() < 1e-3, "{tool:?}");
        for p in [arm, wrist].into_iter().flatten() {
            assert!(((p.on_object - p.on_body).norm() - p.distance).abs() < 1e-9);
            assert!(p.distance >= tool.distance - 1e-4, "{p:?}");
        }
        // Nothing within the horizon: None.
        let far = c.nearest_points_by_anchor(&HOME, 0.04, &groups, 0.01);
        assert_eq!(far, [None; 4]);
        // Touching: distance 0.
        c.set_objects(&[slab("plate", [tcp.x, tcp.y, tcp.z], [0.1, 0.1, 0.005])]);
        let [.., touching] = c.nearest_points_by_anchor(&HOME, 0.04, &groups, 1.0);
        assert_eq!(touching.unwrap().distance, 0.0);
    }

    #[test]
    fn the_pruned_clearance_equals_the_distance_over_every_pair() {
        let mut c = checker();
        let objects = [
            slab("a", [0.4, 0.1, 0.1], [0.02, 0.02, 0.1]),
            slab("b", [0.3, -0.3, 0.05], [0.05, 0.05, 0.05]),
            slab("c", [0.0, 0.0, -0.03], [0.6, 0.6, 0.025]),
        ];
        c.set_objects(&objects);
        let mut poses = Vec::new();
        for i in 0..50 {
            let t = f64::from(i) / 50.0;
            let q: JointVector =
                std::array::from_fn(|j| HOME[j] + (t - 0.5) * (j as f64 * 0.3 - 0.7));
            let pruned = c.clearance(&q, 0.02).unwrap().distance;
            c.body().pose_parts(&q, 0.02, &mut poses);
            let mut brute = f32::INFINITY;
            for (k, part) in c.body().parts().iter().enumerate() {
                for o in &c.objects {
                    let d = parry3d::query::distance(&poses[k], &*part.shape, &o.pose, &*o.shape)
                        .unwrap()
                        .distance;
                    brute = brute.min(d);
                }
            }
            assert!(
                (pruned - f64::from(brute)).abs() < 1e-6,
                "{pruned} vs {brute}"
            );
        }
    }

    #[test]
    fn a_swept_motion_through_a_thin_wall_is_caught_though_both_ends_are_clear() {
        // Joint 1 swings the arm a quarter turn; a 2 mm wall stands in the way. Both ends
        // are clear of it; a check of the ends alone, or of coarse steps, would pass.
        let mut c = checker();
        let from = HOME;
        let mut to = HOME;
        to[0] += std::f64::consts::FRAC_PI_2;
        let mid: JointVector = std::array::from_fn(|j| (from[j] + to[j]) / 2.0);
        let tcp = c.body().kinematics().tcp_position(&mid);
        let radial = Vector3::new(tcp.x, tcp.y, 0.0).normalize();
        let tangent = Vector3::z().cross(&radial);
        let wall_centre = Vector3::new(tcp.x, tcp.y, tcp.z);
        c.set_objects(&[CollisionObject {
            name: "thin_wall".into(),
            // Thin along the direction the tool sweeps.
            pose: Isometry3::from_parts(
                Translation3::from(wall_centre),
                nalgebra::UnitQuaternion::rotation_between(&Vector3::x(), &tangent).unwrap(),
            ),
            half_extents: Vector3::new(0.001, 0.05, 0.05),
        }]);
        assert!(c.clearance(&from, 0.04).unwrap().distance > 0.05);
        assert!(c.clearance(&to, 0.04).unwrap().distance > 0.05);
        let contact = c
            .check_motion(&from, &to, 0.04, &ClearanceMargins::uniform(0.0))
            .unwrap_err();
        assert_eq!(contact.clearance.object, "thin_wall");
        assert!((0.3..0.7).contains(&contact.at), "{contact:?}");
        // Without the wall the same motion is clear.
        c.set_objects(&[]);
        assert!(c
            .check_motion(&from, &to, 0.04, &ClearanceMargins::uniform(0.0))
            .is_ok());
    }

    #[test]
    fn a_motion_that_keeps_its_distance_passes_and_one_that_does_not_meets_the_margin() {
        let mut c = checker();
        let tcp = c.body().kinematics().tcp_position(&HOME);
        c.set_objects(&[slab(
            "plate",
            [tcp.x, tcp.y, tcp.z - 0.1],
            [0.3, 0.3, 0.005],
        )]);
        let mut down = HOME;
        // Joint 2 lowers the tool towards the plate.
        down[1] -= 0.2;
        let lowest = c.clearance(&down, 0.04).unwrap().distance;
        let start = c.clearance(&HOME, 0.04).unwrap().distance;
        assert!(
            lowest < start,
            "joint 2 must lower the tool: {start} → {lowest}"
        );
        let ok = c
            .check_motion(
                &HOME,
                &down,
                0.04,
                &ClearanceMargins::uniform(lowest - 0.005),
            )
            .unwrap();
        assert!(ok.closest.unwrap().distance >= lowest - 0.005);
        let refused = c
            .check_motion(
                &HOME,
                &down,
                0.04,
                &ClearanceMargins::uniform(lowest + 0.005),
            )
            .unwrap_err();
        assert_eq!(refused.clearance.object, "plate");
        assert!(refused.clearance.distance < lowest + 0.005 + 1e-3);
    }

    #[test]
    fn an_allowed_contact_is_skipped_and_the_held_object_moves_with_the_tool() {
        let mut c = checker();
        let tcp = c.body().kinematics().tcp_pose(&HOME);
        let t = tcp.translation.vector;
        // A 4 cm block centred on the TCP: the open fingers' pads (41 mm off the centre
        // plane) clear it by 21 mm, fingers closed to 15 mm squeeze it.
        c.set_objects(&[CollisionObject {
            name: "block".into(),
            pose: tcp,
            half_extents: Vector3::new(0.02, 0.02, 0.02),
        }]);
        let open = c.clearance(&HOME, 0.04).unwrap();
        assert!((open.distance - 0.021).abs() < 1e-4, "{open:?}");
        assert_eq!(c.clearance(&HOME, 0.015).unwrap().distance, 0.0);
        c.allow_contact(Some("gripper_finger_left"), "block")
            .unwrap();
        c.allow_contact(Some("gripper_finger_right"), "block")
            .unwrap();
        let rest = c.clearance(&HOME, 0.015).unwrap();
        assert_eq!(rest.link, "gripper_base", "{rest:?}");
        assert!((rest.distance - 0.045).abs() < 1e-4, "{rest:?}");
        assert_eq!(
            c.allow_contact(Some("link9"), "block"),
            Err(UnknownName {
                what: "link",
                name: "link9".into()
            })
        );
        // Held: the block is no longer an obstacle, and it is carried.
        c.forbid_contacts(None);
        // A small plate 5 cm below the TCP: the finger tips clear it by 4 cm, the held
        // block (2 cm below the TCP) by 3 cm.
        c.set_objects(&[slab("plate", [t.x, t.y, t.z - 0.06], [0.05, 0.05, 0.01])]);
        let free = c.clearance(&HOME, 0.02).unwrap();
        c.set_held(Some(&AttachedObject {
            name: "block".into(),
            tcp_to_object: Isometry3::translation(0.0, 0.0, 0.0),
            half_extents: Vector3::new(0.02, 0.02, 0.02),
        }));
        let held = c.clearance(&HOME, 0.02).unwrap();
        assert_eq!(held.link, "block");
        assert!((free.distance - 0.04).abs() < 1e-3, "{free:?}");
        assert!((held.distance - 0.03).abs() < 1e-3, "{held:?}");
    }
}
