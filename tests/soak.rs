//! The soak's short version (issue 8, item 4): a few consecutive pick-and-place tasks on the
//! running graph, each on a new random scene, with every /joint_velocity_cmd on the wire
//! checked. The long run is `soak --tasks 200` (README).

mod support;

use std::process::Command;

use support::{bin, domain, ros_env};

#[test]
fn consecutive_tasks_on_random_scenes_send_no_unsafe_command() {
    let d = domain(93);
    let out = std::path::PathBuf::from(env!("CARGO_TARGET_TMPDIR"))
        .join(format!("soak_{}", std::process::id()));
    let tasks = 3;
    let mut cmd = Command::new(bin("soak"));
    cmd.args(["--tasks", &tasks.to_string(), "--seed", "3", "--out"])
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
    for m in summary["memory"].as_array().unwrap() {
        assert!(m["rss_start_kb"].as_u64().unwrap() > 0, "{m}");
    }
    let report: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("soak.json")).unwrap()).unwrap();
    assert_eq!(report["tasks"].as_array().unwrap().len(), tasks as usize);
    std::fs::remove_dir_all(&out).ok();
}
