#!/usr/bin/env bash
# run_fuzzer.sh FUZZER SEEDS WORK RUNS SEED: replays the committed SEEDS (read
# only), then runs FUZZER for RUNS inputs with random seed SEED (0: a new one
# each time) from a fresh working corpus in WORK, so that a test run starts
# where every other one does. A finding (a crash, a sanitizer report, a leak,
# a timeout of 10 s on one input, memory over 2 GiB) exits non-zero with the
# input saved in WORK/findings (kept across runs until removed).
set -euo pipefail
fuzzer=$1 seeds=$2 work=$3 runs=$4 seed=$5
rm -rf "$work/corpus"
mkdir -p "$work/corpus" "$work/findings"
"$fuzzer" -runs="$runs" -seed="$seed" -max_total_time=600 -timeout=10 -rss_limit_mb=2048 -max_len=65536 \
  -print_final_stats=1 -artifact_prefix="$work/findings/" "$work/corpus" "$seeds" 2>&1 | tail -n 40
exit "${PIPESTATUS[0]}"
