"""Encoder read round trip over loopback Modbus TCP (p50, p99) and how many axes one thread can
poll at 262 Hz, from the Google Benchmark executable ``hw_benchmark`` (cpp/ptm/hw/).

Baseline: the frame period at 262 Hz, 3817 us. One axis read is one Modbus request (the
status..driver-clock block); a head is two axes.

Run: .venv/bin/python tools/bench/hw_modbus_bench.py --bench build/<you>/bench/hw_benchmark
"""

from __future__ import annotations

import argparse
import json
import math
import os
import subprocess
import sys

FRAME_US = 1e6 / 262.0


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument(
        "--bench",
        default="build/release/bench/hw_benchmark",
        help="path of the hw_benchmark executable",
    )
    args = ap.parse_args(argv)
    if not os.path.isfile(args.bench):
        print(
            f"hw_modbus_bench: no benchmark executable at {args.bench} (build target hw_benchmark)",
            file=sys.stderr,
        )
        return 2
    out = subprocess.run(
        [args.bench, "--benchmark_format=json"], check=True, capture_output=True, text=True
    ).stdout
    runs = {b["name"].split("/min_time")[0]: b for b in json.loads(out)["benchmarks"]}
    rt = runs["BM_EncoderReadRoundTrip"]
    load = os.getloadavg()[0]
    print(
        f"Modbus TCP on loopback, simulated drivers in-process; load average {load:.1f} on "
        f"{os.cpu_count()} cores; baseline = 262 Hz frame period {FRAME_US:.0f} us"
    )
    print(f"{'measurement':<40} {'p50 us':>9} {'p99 us':>9} {'p50/frame':>10} {'p99/frame':>10}")
    print(
        f"{'encoder read round trip (1 axis)':<40} {rt['p50_us']:9.1f} {rt['p99_us']:9.1f} "
        f"{rt['p50_us'] / FRAME_US:10.4f} {rt['p99_us'] / FRAME_US:10.4f}"
    )
    sweeps = sorted(
        (int(n.split("/")[1]), b) for n, b in runs.items() if n.startswith("BM_PollSweep/")
    )
    for n, b in sweeps:
        print(
            f"{f'sweep of {n} axes, one thread':<40} {b['p50_us']:9.1f} {b['p99_us']:9.1f} "
            f"{b['p50_us'] / FRAME_US:10.4f} {b['p99_us'] / FRAME_US:10.4f}"
        )
    print(
        f"axes one thread can poll at 262 Hz: {math.floor(FRAME_US / rt['p50_us'])} at the "
        f"median round trip, {math.floor(FRAME_US / rt['p99_us'])} at the p99"
    )
    fits = [
        int(n.split("/")[1])
        for n, b in runs.items()
        if n.startswith("BM_PollSweep/") and b["p99_us"] <= FRAME_US
    ]
    print(f"measured sweeps whose p99 fits one frame: {sorted(fits) or 'none'} axes")
    return 0


if __name__ == "__main__":
    sys.exit(main())
