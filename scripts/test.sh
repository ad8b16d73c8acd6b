#!/bin/bash
# Quick start, step 2 of 2: install what is missing, build, and run the whole test suite:
# every test of build/ (unit, integration, MPI, Slurm, reliability, the LIGGGHTS
# validation), the DEM tests once more on the contact loop's other code path, then the
# unit and shear-test tests again under AddressSanitizer and UndefinedBehaviorSanitizer
# (build-asan/). Arguments go to the first ctest (and skip the second code path).
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
"$root/scripts/install-deps.sh"
"$root/scripts/build.sh"
cd "$root/build"
# Both code paths of the contact loop (docs/validation.md): where the CPU has AVX-512 the
# suite runs on it, and then the DEM tests run again on the baseline path, forced with
# COFSWEEP_SIMD=default, with half of the LIGGGHTS comparison and of the single-truth
# fits, which therefore run there only (the fits' ten-draw panel alternates the paths
# itself). On a CPU without AVX-512 the baseline is its own path: one pass, everything.
baseline_share='^(Validation\.(FastRing|OneAndFour)|Fit\.(RecoversAKnown|PeakAndCurve))'
if [ $# -eq 0 ] && "$root/build/src/app/cofsweep" --version | grep -q "contact loop: x86-64-v4"; then
  ctest --output-on-failure -j "$(nproc)" -E "$baseline_share"
  echo "== the DEM tests, half the LIGGGHTS comparison and two fits on the contact loop's baseline code path"
  COFSWEEP_SIMD=default ctest --output-on-failure -j "$(nproc)" -L dem
  COFSWEEP_SIMD=default ctest --output-on-failure -j "$(nproc)" -R "$baseline_share"
else
  ctest --output-on-failure -j "$(nproc)" "$@"
fi

echo "== sanitizers: unit and shear tests under ASan + UBSan"
cmake -S "$root" -B "$root/build-asan" -DCMAKE_BUILD_TYPE=RelWithDebInfo -DCOFSWEEP_SANITIZE=ON \
      -DCOFSWEEP_BUILD_BENCHMARKS=OFF >/dev/null
cmake --build "$root/build-asan" -j "$(nproc)" --target test_dem test_servo test_observe test_config test_store test_svg_plot test_shear
cd "$root/build-asan"
ctest --output-on-failure -j "$(nproc)" -R "^(Hertz|Restitution|Conservation|ClosestPoint|Mesh|Incline|RollingFriction|NeighbourList|PairHistory|Sjkr|Capillary|SubModels|AntiWindupModes|Pid|StepChangeMonitor|ServoStability|CalibrationRange|LiggghtsServoOnContacts|StlTest|MeasuredCsvTest|RheoCompass|YieldLocus|CalibrationTargets|SteadyWindow|SteadyState|SteadyCheck|StressRatio|SampleStatistics|Grouping|SvgPlot|InertialNumber|ConfigTest|Schema|Archive|SweepArchive|Snapshots|SweepConfigTest|ShippedConfigs|ShearTest|Checkpoint)[./]"
