"""Fitting a body model from a labeled take (subject calibration).

Segments file (YAML)::

    parts:            # part name -> the >= 3 markers that move (nearly) together
      pelvis: [LASI, RASI, LPSI, RPSI]
      lshank: [LKNE, LTIB, LANK]
    links:            # adjacent parts; the fit learns which markers and distance bands join them
      - [pelvis, lshank]
    extras:           # optional: markers in no part, labeled through their distances to these parts
      LTHI: [pelvis, lshank]

Method
------
* Local coordinates: robust rigid registration over the frames where the part is complete.
  Start from the complete frame whose inter-marker distances are closest to the medians; align
  every frame to the template (Kabsch), reject frames whose RMS exceeds median + 5 MAD (and
  twice the median, and 1 mm), average the aligned inliers into a new template; three rounds. The part frame is the
  template's centroid and principal axes.
* Tolerance: ``1.25 * max(q99.9 marker deviation from the fitted model, q99.9 inter-marker
  distance deviation) + margin_mm`` over the inlier frames (skin motion and noise), at least
  ``min_tolerance_mm``; per marker (``per_marker_tolerance``), ``1.25 * q99.9`` of its own
  deviation ``+ margin_mm / 2``, so that a pair's distance band is only as wide as its two
  markers need (skin motion differs a lot between markers of one part).
  With ``partial_frames`` (default), the frames where >= 3 but not all of the part's markers
  are seen count too: each is aligned on its visible markers and gated like the complete
  frames, and every pair's band (the sum of its two marker tolerances) is raised to cover that
  pair's own deviation. A marker can move differently while another is hidden (walking2's head
  band slips late in the take, where the head is never complete).
* Links: for every marker pair across the two parts, the distance over the frames where both are
  seen; every marker of either part keeps its narrowest 0.1-99.9 % band (so mirror or rotated
  labelings of a part change some band), at most ``bands_per_link`` in all, each widened by
  ``margin_mm + 3 mm + 10 %`` of the range.
* Joints (``joints=True``): for every link, the point fixed in both part frames that the two
  fitted poses map closest together over the frames where both parts are complete (a ball
  joint's centre; for a hinge, the point of its axis nearest both parts): the linear least
  squares ``min sum |R_a c_a + t_a - R_b c_b - t_b|^2`` over ``(c_a, c_b)`` (the SCoRE method of
  Ehrig et al. 2006), with directions the motion does not determine left at minimum norm,
  frames with a gap over median + 5 MAD rejected, then solved again. Tolerance:
  ``1.25 * q99.9 gap + margin_mm + 2 mm``. The gap of a wrong candidate (a near-symmetric
  cluster turned round, or a congruent cluster of another segment) is typically hundreds of mm.
* Extras: the same, between the extra and the markers of its listed parts (``bands_per_extra``).
* Noise (``noise_mm``, ``--noise-mm``): the take shows its own system's noise; if the system that
  will label is noisier (another lab's cameras, or a benchmark that adds noise), give the extra
  noise per axis, and the part and marker tolerances widen by ``4 * noise_mm`` (the 99.9 % point
  of a 3D Gaussian's norm) in quadrature.
The take may hold other points: only the markers named in the segments file are used.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from typing import Any, Optional, Sequence

import numpy as np

from .errors import ConfigError
from .label import BodyModel, Joint, Link, Part

__all__ = ["Segments", "load_segments", "fit_model", "kabsch_batch"]


@dataclass
class Segments:
    parts: dict[str, list[str]]
    links: list[tuple[str, str]]
    extras: dict[str, list[str]]

    @property
    def markers(self) -> list[str]:
        out: list[str] = []
        for ms in self.parts.values():
            out += [m for m in ms if m not in out]
        out += [m for m in self.extras if m not in out]
        return out


def parse_segments(d: Any, source: Optional[str] = None) -> Segments:
    def err(key: str, msg: str) -> ConfigError:
        return ConfigError(key, msg, source)

    if not isinstance(d, dict) or not isinstance(d.get("parts"), dict) or not d["parts"]:
        raise err("parts", "expected a mapping of part name -> list of >= 3 markers")
    parts: dict[str, list[str]] = {}
    for name, ms in d["parts"].items():
        if not isinstance(ms, list):
            raise err(f"parts.{name}", f"part '{name}': expected a list of marker names")
        ms = [str(m) for m in ms]
        if len(ms) < 3:
            raise err(f"parts.{name}", f"part '{name}' has {len(ms)} marker(s) ({', '.join(ms)}); "
                      "a rigid part needs at least 3")
        if len(set(ms)) != len(ms):
            raise err(f"parts.{name}", f"part '{name}' lists a marker twice")
        parts[str(name)] = ms
    if not isinstance(d.get("links") or [], list):
        raise err("links", "expected a list of [part_a, part_b]")
    if not isinstance(d.get("extras") or {}, dict):
        raise err("extras", "expected a mapping of marker -> list of parts")
    links = []
    for i, lk in enumerate(d.get("links") or []):
        if not (isinstance(lk, list) and len(lk) == 2):
            raise err(f"links[{i}]", f"expected [part_a, part_b], got {lk!r}")
        for p in lk:
            if str(p) not in parts:
                raise err(f"links[{i}]", f"link {lk[0]}-{lk[1]} refers to unknown part '{p}'")
        links.append((str(lk[0]), str(lk[1])))
    extras: dict[str, list[str]] = {}
    for m, ps in (d.get("extras") or {}).items():
        if ps is not None and not isinstance(ps, list):
            raise err(f"extras.{m}", f"extra marker '{m}': expected a list of parts, got {ps!r}")
        ps = [str(p) for p in (ps or [])]
        if not ps:
            raise err(f"extras.{m}", f"extra marker '{m}' needs at least one part")
        for p in ps:
            if p not in parts:
                raise err(f"extras.{m}", f"extra marker '{m}' refers to unknown part '{p}'")
        if any(m in ms for ms in parts.values()):
            raise err(f"extras.{m}", f"extra marker '{m}' is also in a part")
        extras[str(m)] = ps
    return Segments(parts, links, extras)


def load_segments(path: "str | os.PathLike[str]") -> Segments:
    import yaml

    from .errors import FileFormatError

    try:
        with open(path, encoding="utf-8") as f:
            d = yaml.safe_load(f)
    except OSError as e:
        raise FileFormatError(path, f"cannot read segments file: {e.strerror}") from None
    except UnicodeDecodeError as e:
        raise FileFormatError(path, f"not a text (UTF-8) file: byte {e.start}") from None
    except yaml.YAMLError as e:
        from .label import yaml_problem

        raise FileFormatError(path, yaml_problem(e)) from None
    return parse_segments(d, str(path))


def kabsch_batch(template: np.ndarray, frames: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Aligns ``template`` (m, 3) to each of ``frames`` (F, m, 3).

    Returns (rotations (F, 3, 3), translations (F, 3), aligned template (F, m, 3)) with
    ``frames[f] ~ template @ R[f].T + t[f]``.
    """
    ct = template.mean(axis=0)
    cf = frames.mean(axis=1)
    a = template - ct
    b = frames - cf[:, None, :]
    h = np.einsum("fmi,mj->fij", b, a)  # sum (frame)(template)^T
    u, _, vt = np.linalg.svd(h)
    d = np.sign(np.linalg.det(u @ vt))
    u[:, :, 2] *= d[:, None]
    r = u @ vt
    t = cf - np.einsum("fij,j->fi", r, ct)
    aligned = np.einsum("fij,mj->fmi", r, template) + t[:, None, :]
    return r, t, aligned


def _pair_dist(x: np.ndarray) -> np.ndarray:
    m = x.shape[-2]
    iu = np.triu_indices(m, 1)
    return np.linalg.norm(x[..., iu[0], :] - x[..., iu[1], :], axis=-1)


def _fit_part(name: str, pts: np.ndarray, margin_mm: float, min_tol: float,
              partial: bool = True) -> tuple[np.ndarray, float, np.ndarray, int, int]:
    """pts: (F, m, 3) with NaN. Returns (local (m, 3), tolerance, marker tolerances (m,), inlier frames,
    complete frames)."""
    m = pts.shape[1]
    complete = np.all(np.isfinite(pts), axis=(1, 2))
    x = pts[complete]
    if len(x) < 5:
        raise ConfigError(f"parts.{name}", f"part '{name}' is complete in only {len(x)} frame(s) of the take; "
                          "need >= 5 to fit it")
    d = _pair_dist(x)
    med = np.median(d, axis=0)
    ref = int(np.argmin(np.abs(d - med).sum(axis=1)))
    template = x[ref] - x[ref].mean(axis=0)
    inliers = np.ones(len(x), dtype=bool)
    for _ in range(3):
        r, t, aligned = kabsch_batch(template, x)
        rms = np.sqrt(((aligned - x) ** 2).sum(axis=2).mean(axis=1))
        medr = np.median(rms)
        mad = np.median(np.abs(rms - medr)) + 1e-9
        inliers = rms <= max(medr + 5 * 1.4826 * mad, 3.0 * medr, medr + 10.0)
        # Bring the inlier frames into the template frame and average.
        back = np.einsum("fji,fmj->fmi", r[inliers], x[inliers] - t[inliers, None, :])
        template = back.mean(axis=0)
        template -= template.mean(axis=0)
    # Tidy part frame: principal axes (right-handed).
    _, _, vt = np.linalg.svd(template)
    if np.linalg.det(vt) < 0:
        vt[2] *= -1
    local = template @ vt.T
    # Tolerance from the inlier frames (frames rejected above are mislabeled or broken in the take).
    xi = x[inliers]
    _, _, aligned = kabsch_batch(local, xi)
    dev = np.linalg.norm(aligned - xi, axis=2)
    ldist = _pair_dist(local[None])[0]
    ddev = np.abs(_pair_dist(xi) - ldist)
    dev_cols = [list(dev[:, k]) for k in range(m)]
    pair_dev = [list(ddev[:, q]) for q in range(ddev.shape[1])]
    used = int(inliers.sum())
    if partial:
        # Frames where >= 3 but not all markers are seen: the part is searched in those too, and
        # a marker may move differently there (a head band that slipped late in the take, where
        # the head is never complete). Each is aligned on its visible markers and gated like the
        # complete frames.
        gate = max(medr + 5 * 1.4826 * mad, 3.0 * medr, medr + 10.0)
        vis = np.all(np.isfinite(pts), axis=2)
        some = (vis.sum(axis=1) >= 3) & ~complete
        iu = list(zip(*np.triu_indices(m, 1)))
        for mask in np.unique(vis[some], axis=0):
            idx = np.flatnonzero(mask)
            xs = pts[some & np.all(vis == mask, axis=1)][:, idx]
            _, _, al = kabsch_batch(local[idx], xs)
            keep = np.sqrt(((al - xs) ** 2).sum(axis=2).mean(axis=1)) <= gate
            xs, al = xs[keep], al[keep]
            if len(xs) == 0:
                continue
            used += len(xs)
            d = np.linalg.norm(al - xs, axis=2)
            for j, k in enumerate(idx):
                dev_cols[k].extend(d[:, j])
            pos = {k: j for j, k in enumerate(idx)}
            for q, (a, b) in enumerate(iu):
                if mask[a] and mask[b]:
                    pair_dev[q].extend(np.abs(np.linalg.norm(xs[:, pos[a]] - xs[:, pos[b]], axis=1) - ldist[q]))
    q_dev = float(np.quantile(np.concatenate([np.asarray(c) for c in dev_cols]), 0.999))
    q_ddev = float(np.quantile(np.concatenate([np.asarray(c) for c in pair_dev]), 0.999))
    tol = max(1.25 * max(q_dev, q_ddev) + margin_mm, min_tol)
    marker_tol = np.array([max(1.25 * float(np.quantile(np.asarray(c), 0.999)) + 0.5 * margin_mm, 0.5 * min_tol)
                           for c in dev_cols])
    if partial:
        # Every pair's distance band (the sum of its two marker tolerances) covers the pair's own
        # deviation: raise both markers of a pair that falls short, in proportion.
        for q, (a, b) in enumerate(iu):
            need = 1.25 * float(np.quantile(np.asarray(pair_dev[q]), 0.999)) + margin_mm
            have = marker_tol[a] + marker_tol[b]
            if have < need:
                marker_tol[a] *= need / have
                marker_tol[b] *= need / have
    return local, tol, np.minimum(marker_tol, tol), used, int(complete.sum())


def _part_poses(part: Part, pts: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """world_from_part per frame (rotations (F, 3, 3), translations (F, 3)), NaN where the part
    is incomplete."""
    f = pts.shape[0]
    rot = np.full((f, 3, 3), np.nan)
    tr = np.full((f, 3), np.nan)
    ok = np.all(np.isfinite(pts), axis=(1, 2))
    if ok.any():
        r, t, _ = kabsch_batch(np.asarray(part.local_mm), pts[ok])
        rot[ok], tr[ok] = r, t
    return rot, tr


def _fit_joint(pose_a: tuple[np.ndarray, np.ndarray], pose_b: tuple[np.ndarray, np.ndarray],
               margin_mm: float, min_frames: int = 20) -> Optional[Joint]:
    """The joint point of two parts (see the module docstring), or None with too few frames."""
    ra, ta = pose_a
    rb, tb = pose_b
    ok = np.isfinite(ta[:, 0]) & np.isfinite(tb[:, 0])
    if ok.sum() < min_frames:
        return None
    ra, ta, rb, tb = ra[ok], ta[ok], rb[ok], tb[ok]

    def solve(sel: np.ndarray) -> np.ndarray:
        m = np.concatenate([ra[sel], -rb[sel]], axis=2).reshape(-1, 6)
        y = (tb[sel] - ta[sel]).reshape(-1)
        return np.linalg.lstsq(m, y, rcond=1e-3)[0]

    def gaps(c: np.ndarray) -> np.ndarray:
        return np.linalg.norm(np.einsum("fij,j->fi", ra, c[:3]) + ta - np.einsum("fij,j->fi", rb, c[3:]) - tb, axis=1)

    sel = np.ones(len(ta), dtype=bool)
    c = solve(sel)
    for _ in range(2):
        g = gaps(c)
        med = float(np.median(g))
        mad = float(np.median(np.abs(g - med))) + 1e-9
        sel = g <= max(med + 5 * 1.4826 * mad, 2.0 * med, 2.0)
        c = solve(sel)
    g = gaps(c)[sel]
    tol = 1.25 * float(np.quantile(g, 0.999)) + margin_mm + 2.0
    return Joint(c[:3].copy(), c[3:].copy(), tol)


def _bands(a_pts: np.ndarray, b_pts: np.ndarray, a_names: Sequence[str], b_names: Sequence[str], keep: int,
           margin_mm: float) -> list[tuple[str, str, float, float]]:
    cands = []
    for i, an in enumerate(a_names):
        for j, bn in enumerate(b_names):
            if an == bn:
                continue
            dist = np.linalg.norm(a_pts[:, i] - b_pts[:, j], axis=1)
            dist = dist[np.isfinite(dist)]
            if len(dist) < 5:
                continue
            lo, hi = np.quantile(dist, [0.001, 0.999])
            rng = hi - lo
            pad = margin_mm + 0.1 * rng
            cands.append((rng, an, bn, max(0.0, lo - pad), hi + pad))
    cands.sort(key=lambda c: c[0])
    # Every marker of either side gets its narrowest band, so that mirror or rotated labelings
    # of a part (which keep the distances inside the part) still change some band distance.
    chosen: list = []
    for names, pos in ((a_names, 1), (b_names, 2)):
        for n in names:
            best = next((c for c in cands if c[pos] == n), None)
            if best is not None and best not in chosen:
                chosen.append(best)
    chosen.sort(key=lambda c: c[0])
    return [(an, bn, float(lo), float(hi)) for _, an, bn, lo, hi in chosen[:keep]]


def fit_model(
    segments: Segments,
    points: np.ndarray,
    labels: Sequence[str],
    frames: Optional[np.ndarray] = None,
    margin_mm: float = 2.0,
    min_tolerance_mm: float = 2.5,
    bands_per_link: int = 8,
    bands_per_extra: int = 4,
    per_marker_tolerance: bool = True,
    joints: bool = True,
    noise_mm: float = 0.0,
    partial_frames: bool = True,
) -> tuple[BodyModel, dict]:
    """Fits a :class:`BodyModel` to a labeled take.

    Parameters
    ----------
    segments : Segments
    points : (F, M, 3) float64, mm, NaN = missing
    labels : M marker names of ``points``
    frames : optional index array or boolean mask of the frames to use

    Returns (model, report) where report holds per part the frames used and the tolerance.
    """
    if not (noise_mm >= 0.0):
        raise ConfigError("noise_mm", f"expected a number >= 0, got {noise_mm}")
    index = {n: i for i, n in enumerate(labels)}
    missing = [m for m in segments.markers if m not in index]
    if missing:
        raise ConfigError("segments", f"marker(s) {', '.join(missing)} not in the take")
    pts = np.asarray(points, dtype=np.float64)
    if frames is not None:
        pts = pts[frames]
    parts: dict[str, Part] = {}
    report: dict[str, Any] = {"parts": {}, "links": [], "extras": {}}
    for name, ms in segments.parts.items():
        sub = pts[:, [index[m] for m in ms]]
        local, tol, marker_tol, used, complete = _fit_part(name, sub, margin_mm, min_tolerance_mm, partial_frames)
        if noise_mm > 0:
            # Measurement noise the take does not show (see the docstring): 4 sigma, the 99.9 %
            # point of a 3D Gaussian's norm, added in quadrature.
            tol = float(np.hypot(tol, 4.0 * noise_mm))
            marker_tol = np.minimum(np.hypot(marker_tol, 4.0 * noise_mm), tol)
        parts[name] = Part(list(ms), local, tol, marker_tol if per_marker_tolerance else None)
        report["parts"][name] = {"frames": used, "complete_frames": complete, "tolerance_mm": tol}
    links = []
    poses = {name: _part_poses(p, pts[:, [index[m] for m in p.markers]]) for name, p in parts.items()}
    for a, b in segments.links:
        ma, mb = segments.parts[a], segments.parts[b]
        bands = _bands(pts[:, [index[m] for m in ma]], pts[:, [index[m] for m in mb]], ma, mb, bands_per_link,
                       margin_mm + 3.0)
        joint = _fit_joint(poses[a], poses[b], margin_mm) if joints else None
        if bands or joint:
            links.append(Link(a, b, bands, [joint] if joint else []))
        report["links"].append({"parts": [a, b], "bands": len(bands),
                                "joint_tolerance_mm": joint.tolerance_mm if joint else None})
    extras: dict[str, list] = {}
    for m, ps in segments.extras.items():
        bands: list[tuple[str, str, float, float]] = []
        for p in ps:
            ms = segments.parts[p]
            for _, pm, lo, hi in _bands(pts[:, [index[m]]], pts[:, [index[x] for x in ms]], [m], ms, len(ms),
                                        margin_mm + 3.0):
                bands.append((lo, hi, p, pm))  # type: ignore[arg-type]
        bands.sort(key=lambda b: b[1] - b[0])  # type: ignore[operator]
        chosen = [(p, pm, lo, hi) for lo, hi, p, pm in bands[:bands_per_extra]]  # type: ignore[misc]
        if chosen:
            extras[m] = chosen
        report["extras"][m] = len(chosen)
    return BodyModel(parts, links, extras), report
