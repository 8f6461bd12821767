#!/usr/bin/env bash
# Measures the firmware's budgets per grid: builds it with SOAPFILM_GRID=N (static
# storage for exactly that grid), runs the job compiled in under QEMU (-icount shift=0)
# and prints one Markdown table row per grid: RAM (static from the link map plus the
# stack's high-water mark by painting), flash, instructions per phase, and the flow
# arena's parts. Section sizes are checked against the ELF with arm-linux-gnueabihf-size.
#
# Usage: bash budget.sh [GRID...]   (default: 4 6 8 12 16)
set -euo pipefail
cd "$(dirname "$0")"
grids=("$@")
[ ${#grids[@]} -gt 0 ] || grids=(4 6 8 12 16)
elf=target/thumbv7em-none-eabihf/release/soapfilm-firmware-example
kib() { awk -v b="$1" 'BEGIN { printf "%.1f", b / 1024 }'; }
mi() { awk -v i="$1" 'BEGIN { printf "%.1f", i / 1e6 }'; }
echo "| grid | control vertices | RAM static KiB | stack peak KiB | RAM total KiB | flash KiB | tables M instr | steps | per step M instr | whole job M instr | irregular stencil classes KiB | matrix L KiB | Anderson KiB | mesh KiB |"
echo "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"
for g in "${grids[@]}"; do
    SOAPFILM_GRID=$g env -u CARGO_TARGET_DIR cargo build --release -q
    log=$(bash run-qemu.sh "$elf")
    get() { echo "$log" | grep "^$1" | tr ' ' '\n' | grep -A1 -x "$2" | tail -n 1; }
    ram=$(get budget: ram_static); stack=$(get budget: stack_peak); total=$(get budget: ram_total)
    flash=$(get budget: flash); tables=$(get budget: instructions_tables)
    steps_i=$(get budget: instructions_steps); job=$(get budget: instructions_job)
    nv=$(get budget: control_vertices); steps=$(get summary: steps)
    # The ELF agrees with the link-map symbols the firmware read.
    read -r text data bss < <(arm-linux-gnueabihf-size "$elf" | awk 'NR == 2 { print $1, $2, $3 }')
    [ $((data + bss)) -le "$ram" ] && [ $((text + data)) -le $((flash + 4096)) ] || {
        echo "budget.sh: grid $g: ELF sizes (text $text data $data bss $bss) disagree with ram $ram flash $flash" >&2
        exit 1
    }
    # The flow arena's parts in f32 bytes (a class entry: a local index and three weights), from the core's counts (FlowLayout, printed
    # by the firmware): stencil classes of the faces that are not one regular patch with
    # their maps, the matrix L (pattern and values; M is not stored for tau = infinity),
    # Anderson(3)'s 8 vectors of 3 n; the mesh is its three buffers, positions and faces.
    f() { echo "$log" | grep '^layout:' | grep -o "$1: [0-9]*" | awk '{ print $2 }' | head -n 1; }
    irr=$((4 * (3 * $(f irregular_faces) + $(f map_entries) + $(f classes) + 2 + 2 * $(f class_points) + 4 * $(f class_entries))))
    unk=$(f unknowns); nnz=$(f nonzeros)
    mat=$((4 * (unk + 1 + 2 * nnz))); anderson=$((4 * (8 * 3 * unk + 36)))
    faces=$((2 * g * g)); mesh=$((4 * (9 * faces + nv) + nv + 4 * faces + 4 * 3 * faces + 12 * nv + 12 * faces))
    echo "| $g | $nv | $(kib "$ram") | $(kib "$stack") | $(kib "$total") | $(kib "$flash") | $(mi "$tables") | $steps | $(mi $((steps_i / steps))) | $(mi "$job") | $(kib $irr) | $(kib $mat) | $(kib $anderson) | $(kib $mesh) |"
done
