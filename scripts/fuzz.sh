#!/usr/bin/env bash
# Fuzzes the parsers of outside input (fuzz/: LLM replies + plan validation, instructions,
# parameter files, --ros-args, the bridge protocol) with libFuzzer through cargo-fuzz, each
# for a bounded time:
#
#   bash scripts/fuzz.sh [SECONDS-PER-TARGET] [TARGET...]     (default 60 s, every target)
#
# Seeds are committed in fuzz/seeds/<target>, token dictionaries in fuzz/dicts; the corpus grows in fuzz/corpus/<target>
# (ignored by git). A crash, a hang or a broken property (fuzz/src/lib.rs) leaves its input
# in fuzz/artifacts/<target>/ and fails the command: turn it into a regression test named
# after what it found, in the crate that had the bug.
set -euo pipefail
repo=$(cd "$(dirname "$0")/.." && pwd)
secs=${1:-60}
shift || true
cd "$repo/fuzz"
if ! cargo fuzz --version >/dev/null 2>&1; then
  echo "fuzz: cargo-fuzz is missing: run scripts/setup.sh" >&2
  exit 1
fi
targets=("$@")
[ ${#targets[@]} -gt 0 ] || mapfile -t targets < <(cargo fuzz list)
# No sanitizer: the code under test is safe Rust, so libFuzzer looks for panics (a broken
# property is one), hangs and runaway memory; AddressSanitizer would need a nightly rustc.
start=$(date +%s)
cargo fuzz build --sanitizer none >&2
echo "[fuzz] build: $(( $(date +%s) - start )) s" >&2
status=0
for t in "${targets[@]}"; do
  mkdir -p "corpus/$t" "artifacts/$t"
  log=$(mktemp)
  dict=()
  [ -f "dicts/$t.dict" ] && dict=(-dict="dicts/$t.dict")
  if cargo fuzz run --sanitizer none "$t" "corpus/$t" "seeds/$t" -- \
      -max_total_time="$secs" -timeout=10 -rss_limit_mb=2048 -print_final_stats=1 "${dict[@]}" \
      >"$log" 2>&1; then
    runs=$(sed -n 's/^stat::number_of_executed_units: *//p' "$log" | tail -1)
    corpus=$(find "corpus/$t" -type f | wc -l)
    echo "[fuzz] $t: ${runs:-?} inputs in ${secs} s, corpus ${corpus} files, no failure" >&2
  else
    status=1
    tail -40 "$log" >&2
    echo "[fuzz] $t: FAILED; the input is in fuzz/artifacts/$t/" >&2
  fi
  rm -f "$log"
done
exit $status
