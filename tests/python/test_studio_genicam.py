"""ptmocap-studio on GenICam cameras: two of Aravis' in-process fake cameras (Fake_1) through
--source genicam / cameras[i].source, frames through extraction and the pipeline's counters.
The fake test pattern is not marker-like and no motor driver answers, so this checks the path
and the accounting, not points; the GenICam source itself (timestamps, lost frames, unplug and
replug) is tested in C++ (cpp/ptm/camera, cpp/ptm/studio/genicam_source_test.cc); here the
studio binary goes through an unplug and replug of Aravis' GigE Vision fake camera."""

from __future__ import annotations

import fcntl
import json
import math
import re
import shutil
import signal
import subprocess
import threading
import time

import pytest
from conftest import REPO, studio_binary

CONFIG = REPO / "python/ptmocap/data/studio_genicam.yaml"


def _run(*args: str, timeout: float = 120) -> subprocess.CompletedProcess:
    return subprocess.run([studio_binary(), "--quiet", "--no-stream", "--no-record", *args],
                          capture_output=True, text=True, timeout=timeout, cwd=REPO)


def test_two_fake_genicam_cameras_run_through_the_pipeline(tmp_path):
    report = tmp_path / "report.json"
    r = _run("--config", str(CONFIG), "--seconds", "2", "--report-json", str(report))
    assert r.returncode == 0, r.stderr
    assert "live GenICam cameras (Fake_1, Fake_1)" in r.stderr
    # The report's source line carries each camera's counters.
    assert re.search(r"source: live GenICam cameras \(Fake_1, Fake_1\) \[Fake_1: \d+ frames, "
                     r"\d+ lost, \d+ incomplete, 0 reconnects; Fake_1: ", r.stdout), r.stdout
    rep = json.loads(report.read_text())
    assert rep["processed"] > 0
    assert rep["recorded"] == 0  # --no-record
    assert "Traceback" not in r.stderr


def test_fixed_genicam_cameras_are_posed_for_reconstruction(tmp_path):
    """The two cameras have no pan-tilt head (driver protocol none): every camera-frame that
    came on time is used at the camera's home pose; with drivers that do not answer instead,
    the same frames have no pose and are left out."""
    from ptmocap.studio_take import CAMERA_LATE, CAMERA_USED, read_studio_take

    r = subprocess.run([studio_binary(), "--quiet", "--no-stream", "--config", str(CONFIG),
                        "--seconds", "1", "--take-dir", str(tmp_path / "take")],
                       capture_output=True, text=True, timeout=120, cwd=REPO)
    assert r.returncode == 0, r.stderr
    take = read_studio_take(tmp_path / "take" / "take.ptmt")
    states = [c.state for f in take.frames for c in f.cameras]
    assert len(states) == 2 * len(take.frames) > 0
    assert states.count(CAMERA_USED) >= len(states) - states.count(CAMERA_LATE) > 0
    home_tilt = math.radians(31.218403)
    assert all(abs(c.pan_rad) < 1e-12 and abs(c.tilt_rad - home_tilt) < 1e-9
               for f in take.frames for c in f.cameras if c.state == CAMERA_USED)
    moving = tmp_path / "moving.yaml"  # drivers on ports where nothing answers
    moving.write_text(CONFIG.read_text().replace("protocol: none", "protocol: tcp"))
    report = tmp_path / "moving.json"
    r = _run("--config", str(moving), "--seconds", "1", "--report-json", str(report))
    assert r.returncode == 0, r.stderr
    rep = json.loads(report.read_text())
    assert rep["processed"] > 0
    assert all(h["pose_unknown"] > 0 for h in rep["heads"]), rep["heads"]


def test_a_fixed_camera_beside_one_on_a_driven_head(tmp_path):
    """cam0 fixed (protocol none), cam1 on a pan-tilt head whose driver is a simulated Modbus
    server: both cameras' frames are used, cam0 at its home pose, cam1 at its encoders'."""
    from ptmocap import hw
    from ptmocap.config import load_studio_config
    from ptmocap.studio_take import CAMERA_USED, read_studio_take

    with hw.SimDrivers(load_studio_config(CONFIG)) as drivers:
        cfg = tmp_path / "mixed.yaml"
        head, tail = CONFIG.read_text().rsplit("protocol: none, host: 127.0.0.1, port: 5021", 1)
        cfg.write_text(head + f"protocol: sim, host: 127.0.0.1, port: {drivers.port('cam1')}"
                       + tail)
        report = tmp_path / "mixed.json"
        r = subprocess.run([studio_binary(), "--quiet", "--no-stream", "--config", str(cfg),
                            "--seconds", "2", "--take-dir", str(tmp_path / "take"),
                            "--report-json", str(report)],
                           capture_output=True, text=True, timeout=120, cwd=REPO)
    assert r.returncode == 0, r.stderr
    heads = {h["id"]: h for h in json.loads(report.read_text())["heads"]}
    assert heads["cam0"]["pose_unknown"] == 0 and heads["cam0"]["waits"] == 0
    take = read_studio_take(tmp_path / "take" / "take.ptmt")
    used = {c: [f.cameras[c] for f in take.frames if f.cameras[c].state == CAMERA_USED]
            for c in (0, 1)}
    n = len(take.frames)
    # cam0 needs nothing but its image; cam1 also its driver's samples (how many frames they
    # cover depends on the machine's load: only that they come is checked).
    assert len(used[0]) == n - heads["cam0"]["late"] - heads["cam0"]["no_image"] > 0, heads
    assert used[1] and sum(len(c.encoder) for c in used[1]) > 0, heads
    assert all(len(c.encoder) == 1 for c in used[0])  # its pose, stamped at each exposure
    home_tilt = math.radians(31.218403)
    assert all(abs(c.tilt_rad - home_tilt) < 1e-9 for c in used[0])


def test_genicam_block_is_the_cpp_options_struct(tmp_path):
    """cameras[i].genicam is ptm::camera::GenicamOptions itself: loaded from the file, every
    field written back, a bad key named by its path; a simulated camera has no id and loads."""
    from ptmocap import _core
    from ptmocap.config import load_studio_config, save_studio_config
    from ptmocap.errors import ConfigError

    cfg = load_studio_config(CONFIG)
    g = cfg.cameras[1].genicam
    assert isinstance(g, _core.GenicamOptions)
    assert (g.id, g.frame_timeout_ms, g.num_buffers) == ("Fake_1", 1000, 8)
    assert load_studio_config().cameras[0].genicam.id == ""  # simulated: no GenICam id
    save_studio_config(cfg, tmp_path / "again.yaml")
    assert load_studio_config(tmp_path / "again.yaml").cameras[1].genicam == g
    bad = tmp_path / "bad.yaml"
    bad.write_text(CONFIG.read_text().replace("frame_timeout_ms: 1000", "frame_timeout_ms: 5", 1))
    with pytest.raises(ConfigError, match=r"cameras\[0\]\.genicam.*frame_timeout_ms must be >= 10"):
        load_studio_config(bad)
    bad.write_text(CONFIG.read_text().replace("ptp: false", "ptp: false, exposure: 3", 1))
    with pytest.raises(ConfigError, match=r"cameras\[0\]\.genicam\.exposure"):
        load_studio_config(bad)


def test_genicam_config_errors_name_the_key(tmp_path):
    text = CONFIG.read_text()
    bad = tmp_path / "no_id.yaml"
    bad.write_text(text.replace("{id: Fake_1", "{id: ''", 1))
    r = _run("--config", str(bad), "--seconds", "1")
    assert r.returncode == 2 and "cameras[0].genicam.id" in r.stderr, r.stderr
    bad.write_text(text.replace("\n  source: genicam", "\n  source: sim", 1))
    r = _run("--config", str(bad), "--seconds", "1")
    assert r.returncode == 2 and "the cameras mix sources" in r.stderr, r.stderr
    r = _run("--config", str(bad), "--seconds", "1", "--source", "sim")
    assert r.returncode == 2 and "cameras[0].driver.protocol: none (a fixed camera) is for live" \
        in r.stderr, r.stderr
    bad.write_text(text.replace("exposure_us: 0.0", "exposure_us: 5000000000.0", 1))
    r = _run("--config", str(bad), "--seconds", "1")
    assert r.returncode == 1, r.stderr
    assert "camera Fake_1: exposure_us 5e+09 outside" in r.stderr
    assert "Traceback" not in r.stderr


def _wait(pred, timeout_s: float) -> bool:
    end = time.time() + timeout_s
    while time.time() < end:
        if pred():
            return True
        time.sleep(0.1)
    return pred()


def test_unplugged_gige_camera_comes_back_while_the_other_goes_on(tmp_path):
    fake_gv = shutil.which("arv-fake-gv-camera-0.8")
    arv_tool = shutil.which("arv-tool-0.8")
    assert fake_gv and arv_tool, "install Debian aravis-tools and aravis-tools-cli (tools/setup.sh)"
    cfg = tmp_path / "gige.yaml"
    text = CONFIG.read_text().replace("frame_timeout_ms: 1000", "frame_timeout_ms: 500")
    head, tail = text.rsplit("{id: Fake_1", 1)  # the second camera becomes the GigE one
    cfg.write_text(head + "{id: Aravis-Fake-GV01" + tail)
    # GVCP's port is fixed: take turns with the C++ tests (cpp/ptm/camera/camera_testing.h).
    with open("/tmp/ptm-arv-fake-gv.lock", "a+") as lock, open(tmp_path / "out.txt", "w") as report:
        fcntl.flock(lock, fcntl.LOCK_EX)
        start = [fake_gv, "-i", "127.0.0.1"]
        gv = subprocess.Popen(start, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        studio = None
        try:
            assert _wait(lambda: "Aravis-Fake-GV01" in subprocess.run(
                [arv_tool], capture_output=True, text=True, timeout=30).stdout, 30)
            studio = subprocess.Popen(
                [studio_binary(), "--no-stream", "--no-record", "--seconds", "0",
                 "--status-interval", "0.5", "--config", str(cfg)],
                stdout=report, stderr=subprocess.PIPE, text=True, cwd=REPO)
            lines: list[str] = []
            reader = threading.Thread(target=lambda: lines.extend(studio.stderr), daemon=True)
            reader.start()

            def frames() -> int:
                counts = [int(m.group(1)) for x in list(lines)
                          if (m := re.search(r"\| frames (\d+) ", x))]
                return counts[-1] if counts else 0

            def said(part: str) -> bool:
                return any(part in x for x in list(lines))

            assert _wait(lambda: frames() > 100, 120), "".join(lines)
            gv.kill()
            gv.wait()
            assert _wait(lambda: said("continuing with the others"), 60), "".join(lines)
            at_loss = frames()
            assert _wait(lambda: frames() > at_loss + 100, 60), "the other camera stopped"
            gv = subprocess.Popen(start, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
            assert _wait(lambda: said("camera Aravis-Fake-GV01 reconnected"), 90), "".join(lines)
            studio.send_signal(signal.SIGINT)
            studio.wait(timeout=60)
            reader.join(timeout=10)
            assert studio.returncode == 0, "".join(lines)
            assert "live GenICam cameras (Fake_1, Aravis-Fake-GV01)" in "".join(lines)
            report.flush()
            out = (tmp_path / "out.txt").read_text()
            assert re.search(r"Aravis-Fake-GV01: \d+ frames, \d+ lost, \d+ incomplete, "
                             r"[1-9]\d* reconnects\]", out), out
            assert "Traceback" not in "".join(lines)
        finally:
            if studio:
                if studio.poll() is None:
                    studio.kill()
                    studio.wait()
                studio.stderr.close()
            gv.kill()
            gv.wait()
