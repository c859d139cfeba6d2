#!/usr/bin/env bash
# The main command (README). Until the full demo lands (bringup issue), this is a smoke
# of the graph's foundation over real DDS: a Rust node of the runtime and rclpy talk.
set -euo pipefail
repo=$(cd "$(dirname "$0")/.." && pwd)
cd "$repo"
bash scripts/setup.sh
# The same build as scripts/test.sh, so either command reuses the other's artifacts.
cargo build --workspace --all-targets --locked
# shellcheck disable=SC1091
source .venv/arm_planner_env.sh
export ROS_DOMAIN_ID=${ROS_DOMAIN_ID:-42} ROS_AUTOMATIC_DISCOVERY_RANGE=${ROS_AUTOMATIC_DISCOVERY_RANGE:-LOCALHOST}
./target/debug/interop_node --ros-args -r __node:=arm_planner_smoke &
node=$!
trap 'kill "$node" 2>/dev/null || true; wait "$node" 2>/dev/null || true' EXIT
python3 tests/rclpy/interop.py graph --name arm_planner_smoke --ns / |
  python3 -c 'import json,sys; d=json.load(sys.stdin); print("rclpy sees the Rust node:", d["found"]); [print("  ", t, v["types"][0]) for t, v in sorted(d["topics"].items())]'
python3 tests/rclpy/interop.py pub-instruction --data "pick up the red block and put it in the blue bin"
python3 tests/rclpy/interop.py echo-joint-states --count 100 |
  python3 -c 'import json,sys; d=json.load(sys.stdin); print("rclpy received %d JointState messages at %.1f Hz from the Rust node" % (d["count"], d["stamp_rate_hz"]))'
