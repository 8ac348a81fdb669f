"""The package as a whole: its version, and every exposed name exercised by this suite."""

import os
import re
from pathlib import Path

import fieldsense


def test_version_is_the_projects():
    assert fieldsense.__version__ == os.environ.get("FIELDSENSE_VERSION", fieldsense.__version__)
    assert re.fullmatch(r"\d+\.\d+\.\d+", fieldsense.__version__)
    assert re.fullmatch(r"[0-9a-f]{12}(-dirty)?|unknown", fieldsense.git_commit())
    assert "CHOLMOD" in fieldsense.dependency_versions() and "SUNDIALS" in fieldsense.dependency_versions()
    import fieldsense.filter as ff  # the submodules import by name

    assert ff.make_filter is fieldsense.make_filter


def test_every_exposed_function_class_and_member_is_called_by_the_suite():
    text = "".join(p.read_text() for p in Path(__file__).parent.glob("test_*.py"))
    missing = []
    for mod in (fieldsense.geometry, fieldsense.model, fieldsense.filter, fieldsense.sensing, fieldsense.planning,
                fieldsense.runner):
        for name, obj in vars(mod).items():
            if name.startswith("_"):
                continue
            # A class may only ever be returned (never named); its members must be used.
            if not isinstance(obj, type) and not re.search(r"\b" + name + r"\b", text):
                missing.append(f"{mod.__name__}.{name}")
            if isinstance(obj, type):
                for member in vars(obj):
                    if not member.startswith("_") and not re.search(r"\." + member + r"\b", text):
                        missing.append(f"{mod.__name__}.{name}.{member}")
    assert not missing, "not exercised by tests/python: " + ", ".join(missing)
