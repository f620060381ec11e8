#include "ptm/sim/render.h"

#include <gtest/gtest.h>

#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <numeric>
#include <vector>

namespace ptm::sim {
namespace {

// Reference area by midpoint integration of the chord over x (1e5 steps).
double NumericCircleRectArea(double r, double x0, double x1, double y0, double y1) {
  const int n = 100000;
  double sum = 0.0;
  for (int i = 0; i < n; ++i) {
    const double x = x0 + (i + 0.5) * (x1 - x0) / n;
    if (std::abs(x) >= r) continue;
    const double h = std::sqrt(r * r - x * x);
    sum += std::max(0.0, std::min(y1, h) - std::max(y0, -h));
  }
  return sum * (x1 - x0) / n;
}

TEST(CircleRectArea, WholeDiskAndHalves) {
  EXPECT_NEAR(CircleRectArea(2.0, -5, 5, -5, 5), M_PI * 4.0, 1e-12);
  EXPECT_NEAR(CircleRectArea(2.0, 0, 5, -5, 5), M_PI * 2.0, 1e-12);
  EXPECT_NEAR(CircleRectArea(2.0, 0, 5, 0, 5), M_PI, 1e-12);
  EXPECT_NEAR(CircleRectArea(2.0, -0.5, 0.5, -0.5, 0.5), 1.0, 1e-12);  // square inside
  EXPECT_EQ(CircleRectArea(1.0, 1.0, 2.0, -1, 1), 0.0);
  EXPECT_EQ(CircleRectArea(1.0, 0.8, 2.0, 0.8, 2.0), 0.0);  // corner outside the disk
}

TEST(CircleRectArea, MatchesNumericIntegration) {
  Xorshift64Star rng(7);
  for (int t = 0; t < 300; ++t) {
    const double r = 0.2 + 3.0 * rng.Uniform();
    const double x0 = -4 + 8 * rng.Uniform(), y0 = -4 + 8 * rng.Uniform();
    const double x1 = x0 + 0.05 + 2 * rng.Uniform(), y1 = y0 + 0.05 + 2 * rng.Uniform();
    EXPECT_NEAR(CircleRectArea(r, x0, x1, y0, y1), NumericCircleRectArea(r, x0, x1, y0, y1), 2e-6)
        << "r=" << r << " x=[" << x0 << "," << x1 << "] y=[" << y0 << "," << y1 << "]";
  }
}

TEST(CircleRectArea, PixelGridPartitionsTheDisk) {
  const double r = 1.37, cu = 0.31, cv = -0.22;
  double sum = 0.0;
  for (int y = -3; y <= 3; ++y)
    for (int x = -3; x <= 3; ++x)
      sum += CircleRectArea(r, x - 0.5 - cu, x + 0.5 - cu, y - 0.5 - cv, y + 0.5 - cv);
  EXPECT_NEAR(sum, M_PI * r * r, 1e-12);
}

TEST(AccumulateDiskCoverage, EqualsCircleRectAreaPerPixel) {
  Xorshift64Star rng(21);
  for (int t = 0; t < 200; ++t) {
    const double r = 0.1 + 4.0 * rng.Uniform();
    const double cu = 10 * rng.Uniform(), cv = 10 * rng.Uniform();
    const int x0 = static_cast<int>(cu - r) - 1 - static_cast<int>(2 * rng.Uniform());
    const int y0 = static_cast<int>(cv - r) - 1;
    const int bw = static_cast<int>(2 * r) + 3, bh = static_cast<int>(2 * r) + 2;
    std::vector<float> cov(bw * bh, 0.0f);
    AccumulateDiskCoverage(r, cu, cv, x0, y0, bw, bh, 1.0, cov.data());
    double sum = 0.0;
    for (int j = 0; j < bh; ++j)
      for (int i = 0; i < bw; ++i) {
        const double x = x0 + i - cu, y = y0 + j - cv;
        const double ref = CircleRectArea(r, x - 0.5, x + 0.5, y - 0.5, y + 0.5);
        ASSERT_NEAR(cov[j * bw + i], ref, 2e-6) << "r=" << r << " pixel " << i << "," << j;
        sum += cov[j * bw + i];
      }
    // The box may clip the disk; where it holds it whole, the areas sum to pi r^2.
    if (x0 <= cu - r - 0.5 && y0 <= cv - r - 0.5 && x0 + bw >= cu + r + 0.5 &&
        y0 + bh >= cv + r + 0.5) {
      EXPECT_NEAR(sum, M_PI * r * r, 1e-5);
    }
  }
}

RenderOptions NoiseFree() {
  RenderOptions o;
  o.background_dn = 6.0;
  o.read_noise_dn = 0.0;
  return o;
}

// Intensity centroid of (image - background) over a window around (u, v).
Eigen::Vector2d Centroid(const std::vector<uint8_t>& img, int w, double u, double v, int half,
                         double background, double* total = nullptr) {
  double s = 0, su = 0, sv = 0;
  for (int y = static_cast<int>(v) - half; y <= static_cast<int>(v) + half; ++y)
    for (int x = static_cast<int>(u) - half; x <= static_cast<int>(u) + half; ++x) {
      const double i = img[y * w + x] - background;
      s += i;
      su += i * x;
      sv += i * y;
    }
  if (total) *total = s;
  return {su / s, sv / s};
}

TEST(ImageRenderer, CentroidOfIsolatedDiskIsItsCentre) {
  ImageRenderer r(64, 64, NoiseFree(), 1);
  std::vector<uint8_t> img(64 * 64);
  Xorshift64Star rng(3);
  double worst = 0.0;
  for (int t = 0; t < 200; ++t) {
    Disk d;
    d.u0 = d.u1 = 30 + 2 * rng.Uniform();
    d.v0 = d.v1 = 30 + 2 * rng.Uniform();
    // Unsaturated disks of marker size. (Smaller disks are limited by the 8-bit rounding of
    // their few edge pixels: ~0.03 px at r = 1 px, 60 DN; clipped ones are biased by clipping.)
    d.radius_px = 1.5 + 2.5 * rng.Uniform();
    d.peak_dn = 80 + 160 * rng.Uniform();
    r.Render({d}, 99, img.data());
    const Eigen::Vector2d c = Centroid(img, 64, d.u0, d.v0, 8, 6.0);
    worst = std::max(worst, (c - Eigen::Vector2d(d.u0, d.v0)).norm());
  }
  EXPECT_LT(worst, 0.02) << "worst centroid error over 200 random disks";
}

TEST(ImageRenderer, FluxIsDiskAreaTimesPeak) {
  RenderOptions o = NoiseFree();
  ImageRenderer r(64, 64, o, 1);
  std::vector<uint8_t> img(64 * 64);
  Disk d;
  d.u0 = d.u1 = 31.3;
  d.v0 = d.v1 = 30.8;
  d.radius_px = 3.0;
  d.peak_dn = 100;
  r.Render({d}, 1, img.data());
  double total = 0;
  Centroid(img, 64, d.u0, d.v0, 8, 6.0, &total);
  // Ramp of width w, n steps: mean of pi r_k^2 = pi (R^2 + w^2 (1 - 1/n^2) / 12).
  const double w = o.edge_width_px, n = o.edge_steps;
  const double expected = 100 * M_PI * (9.0 + w * w * (1.0 - 1.0 / (n * n)) / 12.0);
  EXPECT_NEAR(total, expected, 0.01 * expected);
  // Soft edge: there are pixels strictly between dark and the peak; the centre is at the peak.
  int partial = 0;
  for (uint8_t v : img) partial += (v > 6 + 5 && v < 106 - 5);
  EXPECT_GE(partial, 8);
  EXPECT_EQ(img[31 * 64 + 31], 106);
}

TEST(ImageRenderer, SaturatesAt255) {
  ImageRenderer r(32, 32, NoiseFree(), 1);
  std::vector<uint8_t> img(32 * 32);
  Disk d;
  d.u0 = d.u1 = d.v0 = d.v1 = 16;
  d.radius_px = 4;
  d.peak_dn = 5000;
  r.Render({d}, 1, img.data());
  EXPECT_EQ(img[16 * 32 + 16], 255);
  EXPECT_EQ(img[0], 6);
}

TEST(ImageRenderer, BackgroundNoiseHasConfiguredMeanAndSigma) {
  for (const auto& [mean, sigma] :
       {std::pair{6.0, 2.0}, std::pair{10.5, 3.5}, std::pair{20.0, 1.0}}) {
    RenderOptions o;
    o.background_dn = mean;
    o.read_noise_dn = sigma;
    ImageRenderer r(512, 512, o, 5);
    std::vector<uint8_t> img(512 * 512);
    r.Render({}, 1234, img.data());
    double s = 0, s2 = 0;
    for (uint8_t v : img) {
      s += v;
      s2 += double(v) * v;
    }
    const double n = img.size();
    const double m = s / n, sd = std::sqrt(s2 / n - m * m);
    // The sensor rounds to whole DN: variance sigma^2 + 1/12 (Sheppard).
    EXPECT_NEAR(m, mean, 0.02) << "mean " << mean << " sigma " << sigma;
    EXPECT_NEAR(sd, std::sqrt(sigma * sigma + 1.0 / 12.0), 0.01 * sigma) << "sigma " << sigma;
  }
}

TEST(ImageRenderer, NoiseIsSpatiallyWhiteAndChangesWithSeed) {
  RenderOptions o;
  ImageRenderer r(256, 256, o, 5);
  std::vector<uint8_t> a(256 * 256), b(256 * 256), a2(256 * 256);
  r.Render({}, 1, a.data());
  r.Render({}, 2, b.data());
  r.Render({}, 1, a2.data());
  EXPECT_EQ(a, a2);
  EXPECT_NE(a, b);
  // Lag-1 horizontal correlation of the noise is ~0.
  double m = std::accumulate(a.begin(), a.end(), 0.0) / a.size(), c = 0, v = 0;
  for (size_t i = 0; i + 1 < a.size(); ++i) {
    c += (a[i] - m) * (a[i + 1] - m);
    v += (a[i] - m) * (a[i] - m);
  }
  EXPECT_LT(std::abs(c / v), 0.02);
}

TEST(ImageRenderer, NearerDiskCoversFartherOne) {
  ImageRenderer r(32, 32, NoiseFree(), 1);
  std::vector<uint8_t> img(32 * 32);
  Disk far, near;
  far.u0 = far.u1 = far.v0 = far.v1 = 16;
  far.radius_px = 2;
  far.peak_dn = 200;
  far.depth_mm = 5000;
  near = far;
  near.radius_px = 4;
  near.peak_dn = 50;
  near.depth_mm = 1000;
  r.Render({near, far}, 1, img.data());  // order given does not matter
  EXPECT_EQ(img[16 * 32 + 16], 56);
  r.Render({far}, 1, img.data());
  EXPECT_EQ(img[16 * 32 + 16], 206);
}

TEST(ImageRenderer, MotionBlurCentroidIsPathMidpoint) {
  RenderOptions o = NoiseFree();
  o.motion_blur_samples = 16;
  ImageRenderer r(64, 64, o, 1);
  std::vector<uint8_t> img(64 * 64);
  Disk d;
  d.u0 = 26.2;
  d.v0 = 30.1;
  d.u1 = 34.7;
  d.v1 = 32.9;
  d.radius_px = 2.0;
  d.peak_dn = 150;
  r.Render({d}, 1, img.data());
  const Eigen::Vector2d c = Centroid(img, 64, 30, 31, 12, 6.0);
  EXPECT_NEAR(c.x(), 0.5 * (d.u0 + d.u1), 0.03);
  EXPECT_NEAR(c.y(), 0.5 * (d.v0 + d.v1), 0.03);
  // Smeared: the peak is lower than the unblurred peak.
  EXPECT_LT(*std::max_element(img.begin(), img.end()), 156);
}

TEST(ImageRenderer, DiskPartlyOutsideTheImageIsClipped) {
  ImageRenderer r(32, 32, NoiseFree(), 1);
  std::vector<uint8_t> img(32 * 32);
  Disk d;
  d.u0 = d.u1 = 0.2;
  d.v0 = d.v1 = 31.5;
  d.radius_px = 3;
  d.peak_dn = 100;
  r.Render({d}, 1, img.data());
  EXPECT_EQ(img[31 * 32 + 0], 106);
  d.u0 = d.u1 = -50;
  r.Render({d}, 1, img.data());
  for (uint8_t v : img) ASSERT_EQ(v, 6);
}

TEST(ImageRenderer, HotPixels) {
  RenderOptions o = NoiseFree();
  o.hot_pixel_fraction = 0.001;
  o.hot_pixel_dn = 240;
  ImageRenderer r(256, 256, o, 11), r2(256, 256, o, 11);
  EXPECT_NEAR(static_cast<double>(r.hot_pixels().size()), 65.5, 2.0);
  EXPECT_EQ(r.hot_pixels(), r2.hot_pixels());
  std::vector<uint8_t> img(256 * 256);
  r.Render({}, 1, img.data());
  for (int32_t i : r.hot_pixels()) EXPECT_EQ(img[i], 240);
}

TEST(RenderOptions, CheckNamesTheField) {
  RenderOptions o;
  o.edge_steps = 0;
  std::string why;
  EXPECT_FALSE(o.Check(&why));
  EXPECT_NE(why.find("edge_steps"), std::string::npos);
  EXPECT_THROW(ImageRenderer(8, 8, o, 1), std::invalid_argument);
}

}  // namespace
}  // namespace ptm::sim
