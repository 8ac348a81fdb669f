#!/usr/bin/env bash
# SIGINT or SIGTERM to a running `fieldsense run`: it stops at the next
# step with exit 128 + the signal and a one-line message saying where a
# resume continues from; the rows so far are whole; `run --resume`
# completes it to the uninterrupted run's metrics.csv and views.csv.
#   tests/stop_signal.sh FIELDSENSE_EXE SOURCE_DIR TRUTH_CACHE
source "$(dirname "$0")/small_run_env.sh"
"$exe" run "${common[@]}" -o "$work/full" > /dev/null 2>&1 || { echo "FAILED: the uninterrupted run"; exit 1; }
fail=0
for sig in INT TERM; do
  dir="$work/$sig"
  "$exe" run "${common[@]}" -o "$dir" > /dev/null 2> "$work/$sig.err" &
  pid=$!
  # Once a checkpoint exists (a resume then starts after t = 0), the signal.
  for _ in $(seq 1 600); do
    [ -f "$dir/checkpoint.h5" ] && break
    kill -0 $pid 2>/dev/null || break
    sleep 0.05
  done
  kill -s "$sig" $pid 2>/dev/null
  wait $pid
  code=$?
  num=$(kill -l "$sig")
  if [ -f "$dir/summary.json" ]; then
    echo "FAILED: SIG$sig: the run ended before the signal (machine too fast for this test?)"; fail=1; continue
  fi
  if [ $code -ne $((128 + num)) ]; then echo "FAILED: SIG$sig: exit $code ($((128 + num)) expected): $(cat "$work/$sig.err")"; fail=1; continue; fi
  if ! grep -qE "stopped by SIG$sig at .* a resume continues from [0-9.]+ s: fieldsense run --resume $dir" "$work/$sig.err"; then
    echo "FAILED: SIG$sig: message: $(cat "$work/$sig.err")"; fail=1; continue
  fi
  if [ -n "$(tail -c 1 "$dir/metrics.csv")" ]; then echo "FAILED: SIG$sig: metrics.csv ends in a torn row"; fail=1; continue; fi
  echo "ok: SIG$sig: exit $code: $(cat "$work/$sig.err")"
  if ! "$exe" run --resume "$dir" -q > /dev/null 2> "$work/resume.err"; then
    echo "FAILED: SIG$sig: resume: $(cat "$work/resume.err")"; fail=1; continue
  fi
  for f in metrics.csv views.csv; do
    if ! cmp -s "$dir/$f" "$work/full/$f"; then echo "FAILED: SIG$sig: the resumed $f differs from the uninterrupted run's"; fail=1; fi
  done
  echo "ok: SIG$sig: resumed to the uninterrupted run"
done
exit $fail
