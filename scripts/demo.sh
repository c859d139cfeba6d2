#!/usr/bin/env bash
# The main command (README): the pick-and-place demo on the simulator, no API key needed.
# Starts sim_node (rapier physics), rl_planner (the PPO reach policy) and task_planner
# (the offline planner unless DEMO_PLANNER=auto and DEEPSEEK_API_KEY is set) as separate
# processes over DDS, sends the instruction and follows /task_status to the end.
#   scripts/demo.sh ["another instruction"]
set -euo pipefail
repo=$(cd "$(dirname "$0")/.." && pwd)
cd "$repo"
# The demo's binaries first, so the arm moves minutes sooner; the rest of the workspace's
# binaries are built after the demo (below). `--workspace` with `--bin` resolves features for
# the whole workspace, so these units are the ones `--bins` and scripts/test.sh build: no
# order rebuilds anything.
demo_bins=(launch record instruct sim_node rl_planner task_planner robot_state_publisher cell_markers)
build_demo() { cargo build --workspace --locked "${demo_bins[@]/#/--bin=}" "$@"; }
# Only what the demo needs; the rest of the set-up runs after the demo (below). Its minute
# of downloads leaves the cores idle, so the crates that need nothing from it compile
# meanwhile: libtorch (torch-sys) and the ROS 2 .msg files (arm_planner_msgs) are pointed at
# nothing, so those two fail at once, and `--keep-going` builds the rest; the build after
# the set-up picks up from there.
bash scripts/setup.sh --demo &
setup=$!
early_log=$(mktemp /tmp/arm_planner_build.XXXXXX.log)
echo "compiling the dependencies while the set-up downloads (log: $early_log)"
# The build in a process group of its own, so a failed set-up stops all of it at once
# instead of minutes later. (The set-up stays in this group: it may ask for sudo's password.)
set -m
LIBTORCH=/nonexistent ARM_PLANNER_ROS_SHARE=/nonexistent build_demo --keep-going --quiet \
  >"$early_log" 2>&1 &
early=$!
set +m
# Background jobs ignore SIGINT, so on Ctrl-C (or a failed set-up) both are stopped here.
kill_tree() {
  local child
  for child in $(pgrep -P "$1"); do kill_tree "$child"; done
  kill "$1" 2>/dev/null || true
}
stop_early_work() {
  kill -- -"$early" 2>/dev/null || true
  kill_tree "$setup"
  wait 2>/dev/null || true
}
trap stop_early_work EXIT
trap 'exit 130' INT
wait "$setup" || {
  status=$?
  echo "the set-up failed (exit $status), so the demo does not start; its output is above" >&2
  exit "$status"
}
wait "$early" || true
trap - EXIT INT
build_demo
# shellcheck disable=SC1091
source .venv/arm_planner_env.sh
export ROS_DOMAIN_ID=${ROS_DOMAIN_ID:-42} ROS_AUTOMATIC_DISCOVERY_RANGE=${ROS_AUTOMATIC_DISCOVERY_RANGE:-LOCALHOST}
instruction=${1:-"pick up the red block and put it in the blue bin"}
log=$(mktemp /tmp/arm_planner_demo.XXXXXX.log)
# The launcher runs the graph (params/launch/sim.yaml) and stops every node on exit.
target/debug/launch params/launch/sim.yaml --set "task_planner.planner=${DEMO_PLANNER:-offline}" >"$log" 2>&1 &
launcher=$!
stop_graph() {
  kill -INT "$launcher" 2>/dev/null || true
  wait "$launcher" 2>/dev/null || true
}
trap stop_graph EXIT
echo "graph started $((SECONDS / 60)) min $((SECONDS % 60)) s after this script: sim_node, rl_planner, task_planner, robot_state_publisher, cell_markers (node logs in $log)"
status=0
mkdir -p runs/demo
# A recording of the run (a rosbag2 folder: MCAP with ROS 2 CDR, metadata.yaml) for
# Foxglove or `ros2 bag`.
rm -rf runs/demo/bag
target/debug/record runs/demo/bag >"$log.record" 2>&1 &
recorder=$!
target/debug/instruct "$instruction" --timeout 120 --path-png runs/demo/tool_path.png || status=$?
kill -INT "$recorder" 2>/dev/null || true
wait "$recorder" 2>/dev/null || true
tail -n 1 "$log.record"
if ! kill -0 "$launcher" 2>/dev/null; then
  echo "the graph stopped early; see $log" >&2
  status=3
fi
stop_graph
trap - EXIT
# The rest of the set-up (arm_planner_msgs for rclpy, the check tools) and every other
# binary (experiment, soak, train, evaluate, agilebot_bridge, mcp_server, ...), so that each
# README command after this one starts at once. cargo-fuzz stays the test command's.
echo "finishing the set-up and building the workspace's other binaries for the README's other commands"
ARM_PLANNER_SKIP_FUZZ=1 bash scripts/setup.sh || status=4
cargo build --workspace --bins --locked --quiet || status=4
exit "$status"
