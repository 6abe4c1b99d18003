#!/usr/bin/env bash
# The flake rate of the end-to-end flight tests: runs each named test of tests/launch_e2e.rs
# RUNS times, one flight at a time, and prints (and appends to target/flake-rate.csv) how many
# passed. Flight tests fly once and never retry (docs/faults.md): a test failing more than
# 1 run in 10 is a bug to find. Run it alone on the machine (flights are timed), e.g.
#
#   scripts/flake-rate.sh 20 launch_testbed5_records_every_topic_writes_the_summary_and_flies_a_v
#
# With no test names: the testbed5, firmware-mock and approximate-V flights.
set -euo pipefail
repo=$(cd "$(dirname "$0")/.." && pwd)
cd "$repo"
runs=${1:-20}
shift || true
tests=("$@")
if [[ ${#tests[@]} == 0 ]]; then
  tests=(
    launch_testbed5_records_every_topic_writes_the_summary_and_flies_a_v
    the_graph_flies_a_v_against_the_firmware_like_mock_with_full_state_setpoints
    the_graph_flies_an_approximate_v_into_wake_seats
  )
fi
cargo test -p anseroids --test launch_e2e --no-run --quiet
csv="$repo/target/flake-rate.csv"
[[ -f $csv ]] || echo "date,commit,test,runs,passed,load_1min" > "$csv"
commit=$(git rev-parse --short HEAD)
for t in "${tests[@]}"; do
  pass=0
  for ((i = 1; i <= runs; i++)); do
    if cargo test -p anseroids --test launch_e2e --quiet -- --exact "$t" >"$repo/target/flake-$t-$i.log" 2>&1; then
      pass=$((pass + 1))
      rm -f "$repo/target/flake-$t-$i.log"
    else
      echo "run $i of $t failed: target/flake-$t-$i.log"
    fi
  done
  load=$(cut -d' ' -f1 /proc/loadavg)
  echo "$t: $pass of $runs passed (load $load)"
  echo "$(date -u +%FT%TZ),$commit,$t,$runs,$pass,$load" >> "$csv"
done
