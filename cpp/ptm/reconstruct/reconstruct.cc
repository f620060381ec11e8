#include "ptm/reconstruct/reconstruct.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>
#include <queue>
#include <sstream>
#include <stdexcept>

#include "ptm/reconstruct/triangulate.h"

#ifdef __SSE2__
#include <immintrin.h>
#endif

namespace ptm {

namespace {
constexpr int kMaxViews = Reconstructor::kMaxCamerasPerFrame;  // cameras per frame (slots)
constexpr int kDistBuckets = 32;          // distance resolution of the best-first orders
constexpr uint32_t kMergedBit = 1u << 2;  // ptm::kBlobMerged (extract/extract.h)
constexpr double kGridCellsPerRay = 4.0;  // seeded search grids: cells per ray (~1 scanned)

// Newton inversion of the distortion (the same map as ptm::UndistortNormalized, with a tolerance
// of 1e-12 in the normalised plane, ~1e-9 px, instead of iterating to machine precision).
inline bool FastUndistort(const double* d, double xd, double yd, double* xo, double* yo) {
  if (d[0] == 0 && d[1] == 0 && d[2] == 0 && d[3] == 0) {
    *xo = xd;
    *yo = yd;
    return true;
  }
  double x = xd, y = yd;
  for (int it = 0; it < 20; ++it) {
    const double x2 = x * x, y2 = y * y, xy = x * y, r2 = x2 + y2;
    const double radial = 1 + d[0] * r2 + d[1] * r2 * r2;
    const double ex = x * radial + 2 * d[2] * xy + d[3] * (r2 + 2 * x2) - xd;
    const double ey = y * radial + d[2] * (r2 + 2 * y2) + 2 * d[3] * xy - yd;
    if (ex * ex + ey * ey < 1e-24) {
      *xo = x;
      *yo = y;
      return true;
    }
    const double dr = 2 * d[0] + 4 * d[1] * r2;
    const double j00 = radial + x * dr * x + 2 * d[2] * y + 6 * d[3] * x;
    const double j01 = x * dr * y + 2 * d[2] * x + 2 * d[3] * y;
    const double j10 = y * dr * x + 2 * d[2] * x + 2 * d[3] * y;
    const double j11 = radial + y * dr * y + 6 * d[2] * y + 2 * d[3] * x;
    const double det = j00 * j11 - j01 * j10;
    if (!(std::abs(det) > 1e-12)) return false;
    x -= (j11 * ex - j01 * ey) / det;
    y -= (-j10 * ex + j00 * ey) / det;
  }
  return false;
}

// FastUndistort for four points at once (GCC vector extensions): two Newton steps from the
// first-order radial inverse (error ~(k1 r^2)^2 r, squared by each step), then the residual. The
// undistortion is arithmetic-bound (~200 flops a point), so four lanes (AVX2 + FMA where the CPU
// has it, chosen at run time; else SSE2 pairs) do it in about a quarter of the time. A point is
// written back (ok = 1) only if |distort(x) - xd| < 1e-12, FastUndistort's own tolerance; the
// others are left untouched for it.
#define PTM_UNDISTORT_BATCH4_BODY                                                      \
  typedef double v4d __attribute__((vector_size(32)));                                \
  const double k1 = d[0], k2 = d[1], p1 = d[2], p2 = d[3];                            \
  v4d xd, yd;                                                                         \
  for (int i = 0; i < 4; ++i) {                                                       \
    xd[i] = xs[i];                                                                    \
    yd[i] = ys[i];                                                                    \
  }                                                                                   \
  const v4d rd2 = xd * xd + yd * yd;                                                  \
  const v4d s0 = 1 + k1 * rd2 + k2 * rd2 * rd2;                                       \
  v4d x = xd / s0, y = yd / s0, ex, ey;                                               \
  for (int it = 0; it < 3; ++it) {                                                    \
    const v4d x2 = x * x, y2 = y * y, xy = x * y, r2 = x2 + y2;                       \
    const v4d radial = 1 + k1 * r2 + k2 * r2 * r2;                                    \
    ex = x * radial + 2 * p1 * xy + p2 * (r2 + 2 * x2) - xd;                          \
    ey = y * radial + p1 * (r2 + 2 * y2) + 2 * p2 * xy - yd;                          \
    if (it == 2) break;                                                               \
    const v4d dr = 2 * k1 + 4 * k2 * r2;                                              \
    const v4d j00 = radial + x * dr * x + 2 * p1 * y + 6 * p2 * x;                    \
    const v4d j01 = x * dr * y + 2 * p1 * x + 2 * p2 * y; /* symmetric Jacobian */    \
    const v4d j11 = radial + y * dr * y + 6 * p1 * y + 2 * p2 * x;                    \
    const v4d inv = 1 / (j00 * j11 - j01 * j01);                                      \
    x -= (j11 * ex - j01 * ey) * inv;                                                 \
    y -= (j00 * ey - j01 * ex) * inv;                                                 \
  }                                                                                   \
  const v4d e2 = ex * ex + ey * ey;                                                   \
  for (int i = 0; i < 4; ++i) {                                                       \
    if (e2[i] < 1e-24) { /* false for NaN */                                          \
      xs[i] = x[i];                                                                   \
      ys[i] = y[i];                                                                   \
      ok[i] = 1;                                                                      \
    }                                                                                 \
  }

__attribute__((noinline)) void UndistortBatch4Sse(const double* d, double* xs, double* ys,
                                                  char* ok) {
  PTM_UNDISTORT_BATCH4_BODY
}

#if defined(__x86_64__) && defined(__GNUC__)
__attribute__((noinline, target("avx2,fma"))) void UndistortBatch4Avx2(const double* d,
                                                                       double* xs, double* ys,
                                                                       char* ok) {
  PTM_UNDISTORT_BATCH4_BODY
}
#endif
#undef PTM_UNDISTORT_BATCH4_BODY

void UndistortBatch4(const double* d, double* xs, double* ys, char* ok) {
  if (d[0] == 0 && d[1] == 0 && d[2] == 0 && d[3] == 0) return;  // FastUndistort: identity
#if defined(__x86_64__) && defined(__GNUC__)
  static const bool avx2 = __builtin_cpu_supports("avx2") && __builtin_cpu_supports("fma");
  if (avx2) return UndistortBatch4Avx2(d, xs, ys, ok);
#endif
  UndistortBatch4Sse(d, xs, ys, ok);
}

std::string Fmt(double v) {
  std::ostringstream os;
  os.precision(4);
  os << v;
  return os.str();
}
}  // namespace

bool ReconstructOptions::Check(std::string* why) const {
  auto fail = [&](const std::string& m) {
    if (why) *why = "ReconstructOptions: " + m;
    return false;
  };
  if (!(gate_mm > 0)) return fail("gate_mm = " + Fmt(gate_mm) + " must be > 0");
  if (!(min_depth_mm >= 0 && max_depth_mm > min_depth_mm))
    return fail("need 0 <= min_depth_mm < max_depth_mm");
  if (!(min_ray_angle_rad >= 0 && min_ray_angle_rad < M_PI / 2))
    return fail("min_ray_angle_rad must be in [0, pi/2)");
  if (!(max_residual_px > 0)) return fail("max_residual_px must be > 0");
  if (!(expected_residual_px > 0)) return fail("expected_residual_px must be > 0");
  if (!(consistency_px > 0)) return fail("consistency_px must be > 0");
  if (max_unexplained_views < 0) return fail("max_unexplained_views must be >= 0");
  if (min_views < 2) return fail("min_views must be >= 2");
  if (!(merged_weight > 0 && merged_weight <= 1)) return fail("merged_weight must be in (0, 1]");
  if (max_iterations < 1) return fail("max_iterations must be >= 1");
  return true;
}

Reconstructor::Reconstructor(std::vector<Camera> cameras, ReconstructOptions options)
    : cameras_(std::move(cameras)), options_(options) {
  std::string why;
  if (!options_.Check(&why)) throw std::invalid_argument(why);
  for (const Camera& c : cameras_) {
    std::string w;
    bool ok = c.intrinsics().IsValid(&w);
    if (ok) {
      ok = c.head().IsValid(&w);
      if (ok) {
        for (double p : c.head().ToParams())
          if (!std::isfinite(p)) {
            ok = false;
            w = "head parameters are not finite (pose unknown)";
          }
      } else {
        w = "head: " + w;
      }
    } else {
      w = "intrinsics: " + w;
    }
    camera_valid_.push_back(ok);
    camera_invalid_why_.push_back(ok ? "" : w);
  }
}

bool Reconstructor::PrepareRays(const FrameInput& frame, FrameResult* result) {
  const int num_slots = static_cast<int>(frame.cameras.size());
  cams_.assign(num_slots, CamState{});
  rays_.clear();
  result->cameras.assign(num_slots, CameraStatus{});
  std::vector<char>& seen = seen_;
  seen.assign(cameras_.size(), 0);
  int num_ok = 0;
  for (int s = 0; s < num_slots; ++s) {
    const CameraFrame& cf = frame.cameras[s];
    CameraStatus& st = result->cameras[s];
    st.camera = cf.camera;
    st.num_centroids = static_cast<int>(cf.centroids_px.rows());
    const bool known = cf.camera >= 0 && cf.camera < num_cameras();
    auto report = [&](uint32_t flag, const std::string& m) {
      const std::string name =
          known ? "'" + cameras_[cf.camera].id() + "' (#" + std::to_string(cf.camera) + ")"
                : "#" + std::to_string(cf.camera);
      st.flags |= flag;
      result->flags |= flag;
      result->messages.push_back("frame " + std::to_string(frame.frame_index) + ", camera " +
                                 name + ": " + m);
    };
    if (!known) {
      report(kFrameUnknownCamera, "not in the rig (" + std::to_string(num_cameras()) +
                                      " cameras); skipped");
      continue;
    }
    if (seen[cf.camera]) {
      report(kFrameUnknownCamera, "listed twice in the frame; second entry skipped");
      continue;
    }
    seen[cf.camera] = 1;
    if (s >= kMaxViews) {
      report(kFrameUnknownCamera, "more than " + std::to_string(kMaxViews) + " cameras; skipped");
      continue;
    }
    const Camera& cam = cameras_[cf.camera];
    if (!camera_valid_[cf.camera]) {
      report(kFrameUnknownPose, "camera model invalid (" + camera_invalid_why_[cf.camera] +
                                    "); skipped");
      continue;
    }
    if (!std::isfinite(cf.pan_rad) || !std::isfinite(cf.tilt_rad)) {
      report(kFrameUnknownPose, "head angles unknown at the exposure time; skipped");
      continue;
    }
    const PanTiltHead& head = cam.head();
    if (!head.pan_limits.Contains(cf.pan_rad) || !head.tilt_limits.Contains(cf.tilt_rad)) {
      report(kFrameAnglesOutOfRange,
             "head angles (pan " + Fmt(cf.pan_rad) + ", tilt " + Fmt(cf.tilt_rad) +
                 ") rad outside the joint limits pan [" + Fmt(head.pan_limits.min) + ", " +
                 Fmt(head.pan_limits.max) + "] tilt [" + Fmt(head.tilt_limits.min) + ", " +
                 Fmt(head.tilt_limits.max) + "]; skipped");
      continue;
    }
    const bool use_flags = !cf.centroid_flags.empty();
    if (use_flags && static_cast<int>(cf.centroid_flags.size()) != st.num_centroids) {
      report(kFrameBadFlagsSize, "centroid_flags has " + std::to_string(cf.centroid_flags.size()) +
                                     " entries for " + std::to_string(st.num_centroids) +
                                     " centroids; flags ignored");
    }
    const bool flags_ok = use_flags && !(st.flags & kFrameBadFlagsSize);
    CamState& cs = cams_[s];
    cs.cam_from_world = head.CamFromWorld(cf.pan_rad, cf.tilt_rad);
    cs.center = -(cs.cam_from_world.R.transpose() * cs.cam_from_world.t);
    cs.intr = cam.intrinsics().ToParams();
    cs.first_ray = static_cast<int>(rays_.size());
    const Intrinsics& in = cam.intrinsics();
    const Eigen::Matrix3d world_from_cam_R = cs.cam_from_world.R.transpose();
    // Valid centroids, normalised; undistorted four at a time (UndistortBatch4), the rest and
    // any that do not converge there by FastUndistort.
    const double* dist = cs.intr.data() + 3;
    und_j_.clear();
    und_x_.clear();
    und_y_.clear();
    for (int j = 0; j < st.num_centroids; ++j) {
      const Eigen::Vector2d px(cf.centroids_px(j, 0), cf.centroids_px(j, 1));
      if (!px.allFinite() || !in.InImage(px)) {
        ++st.num_invalid_centroids;
        continue;
      }
      und_j_.push_back(j);
      und_x_.push_back((px.x() - in.cx) / in.alpha);
      und_y_.push_back((px.y() - in.cy) / in.alpha);
    }
    const int nu = static_cast<int>(und_j_.size());
    und_ok_.assign(nu, 0);
    for (int k = 0; k + 4 <= nu; k += 4)
      UndistortBatch4(dist, und_x_.data() + k, und_y_.data() + k, und_ok_.data() + k);
    for (int k = 0; k < nu; ++k) {
      const int j = und_j_[k];
      double x = und_x_[k], y = und_y_[k];
      if (!und_ok_[k] && !FastUndistort(dist, x, y, &x, &y)) {
        ++st.num_invalid_centroids;
        continue;
      }
      Ray r;
      r.center = cs.center;
      r.dir = (world_from_cam_R * Eigen::Vector3d(x, y, 1.0)).normalized();
      r.pixel << cf.centroids_px(j, 0), cf.centroids_px(j, 1);
      r.normalized << x, y;
      r.slot = s;
      r.camera = cf.camera;
      r.centroid = j;
      r.merged = flags_ok && (cf.centroid_flags[j] & kMergedBit);
      r.weight = r.merged ? options_.merged_weight : 1.0;
      rays_.push_back(r);
    }
    cs.num_rays = static_cast<int>(rays_.size()) - cs.first_ray;
    if (st.num_invalid_centroids > 0) {
      report(kFrameInvalidCentroids,
             std::to_string(st.num_invalid_centroids) + " of " + std::to_string(st.num_centroids) +
                 " centroids are NaN or outside the " + std::to_string(in.width) + "x" +
                 std::to_string(in.height) + " image; skipped");
    }
    cs.ok = true;
    st.used = cs.num_rays > 0;
    ++num_ok;
  }
  if (num_ok < 2) {
    result->flags |= kFrameFewerThanTwoCameras;
    result->messages.push_back("frame " + std::to_string(frame.frame_index) + ": " +
                               std::to_string(num_ok) +
                               " usable camera(s), at least 2 are needed; no points");
    return false;
  }
  return true;
}

// Linear point of the hypothesis' rays; drops the member farthest from the point while it is
// beyond the gate and more than two remain. False if the rays do not meet.
bool Reconstructor::Evaluate(Hypothesis* h) const {
  Eigen::Vector3d c[kMaxViews], d[kMaxViews];
  double w[kMaxViews];
  for (int i = 0; i < h->rays.size(); ++i) {
    const Ray& r = rays_[h->rays[i]];
    c[i] = r.center;
    d[i] = r.dir;
    w[i] = r.weight;
  }
  return Evaluate(h, c, d, w);
}

// Evaluate with the rays' centres, directions and weights given (in h->rays' order; kept in
// step when a member is dropped).
bool Reconstructor::Evaluate(Hypothesis* h, Eigen::Vector3d* c, Eigen::Vector3d* d,
                             double* w) const {
  while (true) {
    const int n = h->rays.size();
    if (n < 2) return false;
    if (!TriangulateRays(n, c, d, w, &h->point)) return false;
    int worst = -1;
    double worst_d = 0, sum = 0;
    for (int i = 0; i < n; ++i) {
      const Eigen::Vector3d v = h->point - c[i];
      const double depth = v.dot(d[i]);
      const double dist = (v - depth * d[i]).norm();
      const double bad = depth < options_.min_depth_mm ? 1e30 : dist;
      sum += dist;
      if (bad > worst_d) {
        worst_d = bad;
        worst = i;
      }
    }
    if (worst_d <= options_.gate_mm) {
      h->mean_dist_mm = sum / n;
      return true;
    }
    if (n <= 2) return false;
    h->rays.erase(worst);
    for (int k = worst + 1; k < n; ++k) {
      c[k - 1] = c[k];
      d[k - 1] = d[k];
      w[k - 1] = w[k];
    }
  }
}

bool Reconstructor::Grow(int u, int v, Hypothesis* h) {
  h->rays.n = 0;
  h->rays.push_back(u);
  h->rays.push_back(v);
  uint64_t used = (1ull << rays_[u].slot) | (1ull << rays_[v].slot);
  const Eigen::Vector3d X = h->point;
  int best[kMaxViews];
  double best_d[kMaxViews];
  int touched[kMaxViews], num_touched = 0;
  // Mark v's neighbours, then walk u's: O(deg) instead of O(deg^2).
  ++stamp_;
  for (int q = adj_start_[v]; q < adj_start_[v + 1]; ++q) mark_[adj_[q]] = stamp_;
  for (int k = adj_start_[u]; k < adj_start_[u + 1]; ++k) {
    const int w = adj_[k];
    const int s = rays_[w].slot;
    if (used >> s & 1) continue;
    if (mark_[w] != stamp_) continue;
    const Eigen::Vector3d p = X - rays_[w].center;
    const double depth = p.dot(rays_[w].dir);
    if (depth < options_.min_depth_mm) continue;
    const double dist = (p - depth * rays_[w].dir).norm();
    if (dist > options_.gate_mm) continue;
    bool found = false;
    for (int t = 0; t < num_touched; ++t) {
      if (touched[t] == s) {
        found = true;
        if (dist < best_d[s]) {
          best_d[s] = dist;
          best[s] = w;
        }
      }
    }
    if (!found) {
      touched[num_touched++] = s;
      best[s] = w;
      best_d[s] = dist;
    }
  }
  for (int t = 0; t < num_touched; ++t) h->rays.push_back(best[touched[t]]);
  (void)used;
  if (num_touched == 0) {
    // Two rays: the edge's midpoint is already the linear point (equal weights).
    if (rays_[u].weight == rays_[v].weight) {
      h->mean_dist_mm = -1;  // computed by the caller from the edge
      return true;
    }
  }
  return Evaluate(h);
}

int Reconstructor::Unexplained(const Eigen::Vector3d& X, const RayList& rays) const {
  uint64_t used = 0;
  for (int r : rays) used |= 1ull << rays_[r].slot;
  int count = 0;
  const double m = options_.visibility_margin_px;
  const double c2 = options_.consistency_px * options_.consistency_px;
  for (int s = 0; s < static_cast<int>(cams_.size()); ++s) {
    const CamState& cs = cams_[s];
    if (!cs.ok || (used >> s & 1)) continue;
    Eigen::Vector2d px;
    double depth;
    if (!ProjectWithJacobian(cs.cam_from_world, cs.intr.data(), X, &px, nullptr, &depth)) continue;
    if (depth < options_.min_depth_mm || depth > options_.max_depth_mm) continue;
    const int cam = result_camera_of_slot_[s];
    const Intrinsics& ci = cameras_[cam].intrinsics();
    if (px.x() < m - 0.5 || px.y() < m - 0.5 || px.x() > ci.width - 0.5 - m ||
        px.y() > ci.height - 0.5 - m)
      continue;
    bool explained = false;
    for (int k = cs.first_ray; k < cs.first_ray + cs.num_rays; ++k) {
      if ((rays_[k].pixel - px).squaredNorm() <= c2) {
        explained = true;
        break;
      }
    }
    if (!explained) ++count;
  }
  return count;
}

namespace {
// A view is wrong when its deleted residual (below) exceeds this many expected_residual_px: three
// standard deviations of a good view. On the studio take a centroid of a neighbouring marker
// joined 0.7 % of the seeded points (deleted residual 0.9-2 px, within max_residual_px). Only a
// view whose own residual is at least half that is tested: a deleted residual is r / (1 - h),
// and no view of a point seen by three or more carries more than half its weight (h <= 1/2).
constexpr double kDeletedFactor = 3.0;
// The residual of view k (px) at the point refined from the other n - 1 views, starting at X: a
// wrong ray pulls the point towards itself and hides most of its residual; this one it cannot.
double DeletedResidual(int n, const TriangulationView* views, int k, const Eigen::Vector3d& X) {
  TriangulationView others[kMaxViews];
  int m = 0;
  for (int i = 0; i < n; ++i)
    if (i != k) others[m++] = views[i];
  Eigen::Vector3d Y = X;
  if (!RefinePoint(m, others, &Y, nullptr, 1).ok) return 0.0;
  Eigen::Vector2d px;
  double depth = 0;
  if (!ProjectWithJacobian(*views[k].cam_from_world, views[k].intrinsics, Y, &px, nullptr, &depth)) return 0.0;
  return (px - views[k].pixel).norm();
}
}  // namespace

// Refines the point of `rays`, drops views beyond max_residual_px, runs the ghost check for
// two-view points, and appends the point to the result. False if rejected.
bool Reconstructor::Finish(RayList& rays, FrameResult* result, const Eigen::Vector3d* linear) {
  TriangulationView views[kMaxViews];
  Eigen::Vector3d c[kMaxViews], d[kMaxViews];
  double w[kMaxViews], res[kMaxViews];
  Eigen::Vector3d X;
  RefineResult rr;
  while (true) {
    const int n = rays.size();
    if (n < options_.min_views) {
      ++result->num_rejected_residual;
      return false;
    }
    for (int i = 0; i < n; ++i) {
      const Ray& r = rays_[rays[i]];
      if (!linear) {
        c[i] = r.center;
        d[i] = r.dir;
        w[i] = r.weight;
      }
      views[i].cam_from_world = &cams_[r.slot].cam_from_world;
      views[i].intrinsics = cams_[r.slot].intr.data();
      views[i].pixel = r.pixel;
      views[i].weight = r.weight;
    }
    if (linear) {  // the linear point of these rays is known
      X = *linear;
      linear = nullptr;
    } else if (!TriangulateRays(n, c, d, w, &X)) {
      ++result->num_rejected_residual;
      return false;
    }
    rr = RefinePoint(n, views, &X, res, options_.max_iterations);
    if (!rr.ok) {
      ++result->num_rejected_residual;
      return false;
    }
    const int worst = static_cast<int>(std::max_element(res, res + n) - res);
    if (res[worst] <= options_.max_residual_px &&
        !(n >= 3 && !keep_all_views_ && res[worst] > 0.5 * kDeletedFactor * options_.expected_residual_px &&
          DeletedResidual(n, views, worst, X) > kDeletedFactor * options_.expected_residual_px))
      break;
    if (n <= 2) {
      ++result->num_rejected_residual;
      return false;
    }
    rays.erase(worst);
  }
  const int n = rays.size();
  ReconstructedPoint p;
  if (n == 2) {
    p.flags |= kPointTwoViews;
    if (Unexplained(X, rays) > options_.max_unexplained_views) {
      ++result->num_rejected_ghosts;
      return false;
    }
  }
  p.position_mm = X;
  p.rms_residual_px = rr.rms_residual_px;
  p.rms_residual_mm = rr.rms_residual_mm;
  p.first_observation = static_cast<int>(result->observations.size());
  p.num_observations = n;
  bool merged = false;
  for (int i = 0; i < n; ++i) {
    const Ray& r = rays_[rays[i]];
    merged |= r.merged;
    result->observations.push_back(Observation{r.camera, r.centroid, res[i]});
    ray_used_[rays[i]] = 1;
  }
  if (merged) p.flags |= kPointFromMerged;
  const double e = rr.rms_residual_px / options_.expected_residual_px;
  p.quality = (1.0 - std::ldexp(1.0, 1 - n)) * std::exp(-0.5 * e * e) * (merged ? 0.5 : 1.0);
  result->points.push_back(p);
  return true;
}

namespace {
// Pseudo-angle of the line through the origin along (x, y): a monotone function of the line's
// angle in [0, pi) with values in [0, 2) (the "diamond angle" folded modulo pi). No trigonometry.
inline double LineAngle(double x, double y) {
  if (y < 0 || (y == 0 && x < 0)) {
    x = -x;
    y = -y;
  }
  const double s = std::abs(x) + y;
  if (!(s > 0)) return 0;
  return x >= 0 ? y / s : 1 + (-x) / s;
}

// The float pre-gate of the all-pairs path: appends to cand every j < n with
// |d . m_j + m . d_j| < tol (the reciprocal product of the lines (d, m) and (d_j, m_j)). q holds
// the six float arrays dx dy dz mx my mz (stride `stride`) from the first ray of b on, readable
// to a multiple of 8 past n.
void PreGate(const float* l, const float* q, size_t stride, float tol, int n,
             std::vector<int>* cand) {
#ifdef __SSE2__
  __m128 v[6];
  for (int k = 0; k < 6; ++k) v[k] = _mm_set1_ps(l[k]);
  const __m128 vt = _mm_set1_ps(tol);
  const __m128 abs_mask = _mm_castsi128_ps(_mm_set1_epi32(0x7fffffff));
  for (int j = 0; j < n; j += 4) {
    // d . m_j + m . d_j: pair each component of d with m_j's and of m with d_j's.
    __m128 s = _mm_mul_ps(v[0], _mm_loadu_ps(q + 3 * stride + j));
    s = _mm_add_ps(s, _mm_mul_ps(v[1], _mm_loadu_ps(q + 4 * stride + j)));
    s = _mm_add_ps(s, _mm_mul_ps(v[2], _mm_loadu_ps(q + 5 * stride + j)));
    s = _mm_add_ps(s, _mm_mul_ps(v[3], _mm_loadu_ps(q + j)));
    s = _mm_add_ps(s, _mm_mul_ps(v[4], _mm_loadu_ps(q + stride + j)));
    s = _mm_add_ps(s, _mm_mul_ps(v[5], _mm_loadu_ps(q + 2 * stride + j)));
    for (unsigned m = _mm_movemask_ps(_mm_cmplt_ps(_mm_and_ps(s, abs_mask), vt)); m != 0;
         m &= m - 1) {
      const int jj = j + __builtin_ctz(m);
      if (jj < n) cand->push_back(jj);
    }
  }
#else
  for (int j = 0; j < n; ++j) {
    const float s = l[0] * q[3 * stride + j] + l[1] * q[4 * stride + j] + l[2] * q[5 * stride + j] +
                    l[3] * q[j] + l[4] * q[stride + j] + l[5] * q[2 * stride + j];
    if (std::fabs(s) < tol) cand->push_back(j);
  }
#endif
}

#if defined(__x86_64__) && defined(__GNUC__)
#define PTM_RECONSTRUCT_AVX2 1
// The same test eight rays of b per instruction (chosen at run time), for the rays i in
// [i0, i1) of a whose float lines are at l (stride `stride`): writes the candidates (i, j) to
// ci / cj (room for n per ray) and returns their number.
__attribute__((target("avx2,fma"))) int PreGateAvx2(const float* l, int i0, int i1,
                                                    const float* q, size_t stride, float tol,
                                                    int n, int* ci, int* cj) {
  const __m256 vt = _mm256_set1_ps(tol);
  const __m256 abs_mask = _mm256_castsi256_ps(_mm256_set1_epi32(0x7fffffff));
  int cnt = 0;
  for (int i = i0; i < i1; ++i) {
    __m256 v[6];
    for (int k = 0; k < 6; ++k) v[k] = _mm256_set1_ps(l[k * stride + i]);
    for (int j = 0; j < n; j += 8) {
      __m256 s = _mm256_mul_ps(v[0], _mm256_loadu_ps(q + 3 * stride + j));
      s = _mm256_fmadd_ps(v[1], _mm256_loadu_ps(q + 4 * stride + j), s);
      s = _mm256_fmadd_ps(v[2], _mm256_loadu_ps(q + 5 * stride + j), s);
      s = _mm256_fmadd_ps(v[3], _mm256_loadu_ps(q + j), s);
      s = _mm256_fmadd_ps(v[4], _mm256_loadu_ps(q + stride + j), s);
      s = _mm256_fmadd_ps(v[5], _mm256_loadu_ps(q + 2 * stride + j), s);
      const __m256 lt = _mm256_cmp_ps(_mm256_and_ps(s, abs_mask), vt, _CMP_LT_OQ);
      for (unsigned m = _mm256_movemask_ps(lt); m != 0; m &= m - 1) {
        const int jj = j + __builtin_ctz(m);
        if (jj < n) {
          ci[cnt] = i;
          cj[cnt++] = jj;
        }
      }
    }
  }
  return cnt;
}
bool HasAvx2() {
  static const bool has = __builtin_cpu_supports("avx2") && __builtin_cpu_supports("fma");
  return has;
}
#endif

// The float pre-gate for the rays i in [i0, i1) of a (float lines at l, stride `stride`) against
// the n rays of b at q: writes the candidates (i, j) to ci / cj (room for n per ray) and returns
// their number. AVX2 where the CPU has it, else PreGate per ray (cand: its scratch).
int PreGatePairs(const float* l, int i0, int i1, const float* q, size_t stride, float tol, int n,
                 std::vector<int>* cand, int* ci, int* cj) {
#ifdef PTM_RECONSTRUCT_AVX2
  if (HasAvx2()) return PreGateAvx2(l, i0, i1, q, stride, tol, n, ci, cj);
#endif
  int cnt = 0;
  for (int i = i0; i < i1; ++i) {
    const float li[6] = {l[i], l[stride + i], l[2 * stride + i],
                         l[3 * stride + i], l[4 * stride + i], l[5 * stride + i]};
    cand->clear();
    PreGate(li, q, stride, tol, n, cand);
    for (const int j : *cand) {
      ci[cnt] = i;
      cj[cnt++] = j;
    }
  }
  return cnt;
}
}  // namespace

// Candidate ray pairs of cameras a < b (step 2), appended to the edge list in the order
// (ray of a, ray of b) ascending.
//
// With the baseline B = C_b - C_a and N_j = d_j x B (normal of ray j's epipolar plane, length
// |B| sin(angle(d_j, B))), the line distance of rays i, j is |d_i . N_j| / |d_i x d_j|, so a pair
// within the gate has |d_i . N_j| <= gate (|d_i x d_j| <= 1). d_i . N_j is also the reciprocal
// product d_i . m_j + m_i . d_j of the rays' Plücker lines (d, m = (C - O) x d, computed once per
// frame), which needs no per-pair set-up. Two ways to find those pairs:
//  * few rays: every pair, in float (eight at a time with AVX2 where the CPU has it, else four
//    with SSE), the bound widened by the float rounding;
//  * many rays: by plane angle. |d_i . N_j| = |d_i x B^| |N_j| |sin(theta_i - theta_j)|, theta the
//    planes' angles around B, so ray i's partners have |sin(theta_i - theta_j)| <
//    gate / (|d_i x B^| min_j |N_j|): an interval of plane angles (modulo pi). b's rays are
//    counting-sorted into about one bin per ray by a pseudo-angle of their plane (monotone in
//    theta, no trigonometry); ray i visits the bins that meet its interval. Rays nearly along the
//    baseline (tiny |N_j|) are kept apart and checked against every ray of a.
// Either way the survivors, listed (i, j) ascending, get the same exact test (ExactPairs), so the
// candidate set and its order are exactly those of testing every pair.
void Reconstructor::PairCandidates(int a, int b) {
  const CamState& ca = cams_[a];
  const CamState& cb = cams_[b];
  const double gate = options_.gate_mm;
  const Eigen::Vector3d B = cb.center - ca.center;
  const double Bn = B.norm();
  const int nb = cb.num_rays, fb = cb.first_ray;
  const int fa = ca.first_ray, na_rays = ca.num_rays;
  // |d_i . N_j| < tol_d in double is implied by an exact pass (rounding ~1e-16 |B|).
  const double tol_d = gate * (1 + 1e-9) + 1e-9 * Bn;
  std::vector<int>& cand = pcand_;
  cand.clear();
  const bool binned = nb >= binned_min_rays_ && Bn > 1e-6;
  if (!binned) {
    // Float rounding of d, m and of the six-term sum: < 1e-6 (|C_a - O| + |C_b - O|).
    const float tol_f = static_cast<float>(
        gate * (1 + 1e-6) + 1e-6 * ((ca.center - plucker_origin_).norm() +
                                    (cb.center - plucker_origin_).norm() + 1.0));
    const size_t stride = plf_stride_;
    const float* q = plf_.data() + fb;
    pci_.resize(static_cast<size_t>(na_rays) * nb);
    pcj_.resize(pci_.size());
    const int nc = PreGatePairs(plf_.data(), fa, fa + na_rays, q, stride, tol_f, nb, &cand,
                                pci_.data(), pcj_.data());
    ExactPairs(nc, fb, B);
    return;
  }
  pn_.resize(nb);
  for (int j = 0; j < nb; ++j) pn_[j] = rays_[fb + j].dir.cross(B);

  // Plane basis (e1, e2) orthogonal to B, e2 along the mean plane of b's rays so that the
  // planes' angles cluster around pi/2, away from the fold at 0 = pi.
  Eigen::Vector3d m = Eigen::Vector3d::Zero();
  for (int j = 0; j < nb; ++j) m += rays_[fb + j].dir;
  Eigen::Vector3d e2 = m.cross(B);
  if (!(e2.norm() > 1e-9 * Bn * std::max(1.0, m.norm()))) e2 = B.unitOrthogonal().cross(B);
  e2.normalize();
  const Eigen::Vector3d e1 = e2.cross(B / Bn).normalized();
  // A ray with |N_j| below this (within ~3 deg of the baseline) is checked against all of a.
  const double wide_len2 = 0.05 * 0.05 * Bn * Bn;
  pwide_.clear();
  pang_.resize(nb);
  double len2_min = Bn * Bn, amin = 3, amax = -1;
  for (int j = 0; j < nb; ++j) {
    const double len2 = pn_[j].squaredNorm();
    if (!(len2 > wide_len2)) {
      pwide_.push_back(j);
      pang_[j] = -1;
      continue;
    }
    len2_min = std::min(len2_min, len2);
    const double t = LineAngle(pn_[j].dot(e1), pn_[j].dot(e2));
    pang_[j] = t;
    amin = std::min(amin, t);
    amax = std::max(amax, t);
  }
  // Counting sort of the binned rays by plane angle over [amin, amax].
  const int num_binned = nb - static_cast<int>(pwide_.size());
  const int K = std::max(1, num_binned);
  const double scale = amax > amin ? K / (amax - amin) : 0.0;
  auto bin_of = [&](double t) {
    const double f = (t - amin) * scale;
    return f <= 0 ? 0 : (f >= K - 1 ? K - 1 : static_cast<int>(f));
  };
  pbin_start_.assign(K + 1, 0);
  pbin_item_.resize(std::max(1, num_binned));
  if (num_binned > 0) {
    for (int j = 0; j < nb; ++j)
      if (pang_[j] >= 0) ++pbin_start_[bin_of(pang_[j]) + 1];
    for (int k = 0; k < K; ++k) pbin_start_[k + 1] += pbin_start_[k];
    pbin_fill_.assign(pbin_start_.begin(), pbin_start_.end() - 1);
    for (int j = 0; j < nb; ++j)
      if (pang_[j] >= 0) pbin_item_[pbin_fill_[bin_of(pang_[j])]++] = j;
  }
  pci_.clear();
  pcj_.clear();
  // sin of the angular half-width for a ray of a with |d_i x B| = la: s_num / la.
  const double s_num = num_binned > 0 ? tol_d * Bn / std::sqrt(len2_min) * (1 + 1e-9) : 0.0;
  for (int i = fa; i < fa + na_rays; ++i) {
    const Ray& ri = rays_[i];
    cand.clear();
    auto consider = [&](int j) {
      if (std::abs(ri.dir.dot(pm_[fb + j]) + pm_[i].dot(rays_[fb + j].dir)) < tol_d)
        cand.push_back(j);
    };
    for (int j : pwide_) consider(j);
    if (num_binned > 0) {
      const Eigen::Vector3d na = ri.dir.cross(B);
      const double la = na.norm();
      const double s = la > 1e-9 * Bn ? s_num / la + 1e-12 : 2.0;
      auto visit = [&](double lo, double hi) {  // bins meeting [lo, hi]
        if (hi < amin || lo > amax) return;
        const int k0 = bin_of(lo), k1 = bin_of(hi);
        for (int q = pbin_start_[k0]; q < pbin_start_[k1 + 1]; ++q) consider(pbin_item_[q]);
      };
      if (s >= 1) {
        visit(amin, amax);
      } else {
        const double xa = na.dot(e1) / la, ya = na.dot(e2) / la;
        const double c = std::sqrt(1 - s * s);
        // The plane of ray i rotated by -w and +w around B (sin w = s); the interval between
        // them (less than pi) is where its partners' planes lie.
        const double lo = LineAngle(xa * c + ya * s, ya * c - xa * s);
        const double hi = LineAngle(xa * c - ya * s, ya * c + xa * s);
        if (lo <= hi) {
          visit(lo, hi);
        } else {  // the interval crosses the fold at 0 = pi
          visit(lo, 2.0);
          visit(0.0, hi);
        }
      }
      // Bins come in angle order (and the two halves of a folded interval may share a bin):
      // restore ascending j, once each. Usually a handful: insertion sort.
      for (size_t k = 1; k < cand.size(); ++k) {
        const int v = cand[k];
        size_t q = k;
        for (; q > 0 && cand[q - 1] > v; --q) cand[q] = cand[q - 1];
        cand[q] = v;
      }
      cand.erase(std::unique(cand.begin(), cand.end()), cand.end());
    }
    for (const int j : cand) {
      pci_.push_back(i);
      pcj_.push_back(j);
    }
  }
  ExactPairs(static_cast<int>(pci_.size()), fb, B);
}

// The exact test of the nc candidate pairs (rays pci_[k] of a, fb + pcj_[k] of b):
// rays at least min_ray_angle apart whose closest points lie in front of both cameras within
// [min_depth, max_depth] and within gate_mm of each other become edges. With bb = d_i . d_j and
// denom = 1 - bb^2 = |d_i x d_j|^2, the closest points are at depths t = (.) / denom and the
// line distance is |d_i . N_j| / sqrt(denom): every test is done multiplied through by denom,
// without a division or square root, which only the accepted pairs need.
void Reconstructor::ExactPairs(int nc, int fb, const Eigen::Vector3d& B) {
  const double gate = options_.gate_mm;
  const double gate2 = gate * gate;
  const double min_sin2 = min_sin2_;
  const double dmin = options_.min_depth_mm, dmax = options_.max_depth_mm;
  const Eigen::Vector3d w0 = -B;  // C_a - C_b
  const int* ci = pci_.data();
  const int* cj = pcj_.data();
  for (int k = 0; k < nc; ++k) {
    const int i = ci[k], j = cj[k];
    const Ray& ri = rays_[i];
    const Ray& rj = rays_[fb + j];
    const double bb = ri.dir.dot(rj.dir);
    const double denom = 1.0 - bb * bb;
    const double t = ri.dir.dot(pm_[fb + j]) + pm_[i].dot(rj.dir);  // -B . (d_i x d_j)
    const double d_ = ri.dir.dot(w0);
    const double e = rj.dir.dot(w0);
    const double ti_d = bb * e - d_;  // ti * denom
    const double tj_d = e - bb * d_;  // tj * denom
    const bool reject = (denom < min_sin2) | (t * t > gate2 * denom) | (ti_d < dmin * denom) |
                        (tj_d < dmin * denom) | (ti_d > dmax * denom) | (tj_d > dmax * denom);
    if (reject) continue;
    // Line distance |t| / |d_i x d_j|; the closest points' midpoint (a hypothesis' seed) is only
    // formed for the edges that seed one.
    const double inv = 1.0 / denom;
    edges_.push_back(Edge{i, fb + j, static_cast<float>(std::min(gate, std::sqrt(t * t * inv))),
                          ti_d * inv, tj_d * inv});
  }
}

// Per camera, a counting-sorted grid of its rays' undistorted normalised coordinates over their
// bounding box, kGridCellsPerRay cells a ray (a lookup's radius, ~1 px, is far below a cell).
void Reconstructor::BuildGrids() {
  grid_start_.clear();
  grid_item_.resize(rays_.size());
  grid_cell_.resize(rays_.size());
  for (CamState& cs : cams_) {
    cs.g = 0;
    if (!cs.ok || cs.num_rays == 0) continue;
    double x0 = HUGE_VAL, x1 = -HUGE_VAL, y0 = HUGE_VAL, y1 = -HUGE_VAL;
    for (int r = cs.first_ray; r < cs.first_ray + cs.num_rays; ++r) {
      const Eigen::Vector2d& n = rays_[r].normalized;
      x0 = std::min(x0, n.x());
      x1 = std::max(x1, n.x());
      y0 = std::min(y0, n.y());
      y1 = std::max(y1, n.y());
    }
    const int g = std::clamp(static_cast<int>(std::ceil(std::sqrt(kGridCellsPerRay * cs.num_rays))), 1, 256);
    cs.g = g;
    cs.x0 = x0;
    cs.y0 = y0;
    cs.inv_wx = x1 > x0 ? g / (x1 - x0) : 0.0;
    cs.inv_wy = y1 > y0 ? g / (y1 - y0) : 0.0;
    cs.grid_first = static_cast<int>(grid_start_.size());
    grid_start_.resize(cs.grid_first + g * g + 1, 0);
    int* start = grid_start_.data() + cs.grid_first;
    auto cell = [&](const Eigen::Vector2d& n) {
      const int cx = std::min(g - 1, static_cast<int>((n.x() - x0) * cs.inv_wx));
      const int cy = std::min(g - 1, static_cast<int>((n.y() - y0) * cs.inv_wy));
      return cy * g + cx;
    };
    start[0] = cs.first_ray;
    for (int r = cs.first_ray; r < cs.first_ray + cs.num_rays; ++r) {
      grid_cell_[r] = cell(rays_[r].normalized);
      ++start[grid_cell_[r] + 1];
    }
    for (int k = 0; k < g * g; ++k) start[k + 1] += start[k];
    grid_fill_.assign(start, start + g * g);
    for (int r = cs.first_ray; r < cs.first_ray + cs.num_rays; ++r) {
      const int q = grid_fill_[grid_cell_[r]]++;
      GridRay& gr = grid_item_[q];
      gr.x = rays_[r].normalized.x();
      gr.y = rays_[r].normalized.y();
      gr.dir = rays_[r].dir;
      gr.weight = rays_[r].weight;
      gr.ray = r;
    }
  }
}

// Candidate pairs of cameras a < b among their unclaimed rays (live_[a], live_[b]): the float
// pre-gate of the all-pairs path on the two compacted lists, then the exact test.
void Reconstructor::SeededPairs(int a, int b) {
  const CamState& ca = cams_[a];
  const CamState& cb = cams_[b];
  const std::vector<int>& la = live_[a];
  const std::vector<int>& lb = live_[b];
  const int na = static_cast<int>(la.size()), nb = static_cast<int>(lb.size());
  const size_t S = static_cast<size_t>(na + nb) + 8;
  sf_.resize(6 * S);
  for (int k = 0; k < na + nb; ++k) {
    const int r = k < na ? la[k] : lb[k - na];
    for (int c = 0; c < 3; ++c) {
      sf_[c * S + k] = static_cast<float>(rays_[r].dir[c]);
      sf_[(3 + c) * S + k] = static_cast<float>(pm_[r][c]);
    }
  }
  for (int c = 0; c < 6; ++c)
    for (size_t k = na + nb; k < S; ++k) sf_[c * S + k] = std::numeric_limits<float>::quiet_NaN();
  const float tol_f = static_cast<float>(
      options_.gate_mm * (1 + 1e-6) + 1e-6 * ((ca.center - plucker_origin_).norm() +
                                             (cb.center - plucker_origin_).norm() + 1.0));
  pci_.resize(static_cast<size_t>(na) * nb);
  pcj_.resize(pci_.size());
  const int nc = PreGatePairs(sf_.data(), 0, na, sf_.data() + na, S, tol_f, nb, &pcand_, pci_.data(),
                              pcj_.data());
  for (int k = 0; k < nc; ++k) {
    pci_[k] = la[pci_[k]];
    pcj_[k] = lb[pcj_[k]];
  }
  ExactPairs(nc, 0, cb.center - ca.center);
}

// Grow of the seeded search: the other cameras' rays come from projecting the point into each
// camera and visiting its grid cells within the gate's radius there. A ray passing within gate g
// of X at range rho from the camera makes an angle <= asin(g / rho) with the direction to X, and
// the normalised image plane stretches angles by at most 1 + r^2 (r its radius at X), so the
// radius below (25% spare) finds every ray that passes within the gate. The best such ray per
// camera (in front, within [min_depth, max_depth]) joins; unlike Grow it need not also be a
// candidate pair with both seed rays (Evaluate re-checks every member against the linear
// point), which costs two exact pair tests per view and changes no noiseless point.
bool Reconstructor::GrowSeeded(int u, int v, Hypothesis* h) {
  h->rays.n = 0;
  h->rays.push_back(u);
  h->rays.push_back(v);
  const double gate = options_.gate_mm;
  const int num_slots = static_cast<int>(cams_.size());
  uint64_t used = (1ull << rays_[u].slot) | (1ull << rays_[v].slot);
  // The members' centres, directions and weights for Evaluate, filled as they join (the grid
  // holds what it needs, so no member's Ray is read again).
  Eigen::Vector3d hc[kMaxViews], hd[kMaxViews];
  double hw[kMaxViews];
  hc[0] = rays_[u].center;
  hd[0] = rays_[u].dir;
  hw[0] = rays_[u].weight;
  hc[1] = rays_[v].center;
  hd[1] = rays_[v].dir;
  hw[1] = rays_[v].weight;
  // Adds to h the best ray of each camera not in `used` that passes within the gate of X. The
  // radius uses the depth z <= range, so it is never smaller than the bound above.
  const double rad_k = 1.25 * gate, gate2 = gate * gate, dmin = options_.min_depth_mm;
  const double dmax = options_.max_depth_mm;
  // Three passes over the cameras so that the grids' memory loads of different cameras overlap
  // (each camera's lookup is a chain of two dependent loads): windows, cell ranges, scans.
  struct Window {
    int s, g, cx0, cx1, cy0, cy1;
    double xn, yn, rad2;
  };
  auto grow = [&](const Eigen::Vector3d& X) {
    Window win[kMaxViews];
    int nw = 0;
    for (int s = 0; s < num_slots; ++s) {
      const CamState& cs = cams_[s];
      if (cs.g == 0 || (used >> s & 1)) continue;  // g = 0 for slots >= kMaxViews
      const Eigen::Vector3d p = cs.cam_from_world.R * X + cs.cam_from_world.t;
      if (!(p.z() > 2 * gate)) continue;
      const double iz = 1.0 / p.z();
      const double xn = p.x() * iz, yn = p.y() * iz;
      const double rad = rad_k * iz * (1 + xn * xn + yn * yn) + 1e-12;
      const int g = cs.g;
      const double fx0 = (xn - rad - cs.x0) * cs.inv_wx, fx1 = (xn + rad - cs.x0) * cs.inv_wx;
      const double fy0 = (yn - rad - cs.y0) * cs.inv_wy, fy1 = (yn + rad - cs.y0) * cs.inv_wy;
      if (fx1 < 0 || fy1 < 0 || fx0 >= g || fy0 >= g) continue;
      Window& w = win[nw++];
      w.s = s;
      w.g = g;
      w.cx0 = fx0 > 0 ? static_cast<int>(fx0) : 0;
      w.cx1 = fx1 < g - 1 ? static_cast<int>(fx1) : g - 1;
      w.cy0 = fy0 > 0 ? static_cast<int>(fy0) : 0;
      w.cy1 = fy1 < g - 1 ? static_cast<int>(fy1) : g - 1;
      w.xn = xn;
      w.yn = yn;
      w.rad2 = rad * rad;
      __builtin_prefetch(grid_start_.data() + cs.grid_first + w.cy0 * g + w.cx0);
    }
    const GridRay* items = grid_item_.data();
    for (int k = 0; k < nw; ++k) {
      const Window& w = win[k];
      __builtin_prefetch(items + grid_start_[cams_[w.s].grid_first + w.cy0 * w.g + w.cx0]);
    }
    int grown = 0;
    for (int k = 0; k < nw; ++k) {
      const Window& w = win[k];
      const CamState& cs = cams_[w.s];
      const int* start = grid_start_.data() + cs.grid_first;
      const Eigen::Vector3d pw = X - cs.center;
      int best = -1;
      double best_d2 = gate2;
      for (int cy = w.cy0; cy <= w.cy1; ++cy) {
        for (int q = start[cy * w.g + w.cx0]; q < start[cy * w.g + w.cx1 + 1]; ++q) {
          const GridRay& gr = items[q];
          const double ex = gr.x - w.xn, ey = gr.y - w.yn;
          if (ex * ex + ey * ey > w.rad2) continue;
          const double depth = pw.dot(gr.dir);
          if (depth < dmin || depth > dmax) continue;
          const double d2 = (pw - depth * gr.dir).squaredNorm();
          if (d2 > best_d2 || (best >= 0 && d2 == best_d2)) continue;
          best = q;
          best_d2 = d2;
        }
      }
      if (best >= 0) {
        const GridRay& gr = items[best];
        hc[h->rays.size()] = cs.center;
        hd[h->rays.size()] = gr.dir;
        hw[h->rays.size()] = gr.weight;
        h->rays.push_back(gr.ray);
        used |= 1ull << w.s;
        ++grown;
      }
    }
    return grown;
  };
  if (grow(h->point) == 0 && rays_[u].weight == rays_[v].weight) {
    h->mean_dist_mm = -1;  // two rays: the edge's midpoint is the linear point
    return true;
  }
  if (!Evaluate(h, hc, hd, hw)) return false;
  // The all-pairs search would also seed this marker from its other camera pairs and keep the
  // best-supported result; here the linear point of >= 3 rays (better than the seed's midpoint)
  // looks once more in the cameras still missing.
  if (h->rays.size() >= 3 && h->rays.size() < num_slots) {
    used = 0;
    for (int r : h->rays) used |= 1ull << rays_[r].slot;
    if (grow(h->point) > 0) return Evaluate(h, hc, hd, hw);
  }
  return true;
}

namespace {
// Resets a result for a new frame, keeping the vectors' storage (no allocation per frame once
// warm).
void ResetResult(FrameResult* r) {
  r->frame_index = 0;
  r->flags = 0;
  r->messages.clear();
  r->points.clear();
  r->observations.clear();
  r->cameras.clear();
  r->num_candidate_pairs = 0;
  r->num_rejected_ghosts = 0;
  r->num_rejected_residual = 0;
}
}  // namespace

void Reconstructor::Reconstruct(const FrameInput& frame, FrameResult* result) {
  ResetResult(result);
  result->frame_index = frame.frame_index;
  result_camera_of_slot_.resize(frame.cameras.size());
  for (size_t s = 0; s < frame.cameras.size(); ++s) result_camera_of_slot_[s] = frame.cameras[s].camera;
  if (!PrepareRays(frame, result)) return;
  const int num_rays = static_cast<int>(rays_.size());
  const int num_slots = static_cast<int>(cams_.size());

  // 2. Pair candidates.
  edges_.clear();
  min_sin2_ = std::pow(std::sin(options_.min_ray_angle_rad), 2);
  // Plücker moments m = (C - O) x d of the rays about the mean camera centre O: the line distance
  // of rays i, j is |d_i . m_j + m_i . d_j| / |d_i x d_j|, with no per-pair set-up.
  {
    plucker_origin_.setZero();
    int n_ok = 0;
    for (const CamState& cs : cams_)
      if (cs.ok) {
        plucker_origin_ += cs.center;
        ++n_ok;
      }
    if (n_ok > 0) plucker_origin_ /= n_ok;
    pm_.resize(num_rays);
    for (int r = 0; r < num_rays; ++r) pm_[r] = (rays_[r].center - plucker_origin_).cross(rays_[r].dir);
  }
  const double gate = options_.gate_mm;
  auto dist_bucket = [&](double d) {
    return std::min(kDistBuckets - 1, static_cast<int>(d / gate * kDistBuckets));
  };
  // Edge order by distance (kDistBuckets bins over [0, gate]): O(n), and the order within a
  // bin (raster order of the cameras) does not matter at this resolution.
  auto order_edges = [&] {
    const int ne = static_cast<int>(edges_.size());
    order_.resize(ne);
    int count[kDistBuckets + 1] = {0};
    edge_bucket_.resize(ne);
    for (int e = 0; e < ne; ++e) {
      edge_bucket_[e] = static_cast<uint8_t>(dist_bucket(edges_[e].dist));
      ++count[edge_bucket_[e] + 1];
    }
    for (int b = 0; b < kDistBuckets; ++b) count[b + 1] += count[b];
    for (int e = 0; e < ne; ++e) order_[count[edge_bucket_[e]]++] = e;
  };
  ray_hyp_.assign(num_rays, -1);
  std::vector<Hypothesis>& hyps = hyps_;
  hyps.clear();
  // Records a grown hypothesis: its rays point to it unless they sit in a larger one.
  auto add_hypothesis = [&](Hypothesis& h, const Edge& ed) {
    if (h.mean_dist_mm < 0) h.mean_dist_mm = 0.5 * ed.dist;
    const int id = static_cast<int>(hyps.size());
    for (int r : h.rays) {
      if (ray_hyp_[r] < 0 || hyps[ray_hyp_[r]].rays.size() < h.rays.size()) ray_hyp_[r] = id;
    }
    hyps.push_back(h);
  };
  auto seed_point = [&](const Edge& ed) -> Eigen::Vector3d {
    return 0.5 * (rays_[ed.u].center + ed.ti * rays_[ed.u].dir + rays_[ed.v].center +
                  ed.tj * rays_[ed.v].dir);
  };
  if (search_ == Search::kSeeded) {
    // 2-3, seeded: camera pairs one at a time over their unclaimed rays, best edges first.
    BuildGrids();
    claimed_.assign(num_rays, 0);
    live_.resize(num_slots);
    for (int s = 0; s < num_slots; ++s) {
      live_[s].clear();
      if (!cams_[s].ok) continue;
      for (int r = cams_[s].first_ray; r < cams_[s].first_ray + cams_[s].num_rays; ++r)
        live_[s].push_back(r);
    }
    auto drop_claimed = [&](std::vector<int>& l) {
      l.erase(std::remove_if(l.begin(), l.end(), [&](int r) { return claimed_[r] != 0; }),
              l.end());
    };
    // Camera pairs with the optical axes closest to perpendicular first: their rays cross at
    // wide angles, so the float pre-gate (|d_i . N_j| < gate, loose by 1 / sin of the rays'
    // angle) passes fewer pairs, coincidental crossings (ghost seeds) are rarer and a seed's
    // midpoint is more accurate. A bucket order of |axis_a x axis_b| (kPairBins bins).
    constexpr int kPairBins = 16;
    int pair_count[kPairBins + 1] = {0};
    pair_order_.clear();
    pair_bin_.clear();
    for (int a = 0; a < num_slots; ++a) {
      if (!cams_[a].ok || cams_[a].num_rays == 0) continue;
      const Eigen::Vector3d za = cams_[a].cam_from_world.R.row(2).transpose();
      for (int b = a + 1; b < num_slots; ++b) {
        if (!cams_[b].ok || cams_[b].num_rays == 0) continue;
        const double sin_ab = za.cross(cams_[b].cam_from_world.R.row(2).transpose()).norm();
        const int bin = kPairBins - 1 - std::min(kPairBins - 1, static_cast<int>(sin_ab * kPairBins));
        pair_bin_.push_back(bin);
        pair_order_.push_back(a * kMaxViews + b);
        ++pair_count[bin + 1];
      }
    }
    for (int k = 0; k < kPairBins; ++k) pair_count[k + 1] += pair_count[k];
    const int num_pairs = static_cast<int>(pair_order_.size());
    pair_sorted_.resize(num_pairs);
    for (int k = 0; k < num_pairs; ++k) pair_sorted_[pair_count[pair_bin_[k]]++] = pair_order_[k];
    for (const int ab : pair_sorted_) {
      {
        const int a = ab / kMaxViews, b = ab % kMaxViews;
        drop_claimed(live_[a]);
        if (live_[a].empty()) continue;
        drop_claimed(live_[b]);
        if (live_[b].empty()) continue;
        edges_.clear();
        SeededPairs(a, b);
        result->num_candidate_pairs += static_cast<int>(edges_.size());
        order_edges();
        for (const int e : order_) {
          const Edge& ed = edges_[e];
          const int u = ed.u, v = ed.v;
          if (claimed_[u] || claimed_[v]) continue;
          if (ray_hyp_[u] >= 0 && ray_hyp_[u] == ray_hyp_[v]) continue;
          Hypothesis h;
          h.point = seed_point(ed);
          if (!GrowSeeded(u, v, &h)) continue;
          if (h.rays.size() >= 3)
            for (int r : h.rays) claimed_[r] = 1;
          add_hypothesis(h, ed);
        }
      }
    }
  } else {
    plf_stride_ = static_cast<size_t>(num_rays) + 8;
    plf_.resize(6 * plf_stride_);
    for (int r = 0; r < num_rays; ++r) {
      for (int k = 0; k < 3; ++k) {
        plf_[k * plf_stride_ + r] = static_cast<float>(rays_[r].dir[k]);
        plf_[(3 + k) * plf_stride_ + r] = static_cast<float>(pm_[r][k]);
      }
    }
    for (int k = 0; k < 6; ++k)
      for (size_t r = num_rays; r < plf_stride_; ++r)
        plf_[k * plf_stride_ + r] = std::numeric_limits<float>::quiet_NaN();
    for (int a = 0; a < num_slots; ++a) {
      if (!cams_[a].ok || cams_[a].num_rays == 0) continue;
      for (int b = a + 1; b < num_slots; ++b) {
        if (!cams_[b].ok || cams_[b].num_rays == 0) continue;
        PairCandidates(a, b);
      }
    }
    const int num_edges = static_cast<int>(edges_.size());
    result->num_candidate_pairs = num_edges;

    // Adjacency (CSR).
    adj_start_.assign(num_rays + 1, 0);
    for (int e = 0; e < num_edges; ++e) {
      ++adj_start_[edges_[e].u + 1];
      ++adj_start_[edges_[e].v + 1];
    }
    for (int r = 0; r < num_rays; ++r) adj_start_[r + 1] += adj_start_[r];
    adj_.resize(2 * num_edges);
    {
      std::vector<int>& fill = adj_fill_;
      fill.assign(adj_start_.begin(), adj_start_.end() - 1);
      for (int e = 0; e < num_edges; ++e) {
        adj_[fill[edges_[e].u]++] = edges_[e].v;
        adj_[fill[edges_[e].v]++] = edges_[e].u;
      }
    }

    // 3. Growth, best edges first; an edge whose rays already share a hypothesis adds nothing.
    order_edges();
    if (mark_.size() < static_cast<size_t>(num_rays)) mark_.assign(num_rays, 0);
    if (stamp_ > (1u << 30)) {
      std::fill(mark_.begin(), mark_.end(), 0u);
      stamp_ = 0;
    }
    for (const int e : order_) {
      const int u = edges_[e].u, v = edges_[e].v;
      if (ray_hyp_[u] >= 0 && ray_hyp_[u] == ray_hyp_[v]) continue;
      // Both rays already in (different) points of >= 3 cameras: this pair is a ghost candidate
      // that could only win by taking rays from better-supported points; skip it early.
      if (ray_hyp_[u] >= 0 && ray_hyp_[v] >= 0 && hyps[ray_hyp_[u]].rays.size() >= 3 &&
          hyps[ray_hyp_[v]].rays.size() >= 3)
        continue;
      Hypothesis h;
      h.point = seed_point(edges_[e]);
      if (!Grow(u, v, &h)) continue;
      add_hypothesis(h, edges_[e]);
    }
  }

  // 4-6. Global resolution: most support first, then smallest mean ray distance. A bucket queue:
  // a hypothesis that lost rays has strictly less support, so it always lands in a bucket after
  // the current one.
  ray_used_.assign(num_rays, 0);
  const int num_buckets = (kMaxViews + 1) * kDistBuckets;
  buckets_.resize(num_buckets);  // all empty: every bucket used is emptied after its turn
  constexpr int kWords = ((kMaxViews + 1) * kDistBuckets + 63) / 64;
  uint64_t nonempty[kWords] = {0};
  auto push = [&](int bk, int id) {
    buckets_[bk].push_back(id);
    nonempty[bk >> 6] |= 1ull << (bk & 63);
  };
  auto next_bucket = [&](int from) {  // first non-empty bucket >= from, or num_buckets
    for (int w = from >> 6; w < kWords; ++w) {
      const uint64_t m = w == (from >> 6) ? nonempty[w] & (~0ull << (from & 63)) : nonempty[w];
      if (m) return std::min(num_buckets, (w << 6) + __builtin_ctzll(m));
    }
    return num_buckets;
  };
  auto bucket_of = [&](const Hypothesis& h) {
    return (kMaxViews - h.rays.size()) * kDistBuckets + dist_bucket(h.mean_dist_mm);
  };
  for (int id = 0; id < static_cast<int>(hyps.size()); ++id) push(bucket_of(hyps[id]), id);
  for (int b = next_bucket(0); b < num_buckets; b = next_bucket(b + 1)) {
    for (size_t k = 0; k < buckets_[b].size(); ++k) {
      Hypothesis& h = hyps[buckets_[b][k]];
      const int before = h.rays.size();
      int kept = 0;
      for (int i = 0; i < before; ++i)
        if (!ray_used_[h.rays[i]]) h.rays[kept++] = h.rays[i];
      h.rays.n = kept;
      if (h.rays.size() < 2) continue;
      if (h.rays.size() != before) {
        if (!Evaluate(&h)) continue;
        push(std::max(b + 1, bucket_of(h)), buckets_[b][k]);
        continue;
      }
      // h.point is the linear point of exactly these rays (Grow / Evaluate).
      RayList rays = h.rays;
      Finish(rays, result, &h.point);
    }
    buckets_[b].clear();
  }
}

void Reconstructor::TriangulateKnown(const FrameInput& frame,
                                     const std::vector<std::vector<std::pair<int, int>>>& tracks,
                                     FrameResult* result) {
  ResetResult(result);
  result->frame_index = frame.frame_index;
  result_camera_of_slot_.resize(frame.cameras.size());
  for (size_t s = 0; s < frame.cameras.size(); ++s) result_camera_of_slot_[s] = frame.cameras[s].camera;
  PrepareRays(frame, result);
  // (slot, centroid) -> ray, flat: known_ray_of_[known_first_[slot] + centroid].
  const int num_slots = static_cast<int>(frame.cameras.size());
  known_first_.resize(num_slots + 1);
  known_first_[0] = 0;
  for (int s = 0; s < num_slots; ++s)
    known_first_[s + 1] = known_first_[s] + static_cast<int>(frame.cameras[s].centroids_px.rows());
  known_ray_of_.assign(known_first_[num_slots], -1);
  for (int r = 0; r < static_cast<int>(rays_.size()); ++r)
    known_ray_of_[known_first_[rays_[r].slot] + rays_[r].centroid] = r;
  ray_used_.assign(rays_.size(), 0);
  const ReconstructOptions saved = options_;
  options_.max_unexplained_views = 1 << 30;   // the oracle keeps every track
  options_.max_residual_px = 1e30;
  keep_all_views_ = true;
  for (const auto& track : tracks) {
    RayList rays;
    uint64_t used = 0;
    for (auto [slot, centroid] : track) {
      if (slot < 0 || slot >= num_slots || centroid < 0 ||
          centroid >= known_first_[slot + 1] - known_first_[slot])
        continue;
      const int r = known_ray_of_[known_first_[slot] + centroid];
      if (r < 0 || (used >> slot & 1)) continue;
      used |= 1ull << slot;
      rays.push_back(r);
    }
    const size_t before = result->points.size();
    if (rays.size() < 2 || !Finish(rays, result) || result->points.size() == before) {
      ReconstructedPoint p;
      p.position_mm.setConstant(NAN);
      p.rms_residual_px = p.rms_residual_mm = NAN;
      p.first_observation = static_cast<int>(result->observations.size());
      result->points.push_back(p);
    }
  }
  options_ = saved;
  keep_all_views_ = false;
}

}  // namespace ptm
