#!/usr/bin/env bash
# The test command (README, .ci/run): set-up if needed, then every test of the workspace,
# the rclpy interop tests over real DDS included.
set -euo pipefail
repo=$(cd "$(dirname "$0")/.." && pwd)
cd "$repo"
bash scripts/setup.sh
# A base for the tests' ROS_DOMAIN_IDs, so two runs on one machine do not meet.
export ARM_PLANNER_TEST_DOMAIN_BASE=${ARM_PLANNER_TEST_DOMAIN_BASE:-$(( $$ % 100 ))}
start=$(date +%s)
cargo build --workspace --all-targets --locked
echo "[test] build: $(( $(date +%s) - start )) s" >&2
cargo test --workspace --locked "$@"
