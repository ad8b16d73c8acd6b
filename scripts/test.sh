#!/bin/bash
# Quick start, step 2 of 2: install what is missing, build, and run the whole test suite:
# every test of build/ (unit, integration, MPI, Slurm, reliability, the LIGGGHTS
# validation) on the contact loop's baseline code path, the DEM tests once more on its
# AVX-512 path where the CPU has it, then the unit and shear-test tests again under
# AddressSanitizer and UndefinedBehaviorSanitizer (build-asan/). Arguments go to the
# first ctest (and skip the second code path).
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
"$root/scripts/install-deps.sh"
"$root/scripts/build.sh"
cd "$root/build"
# Both code paths of the contact loop (docs/validation.md): the whole suite runs on the
# baseline path (COFSWEEP_SIMD=default, the one a CPU without AVX-512 runs), then, where
# the CPU has AVX-512, the tests of the engine, the servo and the shear protocol and one
# LIGGGHTS comparison and one fit again on the AVX-512 path; the fits' ten-draw panel
# alternates the paths draw by draw. Arguments go to the first pass and skip the second.
COFSWEEP_SIMD=default ctest --output-on-failure -j "$(nproc)" "$@"
if [ $# -eq 0 ] && "$root/build/src/app/cofsweep" --version | grep -q "contact loop: x86-64-v4"; then
  echo "== the engine, servo and shear-protocol tests, a LIGGGHTS comparison and a fit on the AVX-512 code path"
  ctest --output-on-failure -j "$(nproc)" -L dem
  ctest --output-on-failure -j "$(nproc)" -R '^(Validation\.Mu02|Fit\.RecoversAKnown)'
fi

echo "== sanitizers: unit and shear tests under ASan + UBSan"
cmake -S "$root" -B "$root/build-asan" -DCMAKE_BUILD_TYPE=RelWithDebInfo -DCOFSWEEP_SANITIZE=ON \
      -DCOFSWEEP_BUILD_BENCHMARKS=OFF >/dev/null
cmake --build "$root/build-asan" -j "$(nproc)" --target test_dem test_servo test_measured test_observe test_config test_store test_svg_plot test_shear test_calibrate test_fit
cd "$root/build-asan"
ctest --output-on-failure -j "$(nproc)" -R "^(Hertz|Restitution|Conservation|ClosestPoint|Mesh|Incline|RollingFriction|NeighbourList|PairHistory|Sjkr|Capillary|SubModels|AntiWindupModes|Pid|StepChangeMonitor|ServoStability|CalibrationRange|LiggghtsServoOnContacts|StlTest|MeasuredCsvTest|RheoCompass|YieldLocus|CalibrationTargets|SteadyWindow|SteadyState|SteadyCheck|StressRatio|SampleStatistics|Grouping|SvgPlot|InertialNumber|ConfigTest|Schema|Archive|SweepArchive|Snapshots|SweepConfigTest|ShippedConfigs|ShearTest|Checkpoint|FittedParameters|Candidates|MeasuredLevels|FitSource|FitRecord|ChiSquare|Comparison)[./]|^DiagnosisSource[.]Screening"
