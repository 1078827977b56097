#!/usr/bin/env bash
# Builds and runs the whole system on one machine: hal-sim (the simulated DLR robot) and
# frictiond on the shipped configuration, watched live by frictionmon (a terminal UI; one status
# line per second when stdout is not a terminal). Quit with q or Ctrl-C: everything stops.
#   ./demo.sh [CONFIG]        (default config/dlr-medical.toml)
set -euo pipefail
cd "$(dirname "$0")"
config=${1:-config/dlr-medical.toml}
cargo build --release -p hal-sim -p frictiond -p frictionmon
bin=target/release
robot="demo-$$"
pids=()
cleanup() {
  trap - EXIT INT TERM
  for p in "${pids[@]}"; do kill -INT "$p" 2>/dev/null || true; done
  wait 2>/dev/null || true
}
trap cleanup EXIT INT TERM
logs=$(mktemp -d)
echo "demo: robot $robot; hal-sim and frictiond logs in $logs"
# frictiond pins itself to the last CPU; hal-sim takes the first, at a real-time priority below
# frictiond's when allowed (as a real bridge runs).
rt=()
if command -v chrt >/dev/null 2>&1 && chrt -f 1 true 2>/dev/null; then rt=(chrt -f 70); fi
"${rt[@]}" "$bin/hal-sim" --config "$config" --robot "$robot" --cpu 0 >"$logs/hal-sim.log" 2>&1 &
pids+=($!)
"$bin/frictiond" run --config "$config" --robot "$robot" >"$logs/frictiond.log" 2>&1 &
pids+=($!)
"$bin/frictionmon" live --robot "$robot"
