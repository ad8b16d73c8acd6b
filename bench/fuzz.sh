#!/bin/bash
# Fuzzes the config, measured-CSV and STL parsers with libFuzzer (+ AddressSanitizer and
# UndefinedBehaviorSanitizer) for a bounded time each and prints the executions and
# findings. Seeds: the configs, the test data and the bad-input corpus.
#   bench/fuzz.sh [SECONDS_PER_TARGET]      (default 60; needs clang and libclang-rt-14-dev)
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
seconds=${1:-60}
command -v clang++ >/dev/null || apt-get install -y -qq clang libclang-rt-14-dev >/dev/null
work=${FUZZ_DIR:-$root/build/fuzz}
mkdir -p "$work"
common=(-std=c++20 -O1 -g -fsanitize=fuzzer,address,undefined -fno-sanitize-recover=undefined
        -I"$root/src" -I"$root/src/io" -I"$root" -DTOML_HEADER_ONLY=0 -DTOML_SHARED_LIB=1)
dem=("$root"/src/common/*.cpp "$root"/src/dem/*.cpp "$root"/src/servo/*.cpp "$root"/src/shear/*.cpp "$root"/src/observe/*.cpp "$root"/src/io/measured/*.cpp)
config=("$root"/src/io/config/*.cpp)
mkdir -p "$work/gen"
# The built-in sweep header that CMake generates.
{ echo '#pragma once'; printf 'inline constexpr const char* kQuickDefaultSweepToml = R"cofsweep_toml(%s)cofsweep_toml";\n' "$(cat "$root/configs/quick-default.toml")"; } > "$work/gen/quick_default_sweep.h"
libs=(-ltomlplusplus)
build() {
  local name=$1; shift
  [ -x "$work/$name" ] && [ "$work/$name" -nt "$root/fuzz/$name.cpp" ] && return
  echo "fuzz: building $name"
  clang++ "${common[@]}" -I"$work/gen" "$root/fuzz/$name.cpp" "$@" -o "$work/$name" "${libs[@]}"
}
build fuzz_config "${dem[@]}" "${config[@]}"
build fuzz_measured_csv "$root"/src/io/measured/*.cpp "$root"/src/common/*.cpp
build fuzz_stl "${dem[@]}" "$root/src/io/config/stl.cpp"

run() {
  local name=$1; shift
  local corpus="$work/corpus-$name"
  mkdir -p "$corpus" "$work/findings-$name"
  cp -n "$@" "$corpus/" 2>/dev/null || true
  echo "fuzz: $name for $seconds s"
  "$work/$name" "$corpus" -max_total_time="$seconds" -max_len=65536 -timeout=10 -rss_limit_mb=4096 \
    -artifact_prefix="$work/findings-$name/" -print_final_stats=1 2>"$work/$name.log" || true
  local execs findings
  execs=$(grep -o 'stat::number_of_executed_units: *[0-9]*' "$work/$name.log" | awk '{print $2}')
  findings=$(find "$work/findings-$name" -type f | wc -l)
  printf "%-20s %12s executions  %3s findings  (log %s)\n" "$name" "${execs:-?}" "$findings" "$work/$name.log"
}
run fuzz_config "$root"/configs/*.toml "$root"/tests/corpus/*.toml "$root"/tests/data/*.toml
run fuzz_measured_csv "$root"/tests/corpus/*.csv "$root"/tests/data/liggghts/ref-v0.1-sigma2000-mu0.1.csv
run fuzz_stl "$root"/tests/corpus/*.stl
