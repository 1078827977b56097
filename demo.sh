#!/usr/bin/env bash
# Builds and runs the whole system on one machine: hal-sim (the simulated DLR robot) and
# frictiond on the shipped configuration, watched live. Ctrl-C stops everything.
#   ./demo.sh [CONFIG]        (default config/dlr-medical.toml)
set -euo pipefail
cd "$(dirname "$0")"
config=${1:-config/dlr-medical.toml}
cargo build --release -p hal-sim -p frictiond
bin=target/release
robot="demo-$$"
pids=()
cleanup() {
  trap - EXIT INT TERM
  for p in "${pids[@]}"; do kill -INT "$p" 2>/dev/null || true; done
  wait 2>/dev/null || true
}
trap cleanup EXIT INT TERM
# frictiond pins itself to the last CPU; hal-sim takes the first.
"$bin/hal-sim" --config "$config" --robot "$robot" --cpu 0 &
pids+=($!)
"$bin/frictiond" run --config "$config" --robot "$robot" --status &
pids+=($!)
wait "${pids[1]}"
