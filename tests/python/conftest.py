from __future__ import annotations

import os
import shutil
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]
DATA = REPO / "tests" / "data"

REAL_C3D = sorted(DATA.glob("*.c3d"))
REAL_TRC = sorted(DATA.glob("*.trc"))


def studio_binary() -> str:
    """The ptmocap-studio to test: $PTM_STUDIO_BINARY (a development build), else the one
    installed beside this interpreter, else the one on PATH."""
    override = os.environ.get("PTM_STUDIO_BINARY")
    if override:
        return override
    exe = Path(sys.executable).parent / "ptmocap-studio"
    if exe.exists():
        return str(exe)
    found = shutil.which("ptmocap-studio")
    assert found, "ptmocap-studio is not installed next to the interpreter (tools/setup.sh)"
    return found


@pytest.fixture(scope="session")
def data_dir() -> Path:
    return DATA


@pytest.fixture(scope="session")
def repo_dir() -> Path:
    return REPO
