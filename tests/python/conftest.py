from __future__ import annotations

from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]
DATA = REPO / "tests" / "data"

REAL_C3D = sorted(DATA.glob("*.c3d"))
REAL_TRC = sorted(DATA.glob("*.trc"))


@pytest.fixture(scope="session")
def data_dir() -> Path:
    return DATA


@pytest.fixture(scope="session")
def repo_dir() -> Path:
    return REPO
