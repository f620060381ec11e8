"""The realtime studio binary end to end on the simulated studio: the report, the crash-safe
take (kill -9), clean shutdown on SIGINT, drop accounting under a slowed stage, configuration
errors before anything is touched, takes never overwritten, export and reprocess."""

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

import numpy as np
import pytest
from conftest import REPO

from ptmocap import read_take
from ptmocap.studio_take import read_studio_take, studio_take_to_take


def _binary() -> str:
    exe = Path(sys.executable).parent / "ptmocap-studio"
    if exe.exists():
        return str(exe)
    found = shutil.which("ptmocap-studio")
    assert found, "ptmocap-studio is not installed next to the interpreter (tools/setup.sh)"
    return found


def _run(*args: str, timeout: float = 180) -> subprocess.CompletedProcess:
    return subprocess.run([_binary(), "--quiet", *args], capture_output=True, text=True,
                          timeout=timeout, cwd=REPO)


def _figure(pattern: str, text: str) -> float:
    m = re.search(pattern, text)
    assert m, f"{pattern!r} not in:\n{text}"
    return float(m.group(1))


@pytest.fixture(scope="module")
def short_run(tmp_path_factory):
    d = tmp_path_factory.mktemp("studio") / "take"
    r = _run("--seconds", "3", "--every-frame", "--take-dir", str(d))
    return r, d


def test_default_run_reports_and_records(short_run):
    r, d = short_run
    assert r.returncode == 0, r.stderr + r.stdout
    out = r.stdout
    assert "== ptmocap studio report ==" in out
    processed = _figure(r"(\d+) processed", out)
    assert processed == pytest.approx(3 * 262, abs=1)
    assert _figure(r"(\d+) dropped at the input", out) == 0  # --every-frame
    assert "accuracy against the simulator's ground truth" in out
    # With the packaged calibration, nearly every marker seen by >= 2 cameras in use (image on
    # time, head pose known; a starved machine leaves camera-frames out, counted apart) is
    # reconstructed, at millimetre-class error, with few ghosts.
    assert _figure(r"([\d.]+)% of those seen by >=2 cameras in use", out) >= 99.0
    seen_all = _figure(r"seen by >=2 cameras: ([\d.]+)%", out)
    seen_in_use = _figure(r"by >=2 in use: ([\d.]+)%", out)
    assert 0 < seen_in_use <= seen_all
    # A run the machine stalled in shows camera-frames of unknown head pose; around them the
    # poses are off (the encoder samples' host timestamps are only as good as the Modbus round
    # trip), which makes ghosts, and the ghosts wrong labels (docs/studio.md: 0.8-17 % ghosts and
    # 0.3-5.1 % wrong labels in such 20 s runs), as does a compute p99 over 10 ms (idle: 1.5 ms;
    # under two CPU hogs: 4-6 ms, still clean). Such a run is held to looser bounds.
    compute_p99 = float(re.search(r"compute \(image available->labeled\)\s+[\d.]+ us\s+([\d.]+) us", out).group(1))
    stalled = _figure(r"(\d+) with unknown pose", out) > 0 or compute_p99 > 10000.0
    rms = _figure(r"3D RMS error: ([\d.]+) mm", out)
    ghosts = _figure(r"ghost points: ([\d.]+)%", out)
    matched = _figure(r"labeling: ([\d.]+)% of matched points correctly labeled", out)
    wrong = _figure(r"([\d.]+)% of labeled points wrong", out)
    # Markers of parts with >= 3 of theirs reconstructed (the labeling goal's findable markers);
    # an idle machine gives 99.2 % and 0.36 % wrong in these 3 s (the first second, heads slewing
    # to the subject, is the hardest).
    findable = _figure(r"parts with >= 3 reconstructed: ([\d.]+)% correctly labeled", out)
    if not stalled:
        assert rms < 1.5 and ghosts < 1.5, out
        assert matched >= 88.0 and wrong <= 1.0 and findable >= 98.5, out
    else:
        assert rms < 4.0 and ghosts < 20.0, out
        assert matched >= 70.0 and wrong <= 8.0 and findable >= 90.0, out
    assert _figure(r"(\d+) recorded", out) == processed
    # Estimated markers mostly stand in for the source take's own gaps, where the simulator has no
    # truth either: the report says how few its RMS error is over.
    est = re.search(r"estimated missing markers: (\d+)(?:; (\d+) of them present in the simulated scene|, none present)", out)
    assert est, out  # the walking take's own gaps are estimated in every run
    assert int(est.group(1)) > 0 and (est.group(2) is None or int(est.group(2)) <= int(est.group(1))), est.group(0)
    # The wait for encoder samples is its own stage, not part of reconstruction; stages sum to
    # no more than the compute latency's p50 by much (percentiles do not add exactly).
    angles = _figure(r"head angles \(waits for encoders\)\s+([\d.]+) us", out)
    recon = _figure(r"  reconstruction\s+([\d.]+) us", out)
    compute = _figure(r"compute \(image available->labeled\)\s+([\d.]+) us", out)
    assert angles >= 0 and 0 < recon < compute
    st = read_studio_take(d)
    assert len(st.frames) == processed and st.truncated_bytes == 0
    idx = [f.frame_index for f in st.frames]
    assert idx == list(range(len(idx)))
    assert (d / "report.txt").read_text() == out.split("take: ")[0]
    assert {p.name for p in d.iterdir()} >= {"take.ptmt", "studio.yaml", "body.yaml",
                                             "report.txt", "command.json"}
    # The raw inputs are in the take: centroids and encoder samples of every camera. (Mid-take:
    # in the first second the heads may still be slewing to the subject on a loaded machine.)
    cams = st.frames[len(st.frames) // 2].cameras
    assert len(cams) == 6 and sum(len(c.centroids) for c in cams) > 20
    assert sum(len(c.encoder) for c in cams) > 0


def test_export_c3d_and_trc(short_run, tmp_path):
    _, d = short_run
    st = read_studio_take(d)
    for ext in ("c3d", "trc"):
        out = tmp_path / f"x.{ext}"
        r = subprocess.run([sys.executable, "-m", "ptmocap", "export", str(d), "-o", str(out)],
                           capture_output=True, text=True, timeout=120)
        assert r.returncode == 0, r.stderr
        t = read_take(out)
        assert t.labels == st.marker_names and t.rate == pytest.approx(262.0)
        assert t.num_frames == len(st.frames)
        assert t.visible().any()
    ref = studio_take_to_take(st)
    back = read_take(tmp_path / "x.c3d")
    assert back.equals(ref, tol_mm=1e-3)
    np.testing.assert_array_equal(back.estimated(), ref.estimated())


def test_kill9_keeps_everything_up_to_the_last_flush(tmp_path):
    d = tmp_path / "crash"
    p = subprocess.Popen([_binary(), "--quiet", "--seconds", "0", "--every-frame", "--flush-every",
                          "25", "--take-dir", str(d)], stdout=subprocess.DEVNULL,
                         stderr=subprocess.DEVNULL, cwd=REPO)
    try:
        deadline = time.time() + 120
        n = 0
        while time.time() < deadline:
            time.sleep(0.5)
            if (d / "take.ptmt").exists():
                n = len(read_studio_take(d).frames)
                if n >= 200:
                    break
        assert n >= 200, "the studio did not record 200 frames in time"
    finally:
        p.send_signal(signal.SIGKILL)
        p.wait(timeout=30)
    st = read_studio_take(d)
    assert len(st.frames) >= n  # nothing already flushed was lost
    assert [f.frame_index for f in st.frames] == list(range(len(st.frames)))
    assert not (d / "report.txt").exists()  # it really died


def test_sigint_drains_flushes_and_exits_zero(tmp_path):
    d = tmp_path / "int"
    p = subprocess.Popen([_binary(), "--quiet", "--seconds", "0", "--every-frame", "--take-dir",
                          str(d)], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                         cwd=REPO)
    time.sleep(6)
    p.send_signal(signal.SIGINT)
    out, err = p.communicate(timeout=60)
    assert p.returncode == 0, err
    assert "stopping capture" in err
    recorded = int(_figure(r"(\d+) recorded", out))
    assert recorded > 0
    assert len(read_studio_take(d).frames) == recorded  # all of it flushed


def test_slow_stage_drops_at_the_input_and_counts(tmp_path):
    r = _run("--seconds", "1.5", "--no-record", "--slow-stage-us", "8000")
    assert r.returncode == 0, r.stderr
    captured = _figure(r"frames: (\d+) captured", r.stdout)
    processed = _figure(r"(\d+) processed", r.stdout)
    dropped = _figure(r"(\d+) dropped at the input", r.stdout)
    assert dropped > 0
    assert processed + dropped == captured


def test_stopped_camera_is_reported_and_the_run_goes_on(tmp_path):
    r = _run("--seconds", "1", "--no-record", "--fault-stop-camera", "cam3",
             "--fault-stop-after", "50")
    assert r.returncode == 0, r.stderr
    assert "camera cam3 stopped delivering images at frame 50" in r.stderr
    assert _figure(r"(\d+) without image", r.stdout) > 100


def test_config_error_is_reported_before_anything_is_touched(tmp_path):
    bad = tmp_path / "bad.yaml"
    text = (REPO / "python/ptmocap/data/studio.yaml").read_text()
    bad.write_text(text.replace("alpha: 600.0", "alpha: -600.0", 1))
    d = tmp_path / "never"
    r = _run("--config", str(bad), "--take-dir", str(d))
    assert r.returncode == 2
    assert "cameras[0].intrinsics.alpha" in r.stderr and "must be > 0" in r.stderr
    assert not d.exists()
    assert "Traceback" not in r.stderr
    r = _run("--encoder-wait-ms", "-1", "--take-dir", str(d))
    assert r.returncode == 2 and "--encoder-wait-ms" in r.stderr and not d.exists()
    assert "encoder_wait_ms: 5.0" in text
    bad.write_text(text.replace("encoder_wait_ms: 5.0", "encoder_wait_ms: -2", 1))
    r = _run("--config", str(bad), "--take-dir", str(d))
    assert r.returncode == 2 and "pipeline.encoder_wait_ms" in r.stderr and not d.exists()


def test_label_options_reach_the_labeler(tmp_path):
    # --label-option sets the studio's labeler as ptmocap label --option does: a whole-body
    # search of one node labels nothing; errors name the option before anything is touched.
    r = _run("--seconds", "1", "--no-record", "--label-option", "max_nodes=1")
    assert r.returncode == 0, r.stderr
    assert _figure(r"labeling: ([\d.]+)% of matched points correctly labeled", r.stdout) == 0.0
    assert _figure(r"(\d+) matched points unlabeled", r.stdout) > 1000
    d = tmp_path / "never"
    r = _run("--label-option", "continuty=0", "--take-dir", str(d))
    assert r.returncode == 2 and "'continuty'" in r.stderr and "continuity" in r.stderr and not d.exists()
    r = _run("--label-option", "min_found=2", "--take-dir", str(d))
    assert r.returncode == 2 and "--label-option" in r.stderr and "min_found must be >= 3" in r.stderr
    assert not d.exists() and "Traceback" not in r.stderr


def test_extrapolated_head_angles_run(tmp_path):
    # --encoder-wait-ms 0: no wait for an encoder sample after the exposure (lower latency, the
    # pose extrapolated); the studio still reconstructs and labels (the first second, while
    # the heads slew to the subject, is the hardest for extrapolation).
    r = _run("--seconds", "1", "--no-record", "--encoder-wait-ms", "0")
    assert r.returncode == 0, r.stderr
    out = r.stdout
    reconstructed = _figure(r"([\d.]+)% of those seen by >=2", out)
    matched = _figure(r"labeling: ([\d.]+)% of matched points correctly labeled", out)
    # Idle: 93-98 % reconstructed, no camera-frame of unknown pose. On a starved machine the
    # encoder samples come late and jittered: some poses would be extrapolated too far (left
    # out: unknown pose) and the rest from samples whose host timestamps are off (measured under
    # two CPU hogs: 172 camera-frames of unknown pose, 76.5 % reconstructed). Held to looser
    # bounds then, as test_default_run_reports_and_records is.
    compute_p99 = float(re.search(r"compute \(image available->labeled\)\s+[\d.]+ us\s+([\d.]+) us", out).group(1))
    stalled = _figure(r"(\d+) with unknown pose", out) > 0 or compute_p99 > 10000.0
    if not stalled:
        assert reconstructed >= 90.0 and matched >= 40.0, out
    else:
        assert reconstructed >= 60.0 and matched >= 30.0, out


def test_existing_take_is_not_overwritten_without_force(tmp_path):
    d = tmp_path / "keep"
    d.mkdir()
    (d / "precious.txt").write_text("data")
    r = _run("--seconds", "0.2", "--take-dir", str(d))
    assert r.returncode == 2 and "--force" in r.stderr
    assert (d / "precious.txt").read_text() == "data"
    r = _run("--seconds", "0.2", "--take-dir", str(d), "--force")
    assert r.returncode == 0, r.stderr
    assert not (d / "precious.txt").exists() and (d / "take.ptmt").exists()


def test_reprocess_relabels_a_recorded_take(short_run, tmp_path):
    _, d = short_run
    out = tmp_path / "re.c3d"
    r = subprocess.run([sys.executable, "-m", "ptmocap", "reprocess", str(d), "-o", str(out)],
                       capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    t = read_take(out)
    live = studio_take_to_take(read_studio_take(d))
    assert t.labels == live.labels and t.num_frames == live.num_frames
    # Same cameras, same model: offline labels agree with the live ones on most marker-frames.
    both = t.visible() & live.visible() & ~t.estimated() & ~live.estimated()
    assert both.sum() > 0.3 * live.visible().sum()
    close = np.linalg.norm(t.points[both] - live.points[both], axis=1) < 1.0
    assert close.mean() > 0.95


def test_reprocess_uses_the_recorded_label_options(short_run, tmp_path):
    # The studio records its --label-option values in command.json; reprocess labels with them
    # unless told otherwise (a one-node whole-body search labels nothing: the option arrived).
    _, d = short_run
    assert json.loads((d / "command.json").read_text())["label_options"] == {}
    copy = tmp_path / "take"
    shutil.copytree(d, copy)
    record = json.loads((copy / "command.json").read_text())
    (copy / "command.json").write_text(json.dumps({**record, "label_options": {"max_nodes": 1.0}}))

    def reprocess(*extra):
        return subprocess.run([sys.executable, "-m", "ptmocap", "reprocess", str(copy), "-o",
                               str(tmp_path / "re.c3d"), *extra], capture_output=True, text=True, timeout=300)

    r = reprocess()
    assert r.returncode == 0, r.stderr
    assert " 0 labeled points" in r.stdout and "labeler options: max_nodes=1" in r.stdout, r.stdout
    r = reprocess("--label-option", "max_nodes=1000000")
    assert r.returncode == 0, r.stderr
    assert _figure(r"(\d+) labeled points", r.stdout) > 1000
    (copy / "command.json").write_text(json.dumps({**record, "label_options": {"max_nodez": 1}}))
    r = reprocess()
    assert r.returncode == 1 and "command.json" in r.stderr and "'max_nodez'" in r.stderr, r.stderr


def test_missing_live_camera_is_a_clear_error():
    devices = [f"/dev/video{90 + i}" for i in range(6)]
    r = _run("--source", "v4l2", "--devices", *devices, "--no-record", "--seconds", "1")
    assert r.returncode == 1
    assert "camera device /dev/video90 cannot be opened" in r.stderr
    r = _run("--source", "v4l2", "--no-record")
    assert r.returncode == 2 and "--devices" in r.stderr
