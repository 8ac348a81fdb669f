#!/usr/bin/env bash
# A write that fails (a file-size limit standing in for a full disk) ends
# the run with exit 1 and a message naming the file; the run directory
# stays resumable, and the resumed run completes.
#   tests/full_disk.sh FIELDSENSE_EXE SOURCE_DIR TRUTH_CACHE
source "$(dirname "$0")/small_run_env.sh"
# The ground truth first, without a limit (it is cached for what follows).
"$exe" run "${common[@]}" --until 0.3 -o "$work/warm" > /dev/null 2>&1 || { echo "FAILED: warm-up run"; exit 1; }
fail=0
for limit in 2 40 80 150; do  # KiB: config.yaml, a VTK file, the checkpoint's data, its close
  dir="$work/run$limit"
  err=$(bash -c "ulimit -f $limit; trap '' XFSZ; exec \"\$0\" \"\$@\"" "$exe" run "${common[@]}" -o "$dir" 2>&1 >/dev/null)
  code=$?
  if [ $code -ne 1 ]; then echo "FAILED: limit $limit KiB: exit $code (1 expected): $err"; fail=1; continue; fi
  if ! echo "$err" | grep -qE "error: $dir/[a-z_0-9.]+(\.tmp)?: .*(a full disk|write failed|writing|closing failed)"; then
    echo "FAILED: limit $limit KiB: the message does not name the file: $err"; fail=1; continue
  fi
  echo "ok: limit $limit KiB: $err"
  # What was written stays usable: the run resumes (or starts over) and ends.
  if [ -f "$dir/config.yaml" ] && [ -s "$dir/config.yaml" ]; then
    if ! "$exe" run --resume "$dir" -q > /dev/null 2>"$work/resume.err"; then
      echo "FAILED: limit $limit KiB: resume: $(cat "$work/resume.err")"; fail=1; continue
    fi
    test -f "$dir/summary.json" || { echo "FAILED: limit $limit KiB: resumed run has no summary.json"; fail=1; }
    echo "ok: limit $limit KiB: resumed to the end"
  fi
done
exit $fail
