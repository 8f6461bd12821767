#!/usr/bin/env bash
# Runs every fuzz target for SECONDS each (libFuzzer through cargo-fuzz, nightly) on top
# of its checked-in corpus, and prints one line per target: executions and coverage from
# libFuzzer's final `#N DONE cov: C ft: F corp: ...` line. Stops at the first crash,
# timeout or out-of-memory with the target's name and the artifact that reproduces it
# (`cargo +nightly fuzz run TARGET ARTIFACT` replays it).
#
# New inputs go to fuzz/target/corpus/TARGET (not checked in), so runs leave the
# checked-in corpus as it is; `cargo fuzz cmin` before adding any to fuzz/corpus/.
#
#   bash fuzz/run.sh 30            every target, 30 s each
#   bash fuzz/run.sh 300 obj gltf  only these
#
# FUZZ_TIMEOUT (seconds, default 10) is how long one input may run before it counts as a
# hang; a campaign niced beside other work wants more, since its share of the CPU falls.
set -euo pipefail
cd "$(dirname "$0")/.."
seconds=${1:?usage: fuzz/run.sh SECONDS [TARGET...]}
shift
targets=("$@")
if [ ${#targets[@]} -eq 0 ]; then
    targets=(obj gltf loops points uart_job control_mesh evaluate ffi)
fi
toolchain=${FUZZ_TOOLCHAIN:-nightly}
timeout=${FUZZ_TIMEOUT:-10}

start=$(date +%s)
cargo "+$toolchain" fuzz build
echo "fuzz targets built in $(($(date +%s) - start)) s"

mkdir -p fuzz/target/logs
for t in "${targets[@]}"; do
    scratch=fuzz/target/corpus/$t
    mkdir -p "$scratch" "fuzz/corpus/$t" "fuzz/artifacts/$t"
    log=fuzz/target/logs/$t.log
    dict=()
    [ -f "fuzz/dicts/$t.dict" ] && dict=("-dict=fuzz/dicts/$t.dict")
    t0=$(date +%s)
    status=0
    cargo "+$toolchain" fuzz run "$t" "$scratch" "fuzz/corpus/$t" -- \
        -max_total_time="$seconds" -rss_limit_mb=2048 -timeout="$timeout" \
        -artifact_prefix="fuzz/artifacts/$t/" "${dict[@]}" >"$log" 2>&1 || status=$?
    elapsed=$(($(date +%s) - t0))
    if [ "$status" -ne 0 ]; then
        artifact=$(grep -oE "(Test unit written to|artifact_prefix.*; Test unit written to) [^ ]+" "$log" | tail -1 | awk '{print $NF}')
        kind=$(grep -m1 -oE "ERROR: libFuzzer: [a-z-]+|panicked at [^:]+:[0-9]+:[0-9]+" "$log" || true)
        echo "FAILED: fuzz target $t after $elapsed s: ${kind:-exit $status}"
        echo "artifact: ${artifact:-none written (see $log)}"
        grep -m1 -A3 "panicked at" "$log" || tail -n 30 "$log"
        echo "replay: cargo +$toolchain fuzz run $t ${artifact:-ARTIFACT}"
        exit 1
    fi
    done_line=$(grep -E "^#[0-9]+[[:space:]]+DONE" "$log" | tail -1)
    if [ -z "$done_line" ]; then
        echo "FAILED: fuzz target $t: no final stats line (see $log)"
        tail -n 20 "$log"
        exit 1
    fi
    runs=$(sed -E 's/^#([0-9]+).*/\1/' <<<"$done_line")
    cov=$(grep -oE "cov: [0-9]+" <<<"$done_line" | awk '{print $2}')
    ft=$(grep -oE "ft: [0-9]+" <<<"$done_line" | awk '{print $2}')
    corp=$(grep -oE "corp: [0-9]+/[0-9]+[a-zA-Z]*" <<<"$done_line" | awk '{print $2}')
    rate=$(grep -oE "exec/s: [0-9]+" <<<"$done_line" | awk '{print $2}')
    rss=$(grep -oE "rss: [0-9]+Mb" <<<"$done_line" | awk '{print $2}')
    printf '%-12s %10s runs  %6s exec/s  cov %5s  ft %6s  corpus %-12s rss %-7s %4s s\n' \
        "$t" "$runs" "$rate" "$cov" "$ft" "$corp" "$rss" "$elapsed"
done
echo "fuzzing: ${#targets[@]} targets, ${seconds} s each, no crash; $(($(date +%s) - start)) s in all"
