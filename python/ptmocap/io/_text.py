"""Reading a text take file, shared by the TRC and TSV readers."""

from __future__ import annotations

from pathlib import Path

from ..errors import FileFormatError


def read_text(p: Path, encoding: str = "utf-8") -> str:
    """The text of file p; FileFormatError naming it when it is missing or unreadable."""
    if not p.is_file():
        raise FileFormatError(p, "no such file")
    try:
        return p.read_text(encoding=encoding, errors="replace")
    except OSError as e:
        raise FileFormatError(p, f"cannot read ({e.strerror or e})") from None
