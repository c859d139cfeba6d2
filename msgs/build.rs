//! Generates Rust types from msg/*.msg and action/*.action (this package) and, from the
//! standard packages installed by scripts/setup.sh, for the standard types the graph uses
//! (`STANDARD_INTERFACES` and what their fields contain), so every definition has exactly
//! one source.
//!
//! The generator reads actions the ROS 1 way (wrapped in actionlib_msgs, which ROS 2 does
//! not have), so each action's goal, result and feedback are handed to it as the three
//! messages `<Action>Goal`, `<Action>Result` and `<Action>Feedback` of a copy of this
//! package in OUT_DIR; ros2-client adds the ROS 2 action's own wrappers around them.

use std::collections::{BTreeSet, HashMap};
use std::path::{Path, PathBuf};

/// Standard packages the graph uses; their dependencies are resolved from the same share/.
const STANDARD_PACKAGES: &[&str] = &[
    "builtin_interfaces",
    "std_msgs",
    "std_srvs",
    "geometry_msgs",
    "sensor_msgs",
    "rosgraph_msgs",
    "visualization_msgs",
];
/// The standard messages and services the graph's code names; the types their fields use are
/// added. Generating only these (not the seven packages whole, ~120 types) keeps this crate's
/// compile, on every cold build's critical path, to a fraction.
const STANDARD_INTERFACES: &[&str] = &[
    "builtin_interfaces/Time",
    "std_msgs/Header",
    "std_msgs/String",
    "std_msgs/Empty",
    "std_msgs/ColorRGBA",
    "std_srvs/Trigger",
    "geometry_msgs/Point",
    "geometry_msgs/Pose",
    "geometry_msgs/Quaternion",
    "geometry_msgs/Vector3",
    "geometry_msgs/Transform",
    "geometry_msgs/TransformStamped",
    "sensor_msgs/JointState",
    "rosgraph_msgs/Clock",
    "visualization_msgs/MarkerArray",
    "tf2_msgs/TFMessage",
];
/// Standard packages the wheels do not carry, from msgs/standard/ (always: a ROS install's
/// tf2_msgs also has an action, which the generator would read the ROS 1 way).
const STANDARD_COPIES: &[&str] = &["tf2_msgs"];

fn main() {
    let manifest = PathBuf::from(std::env::var("CARGO_MANIFEST_DIR").unwrap());
    let out = PathBuf::from(std::env::var("OUT_DIR").unwrap());
    let share = match std::env::var_os("ARM_PLANNER_ROS_SHARE") {
        Some(dir) => PathBuf::from(dir),
        None => manifest.join("../.venv/share"),
    };
    println!("cargo:rerun-if-env-changed=ARM_PLANNER_ROS_SHARE");
    println!("cargo:rerun-if-changed=msg");
    println!("cargo:rerun-if-changed=action");
    println!("cargo:rerun-if-changed=package.xml");
    let own = out.join("interfaces").join("arm_planner_msgs");
    own_package(&manifest, &own);
    let mut search = vec![own];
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
    for pkg in STANDARD_COPIES {
        search.push(manifest.join("standard").join(pkg));
    }
    println!("cargo:rerun-if-changed=standard");
    let fail = |e: &dyn std::fmt::Display| -> ! {
        panic!("arm_planner_msgs: message generation failed: {e:#}")
    };
    let (messages, services, _) =
        roslibrust_codegen::find_and_parse_ros_messages(&search).unwrap_or_else(|e| fail(&e));

    // The closure of this package's types and STANDARD_INTERFACES over the types of their fields.
    let index: HashMap<String, usize> = messages
        .iter()
        .enumerate()
        .map(|(i, m)| (format!("{}/{}", m.package, m.name), i))
        .collect();
    let services: Vec<_> = services
        .into_iter()
        .filter(|s| {
            s.package == "arm_planner_msgs" || STANDARD_INTERFACES.contains(&&*s.get_full_name())
        })
        .collect();
    let mut wanted: Vec<String> = messages
        .iter()
        .filter(|m| m.package == "arm_planner_msgs")
        .map(|m| format!("{}/{}", m.package, m.name))
        .chain(STANDARD_INTERFACES.iter().map(|n| n.to_string()))
        .collect();
    for s in &services {
        for f in s.request_type.fields.iter().chain(&s.response_type.fields) {
            if !f.field_type.is_primitive() {
                wanted.push(f.get_full_type_name());
            }
        }
    }
    let mut keep = BTreeSet::new();
    while let Some(name) = wanted.pop() {
        // Names the generator resolves itself (builtin_interfaces) may be absent from share/.
        let Some(&i) = index.get(&name) else { continue };
        if keep.insert(i) {
            wanted.extend(
                messages[i]
                    .fields
                    .iter()
                    .filter(|f| !f.field_type.is_primitive())
                    .map(|f| f.get_full_type_name()),
            );
        }
    }
    for name in STANDARD_INTERFACES {
        let found =
            index.contains_key(*name) || services.iter().any(|s| s.get_full_name() == *name);
        assert!(
            found,
            "arm_planner_msgs: {name} is in none of the standard packages searched"
        );
    }
    let messages: Vec<_> = messages
        .into_iter()
        .enumerate()
        .filter(|(i, _)| keep.contains(i))
        .map(|(_, m)| m)
        .collect();
    for path in messages
        .iter()
        .map(|m| &m.path)
        .chain(services.iter().map(|s| &s.path))
    {
        if !path.starts_with(&out) {
            println!("cargo:rerun-if-changed={}", path.display());
        }
    }
    let (messages, services) = roslibrust_codegen::resolve_dependency_graph(messages, services)
        .unwrap_or_else(|e| fail(&e));
    let source = roslibrust_codegen::generate_rust_ros_message_definitions(
        messages,
        services,
        &roslibrust_codegen::CodegenOptions::default(),
    )
    .unwrap_or_else(|e| fail(&e));
    std::fs::write(out.join("messages.rs"), source.to_string()).unwrap();
}

/// This package as the generator reads it: package.xml, the messages, and each action's
/// three parts as messages.
fn own_package(manifest: &Path, dir: &Path) {
    let msg_dir = dir.join("msg");
    let _ = std::fs::remove_dir_all(dir);
    std::fs::create_dir_all(&msg_dir).unwrap();
    std::fs::copy(manifest.join("package.xml"), dir.join("package.xml")).unwrap();
    for entry in sorted_files(&manifest.join("msg"), "msg") {
        std::fs::copy(&entry, msg_dir.join(entry.file_name().unwrap())).unwrap();
    }
    for action in sorted_files(&manifest.join("action"), "action") {
        let name = action.file_stem().unwrap().to_string_lossy().to_string();
        let text = std::fs::read_to_string(&action).unwrap();
        let parts = split_action(&text)
            .unwrap_or_else(|| panic!("{}: an action has three parts", action.display()));
        for (suffix, part) in ["Goal", "Result", "Feedback"].into_iter().zip(parts) {
            std::fs::write(msg_dir.join(format!("{name}{suffix}.msg")), part).unwrap();
        }
    }
}

fn sorted_files(dir: &Path, ext: &str) -> Vec<PathBuf> {
    let mut files: Vec<PathBuf> = std::fs::read_dir(dir)
        .map(|rd| rd.filter_map(|e| e.ok().map(|e| e.path())).collect())
        .unwrap_or_default();
    files.retain(|p| p.extension().is_some_and(|e| e == ext));
    files.sort();
    files
}

/// The goal, result and feedback of an .action file (separated by lines of `---`).
fn split_action(text: &str) -> Option<[String; 3]> {
    let mut parts = vec![String::new()];
    for line in text.lines() {
        if line.trim() == "---" {
            parts.push(String::new());
        } else {
            let part = parts.last_mut().expect("one part at least");
            part.push_str(line);
            part.push('\n');
        }
    }
    parts.try_into().ok()
}
