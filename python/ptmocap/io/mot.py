"""OpenSim ``.mot`` (Storage) files of joint angles, with the header OpenSim's inverse kinematics
writes (``Coordinates``, ``version=1``, ``nRows``, ``nColumns``, ``inDegrees=yes``, the S.I.
units note, ``endheader``), then a tab-separated table whose first column is ``time`` (s).
Angles in degrees, translations in metres (OpenSim's units); a missing value is ``NaN``.
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from typing import Any

import numpy as np

from ..errors import FileFormatError
from .atomic import atomic_path, check_output_folder

__all__ = ["write_mot", "read_mot", "motion_table"]

_UNITS = (
    "Units are S.I. units (second, meters, Newtons, ...)\n"
    "If the header above contains a line with 'inDegrees', this indicates whether rotational "
    "values are in degrees (yes) or radians (no).\n"
)


def write_mot(
    path: str | os.PathLike[str],
    time_s: np.ndarray,
    names: Sequence[str],
    values: np.ndarray,
    name: str = "Coordinates",
    in_degrees: bool = True,
) -> None:
    """Writes a (F, C) table with its C column names (after ``time``), atomically."""
    values = np.asarray(values, dtype=np.float64)
    time_s = np.asarray(time_s, dtype=np.float64)
    if values.ndim != 2 or values.shape != (len(time_s), len(names)):
        raise ValueError(
            f"values must have shape ({len(time_s)}, {len(names)}), got {values.shape}"
        )
    check_output_folder(path)
    head = (
        f"{name}\nversion=1\nnRows={len(time_s)}\nnColumns={len(names) + 1}\n"
        f"inDegrees={'yes' if in_degrees else 'no'}\n\n{_UNITS}\nendheader\n"
    )
    rows = ["\t".join(["time", *names])]
    table = np.column_stack([time_s, values])
    rows += ["\t".join("NaN" if not np.isfinite(v) else f"{v:.8f}" for v in row) for row in table]
    with atomic_path(path) as tmp:
        tmp.write_text(head + "\n".join(rows) + "\n", encoding="utf-8")


def read_mot(path: str | os.PathLike[str]) -> tuple[dict[str, str], list[str], np.ndarray]:
    """(header key=value pairs, column names including ``time``, (F, C) values)."""
    try:
        with open(path, encoding="utf-8") as f:
            text = f.read()
    except OSError as e:
        raise FileFormatError(path, f"cannot read: {e.strerror}") from None
    head, sep, body = text.partition("endheader\n")
    if not sep:
        raise FileFormatError(path, "no 'endheader' line: not an OpenSim .mot/.sto file")
    header = dict(line.split("=", 1) for line in head.splitlines() if "=" in line)
    lines = [ln for ln in body.splitlines() if ln.strip()]
    if not lines:
        raise FileFormatError(path, "no column names after 'endheader'")
    names = lines[0].split("\t")
    try:
        data = np.array([[float(v) for v in ln.split("\t")] for ln in lines[1:]], dtype=np.float64)
    except ValueError as e:
        raise FileFormatError(path, f"a value is not a number ({e})") from None
    return header, names, data.reshape(-1, len(names))


def motion_table(motion: Any) -> tuple[np.ndarray, list[str], np.ndarray]:
    """The .mot table of a :class:`ptmocap.skeleton.SkeletonMotion`: time (s), column names (every
    bone's three angles, then the root's ``<root>_tx``, ``_ty``, ``_tz`` in metres in the lab frame
    L, Y up like OpenSim's ground), values (F, C); NaN where a bone has no pose."""
    sk = motion.skeleton
    f = motion.num_frames
    names = list(sk.angle_names)
    angles = motion.angles_deg.reshape(f, -1)
    root = sk.bones[0].name
    pos = motion.joints_mm[:, 0] @ sk.world_from_lab / 1000.0
    names += [f"{root}_tx", f"{root}_ty", f"{root}_tz"]
    return np.arange(f) / motion.rate_hz, names, np.column_stack([angles, pos])
