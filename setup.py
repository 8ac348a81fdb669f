"""Builds fieldsense._core with the project's CMake (pyproject.toml).

The version is the CMake project's. FIELDSENSE_CMAKE_ARGS (shell words) is
passed to CMake's configure step, e.g. the dev preset's flags so that a
ccache shared with that build serves the compile; FIELDSENSE_BUILD_JOBS
sets the build's parallelism (default 2).
"""

import os
import re
import shlex
import subprocess
import sys
from pathlib import Path

from setuptools import Extension, setup
from setuptools.command.build_ext import build_ext

ROOT = Path(__file__).resolve().parent
(ROOT / "build" / "pip").mkdir(parents=True, exist_ok=True)  # setuptools' build and egg-info, out of the sources


def project_version():
    text = (ROOT / "CMakeLists.txt").read_text()
    match = re.search(r"project\(fieldsense VERSION ([0-9.]+)", text)
    if not match:
        raise RuntimeError("CMakeLists.txt: no 'project(fieldsense VERSION x.y.z'")
    return match.group(1)


class CMakeBuild(build_ext):
    def build_extension(self, ext):
        out = Path(self.get_ext_fullpath(ext.name)).resolve().parent
        build = Path(self.build_temp).resolve() / "cmake"
        configure = [
            "cmake", "-S", str(ROOT), "-B", str(build),
            "-DCMAKE_BUILD_TYPE=Release",
            f"-DPython3_EXECUTABLE={sys.executable}",
            "-DFIELDSENSE_PYTHON=ON",
            "-DFIELDSENSE_BUILD_TESTS=OFF",
            "-DFIELDSENSE_BUILD_BENCH=OFF",
            "-DFIELDSENSE_SHARED_CORE=OFF",
            f"-DFIELDSENSE_PYTHON_OUTPUT_DIR={out}",
        ] + shlex.split(os.environ.get("FIELDSENSE_CMAKE_ARGS", ""))
        subprocess.check_call(configure)
        jobs = os.environ.get("FIELDSENSE_BUILD_JOBS", "2")
        subprocess.check_call(["cmake", "--build", str(build), "--target", "fieldsense_python", "-j", jobs])


setup(
    version=project_version(),
    packages=["fieldsense"],
    package_dir={"": "python"},
    ext_modules=[Extension("fieldsense._core", sources=[])],
    cmdclass={"build_ext": CMakeBuild},
    options={"build": {"build_base": "build/pip"}, "egg_info": {"egg_base": "build/pip"}},
    zip_safe=False,
)
