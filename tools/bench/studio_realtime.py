"""Realtime figures of the studio (issue 8): six 512x512 cameras replayed from memory at 262 fps
for 60 s (rendering does not compete), then as fast as possible.

Prints: dropped frames (goal 0), compute latency p50/p99 from the last camera image to the
labeled output (goal p99 <= 0.5 ms, 48 markers: the default take has 30 physical markers, so
--motion can give a denser one), the maximum sustainable rate as a multiple of 262 fps, and the
busy time per pipeline thread (CPU use per stage).

    python tools/bench/studio_realtime.py [--seconds 60] [--replay-frames 262]
"""

from __future__ import annotations

import argparse
import json
import re
import subprocess
import sys
import tempfile
from pathlib import Path


def studio(args: list[str]) -> tuple[dict, str]:
    exe = Path(sys.executable).parent / "ptmocap-studio"
    with tempfile.TemporaryDirectory() as d:
        js = Path(d) / "r.json"
        r = subprocess.run([str(exe), "--quiet", "--no-record", "--source", "replay",
                            "--report-json", str(js), *args], capture_output=True, text=True)
        if r.returncode != 0:
            sys.exit(f"ptmocap-studio failed:\n{r.stderr}")
        return json.loads(js.read_text()), r.stdout


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--seconds", type=float, default=60.0)
    ap.add_argument("--unpaced-seconds", type=float, default=20.0)
    ap.add_argument("--replay-frames", type=int, default=262)
    ap.add_argument("--extra", nargs=argparse.REMAINDER, default=[],
                    help="more ptmocap-studio arguments (e.g. --motion take.c3d --model body.yaml)")
    a = ap.parse_args()
    common = ["--replay-frames", str(a.replay_frames), *a.extra]
    paced, out_p = studio(["--seconds", str(a.seconds), "--every-frame", *common])
    paced_drop, _ = studio(["--seconds", str(a.seconds), *common])
    fast, out_f = studio(["--seconds", str(a.unpaced_seconds), "--unpaced", "--every-frame",
                          *common])
    wall = float(re.search(r"over ([\d.]+) s", out_f).group(1))
    rate = fast["processed"] / wall
    busy = re.search(r"CPU time / run time: (.*)", out_p).group(1)
    print(f"studio realtime benchmark: 6 cameras 512x512, {a.replay_frames} frames in memory, "
          f"replayed at 262 fps")
    print(f"{'figure':<52}{'measured':>14}{'goal':>12}{'ratio':>10}")
    rows = [
        ("dropped frames, paced, default drop policy", paced_drop["dropped_input"], 0, None),
        ("dropped frames, paced, --every-frame", paced["dropped_input"], 0, None),
        ("compute latency p50 (image -> labeled), us", paced["compute_p50_us"], None, None),
        ("compute latency p99 (image -> labeled), us", paced["compute_p99_us"], 500.0,
         paced["compute_p99_us"] / 500.0),
        ("max sustainable rate (unpaced), fps", rate, 262.0, rate / 262.0),
    ]
    for name, v, goal, ratio in rows:
        g = "" if goal is None else f"{goal:g}"
        r = "" if ratio is None else f"{ratio:.2f}x"
        print(f"{name:<52}{v:>14.1f}{g:>12}{r:>10}")
    print(f"CPU time / run time (paced): {busy}")
    print(f"frames processed: paced {paced['processed']}, unpaced {fast['processed']} in "
          f"{wall:.1f} s")


if __name__ == "__main__":
    main()
