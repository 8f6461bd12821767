#!/usr/bin/env bash
# Panic call sites in the release firmware, per function: every call or branch to a
# panic entry (core::panicking::*, slice index failures, unwrap/expect failures) is
# given to the function symbol that contains it. Prints one line per function
# ("COUNT FUNCTION", most first) and a total for the core's functions.
#   bash firmware-example/panic-sites.sh [ELF]     (default: the release firmware, built)
# With SOAPFILM_MAX_CORE_PANICS=N it fails when the core has more than N sites.
set -euo pipefail
cd "$(dirname "$0")"
elf=${1:-}
if [ -z "$elf" ]; then
    env -u CARGO_TARGET_DIR cargo build --release -q
    elf=target/thumbv7em-none-eabihf/release/soapfilm-firmware-example
fi
objdump=$(command -v llvm-objdump || true)
[ -n "$objdump" ] || { echo "panic-sites: llvm-objdump is needed (Debian: llvm)"; exit 2; }
sites=$("$objdump" -d --demangle --no-show-raw-insn "$elf" | awk '
    # A function starts at a symbol line; mapping symbols ($t, $d) are not functions.
    /^[0-9a-f]+ <.*>:$/ {
        name = $0; sub(/^[0-9a-f]+ </, "", name); sub(/>:$/, "", name)
        if (name !~ /^\$/) fn = name
        next
    }
    /\t(bl|blx|b|b\.w|bne|beq|bhs|blo|bhi|bls|bge|blt|bgt|ble|bmi|bpl|bcs|bcc)(\.w)?\t/ {
        if ($0 ~ /core::panicking::|slice_index_fail|slice_end_index_len_fail|slice_start_index_len_fail|slice_index_order_fail|index_len_fail|panic_bounds_check|unwrap_failed|expect_failed|len_mismatch_fail|str_index_overflow_fail|core::panicking/) print fn
    }' | sed -E 's/::h[0-9a-f]{16}$//; s/\$LT\$/</g; s/\$GT\$/>/g; s/\$C\$/,/g; s/\$u20\$/ /g; s/\.\./::/g' \
    | sort | uniq -c | sort -rn)
echo "$sites"
core=$(echo "$sites" | awk '$2 ~ /^soapfilm_core::/ || $2 ~ /^<soapfilm_core::/ {s += $1} END {print s + 0}')
all=$(echo "$sites" | awk '{s += $1} END {print s + 0}')
echo "panic-sites: core $core, all $all"
if [ -n "${SOAPFILM_MAX_CORE_PANICS:-}" ] && [ "$core" -gt "$SOAPFILM_MAX_CORE_PANICS" ]; then
    echo "panic-sites: the core has $core panic call sites, more than $SOAPFILM_MAX_CORE_PANICS"
    exit 1
fi
