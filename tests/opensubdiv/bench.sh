#!/usr/bin/env bash
# Evaluation throughput of soapfilm (direct and stencil table) and of OpenSubdiv 3.5
# (PatchMap::FindPatch + PatchTable::EvaluateBasis + combine), on the same mesh and the
# same points, on this machine.
#   bash tests/opensubdiv/bench.sh [REPS]        (default 7 repetitions per pass)
# Environment: OSD_ARGS (extra osd_ref options, e.g. "--level 8 --endcap bspline").
# The mesh (>10k faces, valences 3..9) and points come from
# tests/benches/evaluation.rs through SOAPFILM_BENCH_DUMP.
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
root="$(cd "$here/../.." && pwd)"
reps="${1:-7}"
osd="$(bash "$here/build.sh" | tail -n 1)"
tmp="$(mktemp -d "${TMPDIR:-/tmp}/soapfilm_bench.XXXXXX")"
trap 'rm -rf "$tmp"' EXIT

echo "== soapfilm =="
(cd "$root" && SOAPFILM_BENCH_DUMP="$tmp" SOAPFILM_BENCH_REPS="$reps" \
    cargo bench -q -p soapfilm-tests --bench evaluation) | tee "$tmp/soapfilm.out"
echo
echo "== OpenSubdiv =="
# shellcheck disable=SC2086
"$osd" ${OSD_ARGS:-} bench "$tmp/mesh.obj" "$tmp/points.txt" "$reps" | tee "$tmp/osd.out"

get() { grep '^summary:' "$1" | tr ' ' '\n' | sed -n "s/^$2=//p"; }
direct="$(get "$tmp/soapfilm.out" direct_pts_per_s)"
stencil="$(get "$tmp/soapfilm.out" stencil_pts_per_s)"
build="$(get "$tmp/soapfilm.out" build_s)"
bytes="$(get "$tmp/soapfilm.out" table_bytes)"
osdr="$(get "$tmp/osd.out" osd_pts_per_s)"
osd2="$(get "$tmp/osd.out" osd2_pts_per_s)"
osdb="$(get "$tmp/osd.out" osd_build_s)"
echo
echo "== comparison (median points/s, same points, this machine) =="
echo "(soapfilm computes position, 1st and 2nd derivatives; OpenSubdiv's first row only P, du, dv)"
awk -v d="$direct" -v s="$stencil" -v o="$osdr" -v o2="$osd2" -v b="$build" -v ob="$osdb" -v m="$bytes" 'BEGIN {
    printf "%-40s %14s %12s\n", "", "points/s", "vs OSD"
    printf "%-40s %14.0f %11.2fx\n", "soapfilm direct evaluate", d, d / o
    printf "%-40s %14.0f %11.2fx\n", "soapfilm stencil table evaluate", s, s / o
    printf "%-40s %14.0f %11.2fx\n", "OpenSubdiv FindPatch+EvaluateBasis", o, 1
    printf "%-40s %14.0f %11.2fx\n", "OpenSubdiv, with 2nd derivatives", o2, o2 / o
    printf "one-off: soapfilm stencil table build %.1f ms (%.1f MB); OpenSubdiv refiner+patch table %.1f ms\n",
        b * 1e3, m / 1e6, ob * 1e3
}'
