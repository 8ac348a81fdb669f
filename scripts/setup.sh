#!/usr/bin/env bash
# One idempotent set-up for fieldsense on Debian 12: installs exactly the
# Debian packages the project needs (skipping those already installed) and
# makes OpenBLAS' OpenMP build the BLAS/LAPACK that CHOLMOD loads.
# Nothing is downloaded from anywhere but the Debian archive.
set -euo pipefail

packages=(
  # toolchain
  g++ make cmake git pkg-config ccache
  # core numerics
  libeigen3-dev libsuitesparse-dev libsundials-dev libblas-dev liblapack-dev libembree-dev libhdf5-dev gnuplot-nox
  # geometry
  libnanoflann-dev libtinyobjloader-dev
  # BLAS under CHOLMOD: the OpenMP build (the pthreads build hangs under OpenMP)
  libopenblas0-openmp
  # tests and benchmarks; clang with libFuzzer and its OpenMP runtime for the fuzz targets
  libgtest-dev libgmock-dev libbenchmark-dev clang libclang-rt-dev libomp-dev
  # runner
  libcli11-dev libyaml-cpp-dev nlohmann-json3-dev libpugixml-dev zlib1g-dev libspdlog-dev
  # the benchmark report (bench/report.py, standard library only)
  python3
  # the Python package (python/, pip install .), its tests and examples
  python3-dev pybind11-dev python3-pybind11 python3-numpy python3-scipy python3-pytest python3-h5py
  python3-setuptools python3-wheel python3-venv python3-pip python3-matplotlib
)

SUDO=""
if [ "$(id -u)" -ne 0 ]; then SUDO="sudo"; fi

missing=()
for p in "${packages[@]}"; do
  if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed"; then
    missing+=("$p")
  fi
done

if [ ${#missing[@]} -gt 0 ]; then
  echo "setup: installing ${missing[*]}"
  export DEBIAN_FRONTEND=noninteractive
  # A fresh machine has no package lists: update first, once.
  $SUDO apt-get update -qq
  $SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}"
else
  echo "setup: all ${#packages[@]} packages already installed"
fi

# Select OpenBLAS (OpenMP build) for libblas.so.3 and liblapack.so.3. Other
# providers (netlib, the pthreads OpenBLAS with its higher priority) may be
# installed too; pin the choice explicitly.
arch=$(dpkg-architecture -qDEB_HOST_MULTIARCH 2>/dev/null || gcc -dumpmachine)
for lib in libblas.so.3 liblapack.so.3; do
  target="/usr/lib/${arch}/openblas-openmp/${lib}"
  name="${lib}-${arch}"
  current=$(update-alternatives --query "$name" 2>/dev/null | awk '/^Value:/{print $2}')
  if [ "$current" != "$target" ]; then
    echo "setup: selecting $target for $lib system-wide (undo: update-alternatives --auto $name)"
    $SUDO update-alternatives --set "$name" "$target"
  fi
done
echo "setup: done"
