"""Marker files: C3D (through ezc3d) and OpenSim TRC, to and from one in-memory :class:`Take`."""

from __future__ import annotations

import os
from pathlib import Path

from ..errors import FileFormatError
from .c3d import read_c3d, write_c3d
from .take import FLAG_ESTIMATED, Take
from .trc import read_trc, write_trc

__all__ = [
    "Take",
    "FLAG_ESTIMATED",
    "read_take",
    "write_take",
    "read_c3d",
    "write_c3d",
    "read_trc",
    "write_trc",
]


def _kind(path: str | os.PathLike) -> str:
    suffix = Path(path).suffix.lower()
    if suffix not in (".c3d", ".trc"):
        raise FileFormatError(path, f"unknown marker file type '{suffix}' (expected .c3d or .trc)")
    return suffix


def read_take(path: str | os.PathLike) -> Take:
    """Reads a .c3d or .trc file into a :class:`Take` (positions in mm)."""
    return read_c3d(path) if _kind(path) == ".c3d" else read_trc(path)


def write_take(path: str | os.PathLike, take: Take) -> None:
    """Writes a :class:`Take` as .c3d or .trc (by the extension), atomically."""
    if _kind(path) == ".c3d":
        write_c3d(path, take)
    else:
        write_trc(path, take)
