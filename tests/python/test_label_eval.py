"""The scoring of tools/bench/label_eval.py on hand-made frames: a wrong label counts as wrong, an
unlabeled ghost as right, extras are identifiable through their parts; and the tolerant TRC read
the harness uses for a take with rows whose columns cannot be placed."""

from __future__ import annotations

import sys

import numpy as np
import pytest
from conftest import REPO
from ptmocap.errors import FileFormatError
from ptmocap.io.trc import read_trc

sys.path.insert(0, str(REPO / "tools" / "bench"))
import label_eval as le  # noqa: E402

# Segments columns 0-3: part a = [0, 1, 2], part b = [3, 4, 5], extra 6 of part a.
TO_COL = np.arange(7)
PARTS = [[0, 1, 2], [3, 4, 5]]
EXTRAS = {6: [0]}


def test_a_wrong_label_is_wrong_and_an_unlabeled_ghost_is_right():
    truth = np.array([0, 1, 2, 6, le.GHOST, le.DISTRACTOR, le.PAD])
    # 0 right, 1 labeled as 2 (wrong), 2 unlabeled, extra 6 right, ghost unlabeled, the
    # distractor labeled as marker 5.
    assignment = np.array([0, 2, -1, 6, -1, 5, -1])
    c = le.score(truth, assignment, TO_COL, PARTS, EXTRAS)
    assert c["identifiable"] == 4  # part a has 3 in view; the extra through part a
    assert c["id_correct"] == 2
    assert c["id_unlabeled"] == 1
    assert c["labeled"] == 4 and c["wrong"] == 2  # the swapped marker and the distractor
    assert c["ghosts"] == 2 and c["ghosts_labeled"] == 1
    assert c["id_part"] == 3 and c["id_part_correct"] == 1  # the extra is not a part marker
    row = le.summarize("t", "frame", c, [10.0])
    assert row.correct == pytest.approx(50.0)
    assert row.wrong == pytest.approx(50.0)
    assert row.ghosts == pytest.approx(50.0)
    assert not row.passes()["correct"]


def test_a_part_with_two_markers_in_view_is_not_identifiable_and_all_right_passes():
    truth = np.array([0, 1, 3, 4, 5, le.GHOST])
    assignment = np.array([-1, -1, 3, 4, 5, -1])
    c = le.score(truth, assignment, TO_COL, PARTS, EXTRAS)
    assert c["identifiable"] == 3 and c["id_correct"] == 3 and c["wrong"] == 0
    row = le.summarize("t", "stream", c, [10.0, 20.0, 30.0])
    assert row.correct == 100.0 and row.wrong == 0.0 and row.us_max == 30.0
    assert all(row.passes().values())
    # Recall counts every visible marker: two of five are unlabeled.
    assert row.f1 == pytest.approx(100.0 * 2 * 1.0 * 0.6 / 1.6)


def test_runs_are_evenly_spaced_and_consecutive():
    runs = le.select_runs(np.arange(1000, 2000), 300, run=100)
    assert [len(r) for r in runs] == [100, 100, 100]
    assert runs[0][0] == 1000 and runs[-1][-1] == 1999
    assert all(np.all(np.diff(r) == 1) for r in runs)
    assert len(le.select_runs(np.arange(50), 300)[0]) == 50


def test_a_trc_row_with_more_values_than_markers_reads_as_missing_when_asked(tmp_path):
    p = tmp_path / "t.trc"
    p.write_text("PathFileType\t4\t(X/Y/Z)\tt.trc\n"
                 "DataRate\tCameraRate\tNumFrames\tNumMarkers\tUnits\n100\t100\t2\t1\tmm\n"
                 "Frame#\tTime\ta\t\t\n\t\tX1\tY1\tZ1\n\n"
                 "1\t0.00\t1\t2\t3\n2\t0.01\t\t\t\t\t\t\t4\t5\t6\n")
    with pytest.raises(FileFormatError, match="line 8: more values than 1 markers x 3"):
        read_trc(p)
    take = read_trc(p, skip_bad_rows=True)
    np.testing.assert_allclose(take.points[0, 0], [1, 2, 3])
    assert np.isnan(take.points[1, 0]).all()
    assert take.metadata["trc_bad_rows"] == [8]
