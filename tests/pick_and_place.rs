//! The whole graph on the simulator, as the demo runs it: task_planner (offline),
//! rl_planner and sim_node as separate processes over DDS, and the `instruct` command.
//! Success is the block in the bin, read back from /scene, not only SUCCEEDED.

mod support;

use std::process::Command;
use std::time::{Duration, Instant};

use support::{bin, domain, ros_env, Proc};

fn node(name: &str, params: &str, domain: u16, extra: &[&str]) -> Proc {
    let mut cmd = Command::new(bin(name));
    cmd.args(["--ros-args", "--params-file", params])
        .args(extra);
    ros_env(&mut cmd, domain);
    Proc::spawn(name, cmd)
}

fn instruct(text: &str, domain: u16) -> (i32, serde_json::Value) {
    let mut cmd = Command::new(bin("instruct"));
    cmd.args([text, "--timeout", "120", "--json"]);
    ros_env(&mut cmd, domain);
    let t = Instant::now();
    let out = cmd.output().expect("instruct runs");
    let stdout = String::from_utf8_lossy(&out.stdout).to_string();
    let json = stdout
        .lines()
        .rev()
        .find_map(|l| serde_json::from_str::<serde_json::Value>(l).ok())
        .unwrap_or_else(|| {
            panic!(
                "no JSON from instruct after {:?}:\n{stdout}\n{}",
                t.elapsed(),
                String::from_utf8_lossy(&out.stderr)
            )
        });
    (out.status.code().unwrap_or(-1), json)
}

#[test]
fn english_and_chinese_pick_and_place_put_the_blocks_in_the_bins() {
    let d = domain(50);
    let _sim = node("sim_node", "params/sim_node.yaml", d, &[]);
    let _rl = node("rl_planner", "params/rl_planner.yaml", d, &[]);
    let _tp = node(
        "task_planner",
        "params/task_planner.yaml",
        d,
        &["-p", "planner:=offline"],
    );
    std::thread::sleep(Duration::from_secs(1));
    for (text, block, bin) in [
        (
            "pick up the red block and put it in the blue bin",
            "red_block",
            "blue_bin",
        ),
        ("把绿色方块放到红色箱子里", "green_block", "red_bin"),
    ] {
        let (code, r) = instruct(text, d);
        assert_eq!(code, 0, "{text}: {r}");
        assert_eq!(r["state"], "SUCCEEDED", "{text}: {r}");
        let b = r["blocks"]
            .as_array()
            .unwrap()
            .iter()
            .find(|b| b["id"] == block)
            .unwrap_or_else(|| panic!("{r}"));
        assert_eq!(b["bin"], bin, "{text}: {block} ended at {b}");
        let path = r["path_length"].as_f64().unwrap();
        let elapsed = r["elapsed"].as_f64().unwrap();
        assert!(path > 0.5 && elapsed > 1.0, "{r}");
        eprintln!("{text}: path {path:.3} m, {elapsed:.2} s");
    }
}
