# Sourced by the executable's script tests: their arguments
# (FIELDSENSE_EXE SOURCE_DIR TRUTH_CACHE), a scratch directory removed on
# exit, and the small scenario's run options (`common`).
set -uo pipefail
exe=$1
src=$2
cache=$3
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
common=("$src/configs/small.yaml" --set "ground_truth.cache_dir=$cache" --set run.checkpoint_every=2 -q)
