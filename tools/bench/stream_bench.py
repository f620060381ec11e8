#!/usr/bin/env python3
"""Stream server (issue 9): latency to a client, frames/s one client sustains, publisher cost per
connected client. Prints tables.

1. C++ (build/<dir>/bench/stream_benchmark, Google Benchmark): time inside Publish() on the
   realtime thread with 0 / 1 / 4 / 16 streaming TCP clients (baseline: 0 clients), frames/s one
   raw TCP client receives when the publisher floods, publish -> client latency at 262 fps.
2. The real client: qtm-rt (asyncio, Python) on loopback: publish -> on_packet latency p50/p99
   at the studio's 262 fps (the timestamp carries the publish time), and the highest publish
   rate at which qtm-rt still receives every frame.

  PYTHONPATH=build/stream/python:python .venv/bin/python tools/bench/stream_bench.py \
      [--bench build/stream/bench/stream_benchmark]
"""

from __future__ import annotations

import argparse
import asyncio
import json
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

STUDIO_FPS = 262.0


def cpp_tables(bench: Path) -> None:
    if not bench.exists():
        print(f"(C++ benchmark {bench} not built: cmake --build <dir> --target stream_benchmark)")
        return
    out = subprocess.run(
        [str(bench), "--benchmark_format=json"], check=True, capture_output=True, text=True
    ).stdout
    rows = json.loads(out)["benchmarks"]
    cost = [r for r in rows if r["name"].startswith("BM_PublishCostPerClient")]
    base = next(r for r in cost if int(r["clients"]) == 0)
    print("Publisher cost: time inside Publish() (39 markers, 8 bodies), paced at 2 kHz")
    print(
        f"{'clients':>8} {'p50 us':>8} {'p99 us':>8} {'p50 vs 0 clients':>17} {'frames/client':>14} {'dropped':>8}"  # noqa: E501
    )
    for r in cost:
        print(
            f"{int(r['clients']):>8} {r['p50_ns'] / 1e3:>8.2f} {r['p99_ns'] / 1e3:>8.2f} "
            f"{r['p50_ns'] / base['p50_ns']:>16.2f}x {r['received_per_client']:>14.0f} {r['dropped']:>8.0f}"  # noqa: E501
        )
    print("\nOne raw TCP client, publisher paced at a rate for 0.5 s (3D + 6D)")
    print(f"{'asked fps':>10} {'achieved':>9} {'sent':>7} {'received':>9} {'dropped':>8}")
    best = 0.0
    for r in (r for r in rows if r["name"].startswith("BM_OneClientAtRate")):
        print(
            f"{r['rate_fps']:>10.0f} {r['achieved_fps']:>9.0f} {r['sent']:>7.0f} "
            f"{r['received']:>9.0f} {r['dropped']:>8.0f}"
        )
        if r["dropped"] == 0 and r["received"] == r["sent"]:
            best = max(best, r["achieved_fps"])
    print(f"sustained without loss: {best:.0f} fps = {best / STUDIO_FPS:.0f}x the studio's 262 fps")
    lat = next(r for r in rows if r["name"].startswith("BM_LatencyLoopback"))
    print(
        f"Publish -> raw TCP client on loopback at 262 fps: p50 {lat['p50_us']:.0f} us, "
        f"p99 {lat['p99_us']:.0f} us ({lat['p99_us'] / (1e6 / STUDIO_FPS):.2f} of a frame period)"
    )


def qtm_rt_tables() -> None:
    import qtm_rt
    from ptmocap.stream import make_server

    labels = [f"M{i}" for i in range(39)]
    server = make_server(command_port=0, discovery_port=-1)
    server.set_parameters(frequency_hz=STUDIO_FPS, labels=labels)
    pts = np.random.default_rng(0).normal(0, 500, (39, 3))

    async def run_at(rate_hz: float, seconds: float):
        conn = await qtm_rt.connect("127.0.0.1", port=server.command_port)
        lat, numbers = [], []

        def on_packet(p):
            lat.append(time.monotonic_ns() // 1000 - p.timestamp)
            numbers.append(p.framenumber)

        # stream_frames resolves on the first data packet: start it, then publish.
        task = asyncio.ensure_future(conn.stream_frames(components=["3d"], on_packet=on_packet))
        await asyncio.sleep(0.05)
        n = int(rate_hz * seconds)
        t0 = time.perf_counter()
        for i in range(n):
            server.publish(i, time.monotonic_ns() // 1000, pts)
            delay = t0 + (i + 1) / rate_hz - time.perf_counter()
            await asyncio.sleep(max(0.0, delay))
        await task
        await asyncio.sleep(0.3)
        await conn.stream_frames_stop()
        conn.disconnect()
        return np.array(lat, dtype=float), n, len(set(numbers))

    lat, n, got = asyncio.run(run_at(STUDIO_FPS, 3.0))
    print("\nqtm-rt (official Python client, asyncio) on loopback, 3D of 39 markers")
    print(
        f"  latency publish -> on_packet at {STUDIO_FPS:.0f} fps: p50 {np.percentile(lat, 50):.0f} us, "  # noqa: E501
        f"p99 {np.percentile(lat, 99):.0f} us; received {got}/{n} frames"
    )
    print(f"  {'publish fps':>12} {'received':>9} {'sent':>6} {'complete':>9}")
    best = 0.0
    for rate in (262, 1000, 2000, 4000, 8000):
        _, n, got = asyncio.run(run_at(rate, 1.0))
        print(f"  {rate:>12} {got:>9} {n:>6} {'yes' if got == n else 'no':>9}")
        if got == n:
            best = rate
    print(
        f"  qtm-rt sustains >= {best:.0f} fps without loss ({best / STUDIO_FPS:.1f}x the studio's rate)"  # noqa: E501
    )
    print(f"  server stats: {server.stats()}")
    server.stop()


def main() -> int:
    ap = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    ap.add_argument("--bench", default="build/stream/bench/stream_benchmark", type=Path)
    ap.add_argument("--skip-cpp", action="store_true")
    args = ap.parse_args()
    if not args.skip_cpp:
        cpp_tables(args.bench)
    qtm_rt_tables()
    return 0


if __name__ == "__main__":
    sys.exit(main())
