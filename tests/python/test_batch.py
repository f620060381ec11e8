"""``ptmocap batch reprocess|label`` on a small archive of real studio takes (the studio binary,
simulated, fractions of a second each): the outputs are byte for byte those of the single command
run take by take, whichever engine (in process, process pool, mpirun); a rerun skips finished
takes and redoes changed, corrupted and failed ones; a bad take fails alone, in one line."""

from __future__ import annotations

import json
import os
import re
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from conftest import studio_binary
from ptmocap.batch import BatchError, find_takes, plan_jobs

# Three takes of different lengths, two with the same folder name (their outputs must not clash).
TAKES = {"day1/a": 0.3, "day1/b": 0.4, "day2/a": 0.5}


def _cli(*args, cwd=None, launcher=()) -> subprocess.CompletedProcess:
    return subprocess.run([*launcher, sys.executable, "-m", "ptmocap", *map(str, args)],
                          capture_output=True, text=True, timeout=600, cwd=cwd)


@pytest.fixture(scope="module")
def archive(tmp_path_factory) -> Path:
    root = tmp_path_factory.mktemp("batch") / "archive"
    for name, seconds in TAKES.items():
        r = subprocess.run([studio_binary(), "--quiet", "--seconds", str(seconds), "--every-frame",
                            "--no-stream", "--heads", "inprocess", "--take-dir", str(root / name)],
                           capture_output=True, text=True, timeout=600)
        assert r.returncode == 0, r.stderr
    return root


@pytest.fixture(scope="module")
def single(archive, tmp_path_factory) -> dict[str, bytes]:
    """Each take through ``ptmocap reprocess`` on its own: what the batch must reproduce."""
    out = tmp_path_factory.mktemp("single")
    files = {}
    for name in TAKES:
        path = out / (name.replace("/", "_") + ".c3d")
        r = _cli("reprocess", archive / name, "-o", path)
        assert r.returncode == 0, r.stderr
        files[name] = path.read_bytes()
    return files


def _copy(archive: Path, tmp_path: Path) -> Path:
    d = tmp_path / "archive"
    shutil.copytree(archive, d)
    return d


def _rows(stdout: str) -> dict[str, list[str]]:
    """The summary table's rows by take: [status, frames, labeled %, estimated %, seconds]."""
    rows = {}
    for line in stdout.splitlines():
        cells = line.split()
        if len(cells) == 6 and cells[1] in ("done", "failed", "skipped"):
            rows[cells[0]] = cells[1:]
    return rows


def _frames(take_dir: Path) -> int:
    from ptmocap.studio_take import read_studio_take

    return len(read_studio_take(take_dir).frames)


def test_reprocess_batch_is_the_single_command_per_take(archive, single, tmp_path):
    out = tmp_path / "out"
    r = _cli("batch", "reprocess", archive, "-o", out, "-j", "2", "--quiet")
    assert r.returncode == 0, r.stderr
    assert "Traceback" not in r.stderr
    for name, data in single.items():
        assert (out / f"{name}.c3d").read_bytes() == data, name
    rows = _rows(r.stdout)
    assert sorted(rows) == sorted(TAKES)
    for name in TAKES:
        status, frames, labeled, estimated, _ = rows[name]
        assert status == "done"
        assert int(frames) == _frames(archive / name)
        assert 0.0 < float(labeled) <= 100.0 and 0.0 <= float(estimated) <= 100.0
    assert "3 takes: 3 done, 0 skipped (finished before), 0 failed" in r.stdout
    journal = json.loads((out / "batch-reprocess.json").read_text())
    assert journal["command"] == "reprocess"
    assert {Path(t).relative_to(archive).as_posix(): v["status"]
            for t, v in journal["takes"].items()} == dict.fromkeys(TAKES, "done")


def test_beside_each_take_in_process_with_a_list_file(archive, single, tmp_path):
    d = _copy(archive, tmp_path)
    listing = d / "takes.txt"
    listing.write_text("# the archive\nday1/a\nday1/b\n\nday2/a  # last\n")
    r = _cli("batch", "reprocess", listing, "-j", "1", "--quiet")
    assert r.returncode == 0, r.stderr
    for name, data in single.items():
        assert (d / name / "reprocessed.c3d").read_bytes() == data, name
    assert (d / "batch-reprocess.json").is_file()


def test_label_batch_is_the_single_command_per_take(archive, single, tmp_path):
    inputs = tmp_path / "in"
    for name, data in single.items():
        (inputs / name).parent.mkdir(parents=True, exist_ok=True)
        (inputs / f"{name}.c3d").write_bytes(data)
    model = archive / "day1/a/body.yaml"
    for mode in ("offline", "stream"):
        out = tmp_path / f"out_{mode}"
        r = _cli("batch", "label", str(inputs / "**" / "*.c3d"), "--model", model, "--mode",
                 mode, "-o", out, "-j", "2", "--quiet")
        assert r.returncode == 0, r.stderr
        assert set(_rows(r.stdout)) == {f"{n}.c3d" for n in TAKES}
        for name in TAKES:
            ref = tmp_path / f"{mode}_{name.replace('/', '_')}.c3d"
            s = _cli("label", inputs / f"{name}.c3d", "--model", model, "--mode", mode, "-o", ref,
                     "--quiet")
            assert s.returncode == 0, s.stderr
            assert (out / f"{name}.c3d").read_bytes() == ref.read_bytes(), (mode, name)


def test_rerun_skips_finished_takes_and_redoes_changed_ones(archive, single, tmp_path):
    d = _copy(archive, tmp_path)
    out = tmp_path / "out"
    assert _cli("batch", "reprocess", d, "-o", out, "--quiet").returncode == 0
    r = _cli("batch", "reprocess", d, "-o", out, "--quiet")
    assert r.returncode == 0, r.stderr
    assert {n: row[0] for n, row in _rows(r.stdout).items()} == dict.fromkeys(TAKES, "skipped")
    # A corrupted output (truncated, as by a crash of some other tool) and a changed input
    # (the take recorded again) are redone; the third take is not.
    path = out / "day1/a.c3d"
    path.write_bytes(path.read_bytes()[:1000])
    shutil.copy(archive / "day2/a/take.ptmt", d / "day1/b/take.ptmt")
    r = _cli("batch", "reprocess", d, "-o", out, "--quiet")
    assert r.returncode == 0, r.stderr
    assert {n: row[0] for n, row in _rows(r.stdout).items()} == {
        "day1/a": "done", "day1/b": "done", "day2/a": "skipped"}
    assert path.read_bytes() == single["day1/a"]
    assert (out / "day1/b.c3d").read_bytes() == single["day2/a"]  # now day2/a's recording
    # Other options: every take again.
    r = _cli("batch", "reprocess", d, "-o", out, "--quiet", "--mode", "stream")
    assert {row[0] for row in _rows(r.stdout).values()} == {"done"}
    # --force, and --hash: a touched input with unchanged content is still finished.
    r = _cli("batch", "reprocess", d, "-o", out, "--quiet", "--force", "--hash")
    assert {row[0] for row in _rows(r.stdout).values()} == {"done"}
    os.utime(d / "day2/a/take.ptmt")
    r = _cli("batch", "reprocess", d, "-o", out, "--quiet", "--hash")
    assert {row[0] for row in _rows(r.stdout).values()} == {"skipped"}


def test_a_bad_take_fails_alone_and_is_redone_once_fixed(archive, single, tmp_path):
    d = _copy(archive, tmp_path)
    (d / "day3/bad").mkdir(parents=True)
    (d / "day3/bad/take.ptmt").write_bytes(b"not a take at all")
    missing = d / "gone"
    out = tmp_path / "out"
    r = _cli("batch", "reprocess", d, missing, "-o", out, "-j", "2", "--quiet")
    assert r.returncode == 1
    assert "Traceback" not in r.stderr + r.stdout
    statuses = {n: row[0] for n, row in _rows(r.stdout).items()}
    assert [statuses[n] for n in TAKES] == ["done"] * 3
    assert sum(s == "failed" for s in statuses.values()) == 2
    errors = [line for line in r.stdout.splitlines() if line.startswith("error: ")]
    assert len(errors) == 2
    assert any(str(d / "day3/bad/take.ptmt") in e for e in errors), errors
    assert any(str(missing) in e for e in errors), errors
    assert "3 done, 0 skipped (finished before), 2 failed" in r.stdout
    for name, data in single.items():
        assert (out / f"{name}.c3d").read_bytes() == data
    # Fixed: the failed take runs again, the finished ones do not.
    shutil.copy(archive / "day1/a/take.ptmt", d / "day3/bad/take.ptmt")
    for f in ("studio.yaml", "body.yaml", "command.json"):
        shutil.copy(archive / "day1/a" / f, d / "day3/bad" / f)
    r = _cli("batch", "reprocess", d, "-o", out, "--quiet")
    assert r.returncode == 0, r.stdout + r.stderr
    rows = _rows(r.stdout)
    assert rows["day3/bad"][0] == "done"
    assert [rows[n][0] for n in TAKES] == ["skipped"] * 3
    assert (out / "day3/bad.c3d").read_bytes() == single["day1/a"]


@pytest.mark.parametrize("args, message", [
    (["{t}/nothing_here"], "{t}/nothing_here: no take (take.ptmt) in this folder or below"),
    (["{t}/*.none"], "{t}/*.none: no take matches this pattern"),
    (["{t}/nothing_here", "-o", "{t}/no/out"],
     "{t}/no/out: the output folder's parent {t}/no does not exist"),
    (["{t}/nothing_here", "--model", "{t}/none.yaml"], "{t}/none.yaml: no such file (--model)"),
])
def test_batch_errors_are_one_line(tmp_path, args, message):
    (tmp_path / "nothing_here").mkdir()
    r = _cli("batch", "reprocess", *[a.format(t=tmp_path) for a in args])
    assert r.returncode == 1
    assert r.stderr.strip() == f"ptmocap batch reprocess: error: {message.format(t=tmp_path)}"


def test_two_takes_writing_one_file_is_an_error(tmp_path):
    for n in ("walk.c3d", "walk.trc"):
        (tmp_path / n).write_bytes(b"")
    takes = find_takes("label", [str(tmp_path)])
    assert takes == [str(tmp_path / "walk.c3d"), str(tmp_path / "walk.trc")]
    with pytest.raises(BatchError, match=re.escape(f"{tmp_path / 'out' / 'walk.c3d'}: both ")):
        plan_jobs("label", takes, {"model": "m.yaml"}, str(tmp_path / "out"), "c3d")
    with pytest.raises(BatchError, match=re.escape(f"{tmp_path / 'walk.labeled.c3d'}: both ")):
        plan_jobs("label", takes, {"model": "m.yaml"}, None, "c3d")
    # Outputs beside the inputs, or in an output folder below them, are not inputs next time.
    (tmp_path / "walk.trc").unlink()
    (tmp_path / "walk.labeled.c3d").write_bytes(b"")
    (tmp_path / "out").mkdir()
    (tmp_path / "out" / "walk.c3d").write_bytes(b"")
    assert find_takes("label", [str(tmp_path)], exclude=tmp_path / "out") == [
        str(tmp_path / "walk.c3d")]


def _mpirun() -> list[str]:
    exe = shutil.which("mpirun")
    if exe is None:
        pytest.skip("mpirun is not installed (Debian openmpi-bin)")
    try:
        import mpi4py  # noqa: F401
    except ImportError:
        pytest.skip("mpi4py is not installed (pip install mpi4py)")
    return [exe, "--oversubscribe", "--allow-run-as-root", "-np", "3"]


def test_mpirun_gives_the_same_outputs(archive, single, tmp_path):
    out = tmp_path / "out"
    r = _cli("batch", "reprocess", archive, "-o", out, "--quiet", launcher=_mpirun())
    assert r.returncode == 0, r.stdout + r.stderr
    assert "to run on 2 MPI ranks" in r.stdout
    assert r.stdout.count("3 takes: 3 done") == 1  # rank 0 alone reports
    for name, data in single.items():
        assert (out / f"{name}.c3d").read_bytes() == data, name
    r = _cli("batch", "reprocess", archive, "-o", out, "--quiet", launcher=_mpirun())
    assert r.returncode == 0 and "3 takes: 0 done, 3 skipped" in r.stdout, r.stdout + r.stderr


def _holders(path: Path) -> list[int]:
    """Processes other than this one with ``path`` open."""
    pids = []
    for fd_dir in Path("/proc").glob("[0-9]*/fd"):
        try:
            if int(fd_dir.parent.name) != os.getpid() and any(
                    os.readlink(fd) == str(path) for fd in fd_dir.iterdir()):
                pids.append(int(fd_dir.parent.name))
        except OSError:  # gone, or not ours to look at
            continue
    return pids


@pytest.mark.skipif(not Path("/proc/self/fd").is_dir(), reason="needs /proc")
def test_a_worker_that_dies_fails_its_take_alone(archive, single, tmp_path):
    # The take's command.json is a FIFO: its worker blocks reading it, and is killed there, as a
    # crash in C++ would end it; the batch must report that take and finish the others.
    d = _copy(archive, tmp_path)
    stuck = d / "day1/stuck"
    shutil.copytree(d / "day1/a", stuck)
    (stuck / "command.json").unlink()
    os.mkfifo(stuck / "command.json")
    out = tmp_path / "out"
    proc = subprocess.Popen([sys.executable, "-m", "ptmocap", "batch", "reprocess", d, "-o", out,
                             "-j", "2", "--quiet"], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True)
    try:
        for _ in range(6000):  # until a worker opens the FIFO (bounded: 10 minutes)
            try:
                fd = os.open(stuck / "command.json", os.O_WRONLY | os.O_NONBLOCK)
                break
            except OSError:
                assert proc.poll() is None, proc.communicate()
                time.sleep(0.1)
        else:
            pytest.fail("no worker opened the FIFO")
        for _ in range(6000):  # the reader's open() returns just after ours
            victims = _holders(stuck / "command.json")
            if victims:
                break
            time.sleep(0.1)
        assert len(victims) == 1
        os.kill(victims[0], signal.SIGKILL)
        os.close(fd)
        stdout, stderr = proc.communicate(timeout=600)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 1, stdout + stderr
    rows = _rows(stdout)
    assert rows["day1/stuck"][0] == "failed"
    assert [rows[n][0] for n in TAKES] == ["done"] * 3
    assert f"error: {stuck}: its worker process died (exit status -9)" in stdout
    for name, data in single.items():
        assert (out / f"{name}.c3d").read_bytes() == data
