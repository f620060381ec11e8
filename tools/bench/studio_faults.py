"""What one faulted motor driver costs the studio (issue 21): the default simulated studio for
--seconds, one run clean, then one per fault kind with camera --camera's driver faulted from 5 s
for 10 s (`--fault-driver CAM:KIND:5:10`, real libmodbus servers), then clean again.

Prints per run: fps and compute p50 / p99 (medians of the status lines over the fault's window),
input drops, the faulted head's waits (missed deadlines), frames not waited for and camera-frames
of unknown pose, and the other cameras' camera-frames of unknown pose. Exits 1 when a goal is
missed: every faulted run keeps >= --min-fps, 0 input drops and 0 camera-frames of unknown pose
on the other cameras. (Compute p99 is printed beside the clean runs': on a shared VM two clean
runs differ by more than the 10 % the issue names, so it is not a pass/fail figure here.) Run it
on an otherwise idle machine: a loaded one misses the fps goal clean too (the renderer and six
real Modbus servers share the cores), which the clean rows show.

    python tools/bench/studio_faults.py [--seconds 20] [--camera cam2] [--exe ptmocap-studio]
"""

from __future__ import annotations

import argparse
import json
import re
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

KINDS = ["silent", "disconnect", "reset", "disable", "alarm", "exception"]
STATUS = re.compile(r"\[\s*([\d.]+) s\]\s+([\d.]+) fps .*?compute p50 (\d+) us p99 (\d+) us")


def run(exe: str, seconds: float, fault: str | None, out: Path) -> dict:
    args = [exe, "--seconds", str(seconds), "--no-record", "--no-stream", "--status-interval", "1",
            "--report-json", str(out)]
    if fault:
        args += ["--fault-driver", fault]
    r = subprocess.run(args, capture_output=True, text=True, timeout=seconds * 10 + 120)
    if r.returncode != 0:
        sys.exit(f"studio_faults: {' '.join(args)} exited {r.returncode}:\n{r.stderr[-2000:]}")
    rows = [(float(f), int(a), int(b)) for t, f, a, b in STATUS.findall(r.stderr)
            if 6 <= float(t) <= 15]
    rep = json.loads(out.read_text())
    med = (lambda i: statistics.median(w[i] for w in rows)) if rows else (lambda i: float("nan"))
    rep.update(fps=med(0), p50=med(1), p99=med(2))
    return rep


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--seconds", type=float, default=20.0)
    ap.add_argument("--camera", default="cam2")
    ap.add_argument("--exe", default=str(Path(sys.executable).parent / "ptmocap-studio"))
    ap.add_argument("--min-fps", type=float, default=0.97 * 262)
    a = ap.parse_args()
    failed = []
    print("| run | fps | drops | compute p50 / p99 us | faulted waits (missed) | not waited "
          "| faulted pose unknown | others pose unknown |")
    print("|---|--:|--:|--:|--:|--:|--:|--:|")
    with tempfile.TemporaryDirectory() as tmp:
        for kind in ["clean", *KINDS, "clean"]:
            fault = None if kind == "clean" else f"{a.camera}:{kind}:5:10"
            r = run(a.exe, a.seconds, fault, Path(tmp) / "r.json")
            heads = r["heads"]
            c = next(i for i, h in enumerate(heads) if h["id"] == a.camera)
            h = heads[c]
            others = sum(x["pose_unknown"] for i, x in enumerate(heads) if i != c)
            print(f"| {kind} | {r['fps']:.1f} | {r['dropped_input']} | {r['p50']:.0f} / "
                  f"{r['p99']:.0f} | {h['waits']} ({h['wait_timeouts']}) | "
                  f"{h['not_waited_unresponsive'] + h['not_waited_missed']} | "
                  f"{h['pose_unknown']} | {others} |", flush=True)
            if kind != "clean" and (r["fps"] < a.min_fps or r["dropped_input"] or others):
                failed.append(kind)
    if failed:
        print(f"studio_faults: goal missed for {', '.join(failed)} (>= {a.min_fps:.0f} fps, "
              "0 drops, 0 other cameras of unknown pose)")
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
