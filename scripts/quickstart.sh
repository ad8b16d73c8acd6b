#!/bin/bash
# Quick start, step 1 of 2: install what is missing, build, and run the main job on the
# built-in default.
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
"$root/scripts/install-deps.sh"
"$root/scripts/build.sh"
cd "$root"
out=default-case.h5
build/src/app/cofsweep case -o "$out" --force
build/src/app/cofsweep summary "$out"
