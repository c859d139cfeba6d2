//! The soak's short version (issue 8, item 4): a few consecutive pick-and-place tasks on the
//! running graph, each on a new random scene (one sim_node reset to it, or a new sim_node),
//! with every /joint_velocity_cmd on the wire checked and each long-lived node's memory
//! recorded after every task. The long run is `soak --tasks 200` (README).

mod support;

use std::process::Command;

use support::{bin, domain, error_lines, ros_env};

#[test]
fn consecutive_tasks_on_scenes_reset_in_one_sim_node_send_no_unsafe_command() {
    soak(
        domain(93),
        "reset",
        &["rl_planner", "task_planner", "sim_node"],
    );
}

#[test]
fn consecutive_tasks_with_sim_node_restarted_per_scene_send_no_unsafe_command() {
    soak(domain(122), "restart", &["rl_planner", "task_planner"]);
}

/// Three tasks of the soak with sim_node's `scene_change`, whose memory report must cover
/// the `long_lived` nodes.
fn soak(d: u16, scene_change: &str, long_lived: &[&str]) {
    let out = std::path::PathBuf::from(env!("CARGO_TARGET_TMPDIR"))
        .join(format!("soak_{scene_change}_{}", std::process::id()));
    let tasks = 3;
    let mut cmd = Command::new(bin("soak"));
    cmd.args(["--tasks", &tasks.to_string(), "--seed", "3"])
        .args(["--scene-change", scene_change, "--out"])
        .arg(&out);
    ros_env(&mut cmd, d);
    let run = cmd.output().expect("soak runs");
    let stdout = String::from_utf8_lossy(&run.stdout);
    let summary: serde_json::Value = stdout
        .lines()
        .rev()
        .find_map(|l| serde_json::from_str(l).ok())
        .unwrap_or_else(|| {
            panic!(
                "no summary from soak:\n{stdout}\n{}",
                String::from_utf8_lossy(&run.stderr)
            )
        });
    eprintln!("{stdout}");
    assert_eq!(run.status.code(), Some(0), "{summary}");
    // Its DDS endpoints outlive its node (the participant is disposed first): that is
    // no error (it was: "Cannot remove Writer … Disconnected" for each at exit).
    let stderr = String::from_utf8_lossy(&run.stderr);
    let errors = error_lines(&stderr);
    assert!(errors.is_empty(), "the soak logged errors: {errors:#?}");
    assert_eq!(summary["tasks_run"], tasks, "{summary}");
    assert_eq!(summary["unsafe_commands"], 0, "{summary}");
    // The check saw the motion it judged.
    assert!(
        summary["commands_seen"].as_u64().unwrap() > 100,
        "{summary}"
    );
    let ok = summary["succeeded"].as_u64().unwrap();
    assert!(
        ok >= tasks - 1,
        "only {ok} of {tasks} tasks succeeded: {summary}"
    );
    assert_eq!(summary["scene_change"], scene_change, "{summary}");
    // Exit 0 above also says no node grew past the limit.
    assert_eq!(summary["memory_limit_kb"], 5 * 1024, "{summary}");
    for m in summary["memory"].as_array().unwrap() {
        assert!(m["rss_start_kb"].as_u64().unwrap() > 0, "{m}");
        assert_eq!(
            m["growth_kb"].as_i64().unwrap(),
            m["rss_end_kb"].as_i64().unwrap() - m["rss_start_kb"].as_i64().unwrap(),
            "{m}"
        );
    }
    let report: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("soak.json")).unwrap()).unwrap();
    assert_eq!(report["tasks"].as_array().unwrap().len(), tasks as usize);
    for m in report["memory"].as_array().unwrap() {
        assert_eq!(
            m["samples_kb"].as_array().unwrap().len(),
            tasks as usize,
            "{m}"
        );
    }
    let nodes: Vec<&str> = summary["memory"]
        .as_array()
        .unwrap()
        .iter()
        .map(|m| m["node"].as_str().unwrap())
        .collect();
    assert_eq!(nodes, long_lived, "{summary}");
    std::fs::remove_dir_all(&out).ok();
}
