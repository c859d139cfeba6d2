#!/usr/bin/env bash
# The test command (README, .ci/run): set-up if needed, formatting and lints, then every
# test of the workspace, the rclpy interop tests over real DDS included, then every fuzz
# target for 20 s.
set -euo pipefail
repo=$(cd "$(dirname "$0")/.." && pwd)
cd "$repo"
bash scripts/setup.sh
# A base for the tests' ROS_DOMAIN_IDs, so two runs on one machine do not meet.
export ARM_PLANNER_TEST_DOMAIN_BASE=${ARM_PLANNER_TEST_DOMAIN_BASE:-$(( $$ % 100 ))}
cargo fmt --all --check
(cd fuzz && cargo fmt --check)
start=$(date +%s)
cargo build --workspace --all-targets --locked
echo "[test] build: $(( $(date +%s) - start )) s" >&2
start=$(date +%s)
cargo clippy --workspace --all-targets --locked -- -D warnings
echo "[test] clippy: $(( $(date +%s) - start )) s" >&2
cargo test --workspace --locked "$@"
# The patched DDS crate's own regression tests (vendor/README.md), when the whole suite runs.
if [ $# -eq 0 ]; then
  CARGO_TARGET_DIR="$repo/target/vendor" cargo test --manifest-path vendor/rustdds/Cargo.toml \
    --locked --lib -- rtps::reader::tests rtps::writer::tests structure::dds_cache::tests \
    discovery::discovery_db::tests dds::with_key::datasample_cache::tests \
    messages::submessages::data_frag::tests
fi
# The fuzz targets, briefly (the long runs: scripts/fuzz.sh 600). Skipped when only some
# tests were asked for.
if [ $# -eq 0 ]; then
  bash scripts/fuzz.sh "${ARM_PLANNER_FUZZ_SECONDS:-20}"
fi
