//! The dev profile's per-crate optimisation levels (Cargo.toml, `[profile.dev.package]`)
//! against the dependency graph `cargo metadata` resolves: code that only runs while
//! building is built unoptimised, nothing the nodes run is, and the crates named for
//! opt-level 3 (the physics) are ones the nodes link.
//!
//! Why it matters: a cold build's first minutes are proc macros and build scripts. Cargo
//! builds those at opt-level 0 unless a `"*"` override says otherwise, and ours does (every
//! dependency at opt-level 1), so each build-time crate is named. A new dependency that
//! brings a proc macro would silently be optimised again; a runtime crate added to the list
//! by mistake would slow the arm's control loop.

mod support;

use std::collections::{BTreeSet, HashMap};
use std::process::Command;
use std::sync::OnceLock;

use serde_json::Value;
use support::repo;

/// Linked crates built unoptimised on purpose, and why that costs the nodes nothing.
const UNOPTIMISED_AT_RUNTIME: &[(&str, &str)] = &[
    (
        "torch-sys",
        "a C++ shim over libtorch, compiled by cc at the crate's level: -O3 cost minutes",
    ),
    (
        "zstd-sys",
        "zstd's C sources, linked for tch's zip readers (.npz), which nothing here calls",
    ),
    (
        "syn",
        "syn 1 is linked only through roslibrust's message codegen, which no node calls",
    ),
];

fn host_triple() -> String {
    let out = Command::new("rustc")
        .arg("-vV")
        .output()
        .expect("rustc -vV");
    String::from_utf8(out.stdout)
        .unwrap()
        .lines()
        .find_map(|l| l.strip_prefix("host: ").map(str::to_owned))
        .expect("rustc -vV names its host")
}

/// The names of the crates some workspace binary, library or test links, and of those only
/// the build runs.
struct CrateSplit {
    runtime: BTreeSet<String>,
    build_only: BTreeSet<String>,
}

/// Every package of the build graph, split into those linked (reached over normal or dev
/// edges, not through a proc macro) and the others; `cargo metadata` runs once per test
/// binary.
fn crate_split() -> &'static CrateSplit {
    static SPLIT: OnceLock<CrateSplit> = OnceLock::new();
    SPLIT.get_or_init(resolve_crate_split)
}

fn resolve_crate_split() -> CrateSplit {
    let cargo = std::env::var("CARGO").unwrap_or_else(|_| "cargo".into());
    let out = Command::new(cargo)
        .args(["metadata", "--format-version", "1", "--locked", "--offline"])
        .args(["--filter-platform", &host_triple()])
        .current_dir(repo())
        .output()
        .expect("cargo metadata runs");
    assert!(
        out.status.success(),
        "cargo metadata failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    let meta: Value = serde_json::from_slice(&out.stdout).unwrap();
    let packages: HashMap<&str, &Value> = meta["packages"]
        .as_array()
        .unwrap()
        .iter()
        .map(|p| (p["id"].as_str().unwrap(), p))
        .collect();
    let name = |id: &str| packages[id]["name"].as_str().unwrap().to_owned();
    let is_proc_macro = |id: &str| {
        packages[id]["targets"].as_array().unwrap().iter().any(|t| {
            t["kind"]
                .as_array()
                .unwrap()
                .iter()
                .any(|k| k == "proc-macro")
        })
    };
    let deps: HashMap<&str, Vec<(&str, bool)>> = meta["resolve"]["nodes"]
        .as_array()
        .unwrap()
        .iter()
        .map(|n| {
            let edges = n["deps"]
                .as_array()
                .unwrap()
                .iter()
                .map(|d| {
                    let linked = d["dep_kinds"]
                        .as_array()
                        .unwrap()
                        .iter()
                        .any(|k| k["kind"].is_null() || k["kind"] == "dev");
                    (d["pkg"].as_str().unwrap(), linked)
                })
                .collect();
            (n["id"].as_str().unwrap(), edges)
        })
        .collect();
    let members: Vec<&str> = meta["workspace_members"]
        .as_array()
        .unwrap()
        .iter()
        .map(|m| m.as_str().unwrap())
        .collect();

    let walk = |follow: &dyn Fn(&str, bool) -> bool| {
        let mut seen = BTreeSet::new();
        let mut stack = members.clone();
        while let Some(id) = stack.pop() {
            if seen.insert(id) {
                stack.extend(
                    deps[id]
                        .iter()
                        .filter(|(dep, linked)| follow(dep, *linked))
                        .map(|(dep, _)| *dep),
                );
            }
        }
        seen
    };
    let linked = walk(&|dep, linked| linked && !is_proc_macro(dep));
    let all = walk(&|_, _| true);
    CrateSplit {
        runtime: linked.iter().map(|id| name(id)).collect(),
        build_only: all.difference(&linked).map(|id| name(id)).collect(),
    }
}

/// The crates `[profile.dev.package]` builds at opt-level 0.
fn unoptimised_in_dev_profile() -> BTreeSet<String> {
    at_opt_level_in_dev_profile(0)
}

/// The crates `[profile.dev.package]` names with this opt-level.
fn at_opt_level_in_dev_profile(level: u8) -> BTreeSet<String> {
    let setting = format!("opt-level={level}");
    let manifest = std::fs::read_to_string(repo().join("Cargo.toml")).unwrap();
    let table = manifest
        .split("\n[profile.dev.package]\n")
        .nth(1)
        .expect("Cargo.toml has a [profile.dev.package] table");
    table
        .lines()
        .take_while(|l| !l.starts_with('['))
        .filter(|l| !l.starts_with('#'))
        .filter_map(|l| l.split_once('='))
        .filter(|(_, v)| v.replace(' ', "").contains(&setting))
        .map(|(k, _)| k.trim().trim_matches('"').to_owned())
        .collect()
}

#[test]
fn every_crate_that_only_runs_at_build_time_is_built_unoptimised() {
    let build_only = &crate_split().build_only;
    let unoptimised = unoptimised_in_dev_profile();
    assert!(
        build_only.len() > 20,
        "the graph has proc macros: {build_only:?}"
    );
    let missing: Vec<_> = build_only.difference(&unoptimised).collect();
    assert!(
        missing.is_empty(),
        "build-time crates the dev profile optimises (add `name = {{ opt-level = 0 }}` to \
         [profile.dev.package] in Cargo.toml): {missing:?}"
    );
}

#[test]
fn no_crate_the_nodes_run_is_built_unoptimised_unless_it_says_why() {
    let runtime = &crate_split().runtime;
    let slowed: Vec<_> = unoptimised_in_dev_profile()
        .into_iter()
        .filter(|c| runtime.contains(c) && !UNOPTIMISED_AT_RUNTIME.iter().any(|(n, _)| n == c))
        .collect();
    assert!(
        slowed.is_empty(),
        "linked crates built at opt-level 0 in the dev profile: {slowed:?}"
    );
    for (c, why) in UNOPTIMISED_AT_RUNTIME {
        assert!(runtime.contains(*c), "{c} is no longer linked ({why})");
    }
}

#[test]
fn every_crate_the_dev_profile_optimises_fully_is_one_the_nodes_run() {
    // A renamed or dropped physics crate would silently fall back to the "*" level.
    let runtime = &crate_split().runtime;
    let optimised = at_opt_level_in_dev_profile(3);
    assert!(
        optimised.contains("rapier3d") && optimised.contains("parry3d"),
        "the physics is built at opt-level 3: {optimised:?}"
    );
    let unlinked: Vec<_> = optimised.difference(runtime).collect();
    assert!(
        unlinked.is_empty(),
        "[profile.dev.package] optimises crates nothing links: {unlinked:?}"
    );
}
