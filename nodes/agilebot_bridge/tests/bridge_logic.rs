//! The bridge's state machine against a scripted sidecar: handshake, the start gate,
//! streaming, the watchdogs, alarms, soft limits, link loss and the collision guard,
//! without sockets or DDS.

use agilebot_bridge::protocol::{
    Alarm, ControllerStatus, Feedback, FromSidecar, ToSidecar, PROTOCOL_NAME, PROTOCOL_VERSION,
};
use agilebot_bridge::{Bridge, BridgeConfig, GripperModel, MotionLimits, ReadinessRules, Severity};
use arm_model::{JointLimits, ARM_DOF};

const NAMES: [&str; 6] = ["joint1", "joint2", "joint3", "joint4", "joint5", "joint6"];

fn config() -> BridgeConfig {
    let j = JointLimits {
        lower: -2.0,
        upper: 2.0,
        velocity: 1.0,
        effort: 100.0,
    };
    BridgeConfig {
        joint_names: NAMES.map(String::from),
        joint_limits: [j; ARM_DOF],
        motion: MotionLimits::new(&[j; ARM_DOF], 0.1, [2.0; ARM_DOF], 0.05).unwrap(),
        command_timeout: 0.1,
        ramp_time: 0.1,
        feedback_timeout: 0.2,
        lead_segments: 3,
        exit_idle_time: 0.5,
        enter_timeout: 1.0,
        readiness: ReadinessRules::default(),
        speed_override: 0.5,
        unit_check_tolerance: 0.01,
        servo_on_at_start: true,
        gripper: GripperModel::new(0.04, 0.019, 0.1),
    }
}

fn ready() -> ControllerStatus {
    ControllerStatus {
        connected: true,
        controller_version: "7.7.0.0".into(),
        model: "GBT-C5A".into(),
        controller: "CTRL_ENGAGED".into(),
        servo: "SERVO_IDLE".into(),
        op_mode: "AUTO".into(),
        alarms: vec![],
        trajectory_active: false,
        speed_override: 0.5,
        joint_deg: None,
        tcp_mm_deg: None,
    }
}

fn hello(version: u32) -> FromSidecar {
    FromSidecar::Hello {
        protocol: PROTOCOL_NAME.into(),
        version,
        sidecar: "test".into(),
        sdk: "test".into(),
    }
}

/// A bridge and an ideal controller: feedback is the last setpoint the bridge streamed.
struct Rig {
    b: Bridge,
    t: f64,
    q: [f64; ARM_DOF],
    sent: Vec<ToSidecar>,
    feedback_on: bool,
    status: ControllerStatus,
}

impl Rig {
    fn new(q: [f64; ARM_DOF]) -> Rig {
        Self::with(Bridge::new(config()), q)
    }

    fn with(b: Bridge, q: [f64; ARM_DOF]) -> Rig {
        let mut r = Rig {
            b,
            t: 0.0,
            q,
            sent: vec![],
            feedback_on: true,
            status: ready(),
        };
        r.b.on_link_connected(0.0);
        assert!(!r.b.on_message(hello(PROTOCOL_VERSION), 0.0));
        r.step(0.05);
        r
    }

    /// Advance `dt` in 2 ms ticks, the sidecar answering as an ideal controller.
    fn step(&mut self, dt: f64) {
        let end = self.t + dt;
        while self.t < end - 1e-9 {
            self.t += 0.002;
            let now = self.t;
            if self.feedback_on {
                self.b.on_message(
                    FromSidecar::Feedback(Feedback {
                        time: now,
                        position: self.q,
                    }),
                    now,
                );
            }
            self.b
                .on_message(FromSidecar::Status(self.status.clone()), now);
            self.b.tick(now);
            for m in self.b.drain_outbound() {
                match &m {
                    ToSidecar::EnterTrajectory => {
                        self.b.on_message(
                            FromSidecar::Reply {
                                request: "enter_trajectory".into(),
                                ok: true,
                                message: String::new(),
                            },
                            now,
                        );
                    }
                    // Ideal tracking (one segment late is enough for these checks).
                    ToSidecar::Segment(s) if self.feedback_on => {
                        self.q = s.samples.last().unwrap().position;
                    }
                    _ => {}
                }
                self.sent.push(m);
            }
        }
    }

    fn command(&mut self, v: [f64; ARM_DOF], seconds: f64) {
        let end = self.t + seconds;
        while self.t < end - 1e-9 {
            let names: Vec<String> = NAMES.iter().map(|s| s.to_string()).collect();
            self.b.on_joint_velocity(&names, &v, self.t);
            self.step(1.0 / 60.0);
        }
    }

    fn errors(&mut self) -> Vec<String> {
        self.b
            .drain_reports()
            .into_iter()
            .filter(|r| r.severity == Severity::Error)
            .map(|r| r.message)
            .collect()
    }

    fn count(&self, f: impl Fn(&ToSidecar) -> bool) -> usize {
        self.sent.iter().filter(|m| f(m)).count()
    }
}

#[test]
fn handshake_checks_the_version_and_sets_up_the_controller() {
    let mut b = Bridge::new(config());
    b.on_link_connected(0.0);
    assert!(
        b.on_message(hello(PROTOCOL_VERSION + 1), 0.0),
        "wrong version closes"
    );
    assert!(matches!(b.drain_outbound()[..], [ToSidecar::Reject { .. }]));
    assert!(b
        .drain_reports()
        .iter()
        .any(|r| r.severity == Severity::Error && r.message.contains("v2")));

    let mut b = Bridge::new(config());
    b.on_link_connected(0.0);
    assert!(
        b.on_message(FromSidecar::Status(ready()), 0.0),
        "status before hello closes"
    );
    let mut b = Bridge::new(config());
    b.on_link_connected(0.0);
    assert!(!b.on_message(hello(PROTOCOL_VERSION), 0.0));
    let out = b.drain_outbound();
    assert_eq!(out[0], ToSidecar::Welcome { version: 1 });
    assert!(out.contains(&ToSidecar::SpeedOverride { fraction: 0.5 }));
    assert!(out.contains(&ToSidecar::ServoOn), "servo_on_at_start");
}

#[test]
fn a_start_is_refused_unless_engaged_ready_auto_and_alarm_free() {
    let mut r = Rig::new([0.0; ARM_DOF]);
    r.status.op_mode = "T1".into();
    r.status.alarms.push(Alarm {
        code: 2001,
        message: "collision".into(),
        level: "error".into(),
    });
    r.step(0.02);
    r.errors();
    r.command([0.05; ARM_DOF], 0.2);
    let errors = r.errors();
    assert!(
        errors
            .iter()
            .any(|e| e.contains("refused to start") && e.contains("T1") && e.contains("2001")),
        "{errors:?}"
    );
    assert_eq!(r.count(|m| matches!(m, ToSidecar::EnterTrajectory)), 0);
    assert_eq!(r.count(|m| matches!(m, ToSidecar::Segment(_))), 0);
    assert_eq!(r.q, [0.0; ARM_DOF], "nothing moved");
}

#[test]
fn bad_commands_are_refused_and_change_nothing() {
    let mut r = Rig::new([0.0; ARM_DOF]);
    let names: Vec<String> = NAMES.iter().map(|s| s.to_string()).collect();
    r.b.on_joint_velocity(&names, &[0.1, f64::NAN, 0.0, 0.0, 0.0, 0.0], r.t);
    r.b.on_joint_velocity(&names[..5], &[0.1; 5], r.t + 0.001);
    r.step(0.1);
    let errors = r.errors();
    assert!(errors.iter().any(|e| e.contains("joint2")), "{errors:?}");
    assert!(errors.iter().any(|e| e.contains("missing")), "{errors:?}");
    assert_eq!(r.count(|m| matches!(m, ToSidecar::EnterTrajectory)), 0);
}

#[test]
fn commands_stream_capped_setpoints_and_stopping_ramps_to_rest_then_exits() {
    let mut r = Rig::new([0.0; ARM_DOF]);
    r.command([0.5, -0.5, 0.0, 0.0, 0.0, 0.0], 1.0);
    assert!(r.b.is_streaming());
    let segments: Vec<_> = r
        .sent
        .iter()
        .filter_map(|m| match m {
            ToSidecar::Segment(s) => Some(s.clone()),
            _ => None,
        })
        .collect();
    // ≈ 1 s of 10 ms segments, numbered in order, each 10 samples.
    assert!((95..=106).contains(&segments.len()), "{}", segments.len());
    for (k, s) in segments.iter().enumerate() {
        assert_eq!(s.seq, k as u64);
        assert_eq!(s.samples.len(), 10);
        for smp in &s.samples {
            assert!(smp.velocity[0] <= 0.1 + 1e-12, "capped to 10 % of 1 rad/s");
        }
    }
    let v = r.b.joint_state(r.t).unwrap();
    assert!(r.q[0] > 0.07 && r.q[1] < -0.07, "moved: {:?}", r.q);
    assert!(v.velocity[0] > 0.05, "feedback velocity {:?}", v.velocity);
    // Commands stop: within 100 ms (watchdog) + 100 ms (ramp) + the lead the arm is at rest.
    let before = r.sent.len();
    r.step(0.25);
    let last = r.sent[before..]
        .iter()
        .rev()
        .find_map(|m| match m {
            ToSidecar::Segment(s) => Some(s.samples.last().unwrap().velocity),
            _ => None,
        })
        .unwrap();
    assert_eq!(last, [0.0; ARM_DOF]);
    let errors = r.errors();
    assert!(
        errors
            .iter()
            .any(|e| e.contains("while moving") && e.contains("100 ms")),
        "{errors:?}"
    );
    r.step(0.6);
    assert!(r.count(|m| matches!(m, ToSidecar::ExitTrajectory)) == 1);
    assert!(!r.b.is_streaming());
}

#[test]
fn feedback_loss_stops_the_motion_after_200_ms() {
    let mut r = Rig::new([0.0; ARM_DOF]);
    r.command([0.5; ARM_DOF], 0.3);
    r.feedback_on = false;
    let t0 = r.t;
    r.command([0.5; ARM_DOF], 0.3);
    let stop_at = r
        .sent
        .iter()
        .position(|m| matches!(m, ToSidecar::Stop { .. }))
        .expect("a stop");
    // No segment after the stop.
    assert!(!r.sent[stop_at..]
        .iter()
        .any(|m| matches!(m, ToSidecar::Segment(_))));
    let errors = r.errors();
    assert!(
        errors.iter().any(|e| e.contains("no joint feedback")),
        "{errors:?}"
    );
    // Commands after the stop are refused (once a second in the log).
    assert!(
        errors.iter().any(|e| e.contains("motion is stopped")),
        "{errors:?}"
    );
    assert!(r.b.fault().is_some());
    assert!(
        r.b.joint_state(r.t).is_none(),
        "stale feedback is not published"
    );
    let stop_time = r.t - t0;
    assert!(stop_time > 0.2, "{stop_time}");
    // Feedback back and ready: a new command starts a new stream.
    r.feedback_on = true;
    r.step(0.05);
    r.command([0.5; ARM_DOF], 0.1);
    assert!(r.b.is_streaming());
    assert_eq!(r.count(|m| matches!(m, ToSidecar::EnterTrajectory)), 2);
}

#[test]
fn an_alarm_mid_motion_stops_at_once_and_is_reported() {
    let mut r = Rig::new([0.0; ARM_DOF]);
    r.command([0.3; ARM_DOF], 0.3);
    r.status.alarms.push(Alarm {
        code: 1101,
        message: "joint 2 following error".into(),
        level: "error".into(),
    });
    r.command([0.3; ARM_DOF], 0.05);
    let errors = r.errors();
    assert!(
        errors
            .iter()
            .any(|e| e.contains("1101") && e.contains("motion stopped")),
        "{errors:?}"
    );
    assert_eq!(r.count(|m| matches!(m, ToSidecar::Stop { .. })), 1);
    // Reset on request, then ready again.
    r.b.request_reset();
    r.status.alarms.clear();
    r.step(0.02);
    assert!(r.sent.contains(&ToSidecar::ServoReset));
    assert!(r.sent.contains(&ToSidecar::ResetAlarms));
    assert!(r.b.fault().is_none());
}

#[test]
fn approaching_a_limit_holds_at_the_margin_and_says_so() {
    let mut r = Rig::new([1.9, 0.0, 0.0, 0.0, 0.0, 0.0]);
    r.command([1.0, 0.0, 0.0, 0.0, 0.0, 0.0], 2.0);
    assert!(
        r.q[0] <= 1.95 + 1e-9 && r.q[0] > 1.94,
        "held at {:.5}",
        r.q[0]
    );
    let v = r.b.joint_state(r.t).unwrap();
    assert!(v.velocity[0].abs() < 1e-6, "at rest: {:?}", v.velocity);
    let errors = r.errors();
    assert!(
        errors
            .iter()
            .any(|e| e.contains("joint1") && e.contains("soft-limit")),
        "{errors:?}"
    );
    // The way back is free.
    r.command([-1.0, 0.0, 0.0, 0.0, 0.0, 0.0], 0.3);
    assert!(r.q[0] < 1.94);
}

#[test]
fn a_start_outside_the_margin_or_with_disagreeing_units_is_refused() {
    let mut r = Rig::new([1.99, 0.0, 0.0, 0.0, 0.0, 0.0]);
    r.command([-0.1, 0.0, 0.0, 0.0, 0.0, 0.0], 0.1);
    assert!(r
        .errors()
        .iter()
        .any(|e| e.contains("outside its soft-limit margin")));
    let mut r = Rig::new([0.5, 0.0, 0.0, 0.0, 0.0, 0.0]);
    // get_current_pose in degrees agrees with 0.5 rad = 28.65°, but not with 0.5°.
    r.status.joint_deg = Some([0.5, 0.0, 0.0, 0.0, 0.0, 0.0]);
    r.step(0.02);
    r.command([0.1; ARM_DOF], 0.1);
    assert!(r.errors().iter().any(|e| e.contains("get_current_pose")));
    r.status.joint_deg = Some([0.5f64.to_degrees(), 0.0, 0.0, 0.0, 0.0, 0.0]);
    r.step(0.02);
    r.command([0.1; ARM_DOF], 0.1);
    assert!(r.b.is_streaming());
}

#[test]
fn losing_the_link_while_moving_is_a_stop_and_the_gripper_needs_the_link() {
    let mut r = Rig::new([0.0; ARM_DOF]);
    r.command([0.3; ARM_DOF], 0.2);
    r.b.on_link_closed("test", r.t);
    let errors = r.errors();
    assert!(
        errors
            .iter()
            .any(|e| e.contains("link to the sidecar lost")),
        "{errors:?}"
    );
    assert!(r.b.joint_state(r.t).is_none());
    r.b.on_gripper(true, r.t);
    assert!(r.errors().iter().any(|e| e.contains("/gripper_cmd")));
}

#[test]
fn the_fingers_follow_the_confirmed_output() {
    let mut r = Rig::new([0.0; ARM_DOF]);
    r.b.on_gripper(true, r.t);
    r.step(0.5);
    assert!(r.sent.contains(&ToSidecar::Gripper { close: true }));
    assert_eq!(
        r.b.joint_state(r.t).unwrap().fingers,
        0.04,
        "not confirmed yet"
    );
    r.b.on_message(FromSidecar::Gripper { closed: true }, r.t);
    r.step(0.5);
    assert!((r.b.joint_state(r.t).unwrap().fingers - 0.019).abs() < 1e-9);
}

/// The real arm's model and the default cell, with the bridge's shipped parameters but the
/// policy's speeds (as the stand-in launch file runs it); the guard on or off.
fn real_cell_rig(guard: bool) -> (Rig, arm_cell::CollisionGuard) {
    let assets = arm_cell::AssetRoot::locate().unwrap();
    let model = arm_model::RobotModel::from_urdf_file(assets.urdf()).unwrap();
    let scene = arm_cell::Scene::from_yaml_file(assets.default_scene()).unwrap();
    let mut params =
        agilebot_bridge::AgilebotBridgeParams::defaults(&assets, &assets.urdf(), &model);
    params.velocity_cap_fraction = 1.0;
    params.acceleration_limit = 10.0;
    params.collision_guard = guard;
    let mut b = Bridge::new(params.bridge_config(&model).unwrap());
    if let Some(g) = params.collision_guard(&model, &scene).unwrap() {
        b = b.with_guard(g);
    }
    params.collision_guard = true;
    let oracle = params.collision_guard(&model, &scene).unwrap().unwrap();
    (Rig::with(b, arm_cell::HOME), oracle)
}

/// The single-joint command that brings the arm nearest the table, bins and pillars.
fn worst_joint_command(oracle: &arm_cell::CollisionGuard) -> [f64; ARM_DOF] {
    let mut worst = ([0.0; ARM_DOF], f64::INFINITY);
    for j in 0..ARM_DOF {
        for sign in [-1.0, 1.0] {
            let mut q = arm_cell::HOME;
            q[j] += sign * 0.6;
            let d = oracle.checker().clearance(&q, 0.04).unwrap().distance;
            if d < worst.1 {
                let mut v = [0.0; ARM_DOF];
                v[j] = sign;
                worst = (v, d);
            }
        }
    }
    worst.0
}

/// The least clearance over every setpoint streamed so far, by the collision model.
fn least_clearance(r: &Rig, oracle: &arm_cell::CollisionGuard) -> f64 {
    r.sent
        .iter()
        .filter_map(|m| match m {
            ToSidecar::Segment(s) => Some(s.samples.iter().map(|p| p.position).collect::<Vec<_>>()),
            _ => None,
        })
        .flatten()
        .map(|q| {
            oracle
                .checker()
                .clearance(&q, 0.04)
                .map_or(f64::INFINITY, |c| c.distance)
        })
        .fold(f64::INFINITY, f64::min)
}

#[test]
fn the_collision_guard_keeps_the_streamed_setpoints_off_the_cell_and_unguarded_they_hit_it() {
    let (mut open, oracle) = real_cell_rig(false);
    let v = worst_joint_command(&oracle);
    open.command(v, 3.0);
    let unguarded = least_clearance(&open, &oracle);
    assert!(
        unguarded <= 0.0,
        "the test's command must reach the cell unguarded: {unguarded:.4} m"
    );

    let (mut guarded, _) = real_cell_rig(true);
    guarded.command(v, 3.0);
    let least = least_clearance(&guarded, &oracle);
    assert!(
        least >= 0.003,
        "a setpoint came within {least:.4} m of the cell"
    );
    assert!(guarded.b.guard_interventions > 0);
    let warned = guarded
        .b
        .drain_reports()
        .into_iter()
        .any(|r| r.kind == "collision_guard" && r.message.contains("would come within"));
    assert!(warned, "the guard says what it did");
    // Away from the cell the guard lets the command through.
    let back: [f64; ARM_DOF] = v.map(|x| -x);
    let before = guarded.q;
    guarded.command(back, 0.5);
    let moved = (0..ARM_DOF)
        .map(|j| (guarded.q[j] - before[j]).abs())
        .fold(0.0, f64::max);
    assert!(moved > 0.2, "moving away is not held back: {moved:.3} rad");
    eprintln!("unguarded least clearance {unguarded:.4} m; guarded {least:.4} m");
}
