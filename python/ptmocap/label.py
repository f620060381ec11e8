"""Realtime marker labeling: body models and the per-frame labeler.

The method is the polyhedra search of Kurihara et al. 2002 (section 3): every body part is a
rigid polyhedron of >= 3 markers found through its most distinctive triangle in the sorted
distance table, confirmed and completed in the triangle's frame (eqs. 1-2, then least squares),
and the combination of part candidates is chosen against the labeling element model (links
between adjacent parts). See ``cpp/ptm/label/labeler.h`` for the contract.

Body model file (YAML, millimetres)
-----------------------------------
::

    format: ptmocap-body-model
    version: 1
    up: z                         # optional: the lab's up axis (x|y|z|-x|-y|-z or [x, y, z]);
                                  # the priors below refer to it (default z)
    parts:                        # name -> rigid polyhedron
      pelvis:
        tolerance_mm: 6.0         # accepted deviation of distances / fitted positions
        markers:                  # marker -> [x, y, z] in the part frame (mm)
          LASI: [120.5, 80.2, 0.0]
          RASI: [120.1, -79.8, 0.3]
          LPSI: [-40.0, 45.1, 20.2]
        marker_tolerance_mm:      # optional: per-marker position tolerance (mm); a pair's
          LASI: 5.0               # distance band is then min(tolerance_mm, tol_a + tol_b)
          RASI: 4.0
          LPSI: 2.5
        marker_sigma_mm:          # optional (learned): per-axis sd of each marker about the
          LASI: 1.2               # rigidly fitted part, mm (skin motion + noise)
          RASI: 0.9
          LPSI: 0.7
        marker_seen:              # optional (learned): fraction of the part's frames that
          LASI: 0.98              # see the marker
          RASI: 1.0
          LPSI: 0.85
        up_local: [0.02, -0.1, 0.995]  # optional (learned): the lab's up in the part frame,
        up_kappa: 85.0            # von Mises-Fisher mean and concentration (0: no prior)
    links:                        # labeling element model: adjacent parts
      - parts: [pelvis, lthigh]
        bands:                    # [marker of first part, marker of second, min mm, max mm]
          - [LASI, LTH1, 140.0, 210.0]
        joints:                   # optional: a point fixed in both part frames (hip centre)
          - {a: [60.1, 85.3, -90.2], b: [0.4, 2.1, 180.7], tolerance_mm: 14.0, sigma_mm: 2.5}
        rel_rotation: [0.98, 0.1, 0.15, 0.0]  # optional (learned): mean R_a^T R_b (w, x, y, z)
        rel_kappa: 12.0           # and its matrix Fisher concentration (0: no prior)
    extras:                       # markers in no part: [part, part marker, min mm, max mm]
      LTHI:
        - [lthigh, LTH1, 60.0, 75.0]
        - [lthigh, LTH2, 90.0, 104.0]

The learned fields (``ptmocap model fit``) are the noise model and pose priors of the labeler's
score; their densities are documented in ``cpp/ptm/label/body_model.h``. A model without them
loads with them unknown (empty, zero), as before.

A marker may belong to several parts (a joint marker); those parts must then agree on it.
``model.marker_names`` lists the markers in order of first appearance (parts, then extras);
label results index into it.

Labeling
--------
``Labeler(model, threads=1, method="fast").label(points)`` for one frame (``points`` : (n, 3)
float64, mm, NaN rows ignored, any order), ``label_batch(frames)`` for (F, N, 3) in one C++ call
with the GIL released. Each result has ``assignment`` ((n,) int32, index into
``model.marker_names`` or -1), ``estimated`` ({marker index: (3,) position} for markers of found
parts that were not observed), ``parts`` ({part name: :class:`PartPose`}), ``candidates``
({part name: confirmed candidate count}) and ``time_us`` (C++ wall time).
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass, field
from typing import Any, Mapping, Optional, Sequence

import numpy as np

from . import _core
from .errors import ConfigError

__all__ = ["BodyModel", "Part", "Link", "Joint", "Labeler", "LabelResult", "PartPose", "FORMAT"]

FORMAT = "ptmocap-body-model"
# Largest marker coordinate in a part's own frame, mm.
MAX_LOCAL_MM = 1e6


# The lab's axes by name (``up: y``).
AXES = {"x": (1.0, 0.0, 0.0), "y": (0.0, 1.0, 0.0), "z": (0.0, 0.0, 1.0),
        "-x": (-1.0, 0.0, 0.0), "-y": (0.0, -1.0, 0.0), "-z": (0.0, 0.0, -1.0)}


def parse_up(value: Any, key: str = "up", source: Optional[str] = None) -> np.ndarray:
    """The lab's up direction from an axis name (``x|y|z|-x|-y|-z``, ``+z`` too) or a
    non-zero [x, y, z], as a unit (3,) vector; ConfigError naming ``key`` otherwise."""
    if isinstance(value, str):
        name = value.strip().lower().lstrip("+")
        if name not in AXES:
            raise ConfigError(key, f"expected one of x, y, z, -x, -y, -z or [x, y, z], got {value!r}", source)
        return np.array(AXES[name])
    v = _vector(value, 3, key, "[x, y, z] or an axis name (x, y, z, -x, -y, -z)", source)
    n = float(np.linalg.norm(v))
    if not n > 0:
        raise ConfigError(key, f"the up direction must be non-zero, got {value!r}", source)
    return v / n


def up_name(up: np.ndarray) -> "str | list[float]":
    """The axis name of a unit vector when it is one, else [x, y, z] (6 decimals)."""
    for name, axis in AXES.items():
        if np.allclose(up, axis, atol=1e-9):
            return name
    return [round(float(v), 6) for v in up]


def _vector(value: Any, n: int, key: str, shape: str, source: Optional[str] = None) -> np.ndarray:
    """(n,) finite float64 from a list of numbers; ConfigError naming ``key`` otherwise."""
    if isinstance(value, np.ndarray):
        value = value.tolist()
    if not (isinstance(value, (list, tuple)) and len(value) == n
            and all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in value)):
        raise ConfigError(key, f"expected {shape}, got {value!r}", source)
    v = np.array([float(x) for x in value])
    if not np.all(np.isfinite(v)):
        raise ConfigError(key, f"expected finite numbers, got {value!r}", source)
    return v


@dataclass
class Part:
    """A rigid polyhedron: marker names, (m, 3) local coordinates in mm, tolerance in mm
    (distances and positions), optional per-marker position tolerances (m,) in mm.

    Learned by the fit (None / 0: unknown): ``marker_sigma_mm`` (m,) the per-axis sd of each
    marker about the rigidly fitted part, mm; ``marker_seen`` (m,) the fraction of the part's
    frames that see each marker; ``up_local`` (3,) and ``up_kappa`` the von Mises-Fisher prior of
    the lab's up direction in the part frame (mean, concentration; 0 = no prior)."""

    markers: list[str]
    local_mm: np.ndarray
    tolerance_mm: float = 5.0
    marker_tolerance_mm: Optional[np.ndarray] = None
    marker_sigma_mm: Optional[np.ndarray] = None
    marker_seen: Optional[np.ndarray] = None
    up_local: Optional[np.ndarray] = None
    up_kappa: float = 0.0


@dataclass
class Joint:
    """A point fixed in both parts of a link: ``local_a`` (3,) in part_a's frame, ``local_b`` (3,)
    in part_b's frame (mm); the two fitted poses must map it within ``tolerance_mm``."""

    local_a: np.ndarray
    local_b: np.ndarray
    tolerance_mm: float
    sigma_mm: float = 0.0  # learned: per-axis RMS gap of the two points in the fit frames (0: unknown)


@dataclass
class Link:
    """Adjacent parts, their distance bands ``(marker_a, marker_b, min_mm, max_mm)`` and optional
    joints; learned by the fit, ``rel_rotation`` (4,) the mean rotation R_a^T R_b as a quaternion
    (w, x, y, z) and ``rel_kappa`` its matrix Fisher concentration (0 = no prior)."""

    part_a: str
    part_b: str
    bands: list[tuple[str, str, float, float]] = field(default_factory=list)
    joints: list[Joint] = field(default_factory=list)
    rel_rotation: Optional[np.ndarray] = None
    rel_kappa: float = 0.0


def _collinear(local: np.ndarray) -> bool:
    c = local - local.mean(axis=0)
    s = np.linalg.svd(c, compute_uv=False)
    size = max(np.linalg.norm(a - b) for a in local for b in local)
    return bool(s[0] == 0 or s[1] / s[0] < 0.02 or s[1] / s[0] * size < 0.5)


class BodyModel:
    """Parts, links and extras of a subject (see the module docstring for the file format)."""

    def __init__(
        self,
        parts: Mapping[str, Part],
        links: Sequence[Link] = (),
        extras: Optional[Mapping[str, Sequence[tuple[str, str, float, float]]]] = None,
        source: Optional[str] = None,
        up: Any = "z",
    ) -> None:
        def arr(x: Any) -> Optional[np.ndarray]:
            return None if x is None else np.asarray(x, dtype=np.float64)

        self.parts: dict[str, Part] = {}
        for name, p in parts.items():
            local = np.asarray(p.local_mm, dtype=np.float64)
            self.parts[str(name)] = Part([str(m) for m in p.markers], local, float(p.tolerance_mm),
                                         arr(p.marker_tolerance_mm), arr(p.marker_sigma_mm), arr(p.marker_seen),
                                         arr(p.up_local), float(p.up_kappa))
        self.links = [
            Link(lk.part_a, lk.part_b, [tuple(b) for b in lk.bands],  # type: ignore[misc]
                 [Joint(np.asarray(j.local_a, dtype=np.float64), np.asarray(j.local_b, dtype=np.float64),
                        float(j.tolerance_mm), float(j.sigma_mm)) for j in lk.joints],
                 arr(lk.rel_rotation), float(lk.rel_kappa))
            for lk in links
        ]
        self.extras = {str(k): [tuple(b) for b in v] for k, v in (extras or {}).items()}
        self.source = source
        self.up = parse_up(up, "up", source)
        self.validate()

    # ----------------------------------------------------------------- names and checks
    @property
    def marker_names(self) -> list[str]:
        names: list[str] = []
        seen: set[str] = set()
        for p in self.parts.values():
            for m in p.markers:
                if m not in seen:
                    seen.add(m)
                    names.append(m)
        for m in self.extras:
            if m not in seen:
                seen.add(m)
                names.append(m)
        return names

    @property
    def part_names(self) -> list[str]:
        return list(self.parts)

    def _error(self, key: str, message: str) -> ConfigError:
        return ConfigError(key, message, self.source)

    def validate(self) -> None:
        """Raises :class:`ptmocap.ConfigError` naming the part and marker at fault."""
        if not self.parts:
            raise self._error("parts", "a body model needs at least one part")
        for name, p in self.parts.items():
            key = f"parts.{name}"
            if not name:
                raise self._error("parts", "a part has an empty name")
            if len(set(p.markers)) != len(p.markers):
                dup = sorted({m for m in p.markers if p.markers.count(m) > 1})
                raise self._error(key, f"marker '{dup[0]}' listed twice in part '{name}'")
            if len(p.markers) < 3:
                raise self._error(
                    key,
                    f"part '{name}' has {len(p.markers)} marker(s) ({', '.join(p.markers) or 'none'}); "
                    "a rigid part needs at least 3",
                )
            if p.local_mm.shape != (len(p.markers), 3):
                raise self._error(key, f"part '{name}': coordinates have shape {p.local_mm.shape}, "
                                  f"expected ({len(p.markers)}, 3)")
            for m, x in zip(p.markers, p.local_mm):
                if not m:
                    raise self._error(key, f"part '{name}' has a marker with an empty name")
                if not np.all(np.isfinite(x)):
                    raise self._error(f"{key}.markers.{m}", f"part '{name}', marker '{m}': non-finite coordinates")
            if not (np.isfinite(p.tolerance_mm) and p.tolerance_mm > 0):
                raise self._error(f"{key}.tolerance_mm", f"part '{name}': tolerance_mm must be > 0, got {p.tolerance_mm}")
            if p.marker_tolerance_mm is not None:
                if p.marker_tolerance_mm.shape != (len(p.markers),):
                    raise self._error(f"{key}.marker_tolerance_mm", f"part '{name}': expected one tolerance per marker")
                for m, t in zip(p.markers, p.marker_tolerance_mm):
                    if not (np.isfinite(t) and t > 0):
                        raise self._error(f"{key}.marker_tolerance_mm.{m}", f"part '{name}', marker '{m}': tolerance must be > 0, got {t}")
            for fkey, vals, ok, want in (("marker_sigma_mm", p.marker_sigma_mm, lambda v: v > 0, "> 0"),
                                         ("marker_seen", p.marker_seen, lambda v: 0 <= v <= 1, "in [0, 1]")):
                if vals is None:
                    continue
                if vals.shape != (len(p.markers),):
                    raise self._error(f"{key}.{fkey}", f"part '{name}': expected one value per marker")
                for m, v in zip(p.markers, vals):
                    if not (np.isfinite(v) and ok(v)):
                        raise self._error(f"{key}.{fkey}.{m}", f"part '{name}', marker '{m}': {fkey} must be {want}, got {v}")
            if not (np.isfinite(p.up_kappa) and p.up_kappa >= 0):
                raise self._error(f"{key}.up_kappa", f"part '{name}': up_kappa must be >= 0, got {p.up_kappa}")
            if p.up_local is not None or p.up_kappa > 0:
                u = p.up_local
                if u is None or u.shape != (3,) or not np.all(np.isfinite(u)) or (
                        p.up_kappa > 0 and abs(float(np.linalg.norm(u)) - 1.0) > 1e-3):
                    raise self._error(f"{key}.up_local", f"part '{name}': up_local must be a unit [x, y, z] "
                                      f"when up_kappa > 0, got {None if u is None else u.tolist()}")
            if _collinear(p.local_mm):
                raise self._error(key, f"part '{name}': markers {', '.join(p.markers)} are collinear")
        in_parts = {m for p in self.parts.values() for m in p.markers}
        for i, lk in enumerate(self.links):
            key = f"links[{i}]"
            for pn in (lk.part_a, lk.part_b):
                if pn not in self.parts:
                    raise self._error(key, f"link {lk.part_a}-{lk.part_b} refers to unknown part '{pn}'")
            if lk.part_a == lk.part_b:
                raise self._error(key, f"link joins part '{lk.part_a}' to itself")
            for ma, mb, lo, hi in lk.bands:
                if ma not in self.parts[lk.part_a].markers:
                    raise self._error(key, f"link {lk.part_a}-{lk.part_b}: marker '{ma}' is not in part '{lk.part_a}'")
                if mb not in self.parts[lk.part_b].markers:
                    raise self._error(key, f"link {lk.part_a}-{lk.part_b}: marker '{mb}' is not in part '{lk.part_b}'")
                if not (0 <= float(lo) <= float(hi)):
                    raise self._error(key, f"link {lk.part_a}-{lk.part_b}: band {ma}-{mb} [{lo}, {hi}] is invalid")
            for j, jt in enumerate(lk.joints):
                jkey = f"{key}.joints[{j}]"
                if jt.local_a.shape != (3,) or jt.local_b.shape != (3,):
                    raise self._error(jkey, f"link {lk.part_a}-{lk.part_b}: joint needs a: [x, y, z] and b: [x, y, z]")
                if not (np.all(np.isfinite(jt.local_a)) and np.all(np.isfinite(jt.local_b))):
                    raise self._error(jkey, f"link {lk.part_a}-{lk.part_b}: joint has non-finite coordinates")
                if not (np.isfinite(jt.tolerance_mm) and jt.tolerance_mm > 0):
                    raise self._error(jkey, f"link {lk.part_a}-{lk.part_b}: joint tolerance_mm must be > 0, "
                                      f"got {jt.tolerance_mm}")
                if not (np.isfinite(jt.sigma_mm) and jt.sigma_mm >= 0):
                    raise self._error(f"{jkey}.sigma_mm", f"link {lk.part_a}-{lk.part_b}: joint sigma_mm must be "
                                      f">= 0, got {jt.sigma_mm}")
            if not (np.isfinite(lk.rel_kappa) and lk.rel_kappa >= 0):
                raise self._error(f"{key}.rel_kappa", f"link {lk.part_a}-{lk.part_b}: rel_kappa must be >= 0, "
                                  f"got {lk.rel_kappa}")
            if lk.rel_rotation is not None or lk.rel_kappa > 0:
                q = lk.rel_rotation
                if q is None or q.shape != (4,) or not np.all(np.isfinite(q)) or (
                        lk.rel_kappa > 0 and abs(float(np.linalg.norm(q)) - 1.0) > 1e-3):
                    raise self._error(f"{key}.rel_rotation", f"link {lk.part_a}-{lk.part_b}: rel_rotation must be a "
                                      f"unit quaternion [w, x, y, z] when rel_kappa > 0, "
                                      f"got {None if q is None else q.tolist()}")
        for m, bands in self.extras.items():
            key = f"extras.{m}"
            if m in in_parts:
                raise self._error(key, f"extra marker '{m}' is also in a rigid part")
            if not bands:
                raise self._error(key, f"extra marker '{m}' has no distance bands")
            for pn, pm, lo, hi in bands:
                if pn not in self.parts:
                    raise self._error(key, f"extra marker '{m}' refers to unknown part '{pn}'")
                if pm not in self.parts[pn].markers:
                    raise self._error(key, f"extra marker '{m}': marker '{pm}' is not in part '{pn}'")
                if not (0 <= float(lo) <= float(hi)):
                    raise self._error(key, f"extra marker '{m}': band to {pn}.{pm} [{lo}, {hi}] is invalid")
        ok, why = self.to_core().is_valid()
        if not ok:
            raise self._error("model", why)

    # ----------------------------------------------------------------- conversion
    def to_core(self) -> Any:
        names = self.marker_names
        index = {m: i for i, m in enumerate(names)}
        pidx = {p: i for i, p in enumerate(self.parts)}
        data = _core.BodyModelData()
        data.marker_names = names
        parts = []
        for name, p in self.parts.items():
            cp = _core.PartModel()
            cp.name = name
            cp.markers = [index[m] for m in p.markers]
            cp.local_mm = np.ascontiguousarray(p.local_mm, dtype=np.float64)
            cp.tolerance_mm = float(p.tolerance_mm)
            if p.marker_tolerance_mm is not None:
                cp.marker_tolerance_mm = [float(t) for t in p.marker_tolerance_mm]
            if p.marker_sigma_mm is not None:
                cp.marker_sigma_mm = [float(t) for t in p.marker_sigma_mm]
            if p.marker_seen is not None:
                cp.marker_seen = [float(t) for t in p.marker_seen]
            if p.up_local is not None:
                cp.up_local = np.asarray(p.up_local, dtype=np.float64)
            cp.up_kappa = float(p.up_kappa)
            parts.append(cp)
        data.parts = parts
        links = []
        for lk in self.links:
            cl = _core.LinkModel()
            cl.part_a = pidx.get(lk.part_a, -1)
            cl.part_b = pidx.get(lk.part_b, -1)
            cl.bands = [_core.LinkBand(index.get(a, -1), index.get(b, -1), float(lo), float(hi))
                        for a, b, lo, hi in lk.bands]
            cl.joints = [_core.LinkJoint(j.local_a, j.local_b, float(j.tolerance_mm), float(j.sigma_mm))
                         for j in lk.joints]
            if lk.rel_rotation is not None:
                cl.rel_rotation = np.asarray(lk.rel_rotation, dtype=np.float64)
            cl.rel_kappa = float(lk.rel_kappa)
            links.append(cl)
        data.links = links
        extras = []
        for m, bands in self.extras.items():
            ce = _core.ExtraModel()
            ce.marker = index[m]
            ce.bands = [_core.ExtraBand(pidx.get(pn, -1), index.get(pm, -1), float(lo), float(hi))
                        for pn, pm, lo, hi in bands]
            extras.append(ce)
        data.extras = extras
        data.up = np.asarray(self.up, dtype=np.float64)
        return data

    def to_dict(self) -> dict:
        def r(x: float, digits: int = 3) -> float:
            return round(float(x), digits)

        def per_marker(p: Part, key: str, vals: Optional[np.ndarray], digits: int = 3) -> dict:
            return {} if vals is None else {key: {m: r(v, digits) for m, v in zip(p.markers, vals)}}

        def unit(v: np.ndarray) -> list[float]:
            return [r(x, 6) for x in v / np.linalg.norm(v)]

        def joint(j: Joint) -> dict:
            return {"a": [r(v) for v in j.local_a], "b": [r(v) for v in j.local_b], "tolerance_mm": r(j.tolerance_mm),
                    **({"sigma_mm": r(j.sigma_mm)} if j.sigma_mm > 0 else {})}

        return {
            "format": FORMAT,
            "version": 1,
            **({} if np.allclose(self.up, AXES["z"]) else {"up": up_name(self.up)}),
            "parts": {
                name: {
                    "tolerance_mm": r(p.tolerance_mm),
                    "markers": {m: [r(v) for v in x] for m, x in zip(p.markers, p.local_mm)},
                    **per_marker(p, "marker_tolerance_mm", p.marker_tolerance_mm),
                    **per_marker(p, "marker_sigma_mm", p.marker_sigma_mm),
                    **per_marker(p, "marker_seen", p.marker_seen, 4),
                    **({} if not p.up_kappa > 0 else {"up_local": unit(p.up_local), "up_kappa": r(p.up_kappa)}),
                }
                for name, p in self.parts.items()
            },
            "links": [
                {"parts": [lk.part_a, lk.part_b], "bands": [[a, b, r(lo), r(hi)] for a, b, lo, hi in lk.bands],
                 **({} if not lk.joints else {"joints": [joint(j) for j in lk.joints]}),
                 **({} if not lk.rel_kappa > 0 else {"rel_rotation": unit(lk.rel_rotation),
                                                     "rel_kappa": r(lk.rel_kappa)})}
                for lk in self.links
            ],
            "extras": {m: [[pn, pm, r(lo), r(hi)] for pn, pm, lo, hi in bands] for m, bands in self.extras.items()},
        }

    @classmethod
    def from_dict(cls, d: Any, source: Optional[str] = None) -> "BodyModel":
        def err(key: str, msg: str) -> ConfigError:
            return ConfigError(key, msg, source)

        if not isinstance(d, dict):
            raise err("<root>", "expected a mapping")
        if d.get("format", FORMAT) != FORMAT:
            raise err("format", f"expected '{FORMAT}', got {d.get('format')!r}")
        raw_parts = d.get("parts")
        if not isinstance(raw_parts, dict) or not raw_parts:
            raise err("parts", "expected a non-empty mapping of part name -> {markers, tolerance_mm}")
        parts: dict[str, Part] = {}
        for name, p in raw_parts.items():
            key = f"parts.{name}"
            if not isinstance(p, dict) or not isinstance(p.get("markers"), dict):
                raise err(key, f"part '{name}' needs a 'markers' mapping of marker -> [x, y, z]")
            names, coords = [], []
            for m, x in p["markers"].items():
                if not (isinstance(x, (list, tuple)) and len(x) == 3):
                    raise err(f"{key}.markers.{m}", f"part '{name}', marker '{m}': expected [x, y, z]")
                try:
                    xyz = [float(v) for v in x]
                except (TypeError, ValueError):
                    raise err(f"{key}.markers.{m}", f"part '{name}', marker '{m}': coordinates must be numbers") from None
                # A part's own frame spans centimetres; a km is a unit or sign mistake.
                if not all(math.isfinite(v) and abs(v) <= MAX_LOCAL_MM for v in xyz):
                    raise err(f"{key}.markers.{m}", f"part '{name}', marker '{m}': coordinates must be "
                              f"finite and within +-{MAX_LOCAL_MM:g} mm, got {x}")
                coords.append(xyz)
                names.append(str(m))
            try:
                tol = float(p.get("tolerance_mm", 5.0))
            except (TypeError, ValueError):
                raise err(f"{key}.tolerance_mm", f"part '{name}': tolerance_mm must be a number") from None
            mt = None
            if p.get("marker_tolerance_mm") is not None:
                raw = p["marker_tolerance_mm"]
                if not isinstance(raw, dict) or set(raw) != set(names):
                    raise err(f"{key}.marker_tolerance_mm", f"part '{name}': expected a tolerance for each of its markers")
                try:
                    mt = np.array([float(raw[m]) for m in names])
                except (TypeError, ValueError):
                    raise err(f"{key}.marker_tolerance_mm", f"part '{name}': tolerances must be numbers") from None
            sigma = _per_marker(p.get("marker_sigma_mm"), names, f"{key}.marker_sigma_mm", name, err)
            seen = _per_marker(p.get("marker_seen"), names, f"{key}.marker_seen", name, err)
            up_kappa = _kappa(p.get("up_kappa"), f"{key}.up_kappa", err)
            up_local = None
            if p.get("up_local") is not None or up_kappa > 0:
                up_local = _unit(p.get("up_local"), 3, f"{key}.up_local", "[x, y, z]", source)
            parts[str(name)] = Part(names, np.array(coords, dtype=np.float64).reshape(-1, 3), tol, mt,
                                    sigma, seen, up_local, up_kappa)
        links = []
        if not isinstance(d.get("links") or [], list):
            raise err("links", "expected a list of {parts: [a, b], bands: [...]}")
        if not isinstance(d.get("extras") or {}, dict):
            raise err("extras", "expected a mapping of marker -> [[part, marker, min_mm, max_mm], ...]")
        for i, lk in enumerate(d.get("links") or []):
            if not isinstance(lk, dict) or not isinstance(lk.get("parts"), list) or len(lk["parts"]) != 2:
                raise err(f"links[{i}]", "expected {parts: [a, b], bands: [[marker_a, marker_b, min, max], ...]}")
            bands = _bands(lk.get("bands"), f"links[{i}].bands", "[marker_a, marker_b, min_mm, max_mm]", err)
            joints = []
            if not isinstance(lk.get("joints") or [], list):
                raise err(f"links[{i}].joints", "expected a list of {a: [x, y, z], b: [x, y, z], tolerance_mm: t}")
            for j, jt in enumerate(lk.get("joints") or []):
                jkey = f"links[{i}].joints[{j}]"
                if not (isinstance(jt, dict) and all(isinstance(jt.get(k), (list, tuple)) and len(jt[k]) == 3
                                                     for k in ("a", "b"))):
                    raise err(jkey, "expected {a: [x, y, z], b: [x, y, z], tolerance_mm: t}")
                try:
                    joints.append(Joint(np.array([float(v) for v in jt["a"]]), np.array([float(v) for v in jt["b"]]),
                                        float(jt.get("tolerance_mm", float("nan")))))
                except (TypeError, ValueError):
                    raise err(jkey, "joint coordinates and tolerance_mm must be numbers") from None
                joints[-1].sigma_mm = _kappa(jt.get("sigma_mm"), f"{jkey}.sigma_mm", err)
            rel_kappa = _kappa(lk.get("rel_kappa"), f"links[{i}].rel_kappa", err)
            rel_rotation = None
            if lk.get("rel_rotation") is not None or rel_kappa > 0:
                rel_rotation = _unit(lk.get("rel_rotation"), 4, f"links[{i}].rel_rotation", "[w, x, y, z]", source)
            links.append(Link(str(lk["parts"][0]), str(lk["parts"][1]), bands, joints, rel_rotation, rel_kappa))
        extras: dict[str, list] = {}
        for m, bands in (d.get("extras") or {}).items():
            extras[str(m)] = _bands(bands, f"extras.{m}", "[part, marker, min_mm, max_mm]", err)
        up = parse_up(d["up"], "up", source) if d.get("up") is not None else AXES["z"]
        return cls(parts, links, extras, source=source, up=up)

    @classmethod
    def load(cls, path: "str | os.PathLike[str]") -> "BodyModel":
        import yaml

        from .errors import FileFormatError

        try:
            with open(path, encoding="utf-8") as f:
                d = yaml.safe_load(f)
        except OSError as e:
            raise FileFormatError(path, f"cannot read body model: {e.strerror}") from None
        except UnicodeDecodeError as e:
            raise FileFormatError(path, f"not a text (UTF-8) file: byte {e.start}") from None
        except yaml.YAMLError as e:
            raise FileFormatError(path, yaml_problem(e)) from None
        return cls.from_dict(d, source=str(path))

    def save(self, path: "str | os.PathLike[str]") -> None:
        import yaml

        from .io.atomic import atomic_path

        text = "# ptmocap body model (mm); see ptmocap.label for the format\n" + yaml.safe_dump(
            self.to_dict(), sort_keys=False, default_flow_style=None, width=120)
        with atomic_path(path) as tmp:  # OutputError naming the folder if it does not exist
            tmp.write_text(text, encoding="utf-8")

    def __repr__(self) -> str:
        return (f"BodyModel({len(self.parts)} parts, {len(self.marker_names)} markers, "
                f"{len(self.links)} links, {len(self.extras)} extras)")


def _bands(items, key: str, shape: str, err) -> list[tuple[str, str, float, float]]:
    """Distance bands ``[name, name, min_mm, max_mm]`` of a body model; ``err(key, msg)`` for a
    malformed one (not a list, not four entries, bounds that are not numbers)."""
    if items is None:
        return []
    if not isinstance(items, list):
        raise err(key, f"expected a list of {shape}, got {items!r}")
    out = []
    for b in items:
        if not (isinstance(b, (list, tuple)) and len(b) == 4):
            raise err(key, f"expected {shape}, got {b!r}")
        lo, hi = b[2], b[3]
        if not all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in (lo, hi)):
            raise err(key, f"{b!r}: min_mm and max_mm must be numbers")
        out.append((str(b[0]), str(b[1]), float(lo), float(hi)))
    return out


def _per_marker(raw: Any, names: Sequence[str], key: str, part: str, err) -> Optional[np.ndarray]:
    """An optional per-marker mapping ``{marker: number}`` of a part, in ``names`` order."""
    if raw is None:
        return None
    if not isinstance(raw, dict) or set(map(str, raw)) != set(names):
        raise err(key, f"part '{part}': expected a value for each of its markers ({', '.join(names)})")
    raw = {str(k): v for k, v in raw.items()}
    for m in names:
        v = raw[m]
        if not (isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)):
            raise err(f"{key}.{m}", f"part '{part}', marker '{m}': expected a number, got {v!r}")
    return np.array([float(raw[m]) for m in names])


def _kappa(raw: Any, key: str, err) -> float:
    """An optional number >= 0 (a concentration, a sigma); 0 when absent."""
    if raw is None:
        return 0.0
    if not (isinstance(raw, (int, float)) and not isinstance(raw, bool) and math.isfinite(raw) and raw >= 0):
        raise err(key, f"expected a number >= 0, got {raw!r}")
    return float(raw)


def _unit(raw: Any, n: int, key: str, shape: str, source: Optional[str]) -> np.ndarray:
    """A non-zero vector of ``n`` numbers, normalised (rounding in the file keeps it near unit)."""
    v = _vector(raw, n, key, shape, source)
    norm = float(np.linalg.norm(v))
    if not norm > 0:
        raise ConfigError(key, f"expected a non-zero {shape}, got {raw!r}", source)
    return v / norm


def yaml_problem(e: Exception) -> str:
    """A YAML parse error in one line, as the studio config reports it: ``line 2: not valid
    YAML (expected ',' or ']', but got ':')``."""
    mark = getattr(e, "problem_mark", None)
    where = f"line {mark.line + 1}: " if mark is not None else ""
    return f"{where}not valid YAML ({getattr(e, 'problem', None) or e})"


@dataclass
class PartPose:
    """A found part: world_from_part as rotation (3, 3) and translation (3,) mm; rms in mm.

    How it was labeled: ``tracked`` (re-found near the prior's pose), ``num_ambiguous`` (markers
    left unlabeled because a rival fits as well), ``isolated`` (no linked neighbour found),
    ``partly_seen_neighbour`` (isolated, beside two markers of a neighbour), ``continued``
    (ambiguous in its own frame, labeled as a recent frame had it; ``continuity``) and ``widened``
    (found by the widened search, corroborated by a neighbour; ``widen_factor``).
    """

    found: bool
    num_found: int
    rms_mm: float
    rotation: np.ndarray
    translation: np.ndarray
    tracked: bool = False
    num_ambiguous: int = 0
    isolated: bool = False
    partly_seen_neighbour: bool = False
    continued: bool = False
    widened: bool = False


class LabelResult:
    """One labeled frame (see the module docstring)."""

    __slots__ = ("_raw", "_parts", "assignment", "time_us")

    def __init__(self, raw: Any, part_names: Sequence[str]) -> None:
        self._raw = raw
        self._parts = part_names
        self.assignment: np.ndarray = raw.assignment
        self.time_us: float = raw.time_us

    @property
    def estimated(self) -> dict[int, np.ndarray]:
        pos = self._raw.estimated_positions
        return {int(m): pos[k] for k, m in enumerate(self._raw.estimated_markers)}

    @property
    def parts(self) -> dict[str, PartPose]:
        return {
            n: PartPose(p.found, p.num_found, p.rms_mm, np.asarray(p.rotation), np.asarray(p.translation), p.tracked,
                        p.num_ambiguous, p.isolated, p.partly_seen_neighbour, p.continued, p.widened)
            for n, p in zip(self._parts, self._raw.parts)
        }

    @property
    def candidates(self) -> dict[str, int]:
        return {n: p.num_candidates for n, p in zip(self._parts, self._raw.parts)}

    @property
    def triangle_hits(self) -> dict[str, int]:
        return {n: p.triangle_hits for n, p in zip(self._parts, self._raw.parts)}

    @property
    def search_complete(self) -> bool:
        return bool(self._raw.search_complete)

    @property
    def used_prior(self) -> bool:
        return bool(self._raw.used_prior)

    @property
    def parallel_parts(self) -> bool:
        """The part searches of this frame ran on the labeler's pool (``threads`` > 1)."""
        return bool(self._raw.parallel_parts)

    def __repr__(self) -> str:
        n = int((self.assignment >= 0).sum())
        return f"LabelResult({n}/{len(self.assignment)} points labeled, {len(self._raw.estimated_markers)} estimated, {self.time_us:.1f} us)"


_METHODS = {"fast": "FAST", "reference": "REFERENCE"}


def labeler_option_names(exclude: Sequence[str] = ()) -> list[str]:
    """The ``LabelerOptions`` fields that can be set by name, less ``exclude``."""
    return sorted(k for k in _core.LabelerOptions.fields() if k not in exclude)


def parse_labeler_option(text: str, exclude: Sequence[str] = ()) -> tuple[str, bool | int | float]:
    """``KEY=VALUE`` -> (key, value typed as the field: bool from 0/1, int from a whole number).
    ValueError naming the key (an unknown one with the list of known ones) otherwise."""
    key, eq, value = text.partition("=")
    key = key.strip()
    known = labeler_option_names(exclude)
    if not eq or key not in known:
        what = f"unknown labeler option {key!r}" if eq else f"expected KEY=VALUE, got {text!r}"
        raise ValueError(f"{what}; options: {', '.join(known)}")
    try:
        v = float(value)
    except ValueError:
        raise ValueError(f"{key}: expected a number, got {value!r}") from None
    default = getattr(_core.LabelerOptions(), key)
    if isinstance(default, bool):
        if v not in (0.0, 1.0):
            raise ValueError(f"{key}: expected 0 or 1, got {value!r}")
        return key, bool(v)
    if isinstance(default, int):
        if not np.isfinite(v) or v != int(v):
            raise ValueError(f"{key}: expected a whole number, got {value!r}")
        return key, int(v)
    return key, v


def check_labeler_options(options: dict, where: str = "labeler options") -> None:
    """Range-checks ``options`` (field -> value) as the C++ labeler will; ConfigError (a
    ValueError) naming ``where`` (the command-line option that gave them) and the field."""
    opt = _core.LabelerOptions()
    for k, v in options.items():
        setattr(opt, k, v)
    try:
        opt.check()
    except ValueError as e:
        raise ConfigError(where, str(e)) from None


class Labeler:
    """Per-frame labeler for a :class:`BodyModel`.

    Parameters
    ----------
    model : BodyModel
    threads : int
        Pool size (part searches in ``label``, frames in ``label_batch``); 0 = all cores.
        Results are identical for any value.
    method : {"fast", "reference"}
        "reference" is the paper's algorithm as written (linear scans, exhaustive combination).
    use_prior : bool
        ``label_batch`` uses the previous frame as a temporal prior (pruning only).
    **options
        Any field of ``_core.LabelerOptions`` (``max_triangles``, ``max_candidates``, ...).
    """

    def __init__(self, model: BodyModel, threads: int = 1, method: str = "fast", use_prior: bool = False,
                 **options: Any) -> None:
        if method not in _METHODS:
            raise ValueError(f"method must be 'fast' or 'reference', got {method!r}")
        if not isinstance(threads, (int, np.integer)) or threads < 0:
            raise ValueError(f"threads must be an int >= 0, got {threads!r}")
        opt = _core.LabelerOptions()
        opt.num_threads = int(threads)
        opt.method = getattr(_core.LabelMethod, _METHODS[method])
        opt.use_prior = bool(use_prior)
        for k, v in options.items():
            if not hasattr(opt, k):
                raise ValueError(f"unknown labeler option {k!r}")
            setattr(opt, k, v)
        self.model = model
        self.method = method
        self._names = model.part_names
        self._core = _core.Labeler(model.to_core(), opt)

    def label(self, points: np.ndarray, prior: Optional[LabelResult] = None) -> LabelResult:
        """Labels one frame. ``points`` : (n, 3) float64 mm; NaN rows are ignored."""
        pts = np.ascontiguousarray(points, dtype=np.float64)
        if pts.ndim != 2 or pts.shape[1] != 3:
            raise ValueError(f"points must have shape (n, 3), got {pts.shape}")
        raw = self._core.label(pts, None if prior is None else prior._raw)
        return LabelResult(raw, self._names)

    def label_batch(self, frames: np.ndarray) -> list[LabelResult]:
        """Labels (F, N, 3) frames in one C++ call (GIL released)."""
        arr = np.ascontiguousarray(frames, dtype=np.float64)
        if arr.ndim != 3 or arr.shape[2] != 3:
            raise ValueError(f"frames must have shape (F, N, 3), got {arr.shape}")
        return [LabelResult(r, self._names) for r in self._core.label_batch(arr)]


def _from_core(data: Any, source: Optional[str] = None) -> BodyModel:
    """A :class:`BodyModel` from ``_core.BodyModelData`` (e.g. the synthetic scenes)."""
    names = list(data.marker_names)
    def opt(v: Any) -> Optional[np.ndarray]:
        return np.asarray(v, dtype=np.float64) if len(v) else None

    parts = {p.name: Part([names[i] for i in p.markers], np.asarray(p.local_mm), p.tolerance_mm,
                          opt(p.marker_tolerance_mm), opt(p.marker_sigma_mm), opt(p.marker_seen),
                          np.asarray(p.up_local).reshape(3) if p.up_kappa > 0 else None, p.up_kappa)
             for p in data.parts}
    pn = [p.name for p in data.parts]
    links = [Link(pn[lk.part_a], pn[lk.part_b],
                  [(names[b.marker_a], names[b.marker_b], b.min_mm, b.max_mm) for b in lk.bands],
                  [Joint(np.asarray(j.local_a), np.asarray(j.local_b), j.tolerance_mm, j.sigma_mm) for j in lk.joints],
                  np.asarray(lk.rel_rotation).reshape(4) if lk.rel_kappa > 0 else None, lk.rel_kappa)
             for lk in data.links]
    extras = {names[e.marker]: [(pn[b.part], names[b.marker], b.min_mm, b.max_mm) for b in e.bands]
              for e in data.extras}
    return BodyModel(parts, links, extras, source=source, up=np.asarray(data.up).reshape(3))


BodyModel.from_core = staticmethod(_from_core)  # type: ignore[attr-defined]
