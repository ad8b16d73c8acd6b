#!/bin/bash
# Compiles the archive code (src/io/store, the only code that calls HDF5) against the
# headers of HDF5 1.14 from Debian 13 (trixie), without touching the system's apt
# sources or packages: the lists and the .deb go to a temporary folder. It checks that
# the version-guarded parts (the file driver's class version, H5Treclaim) compile there
# with the project's warnings as errors; it does not link or run (the trixie library
# needs glibc 2.38, Debian 12 has 2.36).
#   bash scripts/check-hdf5-1.14.sh
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
work=$(mktemp -d /tmp/hdf5-1.14.XXXXXX)
trap 'rm -rf "$work"' EXIT
mkdir -p "$work/lists/partial" "$work/cache/archives/partial"
echo "deb [signed-by=/usr/share/keyrings/debian-archive-keyring.gpg] http://deb.debian.org/debian trixie main" \
    >"$work/sources.list"
apt_options=(-o Dir::Etc::SourceList="$work/sources.list" -o Dir::Etc::SourceParts=/nonexistent
             -o Dir::State::Lists="$work/lists" -o Dir::Cache="$work/cache" -o APT::Sandbox::User=root)
apt-get "${apt_options[@]}" -qq update
(cd "$work" && apt-get "${apt_options[@]}" -qq download libhdf5-dev)
dpkg -x "$work"/libhdf5-dev_*.deb "$work/root"
include=$work/root/usr/include/hdf5/serial
grep -h 'define H5_VERS_INFO' "$include/H5public.h"
status=0
for source in "$root"/src/io/store/*.cpp; do
    if g++ -std=c++20 -fsyntax-only -Wall -Wextra -Wpedantic -Wno-missing-field-initializers -Werror \
           -I "$root/src" -I "$root/src/io" -isystem "$include" -isystem /usr/include/eigen3 "$source"; then
        echo "ok      ${source#"$root"/}"
    else
        echo "FAILED  ${source#"$root"/}"
        status=1
    fi
done
exit $status
