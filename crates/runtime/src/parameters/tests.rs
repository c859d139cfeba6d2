//! The parameter set and its YAML files, through the public interface.

use super::file::node_pattern_matches;
use super::*;

fn set() -> ParameterSet {
    ParameterSet::declare([
        ParamSpec::new("control_rate", 60.0, "Hz").range(1.0, 1000.0),
        ParamSpec::new("scene_file", "assets/scenes/default.yaml", "scene").read_only(),
        ParamSpec::new("physics.substeps", 4i64, "substeps"),
        ParamSpec::new("joints", vec!["a".to_string()], "names"),
    ])
    .unwrap()
}

#[test]
fn yaml_sections_apply_in_order_and_nest() {
    let mut p = set();
    let yaml = "/**:\n  ros__parameters:\n    use_sim_time: true\n    other_nodes_param: 3\n\
                /arm/sim_node:\n  ros__parameters:\n    control_rate: 120\n    physics:\n      substeps: 8\n\
                rl_planner:\n  ros__parameters:\n    control_rate: 5.0\n";
    p.apply_yaml("/arm/sim_node", yaml, "test.yaml").unwrap();
    assert!(p.get::<bool>(USE_SIM_TIME).unwrap());
    assert_eq!(p.get::<f64>("control_rate").unwrap(), 120.0);
    assert_eq!(p.get::<i64>("physics.substeps").unwrap(), 8);
}

#[test]
fn wrong_type_names_file_key_and_type() {
    let mut p = set();
    let err = p
        .apply_yaml(
            "/sim_node",
            "sim_node:\n  ros__parameters:\n    control_rate: fast\n",
            "params/sim.yaml",
        )
        .unwrap_err();
    let msg = err.to_string();
    assert!(msg.contains("params/sim.yaml"), "{msg}");
    assert!(msg.contains("control_rate"), "{msg}");
    assert!(msg.contains("expects double"), "{msg}");
}

/// Found writing the fuzz target's property (fuzz/src/lib.rs, params_file): only plain
/// doubles were checked for NaN, so `[.nan, 0, 0]` passed as a workspace corner.
#[test]
fn a_nan_in_a_double_array_parameter_is_refused() {
    let mut p =
        ParameterSet::declare(vec![ParamSpec::new("corner", vec![0.1, 0.2, 0.3], "m")]).unwrap();
    for bad in ["[.nan, 0.0, 0.1]", "[0.0, .inf, 0.1]", "[0.0, 0.1, -.inf]"] {
        let yaml = format!("n:\n  ros__parameters:\n    corner: {bad}\n");
        let err = p.apply_yaml("/n", &yaml, "f.yaml").unwrap_err().to_string();
        assert!(
            err.contains("corner") && err.contains("not finite"),
            "{bad}: {err}"
        );
    }
    assert_eq!(p.get::<Vec<f64>>("corner").unwrap(), vec![0.1, 0.2, 0.3]);
}

/// Found by the bad-input test: a file without node sections was accepted (its keys
/// read as node names that match nothing), so none of its values took effect.
#[test]
fn a_parameter_file_without_node_sections_is_refused() {
    let mut p = set();
    for bad in [
        "control_rate: 5.0\n",
        "other_node: 3\n",
        "n:\n  ros__parameters: 7\n",
    ] {
        let err = p
            .apply_yaml("/sim_node", bad, "flat.yaml")
            .unwrap_err()
            .to_string();
        assert!(
            err.contains("flat.yaml") && err.contains("ros__parameters"),
            "{bad}: {err}"
        );
    }
}

#[test]
fn unknown_key_in_own_section_is_an_error() {
    let mut p = set();
    let err = p
        .apply_yaml(
            "/sim_node",
            "sim_node:\n  ros__parameters:\n    contrl_rate: 5.0\n",
            "f.yaml",
        )
        .unwrap_err();
    assert!(matches!(err, ParamError::Unknown { .. }), "{err}");
}

#[test]
fn malformed_yaml_is_a_file_error() {
    let mut p = set();
    let err = p
        .apply_yaml("/sim_node", "sim_node: [unclosed", "bad.yaml")
        .unwrap_err();
    assert!(matches!(err, ParamError::File { .. }), "{err}");
    let err = p
        .apply_yaml("/sim_node", "sim_node:\n  rate: 1\n", "bad.yaml")
        .unwrap_err();
    assert!(err.to_string().contains("ros__parameters"), "{err}");
}

#[test]
fn live_set_checks_type_range_and_read_only() {
    let mut p = set();
    assert!(p.set("control_rate", ParamValue::Double(30.0)).is_ok());
    assert_eq!(p.get::<f64>("control_rate").unwrap(), 30.0);
    assert!(matches!(
        p.set("control_rate", ParamValue::String("x".into())),
        Err(ParamError::TypeChange { .. })
    ));
    assert!(matches!(
        p.set("control_rate", ParamValue::Double(0.0)),
        Err(ParamError::BadValue { .. })
    ));
    assert!(matches!(
        p.set("control_rate", ParamValue::Double(f64::NAN)),
        Err(ParamError::BadValue { .. })
    ));
    assert!(matches!(
        p.set("scene_file", "x".into()),
        Err(ParamError::ReadOnly { .. })
    ));
    assert!(matches!(
        p.set("nope", true.into()),
        Err(ParamError::NotDeclared { .. })
    ));
    assert_eq!(
        p.get::<f64>("control_rate").unwrap(),
        30.0,
        "failed sets change nothing"
    );
}

/// Found with `ros2 param set /rl_planner move_timeout 20` (an integer): accepted, where
/// rclcpp refuses a live change of a parameter's type.
#[test]
fn a_live_set_that_changes_the_type_is_refused_as_rclcpp_does() {
    let mut p = set();
    let err = p
        .set("control_rate", ParamValue::Integer(30))
        .unwrap_err()
        .to_string();
    assert!(
        err.contains("control_rate") && err.contains("double") && err.contains("integer"),
        "{err}"
    );
    assert_eq!(
        p.get::<f64>("control_rate").unwrap(),
        60.0,
        "nothing changed"
    );
    // At start-up an integer still fills a double, as a params file writes `rate: 60`.
    p.apply_yaml(
        "/sim_node",
        "sim_node:\n  ros__parameters:\n    control_rate: 120\n",
        "f.yaml",
    )
    .unwrap();
    assert_eq!(p.get::<f64>("control_rate").unwrap(), 120.0);
}

#[test]
fn cli_values_are_typed_like_ros() {
    assert_eq!(
        ParamValue::from_yaml_str("1").unwrap(),
        ParamValue::Integer(1)
    );
    assert_eq!(
        ParamValue::from_yaml_str("1.5").unwrap(),
        ParamValue::Double(1.5)
    );
    assert_eq!(
        ParamValue::from_yaml_str("true").unwrap(),
        ParamValue::Bool(true)
    );
    assert_eq!(
        ParamValue::from_yaml_str("[1, 2.5]").unwrap(),
        ParamValue::DoubleArray(vec![1.0, 2.5])
    );
    assert_eq!(
        ParamValue::from_yaml_str("hello").unwrap(),
        ParamValue::String("hello".into())
    );
    assert!(ParamValue::from_yaml_str("[1, a]").is_err());
}

#[test]
fn node_patterns() {
    assert_eq!(node_pattern_matches("/**", "/a/b"), Some(false));
    assert_eq!(node_pattern_matches("b", "/a/b"), Some(true));
    assert_eq!(node_pattern_matches("/a/b", "/a/b"), Some(true));
    assert_eq!(node_pattern_matches("/**/b", "/a/b"), Some(false));
    assert_eq!(node_pattern_matches("/a/*", "/a/b"), Some(false));
    assert_eq!(node_pattern_matches("/c/b", "/a/b"), None);
    assert_eq!(node_pattern_matches("c", "/a/b"), None);
}
