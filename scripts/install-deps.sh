#!/bin/bash
# Installs the Debian 12 packages cofsweep needs to build and test (only the missing
# ones; apt-get update first). Run as root, or with sudo available.
set -euo pipefail
packages=(build-essential cmake pkg-config libopenmpi-dev openmpi-bin libboost-mpi-dev libboost-serialization-dev
          libhdf5-dev hdf5-tools zlib1g-dev libeigen3-dev libcli11-dev libtomlplusplus-dev libgtest-dev libbenchmark-dev
          python3-h5py python3-pandas  # these two: the README snippet test (tests/app/test_cli.cpp)
          python3-vtk9)  # VTK's reader for the snapshot tests (tests/app/check_snapshots.py)
packages+=("$@")
missing=()
for p in "${packages[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if [ ${#missing[@]} -eq 0 ]; then
  echo "install-deps: all ${#packages[@]} packages present"
  exit 0
fi
sudo=""
[ "$(id -u)" -eq 0 ] || sudo="sudo"
echo "install-deps: installing ${missing[*]}"
$sudo apt-get update -qq
DEBIAN_FRONTEND=noninteractive $sudo apt-get install -y -qq --no-install-recommends "${missing[@]}" >/dev/null
