"""The realtime studio binary end to end on the simulated studio: the report, the crash-safe
take (kill -9), clean shutdown on SIGINT, exact drop accounting under a stage slowed in lock step,
accuracy on a run that does not depend on the machine's load, a write error that stops the
recording loudly and keeps what was recorded, injected driver faults, configuration errors before
anything is touched, takes never overwritten, export and reprocess.

No assertion here depends on how busy the machine is: paced runs with the Modbus heads (whose
poses come from host-stamped samples) are held to what is exact (frame accounting, records,
files, messages); accuracy is checked on unpaced runs in lock step (simulated time, the encoders
latched with the frames, the heads commanded before each next frame is rendered)."""

from __future__ import annotations

import json
import re
import resource
import shutil
import signal
import subprocess
import sys
import time

import numpy as np
import pytest
from conftest import REPO, studio_binary
from ptmocap import read_take
from ptmocap.studio_take import read_studio_take, studio_take_to_take


def _run(*args: str, timeout: float = 180) -> subprocess.CompletedProcess:
    return subprocess.run([studio_binary(), "--quiet", *args], capture_output=True, text=True,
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
    # The default studio (paced, heads behind real Modbus servers): what is exact whatever the
    # load. Its accuracy depends on the machine (host-stamped encoder samples; docs/studio.md);
    # the load-independent accuracy checks are on exact_run.
    r, d = short_run
    assert r.returncode == 0, r.stderr + r.stdout
    out = r.stdout
    assert "== ptmocap studio report ==" in out
    processed = _figure(r"(\d+) processed", out)
    assert processed == 3 * 262
    assert _figure(r"frames: (\d+) captured", out) == processed
    assert _figure(r"(\d+) dropped at the input", out) == 0  # --every-frame
    assert _figure(r"(\d+) recorded", out) == processed
    assert "accuracy against the simulator's ground truth (786 frames)" in out
    seen_all = _figure(r"seen by >=2 cameras: ([\d.]+)%", out)
    seen_in_use = _figure(r"by >=2 in use: ([\d.]+)%", out)
    assert 0 < seen_in_use <= seen_all
    assert re.search(r"heads at the end:( cam\d:\S+){6}\n", out), out
    # The default heads latch their encoders at each exposure (the default register map has a
    # position latch with an edge counter), and the report says so.
    assert re.search(r"position latch at the exposure:( cam\d){6}; (\d+) camera-frames latched",
                     out), out
    assert _figure(r"(\d+) camera-frames latched", out) > 0
    # The wait for the latch read (or encoder samples) is its own stage, not part of reconstruction.
    angles = _figure(r"head angles \(latch / encoder wait\)\s+([\d.]+) us", out)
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
    # The raw inputs are in the take: every camera's record, with the Modbus encoder samples
    # received since the previous frame (the poller samples at 500 Hz, the frames come at 262).
    assert all(len(f.cameras) == 6 for f in st.frames)
    assert sum(len(c.encoder) for f in st.frames for c in f.cameras) > 0


@pytest.fixture(scope="module")
def exact_run(tmp_path_factory):
    """3 s unpaced, every frame, in lock step with the source: simulated time and the encoders
    latched with the frames, the heads commanded before the next frame is rendered, so the run's
    figures do not depend on the machine's load."""
    d = tmp_path_factory.mktemp("studio") / "exact"
    r = _run("--seconds", "3", "--unpaced", "--every-frame", "--lockstep-frames", "1",
             "--take-dir", str(d), "--report-json", str(d.parent / "exact.json"))
    return r, d


def test_accuracy_on_a_load_independent_run(exact_run):
    r, d = exact_run
    assert r.returncode == 0, r.stderr + r.stdout
    out = r.stdout
    assert _figure(r"(\d+) processed", out) == 786
    assert _figure(r"(\d+) dropped at the input", out) == 0
    assert _figure(r"(\d+) with unknown pose", out) == 0  # the encoders come with the frames
    # Nearly every marker seen by >= 2 cameras in use is reconstructed, at millimetre-class error,
    # with few ghosts; labels right on the findable markers (parts with >= 3 reconstructed).
    assert _figure(r"([\d.]+)% of those seen by >=2 cameras in use", out) >= 99.0, out
    # (This run, 2026-12-17: 99.57 %, 1.69 mm, 0.81 % ghosts, 91.8 % and 0.49 % wrong, 99.22 %.)
    assert _figure(r"3D RMS error: ([\d.]+) mm", out) < 2.0, out
    assert _figure(r"ghost points: ([\d.]+)%", out) < 1.5, out
    assert _figure(r"labeling: ([\d.]+)% of matched points correctly labeled", out) >= 88.0, out
    assert _figure(r"([\d.]+)% of labeled points wrong", out) <= 1.0, out
    assert _figure(r"parts with >= 3 reconstructed: ([\d.]+)% correctly labeled", out) >= 98.5, out
    # Estimated markers mostly stand in for the source take's own gaps, where the simulator has no
    # truth either: the report says how few its RMS error is over.
    est = re.search(r"estimated missing markers: (\d+)(?:; (\d+) of them present in the simulated "
                    r"scene|, none present)", out)
    assert est, out  # the walking take's own gaps are estimated in every run
    assert int(est.group(1)) > 0 and (est.group(2) is None or int(est.group(2)) <= int(est.group(1)))
    figures = json.loads((d.parent / "exact.json").read_text())
    assert figures["processed"] == 786 and not figures["recording_failed"]
    assert [h["pose_unknown"] for h in figures["heads"]] == [0] * 6
    assert [h["waits"] for h in figures["heads"]] == [0] * 6  # nothing to wait for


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
    p = subprocess.Popen([studio_binary(), "--quiet", "--seconds", "0", "--every-frame", "--flush-every",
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
    p = subprocess.Popen([studio_binary(), "--quiet", "--seconds", "0", "--every-frame", "--flush-every",
                          "25", "--take-dir", str(d)], stdout=subprocess.PIPE,
                         stderr=subprocess.PIPE, text=True, cwd=REPO)
    deadline = time.time() + 120  # until it records (set-up takes seconds on a loaded machine)
    while time.time() < deadline and not (
            (d / "take.ptmt").exists() and len(read_studio_take(d).frames) >= 50):
        time.sleep(0.2)
    p.send_signal(signal.SIGINT)
    out, err = p.communicate(timeout=60)
    assert p.returncode == 0, err
    assert "stopping capture" in err
    recorded = int(_figure(r"(\d+) recorded", out))
    assert recorded > 0
    assert len(read_studio_take(d).frames) == recorded  # all of it flushed


def _lockstep_processed(num_frames: int, depth: int, k: int) -> int:
    """Frames a pipeline in lock step processes (pipeline_test.cc's LockstepProcessed): the
    source delivers one frame, then k more per frame processed; a full queue drops."""
    queue: list[int] = []
    delivered = processed = 0

    def deliver():
        nonlocal delivered
        if delivered < num_frames:
            if len(queue) < depth:
                queue.append(delivered)
            delivered += 1

    deliver()
    while queue:
        queue.pop(0)
        for _ in range(k):
            deliver()
        processed += 1
    return processed


def test_slow_stage_drops_at_the_input_and_counts(tmp_path):
    # The processing stage 3 frame periods slow, in lock step with the source: exactly which
    # frames are dropped is determined, whatever the machine's load.
    r = _run("--seconds", "1", "--no-record", "--lockstep-frames", "3", "--queue-depth", "4")
    assert r.returncode == 0, r.stderr
    captured = _figure(r"frames: (\d+) captured", r.stdout)
    processed = _figure(r"(\d+) processed", r.stdout)
    dropped = _figure(r"(\d+) dropped at the input", r.stdout)
    assert captured == 262
    assert processed == _lockstep_processed(262, 4, 3) == 91
    assert dropped == captured - processed


def test_stopped_camera_is_reported_and_the_run_goes_on(tmp_path):
    r = _run("--seconds", "1", "--no-record", "--every-frame", "--fault-stop-camera", "cam3",
             "--fault-stop-after", "50")
    assert r.returncode == 0, r.stderr
    assert "camera cam3 stopped delivering images at frame 50" in r.stderr
    assert _figure(r"(\d+) without image", r.stdout) == 262 - 50
    assert re.search(r"  cam3: left out 0 late, 212 without image", r.stdout), r.stdout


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
    r = _run("--seconds", "1", "--no-record", "--label-option", "max_nodes=1", "--unpaced",
             "--every-frame", "--lockstep-frames", "1")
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
    # pose extrapolated); the studio still runs, reconstructs and labels, and never waits.
    # (Its accuracy under load is the Modbus samples' host stamps': docs/studio.md.)
    js = tmp_path / "r.json"
    r = _run("--seconds", "1", "--no-record", "--every-frame", "--encoder-wait-ms", "0",
             "--report-json", str(js))
    assert r.returncode == 0, r.stderr
    figures = json.loads(js.read_text())
    assert figures["processed"] == 262
    assert [h["waits"] for h in figures["heads"]] == [0] * 6
    assert figures["points"] > 0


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


def test_reprocess_relabels_a_recorded_take(exact_run, tmp_path):
    _, d = exact_run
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


def test_reprocess_uses_the_recorded_label_options(exact_run, tmp_path):
    # The studio records its --label-option values in command.json; reprocess labels with them
    # unless told otherwise (a one-node whole-body search labels nothing: the option arrived).
    _, d = exact_run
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


def _file_size_limit(limit_bytes: int):
    """preexec_fn: a real write failure in the studio (write(2) fails with EFBIG past the limit,
    as it fails with ENOSPC on a full disk), SIGXFSZ ignored so the process is not killed."""
    def apply():
        signal.signal(signal.SIGXFSZ, signal.SIG_IGN)
        _, hard = resource.getrlimit(resource.RLIMIT_FSIZE)
        resource.setrlimit(resource.RLIMIT_FSIZE, (limit_bytes, hard))
    return apply


@pytest.mark.parametrize("policy", ["stop", "continue"])
def test_write_error_is_loud_and_keeps_what_was_recorded(tmp_path, policy):
    d = tmp_path / "full"
    r = subprocess.run([studio_binary(), "--seconds", "3", "--unpaced", "--every-frame", "--no-stream",
                        "--take-dir", str(d), "--on-record-error", policy, "--status-interval",
                        "0.1"], capture_output=True, text=True, timeout=180, cwd=REPO,
                       preexec_fn=_file_size_limit(200_000))
    assert r.returncode == 1, r.stderr + r.stdout  # recording failed: the exit status says so
    m = re.search(r"ptmocap-studio: error: RECORDING STOPPED at frame (\d+): (.*): write failed at "
                  r"frame (\d+) \(File too large\); (\d+) frames recorded \((.*)\)\n", r.stderr)
    assert m, r.stderr
    n = int(m.group(1))
    assert m.group(2) == str(d / "take.ptmt") and int(m.group(3)) == n and int(m.group(4)) == n
    assert m.group(5) == ("stopping the studio" if policy == "stop" else "capture and stream go on")
    assert 0 < n < 786
    # In the report at once and at the end, with what was recorded.
    out = r.stdout
    assert f"error: RECORDING STOPPED at frame {n}: " in out
    assert _figure(r"(\d+) recorded", out) == n
    processed = _figure(r"(\d+) processed", out)
    if policy == "stop":
        assert processed < 786
    else:
        assert processed == 786
        # ... and on every status line from then on (the run went on for seconds after it).
        lines = [x for x in r.stderr.splitlines() if x.startswith("[")]
        first = next(i for i, x in enumerate(lines) if "RECORDING STOPPED" in x)
        assert first < len(lines) - 1
        assert all(f"| RECORDING STOPPED at frame {n}: " in x for x in lines[first:])
    # Every frame recorded before the error reads back; the report is written.
    st = read_studio_take(d)
    assert [f.frame_index for f in st.frames] == list(range(n))
    assert st.truncated_bytes == 0
    assert (d / "report.txt").read_text() == out.split("take: ")[0]


@pytest.mark.parametrize("latch", [True, False])
def test_faulted_drivers_are_shown_and_not_waited_for(tmp_path, latch):
    # Real Modbus servers: cam2's driver drops its connections for 1 s, cam4's servos are turned
    # off by a second client for 1 s. cam2 is not waited for while its link is down; cam4 still
    # answers (pose known) and shows as disabled; neither stops the run.
    js = tmp_path / "r.json"
    r = _run("--seconds", "3", "--no-record", "--every-frame", "--status-interval", "0.1",
             "--fault-driver", "cam2:disconnect:1:1", "--fault-driver", "cam4:disable:1:1",
             "--report-json", str(js), *([] if latch else ["--no-head-latch"]))
    assert r.returncode == 0, r.stderr
    for cam, kind in (("cam2", "disconnect"), ("cam4", "disable")):
        assert re.search(rf"fault injected: {cam} driver {kind} begins at [\d.]+ s", r.stderr)
        assert re.search(rf"fault injected: {cam} driver {kind} ends at [\d.]+ s", r.stderr)
    figures = json.loads(js.read_text())
    assert figures["processed"] == 786
    heads = {h["id"]: h for h in figures["heads"]}
    # Not waited for: with the drivers' position latch (the default map has one) cam2's frames
    # are left out as soon as its latch read fails; without it, the encoder wait skips cam2.
    if latch:
        left_out = re.search(r"per head polled\+left out:.* cam2 \d+\+(\d+)", r.stdout)
        assert left_out and int(left_out.group(1)) > 0, r.stdout
    else:
        assert heads["cam2"]["not_waited_unresponsive"] > 0
    assert heads["cam2"]["pose_unknown"] > 0
    assert re.search(r"  cam4 was:.* disabled", r.stdout), r.stdout
    assert re.search(r"  cam2 was:.* (unknown|reconnecting)", r.stdout), r.stdout


def test_bad_driver_fault_is_a_clear_error(tmp_path):
    d = tmp_path / "never"
    for bad, what in (("cam9:silent:1:1", "no camera 'cam9'"), ("cam1:melt:1:1", "kind must be"),
                      ("cam1:silent:x:1", "must be numbers"), ("cam1:silent:1:0", "DURATION_S"),
                      ("cam1:silent:1", "expected CAM:KIND")):
        r = _run("--fault-driver", bad, "--take-dir", str(d))
        assert r.returncode == 2 and "--fault-driver" in r.stderr and what in r.stderr, r.stderr
        assert not d.exists() and "Traceback" not in r.stderr
    r = _run("--fault-driver", "cam1:silent:1:1", "--unpaced", "--take-dir", str(d))
    assert r.returncode == 2 and "needs the simulated Modbus heads" in r.stderr and not d.exists()
