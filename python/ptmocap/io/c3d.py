"""C3D files through ezc3d, to and from :class:`~ptmocap.io.take.Take`.

* Positions are converted to millimetres from ``POINT:UNITS`` (m, cm, mm; empty = mm, as some
  writers leave it empty although the values are mm).
* Missing points (residual < 0, NaN, or all three coordinates exactly 0) become NaN.
* Residuals keep C3D semantics: 0 marks an estimated (filled) point; those get
  :data:`~ptmocap.io.take.FLAG_ESTIMATED` on read, and estimated points are written with residual 0.
* ``first_frame`` is the C3D header's 1-based first frame.
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from ..errors import FileFormatError
from .atomic import atomic_path
from .take import FLAG_ESTIMATED, Take

__all__ = ["read_c3d", "write_c3d"]

_UNIT_SCALE = {"mm": 1.0, "": 1.0, "m": 1000.0, "cm": 10.0}


def read_c3d(path: str | os.PathLike) -> Take:
    import ezc3d

    p = Path(path)
    if not p.is_file():
        raise FileFormatError(p, "no such file")
    if p.stat().st_size < 512:
        raise FileFormatError(p, f"truncated: {p.stat().st_size} bytes is less than a C3D header")
    _check_structure(p)
    try:
        c = ezc3d.c3d(str(p))
    except Exception as e:  # ezc3d raises RuntimeError/IndexError on garbage
        raise FileFormatError(p, f"not a readable C3D file ({type(e).__name__}: {e})") from None
    try:
        params = c["parameters"]["POINT"]
        labels = [str(s).strip() for s in params["LABELS"]["value"]]
        # More than 255 points spill into LABELS2, LABELS3, ...
        k = 2
        while f"LABELS{k}" in params:
            labels += [str(s).strip() for s in params[f"LABELS{k}"]["value"]]
            k += 1
        rate = float(c["header"]["points"]["frame_rate"])
        units_val = params["UNITS"]["value"] if "UNITS" in params else []
        units = str(units_val[0]).strip().lower() if len(units_val) else ""
        data = np.asarray(c["data"]["points"], dtype=np.float64)
        first = int(c["header"]["points"]["first_frame"]) + 1
        resid = c["data"]["meta_points"]["residuals"]
    except (KeyError, IndexError, TypeError) as e:
        raise FileFormatError(p, f"C3D is missing POINT data ({e})") from None
    _check_size(p, c)
    n_points = data.shape[1]
    labels = labels[:n_points]
    if len(labels) < n_points:
        labels += [f"*{i}" for i in range(len(labels), n_points)]
    labels = _unique(labels)
    if units not in _UNIT_SCALE:
        raise FileFormatError(p, f"POINT:UNITS '{units}' is not one of m, cm, mm")
    pts = np.transpose(data[:3], (2, 1, 0)) * _UNIT_SCALE[units]
    residuals = np.transpose(np.asarray(resid, dtype=np.float64)[0], (1, 0)).copy()
    missing = (residuals < 0) | ~np.isfinite(pts).all(axis=2) | (pts == 0).all(axis=2)
    pts[missing] = np.nan
    residuals[missing] = np.nan
    flags = np.where(residuals == 0, FLAG_ESTIMATED, 0).astype(np.uint8)
    if not np.isfinite(rate) or rate <= 0:
        raise FileFormatError(p, f"point rate {rate} is not a positive number")
    return Take(points=pts, labels=labels, rate=rate, first_frame=first, residuals=residuals,
                flags=flags, metadata={"source": str(p)})


def _check_structure(p: Path) -> None:
    """Checks the header and walks the parameter section before ezc3d reads the file: ezc3d
    trusts both, and on a damaged file reads for tens of seconds (a parameter section or data
    block past the end of the file) or raises only after that. Layout: C3D.org, "The C3D File
    Format User Guide", ch. 3 (header) and 4 (parameter records)."""
    import struct

    size = p.stat().st_size
    with open(p, "rb") as f:
        raw = f.read()
    param_block, magic = raw[0], raw[1]
    if magic != 0x50:
        raise FileFormatError(p, f"not a C3D file (header byte 2 is {magic}, C3D has 80)")
    start = (param_block - 1) * 512
    if param_block < 2 or start + 4 > size:
        raise FileFormatError(p, f"header: the parameter section at block {param_block} is "
                              f"{'inside the header' if param_block < 2 else 'past the end'} "
                              f"(the file has {size} bytes)")
    processor = raw[start + 3]
    if processor not in (84, 85, 86):
        raise FileFormatError(p, f"parameter section (byte {start}): processor type {processor} "
                              "is not 84, 85 or 86 (Intel, DEC, MIPS)")
    i16 = struct.Struct(">h" if processor == 86 else "<h")
    off = start + 4

    def past_end(what: str, at: int) -> FileFormatError:
        return FileFormatError(p, f"parameter section: the {what} of the record at byte {off} "
                               f"ends at byte {at}, past the end of the file ({size} bytes)")

    while off + 2 <= size:
        n_chars, group = struct.unpack_from("<bb", raw, off)
        if n_chars == 0:
            break
        name_end = off + 2 + abs(n_chars)
        if name_end + 2 > size:
            raise past_end("name", name_end + 2)
        (step,) = i16.unpack_from(raw, name_end)
        body = name_end + 2
        if group >= 0:  # a parameter: type, dimensions, data
            if body + 2 > size:
                raise past_end("type", body + 2)
            dtype, ndims = struct.unpack_from("<bB", raw, body)
            if dtype not in (-1, 1, 2, 4) or ndims > 7:
                raise FileFormatError(p, f"parameter section: the record at byte {off} has data "
                                      f"type {dtype} and {ndims} dimensions (C3D: type -1, 1, 2 or"
                                      " 4, at most 7 dimensions)")
            if body + 2 + ndims > size:
                raise past_end("dimensions", body + 2 + ndims)
            count = int(np.prod(np.frombuffer(raw, np.uint8, ndims, body + 2), dtype=np.int64))
            body += 2 + ndims + abs(dtype) * count
        if body + 1 > size or body + 1 + raw[body] > size:
            raise past_end("data and description", body + 1 + (raw[body] if body < size else 0))
        if step == 0:  # the last record
            break
        if step < 0 or name_end + step <= off:
            raise FileFormatError(p, f"parameter section: the record at byte {off} points "
                                  f"backwards (offset {step})")
        off = name_end + step
    n_points, analog, first, last = struct.unpack_from("<HHHH", raw, 2)
    data_block = struct.unpack_from("<H", raw, 16)[0]
    if last >= first and (n_points or analog) and (data_block - 1) * 512 > size:
        raise FileFormatError(p, f"truncated: the header puts the data at block {data_block} "
                              f"(byte {(data_block - 1) * 512}) but the file has {size} bytes")


def _check_size(p: Path, c) -> None:
    """ezc3d reads a truncated file without complaint (it shortens the frame range): compare the
    size that the file's own header and parameters promise with the size on disk."""
    import struct

    try:
        with open(p, "rb") as f:
            head = f.read(512)
        n_pts, analog_per_frame, first, last = struct.unpack_from("<HHHH", head, 2)
        start = int(c["parameters"]["POINT"]["DATA_START"]["value"][0])
        scale = float(c["parameters"]["POINT"]["SCALE"]["value"][0])
    except (KeyError, IndexError, TypeError, ValueError, OverflowError, struct.error):
        return
    n_frames = last - first + 1  # the raw header's range (ezc3d rewrites its copy to what it read)
    if last == 65535 or n_frames <= 0:  # capped 16-bit header: nothing reliable to compare
        return
    word = 4 if scale < 0 else 2
    expected = (start - 1) * 512 + word * n_frames * (4 * n_pts + analog_per_frame)
    actual = p.stat().st_size
    if actual < expected:
        raise FileFormatError(p, f"truncated: the header promises {n_frames} frames of "
                              f"{n_pts} points ({expected} bytes) but the file has {actual} bytes")


def _unique(labels: list[str]) -> list[str]:
    out, seen = [], {}
    for name in labels:
        name = name or "unnamed"
        if name in seen:
            seen[name] += 1
            name = f"{name}_{seen[name]}"
        else:
            seen[name] = 0
        out.append(name)
    return out


def write_c3d(path: str | os.PathLike, take: Take) -> None:
    import ezc3d

    c = ezc3d.c3d()
    c["parameters"]["POINT"]["RATE"]["value"] = [take.rate]
    c["parameters"]["POINT"]["LABELS"]["value"] = list(take.labels)
    c.add_parameter("POINT", "UNITS", ["mm"])
    F, M = take.points.shape[:2]
    data = np.ones((4, M, F))
    data[:3] = np.transpose(take.points, (2, 1, 0))
    c["data"]["points"] = data
    residuals = take.residuals
    if residuals is None:
        # No residuals known: measured points get a nominal positive residual so that readers do
        # not mistake them for interpolated ones (C3D: 0 = estimated, < 0 = missing).
        residuals = np.full((F, M), 1.0)
    # C3D stores a residual as a whole multiple of |POINT:SCALE| (1 here): a measured point gets at
    # least one unit, so that no reader mistakes it for an estimated one (residual 0).
    present = ~np.isnan(take.points[..., 0])
    residuals = np.where(np.isnan(residuals), 1.0, residuals)
    residuals = np.where(present, np.maximum(np.round(residuals), 1.0), -1.0)
    if take.flags is not None:
        residuals = np.where(take.estimated() & present, 0.0, residuals)
    c["data"]["meta_points"] = {
        "residuals": residuals.T[np.newaxis].astype(np.float64),
        "camera_masks": np.zeros((7, M, F), dtype=bool),
    }
    if take.first_frame != 1:
        c.add_parameter("TRIAL", "ACTUAL_START_FIELD", [take.first_frame, 0])
    with atomic_path(path) as tmp:
        c.write(str(tmp))
    if take.first_frame != 1:
        _patch_first_frame(Path(path), take.first_frame, take.first_frame + F - 1)


def _patch_first_frame(path: Path, first: int, last: int) -> None:
    """ezc3d always writes header first frame 1; set words 4-5 of the header (1-based frames)."""
    import struct

    with atomic_path(path) as tmp:
        raw = bytearray(path.read_bytes())
        struct.pack_into("<H", raw, 6, min(first, 65535))
        struct.pack_into("<H", raw, 8, min(last, 65535))
        tmp.write_bytes(bytes(raw))
