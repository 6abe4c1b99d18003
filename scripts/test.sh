#!/usr/bin/env bash
# Every test of the suite, on a fresh machine: formatting and lints, Rust unit/integration
# tests (including the layout guard tests/layout.rs and the end-to-end launch of 5 mock
# drones), the crazyflie-lib backend behind its feature, and the
# interop tests against real ROS 2 Jazzy (rclpy from PyPI, our interface packages built with
# plain cmake, rosbags as the independent bag reader).
#
#   scripts/test.sh            everything
#   SKIP_ROS=1 scripts/test.sh Rust tests only, no pytest (the launch test still creates the
#                              venv for its rosbags check if it is missing)
set -euo pipefail
repo=$(cd "$(dirname "$0")/.." && pwd)
cd "$repo"
step() { printf '\n==> %s\n' "$*"; }
# A one-shot full run gains nothing from incremental caches (they were 17 GB of a 46 GB
# target); CI and fresh machines skip them. Developers keep theirs unless they set it.
if [[ "${CI:-}" == true ]]; then export CARGO_INCREMENTAL=0; fi
disk() { df -h --output=avail "$repo" | tail -1 | tr -d ' '; }

if [[ "${SKIP_ROS:-0}" != 1 ]]; then
  step "ROS 2 Jazzy environment (.venv-ros with rclpy, rosbags, cmake; interface packages)"
  scripts/ros-env.sh
  # shellcheck disable=SC1091
  . scripts/ros-env.sh
fi

step "cargo fmt --check, cargo clippy and cargo doc (warnings are errors)"
rustup component add rustfmt clippy >/dev/null 2>&1 || true
cargo fmt --all --check
cargo clippy --workspace --all-targets --quiet -- -D warnings
cargo clippy -p fleet_bridge --features crazyflie --all-targets --quiet -- -D warnings
# Broken intra-doc links and stray HTML in doc comments fail here, not in a reader's browser.
RUSTDOCFLAGS="-D warnings" cargo doc --workspace --no-deps --quiet

step "cargo test --workspace (disk: $(disk) free)"
cargo test --workspace --quiet

step "fleet_bridge with the crazyflie-lib backend (feature crazyflie; radio tests are ignored without a radio)"
cargo test -p fleet_bridge --features crazyflie --quiet

if [[ "${SKIP_ROS:-0}" == 1 ]]; then
  echo "SKIP_ROS=1: interop tests against rclpy skipped"
  exit 0
fi

step "binaries the interop tests start"
cargo build --workspace --bins --examples --quiet

step "interop tests against rclpy and rosbags; the SciPy implementation of the paper against ours"
python -m pytest -q tests/interop crates/bag/tests/interop scripts/paper

step "a fleet across three hosts: network namespaces on veth links (scripts/multihost.sh)"
# One retry: the flight is one sample of the V rate (docs/arena.md), not a unit test.
mh=0
for attempt in 1 2; do
  mh=0
  # a fresh folder per flight: launch refuses one that already holds a bag
  rm -rf "$repo/target/multihost"
  scripts/multihost.sh config/fleet_testbed5.yaml 20 "$repo/target/multihost" || mh=$?
  [[ $mh == 0 || $mh == 77 ]] && break
  echo "multihost flight $attempt: exit $mh"
done
case $mh in
  0) ;;
  77) echo "multihost test skipped: this machine cannot create network namespaces (needs root)" ;;
  *) exit "$mh" ;;
esac
step "disk: target/ $(du -sh target 2>/dev/null | cut -f1), $(disk) free"
