"""Marker files: real C3D and TRC round trips, cross-format equality, and bad input."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import DATA, REAL_C3D, REAL_TRC

from ptmocap import FileFormatError, Take, read_take, write_take
from ptmocap.io import FLAG_ESTIMATED, read_trc


@pytest.fixture(scope="module")
def takes():
    return {p.name: read_take(p) for p in REAL_C3D + REAL_TRC}


def test_real_files_read_with_documented_shapes(takes):
    # Figures from tests/data/SOURCES.md.
    expect = {
        "opensim-core_walking2.c3d": (1249, 44, 250.0, 1),
        "pyCGM_Movement_trial.c3d": (323, 239, 120.0, 695),
        "auto-marker-label_KneeltoProne01.c3d": (1745, 62, 240.0, 1),
        "opensim-core_constraintTest.trc": (2105, 44, 200.0, 1),
        "opensim-core_dataWithNaNsWithSpaces.trc": (427, 42, 100.0, 1),
    }
    for name, (f, m, rate, first) in expect.items():
        t = takes[name]
        assert (t.num_frames, t.num_markers, t.rate, t.first_frame) == (f, m, rate, first), name
    w = takes["opensim-core_walking2.c3d"]
    # 225 frames with no marker at all (0-based 0-205 and 1230-1248).
    empty = ~w.visible().any(axis=1)
    assert empty.sum() == 225 and empty[:206].all() and empty[1230:].all()
    nan_trc = takes["opensim-core_dataWithNaNsWithSpaces.trc"]
    assert nan_trc.labels[0] == "LASI" and np.isnan(nan_trc.points[0, 0]).all()
    assert np.isfinite(nan_trc.points[0, 1]).all()
    assert 0.03 < (~nan_trc.visible()[:, 0]).mean() < 0.045  # LASI missing 3.7%


@pytest.mark.parametrize("path", REAL_C3D, ids=lambda p: p.name)
def test_c3d_round_trip(path, tmp_path, takes):
    t = takes[path.name]
    out = tmp_path / "rt.c3d"
    write_take(out, t)
    back = read_take(out)
    assert back.labels == t.labels
    assert back.rate == t.rate and back.first_frame == t.first_frame
    assert back.equals(t, tol_mm=1e-3)
    np.testing.assert_array_equal(back.estimated(), t.estimated())


@pytest.mark.parametrize("path", REAL_TRC, ids=lambda p: p.name)
def test_trc_round_trip(path, tmp_path, takes):
    t = takes[path.name]
    out = tmp_path / "rt.trc"
    write_take(out, t)
    back = read_take(out)
    assert back.labels == t.labels and back.rate == t.rate and back.first_frame == t.first_frame
    assert back.equals(t, tol_mm=1e-3)


@pytest.mark.parametrize("path", REAL_C3D, ids=lambda p: p.name)
def test_c3d_to_trc_to_take_equals_first(path, tmp_path, takes):
    t = takes[path.name]
    out = tmp_path / "x.trc"
    write_take(out, t)
    assert read_take(out).equals(t, tol_mm=1e-3)


def test_estimated_flag_survives_c3d(tmp_path):
    pts = np.arange(2 * 3 * 3, dtype=float).reshape(2, 3, 3) + 1
    pts[1, 2] = np.nan
    flags = np.zeros((2, 3), np.uint8)
    flags[0, 1] = FLAG_ESTIMATED
    t = Take(points=pts, labels=["A", "B", "C"], rate=262.0, first_frame=10, flags=flags)
    write_take(tmp_path / "e.c3d", t)
    back = read_take(tmp_path / "e.c3d")
    assert back.first_frame == 10
    assert back.estimated()[0, 1] and back.estimated().sum() == 1
    assert np.isnan(back.points[1, 2]).all()


def test_metres_are_converted_to_mm(tmp_path):
    src = (DATA / "opensim-core_dataWithNaNsWithSpaces.trc").read_text()
    lines = src.splitlines()
    vals = lines[2].split("\t")
    vals[4] = "m"
    lines[2] = "\t".join(vals)
    (tmp_path / "m.trc").write_text("\n".join(lines) + "\n")
    mm = read_take(DATA / "opensim-core_dataWithNaNsWithSpaces.trc")
    m = read_take(tmp_path / "m.trc")
    np.testing.assert_allclose(m.points, mm.points * 1000.0)


class TestBadInput:
    def test_missing_file(self, tmp_path):
        with pytest.raises(FileFormatError, match="no such file") as e:
            read_take(tmp_path / "nope.c3d")
        assert "nope.c3d" in str(e.value)

    def test_unknown_extension(self, tmp_path):
        with pytest.raises(FileFormatError, match="unknown marker file type"):
            read_take(tmp_path / "x.csv")

    def test_truncated_c3d(self, tmp_path):
        raw = (DATA / "pyCGM_Movement_trial.c3d").read_bytes()
        for n in (100, 5000, len(raw) // 2):
            p = tmp_path / f"cut{n}.c3d"
            p.write_bytes(raw[:n])
            with pytest.raises(FileFormatError) as e:
                read_take(p)
            assert p.name in str(e.value)

    def test_garbage_c3d(self, tmp_path):
        p = tmp_path / "junk.c3d"
        p.write_bytes(np.random.default_rng(0).integers(0, 256, 4096, dtype=np.uint8).tobytes())
        with pytest.raises(FileFormatError, match="junk.c3d"):
            read_take(p)

    def test_malformed_trc_names_the_line(self, tmp_path):
        lines = (DATA / "opensim-core_constraintTest.trc").read_text().splitlines()
        fields = lines[10].split("\t")
        fields[5] = "abc"
        lines[10] = "\t".join(fields)
        p = tmp_path / "bad.trc"
        p.write_text("\n".join(lines))
        with pytest.raises(FileFormatError, match=r"bad.trc: line 11: 'abc' is not a number"):
            read_take(p)

    def test_not_a_trc(self, tmp_path):
        p = tmp_path / "x.trc"
        p.write_text("hello\n")
        with pytest.raises(FileFormatError, match="not a TRC"):
            read_take(p)

    def test_trc_cut_in_a_row_is_an_error_naming_promised_and_read_frames(self, tmp_path):
        src = DATA / "opensim-core_constraintTest.trc"
        whole = read_take(src)
        text = src.read_text()
        lines = text.splitlines(keepends=True)
        # Cut in the middle of data row 1000 (line 1006): 999 complete rows.
        cut = "".join(lines[:1005]) + lines[1005][: len(lines[1005]) // 2]
        p = tmp_path / "cut.trc"
        p.write_text(cut)
        with pytest.raises(FileFormatError) as e:
            read_take(p)
        assert str(e.value) == (f"{p}: cut short: line 3 promises NumFrames 2105 but the file "
                                "ends at line 1006 after 999 complete rows")
        t = read_trc(p, allow_truncated=True)
        assert t.num_frames == 999 and t.equals(whole.frames(0, 999))
        assert t.metadata["trc_truncated"] == {"frames_promised": 2105, "frames_read": 999}
        # Cut at the end of a row (no partial row): still short of NumFrames.
        p.write_text("".join(lines[:1005]))
        with pytest.raises(FileFormatError, match="promises NumFrames 2105 but the file ends at "
                           "line 1005 after 999 complete rows"):
            read_take(p)
        # The last row's newline missing, nothing else: whole.
        p.write_text(text.rstrip("\n"))
        assert read_take(p).equals(whole)

    def test_trc_cut_in_a_short_last_row_without_numframes(self, tmp_path):
        # No NumFrames promise: an unterminated last row short of fields is where the file
        # was cut, never a frame.
        lines = (DATA / "opensim-core_constraintTest.trc").read_text().splitlines()
        keys, vals = lines[1].split("\t"), lines[2].split("\t")
        i = keys.index("NumFrames")
        del keys[i], vals[i]
        lines[1], lines[2] = "\t".join(keys), "\t".join(vals)
        p = tmp_path / "nf.trc"
        p.write_text("\n".join(lines[:16]) + "\n" + lines[16][:40])
        assert read_take(p).num_frames == 10

    @pytest.mark.parametrize("n, missing", [
        (1, "line 2 (the header keys (DataRate CameraRate NumFrames ...)) is missing"),
        (2, "line 3 (the header values) is missing"),
        (3, "line 4 (the marker names (Frame# Time <markers>)) is missing"),
        (4, "line 5 (the coordinate names (X1 Y1 Z1 ...)) is missing"),
    ])
    def test_trc_cut_in_its_header_names_the_missing_line(self, tmp_path, n, missing):
        lines = (DATA / "opensim-core_constraintTest.trc").read_text().splitlines(keepends=True)
        p = tmp_path / "head.trc"
        p.write_text("".join(lines[:n]))
        with pytest.raises(FileFormatError) as e:
            read_take(p)
        assert str(e.value) == f"{p}: the header is cut short after line {n}: {missing}"

    def test_failed_write_leaves_existing_file_untouched(self, tmp_path, takes):
        out = tmp_path / "keep.trc"
        out.write_text("precious")

        class Boom(Take):
            pass

        t = takes["opensim-core_dataWithNaNsWithSpaces.trc"]
        bad = Take(points=t.points[:2], labels=t.labels, rate=t.rate)
        bad.points = None  # type: ignore[assignment]  # makes the writer fail midway
        with pytest.raises(Exception):
            write_take(out, bad)
        assert out.read_text() == "precious"
        assert [p.name for p in tmp_path.iterdir()] == ["keep.trc"]  # no temp file left


def test_take_validation():
    with pytest.raises(ValueError, match="twice"):
        Take(points=np.zeros((1, 2, 3)), labels=["A", "A"], rate=100)
    with pytest.raises(ValueError, match="labels"):
        Take(points=np.zeros((1, 2, 3)), labels=["A"], rate=100)
    with pytest.raises(ValueError, match="rate"):
        Take(points=np.zeros((1, 1, 3)), labels=["A"], rate=0)
    t = Take(points=np.array([[[1.0, np.nan, 3.0]]]), labels=["A"], rate=100)
    assert np.isnan(t.points).all()  # a partial NaN row is missing as a whole
