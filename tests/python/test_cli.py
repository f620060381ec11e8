"""The command line: discovery of sub-commands and the smoke run on a real take."""

from __future__ import annotations

import subprocess
import sys

from conftest import DATA, REPO


def test_smoke_run_prints_summary():
    r = subprocess.run([sys.executable, "-m", "ptmocap", "smoke", "--take",
                        str(DATA / "opensim-core_walking2.c3d")], capture_output=True, text=True,
                       cwd=REPO, timeout=120)
    assert r.returncode == 0, r.stderr
    assert "1249 frames" in r.stdout and "6 cameras" in r.stdout
    assert "seen by >=2 cameras" in r.stdout


def test_smoke_run_bad_take_is_a_clear_error(tmp_path):
    bad = tmp_path / "broken.c3d"
    bad.write_bytes(b"\0" * 10)
    r = subprocess.run([sys.executable, "-m", "ptmocap", "smoke", "--take", str(bad)],
                       capture_output=True, text=True, cwd=REPO, timeout=120)
    assert r.returncode == 1
    assert "broken.c3d" in r.stderr and "truncated" in r.stderr
    assert "Traceback" not in r.stderr
