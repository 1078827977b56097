#!/usr/bin/env bash
# frictiond's RNEA and mass matrix against Pinocchio's rnea and crba on the Panda, in one run
# (issue 21: RNEA at most 0.5x Pinocchio's time). Both sides load config/robots/panda/panda.urdf
# (Pinocchio: urdf::buildModel, the finger joints locked at 0 with buildReducedModel; frictiond:
# urdf::load(panda_link0 -> panda_link8)), cycle through the same 1024 random states and report
# the median of BATCHES batches of CALLS calls in ns per call. They run one after the other,
# pinned with taskset to the same CPU (the last one) when taskset exists.
#
# Pinocchio is PyPI's pin 4.1.0 (C++ headers and shared libraries) in the venv
# target/py-pinocchio, created here when missing, with the header-only packages the C++ build
# needs (cmeel-eigen, cmeel-urdfdom-headers). The C++ bench (scripts/bench/pinocchio_rnea.cpp)
# is built twice with g++ -O3 -DNDEBUG for baseline x86-64 (no -march, like frictiond's
# releases): "header-only" compiles Pinocchio's algorithms here (the reference), "shared
# library" calls the explicit instantiations in the wheel's libpinocchio_default.so (shown for
# information). The Rust bench is shared/model/benches/rnea_panda.rs (release profile).
#
# Usage: scripts/bench-pinocchio.sh [BATCHES CALLS]   (default 31 100000; about 1 minute after
# the first build, which takes a few minutes on 2 cores)
set -euo pipefail
cd "$(dirname "$0")/.."
batches=${1:-31}
calls=${2:-100000}
urdf=config/robots/panda/panda.urdf
venv=target/py-pinocchio
out=target/bench-pinocchio
site="$venv/lib/python3.11/site-packages"

if [ ! -x "$venv/bin/python" ]; then
  echo "bench-pinocchio: creating $venv" >&2
  python3 -m venv "$venv"
fi
if ! "$venv/bin/python" -c 'import pinocchio, sys; sys.exit(pinocchio.__version__ != "4.1.0")' 2>/dev/null \
  || [ ! -d "$site/cmeel.prefix/include/eigen3" ] \
  || [ ! -d "$site/cmeel.prefix/include/urdfdom_headers" ]; then
  echo "bench-pinocchio: installing pin 4.1.0, cmeel-eigen, cmeel-urdfdom-headers into $venv" >&2
  "$venv/bin/pip" install -q pin==4.1.0 'cmeel-eigen>=3.4.1' 'cmeel-urdfdom-headers>=3' >&2
fi
site=$("$venv/bin/python" -c 'import sysconfig; print(sysconfig.get_paths()["purelib"])')
prefix="$site/cmeel.prefix"
[ -d "$prefix/include/pinocchio" ] || { echo "bench-pinocchio: no Pinocchio headers in $prefix" >&2; exit 2; }

mkdir -p "$out"
src=scripts/bench/pinocchio_rnea.cpp
flags=(-std=c++17 -O3 -DNDEBUG
  -DBOOST_MPL_LIMIT_LIST_SIZE=30 -DBOOST_MPL_LIMIT_VECTOR_SIZE=30
  -DBOOST_MPL_CFG_NO_PREPROCESSED_HEADERS -DBOOST_FUSION_INVOKE_MAX_ARITY=12
  -DPINOCCHIO_WITH_URDFDOM -DPINOCCHIO_URDFDOM_HEADERS_MAJOR_VERSION=3
  -DPINOCCHIO_URDFDOM_HEADERS_MINOR_VERSION=0 -DPINOCCHIO_URDFDOM_HEADERS_PATCH_VERSION=0
  -I"$prefix/include" -I"$prefix/include/eigen3" -I"$prefix/include/urdfdom_headers"
  -I"$prefix/include/urdfdom")
libs=(-L"$prefix/lib" -Wl,-rpath,"$(realpath "$prefix/lib")"
  -lpinocchio_parsers -lpinocchio_default -lurdfdom_model -lboost_filesystem -lboost_serialization)
build() { # binary, extra flags...
  local bin=$1
  shift
  if [ ! -x "$bin" ] || [ "$src" -nt "$bin" ] || [ "$0" -nt "$bin" ]; then
    echo "bench-pinocchio: g++ -O3 $* -> $bin" >&2
    g++ "${flags[@]}" "$@" "$src" -o "$bin" "${libs[@]}"
  fi
}
build "$out/pinocchio_rnea"
build "$out/pinocchio_rnea_lib" -DPINOCCHIO_ENABLE_TEMPLATE_INSTANTIATION

echo "bench-pinocchio: cargo build --release -p frictiond-model --bench rnea_panda" >&2
rust_bin=$(cargo build --release -p frictiond-model --bench rnea_panda --message-format=json |
  sed -n 's/.*"executable":"\([^"]*rnea_panda[^"]*\)".*/\1/p' | tail -1)
[ -x "$rust_bin" ] || { echo "bench-pinocchio: the rnea_panda bench did not build" >&2; exit 2; }

pin=()
cpu=$(($(nproc) - 1))
if command -v taskset >/dev/null 2>&1; then
  pin=(taskset -c "$cpu")
  echo "bench-pinocchio: pinned to CPU $cpu" >&2
fi
echo "bench-pinocchio: $batches batches of $calls calls each, frictiond, then Pinocchio" >&2
rust=$("${pin[@]}" "$rust_bin" "$urdf" "$batches" "$calls")
cxx=$("${pin[@]}" "$out/pinocchio_rnea" "$urdf" "$batches" "$calls")
cxx_lib=$("${pin[@]}" "$out/pinocchio_rnea_lib" "$urdf" "$batches" "$calls")

field() { # output, key, field number (1 = first value)
  printf '%s\n' "$1" | awk -v k="$2" -v n="$3" '$1 == k { print $(n + 1) }'
}
# Largest absolute difference of two "key v1 v2 ..." lines.
maxdiff() {
  awk -v a="$(printf '%s\n' "$1" | grep "^$3 ")" -v b="$(printf '%s\n' "$2" | grep "^$3 ")" 'BEGIN {
    n = split(a, x, " "); split(b, y, " "); m = 0
    for (i = 2; i <= n; i++) { d = x[i] - y[i]; if (d < 0) d = -d; if (d > m) m = d }
    printf "%.1e", m }'
}

echo "Pinocchio's joints: $(field "$cxx" joints 1) ... ($(printf '%s\n' "$cxx" | awk '$1 == "joints" { print NF - 1 }') joints)"
[ "$(field "$rust" state_checksum 1)" = "$(field "$cxx" state_checksum 1 | sed 's/e+0*/e/; s/e-0*/e-/')" ] ||
  echo "warning: the two benches drew different states ($(field "$rust" state_checksum 1) vs $(field "$cxx" state_checksum 1))"
echo "fixed state q = [0.1, -0.5, 0.2, -2.0, 0.3, 1.5, 0.7], q' = 0.3, q'' = -0.2:"
echo "  frictiond tau: $(printf '%s\n' "$rust" | grep '^tau ' | cut -d' ' -f2-)"
echo "  Pinocchio tau: $(printf '%s\n' "$cxx" | grep '^tau ' | cut -d' ' -f2-)"
echo "  max |tau difference| $(maxdiff "$rust" "$cxx" tau) Nm, max |M difference| (upper triangle) $(maxdiff "$rust" "$cxx" mass) kg m^2"
echo
ratio() { awk -v a="$1" -v b="$2" 'BEGIN { printf "%.2f", a / b }'; }
r_rnea=$(field "$rust" rnea_ns 1)
r_mass=$(field "$rust" mass_matrix_ns 1)
printf '| %s | %s | %s | %s |\n' "operation (median ns per call, [min, max] of $batches batches)" \
  "frictiond ns" "Pinocchio ns" "ratio"
printf '|---|---|---|---|\n'
row() { # label, frictiond output key, Pinocchio output, Pinocchio key
  local f p
  f=$(field "$rust" "$2" 1)
  p=$(field "$3" "$4" 1)
  printf '| %s | %s [%s, %s] | %s [%s, %s] | %sx |\n' "$1" "$f" "$(field "$rust" "$2" 2)" \
    "$(field "$rust" "$2" 3)" "$p" "$(field "$3" "$4" 2)" "$(field "$3" "$4" 3)" "$(ratio "$f" "$p")"
}
row "RNEA: rnea vs pinocchio::rnea (header-only)" rnea_ns "$cxx" rnea_ns
row "CRBA: mass_matrix vs pinocchio::crba LOCAL (header-only)" mass_matrix_ns "$cxx" crba_local_ns
row "CRBA: mass_matrix vs pinocchio::crba WORLD (header-only)" mass_matrix_ns "$cxx" crba_world_ns
row "RNEA vs pinocchio::rnea (shared library)" rnea_ns "$cxx_lib" rnea_ns
row "CRBA vs pinocchio::crba LOCAL (shared library)" mass_matrix_ns "$cxx_lib" crba_local_ns
echo
p_rnea=$(field "$cxx" rnea_ns 1)
best=$(awk -v a="$p_rnea" -v b="$(field "$cxx_lib" rnea_ns 1)" 'BEGIN { print (a < b ? a : b) }')
r=$(ratio "$r_rnea" "$p_rnea")
met=$(awk -v r="$r_rnea" -v p="$p_rnea" 'BEGIN { print (r <= 0.5 * p ? "yes" : "no") }')
met_best=$(awk -v r="$r_rnea" -v p="$best" 'BEGIN { print (r <= 0.5 * p ? "yes" : "no") }')
echo "RNEA ratio <= 0.5 (issue 21): $met (${r}x of header-only Pinocchio; $(ratio "$r_rnea" "$best")x of the faster Pinocchio build: $met_best)"
echo "CPU: $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2- | sed 's/^ *//'), ${pin[*]:-not pinned}, $(uname -r)"
