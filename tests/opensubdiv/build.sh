#!/usr/bin/env bash
# Build the OpenSubdiv 3.5 reference program tests/opensubdiv/build/osd_ref.
# Idempotent: installs libosd-dev/g++ only if missing, rebuilds only if the
# source is newer than the binary.
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
out="$here/build"
mkdir -p "$out"

if [ ! -f /usr/include/opensubdiv/far/patchTable.h ] || ! command -v g++ >/dev/null 2>&1; then
    echo "build.sh: installing libosd-dev g++" >&2
    SUDO=""
    if [ "$(id -u)" != 0 ]; then SUDO="sudo"; fi
    $SUDO apt-get update
    DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y --no-install-recommends libosd-dev g++
fi

if [ ! -x "$out/osd_ref" ] || [ "$here/osd_ref.cpp" -nt "$out/osd_ref" ]; then
    # libosdCPU (libosd-dev -> libosdcpu3.5.0) holds Sdc, Vtr and Far.
    g++ -O2 -std=c++14 -Wall -o "$out/osd_ref.tmp" "$here/osd_ref.cpp" -losdCPU
    mv -f "$out/osd_ref.tmp" "$out/osd_ref"
fi
echo "$out/osd_ref"
