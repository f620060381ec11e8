"""Calibration plots (PNG, matplotlib Agg): the convergence plot -- cost against iteration like
the paper's Fig. 15 -- and a residual map per camera."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from .pipeline import CameraCalibration

__all__ = ["plot_convergence", "plot_residual_map"]


def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def plot_convergence(cals: list[CameraCalibration], path: str | os.PathLike) -> Path:
    """Robust cost and plain RMS (px) against LM iteration for every camera, log scale; the
    dashed line marks where the fine (robust) stage starts."""
    plt = _plt()
    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(11, 4.2))
    for c in cals:
        s = c.summary
        cost = np.asarray(s.cost_per_iteration)
        rms = np.asarray(s.rms_per_iteration_px)
        it = np.arange(len(cost))
        (line,) = ax1.semilogy(it, np.maximum(cost, 1e-12), marker=".", label=c.camera_id)
        ax1.axvline(s.first_fine_iteration, color=line.get_color(), ls="--", lw=0.6)
        ax2.semilogy(it, rms, marker=".", color=line.get_color(), label=c.camera_id)
    ax1.set_xlabel("iteration (both LM stages)")
    ax1.set_ylabel("cost J (robust, 0.5 sum rho(r^2))")
    ax1.set_title("Criterion value (cf. paper Fig. 15)")
    ax2.set_xlabel("iteration")
    ax2.set_ylabel("reprojection RMS per coordinate [px]")
    ax2.axhline(0.1, color="k", lw=0.6, ls=":", label="0.1 px noise")
    ax2.set_title("Reprojection RMS")
    for ax in (ax1, ax2):
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=8)
    fig.tight_layout()
    out = Path(path)
    fig.savefig(out, dpi=110)
    plt.close(fig)
    return out


def plot_residual_map(cal: CameraCalibration, path: str | os.PathLike,
                      scale: float = 100.0) -> Path:
    """Residual vectors (observed -> predicted, magnified ``scale`` x) at the observed pixels;
    outliers in red; image frame drawn."""
    plt = _plt()
    s = cal.summary
    px = cal.observations.pixels
    r = np.asarray(s.residuals_px)
    inl = np.asarray(s.inlier, dtype=bool)
    fig, (ax, axh) = plt.subplots(1, 2, figsize=(11, 5), gridspec_kw={"width_ratios": [1.4, 1]})
    w, h = s.intrinsics.width, s.intrinsics.height
    ax.plot([0, w, w, 0, 0], [0, 0, h, h, 0], "k-", lw=0.6)
    if inl.any():
        ax.quiver(px[inl, 0], px[inl, 1], r[inl, 0], r[inl, 1], angles="xy", scale_units="xy",
                  scale=1.0 / scale, width=0.002, color="tab:blue")
    if (~inl).any():
        ax.scatter(px[~inl, 0], px[~inl, 1], s=12, c="tab:red", label="outliers")
        ax.legend(fontsize=8, loc="upper right")
    ax.set_xlim(-10, w + 10)
    ax.set_ylim(h + 10, -10)
    ax.set_aspect("equal")
    ax.set_title(f"{cal.camera_id}: residuals x{scale:g} (RMS {s.rms_px:.3f} px)")
    ax.set_xlabel("u [px]")
    ax.set_ylabel("v [px]")
    norm = np.linalg.norm(r[inl], axis=1) if inl.any() else np.zeros(0)
    axh.hist(norm, bins=40, color="tab:blue")
    axh.set_xlabel("|residual| [px] (inliers)")
    axh.set_ylabel("observations")
    axh.set_title(f"{s.num_inliers}/{s.num_observations} inliers")
    fig.tight_layout()
    out = Path(path)
    fig.savefig(out, dpi=110)
    plt.close(fig)
    return out
