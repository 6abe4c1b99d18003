#!/usr/bin/env bash
# Offline throughput, in one run, reproducibly:
#   1. the simulator's step (the run loop's `step_control_only`, exact QP, one thread) at
#      N = 100 / 1000 / 10000 agents line abreast: agent-steps per second, median of 5;
#   2. the whole `anseroids sim CONFIG` process (trajectory.csv, summary.json and the five
#      PNGs), release binary, RUNS runs: median wall time and µs per agent-step;
#   3. the paper's SciPy method per agent-step (scripts/paper/scipy_problem1.py, when present,
#      or --scipy CMD), and the ratio of the two.
#
#   scripts/bench_offline.sh [--config config/flock11.yaml] [--runs 5] [--scipy CMD|none]
#                            [--no-build] [--no-step]
#
# The SciPy hook: CMD is run as `CMD CONFIG --duration 5` and must print a line `us_per_agent_step=<µs>`
# (its median over the agent-steps it solved). Default CMD: `python3
# scripts/paper/scipy_problem1.py` if that file exists (with .venv-ros's python if present).
# Times are wall clock on a shared machine: the load average is printed before and after;
# compare figures taken at similar load. Builds use CARGO_TARGET_DIR (default target/) and -j 1.
set -euo pipefail
repo=$(cd "$(dirname "$0")/.." && pwd)
cd "$repo"
config=config/flock11.yaml
runs=5
scipy=auto
build=1
step=1
while [[ $# -gt 0 ]]; do
  case "$1" in
    --config) config=$2; shift 2 ;;
    --runs) runs=$2; shift 2 ;;
    --scipy) scipy=$2; shift 2 ;;
    --no-build) build=0; shift ;;
    --no-step) step=0; shift ;;
    -h|--help) sed -n '2,19p' "$0"; exit 0 ;;
    *) echo "unknown argument $1 (see --help)" >&2; exit 2 ;;
  esac
done
tgt=${CARGO_TARGET_DIR:-$repo/target}
bin=$tgt/release/anseroids
rate=$tgt/release/examples/step_rate

if [[ $build == 1 ]]; then
  cargo build -j 1 --release --quiet --bin anseroids
  [[ $step == 0 ]] || cargo build -j 1 --release --quiet -p sim --example step_rate
fi
echo "load average before: $(cut -d' ' -f1-3 /proc/loadavg)   cores: $(nproc)"

if [[ $step == 1 ]]; then
  echo "== simulator step, exact QP, one thread (median of 5 timings)"
  for n in 100 1000 10000; do
    # About 200 000 agent-steps per timing whatever N.
    "$rate" "$n" $((200000 / n)) 5 active_set | grep -v '^digest'
  done
fi

echo "== anseroids sim $config ($runs runs, release binary)"
out=$(mktemp -d)
trap 'rm -rf "$out"' EXIT
python3 - "$bin" "$config" "$out" "$runs" <<'EOF'
import json, os, statistics, subprocess, sys, time
bin_, config, out, runs = sys.argv[1], sys.argv[2], sys.argv[3], int(sys.argv[4])
walls = []
for _ in range(runs):
    t0 = time.perf_counter()
    subprocess.run([bin_, "sim", config, "--out", out], check=True,
                   stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    walls.append(time.perf_counter() - t0)
s = json.load(open(os.path.join(out, "summary.json")))
dur, dt = s["duration_s"], s["dt"]
# Agent-steps: every agent's steps in the air (joined_s to left_s or the end).
steps = sum(round((min(a["left_s"] if a["left_s"] is not None else dur, dur) - a["joined_s"]) / dt)
            for a in s["agents_detail"])
pngs = sorted(f for f in os.listdir(out) if f.endswith(".png"))
med = statistics.median(walls)
print(f"agent-steps {steps}; outputs: trajectory.csv, summary.json, {len(pngs)} PNGs ({', '.join(pngs)})")
print("wall s per run: " + ", ".join(f"{w:.3f}" for w in walls))
print(f"median {med:.3f} s = {1e6 * med / steps:.2f} µs per agent-step")
open(os.path.join(out, "us_per_agent_step"), "w").write(f"{1e6 * med / steps}\n")
EOF
ours=$(cat "$out/us_per_agent_step")

if [[ $scipy == auto ]]; then
  if [[ -f scripts/paper/scipy_problem1.py ]]; then
    py=python3
    [[ -x .venv-ros/bin/python ]] && py=.venv-ros/bin/python
    scipy="$py scripts/paper/scipy_problem1.py"
  else
    scipy=none
    echo "== SciPy baseline: scripts/paper/scipy_problem1.py not present (pass --scipy CMD)"
  fi
fi
if [[ $scipy != none ]]; then
  echo "== SciPy baseline: $scipy $config"
  # 5 s of the scenario: at ~1.5 ms per agent-step its whole run would take minutes
  line=$($scipy "$config" --duration 5 | tee /dev/stderr | grep -E '^us_per_agent_step=' | tail -1 || true)
  if [[ -z $line ]]; then
    echo "the SciPy command printed no us_per_agent_step= line" >&2
    exit 1
  fi
  theirs=${line#us_per_agent_step=}
  python3 -c "import sys; t, o = float(sys.argv[1]), float(sys.argv[2]); print(f'SciPy {t:.1f} µs vs anseroids {o:.2f} µs per agent-step: {t / o:.0f}x (target >= 1000x)')" "$theirs" "$ours"
fi
echo "load average after: $(cut -d' ' -f1-3 /proc/loadavg)"
