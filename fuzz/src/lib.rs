//! What each fuzz target checks, beyond "does not panic, does not hang": input that is
//! accepted must satisfy what the rest of the graph relies on. A violated property panics,
//! which libFuzzer reports as a crash with the input that caused it.

use std::io::Cursor;

use agilebot_bridge::protocol::{decode_payload, FrameReader};
use arm_cell::{ActionType, AssetRoot, ObjectKind, Scene, SceneObject};
use arm_planner_runtime::{NodeConfig, ParamSpec, ParamValue, ParameterSet, RosArgs};
use task_planner::{parse_llm_plan, validate, OfflinePlanner, Plan, SafetyLimits};

/// The assets' default scene (assets/scenes/default.yaml), plus a pillar so the obstacle
/// rules run; loaded once.
pub fn scene() -> Scene {
    static SCENE: std::sync::OnceLock<Scene> = std::sync::OnceLock::new();
    SCENE
        .get_or_init(|| {
            let assets = AssetRoot::locate().expect("the assets folder");
            let mut scene = Scene::from_yaml_file(assets.default_scene()).expect("default scene");
            scene.objects.push(SceneObject::new(
                "pillar",
                ObjectKind::Obstacle,
                "grey",
                [0.62, 0.25, 0.1],
                [0.05, 0.05, 0.2],
            ));
            scene.canonicalize_colors();
            scene
        })
        .clone()
}

/// What every plan that passed validation must be: finite targets inside the workspace
/// and above min_z, sane tolerances and speeds, not too long.
pub fn assert_plan_safe(plan: &Plan, limits: &SafetyLimits) {
    assert!(
        !plan.is_empty() && plan.len() <= limits.max_steps,
        "{plan:?}"
    );
    for s in &plan.subgoals {
        assert!(
            s.tolerance.is_finite() && s.tolerance > 0.0 && s.tolerance <= limits.max_tolerance,
            "accepted tolerance {s:?}"
        );
        assert!(
            s.speed_scale.is_finite() && s.speed_scale > 0.0 && s.speed_scale <= 1.0,
            "accepted speed {s:?}"
        );
        if s.action_type == ActionType::MoveCart {
            let p = s.position;
            assert!(p.iter().all(|v| v.is_finite()), "accepted target {s:?}");
            for k in 0..3 {
                assert!(
                    p[k] >= limits.workspace.min[k] - 1e-9
                        && p[k] <= limits.workspace.max[k] + 1e-9,
                    "accepted target outside the workspace {s:?}"
                );
            }
            assert!(
                p[2] >= limits.min_z() - 1e-9,
                "accepted target below min_z {s:?}"
            );
        }
    }
}

/// An LLM reply: parsed strictly, then validated; a plan that passes must be safe.
pub fn llm_reply(data: &[u8]) {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    let Ok(plan) = parse_llm_plan(text) else {
        return;
    };
    let limits = SafetyLimits::default();
    if validate(&plan, &scene(), &limits).is_ok() {
        assert_plan_safe(&plan, &limits);
    }
}

/// An instruction for the offline planner: its plans are validated and safe.
pub fn instruction(data: &[u8]) {
    let text = String::from_utf8_lossy(data);
    let limits = SafetyLimits::default();
    let scene = scene();
    if let Ok(plan) = OfflinePlanner::new(limits.clone()).plan(&text, &scene) {
        if let Err(v) = validate(&plan, &scene, &limits) {
            panic!("the offline planner returned an invalid plan for {text:?}: {v:?}");
        }
        assert_plan_safe(&plan, &limits);
    }
}

/// Parameters of every kind the nodes declare, with ranges as theirs have.
pub fn specs() -> Vec<ParamSpec> {
    vec![
        ParamSpec::new("control_rate", 60.0, "Hz").range(1.0, 1000.0),
        ParamSpec::new("max_subgoals", 64i64, "count").range(1.0, 10000.0),
        ParamSpec::new("planner", "auto", "name"),
        ParamSpec::new("real_time", true, "flag"),
        ParamSpec::new("workspace_min", vec![0.15, -0.5, 0.02], "m"),
        ParamSpec::new("llm.timeout", 30.0, "s").range(0.1, 600.0),
    ]
}

/// What an accepted parameter set must hold: the declared types, values in range, and
/// only finite numbers (a NaN limit disables every comparison made with it).
pub fn assert_params_sane(set: &ParameterSet) {
    for spec in specs() {
        let v = set.value(&spec.name).expect("declared");
        assert_eq!(v.param_type(), spec.param_type(), "{}: {v:?}", spec.name);
        match v {
            ParamValue::Double(x) => assert!(x.is_finite(), "{}: {x}", spec.name),
            ParamValue::DoubleArray(xs) => {
                assert!(xs.iter().all(|x| x.is_finite()), "{}: {xs:?}", spec.name)
            }
            _ => {}
        }
        if let (Some((lo, hi)), Some(x)) = (spec.range, v.as_f64()) {
            assert!(
                (lo..=hi).contains(&x),
                "{}: {x} outside [{lo}, {hi}]",
                spec.name
            );
        }
    }
}

/// A parameter file (ROS 2 YAML) for the node /ns/fuzz_node.
pub fn params_file(data: &[u8]) {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    let mut set = ParameterSet::declare(specs()).expect("valid specs");
    if set.apply_yaml("/ns/fuzz_node", text, "fuzz.yaml").is_ok() {
        assert_params_sane(&set);
    }
}

/// A command line, one argument per line, `--ros-args` blocks and `-p` overrides included.
/// Parameter files named in it are not read: that is [`params_file`]'s target.
pub fn ros_args(data: &[u8]) {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    let argv = std::iter::once("node").chain(text.split('\n'));
    let Ok(mut args) = RosArgs::parse(argv) else {
        return;
    };
    args.params_files.clear();
    // `--help` prints the usage and exits, by design.
    if args.wants_help() {
        return;
    }
    if let Ok(config) = NodeConfig::new("fuzz_node", specs(), args) {
        assert_params_sane(&config.params);
    }
}

/// Bytes from the sidecar's socket: frames until the stream ends or cannot go on; and the
/// same bytes as one payload. Accepted messages survive a round trip unchanged.
pub fn bridge_protocol(data: &[u8]) {
    let _ = decode_payload(data);
    let mut reader = FrameReader::new(Cursor::new(data));
    // Each frame consumes at least 5 bytes, so this ends; the bound is a second guard.
    for _ in 0..=data.len() {
        match reader.next_message() {
            Ok(Some(msg)) => {
                // What was accepted means the same after a round trip (no lossy fields).
                let json = serde_json::to_vec(&msg).expect("accepted messages serialise");
                let again = decode_payload(&json).expect("a re-encoded message is accepted");
                assert_eq!(again, msg, "changed by a round trip");
            }
            Ok(None) => break,
            Err(e) if e.recoverable() => {}
            Err(_) => break,
        }
    }
}
