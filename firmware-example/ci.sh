#!/usr/bin/env bash
# The firmware's part of CI (called by .ci/run from the repository root; needs
# qemu-system-arm, defmt-print and arm-linux-gnueabihf-size):
# on-target tests on the Cortex-M4F, the job compiled in and a UART job compared bit for
# bit with the host, a bad UART job rejected, the 289-control-vertex roof (grid 16)
# linked with 64 KiB of RAM within its instruction and flash budgets, and the largest
# job that fits 128 KiB (grid 24), each compared bit for bit with the host.
set -euo pipefail
cd "$(dirname "$0")/.."
# The firmware keeps its own target directory (firmware-example/target).
fw() { (cd firmware-example && env -u CARGO_TARGET_DIR cargo run --release -q -- "$@"); }
host() { cargo run --release -q -p soapfilm-tests --example firmware_job -- "$@"; }
results() { grep -E '^(pins row|summary:)'; }
same() { # label, device output, host output
    if [ "$(echo "$2" | results)" != "$(echo "$3" | results)" ]; then
        echo "$1: firmware and host disagree:"
        diff <(echo "$2" | results) <(echo "$3" | results) || true
        exit 1
    fi
    echo "$1: same pin bed, summary and bits on the host and the Cortex-M4F"
}

echo "--- on-target tests (cargo test, thumbv7em-none-eabihf under QEMU)"
(cd firmware-example && env -u CARGO_TARGET_DIR cargo test)

echo "--- the job compiled in"
log=$(fw)
echo "$log" | grep -E '^(summary|budget|stack peaks):'
same "job compiled in" "$log" "$(host)"

echo "--- a job over UART0"
log=$(fw --job jobs/roof-4.txt)
echo "$log" | grep -E '^(summary|budget):'
same "UART job" "$log" "$(host firmware-example/jobs/roof-4.txt)"

echo "--- a bad job over UART0 is rejected"
bad=$(mktemp)
printf 'grid 4\ncorners 0 0.1 0\nsag 0.02\nend\n' >"$bad"
set +e
log=$(fw --job "$bad" 2>&1)
status=$?
set -e
rm -f "$bad"
echo "$log" | tail -n 1
if [ "$status" -ne 2 ] || ! echo "$log" | grep -q '^error: job line 2: `corners` takes 4 value(s)$'; then
    echo "the bad job was not rejected as expected (status $status)"; exit 1
fi

# A job built for grid G, linked with K KiB of RAM (the firmware stops with a
# stack-overflow error if its stack reaches its static storage), compared with the host.
in_ram() { # grid, KiB
    local log
    log=$(SOAPFILM_GRID=$1 SOAPFILM_RAM_KIB=$2 fw)
    echo "$log" | grep -E '^(summary|budget|stack peaks|arenas):'
    same "grid $1 in $2 KiB" "$log" "$(host --grid "$1")"
    BUDGET=$(echo "$log" | grep '^budget:')
}
get() { echo "$BUDGET" | tr ' ' '\n' | grep -A1 -x "$1" | tail -n 1; }

echo "--- the roof panel of 289 control vertices (grid 16) in 64 KiB of RAM"
in_ram 16 64
instructions=$(get instructions_job)
flash=$(get flash)
echo "grid 16: $(get ram_total) bytes of RAM, $instructions instructions, $flash bytes of flash"
if [ "$instructions" -gt 100000000 ] || [ "$flash" -gt $((256 * 1024)) ]; then
    echo "grid 16 is over its budget: at most 100 M instructions and 256 KiB of flash"
    exit 1
fi

echo "--- the largest job in 128 KiB of RAM: grid 24"
in_ram 24 128
