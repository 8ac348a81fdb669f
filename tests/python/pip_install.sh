#!/usr/bin/env bash
# `pip install --no-build-isolation .` into a fresh venv that sees the
# system's packages (numpy, scipy, setuptools from Debian), then the import
# a new user would try. Arguments: the interpreter, a scratch directory,
# the version the import must print.
set -euo pipefail
python=$1 work=$2 version=$3
src="$(cd "$(dirname "$0")/../.." && pwd)"
rm -rf "$work"
"$python" -m venv --system-site-packages "$work/venv"
# pip builds in a copy-free temporary build directory of setuptools' own.
(cd "$src" && "$work/venv/bin/python" -m pip install --no-build-isolation --no-deps --no-index -q .)
cd "$work"  # not the source tree: the installed package, not python/fieldsense
got=$("$work/venv/bin/python" -c "import fieldsense; print(fieldsense.__version__)")
echo "installed fieldsense $got"
[ "$got" = "$version" ] || { echo "expected version $version, got $got" >&2; exit 1; }
"$work/venv/bin/python" -c "import fieldsense, numpy as np; f = fieldsense.make_filter('dense'); f.add_variables(np.zeros(2), np.ones(2)); assert f.size == 2"
