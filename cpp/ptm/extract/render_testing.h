// Test and benchmark helper: renders anti-aliased bright disks on a dark 8-bit image.
// Each pixel's coverage is the exact fraction of its area inside the disk up to the supersampling
// (S x S points per pixel), so the renderer's truth is the disk centre. Header-only; not part of
// the library's API.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <random>
#include <vector>

namespace ptm::testing {

struct Disk {
  double x, y;        // centre, px (pixel centres at integers)
  double radius_px;   // radius, px
  double amplitude;   // DN above the background at full coverage
};

// Image with `stride` >= width; background + disks + Gaussian noise (sigma_dn), rounded and
// clipped to [0, 255]. Deterministic for a given seed.
inline std::vector<uint8_t> RenderDisks(int width, int height, int stride,
                                        const std::vector<Disk>& disks, double background_dn,
                                        double sigma_dn, uint32_t seed, int supersample = 16) {
  std::vector<double> img(static_cast<size_t>(width) * height, background_dn);
  const int S = supersample;
  for (const Disk& d : disks) {
    const int x0 = std::max(0, static_cast<int>(std::floor(d.x - d.radius_px - 1)));
    const int x1 = std::min(width - 1, static_cast<int>(std::ceil(d.x + d.radius_px + 1)));
    const int y0 = std::max(0, static_cast<int>(std::floor(d.y - d.radius_px - 1)));
    const int y1 = std::min(height - 1, static_cast<int>(std::ceil(d.y + d.radius_px + 1)));
    const double r2 = d.radius_px * d.radius_px;
    for (int y = y0; y <= y1; ++y) {
      for (int x = x0; x <= x1; ++x) {
        int inside = 0;
        for (int j = 0; j < S; ++j) {
          const double py = y - 0.5 + (j + 0.5) / S - d.y;
          for (int i = 0; i < S; ++i) {
            const double px = x - 0.5 + (i + 0.5) / S - d.x;
            inside += px * px + py * py <= r2;
          }
        }
        img[static_cast<size_t>(y) * width + x] += d.amplitude * inside / (S * S);
      }
    }
  }
  std::mt19937 rng(seed);
  std::normal_distribution<double> noise(0.0, sigma_dn);
  std::vector<uint8_t> out(static_cast<size_t>(stride) * height, 0);
  for (int y = 0; y < height; ++y) {
    for (int x = 0; x < width; ++x) {
      const double v = img[static_cast<size_t>(y) * width + x] + (sigma_dn > 0 ? noise(rng) : 0.0);
      out[static_cast<size_t>(y) * stride + x] =
          static_cast<uint8_t>(std::clamp(std::lround(v), 0L, 255L));
    }
  }
  return out;
}

// `count` non-overlapping disks with diameters in [min_d, max_d] px, at least `gap_px` apart and
// `margin_px` from the border.
inline std::vector<Disk> RandomDisks(int width, int height, int count, double min_d, double max_d,
                                     double amplitude, uint32_t seed, double gap_px = 4,
                                     double margin_px = 8) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> ux(margin_px, width - 1 - margin_px);
  std::uniform_real_distribution<double> uy(margin_px, height - 1 - margin_px);
  std::uniform_real_distribution<double> ud(min_d, max_d);
  std::vector<Disk> disks;
  for (int tries = 0; static_cast<int>(disks.size()) < count && tries < 100000; ++tries) {
    Disk d{ux(rng), uy(rng), 0.5 * ud(rng), amplitude};
    bool ok = true;
    for (const Disk& o : disks) {
      if (std::hypot(d.x - o.x, d.y - o.y) < d.radius_px + o.radius_px + gap_px) {
        ok = false;
        break;
      }
    }
    if (ok) disks.push_back(d);
  }
  return disks;
}

}  // namespace ptm::testing
