#!/usr/bin/env bash
# The C checks of soapfilm's C interface, for anyone to re-run:
#  1. include/soapfilm.h is what cbindgen makes of ffi/ now;
#  2. the host C program (ffi/c/host.c) against the static library: the roof job's
#     bits, sliced and in one call, an analytic plane in f64, every error code;
#     prints "c-host: ok"; and the README's C example builds and runs;
#  3. the C firmware (ffi/firmware) for the Cortex-M4F under QEMU's mps2-an386: the Rust
#     firmware's roof job in a PLC-style loop, one bounded step per scan cycle; prints
#     "c-firmware: grid G hash H cycles N max_cycle_instructions M", checks that H and
#     the pins' hash are what the Rust firmware's job gives (its host twin,
#     tests/examples/firmware_job.rs, which CI keeps bit-identical to the device) and
#     that no cycle took 500 k instructions or more.
# Exits non-zero on any failure. Needs cc, gcc-arm-none-eabi, libnewlib-arm-none-eabi,
# qemu-system-arm and the thumbv7em-none-eabihf target (.ci/run installs them).
#
# Environment: SOAPFILM_C_GRID (default 16), SOAPFILM_C_WORK (work limit per cycle,
# thousands of instructions; default 400), SOAPFILM_QEMU_TIMEOUT (seconds, default 120).
set -euo pipefail
cd "$(dirname "$0")/.."
grid=${SOAPFILM_C_GRID:-16}
work=${SOAPFILM_C_WORK:-400}
limit=${SOAPFILM_QEMU_TIMEOUT:-120}
bound=500000
target=${CARGO_TARGET_DIR:-target}
out="$target/c-check"
mkdir -p "$out"
fail() { echo "ffi/check.sh: $*" >&2; exit 1; }

cargo test -q --release -p soapfilm-ffi --test header >/dev/null 2>"$out/header.log" ||
    { cat "$out/header.log" >&2; fail "include/soapfilm.h is stale"; }

# The host program against the host's static library.
cargo build -q --release -p soapfilm-ffi
cc -std=c11 -O2 -Wall -Wextra -Werror -ffp-contract=off -Iinclude -Iffi/c ffi/c/host.c \
    "$target/release/libsoapfilm_ffi.a" -lm -lpthread -ldl -o "$out/host"
"$out/host" | tee "$out/host.txt"
grep -qx 'c-host: ok' "$out/host.txt" || fail "the host C program did not pass"
# The README's complete example must build and run as printed.
awk '/^## Using soapfilm from C/{f=1} f&&/^```c$/{c=1;next} c&&/^```$/{exit} c{print}' README.md \
    >"$out/readme.c"
[ -s "$out/readme.c" ] || fail "no C example in the README's 'Using soapfilm from C'"
cc -std=c11 -O2 -Wall -Wextra -Werror -Iinclude "$out/readme.c" "$target/release/libsoapfilm_ffi.a" \
    -lm -lpthread -ldl -o "$out/readme"
"$out/readme" >"$out/readme.txt" || fail "the README's C example failed"
grep -q '^steps [0-9]* area ' "$out/readme.txt" || fail "the README's C example printed no result"

# The firmware against the Cortex-M4F static library (the staticlib alone: no cdylib
# for bare metal).
cargo rustc -q --release -p soapfilm-ffi --target thumbv7em-none-eabihf --crate-type staticlib
lib="$target/thumbv7em-none-eabihf/release/libsoapfilm_ffi.a"
arm-none-eabi-gcc -std=gnu11 -O2 -Wall -Wextra -Werror -mcpu=cortex-m4 -mthumb \
    -mfloat-abi=hard -mfpu=fpv4-sp-d16 -ffp-contract=off -ffunction-sections -fdata-sections \
    -DGRID="$grid" -DWORK_LIMIT="$work" -Iinclude -Iffi/c -nostartfiles -T ffi/firmware/link.ld \
    -Wl,--gc-sections -Wl,-z,noexecstack ffi/firmware/main.c ffi/firmware/board.c "$lib" \
    -lc -lgcc -o "$out/firmware.elf"
status=0
timeout "$limit" qemu-system-arm -machine mps2-an386 -cpu cortex-m4 -display none \
    -monitor none -serial none -semihosting-config enable=on,target=native -icount shift=0 \
    -kernel "$out/firmware.elf" >"$out/firmware.txt" 2>&1 || status=$?
if [ "$status" -ne 0 ]; then
    cat "$out/firmware.txt" >&2
    [ "$status" -eq 124 ] && fail "QEMU still running after $limit s"
    fail "the C firmware failed (QEMU status $status)"
fi
line=$(grep '^c-firmware: grid' "$out/firmware.txt") || fail "no c-firmware line"
hash=$(sed -n 's/.* hash \([0-9a-f]*\) .*/\1/p' <<<"$line")
max=$(sed -n 's/.* max_cycle_instructions \([0-9]*\)$/\1/p' <<<"$line")
pins=$(sed -n 's/.*pins_hash \([0-9a-f]*\) .*/\1/p' "$out/firmware.txt")

# What the Rust firmware's job gives for the same grid.
rust=$(cargo run -q --release -p soapfilm-tests --example firmware_job -- --grid "$grid" | grep '^summary:')
want_hash=$(sed -n 's/.* hash \([0-9a-f]*\) .*/\1/p' <<<"$rust")
want_pins=$(sed -n 's/.* pins_hash \([0-9a-f]*\) .*/\1/p' <<<"$rust")
echo "$line"
grep '^c-firmware-' "$out/firmware.txt" >&2 || true
[ -n "$want_hash" ] && [ "$hash" = "$want_hash" ] ||
    fail "control points hash $hash, the Rust firmware's is $want_hash"
[ "$pins" = "$want_pins" ] || fail "pins hash $pins, the Rust firmware's is $want_pins"
[ "$max" -lt "$bound" ] || fail "a cycle took $max instructions (bound $bound)"
size=$(stat -c %s "$lib")
arm-none-eabi-strip --strip-debug -o "$out/libsoapfilm_ffi.a" "$lib"
echo "c-firmware-library: $(stat -c %s "$out/libsoapfilm_ffi.a") bytes stripped of debug info ($size with it)" >&2
