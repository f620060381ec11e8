"""Capture-area analysis: where a marker is seen by >= 2 and >= 3 cameras, with the cameras fixed
(aimed for the best common volume) versus pan-tilt (each point reachable within the joint
limits with a subject-sized field of view). Kurihara et al. 2002 report 2.364 times the capture
area for their six pan-tilt cameras over the same cameras fixed.

Definitions (all on a grid over the analysis rectangle, default the studio floor):

* A **voxel** is a grid cell ``cell_mm`` x ``cell_mm`` at a height slice ``z`` in
  ``[0, height_mm]`` (every ``dz_mm``).
* **Fixed**: camera c sees point p when p projects in front of it and inside its image at the
  fixed angles. The fixed angles are chosen for the best common volume: every camera aims at
  ``(0, 0, z_aim) + r u_c`` (u_c the horizontal unit vector from the floor centre towards
  camera c), and ``(z_aim, r)`` is searched on a grid to maximise the volume seen by >= k
  cameras (separately for each k, so the fixed cameras get their best layout for each metric).
* **Pan-tilt**: camera c covers p when inverse pointing through its DH chain
  (:meth:`PanTiltHead.aim_at`) puts p on the optical axis within the joint limits, and a subject
  of radius ``subject_radius_mm`` centred at p fits the narrower half field of view:
  ``distance >= subject_radius / tan(half_fov)``. The cameras may each aim elsewhere; the
  tracking controller aims all of them at the subject, which is what makes this the reachable
  coverage.
* **Capture area** (the paper's "capture area"): floor cells whose whole column from 0 to
  ``height_mm`` is seen by >= k cameras (a subject standing there is captured head to toe).
  **Volume**: the voxels seen by >= k cameras, times the voxel volume.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from . import _core
from .config import StudioConfig

__all__ = [
    "CoverageOptions",
    "CoverageResult",
    "compute_coverage",
    "format_table",
    "plot_coverage",
    "PAPER_RATIO",
]

PAPER_RATIO = 2.364  # Kurihara et al. 2002: pan-tilt / fixed capture area, their setup


@dataclass
class CoverageOptions:
    cell_mm: float = 100.0  # grid spacing on the floor
    height_mm: float = 1800.0  # top of the analysed volume
    dz_mm: float = 300.0  # spacing of the height slices
    subject_radius_mm: float = 500.0  # the subject the pan-tilt view must hold when centred
    # Analysis rectangle (x_min, x_max, y_min, y_max), mm; None = the studio floor.
    extent_mm: tuple[float, float, float, float] | None = None
    # Fixed-aim search grid: aim heights and radial offsets (mm).
    aim_heights_mm: Sequence[float] = (0.0, 300.0, 600.0, 900.0, 1200.0, 1500.0)
    aim_offsets_mm: Sequence[float] = (
        -2500.0,
        -2000.0,
        -1500.0,
        -1000.0,
        -500.0,
        0.0,
        500.0,
        1000.0,
        1500.0,
    )
    ks: tuple[int, ...] = (2, 3)

    def check(self) -> None:
        for name in ("cell_mm", "dz_mm", "subject_radius_mm"):
            if not getattr(self, name) > 0:
                raise ValueError(f"CoverageOptions.{name}: must be > 0, got {getattr(self, name)}")
        if not self.height_mm >= 0:
            raise ValueError(f"CoverageOptions.height_mm: must be >= 0, got {self.height_mm}")
        if self.extent_mm is not None:
            x0, x1, y0, y1 = self.extent_mm
            if not (x0 < x1 and y0 < y1):
                raise ValueError(
                    f"CoverageOptions.extent_mm: need x_min < x_max and y_min < y_max,"
                    f" got {self.extent_mm}"
                )
        if not self.ks or min(self.ks) < 1:
            raise ValueError(f"CoverageOptions.ks: need counts >= 1, got {self.ks}")


@dataclass
class CoverageResult:
    xs: np.ndarray  # (X,) cell centres, mm
    ys: np.ndarray  # (Y,)
    zs: np.ndarray  # (Z,) slice heights, mm
    cell_area_mm2: float
    voxel_volume_mm3: float
    fixed_counts: dict[
        int, np.ndarray
    ]  # k -> (Z, Y, X) cameras seeing each voxel, best layout for k
    fixed_angles: dict[int, np.ndarray]  # k -> (C, 2) pan, tilt rad
    fixed_aim: dict[int, tuple[float, float]]  # k -> (z_aim, r) mm
    pantilt_counts: np.ndarray  # (Z, Y, X)
    camera_centres: np.ndarray  # (C, 3) mm
    metrics: dict = field(default_factory=dict)  # (kind, k, 'area'|'volume') -> value

    def area_m2(self, kind: str, k: int) -> float:
        return self.metrics[(kind, k, "area")]

    def volume_m3(self, kind: str, k: int) -> float:
        return self.metrics[(kind, k, "volume")]

    def ratio(self, k: int, what: str = "area") -> float:
        f = self.metrics[("fixed", k, what)]
        return self.metrics[("pantilt", k, what)] / f if f > 0 else math.inf


def _grid(cfg: StudioConfig, o: CoverageOptions) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    if o.extent_mm is None:
        w, d = cfg.studio.floor_size_mm
        x0, x1, y0, y1 = -w / 2, w / 2, -d / 2, d / 2
    else:
        x0, x1, y0, y1 = o.extent_mm
    xs = np.arange(x0 + o.cell_mm / 2, x1, o.cell_mm)
    ys = np.arange(y0 + o.cell_mm / 2, y1, o.cell_mm)
    zs = np.arange(0.0, o.height_mm + 1e-9, o.dz_mm)
    return xs, ys, zs


def _fixed_counts(cams: list[_core.Camera], angles: np.ndarray, pts: np.ndarray) -> np.ndarray:
    count = np.zeros(len(pts), dtype=np.int32)
    for cam, (pan, tilt) in zip(cams, angles):
        cam.set_angles(float(pan), float(tilt))
        _, valid, in_image = cam.project(pts)
        count += np.asarray(valid).ravel() & np.asarray(in_image).ravel()
    return count


def _aim_layout(cams: list[_core.Camera], z_aim: float, r: float) -> np.ndarray | None:
    angles = []
    for cam in cams:
        c = np.asarray(cam.center)
        u = c[:2] / max(np.linalg.norm(c[:2]), 1e-9)
        target = np.array([r * u[0], r * u[1], z_aim])
        res = cam.head.aim_at(target, cam.pan, cam.tilt)
        if not res.ok:
            return None
        angles.append((res.pan, res.tilt))
    return np.asarray(angles)


def _pantilt_counts(
    cams: list[_core.Camera], pts: np.ndarray, subject_radius_mm: float
) -> np.ndarray:
    count = np.zeros(len(pts), dtype=np.int32)
    for cam in cams:
        intr = cam.intrinsics
        half_fov = math.atan(0.5 * min(intr.width, intr.height) / intr.alpha)
        min_dist = subject_radius_mm / math.tan(half_fov)
        centre = np.asarray(cam.center)
        far_enough = np.linalg.norm(pts - centre, axis=1) >= min_dist
        head = cam.head
        pan, tilt = cam.pan, cam.tilt
        for i in np.flatnonzero(far_enough):
            res = head.aim_at(pts[i], pan, tilt)
            if res.ok:
                count[i] += 1
                pan, tilt = res.pan, res.tilt  # neighbours: a good hint
    return count


def compute_coverage(
    cfg: StudioConfig,
    options: CoverageOptions | None = None,
    cameras: list[_core.Camera] | None = None,
) -> CoverageResult:
    """Coverage of the studio's cameras (default: nominal), fixed vs pan-tilt."""
    o = options or CoverageOptions()
    o.check()
    cams = cameras if cameras is not None else cfg.nominal_cameras()
    for cam, cc in zip(cams, cfg.cameras):
        cam.set_angles(*cc.home)
    xs, ys, zs = _grid(cfg, o)
    Z, Y, X = np.meshgrid(zs, ys, xs, indexing="ij")
    pts = np.ascontiguousarray(np.stack([X.ravel(), Y.ravel(), Z.ravel()], axis=1))
    shape = Z.shape
    cell_area = o.cell_mm**2
    voxel = cell_area * o.dz_mm

    def metrics(counts: np.ndarray, k: int) -> tuple[float, float]:
        seen = counts.reshape(shape) >= k
        area = seen.all(axis=0).sum() * cell_area * 1e-6  # m^2
        volume = seen.sum() * voxel * 1e-9  # m^3
        return area, volume

    # Fixed: search the common aim for each k.
    layouts = []
    for z_aim in o.aim_heights_mm:
        for r in o.aim_offsets_mm:
            a = _aim_layout(cams, z_aim, r)
            if a is not None:
                layouts.append(((z_aim, r), a, _fixed_counts(cams, a, pts)))
    if not layouts:
        raise ValueError("compute_coverage: no fixed aim layout is reachable by every camera")
    fixed_counts, fixed_angles, fixed_aim, out_metrics = {}, {}, {}, {}
    for k in o.ks:
        best = max(layouts, key=lambda L: (metrics(L[2], k)[1], metrics(L[2], k)[0]))
        fixed_aim[k], fixed_angles[k] = best[0], best[1]
        fixed_counts[k] = best[2].reshape(shape)
        out_metrics[("fixed", k, "area")], out_metrics[("fixed", k, "volume")] = metrics(best[2], k)
    pt = _pantilt_counts(cams, pts, o.subject_radius_mm)
    for k in o.ks:
        out_metrics[("pantilt", k, "area")], out_metrics[("pantilt", k, "volume")] = metrics(pt, k)
    for cam, cc in zip(cams, cfg.cameras):
        cam.set_angles(*cc.home)
    return CoverageResult(
        xs=xs,
        ys=ys,
        zs=zs,
        cell_area_mm2=cell_area,
        voxel_volume_mm3=voxel,
        fixed_counts=fixed_counts,
        fixed_angles=fixed_angles,
        fixed_aim=fixed_aim,
        pantilt_counts=pt.reshape(shape),
        camera_centres=np.array([np.asarray(c.center) for c in cams]),
        metrics=out_metrics,
    )


def format_table(res: CoverageResult, o: CoverageOptions) -> str:
    lines = [
        f"capture area: floor cells whose whole column 0..{o.height_mm:g} mm is seen; volume: "
        f"voxels {o.cell_mm:g} x {o.cell_mm:g} x {o.dz_mm:g} mm up to {o.height_mm:g} mm",
        f"{'cameras':>8} {'metric':>14} {'fixed':>10} {'pan-tilt':>10} {'ratio':>8} {'paper':>8}",
    ]
    for k in sorted(res.fixed_counts):
        for what, unit in (("area", "m^2"), ("volume", "m^3")):
            f = res.metrics[("fixed", k, what)]
            p = res.metrics[("pantilt", k, what)]
            ratio = res.ratio(k, what)
            paper = f"{PAPER_RATIO:.3f}" if what == "area" else ""
            lines.append(
                f"{'>=' + str(k):>8} {what + ' ' + unit:>14} {f:10.2f} {p:10.2f} "
                f"{ratio:8.3f} {paper:>8}"
            )
    for k in sorted(res.fixed_aim):
        z, r = res.fixed_aim[k]
        lines.append(
            f"fixed layout for >={k}: every camera aims at height {z:g} mm, {r:+g} mm "
            f"from the centre towards itself"
        )
    return "\n".join(lines)


def plot_coverage(res: CoverageResult, out_dir: str | Path, prefix: str = "coverage") -> list[Path]:
    """PNG maps (matplotlib Agg): per k, the number of cameras seeing the whole column, fixed
    next to pan-tilt, with the >= k region outlined and the cameras marked."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    paths = []
    extent = (
        res.xs[0] - (res.xs[1] - res.xs[0]) / 2,
        res.xs[-1] + (res.xs[1] - res.xs[0]) / 2,
        res.ys[0] - (res.ys[1] - res.ys[0]) / 2,
        res.ys[-1] + (res.ys[1] - res.ys[0]) / 2,
    )
    n_cams = len(res.camera_centres)
    for k in sorted(res.fixed_counts):
        fig, axes = plt.subplots(1, 2, figsize=(11, 5.2), constrained_layout=True)
        for ax, kind, counts in (
            (axes[0], "fixed", res.fixed_counts[k]),
            (axes[1], "pan-tilt", res.pantilt_counts),
        ):
            column = counts.min(axis=0)  # cameras that see the whole column
            im = ax.imshow(
                column,
                origin="lower",
                extent=extent,
                vmin=0,
                vmax=n_cams,
                cmap="viridis",
                interpolation="nearest",
            )
            if (column >= k).any() and (column < k).any():
                ax.contour(
                    res.xs,
                    res.ys,
                    (column >= k).astype(float),
                    levels=[0.5],
                    colors="w",
                    linewidths=1.5,
                )
            ax.plot(res.camera_centres[:, 0], res.camera_centres[:, 1], "r^", ms=9, label="cameras")
            key = "fixed" if kind == "fixed" else "pantilt"
            ax.set_title(
                f"{kind}: capture area (>= {k} cameras) {res.metrics[(key, k, 'area')]:.2f} m$^2$"
            )
            ax.set_xlabel("x (mm)")
            ax.set_ylabel("y (mm)")
            ax.set_aspect("equal")
            pad = 0.06 * (extent[1] - extent[0])
            ax.set_xlim(
                min(extent[0], res.camera_centres[:, 0].min()) - pad,
                max(extent[1], res.camera_centres[:, 0].max()) + pad,
            )
            ax.set_ylim(
                min(extent[2], res.camera_centres[:, 1].min()) - pad,
                max(extent[3], res.camera_centres[:, 1].max()) + pad,
            )
        fig.colorbar(im, ax=axes, shrink=0.8, label="cameras seeing the whole column")
        fig.suptitle(
            f"ptmocap coverage, >= {k} cameras: pan-tilt / fixed = {res.ratio(k):.3f} "
            f"(paper {PAPER_RATIO})"
        )
        p = out / f"{prefix}_k{k}.png"
        fig.savefig(p, dpi=90)
        plt.close(fig)
        paths.append(p)
    return paths
