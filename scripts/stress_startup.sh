#!/usr/bin/env bash
# Start-up stress for the RustDDS endpoint-creation deadlock (see RosNode::build in
# crates/ros_io): runs the N-drone bench graph RUNS times (N + 3 processes start at once: a
# discovery burst). In every run it attaches gdb to any mock_fleet / fleet_bridge that has not
# printed READY after STALL_S seconds and keeps the all-threads backtrace, then reads the logs.
#
#   scripts/stress_startup.sh [RUNS=10] [DOMAIN=61] [DRONES=11]
#
# Env: BIN_DIR (default target/release; must hold anseroids and bench_latency, built with
# `cargo build --release --bin anseroids --bin bench_latency`), STALL_S (default 6),
# SECONDS_MEASURED (bench --seconds, default 10: the run then outlasts the 15 s watchdog),
# OUT (default /tmp/stress_startup): run<i>/ holds bench.out, logs/ and gdb-<node>.txt.
#
# Per run it prints: deadlock = a trace whose main thread waits for the DiscoveryDB write lock
# while the RustDDS discovery thread sits in add_local_reader/add_local_writer; watchdog = a
# node exited 6 ("start-up made no progress"); recovered = RosNode::build abandoned a stalled
# participant and started over; slow = not READY at STALL_S but none of those.
set -u
RUNS=${1:-10}
DOMAIN=${2:-61}
DRONES=${3:-11}
BIN_DIR=${BIN_DIR:-target/release}
STALL_S=${STALL_S:-6}
SECONDS_MEASURED=${SECONDS_MEASURED:-10}
OUT=${OUT:-/tmp/stress_startup}
mkdir -p "$OUT"
command -v gdb >/dev/null || echo "gdb not found: no traces, only the logs are read" >&2

n_dead=0 n_wd=0 n_rec=0
for i in $(seq 1 "$RUNS"); do
  run="$OUT/run$i"
  rm -rf "$run" && mkdir -p "$run"
  "$BIN_DIR/bench_latency" --drones "$DRONES" --seconds "$SECONDS_MEASURED" \
    --domain-id "$DOMAIN" >"$run/bench.out" 2>&1 &
  bench=$!
  logs="/tmp/anseroids_bench_$bench/logs"
  sleep "$STALL_S"
  notes=""
  for node in mock_fleet fleet_bridge; do
    grep -q '^READY' "$logs/$node.log" 2>/dev/null && continue
    pid=$(pgrep -P "$bench" -f "node ${node//_/-}" | head -1)
    trace="$run/gdb-$node.txt"
    if [ -n "$pid" ] && command -v gdb >/dev/null; then
      gdb -p "$pid" -batch -ex 'thread apply all bt' >"$trace" 2>&1
    fi
    if [ -f "$trace" ] &&
      awk '/^Thread 1 /,0' "$trace" | grep -q 'RwLock::write' &&
      grep -q 'Discovery::add_local_' "$trace"; then
      notes="$notes deadlock:$node"
    else
      notes="$notes slow:$node"
    fi
  done
  wait "$bench"
  rc=$?
  cp -r "$logs" "$run/logs" 2>/dev/null && rm -rf "/tmp/anseroids_bench_$bench"
  wd=$(grep -l 'start-up made no progress\|stalled .* times' "$run"/logs/*.log 2>/dev/null |
    xargs -r -n1 basename | tr '\n' ' ')
  rec=$(grep -c 'abandoning this participant' "$run"/logs/*.log 2>/dev/null |
    awk -F: '{s += $2} END {print s + 0}')
  case "$notes" in *deadlock*) n_dead=$((n_dead + 1)) ;; esac
  [ -n "$wd" ] && n_wd=$((n_wd + 1)) && notes="$notes watchdog:$wd"
  [ "$rec" -gt 0 ] && n_rec=$((n_rec + 1)) && notes="$notes recovered:$rec"
  echo "run $i: ${notes:- ok} (bench rc $rc)"
done
echo "runs $RUNS: deadlock seen in $n_dead, watchdog exit in $n_wd, recovered in-process in $n_rec"
