//! Building the rapier world: the arm from the URDF, the objects from the scene.

use std::path::Path;
use std::sync::Arc;

use rapier3d::prelude::*;
use rapier3d_urdf::{UrdfLoaderOptions, UrdfMultibodyOptions, UrdfRobot};

use super::convert::pose_from_isometry;
use super::{
    ArmLayout, PhysicsConfig, PhysicsError, PhysicsSnapshot, RapierState, SimWorld, WorldObject,
};
use arm_cell::{ObjectKind, Scene, SceneObject};
use arm_model::{RobotModel, ARM_DOF};

/// Collision groups: the arm touches the environment and free blocks; a held block touches
/// everything but the arm, so the fingers do not fight the weld.
pub(super) const ARM: Group = Group::GROUP_1;
pub(super) const ENVIRONMENT: Group = Group::GROUP_2;
pub(super) const BLOCK: Group = Group::GROUP_3;
pub(super) const HELD_BLOCK: Group = Group::GROUP_4;

pub(super) fn groups(membership: Group) -> InteractionGroups {
    let filter = match membership {
        m if m == ARM => ENVIRONMENT | BLOCK,
        m if m == ENVIRONMENT => ARM | BLOCK | HELD_BLOCK,
        m if m == HELD_BLOCK => ENVIRONMENT | BLOCK,
        _ => ARM | ENVIRONMENT | BLOCK | HELD_BLOCK,
    };
    InteractionGroups::new(membership, filter, InteractionTestMode::And)
}

/// Collider user data: scene object `i` is tagged `i + 1`; arm colliders carry this bit.
const ARM_TAG: u128 = 1 << 64;

pub(super) fn object_index(collider: &Collider) -> Option<usize> {
    match collider.user_data {
        0 => None,
        d if d & ARM_TAG != 0 => None,
        d => Some(d as usize - 1),
    }
}

/// Finger position servo (acceleration-based motor): ω ≈ 20 rad/s, critically damped,
/// so a close or open settles in about a quarter of a second.
pub(super) const FINGER_STIFFNESS: Real = 400.0;
pub(super) const FINGER_DAMPING: Real = 40.0;

pub(super) fn build_world(
    urdf_xml: &str,
    source_name: &str,
    model: &RobotModel,
    scene: &Scene,
    config: PhysicsConfig,
) -> Result<SimWorld, PhysicsError> {
    let options = UrdfLoaderOptions {
        make_roots_fixed: true,
        // Adjacent links overlap at the joints by design.
        enable_joint_collisions: false,
        // Gravity compensated like the real controller; never asleep so motors always act.
        rigid_body_blueprint: RigidBodyBuilder::dynamic()
            .gravity_scale(0.0)
            .can_sleep(false),
        collider_blueprint: ColliderBuilder::default()
            .density(0.0)
            .friction(config.friction as Real)
            .collision_groups(groups(ARM))
            .user_data(ARM_TAG),
        ..Default::default()
    };
    let (robot, urdf) =
        UrdfRobot::from_str(urdf_xml, options, Path::new(".")).map_err(|e| PhysicsError::Urdf {
            source_name: source_name.to_owned(),
            message: e.to_string(),
        })?;
    let link_names: Vec<String> = robot
        .links
        .iter()
        .map(|l| urdf.links[l.urdf_link_index].name.clone())
        .collect();
    let joint_child: Vec<(String, usize)> = robot
        .joints
        .iter()
        .map(|j| (urdf.joints[j.urdf_joint_index].name.clone(), j.link2))
        .collect();

    let mut rapier = RapierState {
        bodies: RigidBodySet::new(),
        colliders: ColliderSet::new(),
        impulse_joints: ImpulseJointSet::new(),
        multibody_joints: MultibodyJointSet::new(),
        soft_bodies: SoftBodySet::new(),
        islands: IslandManager::new(),
        broad_phase: DefaultBroadPhase::new(),
        narrow_phase: NarrowPhase::new(),
        ccd: CCDSolver::new(),
    };
    let handles = robot.insert_using_multibody_joints(
        &mut rapier.bodies,
        &mut rapier.colliders,
        &mut rapier.multibody_joints,
        // Self-collision is not modelled: the wrist housings overlap in some legal
        // configurations and the controller, not contact, keeps the real arm apart.
        UrdfMultibodyOptions::DISABLE_SELF_CONTACTS,
    );

    let missing = |joint: &str| PhysicsError::MissingJoint {
        source_name: source_name.to_owned(),
        joint: joint.to_owned(),
    };
    let body_of_joint = |name: &str| {
        joint_child
            .iter()
            .find(|(n, _)| n == name)
            .map(|(_, link)| handles.links[*link].body)
            .ok_or_else(|| missing(name))
    };
    let body_of_link = |name: &str| {
        link_names
            .iter()
            .position(|n| n == name)
            .map(|i| handles.links[i].body)
            .ok_or_else(|| PhysicsError::Urdf {
                source_name: source_name.to_owned(),
                message: format!("rapier dropped link `{name}` (a link needs an inertial, visual or collision element to keep its own body)"),
            })
    };

    let mut multibody = None;
    let mut joint_links = [0; ARM_DOF];
    for (i, joint) in model.arm_joints().enumerate() {
        let body = body_of_joint(&joint.name)?;
        let link = *rapier
            .multibody_joints
            .rigid_body_link(body)
            .ok_or_else(|| missing(&joint.name))?;
        multibody = Some(link.multibody);
        joint_links[i] = link.id;
    }
    let multibody = multibody.expect("the model has six arm joints");
    let mut finger_links = Vec::new();
    let mut finger_limits = Vec::new();
    for joint in model.gripper_joints() {
        let body = body_of_joint(&joint.name)?;
        let link = rapier
            .multibody_joints
            .rigid_body_link(body)
            .ok_or_else(|| missing(&joint.name))?;
        finger_links.push(link.id);
        finger_limits.push(joint.limits);
    }
    let flange_body = body_of_link(model.flange_link())?;
    let tcp_body = body_of_link(model.tip_link())?;

    let limits = model.arm_limits();
    let mb = rapier
        .multibody_joints
        .get_multibody_mut(multibody)
        .expect("arm multibody");
    // Settles the fixed root's degrees of freedom, which shifts every link's dof index.
    mb.forward_kinematics(&rapier.bodies, true);
    let mut joint_dofs = [0; ARM_DOF];
    for i in 0..ARM_DOF {
        let link = mb.link_mut(joint_links[i]).expect("arm link");
        joint_dofs[i] = link.assembly_id();
        let l = &limits[i];
        // The loader ignores effort limits and takes position limits from the URDF; the
        // model's (possibly overridden) ones rule.
        link.joint
            .data
            .set_motor_max_force(JointAxis::AngX, l.effort as Real)
            .set_motor_velocity(JointAxis::AngX, 0.0, config.motor_gain as Real);
        if l.lower.is_finite() && l.upper.is_finite() {
            link.joint
                .data
                .set_limits(JointAxis::AngX, [l.lower as Real, l.upper as Real]);
        }
    }
    for (&id, l) in finger_links.iter().zip(&finger_limits) {
        let link = mb.link_mut(id).expect("finger link");
        let open = (config.finger_open).clamp(l.lower, l.upper) as Real;
        link.joint
            .data
            .set_motor_max_force(JointAxis::LinX, l.effort as Real)
            .set_motor_position(JointAxis::LinX, open, FINGER_STIFFNESS, FINGER_DAMPING);
    }
    let ndofs = mb.ndofs();

    let arm_colliders = handles
        .links
        .iter()
        .zip(&link_names)
        .flat_map(|(l, name)| l.colliders.iter().map(move |c| (c.handle, name.clone())))
        .collect();

    let objects = scene
        .objects
        .iter()
        .enumerate()
        .map(|(i, spec)| insert_object(&mut rapier, i, spec, &config))
        .collect();

    let params = IntegrationParameters {
        dt: config.dt as Real,
        ..Default::default()
    };
    let placeholder = Arc::new(PhysicsSnapshot {
        rapier: rapier.clone(),
        time: 0.0,
        steps: 0,
        closed: false,
        weld: None,
    });
    let mut world = SimWorld {
        pipeline: PhysicsPipeline::new(),
        params,
        gravity: Vector::new(0.0, 0.0, -config.gravity as Real),
        rapier,
        arm: ArmLayout {
            multibody,
            joint_links,
            joint_dofs,
            finger_links,
            finger_limits,
            ndofs,
            flange_body,
            tcp_body,
            colliders: arm_colliders,
        },
        limits,
        objects,
        time: 0.0,
        steps: 0,
        closed: false,
        weld: None,
        initial: placeholder,
        displacement: Vec::with_capacity(ndofs),
        config,
    };
    // Open the fingers to their servo target so the first grasp does not start closed.
    world.set_finger_positions_now(world.config.finger_open);
    let q0 = world.config.initial_q;
    world.check_configuration(&q0)?;
    world.set_arm_configuration(&q0);
    world.initial = Arc::new(world.snapshot());
    Ok(world)
}

fn insert_object(
    rapier: &mut RapierState,
    index: usize,
    spec: &SceneObject,
    config: &PhysicsConfig,
) -> WorldObject {
    let pose = pose_from_isometry(&spec.pose());
    let h = spec.half_extents().map(|v| v as Real);
    let friction = config.friction as Real;
    let tag = index as u128 + 1;
    let collider = |half: [Real; 3], at: Vector, group: Group| {
        ColliderBuilder::cuboid(half[0], half[1], half[2])
            .translation(at)
            .friction(friction)
            .collision_groups(groups(group))
            .user_data(tag)
    };
    let (body, shapes) = match spec.kind {
        ObjectKind::Block => {
            let body = RigidBodyBuilder::dynamic().pose(pose);
            let shape = collider([h.x, h.y, h.z], Vector::ZERO, BLOCK)
                .density(config.block_density as Real);
            (body, vec![shape])
        }
        ObjectKind::Table | ObjectKind::Obstacle => (
            RigidBodyBuilder::fixed().pose(pose),
            vec![collider([h.x, h.y, h.z], Vector::ZERO, ENVIRONMENT)],
        ),
        ObjectKind::Bin => {
            let walls = spec
                .solid_boxes()
                .iter()
                .map(|b| {
                    let half = b.half_extents.map(|v| v as Real);
                    let at =
                        Vector::new(b.centre.x as Real, b.centre.y as Real, b.centre.z as Real);
                    collider([half.x, half.y, half.z], at, ENVIRONMENT)
                })
                .collect();
            (RigidBodyBuilder::fixed().pose(pose), walls)
        }
    };
    let body = rapier.bodies.insert(body);
    let colliders = shapes
        .into_iter()
        .map(|c| {
            rapier
                .colliders
                .insert_with_parent(c, body, &mut rapier.bodies)
        })
        .collect();
    WorldObject {
        spec: spec.clone(),
        body,
        colliders,
    }
}
