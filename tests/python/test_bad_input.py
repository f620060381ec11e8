"""Bad input on the Python side: every studio command-line value checked before anything
starts, take files that survive a flipped byte, empty takes and missing output folders as clear
errors. Each test shows the exact message and that nothing already recorded is lost."""

from __future__ import annotations

import os
import shutil
import socket
import struct
import subprocess
import zlib
from pathlib import Path

import numpy as np
import pytest
from conftest import DATA, REPO, studio_binary
from ptmocap import cli
from ptmocap.cli import EXIT_ERROR
from ptmocap.errors import ConfigError
from ptmocap.io import Take, read_take, write_take
from ptmocap.studio_take import read_studio_take

STUDIO_ENV = {**os.environ, "PYTHONPATH": os.pathsep.join(
    [str(REPO / "python")] + [p for p in os.environ.get("PYTHONPATH", "").split(os.pathsep) if p])}


def _studio(*args: str, timeout: float = 120) -> subprocess.CompletedProcess:
    return subprocess.run([studio_binary(), "--quiet", *args], capture_output=True, text=True,
                          timeout=timeout, cwd=REPO, env=STUDIO_ENV)


def _ptmocap(capsys, *args: str) -> tuple[int, str]:
    """Runs the ptmocap command line in process: (exit status, stderr). An exception escaping
    main() (a traceback for the user) fails the test."""
    code = cli.main([str(a) for a in args])
    return code, capsys.readouterr().err


# --- 1. studio command-line values ---------------------------------------------------------

@pytest.mark.parametrize("argv, message", [
    (["--replay-frames", "0"], "--replay-frames: must be >= 1 (got 0)"),
    (["--replay-frames", "-1"], "--replay-frames: must be >= 1 (got -1)"),
    (["--queue-depth", "0"], "--queue-depth: must be > 0 (got 0)"),
    (["--flush-every", "0"], "--flush-every: must be > 0 (got 0)"),
    (["--extract-threads", "0"], "--extract-threads: must be >= 1 (got 0)"),
    (["--extract-threads", "-2"], "--extract-threads: must be >= 1 (got -2)"),
    (["--label-threads", "-1"], "--label-threads: must be >= 0 (got -1)"),
    (["--status-interval", "0"], "--status-interval: must be > 0 (got 0.0)"),
    (["--status-interval", "-1"], "--status-interval: must be > 0 (got -1.0)"),
    (["--seconds", "-1"], "--seconds: must be >= 0 (got -1.0)"),
    (["--seconds", "nan"], "--seconds: expected a finite number, got nan"),
    (["--seconds", "inf"], "--seconds: expected a finite number, got inf"),
    (["--encoder-wait-ms", "-1"], "--encoder-wait-ms: must be in [0, 100] (got -1.0)"),
    (["--encoder-wait-ms", "nan"], "--encoder-wait-ms: expected a finite number, got nan"),
    (["--stream-port", "70000"], "--stream-port: must be 0..65535 (0 = any free port) (got 70000)"),
    (["--stream-port", "-1"], "--stream-port: must be 0..65535 (0 = any free port) (got -1)"),
    (["--stream-bind", "nowhere"], "--stream-bind: 'nowhere' is not an IPv4 address (e.g. "
                                   "127.0.0.1, or 0.0.0.0 for all interfaces)"),
    # TEST-NET-1: an address of no interface of this machine.
    (["--stream-bind", "192.0.2.1", "--stream-port", "0"],
     "--stream-bind: cannot listen on 192.0.2.1:0: Cannot assign requested address"),
    (["--fault-late-ms", "-5"], "--fault-late-ms: must be >= 0 (got -5.0)"),
    (["--slow-stage-us", "-1"], "--slow-stage-us: must be >= 0 (got -1)"),
])
def test_studio_value_out_of_range_is_an_error_before_anything_starts(tmp_path, argv, message):
    from ptmocap.studio_app import prepare

    d = tmp_path / "take"
    with pytest.raises(ConfigError) as e:
        prepare([*argv, "--take-dir", str(d)])
    assert str(e.value) == message
    assert not d.exists()


def test_studio_port_in_use_is_an_error_when_asked_for(tmp_path):
    from ptmocap.studio_app import prepare

    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as busy:
        busy.bind(("127.0.0.1", 0))
        busy.listen(1)
        port = busy.getsockname()[1]
        d = tmp_path / "take"
        with pytest.raises(ConfigError) as e:
            prepare(["--stream-port", str(port), "--take-dir", str(d)])
        assert str(e.value) == (f"--stream-port: cannot listen on 127.0.0.1:{port}: Address "
                                "already in use (another studio running? use --stream-port 0 "
                                "or --no-stream)")
        assert not d.exists()
        # --no-stream: the port is not needed, so not checked.
        with pytest.raises(ConfigError, match="--queue-depth"):
            prepare(["--stream-port", str(port), "--no-stream", "--queue-depth", "0"])


def test_replay_frames_are_bounded_by_memory(tmp_path):
    from ptmocap.config import load_studio_config
    from ptmocap.studio_app import _check_replay_memory, prepare

    cams = load_studio_config(None).nominal_cameras()
    # 1000 frames x 6 x 512 x 512 bytes = 1.57 GB against 1 GB available.
    with pytest.raises(ConfigError) as e:
        _check_replay_memory(1000, cams, 10**9)
    assert str(e.value) == ("--replay-frames: 1000 frames x 6 cameras x 512 x 512 px need "
                            "1.57 GB of memory, more than 75 % of the 1 GB available")
    _check_replay_memory(476, cams, 10**9)  # 0.749 GB: fits
    with pytest.raises(ConfigError, match="75 % of the 1 GB"):
        _check_replay_memory(477, cams, 10**9)
    # On this machine: a billion frames (1.57 PB) never fit.
    d = tmp_path / "take"
    with pytest.raises(ConfigError, match=r"^--replay-frames: 1000000000 frames x 6 cameras x "
                       r"512 x 512 px need 1\.57e\+06 GB of memory, more than 75 % of the "
                       r"[\d.e+]+ GB available$"):
        prepare(["--source", "replay", "--replay-frames", "1000000000", "--take-dir", str(d)])
    assert not d.exists()


def test_report_json_folder_must_exist(tmp_path):
    from ptmocap.studio_app import prepare

    d = tmp_path / "take"
    with pytest.raises(ConfigError) as e:
        prepare(["--report-json", str(tmp_path / "no" / "r.json"), "--take-dir", str(d)])
    assert str(e.value) == (f"--report-json: the folder {tmp_path / 'no'} of "
                            f"{tmp_path / 'no' / 'r.json'} does not exist")
    assert not d.exists()


def test_take_dir_that_cannot_be_created_is_named(tmp_path):
    from ptmocap.studio_app import prepare

    (tmp_path / "file").write_text("not a folder")
    d = tmp_path / "file" / "take"
    with pytest.raises(ConfigError) as e:
        prepare(["--seconds", "1", "--take-dir", str(d)])
    assert str(e.value) == f"--take-dir: cannot create {d}: Not a directory"


def test_studio_binary_reports_a_bad_value_in_one_line_and_touches_nothing(tmp_path):
    d = tmp_path / "take"
    for argv, line in [
        (["--queue-depth", "0"], "--queue-depth: must be > 0 (got 0)"),
        (["--stream-port", "70000"], "--stream-port: must be 0..65535 (0 = any free port) "
                                     "(got 70000)"),
        (["--source", "replay", "--replay-frames", "-1"], "--replay-frames: must be >= 1 (got -1)"),
    ]:
        r = _studio(*argv, "--take-dir", str(d))
        assert r.returncode == 2, r.stderr
        assert r.stderr == f"ptmocap-studio: error: {line}\n"
        assert not d.exists()


# --- 2. take files survive corruption ------------------------------------------------------

def _records(raw: bytes) -> list[tuple[int, int]]:
    """(offset, end) of every record of a whole take file."""
    (hlen,) = struct.unpack_from("<I", raw, 8)
    off, out = 12 + hlen, []
    while off < len(raw):
        assert raw[off:off + 4] == b"FRM1"
        (n,) = struct.unpack_from("<I", raw, off + 4)
        out.append((off, off + 12 + n))
        off += 12 + n
    return out


@pytest.fixture(scope="module")
def recorded(tmp_path_factory):
    """A real take: the studio binary, 1 s of the simulated studio, every frame recorded."""
    d = tmp_path_factory.mktemp("bad_input") / "take"
    r = _studio("--seconds", "1", "--every-frame", "--no-stream", "--heads", "inprocess",
                "--take-dir", str(d))
    assert r.returncode == 0, r.stderr
    raw = (d / "take.ptmt").read_bytes()
    recs = _records(raw)
    assert len(recs) >= 200  # 262 at 262 fps
    return d, raw, recs


def _take_copy(recorded, tmp_path, raw: bytes) -> Path:
    d = tmp_path / "copy"
    shutil.copytree(recorded[0], d)
    (d / "take.ptmt").write_bytes(raw)
    return d


def _same_frame(a, b) -> bool:
    return (a.frame_index == b.frame_index and a.timestamp_ns == b.timestamp_ns
            and np.array_equal(a.points, b.points) and len(a.cameras) == len(b.cameras)
            and all(np.array_equal(x.centroids, y.centroids) for x, y in zip(a.cameras, b.cameras)))


@pytest.mark.parametrize("where", ["payload", "marker", "length", "crc"])
def test_flipped_byte_costs_only_its_record(recorded, tmp_path, where):
    d0, raw, recs = recorded
    whole = read_studio_take(d0)
    assert whole.skipped == [] and whole.truncated_bytes == 0
    k = len(recs) // 2
    off, end = recs[k]
    at = {"payload": off + 12 + (end - off - 12) // 2, "marker": off + 1, "length": off + 7,
          "crc": off + 9}[where]
    bad = bytearray(raw)
    bad[at] ^= 0x40
    d = _take_copy(recorded, tmp_path, bytes(bad))
    st = read_studio_take(d)
    assert len(st.frames) == len(whole.frames) - 1
    kept = whole.frames[:k] + whole.frames[k + 1:]
    assert all(_same_frame(a, b) for a, b in zip(st.frames, kept))
    assert st.truncated_bytes == 0 and len(st.skipped) == 1
    s = st.skipped[0]
    before, after = whole.frames[k - 1].frame_index, whole.frames[k + 1].frame_index
    assert (s.offset, s.num_bytes, s.num_records, s.frame_before, s.frame_after) == (
        off, end - off, 1, before, after)
    assert st.warnings() == [
        f"{d / 'take.ptmt'}: skipped 1 damaged record(s), {end - off} bytes at byte offset {off} "
        f"(CRC or framing error), between frame {before} and frame {after}"]


def test_cut_last_record_is_truncated_at_the_end(recorded, tmp_path):
    d0, raw, recs = recorded
    off, end = recs[-1]
    d = _take_copy(recorded, tmp_path, raw[:end - 5])
    st = read_studio_take(d)
    assert len(st.frames) == len(recs) - 1 and st.skipped == []
    assert st.truncated_bytes == end - 5 - off
    assert st.warnings() == [f"{d / 'take.ptmt'}: truncated at the end: {end - 5 - off} trailing "
                             "bytes of an unfinished record ignored"]


def test_damaged_last_record_is_not_an_unfinished_write(recorded, tmp_path):
    # Complete (its length reaches the end of the file) but failing its CRC: damage, reported
    # as a skipped record, not as the unfinished end of a crash.
    d0, raw, recs = recorded
    off, end = recs[-1]
    bad = bytearray(raw)
    bad[end - 3] ^= 0x10
    d = _take_copy(recorded, tmp_path, bytes(bad))
    st = read_studio_take(d)
    assert len(st.frames) == len(recs) - 1 and st.truncated_bytes == 0
    before = read_studio_take(d0).frames[-2].frame_index
    assert st.warnings() == [f"{d / 'take.ptmt'}: skipped 1 damaged record(s), {end - off} bytes "
                             f"at byte offset {off} (CRC or framing error), between frame "
                             f"{before} and the end"]


def test_export_of_a_damaged_take_warns_and_keeps_every_other_frame(recorded, tmp_path, capsys):
    d0, raw, recs = recorded
    off, end = recs[10]
    bad = bytearray(raw)
    bad[off + 40] ^= 0xFF
    d = _take_copy(recorded, tmp_path, bytes(bad))
    out = tmp_path / "x.trc"
    code, err = _ptmocap(capsys, "export", d, "-o", out)
    assert code == 0, err
    assert err == (f"ptmocap export: warning: {d / 'take.ptmt'}: skipped 1 damaged record(s), "
                   f"{end - off} bytes at byte offset {off} (CRC or framing error), between "
                   f"frame {read_studio_take(d0).frames[9].frame_index} and frame "
                   f"{read_studio_take(d0).frames[11].frame_index}\n")
    assert read_take(out).num_frames == len(recs) - 1


def test_reprocess_of_a_damaged_take_warns(recorded, tmp_path, capsys):
    d0, raw, recs = recorded
    short = bytearray(raw[:recs[20][1]])  # 21 frames, to keep the run short
    off, end = recs[5]
    short[off + 30] ^= 0x01
    d = _take_copy(recorded, tmp_path, bytes(short))
    out = tmp_path / "re.c3d"
    code, err = _ptmocap(capsys, "reprocess", d, "-o", out)
    assert code == 0, err
    assert f"ptmocap reprocess: warning: {d / 'take.ptmt'}: skipped 1 damaged record(s), " \
           f"{end - off} bytes at byte offset {off}" in err
    assert read_take(out).num_frames == 20


# --- 3. empty results are errors -----------------------------------------------------------

def test_header_only_take_is_an_error_and_writes_nothing(recorded, tmp_path, capsys):
    d0, raw, recs = recorded
    d = _take_copy(recorded, tmp_path, raw[:recs[0][0]])
    ptmt = d / "take.ptmt"
    for cmd in ("export", "reprocess"):
        for name in ("x.c3d", "x.trc"):
            out = tmp_path / name
            code, err = _ptmocap(capsys, cmd, d, "-o", out)
            assert code == EXIT_ERROR
            assert err == (f"ptmocap {cmd}: error: {ptmt}: no frames recorded (the take holds "
                           "only its header): nothing to write\n")
            assert not out.exists()


def test_write_take_refuses_an_empty_take(tmp_path):
    from ptmocap.errors import FileFormatError

    for name in ("e.c3d", "e.trc"):
        with pytest.raises(FileFormatError) as e:
            write_take(tmp_path / name, Take(points=np.zeros((0, 2, 3)), labels=["A", "B"],
                                             rate=100.0))
        assert str(e.value) == f"{tmp_path / name}: nothing to write: the take has no frames"
    assert list(tmp_path.iterdir()) == []


def test_label_of_a_take_without_any_point_is_an_error(recorded, tmp_path, capsys):
    src = tmp_path / "empty.trc"
    write_take(src, Take(points=np.full((5, 3, 3), np.nan), labels=["A", "B", "C"], rate=100.0))
    out = tmp_path / "labeled.c3d"
    code, err = _ptmocap(capsys, "label", src, "-o", out, "--model", recorded[0] / "body.yaml")
    assert code == EXIT_ERROR
    assert err == (f"ptmocap label: error: {src}: no marker position in any of its 5 frames "
                   "(all missing): nothing to label\n")
    assert not out.exists()


# --- 4. missing output folder --------------------------------------------------------------

def test_missing_output_folder_is_named_before_any_work(recorded, tmp_path, capsys):
    d0 = recorded[0]
    missing = tmp_path / "no" / "such"
    take = DATA / "opensim-core_walking2.c3d"
    cases = [
        ("label", [take, "--model", d0 / "body.yaml", "-o", missing / "out.c3d"], "out.c3d"),
        ("label", [take, "--model", d0 / "body.yaml", "-o", tmp_path / "ok.c3d",
                   "--assignments", missing / "a.npz"], "a.npz"),
        ("export", [d0, "-o", missing / "out.trc"], "out.trc"),
        ("reprocess", [d0, "-o", missing / "out.c3d"], "out.c3d"),
        ("model fit", ["--segments", DATA / "segments" / "opensim-core_walking2.yaml",
                       "--take", take, "-o", missing / "m.yaml"], "m.yaml"),
    ]
    for cmd, argv, name in cases:
        code, err = _ptmocap(capsys, *cmd.split(), *argv)
        assert code == EXIT_ERROR, cmd
        assert err == (f"ptmocap {cmd}: error: {missing / name}: the output folder {missing} "
                       "does not exist\n"), cmd
    assert not (tmp_path / "no").exists() and not (tmp_path / "ok.c3d").exists()


def test_take_files_are_untouched_by_failed_commands(recorded, tmp_path, capsys):
    # Every failure above reads the recording and writes nothing beside it.
    d0, raw, _ = recorded
    names = sorted(p.name for p in d0.iterdir())
    _ptmocap(capsys, "export", d0, "-o", tmp_path / "no" / "x.c3d")
    _ptmocap(capsys, "reprocess", d0, "-o", tmp_path / "no" / "x.c3d")
    assert (d0 / "take.ptmt").read_bytes() == raw
    assert sorted(p.name for p in d0.iterdir()) == names


def test_atomic_write_failure_is_an_output_error(tmp_path):
    from ptmocap.io.atomic import OutputError, atomic_path

    with pytest.raises(OutputError) as e:
        with atomic_path(tmp_path / "x.txt") as tmp:
            tmp.write_text("partial")
            raise OSError(28, "No space left on device")
    assert str(e.value) == f"{tmp_path / 'x.txt'}: write failed (No space left on device)"
    assert list(tmp_path.iterdir()) == []  # no temp file, no half-written output


def test_crc_checked_record_layout_matches_the_writer(recorded):
    # The reader's resynchronisation relies on the writer's framing: marker, length, CRC32.
    _, raw, recs = recorded
    off, end = recs[0]
    (n, crc) = struct.unpack_from("<II", raw, off + 4)
    assert raw[off:off + 4] == b"FRM1" and end - off - 12 == n
    assert zlib.crc32(raw[off + 12:end]) == crc


def test_atomic_write_gives_the_usual_file_mode(tmp_path):
    from ptmocap.io.atomic import atomic_path

    mask = os.umask(0o022)
    try:
        with atomic_path(tmp_path / "m.yaml") as tmp:
            tmp.write_text("x: 1\n")
    finally:
        os.umask(mask)
    assert (tmp_path / "m.yaml").stat().st_mode & 0o777 == 0o644


def test_reprocess_of_a_take_file_without_its_folder_names_what_is_missing(recorded, tmp_path,
                                                                          capsys):
    d0, raw, _ = recorded
    alone = tmp_path / "alone.ptmt"
    alone.write_bytes(raw)
    code, err = _ptmocap(capsys, "reprocess", alone, "-o", tmp_path / "o.c3d")
    assert code == EXIT_ERROR
    assert err == (f"ptmocap reprocess: error: {tmp_path / 'studio.yaml'}: no such file: the "
                   "studio configuration the take was recorded with belongs beside alone.ptmt; "
                   "give one with --config\n")
    code, err = _ptmocap(capsys, "reprocess", alone, "--config", d0 / "studio.yaml",
                         "-o", tmp_path / "o.c3d")
    assert code == EXIT_ERROR and "body.yaml: no such file" in err and "--model" in err
    assert not (tmp_path / "o.c3d").exists()


# --- malformed body models, segments files and take headers (found by tests/python/test_fuzz.py)

def _take_with_header(path: Path, header: dict) -> Path:
    import json

    h = json.dumps(header).encode()
    path.write_bytes(b"PTMTAKE1" + struct.pack("<I", len(h)) + h)
    return path


@pytest.mark.parametrize("names", [["A", "A"], [""], ["A", " "]])
def test_take_header_with_bad_marker_names_is_a_file_error(tmp_path, names):
    from ptmocap.errors import FileFormatError

    p = _take_with_header(tmp_path / "take.ptmt", {"frame_rate_hz": 262.0, "camera_ids": ["c"],
                                                   "marker_names": names, "part_names": []})
    with pytest.raises(FileFormatError) as e:
        read_studio_take(p)
    assert str(e.value) == f"{p}: header: marker_names must be unique, non-empty names"


@pytest.mark.parametrize("band, message", [
    (["A", "D", None, 300], "['A', 'D', None, 300]: min_mm and max_mm must be numbers"),
    (["A", "D", "wide", 300], "['A', 'D', 'wide', 300]: min_mm and max_mm must be numbers"),
    (["A", "D", 10], "expected [marker_a, marker_b, min_mm, max_mm], got ['A', 'D', 10]"),
])
def test_body_model_band_that_is_not_numbers_names_the_key(tmp_path, band, message):
    import yaml
    from ptmocap.label import BodyModel

    path = tmp_path / "body.yaml"
    tri = {"A": [0, 0, 0], "B": [100, 0, 0], "C": [0, 100, 0]}
    path.write_text(yaml.safe_dump({
        "parts": {"p": {"markers": tri}, "q": {"markers": {k.lower(): v for k, v in tri.items()}}},
        "links": [{"parts": ["p", "q"], "bands": [band]}]}))
    with pytest.raises(ConfigError) as e:
        BodyModel.load(path)
    assert e.value.key_path == "links[0].bands" and e.value.reason == message


def test_yaml_files_that_are_not_utf8_or_have_wrong_containers(tmp_path):
    from ptmocap.errors import FileFormatError
    from ptmocap.label import BodyModel
    from ptmocap.model_fit import load_segments

    p = tmp_path / "x.yaml"
    p.write_bytes(b"\x80parts: {}\n")
    for load in (BodyModel.load, load_segments):
        with pytest.raises(FileFormatError) as e:
            load(p)
        assert str(e.value) == f"{p}: not a text (UTF-8) file: byte 0"
    p.write_text("parts:\n  p: [A, B, C]\nextras:\n  M: true\n")
    with pytest.raises(ConfigError) as e:
        load_segments(p)
    assert e.value.key_path == "extras.M" and "expected a list of parts, got True" in e.value.reason
    p.write_text("parts:\n  p: [A, B, C]\nlinks: 7\n")
    with pytest.raises(ConfigError, match="links: expected a list"):
        load_segments(p)
