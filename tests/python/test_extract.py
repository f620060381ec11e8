"""ptmocap.extract: the Python face of the C++ marker extractor."""

from __future__ import annotations

import numpy as np
import pytest

from ptmocap import extract as ex


def render(disks, shape=(256, 320), background=8.0, sigma=2.0, seed=0, ss=8):
    """Anti-aliased disks (exact coverage by ss x ss supersampling) + seeded Gaussian noise."""
    h, w = shape
    img = np.full(shape, background)
    offs = (np.arange(ss) + 0.5) / ss - 0.5
    for x, y, r, a in disks:
        x0, x1 = max(0, int(np.floor(x - r - 1))), min(w - 1, int(np.ceil(x + r + 1)))
        y0, y1 = max(0, int(np.floor(y - r - 1))), min(h - 1, int(np.ceil(y + r + 1)))
        ys, xs = np.mgrid[y0:y1 + 1, x0:x1 + 1]
        sx = xs[..., None, None] + offs[None, None, None, :] - x
        sy = ys[..., None, None] + offs[None, None, :, None] - y
        cov = ((sx ** 2 + sy ** 2) <= r * r).mean(axis=(2, 3))
        img[y0:y1 + 1, x0:x1 + 1] += a * cov
    rng = np.random.default_rng(seed)
    img = img + rng.normal(0, sigma, shape)
    return np.clip(np.rint(img), 0, 255).astype(np.uint8)


class TestSmoke:
    def test_finds_disks_with_subpixel_accuracy(self):
        rng = np.random.default_rng(1)
        truth = []
        for i in range(12):
            truth.append((30 + 25 * (i % 4) + rng.uniform(0, 1), 40 + 60 * (i // 4) + rng.uniform(0, 1),
                          rng.uniform(1.5, 5.0), 150.0))
        img = render(truth)
        blobs = ex.MarkerExtractor().extract(img)
        assert len(blobs) == 12
        t = np.array([(x, y) for x, y, _, _ in truth])
        d = np.linalg.norm(blobs.xy[:, None] - t[None], axis=2)
        assert d.min(axis=1).max() < 0.1
        assert blobs.area_px.dtype == np.int32 and blobs.bbox.shape == (12, 4)
        assert (blobs.roundness > 0.7).all() and np.allclose(blobs.elongation * blobs.roundness, 1)

    def test_strided_view_gives_offset_coordinates(self):
        img = render([(100.3, 80.7, 3.0, 150.0)])
        # Fixed threshold and background: the adaptive estimate would sample other pixels.
        full = ex.MarkerExtractor(threshold=40, background_dn=8.0).extract(img)
        crop = ex.MarkerExtractor(threshold=40, background_dn=8.0).extract(img[50:150, 60:200])
        assert not img[50:150, 60:200].flags.c_contiguous  # rows strided by 320
        np.testing.assert_allclose(crop.xy, full.xy - [60, 50], atol=1e-9)

    def test_noise_alone_gives_no_blobs(self):
        e = ex.MarkerExtractor()
        for seed in range(5):
            assert len(e.extract(render([], seed=seed))) == 0
        assert e.last_summary["noise_dn"] == pytest.approx(2.0, abs=0.4)

    def test_fixed_threshold_and_filters(self):
        img = np.zeros((64, 64), np.uint8)
        img[10, 10] = 200  # one pixel
        img[30:33, 30:33] = 200  # 9 pixels
        assert len(ex.extract_blobs(img, threshold=100)) == 2
        assert len(ex.extract_blobs(img, threshold=100, min_area_px=2)) == 1
        assert len(ex.extract_blobs(img, threshold=250)) == 0

    def test_roi_mask(self):
        img = render([(60, 60, 3, 150), (200, 60, 3, 150)])
        mask = np.zeros_like(img)
        mask[:, :128] = 1
        blobs = ex.MarkerExtractor(roi_mask=mask).extract(img)
        assert len(blobs) == 1 and blobs.xy[0, 0] == pytest.approx(60, abs=0.1)

    def test_flags(self):
        img = render([(1.0, 100, 4, 150), (150, 100, 4, 400)])
        blobs = ex.MarkerExtractor().extract(img)
        by_x = blobs.flags[np.argsort(blobs.xy[:, 0])]
        assert by_x[0] & ex.BLOB_TOUCHES_BORDER
        assert by_x[1] & ex.BLOB_SATURATED

    def test_merged_pair_is_flagged(self):
        img = render([(100, 100, 4, 150), (108.3, 100, 4, 150)])
        blobs = ex.MarkerExtractor().extract(img)
        assert all(f & ex.BLOB_MERGED for f in blobs.flags)
        assert len(blobs) == 2  # split at the valley


class TestErrors:
    def test_bad_images(self):
        e = ex.MarkerExtractor()
        with pytest.raises(ValueError, match="uint8"):
            e.extract(np.zeros((10, 10), np.float32))
        with pytest.raises(ValueError, match="2-D"):
            e.extract(np.zeros((10, 10, 3), np.uint8))

    def test_roi_of_wrong_size(self):
        e = ex.MarkerExtractor(roi_mask=np.ones((10, 10), np.uint8))
        with pytest.raises(ValueError, match="roi_mask"):
            e.extract(np.zeros((20, 20), np.uint8))

    def test_bad_options(self):
        with pytest.raises(ValueError, match="no field 'bogus'"):
            ex.MarkerExtractor(bogus=1)
        with pytest.raises(ValueError, match="min_area_px"):
            ex.MarkerExtractor(min_area_px=0)
        with pytest.raises(ValueError, match="threshold"):
            ex.MarkerExtractor(threshold="high")

    def test_background_estimate(self):
        level, noise = ex.estimate_background(render([], background=20.0, sigma=3.0))
        assert level == pytest.approx(20.0, abs=0.5) and noise == pytest.approx(3.0, abs=0.5)
