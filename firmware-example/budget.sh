#!/usr/bin/env bash
# Measures the firmware's budgets per grid: builds it with SOAPFILM_GRID=N (static
# storage for exactly that grid), runs the job compiled in under QEMU (-icount shift=0)
# and prints one Markdown table row per grid: RAM (static from the link map plus the
# stack's high-water mark by painting), flash, instructions per phase, and where the
# arenas' bytes go (from the const layout the statics are declared with). Section sizes
# are checked against the ELF with arm-linux-gnueabihf-size. SOAPFILM_RAM_KIB, if set,
# links each build with that much RAM (a row that does not fit then fails the script).
#
# Usage: bash budget.sh [GRID...]   (default: 2 4 8 12 16)
set -euo pipefail
cd "$(dirname "$0")"
grids=("$@")
[ ${#grids[@]} -gt 0 ] || grids=(2 4 8 12 16)
elf=target/thumbv7em-none-eabihf/release/soapfilm-firmware-example
kib() { awk -v b="$1" 'BEGIN { printf "%.1f", b / 1024 }'; }
mi() { awk -v i="$1" 'BEGIN { printf "%.2f", i / 1e6 }'; }
echo "| grid | control vertices | RAM static KiB | stack peak KiB | RAM total KiB | flash KiB | setup M instr | steps | per step M instr | measures M instr | pins M instr | whole job M instr | mesh KiB | Hessian KiB | vectors KiB |"
echo "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"
for g in "${grids[@]}"; do
    SOAPFILM_GRID=$g env -u CARGO_TARGET_DIR cargo build --release -q
    log=$(bash run-qemu.sh "$elf") || { echo "budget.sh: grid $g failed:" >&2; echo "$log" | tail -n 3 >&2; exit 1; }
    get() { echo "$log" | grep "^$1" | tr ' ' '\n' | grep -A1 -x "$2" | tail -n 1; }
    ram=$(get budget: ram_static); stack=$(get budget: stack_peak); total=$(get budget: ram_total)
    flash=$(get budget: flash); setup=$(get budget: instructions_setup)
    steps_i=$(get budget: instructions_steps); measures=$(get budget: instructions_measures)
    pins=$(get budget: instructions_pins); job=$(get budget: instructions_job)
    nv=$(get budget: control_vertices); steps=$(get summary: steps)
    mesh=$(get arenas: mesh); hessian=$(get arenas: hessian); vectors=$(get arenas: vectors)
    # The ELF agrees with the link-map symbols the firmware read.
    read -r text data bss < <(arm-linux-gnueabihf-size "$elf" | awk 'NR == 2 { print $1, $2, $3 }')
    [ $((data + bss)) -le "$ram" ] && [ $((text + data)) -le $((flash + 4096)) ] || {
        echo "budget.sh: grid $g: ELF sizes (text $text data $data bss $bss) disagree with ram $ram flash $flash" >&2
        exit 1
    }
    echo "| $g | $nv | $(kib "$ram") | $(kib "$stack") | $(kib "$total") | $(kib "$flash") | $(mi "$setup") | $steps | $(mi $((steps_i / steps))) | $(mi "$measures") | $(mi "$pins") | $(mi "$job") | $(kib "$mesh") | $(kib "$hessian") | $(kib "$vectors") |"
done
