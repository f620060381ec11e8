"""OpenSim TRC (tab-separated marker trajectories), to and from :class:`Take`.

Layout::

    PathFileType  4  (X/Y/Z)  <name>
    DataRate  CameraRate  NumFrames  NumMarkers  Units  OrigDataRate  OrigDataStartFrame  OrigNumFrames
    <values>
    Frame#  Time  <marker>  <tab>  <tab>  <marker> ...
            X1  Y1  Z1  X2 ...
    <blank line>
    1  0.000  x y z  x y z ...

The reader is tolerant where real files differ (space-padded numbers, ``NaN`` or empty fields for
missing markers, short rows, a NumFrames that disagrees with the data, trailing tabs) and strict
where the data cannot be trusted (non-numbers, more values than markers, no data).
Units m / cm / mm are converted to mm.
"""

from __future__ import annotations

import math
import os
from pathlib import Path

import numpy as np

from ..errors import FileFormatError
from .atomic import atomic_path
from .take import Take

__all__ = ["read_trc", "write_trc"]

_UNIT_SCALE = {"mm": 1.0, "m": 1000.0, "cm": 10.0}


def read_trc(path: str | os.PathLike) -> Take:
    p = Path(path)
    if not p.is_file():
        raise FileFormatError(p, "no such file")
    try:
        text = p.read_text(encoding="utf-8", errors="replace")
    except OSError as e:
        raise FileFormatError(p, f"cannot read ({e})") from None
    lines = text.splitlines()
    if len(lines) < 5 or not lines[0].startswith("PathFileType"):
        raise FileFormatError(p, "not a TRC file (line 1 must start with PathFileType)")
    keys = [k.strip() for k in lines[1].split("\t")]
    vals = [v.strip() for v in lines[2].split("\t")]
    header = {k: v for k, v in zip(keys, vals) if k}
    try:
        rate = float(header.get("DataRate") or header["CameraRate"])
    except (KeyError, ValueError):
        raise FileFormatError(p, "line 3: DataRate is missing or not a number") from None
    if not (math.isfinite(rate) and rate > 0):
        raise FileFormatError(p, f"line 3: DataRate {rate} is not a positive number")
    units = header.get("Units", "mm").strip().lower()
    if units not in _UNIT_SCALE:
        raise FileFormatError(p, f"line 3: Units '{units}' is not one of m, cm, mm")
    name_fields = lines[3].split("\t")
    if len(name_fields) < 3 or name_fields[0].strip() != "Frame#":
        raise FileFormatError(p, "line 4: expected 'Frame#<tab>Time<tab><marker names>'")
    labels = [s.strip() for s in name_fields[2:] if s.strip()]
    if not labels:
        raise FileFormatError(p, "line 4: no marker names")
    m = len(labels)
    try:
        declared = int(float(header.get("NumMarkers", m)))
    except ValueError:
        declared = m
    if declared != m:
        raise FileFormatError(p, f"line 3 says NumMarkers {declared} but line 4 names {m}")
    rows, frame_numbers = [], []
    for lineno, line in enumerate(lines[5:], start=6):
        if not line.strip():
            continue
        fields = line.split("\t")
        if len(fields) - 2 > 3 * m and any(f.strip() for f in fields[2 + 3 * m:]):
            raise FileFormatError(p, f"line {lineno}: more values than {m} markers x 3")
        try:
            frame_numbers.append(int(float(fields[0])))
            vals_row = [_num(f) for f in fields[2:2 + 3 * m]]
        except ValueError as e:
            raise FileFormatError(p, f"line {lineno}: {e}") from None
        vals_row += [math.nan] * (3 * m - len(vals_row))
        rows.append(vals_row)
    if not rows:
        raise FileFormatError(p, "no data rows after the header")
    pts = np.asarray(rows, dtype=np.float64).reshape(len(rows), m, 3) * _UNIT_SCALE[units]
    return Take(points=pts, labels=labels, rate=rate, first_frame=frame_numbers[0],
                metadata={"source": str(p), "trc_header": header})


def _num(field: str) -> float:
    s = field.strip()
    if not s or s.lower() == "nan":
        return math.nan
    try:
        return float(s)
    except ValueError:
        raise ValueError(f"'{s}' is not a number") from None


def write_trc(path: str | os.PathLike, take: Take) -> None:
    F, M = take.points.shape[:2]
    name = Path(path).name
    out = [
        f"PathFileType\t4\t(X/Y/Z)\t{name}",
        "DataRate\tCameraRate\tNumFrames\tNumMarkers\tUnits\tOrigDataRate\tOrigDataStartFrame"
        "\tOrigNumFrames",
        f"{take.rate:.10g}\t{take.rate:.10g}\t{F}\t{M}\tmm\t{take.rate:.10g}\t{take.first_frame}"
        f"\t{F}",
        "Frame#\tTime\t" + "\t\t\t".join(take.labels) + "\t\t",
        "\t\t" + "\t".join(f"X{i + 1}\tY{i + 1}\tZ{i + 1}" for i in range(M)),
        "",
    ]
    flat = take.points.reshape(F, M * 3)
    for f in range(F):
        vals = "\t".join("NaN" if math.isnan(v) else f"{v:.6f}" for v in flat[f])
        out.append(f"{take.first_frame + f}\t{f / take.rate:.6f}\t{vals}")
    with atomic_path(path) as tmp:
        tmp.write_text("\n".join(out) + "\n", encoding="utf-8")
