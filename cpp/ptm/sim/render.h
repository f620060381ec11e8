// Marker image rendering: anti-aliased disks with a soft edge on a noisy dark background.
//
// The image of a retro-reflective sphere lit by the camera's LED ring is a bright disk. Its
// signal at a pixel is the disk's *area coverage* of that pixel's square [u-0.5, u+0.5] x
// [v-0.5, v+0.5] (pixel centres at integers, as in ptm/geometry/intrinsics.h), computed exactly
// by integrating the circle's chord over the square (no supersampling), times the disk's peak
// signal. The soft edge is a linear ramp of width `edge_width_px` in the radial profile, made of
// `edge_steps` nested exact disks; every term is radially symmetric about the disk centre, so the
// intensity centroid of an isolated, unsaturated, noise-free disk is its centre up to the 8-bit
// rounding of the edge pixels. Motion blur averages the profile over `motion_blur_samples`
// centres spread evenly along the exposure's path from (u0, v0) to (u1, v1).
//
// Compositing: disks are drawn far to near, each over the previous (out = (1 - a) out + a peak,
// a the coverage), so a nearer marker hides the part of a farther one it covers. The sensor adds
// the dark signal (mean `background_dn`, Gaussian read noise `read_noise_dn`, drawn from a
// DarkNoiseTable) and clips at 255 DN.
//
// Speed: only the pixels of disk bounding boxes are touched besides the noise fill; the noise
// fill is 5 pixels per 64-bit random draw through a 4096-entry byte table.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "ptm/sim/random.h"

namespace ptm::sim {

struct RenderOptions {
  // Mean dark level of the sensor, DN.
  double background_dn = 6.0;
  // Gaussian read noise sigma, DN (before rounding to whole DN).
  double read_noise_dn = 2.0;
  // Width of the linear ramp of a disk's soft edge, px (0 = hard edge).
  double edge_width_px = 0.5;
  // Number of nested exact disks that approximate the ramp (>= 1).
  int edge_steps = 3;
  // Exposure path samples for motion blur (1 = no blur).
  int motion_blur_samples = 1;
  // Fraction of pixels that are hot (stuck bright), fixed per camera by the seed.
  double hot_pixel_fraction = 0.0;
  // Level of a hot pixel, DN.
  double hot_pixel_dn = 200.0;

  bool Check(std::string* why = nullptr) const;
};

// One bright blob to draw (a marker, or a ghost reflection).
struct Disk {
  double u0 = 0.0, v0 = 0.0;  // centre at the exposure's opening, px
  double u1 = 0.0, v1 = 0.0;  // centre at its closing, px (equal to u0, v0: no motion)
  double radius_px = 1.0;     // radius of the disk's edge mid-ramp, px
  double peak_dn = 255.0;     // signal of a fully covered pixel above the dark level, DN
  double depth_mm = 0.0;      // distance from the camera; larger is drawn first
};

// Exact area of the intersection of the disk of radius r centred at the origin with the
// rectangle [x0, x1] x [y0, y1].
double CircleRectArea(double r, double x0, double x1, double y0, double y1);

// Adds weight x the exact area coverage of the disk (centre cu, cv; radius r) of every pixel of
// the box [x0, x0 + bw) x [y0, y0 + bh) into cov (row-major bw x bh). Same result as
// CircleRectArea per pixel, but the chord integrals are evaluated once per pixel column and row
// boundary instead of per pixel (no transcendental function in the pixel loop).
void AccumulateDiskCoverage(double r, double cu, double cv, int x0, int y0, int bw, int bh,
                            double weight, float* cov);

// Renders 8-bit images of one camera. Holds the camera's noise table, hot-pixel map and a float
// scratch image; not thread-safe (use one per camera and thread).
class ImageRenderer {
 public:
  ImageRenderer(int width, int height, const RenderOptions& options, uint64_t camera_seed);

  int width() const { return width_; }
  int height() const { return height_; }
  const RenderOptions& options() const { return options_; }

  // Renders `disks` into `image` (width * height bytes, row-major) with the noise stream
  // `noise_seed`. Disks are sorted by depth internally; `disks` may be in any order.
  void Render(const std::vector<Disk>& disks, uint64_t noise_seed, uint8_t* image);

  // Adds the disk's signal (composited over what is there) into the float scratch image and
  // records its bounding box. Exposed for tests; Render() calls it.
  void Accumulate(const Disk& disk);

  // Hot pixel indices (row-major), sorted.
  const std::vector<int32_t>& hot_pixels() const { return hot_pixels_; }

 private:
  struct Box {
    int x0, y0, x1, y1;  // inclusive
  };

  int width_, height_;
  RenderOptions options_;
  DarkNoiseTable noise_;
  std::vector<float> signal_;    // scratch: composited marker signal, DN, zero outside boxes
  std::vector<float> coverage_;  // scratch for one disk's coverage within its box
  std::vector<Box> boxes_;
  std::vector<int32_t> hot_pixels_;
  std::vector<const Disk*> order_;
};

}  // namespace ptm::sim
