#!/usr/bin/env bash
# glTF output checks for CI: the Khronos glTF-Validator (npm package gltf-validator, pinned
# in .ci/node/package-lock.json) on every example's .glb and control-mesh .glb and on one
# .gltf pair, failing on any error, warning or info; then the second reader
# (tests/gltf_reader.py) must read every .glb as soapfilm itself does.
set -euo pipefail
cd "$(dirname "$0")/.."
bin=${1:-target/release/soapfilm}
need=""
command -v node >/dev/null 2>&1 || need="$need nodejs"
command -v npm >/dev/null 2>&1 || need="$need npm"
command -v python3 >/dev/null 2>&1 || need="$need python3"
if [ -n "$need" ]; then
    apt-get update -qq
    # shellcheck disable=SC2086
    DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends $need >/dev/null
fi
npm ci --prefix .ci/node --no-audit --no-fund --loglevel=error
echo "gltf-validator $(node -p 'require("./.ci/node/node_modules/gltf-validator/package.json").version')"

out=$(mktemp -d)
trap 'rm -rf "$out"' EXIT
models="catenoid helicoid enneper freeform-kinks freeform-annulus freeform-saddle pavilion umbrella palace"
files=()
solve() {
    if ! "$bin" "$@" --json >/dev/null 2>"$out/log"; then
        echo "soapfilm $*: failed"; cat "$out/log"; exit 1
    fi
}
for m in $models; do
    solve example "$m" --level 1 -o "$out/$m.glb" --control-mesh "$out/$m.control.glb"
    files+=("$out/$m.glb" "$out/$m.control.glb")
done
solve example enneper --segments 16 -o "$out/enneper.gltf" --control-mesh "$out/enneper.control.gltf"
files+=("$out/enneper.gltf" "$out/enneper.control.gltf")
node .ci/validate-gltf.mjs "${files[@]}"

# The second reader and soapfilm read the same control mesh from every .glb.
for m in $models; do
    python3 tests/gltf_reader.py "$out/$m.glb" >"$out/py.json"
    "$bin" solve "$out/$m.glb" --max-steps 0 --json 2>/dev/null | tail -n 1 >"$out/sf.json"
    python3 - "$m" "$out/py.json" "$out/sf.json" <<'PY'
import json, sys
m, py, sf = sys.argv[1], json.load(open(sys.argv[2])), json.load(open(sys.argv[3]))
c = py["control_mesh"]
got = (c["vertices"], c["faces"], c["positions_hash"])
want = (sf["control_vertices"], sf["faces"], sf["positions_hash"])
if got != want:
    sys.exit(f"{m}: gltf_reader.py read {got}, soapfilm read {want}")
print(f"{m}: both readers: {got[0]} control points, {got[1]} faces, hash {got[2]}")
PY
done
