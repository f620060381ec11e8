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


# --why: one hand-made case per cause class, so that the classification cannot put everything in
# one bin. Part a (4 markers), part b (3), linked by a band a0-b0; extra e of part a (band to a0);
# x is a segments marker left out of the model. Poses are the identity: world = model coordinates.
from types import SimpleNamespace  # noqa: E402

from ptmocap.label import BodyModel, Link, Part  # noqa: E402

WHY_MARKERS = ["a0", "a1", "a2", "a3", "b0", "b1", "b2", "e", "x"]
WHY_POS = np.array(
    [
        [0, 0, 0],
        [100, 0, 0],
        [0, 80, 0],
        [0, 0, 60],
        [0, 0, -300],
        [90, 0, -300],
        [0, 50, -330],
        [50, 50, 0],
        [500, 500, 500],
    ],
    float,
)


def why_model(links: bool = True) -> BodyModel:
    parts = {
        "a": Part(WHY_MARKERS[:4], WHY_POS[:4], tolerance_mm=5.0),
        "b": Part(WHY_MARKERS[4:7], WHY_POS[4:7], tolerance_mm=5.0),
    }
    lk = [Link("a", "b", [("a0", "b0", 290.0, 310.0)])] if links else []
    return BodyModel(parts, lk, {"e": [("a", "a0", 65.0, 75.0)]})


def why_ctx(links: bool = True) -> le.WhyContext:
    # Fit frames: the rest shape, and the same with b1 1 mm further out (a small range).
    fit = np.stack([WHY_POS, WHY_POS + np.where(np.arange(9)[:, None] == 5, [1.0, 0, 0], 0.0)])
    return le.why_context(why_model(links), WHY_MARKERS, fit)


def pose(found=True, ambiguous=0, **flags) -> SimpleNamespace:
    return SimpleNamespace(
        found=found,
        num_ambiguous=ambiguous,
        rotation=np.eye(3),
        translation=np.zeros(3),
        **{f: flags.get(f, False) for f in le.FLAGS},
    )


def why(ctx, cols, assignment, a=None, b=None, cand=None, moved=None, extra_rows=()):
    """Events of a frame showing ``cols`` (segments columns, model index = column here but for x)
    plus ``extra_rows`` ((truth code, position)); ``assignment`` a column per row or -1."""
    truth = np.array(list(cols) + [t for t, _ in extra_rows])
    pts = np.array(
        [WHY_POS[c] + (moved or {}).get(c, 0.0) for c in cols] + [p for _, p in extra_rows], float
    )
    parts = {"a": a or pose(), "b": b or pose()}
    cand = cand or {"a": 1, "b": 1}
    return le.why_frame(ctx, truth, pts, np.asarray(assignment), parts, cand)


def causes(events) -> list[str]:
    return sorted(e["cause"] for e in events)


ALL_A, ALL_B = [0, 1, 2, 3], [4, 5, 6]


def test_why_a_correct_frame_has_no_event():
    ctx = why_ctx()
    assert why(ctx, ALL_A + ALL_B + [7], ALL_A + ALL_B + [7]) == []


def test_why_wrong_labels_by_what_the_point_was():
    ctx = why_ctx()
    ghost = (le.GHOST, [300.0, 0, 0])
    distractor = (le.DISTRACTOR, [0, 300.0, 0])
    # A ghost labeled a3 (a3 not in view), a distractor labeled e.
    ev = why(ctx, [0, 1, 2] + ALL_B, [0, 1, 2] + ALL_B + [3, 7], extra_rows=[ghost, distractor])
    assert causes(ev) == sorted(
        [le.W_DISTRACTOR + ", labeled as extra", le.W_GHOST + ", labeled as part marker"]
    )
    # x (outside the model) labeled b2.
    ev = why(ctx, ALL_A + [4, 5, 8], ALL_A + [4, 5, 6])
    assert causes(ev) == [le.W_OUTSIDE + ", labeled as part marker"]
    # a1 and a2 swapped: a swap; a1 a2 a3 rotated: turned round; b0 labeled a0: another part.
    ev = why(ctx, ALL_A + ALL_B, [0, 2, 1, 3] + ALL_B)
    assert causes(ev) == [le.W_SWAP + ", labeled as part marker"] * 2
    ev = why(ctx, ALL_A + ALL_B, [0, 2, 3, 1] + ALL_B)
    assert causes(ev) == [le.W_TURNED + ", labeled as part marker"] * 3
    ev = why(ctx, [1, 2, 3] + ALL_B, [1, 2, 3, 0, 5, 6], b=pose(found=False))
    assert le.W_OTHER + ", labeled as part marker" in causes(ev)
    assert [e["truth"] for e in ev if e["kind"] == "wrong"] == ["b"]
    # The labeled part's state is kept.
    ev = why(ctx, ALL_A + ALL_B, [0, 2, 1, 3] + ALL_B, a=pose(isolated=True, tracked=True))
    assert {e["flags"] for e in ev} == {"isolated+tracked"}


def test_why_unlabeled_markers_of_found_parts():
    ctx = why_ctx()
    ev = why(ctx, ALL_A + ALL_B, [0, 1, -1, -1] + ALL_B, a=pose(ambiguous=2))
    assert causes(ev) == [le.U_AMBIGUOUS] * 2
    ev = why(ctx, ALL_A + ALL_B, [0, 1, 2, -1] + ALL_B, moved={3: [0, 0, 20.0]})
    assert causes(ev) == [le.U_UNMATCHED]
    assert ev[0]["residual_mm"] == pytest.approx(20.0) and ev[0]["tolerance_mm"] == 5.0
    ev = why(ctx, ALL_A + ALL_B, [0, 1, 2, -1] + ALL_B, moved={3: [0, 0, 2.0]})
    assert causes(ev) == [le.U_UNMATCHED_IN]


def test_why_unlabeled_markers_of_parts_not_found():
    ctx = why_ctx()
    miss_b = ALL_A + [-1, -1, -1]
    nf = pose(found=False)
    # No candidate: b1 20 mm out (skin motion beyond tolerance, outside the fit range) or in shape.
    ev = why(ctx, ALL_A + ALL_B, miss_b, b=nf, cand={"a": 1, "b": 0}, moved={5: [20.0, 0, 0]})
    assert causes(ev) == [le.U_BEYOND] * 3
    assert ev[0]["excess_mm"] > 5.0 and ev[0]["fit_beyond_mm"] > le.COVER_SLACK_MM
    ev = why(ctx, ALL_A + ALL_B, miss_b, b=nf, cand={"a": 1, "b": 0})
    assert causes(ev) == [le.U_NO_CANDIDATE] * 3
    assert ev[0]["excess_mm"] < 0 and ev[0]["fit_beyond_mm"] == 0.0
    # Candidates rejected: a not found (isolated), a found with the band a0-b0 held or broken.
    ev = why(ctx, ALL_A + ALL_B, [-1] * 7, a=nf, b=nf, cand={"a": 0, "b": 2})
    assert causes(ev).count(le.U_REJ_ISOLATED) == 3
    ev = why(ctx, ALL_A + ALL_B, miss_b, b=nf, cand={"a": 1, "b": 2})
    assert causes(ev) == [le.U_REJ_NEIGHBOUR] * 3
    far = {c: [0, 0, -30.0] for c in ALL_B}  # b 30 mm lower: the band 290-310 broken
    ev = why(ctx, ALL_A + ALL_B, miss_b, b=nf, cand={"a": 1, "b": 2}, moved=far)
    assert causes(ev) == [le.U_REJ_LINK] * 3 and ev[0]["link_beyond_mm"] == pytest.approx(20.0)
    ev = why(why_ctx(links=False), ALL_A + ALL_B, miss_b, b=nf, cand={"a": 1, "b": 2})
    assert causes(ev) == [le.U_REJ_NO_LINKS] * 3
    # A part with 2 markers in view is not identifiable: no event.
    assert why(ctx, ALL_A + [4, 5], ALL_A + [-1, -1], b=nf, cand={"a": 1, "b": 0}) == []


def test_why_unlabeled_extras():
    ctx = why_ctx()
    ev = why(ctx, ALL_A + [7], [-1] * 5, a=pose(found=False), cand={"a": 0, "b": 0})
    assert le.U_EXTRA_NO_PART in causes(ev)
    ev = why(ctx, ALL_A + [7], ALL_A + [-1])
    assert causes(ev) == [le.U_EXTRA_HOLDS]
    # A ghost 70 mm from a0 too: inside the band, a rival of e.
    ev = why(ctx, ALL_A + [7], ALL_A + [-1, -1], extra_rows=[(le.GHOST, [0, -70.0, 0])])
    assert causes(ev) == [le.U_EXTRA_RIVAL] and ev[0]["rivals"] == 1
    ev = why(
        ctx, ALL_A + [7], ALL_A + [-1], moved={7: [20.0, 20.0, 0]}
    )  # 99 mm from a0: band 65-75
    assert causes(ev) == [le.U_EXTRA_BAND] and ev[0]["band_beyond_mm"] > 20.0
    ev = why(ctx, [1, 2, 3, 7], [1, 2, 3, -1])  # a0, its band marker, not in view
    assert causes(ev) == [le.U_EXTRA_UNSEEN]


def test_why_tally_counts_and_reports_every_cause():
    ctx = why_ctx()
    tally = le.WhyTally(identifiable=14)
    for ev in why(ctx, ALL_A + ALL_B, [0, 2, 1, 3] + ALL_B) + why(
        ctx,
        ALL_A + ALL_B,
        ALL_A + [-1] * 3,
        b=pose(found=False),
        cand={"a": 1, "b": 0},
        moved={5: [20.0, 0, 0]},
    ):
        tally.add(ev, frame=7)
    assert tally.causes == {le.W_SWAP + ", labeled as part marker": 2, le.U_BEYOND: 3}
    assert list(tally.not_found) == ["b"] and len(tally.not_found["b"][0]) == 3
    assert np.isnan(tally.not_found["b"][5]).all()  # no candidate: no link checked
    text = le.why_report({"t": {"stream": tally}}, ["stream"])
    assert f"| {le.U_BEYOND} | 3 | 21.43 |" in text
    assert "frame 7" in text


def _triad_take(frames=60):
    """Three markers of one rigid triad moving 5 mm a frame along x, (F, 3, 3) mm."""
    shape = np.array([[0.0, 0.0, 0.0], [80.0, 0.0, 0.0], [20.0, 60.0, 0.0]])
    t = np.arange(frames)[:, None, None] * np.array([5.0, 0.0, 0.0])
    return shape[None] + t + np.array([0.0, 0.0, 1000.0])


SEG = __import__("types").SimpleNamespace(markers=["A", "B", "C"], parts={"tri": ["A", "B", "C"]})


def test_an_unnamed_point_beside_a_named_marker_is_its_duplicate_and_a_far_one_a_distractor():
    pts = _triad_take()
    extra = np.full((60, 2, 3), np.nan)
    extra[10:20, 0] = pts[10:20, 0] + [3.0, 0.0, 0.0]  # 3 mm from A: A reconstructed twice
    extra[10:20, 1] = pts[10:20, 0] + [0.0, 0.0, 40.0]  # 40 mm above A: another marker
    codes = le.reconcile(pts, extra, SEG)
    assert np.all(codes[10:20, 0] == le.DUP - 0)
    assert np.all(codes[10:20, 1] == le.DISTRACTOR)


def test_an_unnamed_point_where_an_absent_marker_belongs_is_that_marker():
    pts = _triad_take()
    extra = np.full((60, 2, 3), np.nan)
    extra[45:, 0] = pts[45:, 2] + [0.5, 0.0, 0.0]  # C lost at 40, unnamed from 45 (no bridge)
    extra[45:, 1] = pts[45:, 2] + [0.0, 25.0, 0.0]  # 25 mm off where C belongs: not C
    pts = pts.copy()
    pts[40:, 2] = np.nan
    codes = le.reconcile(pts, extra, SEG)
    assert np.all(codes[45:, 0] == 2)
    assert np.all(codes[45:, 1] == le.DISTRACTOR)


def test_unnamed_trajectories_that_continue_named_ones_are_those_markers():
    pts = _triad_take()
    extra = np.full((60, 4, 3), np.nan)
    extra[31:, :3] = pts[31:]  # the whole triad unnamed from frame 31 (one frame lost at 30)
    extra[31:, 3] = pts[31:, 0] + [0.0, 0.0, 200.0]  # a marker elsewhere, starting then too
    pts = pts.copy()
    pts[30:] = np.nan
    codes = le.reconcile(pts, extra, SEG)
    assert [set(codes[31:, i].tolist()) for i in range(4)] == [{0}, {1}, {2}, {le.DISTRACTOR}]


def test_a_duplicate_labeled_as_its_marker_is_not_wrong_and_stands_for_it():
    # Part a: 0, 1, 2 in view; a duplicate of 2 labeled 2 while 2's own point is unlabeled.
    truth = np.array([0, 1, 2, le.DUP - 2, le.DUP - 1])
    assignment = np.array([0, 1, -1, 2, 0])  # the duplicate of 1 labeled 0: wrong
    c = le.score(truth, assignment, TO_COL, PARTS, EXTRAS)
    assert c["identifiable"] == 3 and c["id_correct"] == 3 and c["id_unlabeled"] == 0
    assert c["labeled"] == 3 and c["wrong"] == 1
