#!/usr/bin/env bash
# Bit-for-bit parity of whole solves between the host (x86-64) and 32-bit ARM (armv7,
# under qemu-arm): the hash of the final control points must match, in f32 and f64.
#   bash tests/parity.sh   (needs the armv7 target, its linker and qemu-user; see .ci/run)
set -euo pipefail
cd "$(dirname "$0")/.."
cargo build --release -q -p soapfilm
cargo build --release -q -p soapfilm --target armv7-unknown-linux-gnueabihf
host=target/release/soapfilm
arm=target/armv7-unknown-linux-gnueabihf/release/soapfilm
hash() { "$@" --json 2>/dev/null | tail -n 1 | python3 -c 'import json,sys; print(json.load(sys.stdin)["positions_hash"])'; }
pass=0
fail=0
while read -r job; do
    [ -z "$job" ] && continue
    # shellcheck disable=SC2086
    a=$(hash $host $job)
    # shellcheck disable=SC2086
    b=$(hash qemu-arm -L /usr/arm-linux-gnueabihf $arm $job)
    if [ -n "$a" ] && [ "$a" = "$b" ]; then
        pass=$((pass + 1))
        echo "same bits  $a  $job"
    else
        fail=$((fail + 1))
        echo "DIFFERENT  host $a arm $b  $job"
    fi
done <<'JOBS'
example catenoid --segments 32 --precision f32
example catenoid --segments 32 --precision f64
example pavilion --level 1 --precision f32
example enneper --precision f32
example helicoid --level 1 --precision f32
example freeform-annulus --precision f32
solve data/saddle.obj --precision f32
solve data/saddle.obj --level 1 --precision f64
JOBS
echo "parity: $pass passed, $fail failed"
[ "$fail" -eq 0 ]
