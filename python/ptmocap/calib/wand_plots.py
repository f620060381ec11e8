"""Wand calibration plots (PNG, matplotlib Agg): the coverage map -- where in each camera's image
the wand was seen, and where in the volume -- and the convergence plot of the adjustment."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from .wand import WandCalibration

__all__ = ["plot_coverage", "plot_wand_convergence"]


def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def coverage_fraction(cal: WandCalibration, camera: int, cells: int = 8) -> float:
    """Fraction of a cells x cells grid of the image with at least one wand marker."""
    s = cal.sightings
    k = cal.cameras[camera].intrinsics
    px = s.pixels[s.cameras == camera].reshape(-1, 2)
    if not len(px):
        return 0.0
    h, _, _ = np.histogram2d(px[:, 0], px[:, 1], bins=cells, range=[[0, k.width], [0, k.height]])
    return float(np.mean(h > 0))


def plot_coverage(cal: WandCalibration, path: str | os.PathLike, cells: int = 16) -> Path:
    """One image-plane density map per camera (wand markers per cell, cells x cells) and the
    wand's middle seen from above in the world."""
    plt = _plt()
    C = len(cal.cameras)
    cols = min(4, C + 1)
    rows = (C + 1 + cols - 1) // cols
    fig, axes = plt.subplots(rows, cols, figsize=(3.2 * cols, 3.0 * rows), squeeze=False)
    s = cal.sightings
    for c, cam in enumerate(cal.cameras):
        ax = axes[c // cols][c % cols]
        k = cam.intrinsics
        px = s.pixels[s.cameras == c].reshape(-1, 2)
        h, _, _ = np.histogram2d(
            px[:, 0], px[:, 1], bins=cells, range=[[0, k.width], [0, k.height]]
        )
        im = ax.imshow(h.T, origin="upper", extent=[0, k.width, k.height, 0], cmap="viridis")
        ax.set_title(f"{cam.id}: {coverage_fraction(cal, c):.0%} of 8x8 cells", fontsize=9)
        ax.set_xticks([])
        ax.set_yticks([])
        fig.colorbar(im, ax=ax, fraction=0.046, pad=0.04)
    ax = axes[C // cols][C % cols]
    w = np.asarray(cal.summary.wand_points) + 0.5 * cal.wand.length_mm * np.asarray(
        cal.summary.wand_directions
    )
    if cal.floor is not None and len(w):
        R, t = cal.floor.rotation, cal.floor.translation
        w = w @ R.T + t
    if len(w):
        ax.scatter(w[:, 0], w[:, 1], s=2, c=w[:, 2], cmap="plasma")
    for cam in cal.cameras:
        ax.plot(cam.center[0], cam.center[1], "k^")
        ax.annotate(cam.id, cam.center[:2], fontsize=7)
    ax.set_aspect("equal")
    ax.set_title("wand middle, top view (colour = height)", fontsize=9)
    for j in range(C + 1, rows * cols):
        axes[j // cols][j % cols].axis("off")
    fig.tight_layout()
    out = Path(path)
    fig.savefig(out, dpi=100)
    plt.close(fig)
    return out


def plot_wand_convergence(cal: WandCalibration, path: str | os.PathLike) -> Path:
    """Cost (0.5 sum of the Huber-weighted squared residuals) per LM iteration, both stages; the
    dashed line marks the fine stage (outliers dropped, 1 px Huber)."""
    plt = _plt()
    s = cal.summary
    cost = np.asarray(s.cost_per_iteration)
    fig, ax = plt.subplots(figsize=(6, 4))
    ax.semilogy(np.arange(len(cost)), np.maximum(cost, 1e-12), marker=".")
    ax.axvline(s.first_fine_iteration, color="k", ls="--", lw=0.7, label="fine stage")
    ax.set_xlabel("iteration (both LM stages)")
    ax.set_ylabel("cost")
    ax.set_title(f"Wand bundle adjustment: RMS {s.rms_px:.3f} px")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend()
    fig.tight_layout()
    out = Path(path)
    fig.savefig(out, dpi=110)
    plt.close(fig)
    return out
