#!/usr/bin/env bash
# Prints how fast the area converges with the refinement level: for each of the paper's
# nine models and each boundary of data/ that is not one of them (the polygons, the unequal
# rings, the washer, the roof with two skylights), the area at levels 0..MAX (default 3),
# the differences between successive levels, the same relative to the finest area, and
# the differences' ratios (4 is second order in the control spacing, 16 fourth; a sign
# change means the floor of the quadrature and the flow's tolerance is reached).
# docs/results.md ("Area by level") quotes it.
#
#   bash tests/area-rate.sh              every model and boundary, levels 0..3
#   bash tests/area-rate.sh 2 catenoid   levels 0..2, only these
set -euo pipefail
cd "$(dirname "$0")/.."
max=${1:-3}
shift || true
names=("$@")
if [ ${#names[@]} -eq 0 ]; then
    names=(freeform-kinks freeform-annulus freeform-saddle helicoid catenoid enneper pavilion
        umbrella palace polygon-3 polygon-4 polygon-5 polygon-6 rings-48-32 washer-64-24
        roof-two-skylights)
fi
cargo build --release -q -p soapfilm
bin=target/release/soapfilm
out=$(mktemp -d)
trap 'rm -rf "$out"' EXIT
for name in "${names[@]}"; do
    areas=()
    for k in $(seq 0 "$max"); do
        case $name in
        freeform-* | helicoid | catenoid | enneper | pavilion | umbrella | palace)
            line=$("$bin" example "$name" --level "$k" --json -q | tail -1)
            ;;
        *)
            points=()
            [[ $name == rings-* ]] && points=(--points on-curve)
            line=$("$bin" solve "data/$name.obj" "${points[@]}" --level "$k" --json -q \
                -o "$out/s.obj" | tail -1)
            ;;
        esac
        areas+=("$(python3 -c 'import json,sys; d=json.loads(sys.argv[1]); print(repr(d["area"]) if d["converged"] else "unconverged")' "$line")")
    done
    python3 - "$name" "${areas[@]}" <<'PY'
import sys
name, areas = sys.argv[1], sys.argv[2:]
if "unconverged" in areas:
    print(f"{name:20s} a level did not converge: {areas}")
    sys.exit()
a = [float(x) for x in areas]
d = [a[i] - a[i + 1] for i in range(len(a) - 1)]
r = [d[i] / d[i + 1] if d[i + 1] != 0 else float("inf") for i in range(len(d) - 1)]
print(f"{name:20s} area " + " ".join(f"{x:.10f}" for x in a)
      + " | differences " + " ".join(f"{x:.2e}" for x in d)
      + " | relative " + " ".join(f"{abs(x) / a[-1]:.1e}" for x in d)
      + " | ratios " + " ".join(f"{x:.1f}" for x in r))
PY
done
