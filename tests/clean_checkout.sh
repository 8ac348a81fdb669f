#!/usr/bin/env bash
# The repository as a user's clone sees it: its tracked files copied into an
# empty directory with nothing beside it, then every shipped config and the
# README's quick commands run from there with the built executable.
#   tests/clean_checkout.sh SOURCE_DIR FIELDSENSE_EXE
# Each config: its ground truth's first 0.6 s (`simulate --until`), then a
# 0.6 s run on that table — the config loads, its mesh resolves inside the
# copy, its part, model, filter, camera and robot are built and step.
set -euo pipefail
src=$1
exe=$2
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
repo="$work/fieldsense"
mkdir -p "$repo"
if git -C "$src" rev-parse --is-inside-work-tree >/dev/null 2>&1; then
  (cd "$src" && git ls-files -z --cached --others --exclude-standard | xargs -0 -I{} sh -c 'test -e "{}" && echo "{}"' |
    tar -cf - -T -) | tar -xf - -C "$repo"
else
  (cd "$src" && tar -cf - --exclude=./build --exclude=./runs --exclude=./.git .) | tar -xf - -C "$repo"
fi
cd "$repo"

fail=0
check() {  # check NAME COMMAND...: runs it, prints its output on failure
  local name=$1
  shift
  if ! out=$("$@" 2>&1); then
    echo "FAILED: $name: $*"
    echo "$out" | tail -20
    fail=1
  else
    echo "ok: $name"
  fi
}

# Nothing in the repository names a folder outside it.
if grep -rIlE '\.\./(\.\./)*shared' --exclude-dir=.git . ; then
  echo "FAILED: the files above name a path outside the repository"
  fail=1
fi

for config in $(find configs -name '*.yaml' | sort); do
  name=$(echo "$config" | tr '/.' '__')
  check "$config: inspect part" "$exe" inspect part "$config" -o "$work/$name.vtp"
  check "$config: ground truth, first 0.6 s" "$exe" simulate "$config" --until 0.6 -q -o "$work/$name.h5"
  check "$config: run, first 0.6 s" "$exe" run "$config" --set ground_truth.file="$work/$name.h5" \
    --set run.end_time=0.6 -q -o "$work/$name-run"
  test -f "$work/$name-run/summary.json" || { echo "FAILED: $config: no summary.json"; fail=1; }
done

# The README's commands that take seconds, as written there.
check "README: version" "$exe" --version
check "README: inspect controlpoints" "$exe" inspect controlpoints data/bunny.obj --count 300 -o "$work/bunny.vtp"
check "README: inspect part" "$exe" inspect part -o "$work/part.vtp" --scan-path "$work/part_scan.txt"
check "README: robot fk" "$exe" robot fk --model ur5 --q 0,-1.57,1.57,-1.57,-1.57,0
# Every path the README's commands name exists in the copy.
for p in $(grep -oE '(configs|data)/[A-Za-z0-9_./-]+\.(yaml|obj)' README.md | sort -u); do
  test -e "$p" || { echo "FAILED: README names $p, not in the repository"; fail=1; }
done
exit $fail
