#!/usr/bin/env bash
# A fleet across three hosts on one machine: network namespaces joined by veth links to a
# bridge, the way a lab splits a fleet over computers (one per radio, one per group of drones).
#
#   ans-h1 (10.77.0.1): recorder, mock fleet, wake node, bridge   (`anseroids launch --controllers-elsewhere`)
#   ans-h2 (10.77.0.2): the controllers of cf1 cf2 cf3, composed  (`anseroids node composed`)
#   ans-h3 (10.77.0.3): the controllers of cf4 cf5, one process each (`anseroids node anseroid`)
#
# One flight so covers both ways a lab runs the controllers of a computer: one process for all
# of them (one DDS participant), and one process per controller.
#
# DDS discovers over multicast on the veths (SPDP 239.255.0.1; each namespace routes
# 224.0.0.0/4 to its veth). No traffic leaves the namespaces this script creates; they are
# deleted on exit. Needs root and `ip netns` (iproute2).
#
#   scripts/multihost.sh [FLEET] [DURATION_S] [OUT]
#     FLEET       default config/fleet_testbed5.yaml
#     DURATION_S  formation flight, default 30
#     OUT         default runs/multihost (summary.json there as from `anseroids launch`)
#   ANSEROIDS_EXE  the anseroids binary (default target/debug/anseroids)
#
# Exit 0 when the flight's summary says V; 1 otherwise; 77 when this machine cannot make
# network namespaces (scripts/test.sh then reports the test skipped).
set -euo pipefail
repo=$(cd "$(dirname "$0")/.." && pwd)
fleet=${1:-$repo/config/fleet_testbed5.yaml}
duration=${2:-30}
out=${3:-$repo/runs/multihost}
exe=${ANSEROIDS_EXE:-$repo/target/debug/anseroids}
domain=${ANSEROIDS_MULTIHOST_DOMAIN:-$((150 + RANDOM % 50))}
tag="ans$$"
hosts=(h1 h2 h3)
log() { printf '[multihost] %s\n' "$*" >&2; }

if [[ $(id -u) -ne 0 ]] || ! command -v ip >/dev/null || ! ip netns add "$tag-probe" 2>/dev/null; then
  log "skipped: needs root and network namespaces (ip netns) on this machine"
  exit 77
fi
ip netns del "$tag-probe"
[[ -x $exe ]] || { log "$exe missing: cargo build --workspace --bins"; exit 1; }

pids=()
cleanup() {
  for p in "${pids[@]}"; do kill -INT "$p" 2>/dev/null || true; done
  sleep 1
  for p in "${pids[@]}"; do kill -KILL "$p" 2>/dev/null || true; done
  for h in "${hosts[@]}"; do ip netns del "$tag-$h" 2>/dev/null || true; done
  ip netns del "$tag-sw" 2>/dev/null || true
}
trap cleanup EXIT

# the switch: a bridge in its own namespace, one veth pair per host
ip netns add "$tag-sw"
ip -n "$tag-sw" link add br0 type bridge
ip -n "$tag-sw" link set br0 up
i=1
for h in "${hosts[@]}"; do
  ns="$tag-$h"
  ip netns add "$ns"
  ip link add "v$tag$i" type veth peer name "p$tag$i"
  ip link set "v$tag$i" netns "$ns"
  ip link set "p$tag$i" netns "$tag-sw"
  ip -n "$tag-sw" link set "p$tag$i" master br0 up
  ip -n "$ns" link set lo up
  ip -n "$ns" link set "v$tag$i" name eth0
  ip -n "$ns" addr add "10.77.0.$i/24" dev eth0
  ip -n "$ns" link set eth0 up multicast on
  ip -n "$ns" route add 224.0.0.0/4 dev eth0
  i=$((i + 1))
done
# the links: h1 reaches h2 and h3 (bash's /dev/tcp; a refused connection proves the route)
reaches() {
  { ip netns exec "$tag-h1" timeout 2 bash -c "exec 3<>/dev/tcp/$1/9" 2>&1 || true; } | grep -q "refused"
}
for i in 2 3; do
  ok=0
  for _ in $(seq 20); do reaches "10.77.0.$i" && { ok=1; break; }; sleep 0.25; done
  [[ $ok == 1 ]] || { log "no link h1 -> 10.77.0.$i"; exit 1; }
done
log "three hosts up on 10.77.0.0/24, ROS domain $domain"

mkdir -p "$out"
export ROS_DOMAIN_ID=$domain RUST_LOG=${RUST_LOG:-info}
drones=$("$exe" node anseroid --help >/dev/null && sed -n 's/^  \(cf[0-9]*\): {.*enabled: true.*/\1/p' "$fleet")
read -r -a all <<<"$(echo $drones)"
[[ ${#all[@]} -ge 2 ]] || { log "no drones found in $fleet"; exit 1; }
half=$(((${#all[@]} + 1) / 2))
# the controllers first: they wait for poses, which appear once the mock fleet runs
composed=$(IFS=,; echo "${all[*]:0:$half}")
mkdir -p "$out/remote/h2"
ip netns exec "$tag-h2" "$exe" node composed --fleet "$fleet" --controllers "$composed" \
  >"$out/remote/h2/stdout.log" 2>"$out/remote/h2/composed.log" &
pids+=($!)
log "controllers $composed on h2, in one process"
for id in "${all[@]:$half}"; do
  mkdir -p "$out/remote/$id"
  ip netns exec "$tag-h3" "$exe" node anseroid --fleet "$fleet" --id "$id" \
    >"$out/remote/$id/stdout.log" 2>"$out/remote/$id/anseroid.log" &
  pids+=($!)
  log "$id controller on h3"
done
# this flight's verdict must not come from an earlier flight's summary in the same folder
rm -f "$out/summary.json"
set +e
ip netns exec "$tag-h1" "$exe" launch "$fleet" --duration "$duration" --out "$out" \
  --domain-id "$domain" --no-plots --controllers-elsewhere >"$out/launch.log" 2>&1
rc=$?
set -e
log "launch exited $rc"
shape=$(python3 -c "import json,sys; s=json.load(open(sys.argv[1])); print(s['final_shape'], s.get('emergence_time_s'))" "$out/summary.json" 2>/dev/null || echo "none")
log "summary: $shape"
if [[ $rc -eq 0 && $shape == V* ]]; then
  log "a V across three hosts"
  exit 0
fi
tail -20 "$out/launch.log" >&2 || true
exit 1
