#!/usr/bin/env bash
# Soak: hal-sim and frictiond at 3 kHz on the shipped configuration for DURATION seconds
# (default 1800) while a monitor attaches and detaches every few seconds. Prints, from
# frictiond's own LoopStats and /proc: loop allocations, port allocations, faults, rejected
# samples, overruns, and frictiond's RSS after warm-up and at the end.
#   ./scripts/soak.sh [DURATION_S]
set -euo pipefail
cd "$(dirname "$0")/.."
duration=${1:-1800}
cargo build --release -p hal-sim -p frictiond -p frictionmon
robot="soak-$$"
logs=$(mktemp -d)
# Run copies, so a rebuild during the soak changes nothing under it.
bin="$logs/bin"
mkdir -p "$bin"
cp target/release/{hal-sim,frictiond,frictionmon} "$bin/"
pids=()
cleanup() {
  trap - EXIT INT TERM
  for p in "${pids[@]}"; do kill -INT "$p" 2>/dev/null || true; done
  wait 2>/dev/null || true
}
trap cleanup EXIT INT TERM
rt=()
if command -v chrt >/dev/null 2>&1 && chrt -f 1 true 2>/dev/null; then rt=(chrt -f 70); fi
"${rt[@]}" "$bin/hal-sim" --config config/dlr-medical.toml --robot "$robot" --cpu 0 >"$logs/hal-sim.log" 2>&1 &
pids+=($!)
"$bin/frictiond" run --config config/dlr-medical.toml --robot "$robot" >"$logs/frictiond.log" 2>&1 &
daemon=$!
pids+=($daemon)
rss() { awk '/VmRSS/ {print $2}' "/proc/$daemon/status"; }
field() { python3 -c "import json,sys; d=json.load(sys.stdin); print(d['totals']['$1'])"; }
sleep 10
rss0=$(rss)
echo "soak: robot $robot for ${duration} s, logs in $logs; frictiond RSS after warm-up ${rss0} kB"
start=$(date +%s)
attaches=0
last=""
while (( $(date +%s) - start < duration )); do
  last=$("$bin/frictionmon" stats --robot "$robot" --duration 1 --json 2>>"$logs/monitor.log")
  attaches=$((attaches + 1))
  sleep 2
done
rss1=$(rss)
echo "soak: ${attaches} monitor attach/detach cycles"
for f in cycles allocations port_allocations faults stale_episodes missed_samples rejected_total overruns streams receive_errors send_errors connect_errors; do
  echo "soak: $f $(echo "$last" | field "$f")"
done
echo "soak: rejected by reason $(echo "$last" | python3 -c "import json,sys; print(json.load(sys.stdin)['totals']['rejected'])")"
python3 - "$rss0" "$rss1" <<'PY'
import sys
a, b = int(sys.argv[1]), int(sys.argv[2])
print(f"soak: frictiond RSS {a} kB -> {b} kB ({(b - a) / a * 100:+.2f} %)")
PY
cleanup
grep -h "summary" "$logs/hal-sim.log" | sed 's/^/soak: /' 
