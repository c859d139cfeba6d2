//! The collision guard on the command path, in rapier: long random and adversarial command
//! streams (driving the arm at full speed towards whatever is nearest) in a scene with
//! pillars and bins never put an arm link in contact with the table, a bin or a pillar —
//! and without the guard the adversarial stream does.

mod common;

use arm_cell::{ObjectKind, Scene, SceneObject, HOME};
use arm_model::collision::{Clearance, CollisionChecker};
use arm_model::{JointVector, ARM_DOF};
use sim_node::{PhysicsConfig, SimExecutor, SimNodeParams};

/// The two-blocks-and-pillar scene with two more pillars where the forearm sweeps.
fn scene() -> Scene {
    let mut scene = common::scene("two_blocks_obstacle.yaml");
    for (i, (x, y)) in [(0.27, 0.22), (0.30, -0.21)].into_iter().enumerate() {
        scene.objects.push(SceneObject::new(
            format!("pillar_{}", i + 2),
            ObjectKind::Obstacle,
            "grey",
            [x, y, 0.09],
            [0.05, 0.05, 0.18],
        ));
    }
    scene.validate("test").unwrap();
    scene
}

fn executor(guarded: bool) -> SimExecutor {
    let scene = scene();
    let config = PhysicsConfig {
        initial_q: HOME,
        ..PhysicsConfig::default()
    };
    let world = common::world_with(&scene, config.clone());
    let model = common::model();
    let names = std::array::from_fn(|i| model.arm_joint(i).name.clone());
    let exec = SimExecutor::new(world, names, 0.5);
    if !guarded {
        return exec;
    }
    let assets = arm_cell::AssetRoot::locate().unwrap();
    let urdf = assets.urdf();
    let params = SimNodeParams::defaults(&assets, &urdf, &model);
    let guard = params
        .collision_guard(&model, &scene, config.dt)
        .unwrap()
        .expect("on by default");
    exec.with_guard(guard)
}

fn names(exec: &SimExecutor) -> Vec<String> {
    exec.joint_names().to_vec()
}

/// The leading finger's position as the model takes it: the wider of the two (rapier's
/// fingers are position servos and give a little under the arm's accelerations).
fn finger(exec: &SimExecutor) -> f64 {
    exec.world()
        .finger_positions()
        .into_iter()
        .fold(0.0, f64::max)
}

/// Runs `seconds` of commands from `command` (called at 60 Hz with the executor), and
/// returns the first contact seen at any physics step: a contact rapier reports (within
/// 2 mm), or a link the collision model, posed at the physics state, finds touching. The
/// second is needed because rapier's speculative contacts push a compliant finger away
/// before its reported contact distance comes under 2 mm.
fn drive(
    exec: &mut SimExecutor,
    oracle: &CollisionChecker,
    seconds: f64,
    mut command: impl FnMut(&SimExecutor, usize) -> JointVector,
) -> Option<String> {
    let dt = exec.world().physics_dt();
    let per_command = ((1.0 / 60.0) / dt).round() as usize;
    let commands = (seconds * 60.0) as usize;
    for n in 0..commands {
        let v = command(exec, n);
        let names = names(exec);
        exec.on_joint_velocity(&names, &v).unwrap();
        for _ in 0..per_command {
            exec.step();
            if exec.world().arm_in_collision() {
                let c = &exec.world().arm_collisions()[0];
                return Some(format!("{c:?} at {:.2} s", exec.time()));
            }
            if let Some(c) = model_contact(exec, oracle) {
                return Some(format!("model: {c:?} at {:.2} s", exec.time()));
            }
        }
    }
    None
}

/// A contact the collision model finds at the physics state. The model moves both fingers
/// together; rapier's are servos that give independently, so each pad is judged at its own
/// finger's position.
fn model_contact(exec: &SimExecutor, oracle: &CollisionChecker) -> Option<Clearance> {
    let q = exec.world().joint_positions();
    let fingers = exec.world().finger_positions();
    let pads = ["gripper_finger_left", "gripper_finger_right"];
    fingers.iter().zip(pads).find_map(|(&f, own)| {
        oracle
            .clearance(&q, f)
            .filter(|c| c.distance < 5e-4 && (c.link == own || !pads.contains(&c.link.as_str())))
    })
}

/// Full speed down the gradient of the clearance: towards whatever is nearest.
fn towards_nearest(exec: &SimExecutor, checker: &CollisionChecker) -> JointVector {
    let q = exec.world().joint_positions();
    let f = finger(exec);
    let d0 = checker.clearance(&q, f).map_or(1.0, |c| c.distance);
    let mut grad = [0.0; ARM_DOF];
    for j in 0..ARM_DOF {
        let mut p = q;
        p[j] += 1e-3;
        grad[j] = (checker.clearance(&p, f).map_or(1.0, |c| c.distance) - d0) / 1e-3;
    }
    let norm = grad.iter().fold(0.0f64, |m, g| m.max(g.abs()));
    if norm < 1e-9 {
        return [0.0; ARM_DOF];
    }
    grad.map(|g| -g / norm)
}

#[test]
fn random_command_streams_never_bring_a_link_into_contact() {
    for seed in [7, 8, 9] {
        let mut exec = executor(true);
        let oracle = exec.guard().unwrap().checker().clone();
        let mut rng = common::Rng(seed);
        let mut v = [0.0; ARM_DOF];
        let contact = drive(&mut exec, &oracle, 40.0, |_, _| {
            // A random walk over the whole velocity range, re-aimed every command.
            for x in &mut v {
                *x = (*x + (rng.unit() - 0.5) * 0.6).clamp(-1.0, 1.0);
            }
            v
        });
        assert_eq!(contact, None, "seed {seed}");
        println!(
            "seed {seed}: guard interventions {}",
            exec.guard_interventions
        );
        assert!(
            exec.guard_interventions > 0,
            "seed {seed}: the stream never met the guard"
        );
    }
}

#[test]
fn adversarial_streams_stop_at_the_margin_and_unguarded_they_crash() {
    // The guard's own model as the adversary's compass; link1 stands on the base at a
    // fixed 94 mm over the table, so the nearest pair that can change is another one.
    let oracle = executor(true).guard().unwrap().checker().clone();
    let mut checker = oracle.clone();
    checker.allow_contact(Some("link1"), "table").unwrap();
    let mut exec = executor(true);
    {
        let q = exec.world().joint_positions();
        eprintln!(
            "DEBUG start {:?} fingers {:?}",
            oracle.clearance(&q, finger(&exec)),
            exec.world().finger_positions()
        );
        let g = exec.guard().unwrap();
        let v = towards_nearest(&exec, &checker);
        eprintln!(
            "DEBUG v {v:?} filter {:?}",
            g.filter(&q, &exec.world().joint_velocities(), finger(&exec), &v)
        );
    }
    // Towards the nearest solid, then every joint at full speed each way, twice over.
    let mut contact = drive(&mut exec, &oracle, 15.0, |e, _| {
        towards_nearest(e, &checker)
    });
    for round in 0..2 {
        for j in 0..ARM_DOF {
            for sign in [1.0, -1.0] {
                if contact.is_none() {
                    contact = drive(&mut exec, &oracle, 1.5, |e, n| {
                        let mut v = [0.0; ARM_DOF];
                        v[j] = sign;
                        // Every half second a lunge at the nearest object.
                        if (n / 30) % 2 == round {
                            v = towards_nearest(e, &checker);
                        }
                        v
                    });
                }
            }
        }
    }
    assert_eq!(contact, None);
    println!("guard interventions: {}", exec.guard_interventions);
    assert!(
        exec.guard_interventions > 0,
        "the stream never met the guard"
    );

    let mut unguarded = executor(false);
    let crash = drive(&mut unguarded, &oracle, 15.0, |e, _| {
        towards_nearest(e, &checker)
    });
    println!("unguarded: {crash:?}");
    assert!(
        crash.is_some(),
        "without the guard the same stream must hit something"
    );
}
