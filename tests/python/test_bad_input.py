"""Bad input on the Python side: every studio command-line value checked before anything
starts, take files that survive a flipped byte, empty takes and missing output folders as clear
errors. Each test shows the exact message and that nothing already recorded is lost."""

from __future__ import annotations

import os
import shutil
import socket
import struct
import subprocess
import sys
import zlib
from pathlib import Path

import numpy as np
import pytest
from conftest import DATA, REPO

from ptmocap import cli
from ptmocap.cli import EXIT_ERROR
from ptmocap.errors import ConfigError
from ptmocap.io import Take, read_take, write_take
from ptmocap.studio_take import read_studio_take

STUDIO_ENV = {**os.environ, "PYTHONPATH": os.pathsep.join(
    [str(REPO / "python")] + [p for p in os.environ.get("PYTHONPATH", "").split(os.pathsep) if p])}


def _binary() -> str:
    exe = Path(sys.executable).parent / "ptmocap-studio"
    if exe.exists():
        return str(exe)
    found = shutil.which("ptmocap-studio")
    assert found, "ptmocap-studio is not installed next to the interpreter (tools/setup.sh)"
    return found


def _studio(*args: str, timeout: float = 120) -> subprocess.CompletedProcess:
    return subprocess.run([_binary(), "--quiet", *args], capture_output=True, text=True,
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
