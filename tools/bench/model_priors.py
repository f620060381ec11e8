"""The noise model and pose priors ``ptmocap model fit`` learns, per take (issue 22).

Fits each take as ``label_eval.py`` does (the first 40 % of the frames that see a segment
marker, ``noise_mm`` 0.5, the take's segments file with its ``up``) and prints per part the
range of marker_sigma_mm and marker_seen and up_kappa, per link rel_kappa and joint sigma_mm.

    PYTHONPATH=build/release/python:python .venv/bin/python tools/bench/model_priors.py [--all] [--compact]

``--caps 10,30,100`` instead scores the priors on the held-out 60 % for each cap of the
concentrations (``fit_model(max_kappa=...)``): per take the mean log prior per part-frame and
per link-frame (nats relative to a uniform orientation; higher generalises better) and the share
of part-frames scored below -20 nats (a prior that would veto the right pose). The cap is one
constant for all takes: the one with the highest total held-out log prior.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))


def fit(name: str, folder: Path, max_kappa: float, held_out: bool = False):
    import label_eval as le
    from ptmocap.model_fit import fit_model

    take, seg, pts, _ = le.load(name, folder)
    cols = [take.labels.index(m) for m in seg.markers]
    seen = np.flatnonzero(np.isfinite(pts[:, cols][..., 0]).any(axis=1))
    n_fit = int(round(le.FIT_FRACTION * len(seen)))
    model, _ = fit_model(seg, pts, take.labels, frames=seen[:n_fit], margin_mm=le.MARGIN_MM, noise_mm=le.NOISE_MM,
                         max_kappa=max_kappa)
    if held_out:
        index = {n: i for i, n in enumerate(take.labels)}
        return model, {pn: pts[seen[n_fit:]][:, [index[m] for m in p.markers]] for pn, p in model.parts.items()}
    return model


def held_out_scores(model, test_pts: dict) -> tuple[np.ndarray, np.ndarray]:
    """Log priors of the held-out complete frames: (part-frame values, link-frame values)."""
    from scipy.special import ive

    from ptmocap.model_fit import _part_poses

    rot = {pn: _part_poses(p, test_pts[pn])[0] for pn, p in model.parts.items()}
    part_vals, link_vals = [], []
    for pn, p in model.parts.items():
        r = rot[pn][np.isfinite(rot[pn][:, 0, 0])]
        k = p.up_kappa
        if k > 0 and len(r):
            c = np.einsum("fji,j->fi", r, model.up) @ p.up_local
            part_vals.append(np.log(2 * k) - k - np.log1p(-np.exp(-2 * k)) + k * c)
        elif len(r):
            part_vals.append(np.zeros(len(r)))
    for lk in model.links:
        ra, rb = rot[lk.part_a], rot[lk.part_b]
        ok = np.isfinite(ra[:, 0, 0]) & np.isfinite(rb[:, 0, 0])
        k = lk.rel_kappa
        if not ok.any():
            continue
        if k > 0:
            w, x, y, z = lk.rel_rotation
            from scipy.spatial.transform import Rotation

            m = Rotation.from_quat([x, y, z, w]).as_matrix()
            q = np.einsum("fji,fjk->fik", ra[ok], rb[ok])
            c = np.clip((np.einsum("ij,fij->f", m, q) - 1) / 2, -1, 1)
            link_vals.append(k * c - (np.log(ive(0, k) - ive(1, k)) + k))
        else:
            link_vals.append(np.zeros(int(ok.sum())))
    cat = lambda v: np.concatenate(v) if v else np.zeros(0)  # noqa: E731
    return cat(part_vals), cat(link_vals)


def score_caps(takes, caps) -> None:
    totals = {c: [0.0, 0.0] for c in caps}
    print(f"{'take':34s} " + " ".join(f"{'cap ' + format(c, 'g'):>22s}" for c in caps))
    print(f"{'':34s} " + " ".join(f"{'part  link  veto%':>22s}" for _ in caps))
    for name, folder in takes:
        cells = []
        for c in caps:
            model, test = fit(name, folder, c, held_out=True)
            pv, lv = held_out_scores(model, test)
            totals[c][0] += pv.sum()
            totals[c][1] += lv.sum()
            cells.append(f"{pv.mean():6.2f} {lv.mean() if len(lv) else 0:6.2f} {100 * np.mean(pv < -20):6.2f}")
        print(f"{Path(name).stem[:34]:34s} " + " ".join(f"{x:>22s}" for x in cells))
    print("total held-out log prior (part, link), nats: " +
          ", ".join(f"cap {c:g}: {t[0]:.0f}, {t[1]:.0f}" for c, t in totals.items()))


def main() -> int:
    import label_eval as le
    from ptmocap.label import up_name

    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--all", action="store_true", help="every take of label_eval.py, not only tests/data")
    ap.add_argument("--compact", action="store_true", help="one line per take")
    ap.add_argument("--max-kappa", type=float, default=None,
                    help="cap of the concentrations (default model_fit.MAX_KAPPA; a large one shows them uncapped)")
    ap.add_argument("--caps", help="comma-separated caps of the concentrations to score on held-out frames")
    args = ap.parse_args()
    takes = [(n, f) for n, f in le.TAKES if args.all or f == le.DATA]
    if args.caps:
        score_caps(takes, [float(c) for c in args.caps.split(",")])
        return 0
    from ptmocap.model_fit import MAX_KAPPA

    for name, folder in takes:
        model = fit(name, folder, MAX_KAPPA if args.max_kappa is None else args.max_kappa)
        parts = model.parts.values()
        if args.compact:
            sig = np.concatenate([p.marker_sigma_mm for p in parts])
            seen = np.concatenate([p.marker_seen for p in parts])
            uk = np.array([p.up_kappa for p in parts])
            rk = np.array([lk.rel_kappa for lk in model.links]) if model.links else np.zeros(1)
            print(f"{Path(name).stem[:34]:34s} up {up_name(model.up)!s:3s} sigma {sig.min():4.1f}-{sig.max():5.1f} mm"
                  f"  seen >= {seen.min():.2f}  up_kappa {uk.min():5.1f}-{uk.max():5.1f} (median {np.median(uk):5.1f})"
                  f"  rel_kappa {rk.min():5.1f}-{rk.max():5.1f}")
            continue
        print(f"\n{name} (up {up_name(model.up)})")
        print(f"  {'part':14s} {'sigma mm':>11s} {'seen':>10s} {'up_kappa':>8s}")
        for pn, p in model.parts.items():
            print(f"  {pn:14s} {p.marker_sigma_mm.min():5.2f}-{p.marker_sigma_mm.max():5.2f} "
                  f"{p.marker_seen.min():4.2f}-{p.marker_seen.max():4.2f} {p.up_kappa:8.1f}")
        for lk in model.links:
            js = f", joint sigma {lk.joints[0].sigma_mm:.1f} mm" if lk.joints else ""
            print(f"  link {lk.part_a}-{lk.part_b}: rel_kappa {lk.rel_kappa:.1f}{js}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
