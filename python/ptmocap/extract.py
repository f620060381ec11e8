"""Marker extraction: 8-bit camera images -> sub-pixel blob centroids.

A thin layer over ``ptmocap._core.MarkerExtractor`` (``cpp/ptm/extract``, see
``docs/reconstruction.md`` for the method). Coordinates are pixels with pixel centres at
integers, x right, y down (the geometry core's convention).

Example::

    from ptmocap.extract import MarkerExtractor
    ex = MarkerExtractor()                 # adaptive threshold from the background
    blobs = ex.extract(image)              # image: (H, W) uint8, rows may be strided
    blobs.xy                               # (N, 2) float64 px
    ex.last_summary["threshold_dn"]
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Optional, Union

import numpy as np

from . import _core

__all__ = [
    "BLOB_MERGED",
    "BLOB_SATURATED",
    "BLOB_SPLIT",
    "BLOB_TOUCHES_BORDER",
    "BLOB_TOUCHES_ROI",
    "Blobs",
    "MarkerExtractor",
    "estimate_background",
    "extract_blobs",
    "make_options",
]

BLOB_TOUCHES_BORDER = int(_core.BLOB_TOUCHES_BORDER)
BLOB_SATURATED = int(_core.BLOB_SATURATED)
BLOB_MERGED = int(_core.BLOB_MERGED)
BLOB_SPLIT = int(_core.BLOB_SPLIT)
BLOB_TOUCHES_ROI = int(_core.BLOB_TOUCHES_ROI)


@dataclass
class Blobs:
    """The blobs of one image (N rows).

    Attributes
    ----------
    xy : (N, 2) float64, px
        Intensity-weighted, background-subtracted centroid.
    area_px : (N,) int32
        Pixels at or above the threshold.
    bbox : (N, 4) int32
        ``x_min, y_min, x_max, y_max`` of those pixels (inclusive).
    peak_dn : (N,) int32
    sum_dn : (N,) float64
        Background-subtracted signal in the centroid window.
    roundness, elongation : (N,) float64
        ``sqrt(l_min / l_max)`` of the binary second moments and its inverse.
    flags : (N,) uint32
        ``BLOB_*`` bits.
    """

    xy: np.ndarray
    area_px: np.ndarray
    bbox: np.ndarray
    peak_dn: np.ndarray
    sum_dn: np.ndarray
    roundness: np.ndarray
    elongation: np.ndarray
    flags: np.ndarray

    def __len__(self) -> int:
        return int(self.xy.shape[0])


def make_options(threshold: Union[str, int] = "adaptive", **fields: Any) -> _core.ExtractOptions:
    """``ExtractOptions`` from keyword fields; ``threshold`` is ``"adaptive"`` or a DN value.

    Unknown field names and invalid values raise ``ValueError`` naming them.
    """
    o = _core.ExtractOptions()
    if threshold == "adaptive":
        o.threshold_mode = _core.ThresholdMode.ADAPTIVE
    else:
        try:
            dn = int(threshold)
        except (TypeError, ValueError):
            raise ValueError(f"threshold must be 'adaptive' or a DN value, got {threshold!r}") from None
        o.threshold_mode = _core.ThresholdMode.FIXED
        o.threshold_dn = dn
    for k, v in fields.items():
        if k.startswith("_") or not hasattr(o, k) or k in ("check",):
            raise ValueError(f"ExtractOptions has no field '{k}'")
        setattr(o, k, v)
    o.check()  # ValueError naming the field
    return o


class MarkerExtractor:
    """Per-camera extractor (keeps the running background estimate); not thread-safe.

    Parameters
    ----------
    threshold : "adaptive" or int
        Adaptive: background + max(k sigma, min_contrast_dn) per frame; int: fixed DN.
    roi_mask : (H, W) array, optional
        Nonzero = inside the region of interest; must match the image size.
    **fields
        Any ``ExtractOptions`` field, e.g. ``min_area_px=2``, ``max_elongation=3.0``.
    """

    def __init__(self, threshold: Union[str, int] = "adaptive",
                 roi_mask: Optional[np.ndarray] = None, **fields: Any) -> None:
        self.options = make_options(threshold, **fields)
        mask = None if roi_mask is None else np.ascontiguousarray(roi_mask, dtype=np.uint8)
        self._ex = _core.MarkerExtractor(self.options, mask)
        self.last_summary: dict = {}

    def reset(self) -> None:
        """Forgets the running background estimate."""
        self._ex.reset()

    def extract(self, image: np.ndarray) -> Blobs:
        """Blobs of one (H, W) uint8 image; raises ``ValueError`` on a bad image or ROI size."""
        img = np.asarray(image)
        if img.dtype != np.uint8:
            raise ValueError(f"image must be uint8, got {img.dtype}")
        if img.ndim != 2:
            raise ValueError(f"image must be 2-D (H, W), got shape {img.shape}")
        if img.strides[1] != 1:
            img = np.ascontiguousarray(img)
        arrays, summary = self._ex.extract(img)
        self.last_summary = summary
        if not summary["ok"]:
            raise ValueError(f"extraction failed: {summary['message']}")
        return Blobs(**arrays)


def extract_blobs(image: np.ndarray, threshold: Union[str, int] = "adaptive", **fields: Any) -> Blobs:
    """One-shot :class:`MarkerExtractor` ``(threshold, **fields).extract(image)``."""
    return MarkerExtractor(threshold, **fields).extract(image)


def estimate_background(image: np.ndarray, row_step: int = 16, col_step: int = 8) -> tuple[float, float]:
    """(level_dn, noise_dn): median and 84-50 percentile spread of a sparse pixel sample."""
    return tuple(_core.estimate_background(np.ascontiguousarray(image, dtype=np.uint8), row_step, col_step))
