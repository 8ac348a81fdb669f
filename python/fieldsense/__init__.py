"""fieldsense: active perception of temperature fields.

The estimator core (geometry, heat models, filters, sensing, planning) and
the runner's pieces (emulated UR, IR camera, ground truth, the experiment),
with numpy arrays in and out. Units SI (m, s, K, W); poses are 4 × 4 arrays
named by their frames (X_WC: the camera C in the world W). docs/python.md
is the reference.
"""

from fieldsense._core import (  # noqa: F401
    Error,
    InputError,
    IoError,
    InternalError,
    NumericalError,
    __version__,
    dependency_versions,
    filter,
    geometry,
    git_commit,
    model,
    planning,
    runner,
    sensing,
)
import sys as _sys

# The submodules importable by name too (import fieldsense.filter as ff).
for _m in (filter, geometry, model, planning, runner, sensing):
    _sys.modules[__name__ + "." + _m.__name__.rsplit(".", 1)[-1]] = _m

make_filter = filter.make_filter
Scenario = runner.Scenario
run = runner.run

__all__ = [
    "Error", "InputError", "IoError", "InternalError", "NumericalError", "__version__", "dependency_versions",
    "filter", "geometry", "git_commit", "make_filter", "model", "planning", "runner", "sensing", "Scenario", "run",
]
