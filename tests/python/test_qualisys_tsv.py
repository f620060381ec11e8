"""The Qualisys QTM TSV reader: a real export (an excerpt of the DFKI glove take, tests/data/
SOURCES.md section 6) read through read_take, its values checked against numbers read from the
raw text, and malformed files as errors naming the file and the line."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from conftest import DATA
from ptmocap.errors import FileFormatError
from ptmocap.io import read_qualisys_tsv, read_take

EXCERPT = DATA / "hand_embodiment_recording_excerpt.tsv"


def test_the_excerpt_reads_with_its_names_rate_frames_and_values():
    take = read_take(EXCERPT)
    assert take.num_frames == 40 and take.num_markers == 21
    assert take.rate == 100.0
    assert take.first_frame == 876
    assert take.labels[:3] == ["hand_top", "hand_left", "hand_right"]
    assert take.labels[-3:] == ["pillow_top", "pillow_left", "pillow_right"]
    # Line 13 (frame 876): hand_top 305.905 231.787 278.260.
    np.testing.assert_allclose(take.points[0, 0], [305.905, 231.787, 278.260])
    # Line 52 (frame 915), the last field before the CR: pillow_right 366.187 291.705 218.808.
    np.testing.assert_allclose(take.points[-1, take.index("pillow_right")], [366.187, 291.705, 218.808])
    # Line 23 (frame 886) writes thumb_tip as nan nan nan: missing, the markers around it not.
    thumb = take.index("thumb_tip")
    assert np.all(np.isnan(take.points[10, thumb]))
    assert np.all(np.isfinite(take.points[9, thumb]))
    assert np.isfinite(take.points[10, take.index("hand_top")]).all()
    header = take.metadata["tsv_header"]
    assert header["NO_OF_CAMERAS"] == "7"
    assert header["TRAJECTORY_TYPES"][10] == "Mixed"


def _write(tmp_path: Path, lines: list[str]) -> Path:
    p = tmp_path / "t.tsv"
    p.write_text("\n".join(lines) + "\n", encoding="utf-8")
    return p


def _small(rows: list[str], header: list[str] | None = None, columns: bool = True) -> list[str]:
    head = header if header is not None else [
        "NO_OF_FRAMES\t2", "NO_OF_CAMERAS\t4", "NO_OF_MARKERS\t2", "FREQUENCY\t120",
        "NO_OF_ANALOG\t0", "ANALOG_FREQUENCY\t0", "DESCRIPTION\t--",
        "TIME_STAMP\t2024-01-01, 10:00:00.000\t1.0", "DATA_INCLUDED\t3D", "MARKER_NAMES\ta\tb"]
    cols = ["Frame\tTime\ta X\ta Y\ta Z\tb X\tb Y\tb Z\t"] if columns else []
    return head + cols + rows


def test_zero_and_empty_samples_are_missing_and_rows_without_columns_read(tmp_path):
    take = read_qualisys_tsv(_write(tmp_path, _small(
        ["1\t0.000\t1.5\t2\t3\t0.000\t0.000\t0.000", "2\t0.008\t\t\t\t4\t5\t6\t"])))
    assert take.rate == 120.0
    np.testing.assert_allclose(take.points[0, 0], [1.5, 2, 3])
    assert np.isnan(take.points[0, 1]).all() and np.isnan(take.points[1, 0]).all()
    np.testing.assert_allclose(take.points[1, 1], [4, 5, 6])
    # Older exports: no column row, and no frame/time columns.
    old = read_qualisys_tsv(_write(tmp_path, _small(["1\t2\t3\t4\t5\t6", "5\t0.1\t7\t8\t9\t\t\t"],
                                                     columns=False)))
    np.testing.assert_allclose(old.points[0], [[1, 2, 3], [4, 5, 6]])
    np.testing.assert_allclose(old.points[1, 0], [7, 8, 9])
    assert np.isnan(old.points[1, 1]).all()


@pytest.mark.parametrize("lines, message", [
    (["NO_OF_FRAMES\t2", "1\t2\t3"],
     "the header (lines 1-1) has no FREQUENCY"),
    (_small([], header=["NO_OF_FRAMES\t1", "FREQUENCY\tEXT", "MARKER_NAMES\ta\tb"]),
     "line 2: FREQUENCY 'EXT' is not a number (an external timebase, EXT, has no rate)"),
    (_small(["1\t0\t1\t2\t3\t4\t5\t6"], header=["NO_OF_FRAMES\t1", "NO_OF_MARKERS\t3",
                                                 "FREQUENCY\t100", "MARKER_NAMES\ta\tb"]),
     "line 2 says NO_OF_MARKERS 3 but line 4 names 2"),
    (_small(["1\t0\t1\t2\t3\t4\t5\t6"], header=["NO_OF_FRAMES\ttwo", "FREQUENCY\t100",
                                                 "MARKER_NAMES\ta\tb"]),
     "line 1: NO_OF_FRAMES 'two' is not a whole number >= 0"),
    (_small(["1\t0.000\t1\t2\t3\t4\t5\t6", "2\t0.008\t1\t2\tx3\t4\t5\t6"]),
     "line 13: 'x3' is not a number"),
    (_small(["1\t0.000\t1\t2\t3\t4\t5\t6\t7", "2\t0.008\t1\t2\t3\t4\t5\t6"]),
     "line 12: more values than the 8 columns of line 11"),
    (_small(["1\t0.000\t1\t2\t3\t4\t5\t6", "2\t0.008\t1\t2\t3"]),
     "line 13: 5 fields, fewer than the 8 columns of line 11 (a row cut short)"),
    (_small(["1\t2\t3\t4\t5\t6", "1\t2\t3\t4"], columns=False),
     "line 12: 4 fields, expected 6 (2 markers x 3), or 8 with a frame number and a time"),
    (_small(["1\t0.000\t1\t2\t3\t4\t5\t6"]),
     "cut short: line 1 promises NO_OF_FRAMES 2 but the file ends at line 12 after 1 rows"),
    (_small(["1\t0.000\t1\t2\t3\t4\t5\t6"])[:10] + ["Frame\tTime\ta X\ta Y\ta Z\tb X\tb Y"],
     "line 11: no column 'b Z' for marker 'b' of MARKER_NAMES"),
    (["Frame\tTime\ta X", "1\t0\t1"],
     "not a QTM TSV file (line 1 must be a header variable such as NO_OF_FRAMES; export with "
     "'Include TSV header')"),
    (_small([], header=["NO_OF_FRAMES\t0", "FREQUENCY\t100", "DATA_INCLUDED\t2D"]),
     "DATA_INCLUDED is '2D': only 3D data can be read"),
])
def test_a_malformed_file_is_an_error_naming_the_file_and_the_line(tmp_path, lines, message):
    p = _write(tmp_path, lines)
    with pytest.raises(FileFormatError) as e:
        read_take(p)
    assert str(e.value) == f"{p}: {message}"


def test_a_missing_file_is_an_error(tmp_path):
    with pytest.raises(FileFormatError, match="no such file"):
        read_take(tmp_path / "none.tsv")
