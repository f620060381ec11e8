#!/usr/bin/env python3
"""Writes docs/images/sim_cam<i>.png (frame 520 of the shipped walk, every camera, lossless
8-bit as rendered) and docs/images/sim_cam_zoom.png (3 x 2 montage of 2x nearest-neighbour
280 x 280 crops around the subject, same pixels, for reading the blobs).

  PYTHONPATH=build/sim/python:python .venv/bin/python tools/bench/sim_docs_images.py [--frame 520]
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np
import ptmocap
from PIL import Image
from ptmocap import sim

ROOT = Path(__file__).resolve().parents[2]


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--frame", type=int, default=520)
    ap.add_argument("--out", default=str(ROOT / "docs" / "images"))
    a = ap.parse_args()
    out = Path(a.out)
    out.mkdir(parents=True, exist_ok=True)
    st = sim.SimulatedStudio(ptmocap.load_studio_config())
    frames = st.frames(a.frame + 1)
    for _ in range(a.frame):
        next(frames)
    frame = next(frames)
    tiles = []
    for c, (cid, img) in enumerate(zip(frame.camera_ids, frame.images)):
        Image.fromarray(img, mode="L").save(out / f"sim_cam{c}.png")
        d = frame.truth.drawn[c]
        centre = (np.nanmean(frame.truth.pixels[c][d], axis=0) if d.any()
                  else np.array([256.0, 256.0]))
        u, v = np.clip(np.round(centre).astype(int), 140, 512 - 140)
        crop = img[v - 140:v + 140, u - 140:u + 140]
        tiles.append(np.kron(crop, np.ones((2, 2), dtype=np.uint8)))
        print(f"{cid}: {int(d.sum())} of {len(d)} markers drawn, "
              f"{int(frame.truth.occluded[c].sum())} occluded, pan/tilt "
              f"{np.degrees(frame.truth.pan_tilt[c]).round(1).tolist()} deg")
    row = [np.concatenate(tiles[i:i + 3], axis=1) for i in (0, 3)]
    sep = np.full((4, row[0].shape[1]), 60, np.uint8)
    Image.fromarray(np.concatenate([row[0], sep, row[1]], axis=0), mode="L").save(
        out / "sim_cam_zoom.png")
    print(f"frame {frame.index} (t = {frame.timestamp_ns / 1e9:.4f} s) -> {out}/sim_cam*.png")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
