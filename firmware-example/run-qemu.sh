#!/usr/bin/env bash
# Boots a firmware ELF on QEMU's mps2-an386 (Cortex-M4F) with -icount shift=0 (one
# instruction per nanosecond of virtual time, so SysTick counts instructions) and decodes
# its defmt output (semihosting stdout) with defmt-print. The exit status is the
# firmware's (semihosting SYS_EXIT); a run still going after SOAPFILM_QEMU_TIMEOUT
# seconds (default 120) is stopped and fails.
#
# Usage: run-qemu.sh ELF [--job FILE]   (--job: FILE's bytes arrive on UART0, QEMU's
# stdin as its serial port, and the firmware is started with the argument `uart`, so it
# takes its job from there)
set -uo pipefail
elf=${1:?usage: run-qemu.sh ELF [--job FILE]}
shift
serial=(-serial none)
input=/dev/null
semihosting="enable=on,target=native,arg=$(basename "$elf")"
while [ $# -gt 0 ]; do
    case $1 in
        --job)
            if [ $# -lt 2 ] || [ ! -r "$2" ]; then
                echo "run-qemu.sh: --job needs a readable file (got '${2:-}')" >&2
                exit 2
            fi
            serial=(-serial stdio)
            input=$2
            semihosting="$semihosting,arg=uart"
            shift 2
            ;;
        *)
            echo "run-qemu.sh: unknown argument '$1' (expected --job FILE)" >&2
            exit 2
            ;;
    esac
done
if ! command -v defmt-print >/dev/null 2>&1; then
    echo "run-qemu.sh: defmt-print not found: cargo install defmt-print --locked" >&2
    exit 2
fi
limit=${SOAPFILM_QEMU_TIMEOUT:-120}
timeout "$limit" qemu-system-arm -machine mps2-an386 -cpu cortex-m4 -display none \
    -monitor none -nographic "${serial[@]}" \
    -semihosting-config "$semihosting" -icount shift=0 -kernel "$elf" <"$input" |
    defmt-print -e "$elf" --log-format '{s}'
status=("${PIPESTATUS[@]}")
if [ "${status[0]}" -eq 124 ]; then
    echo "run-qemu.sh: QEMU still running after ${limit} s: stopped" >&2
elif [ "${status[1]}" -ne 0 ]; then
    echo "run-qemu.sh: defmt-print failed (status ${status[1]})" >&2
    exit 2
fi
exit "${status[0]}"
