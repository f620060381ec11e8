"""Atomic file writes: write to a temporary file in the same folder, fsync, then rename."""

from __future__ import annotations

import contextlib
import os
import tempfile
from pathlib import Path
from typing import Iterator

from ..errors import PtmocapError

__all__ = ["atomic_path", "check_output_folder", "OutputError"]


class OutputError(PtmocapError, OSError):
    """An output file cannot be written: its folder does not exist, is not writable, or the
    write failed (disk full, I/O error). The message names the file and the folder."""


def check_output_folder(path: str | os.PathLike) -> Path:
    """``path``'s folder must exist (it is not created: a mistyped folder would silently get a
    new tree); OutputError naming the folder otherwise. Commands call it before their work, so
    a long run never ends in a file that cannot be written."""
    final = Path(path)
    folder = final.parent
    if not folder.is_dir():
        what = "is not a folder" if folder.exists() else "does not exist"
        raise OutputError(f"{final}: the output folder {folder} {what}")
    if final.is_dir():
        raise OutputError(f"{final}: is a folder, not a file")
    return final


@contextlib.contextmanager
def atomic_path(path: str | os.PathLike) -> Iterator[Path]:
    """Yields a temporary path beside ``path`` (same suffix); on success renames it over ``path``.

    On any exception the temporary file is removed and ``path`` is left as it was, so nothing
    is ever half-written. A missing folder or a failed write (OSError) is an OutputError.
    """
    final = check_output_folder(path)
    try:
        fd, tmp = tempfile.mkstemp(prefix=f".{final.stem}.", suffix=f".tmp{final.suffix}",
                                   dir=final.parent)
    except OSError as e:
        raise OutputError(f"{final}: cannot write in {final.parent} ({e.strerror})") from None
    os.close(fd)
    tmp_path = Path(tmp)
    # mkstemp creates 0600; the output gets the mode a plain open() would give it.
    mask = os.umask(0)
    os.umask(mask)
    os.chmod(tmp_path, 0o666 & ~mask)
    try:
        try:
            yield tmp_path
            with open(tmp_path, "rb+") as f:
                os.fsync(f.fileno())
            os.replace(tmp_path, final)
        except OutputError:
            raise
        except OSError as e:
            raise OutputError(f"{final}: write failed ({e.strerror or e})") from e
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            tmp_path.unlink()
        raise
