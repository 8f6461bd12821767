#!/usr/bin/env bash
# The firmware's part of CI (called by .ci/run from the repository root; needs
# qemu-system-arm, defmt-print and arm-linux-gnueabihf-size):
# on-target tests on the Cortex-M4F, the job compiled in and a UART job compared bit for
# bit with the host, a bad UART job rejected, and the grid-13 job in 256 KiB of RAM.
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

echo "--- the largest job in 256 KiB of RAM: grid 13 (static storage plus the painted stack's peak)"
# The firmware stops with a stack-overflow error if its stack reaches the static storage.
job13=$(mktemp)
printf 'grid 13\ncorners 0 0.25 0 0.25\nsag 0.05\nend\n' >"$job13" # = RoofJob::builtin(13)
log=$(SOAPFILM_GRID=13 SOAPFILM_RAM_KIB=256 fw)
echo "$log" | grep -E '^budget:'
same "grid 13 in 256 KiB" "$log" "$(host "$job13")"
rm -f "$job13"
