#!/usr/bin/env bash
# Writes docs/results/performance.md: frictiond's wake latency, turnaround and sample age beside
# cyclictest, a UDP echo and a raw iceoryx2 ping-pong on the same CPUs and priorities, lockstep
# speed, step time and scaling over 1 to 8 robots (about 4 minutes on 2 cores). Progress goes
# to stderr. Arguments go to the benchmark:
#   --seconds S     length of each window (default 10)
#   --robots LIST   robot counts of the scaling phase (default 1,2,4,8)
#   --out DIR       write somewhere else than docs/results
# and, taken here: --target-cpu CPU builds frictiond, hal-sim and the benchmark for that CPU
# (e.g. x86-64-v3: AVX2 and FMA; the binaries then need such a CPU) in target/cpu-CPU.
# Run as root for SCHED_FIFO and the PM QoS target; cyclictest comes from rt-tests, installed
# here when missing and apt-get is available.
set -euo pipefail
cd "$(dirname "$0")/.."
if ! command -v cyclictest >/dev/null 2>&1; then
  if [ "$(id -u)" = 0 ] && command -v apt-get >/dev/null 2>&1; then
    apt-get install -y -qq rt-tests >/dev/null 2>&1 ||
      { apt-get update -qq >/dev/null 2>&1 && apt-get install -y -qq rt-tests >/dev/null 2>&1; } ||
      echo "perf: could not install rt-tests; the cyclictest anchor is skipped" >&2
  else
    echo "perf: cyclictest missing (apt-get install rt-tests); its anchor is skipped" >&2
  fi
fi
target=target
args=()
while [ $# -gt 0 ]; do
  case "$1" in
    --target-cpu)
      [ $# -ge 2 ] || { echo "perf: --target-cpu needs a CPU name, e.g. x86-64-v3" >&2; exit 2; }
      export RUSTFLAGS="${RUSTFLAGS:-} -C target-cpu=$2"
      target="target/cpu-$2"
      shift 2 ;;
    *) args+=("$1"); shift ;;
  esac
done
CARGO_TARGET_DIR="$target" cargo build --release -p frictiond -p hal-sim -p frictiond-tests --bins
exec "$target/release/perf" "${args[@]}"
