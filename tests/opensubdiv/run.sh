#!/usr/bin/env bash
# Build osd_ref, generate the test meshes into a temporary folder and compare
# soapfilm against OpenSubdiv 3.5.
#   bash tests/opensubdiv/run.sh [path/to/soapfilm] [extra compare.py options]
# Default binary: target/release/soapfilm (relative to the current directory).
# Exit status: 0 iff every check passed.
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
soap="${1:-target/release/soapfilm}"
[ $# -gt 0 ] && shift
osd="$(bash "$here/build.sh" | tail -n 1)"
tmp="$(mktemp -d "${TMPDIR:-/tmp}/soapfilm_osd.XXXXXX")"
trap 'rm -rf "$tmp"' EXIT
python3 "$here/gen_meshes.py" "$tmp" >/dev/null
python3 "$here/compare.py" "$soap" --osd "$osd" --meshes "$tmp" "$@"
