#!/usr/bin/env python3
"""SARA hinge ratios of every link of every development take: the figures behind the choice of
hinges by name in ``ptmocap.skeleton`` (docs/skeleton.md, "Hinges").

    PYTHONPATH=build/release/python:python .venv/bin/python tools/bench/skeleton_hinges.py

Per take (label_eval.TAKES; those outside the repository skipped when absent): the body model
fitted on the whole take, part poses by rigid fits of the labeled markers, and per link of the
skeleton the ratio of the two smallest singular values of the stacked [R_a, -R_b] (0: a perfect
hinge). Prints one row per link, then the largest knee/elbow ratio and the smallest other one:
they overlap (the ratio depends on how much each joint moves in the take), so no threshold on
it tells a hinge; the skeleton takes knees and elbows by name and SARA for their axis.
"""

from __future__ import annotations

import re
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

HINGE_NAME = re.compile(r"shank|tibia|knee|forearm|elbow|lowerarm|lowleg", re.IGNORECASE)


def main() -> int:
    import label_eval as le
    from ptmocap import _core
    from ptmocap.model_fit import fit_model
    from ptmocap.skeleton import fit_hinges, part_poses

    hinge_max, other_min = 0.0, 1.0
    print(f"{'take':42s} {'child':12s} {'frames':>6s} {'ratio':>6s}  anatomical")
    for name, folder in le.TAKES:
        if not (folder / name).exists():
            continue
        take, seg, pts, _ = le.load(name, folder)
        if not seg.links:
            continue
        try:
            model, _ = fit_model(seg, pts, take.labels)
            plain = _core.build_skeleton(model.to_core())
        except Exception as e:  # a take whose model has no jointed link: nothing to measure
            print(f"{name:42s} skipped: {e}")
            continue
        rot, _, found = part_poses(model, pts, take.labels)
        for child, h in sorted(fit_hinges(model, plain, rot, found).items()):
            hinge = bool(HINGE_NAME.search(child))
            kind = "hinge" if hinge else "other"
            print(f"{name:42s} {child:12s} {h.frames:6d} {h.ratio:6.3f}  {kind}")
            if hinge:
                hinge_max = max(hinge_max, h.ratio)
            else:
                other_min = min(other_min, h.ratio)
    print(f"largest hinge ratio {hinge_max:.3f}, smallest other {other_min:.3f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
