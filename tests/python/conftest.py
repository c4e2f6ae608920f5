"""Fixtures of the capture Python tests: the source tree, capture-sim and capture_py_dump.

CTest (python/CMakeLists.txt, labels python;nosan) sets PYTHONPATH to the build's python/ folder and
CAPTURE_SIM_BIN, CAPTURE_PY_DUMP, CAPTURE_SOURCE_DIR; by hand they default to build/dev.
"""

import os
import pathlib
import sys

import pytest

SOURCE = pathlib.Path(os.environ.get("CAPTURE_SOURCE_DIR", pathlib.Path(__file__).resolve().parents[2]))
BUILD = SOURCE / "build" / "dev"
if "CAPTURE_SIM_BIN" not in os.environ:  # by hand: the dev build's package
    sys.path.insert(0, str(BUILD / "python"))


@pytest.fixture(scope="session")
def source_dir() -> pathlib.Path:
    return SOURCE


@pytest.fixture(scope="session")
def capture_sim() -> str:
    return os.environ.get("CAPTURE_SIM_BIN", str(BUILD / "client" / "capture-sim"))


@pytest.fixture(scope="session")
def py_dump() -> str:
    return os.environ.get("CAPTURE_PY_DUMP", str(BUILD / "python" / "capture_py_dump"))
