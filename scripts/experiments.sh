#!/usr/bin/env bash
# Regenerates docs/results/RESULTS.md and its SVG plots: the paper's experiments E1-E3 with the
# real hal-sim and frictiond over shared memory, lockstep and real time (about 6 minutes on
# 2 cores). Progress goes to stderr. Arguments go to the generator:
#   --out DIR                      write somewhere else than docs/results
#   --only e1,e1rt,e2,panda,e4,benign,e3    run some sections only
# Real-time runs use SCHED_FIFO when run as root (otherwise they run degraded and noisier).
set -euo pipefail
cd "$(dirname "$0")/.."
cargo build --release -p frictiond -p hal-sim -p frictiond-tests --bins
exec target/release/experiments "$@"
