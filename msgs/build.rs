//! Generates Rust types from msg/*.msg (this package) and from the standard message
//! packages installed by scripts/setup.sh, so every definition has exactly one source.

use std::path::PathBuf;

/// Standard packages the graph uses; their dependencies are resolved from the same share/.
const STANDARD_PACKAGES: &[&str] = &[
    "builtin_interfaces",
    "std_msgs",
    "geometry_msgs",
    "sensor_msgs",
    "rosgraph_msgs",
];

fn main() {
    let manifest = PathBuf::from(std::env::var("CARGO_MANIFEST_DIR").unwrap());
    let share = match std::env::var_os("ARM_PLANNER_ROS_SHARE") {
        Some(dir) => PathBuf::from(dir),
        None => manifest.join("../.venv/share"),
    };
    println!("cargo:rerun-if-env-changed=ARM_PLANNER_ROS_SHARE");
    let mut search = vec![manifest.clone()];
    for pkg in STANDARD_PACKAGES {
        let dir = share.join(pkg);
        if !dir.join("package.xml").exists() {
            panic!(
                "arm_planner_msgs: standard message package {pkg} not found in {} \
                 (run scripts/setup.sh, or point ARM_PLANNER_ROS_SHARE at a ROS 2 share/ folder)",
                share.display()
            );
        }
        search.push(dir);
    }
    let (source, inputs) =
        roslibrust_codegen::find_and_generate_ros_messages_without_ros_package_path(search)
            .unwrap_or_else(|e| panic!("arm_planner_msgs: message generation failed: {e:#}"));
    for path in inputs {
        println!("cargo:rerun-if-changed={}", path.display());
    }
    println!("cargo:rerun-if-changed=msg");
    let out = PathBuf::from(std::env::var("OUT_DIR").unwrap()).join("messages.rs");
    std::fs::write(&out, source.to_string()).unwrap();
}
