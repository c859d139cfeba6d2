//! A node's `--help`: how to start it with the ROS 2 arguments, and every parameter with
//! its type, default, range and description — from the same declarations the parameter
//! services serve, so `--help` and `ros2 param describe` always agree.

use std::fmt::Write as _;

use crate::parameters::{ParamSpec, ParamValue, USE_SIM_TIME};

/// The usage text of node `name`; `about` says what it is (one paragraph).
pub fn usage(name: &str, about: &str, specs: &[ParamSpec]) -> String {
    let mut out = String::new();
    let _ = writeln!(out, "{name}: {}", about.trim());
    let _ = writeln!(
        out,
        "\nUsage: {name} [--ros-args [-p NAME:=VALUE]... [--params-file FILE]... \
         [-r FROM:=TO]... [-r __node:=NAME] [-r __ns:=NAMESPACE] [--log-level LEVEL] \
         [--enable|--disable-rosout-logs] [--enable|--disable-stdout-logs] [-e ENCLAVE] [--]]"
    );
    out.push_str(
        "\nROS 2 arguments (after --ros-args):\n\
         \x20 -p, --param NAME:=VALUE    set a parameter (YAML value; node:NAME:=VALUE for one node)\n\
         \x20 --params-file FILE         a ROS 2 parameter file (<node>: ros__parameters: ...)\n\
         \x20 -r, --remap FROM:=TO       remap a topic; __node:= renames the node, __ns:= sets its namespace\n\
         \x20 --log-level LEVEL          debug, info, warn, error or fatal\n\
         \x20 -e, --enclave ENCLAVE      the DDS Security enclave (with ROS_SECURITY_*)\n\
         \nEnvironment: ROS_DOMAIN_ID, ROS_AUTOMATIC_DISCOVERY_RANGE, ROS_STATIC_PEERS,\n\
         ROS_SECURITY_ENABLE, ROS_SECURITY_STRATEGY, ROS_SECURITY_KEYSTORE,\n\
         ROS_SECURITY_ENCLAVE_OVERRIDE, ARM_PLANNER_ASSETS, RUST_LOG.\n",
    );
    let _ = writeln!(
        out,
        "\nParameters (live: `ros2 param set /{name} NAME VALUE`; read-only ones only at start-up):"
    );
    let mut sorted: Vec<&ParamSpec> = specs.iter().filter(|s| s.name != USE_SIM_TIME).collect();
    sorted.sort_by(|a, b| a.name.cmp(&b.name));
    for spec in sorted {
        let mut facts = vec![
            spec.param_type().to_string(),
            format!("default {}", shown(&spec.default)),
        ];
        if let Some((lo, hi)) = spec.range {
            facts.push(format!("range [{}, {}]", bound(lo), bound(hi)));
        }
        if let Some(n) = spec.length {
            facts.push(format!("{n} values"));
        }
        facts.push(if spec.read_only { "read-only" } else { "live" }.to_string());
        let _ = writeln!(out, "  {} ({})", spec.name, facts.join(", "));
        if !spec.description.is_empty() {
            for line in wrap(&spec.description, 84) {
                let _ = writeln!(out, "      {line}");
            }
        }
    }
    out
}

fn shown(v: &ParamValue) -> String {
    match v {
        ParamValue::String(s) if s.is_empty() => "''".into(),
        other => other.to_string(),
    }
}

fn bound(x: f64) -> String {
    if x.is_infinite() {
        if x > 0.0 { "inf" } else { "-inf" }.to_string()
    } else {
        x.to_string()
    }
}

fn wrap(text: &str, width: usize) -> Vec<String> {
    let mut lines = vec![String::new()];
    for word in text.split_whitespace() {
        let line = lines.last_mut().expect("one line at least");
        if !line.is_empty() && line.len() + 1 + word.len() > width {
            lines.push(word.to_string());
        } else {
            if !line.is_empty() {
                line.push(' ');
            }
            line.push_str(word);
        }
    }
    lines
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_usage_lists_every_parameter_with_its_facts() {
        let specs = vec![
            ParamSpec::new("control_rate", 60.0, "Rate of the commands (Hz)").range(1.0, 1000.0),
            ParamSpec::new("scene_file", "", "Scene YAML").read_only(),
            ParamSpec::new("workspace.min", vec![0.1, 0.2, 0.3], "Lower corner (m)").length(3),
        ];
        let text = usage("demo", "A demo node.", &specs);
        assert!(text.starts_with("demo: A demo node."), "{text}");
        assert!(text.contains("--params-file FILE"), "{text}");
        assert!(
            text.contains("control_rate (double, default 60, range [1, 1000], live)"),
            "{text}"
        );
        assert!(
            text.contains("scene_file (string, default '', read-only)"),
            "{text}"
        );
        assert!(
            text.contains("workspace.min (double array, default [0.1, 0.2, 0.3], 3 values, live)"),
            "{text}"
        );
        assert!(text.contains("      Rate of the commands (Hz)"), "{text}");
    }
}
