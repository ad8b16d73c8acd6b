#!/bin/bash
# Quick start, step 2 of 2: install what is missing, build, and run the whole test suite:
# every test of build/ (unit, integration, MPI, Slurm, reliability, the LIGGGHTS
# validation), then the unit and shear-test tests again under AddressSanitizer and
# UndefinedBehaviorSanitizer (build-asan/). Arguments go to the first ctest.
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
"$root/scripts/install-deps.sh"
"$root/scripts/build.sh"
cd "$root/build"
ctest --output-on-failure -j "$(nproc)" "$@"

echo "== sanitizers: unit and shear tests under ASan + UBSan"
cmake -S "$root" -B "$root/build-asan" -DCMAKE_BUILD_TYPE=RelWithDebInfo -DCOFSWEEP_SANITIZE=ON \
      -DCOFSWEEP_BUILD_BENCHMARKS=OFF >/dev/null
cmake --build "$root/build-asan" -j "$(nproc)" --target test_dem test_servo test_observe test_config test_store test_svg_plot test_shear
cd "$root/build-asan"
ctest --output-on-failure -j "$(nproc)" -R "^(Hertz|Restitution|Conservation|ClosestPoint|Mesh|Incline|RollingFriction|NeighbourList|PairHistory|Sjkr|Capillary|SubModels|AntiWindupModes|Pid|StepChangeMonitor|ServoStability|CalibrationRange|LiggghtsServoOnContacts|StlTest|MeasuredCsvTest|RheoCompass|YieldLocus|CalibrationTargets|SteadyWindow|SteadyState|SteadyCheck|StressRatio|SampleStatistics|Grouping|SvgPlot|InertialNumber|ConfigTest|Schema|Archive|SweepArchive|Snapshots|SweepConfigTest|ShippedConfigs|ShearTest|Checkpoint)[./]"
