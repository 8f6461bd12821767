#!/usr/bin/env bash
# Boots the firmware ELF ($1) on QEMU's mps2-an386 (Cortex-M4F); output and the exit
# status come through semihosting; a hung run is stopped after 120 s.
set -euo pipefail
exec timeout 120 qemu-system-arm -machine mps2-an386 -cpu cortex-m4 -display none \
    -monitor none -serial none -nographic \
    -semihosting-config enable=on,target=native -icount shift=0 -kernel "$1"
