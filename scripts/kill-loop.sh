#!/usr/bin/env bash
# kill -9 at random instants, more rounds than CI runs: hal-sim and frictiond are SIGKILLed
# alternately (some during their startup) and restarted; every restart must reach ACTIVE within
# 5 s, nothing may hang, and /dev/shm must hold no more iceoryx2 files afterwards.
#   ./scripts/kill-loop.sh [ROUNDS] [SEED]     (default 100 rounds, a fresh seed)
# Prints the seed, the rounds, the kills during startup and the time to ACTIVE (mean, worst).
set -euo pipefail
cd "$(dirname "$0")/.."
export FRICTIOND_KILL_ROUNDS="${1:-100}"
if [ -n "${2:-}" ]; then export FRICTIOND_KILL_SEED="$2"; fi
exec cargo test --release -p frictiond-tests --test kill_loop -- --nocapture
