#!/usr/bin/env bash
# Runs every cargo-fuzz target (or those named) for SECONDS each, one after the
# other (JOBS=2 runs two at once), with its seed corpus and dictionary, at the
# lowest priority, and prints for the record (docs/reliability.md, "Fuzzing")
# each run's start (UTC), time, executions, corpus and coverage, and its findings
# (crash, leak, timeout or out-of-memory artifacts).
#
#   bash fuzz/run_all.sh 3600                    # every target, an hour each
#   bash fuzz/run_all.sh 600 torque_file sweep_file
#
# Needs the nightly toolchain and cargo-fuzz (`cargo install cargo-fuzz`). The
# corpora (fuzz/corpus/NAME, grown from fuzz/seeds.py's seeds), the artifacts
# (fuzz/artifacts/NAME) and the logs (fuzz/logs) are kept between runs and not
# committed. Inputs are at most MAX_LEN bytes (default 4096; the mcap_log target's
# 65536, its seeds being whole logs of a few kilobytes; the c_interface target's
# 8192, its seeds a whole scenario, up to 4.7 kB, and the operations after it).
set -euo pipefail
cd "$(dirname "$0")"
if [ $# -lt 1 ] || ! [[ "$1" =~ ^[0-9]+$ ]]; then
    echo "usage: bash fuzz/run_all.sh SECONDS [TARGET...]" >&2
    exit 2
fi
seconds=$1
shift
targets=("$@")
if [ ${#targets[@]} -eq 0 ]; then
    targets=(scenario torque_file angle_file sweep_file mcap_log c_interface net_packet)
fi
jobs=${JOBS:-1}
max_len=${MAX_LEN:-4096}

echo "== building ${targets[*]} (-O, nightly)"
nice -n 19 cargo +nightly fuzz build -O >/dev/null
python3 seeds.py corpus
mkdir -p logs

run_one() {
    local t=$1 log
    log="logs/$t-$(date -u +%Y%m%dT%H%M%S).log"
    mkdir -p "artifacts/$t"
    local before
    before=$(find "artifacts/$t" -type f | wc -l)
    local start
    start=$(date -u '+%Y-%m-%d %H:%M')
    local t0=$SECONDS
    # -O as built above; the corpus directory first, so new inputs go there.
    nice -n 19 cargo +nightly fuzz run -O "$t" "corpus/$t" -- \
        -dict="$t.dict" -max_total_time="$seconds" -max_len="$(case "$t" in mcap_log) echo "${MAX_LEN:-65536}" ;; c_interface) echo "${MAX_LEN:-8192}" ;; *) echo "$max_len" ;; esac)" \
        -print_final_stats=1 -artifact_prefix="artifacts/$t/" >"$log" 2>&1 || true
    local took=$((SECONDS - t0))
    local execs cov ft corp findings
    execs=$(grep -o 'stat::number_of_executed_units: [0-9]*' "$log" | tail -1 | grep -o '[0-9]*$' || true)
    cov=$(grep -Eo 'cov: [0-9]+' "$log" | tail -1 | grep -Eo '[0-9]+' || true)
    ft=$(grep -Eo 'ft: [0-9]+' "$log" | tail -1 | grep -Eo '[0-9]+' || true)
    # libFuzzer's own corpus (the inputs of new coverage, kept in memory), and
    # the files in the corpus directory (every input ever added).
    corp="$(grep -Eo 'corp: [0-9]+/[0-9]+[a-zA-Z]*' "$log" | tail -1 | cut -d' ' -f2 || true) ($(find "corpus/$t" -type f | wc -l) files)"
    findings=$(( $(find "artifacts/$t" -type f | wc -l) - before ))
    printf '%s\t%s UTC\t%d s\t%s executions (%s/s)\tcorpus %s inputs\tcoverage %s points, %s features\t%d new findings\t%s\n' \
        "$t" "$start" "$took" "${execs:-?}" "$(( ${execs:-0} / (took > 0 ? took : 1) ))" "$corp" "${cov:-?}" "${ft:-?}" \
        "$findings" "$log"
    if [ "$findings" -gt 0 ]; then
        grep -E '^(==[0-9]+==|thread .* panicked|SUMMARY)' "$log" | head -5 | sed 's/^/    /'
        find "artifacts/$t" -type f -newer "$log" -o -type f -cnewer "$log" | head -5 | sed 's/^/    /'
    fi
}

echo "== fuzzing ${targets[*]}: $seconds s each, $jobs at a time"
printf 'target\tstarted\ttime\texecutions\tcorpus\tcoverage\tfindings\tlog\n'
running=0
for t in "${targets[@]}"; do
    run_one "$t" &
    running=$((running + 1))
    if [ "$running" -ge "$jobs" ]; then
        wait -n
        running=$((running - 1))
    fi
done
wait
