#include "ptm/sim/render.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace ptm::sim {

bool RenderOptions::Check(std::string* why) const {
  auto fail = [&](const std::string& m) {
    if (why) *why = "RenderOptions." + m;
    return false;
  };
  if (!(background_dn >= 0.0 && background_dn <= 255.0))
    return fail("background_dn must be in [0, 255], got " + std::to_string(background_dn));
  if (!(read_noise_dn >= 0.0 && read_noise_dn <= 64.0))
    return fail("read_noise_dn must be in [0, 64], got " + std::to_string(read_noise_dn));
  if (!(edge_width_px >= 0.0 && edge_width_px <= 10.0))
    return fail("edge_width_px must be in [0, 10], got " + std::to_string(edge_width_px));
  if (edge_steps < 1 || edge_steps > 16)
    return fail("edge_steps must be in [1, 16], got " + std::to_string(edge_steps));
  if (motion_blur_samples < 1 || motion_blur_samples > 64)
    return fail("motion_blur_samples must be in [1, 64], got " +
                std::to_string(motion_blur_samples));
  if (!(hot_pixel_fraction >= 0.0 && hot_pixel_fraction <= 0.01))
    return fail("hot_pixel_fraction must be in [0, 0.01], got " +
                std::to_string(hot_pixel_fraction));
  if (!(hot_pixel_dn >= 0.0 && hot_pixel_dn <= 255.0))
    return fail("hot_pixel_dn must be in [0, 255], got " + std::to_string(hot_pixel_dn));
  return true;
}

namespace {

// Integral of sqrt(r^2 - x^2) dx from 0 to x, |x| <= r.
inline double HalfChordIntegral(double r, double x) {
  const double s = std::clamp(x / r, -1.0, 1.0);
  return 0.5 * (x * std::sqrt(std::max(0.0, r * r - x * x)) + r * r * std::asin(s));
}

}  // namespace

double CircleRectArea(double r, double x0, double x1, double y0, double y1) {
  if (r <= 0.0) return 0.0;
  x0 = std::max(x0, -r);
  x1 = std::min(x1, r);
  if (x0 >= x1 || y0 >= y1 || y0 >= r || y1 <= -r) return 0.0;
  // Breakpoints where the circle crosses y = y0 or y = y1; between them the integrand
  // min(y1, h) - max(y0, -h), h = sqrt(r^2 - x^2), has one closed form.
  double bp[6];
  int n = 0;
  bp[n++] = x0;
  for (double y : {y0, y1}) {
    if (std::abs(y) < r) {
      const double s = std::sqrt(r * r - y * y);
      if (-s > x0 && -s < x1) bp[n++] = -s;
      if (s > x0 && s < x1) bp[n++] = s;
    }
  }
  bp[n++] = x1;
  for (int i = 1; i < n; ++i)  // insertion sort of <= 6 values
    for (int j = i; j > 0 && bp[j - 1] > bp[j]; --j) std::swap(bp[j - 1], bp[j]);
  double area = 0.0;
  for (int i = 0; i + 1 < n; ++i) {
    const double a = bp[i], b = bp[i + 1];
    if (b <= a) continue;
    const double m = 0.5 * (a + b);
    const double hm = std::sqrt(std::max(0.0, r * r - m * m));
    const bool top_is_line = y1 < hm;
    const bool bot_is_line = y0 > -hm;
    const double top = top_is_line ? y1 : hm;
    const double bot = bot_is_line ? y0 : -hm;
    if (top <= bot) continue;
    const double chord = HalfChordIntegral(r, b) - HalfChordIntegral(r, a);
    area += (top_is_line ? y1 * (b - a) : chord) - (bot_is_line ? y0 * (b - a) : -chord);
  }
  return area;
}

void AccumulateDiskCoverage(double r, double cu, double cv, int x0, int y0, int bw, int bh,
                            double weight, float* cov) {
  if (r <= 0.0 || bw <= 0 || bh <= 0) return;
  const double r2 = r * r;
  thread_local std::vector<double> xs, hx, ys, sy, hy;
  xs.resize(bw + 1);
  hx.resize(bw + 1);
  ys.resize(bh + 1);
  sy.resize(bh + 1);
  hy.resize(bh + 1);
  for (int i = 0; i <= bw; ++i) {
    xs[i] = x0 + i - 0.5 - cu;
    hx[i] = HalfChordIntegral(r, std::clamp(xs[i], -r, r));
  }
  for (int j = 0; j <= bh; ++j) {
    ys[j] = y0 + j - 0.5 - cv;
    const double a = std::abs(ys[j]);
    sy[j] = a < r ? std::sqrt(r2 - ys[j] * ys[j]) : -1.0;
    hy[j] = a < r ? HalfChordIntegral(r, sy[j]) : 0.0;
  }
  for (int j = 0; j < bh; ++j) {
    const double ya = ys[j], yb = ys[j + 1];
    if (ya >= r || yb <= -r) continue;
    const double ny = ya > 0.0 ? ya : (yb < 0.0 ? yb : 0.0);
    if (ny * ny >= r2) continue;
    const double fy = std::max(ya * ya, yb * yb);
    float* row = cov + static_cast<size_t>(j) * bw;
    for (int i = 0; i < bw; ++i) {
      const double xa_raw = xs[i], xb_raw = xs[i + 1];
      const double nx = xa_raw > 0.0 ? xa_raw : (xb_raw < 0.0 ? xb_raw : 0.0);
      if (nx * nx + ny * ny >= r2) continue;
      if (std::max(xa_raw * xa_raw, xb_raw * xb_raw) + fy <= r2) {
        row[i] += static_cast<float>(weight);
        continue;
      }
      const double xa = std::max(xa_raw, -r), xb = std::min(xb_raw, r);
      // Breakpoints (x, H(x)) in [xa, xb]: the ends and where the circle crosses y = ya, yb.
      double bx[6], bh_[6];
      int n = 0;
      bx[n] = xa;
      bh_[n++] = hx[i];
      for (int k = 0; k < 2; ++k) {
        const double s = sy[j + k];
        if (s <= 0.0) continue;
        if (-s > xa && -s < xb) {
          bx[n] = -s;
          bh_[n++] = -hy[j + k];
        }
        if (s > xa && s < xb) {
          bx[n] = s;
          bh_[n++] = hy[j + k];
        }
      }
      bx[n] = xb;
      bh_[n++] = hx[i + 1];
      for (int p = 1; p < n; ++p)
        for (int q = p; q > 0 && bx[q - 1] > bx[q]; --q) {
          std::swap(bx[q - 1], bx[q]);
          std::swap(bh_[q - 1], bh_[q]);
        }
      double area = 0.0;
      for (int p = 0; p + 1 < n; ++p) {
        const double a = bx[p], b = bx[p + 1];
        if (b <= a) continue;
        const double m = 0.5 * (a + b);
        const double h2 = r2 - m * m;                                         // h(m)^2
        const bool top_line = yb < 0.0 || yb * yb < h2;                       // yb < h(m)
        const bool bot_line = ya > 0.0 || ya * ya < h2;                       // ya > -h(m)
        if (top_line && !bot_line && !(yb >= 0.0 || yb * yb < h2)) continue;  // yb <= -h
        if (!top_line && bot_line && !(ya <= 0.0 || ya * ya < h2)) continue;  // ya >= h
        const double chord = bh_[p + 1] - bh_[p];
        area += (top_line ? yb * (b - a) : chord) - (bot_line ? ya * (b - a) : -chord);
      }
      row[i] += static_cast<float>(weight * area);
    }
  }
}

ImageRenderer::ImageRenderer(int width, int height, const RenderOptions& options,
                             uint64_t camera_seed)
    : width_(width),
      height_(height),
      options_(options),
      noise_(options.background_dn, options.read_noise_dn) {
  std::string why;
  if (!options.Check(&why)) throw std::invalid_argument("ImageRenderer: " + why);
  if (width <= 0 || height <= 0 || width > 16384 || height > 16384)
    throw std::invalid_argument("ImageRenderer: image size " + std::to_string(width) + "x" +
                                std::to_string(height) + " is not usable");
  signal_.assign(static_cast<size_t>(width) * height, 0.0f);
  const int64_t num_pixels = static_cast<int64_t>(width) * height;
  const int64_t num_hot = std::llround(options.hot_pixel_fraction * num_pixels);
  Xorshift64Star rng(StreamSeed(camera_seed, 0x407));
  for (int64_t i = 0; i < num_hot; ++i)
    hot_pixels_.push_back(static_cast<int32_t>(rng.Next() % static_cast<uint64_t>(num_pixels)));
  std::sort(hot_pixels_.begin(), hot_pixels_.end());
  hot_pixels_.erase(std::unique(hot_pixels_.begin(), hot_pixels_.end()), hot_pixels_.end());
}

void ImageRenderer::Accumulate(const Disk& disk) {
  const int steps = options_.edge_steps;
  const int samples = options_.motion_blur_samples;
  const double w = options_.edge_width_px;
  const double r_out = disk.radius_px + 0.5 * w;
  if (!(r_out > 0.0) || !(disk.peak_dn > 0.0)) return;
  const bool moving = disk.u0 != disk.u1 || disk.v0 != disk.v1;
  const int num_samples = moving ? samples : 1;
  // Bounding box of every sample's outer disk, clipped to the image.
  const double umin = std::min(disk.u0, disk.u1) - r_out, umax = std::max(disk.u0, disk.u1) + r_out;
  const double vmin = std::min(disk.v0, disk.v1) - r_out, vmax = std::max(disk.v0, disk.v1) + r_out;
  if (!(umax >= -0.5 && vmax >= -0.5 && umin <= width_ - 0.5 && vmin <= height_ - 0.5)) return;
  // Clamp before converting: a far-off (or NaN) extent must not overflow the int cast.
  auto to_int = [](double v, int lo, int hi) {
    return static_cast<int>(std::clamp(v, static_cast<double>(lo), static_cast<double>(hi)));
  };
  Box box;
  box.x0 = to_int(std::floor(umin + 0.5), 0, width_ - 1);
  box.y0 = to_int(std::floor(vmin + 0.5), 0, height_ - 1);
  box.x1 = to_int(std::ceil(umax - 0.5), 0, width_ - 1);
  box.y1 = to_int(std::ceil(vmax - 0.5), 0, height_ - 1);
  if (!(std::isfinite(umin) && std::isfinite(umax) && std::isfinite(vmin) && std::isfinite(vmax)))
    return;
  if (box.x1 < box.x0 || box.y1 < box.y0) return;
  const int bw = box.x1 - box.x0 + 1, bh = box.y1 - box.y0 + 1;
  coverage_.assign(static_cast<size_t>(bw) * bh, 0.0f);
  const double weight = 1.0 / (static_cast<double>(steps) * num_samples);
  for (int s = 0; s < num_samples; ++s) {
    const double f = moving ? (s + 0.5) / num_samples : 0.0;
    const double cu = disk.u0 + f * (disk.u1 - disk.u0);
    const double cv = disk.v0 + f * (disk.v1 - disk.v0);
    for (int k = 0; k < steps; ++k) {
      const double r = disk.radius_px + w * ((k + 0.5) / steps - 0.5);
      if (r <= 0.0) continue;
      AccumulateDiskCoverage(r, cu, cv, box.x0, box.y0, bw, bh, weight, coverage_.data());
    }
  }
  const float peak = static_cast<float>(disk.peak_dn);
  for (int y = box.y0; y <= box.y1; ++y) {
    const float* cov = &coverage_[static_cast<size_t>(y - box.y0) * bw];
    float* out = &signal_[static_cast<size_t>(y) * width_];
    for (int x = box.x0; x <= box.x1; ++x) {
      const float a = std::min(1.0f, cov[x - box.x0]);
      if (a > 0.0f) out[x] = (1.0f - a) * out[x] + a * peak;
    }
  }
  boxes_.push_back(box);
}

void ImageRenderer::Render(const std::vector<Disk>& disks, uint64_t noise_seed, uint8_t* image) {
  const int64_t n = static_cast<int64_t>(width_) * height_;
  noise_.Fill(noise_seed, image, n);
  const uint8_t hot = static_cast<uint8_t>(std::lround(options_.hot_pixel_dn));
  for (int32_t i : hot_pixels_) image[i] = std::max(image[i], hot);
  order_.clear();
  for (const Disk& d : disks) order_.push_back(&d);
  std::stable_sort(order_.begin(), order_.end(),
                   [](const Disk* a, const Disk* b) { return a->depth_mm > b->depth_mm; });
  boxes_.clear();
  for (const Disk* d : order_) Accumulate(*d);
  // Sensor: dark sample + signal, rounded and clipped. A pixel in several boxes is written once
  // (its scratch is zeroed when first written).
  for (const Box& b : boxes_) {
    for (int y = b.y0; y <= b.y1; ++y) {
      float* sig = &signal_[static_cast<size_t>(y) * width_];
      uint8_t* px = &image[static_cast<size_t>(y) * width_];
      for (int x = b.x0; x <= b.x1; ++x) {
        if (sig[x] == 0.0f) continue;
        const float v = static_cast<float>(px[x]) + sig[x];
        px[x] = static_cast<uint8_t>(std::min(255.0f, std::nearbyint(v)));
        sig[x] = 0.0f;
      }
    }
  }
}

}  // namespace ptm::sim
