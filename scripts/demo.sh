#!/usr/bin/env bash
# The main command (README): the pick-and-place demo on the simulator, no API key needed.
# Starts sim_node (rapier physics), rl_planner (the PPO reach policy) and task_planner
# (the offline planner unless DEMO_PLANNER=auto and DEEPSEEK_API_KEY is set) as separate
# processes over DDS, sends the instruction and follows /task_status to the end.
#   scripts/demo.sh ["another instruction"]
set -euo pipefail
repo=$(cd "$(dirname "$0")/.." && pwd)
cd "$repo"
bash scripts/setup.sh
# The same build as scripts/test.sh, so either command reuses the other's artifacts.
cargo build --workspace --all-targets --locked
# shellcheck disable=SC1091
source .venv/arm_planner_env.sh
export ROS_DOMAIN_ID=${ROS_DOMAIN_ID:-42} ROS_AUTOMATIC_DISCOVERY_RANGE=${ROS_AUTOMATIC_DISCOVERY_RANGE:-LOCALHOST}
instruction=${1:-"pick up the red block and put it in the blue bin"}
logs=$(mktemp -d /tmp/arm_planner_demo.XXXXXX)
pids=()
stop() {
  for p in "${pids[@]}"; do kill "$p" 2>/dev/null || true; done
  for p in "${pids[@]}"; do wait "$p" 2>/dev/null || true; done
}
trap stop EXIT
bin=target/debug
"$bin/sim_node" --ros-args --params-file params/sim_node.yaml >"$logs/sim_node.log" 2>&1 & pids+=($!)
"$bin/rl_planner" --ros-args --params-file params/rl_planner.yaml >"$logs/rl_planner.log" 2>&1 & pids+=($!)
"$bin/task_planner" --ros-args --params-file params/task_planner.yaml -p "planner:=${DEMO_PLANNER:-offline}" >"$logs/task_planner.log" 2>&1 & pids+=($!)
echo "nodes started (logs in $logs)"
status=0
"$bin/instruct" "$instruction" --timeout 120 || status=$?
for p in "${pids[@]}"; do
  kill -0 "$p" 2>/dev/null || { echo "a node died; see $logs" >&2; status=3; }
done
exit "$status"
