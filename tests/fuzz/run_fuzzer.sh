#!/usr/bin/env bash
# run_fuzzer.sh FUZZER SEEDS WORK SECONDS: runs FUZZER for SECONDS from the
# committed SEEDS (read only) and a working corpus in WORK; a finding (a
# crash, a sanitizer report, a leak, a timeout of 10 s on one input, memory
# over 2 GiB) exits non-zero with the input saved in WORK.
set -euo pipefail
fuzzer=$1 seeds=$2 work=$3 seconds=$4
mkdir -p "$work/corpus" "$work/findings"
"$fuzzer" -max_total_time="$seconds" -timeout=10 -rss_limit_mb=2048 -max_len=65536 -print_final_stats=1 \
  -artifact_prefix="$work/findings/" "$work/corpus" "$seeds" 2>&1 | tail -n 40
exit "${PIPESTATUS[0]}"
