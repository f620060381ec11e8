#include "ptm/calib/wand_calibration.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <map>
#include <memory>
#include <numeric>
#include <set>
#include <sstream>

#include <Eigen/Dense>
#include <ceres/ceres.h>
#include <opencv2/calib3d.hpp>
#include <opencv2/core.hpp>

namespace ptm {

namespace {

constexpr int kI = Intrinsics::kNumParams;  // 7

double Seconds(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

double Percentile(std::vector<double> v, double q) {
  if (v.empty()) return 0.0;
  std::sort(v.begin(), v.end());
  const double pos = q * static_cast<double>(v.size() - 1);
  const size_t i = static_cast<size_t>(std::floor(pos));
  const size_t j = std::min(i + 1, v.size() - 1);
  return v[i] + (pos - static_cast<double>(i)) * (v[j] - v[i]);
}

// Cross-ratio of four positions on a line, (c - a)(d - b) / ((c - b)(d - a)).
double CrossRatio(double a, double b, double c, double d) {
  return (c - a) * (d - b) / ((c - b) * (d - a));
}

// The two invariants of a wand read in this order: ratio |12|/|13| (3 markers) or the
// cross-ratios of (1234) and (2345) (5 markers).
std::vector<double> WandInvariants(const std::vector<double>& s) {
  if (s.size() == 3) return {(s[1] - s[0]) / (s[2] - s[0])};
  return {CrossRatio(s[0], s[1], s[2], s[3]), CrossRatio(s[1], s[2], s[3], s[4])};
}

// Normalised undistorted coordinates of a pixel.
bool Normalize(const Intrinsics& intr, const Eigen::Vector2d& px, Eigen::Vector2d* xy) {
  double x, y;
  if (!UndistortNormalized(intr, (px.x() - intr.cx) / intr.alpha, (px.y() - intr.cy) / intr.alpha,
                           &x, &y)) {
    return false;
  }
  *xy = Eigen::Vector2d(x, y);
  return true;
}

Eigen::Vector2d ProjectPx(const FixedCamera& cam, const Eigen::Vector3d& X) {
  Eigen::Vector2d px(NAN, NAN);
  Project(cam.intrinsics, cam.cam_from_world * X, &px);
  return px;
}

// Pose block [angle-axis, t] of cam_from_world.
std::array<double, 6> PoseParams(const Rigidd& cam_from_world) {
  const Eigen::Vector3d aa = AngleAxisFromRotation(cam_from_world.R);
  return {aa.x(), aa.y(), aa.z(), cam_from_world.t.x(), cam_from_world.t.y(), cam_from_world.t.z()};
}

// Reprojection residual (px) of wand marker k at p + s_k d in a camera (intrinsics, pose); the
// wand block is [p (3), d (3)], d on the unit sphere.
struct WandCost {
  WandCost(double s, const Eigen::Vector2d& px) : s_(s), observed_(px) {}

  template <typename T>
  bool operator()(const T* intr, const T* pose, const T* wand, T* residual) const {
    const T* p = wand;
    const T* d = wand + 3;
    const Vec3<T> X(p[0] + T(s_) * d[0], p[1] + T(s_) * d[1], p[2] + T(s_) * d[2]);
    const Vec3<T> Xc = Rigid<T>::FromParams(pose) * X;
    T pixel[2];
    if (!ProjectCamPoint(intr, Xc.data(), pixel)) return false;
    residual[0] = pixel[0] - T(observed_.x());
    residual[1] = pixel[1] - T(observed_.y());
    return true;
  }

  double s_;
  Eigen::Vector2d observed_;
};

// Residuals (px) of all K markers of one sighting by a pan-tilt camera at its encoder angles;
// the head chain is computed once per sighting.
template <int K>
struct PanTiltWandCost {
  PanTiltWandCost(const std::vector<double>& s, const PointsX2& px, double pan, double tilt)
      : pan_(pan), tilt_(tilt) {
    for (int k = 0; k < K; ++k) {
      s_[k] = s[k];
      obs_[k] = px.row(k).transpose();
    }
  }

  template <typename T>
  bool operator()(const T* intr, const T* head, const T* wand, T* residual) const {
    const Rigid<T> cam_from_world = CamFromWorld<T>(head, T(pan_), T(tilt_));
    for (int k = 0; k < K; ++k) {
      const Vec3<T> X(wand[0] + T(s_[k]) * wand[3], wand[1] + T(s_[k]) * wand[4],
                      wand[2] + T(s_[k]) * wand[5]);
      const Vec3<T> Xc = cam_from_world * X;
      T pixel[2];
      if (!ProjectCamPoint(intr, Xc.data(), pixel)) return false;
      residual[2 * k] = pixel[0] - T(obs_[k].x());
      residual[2 * k + 1] = pixel[1] - T(obs_[k].y());
    }
    return true;
  }

  double pan_, tilt_;
  double s_[K];
  Eigen::Vector2d obs_[K];
};

// Reprojection residual (px) of a known world point under a pose with the intrinsics held.
struct ResectionCost {
  ResectionCost(const Intrinsics& intr, const Eigen::Vector3d& X, const Eigen::Vector2d& px)
      : intr_(intr.ToParams()), X_(X), observed_(px) {}

  template <typename T>
  bool operator()(const T* pose, T* residual) const {
    const Vec3<T> Xc = Rigid<T>::FromParams(pose) * X_.cast<T>();
    T intr[kI];
    for (int i = 0; i < kI; ++i) intr[i] = T(intr_[i]);
    T pixel[2];
    if (!ProjectCamPoint(intr, Xc.data(), pixel)) return false;
    residual[0] = pixel[0] - T(observed_.x());
    residual[1] = pixel[1] - T(observed_.y());
    return true;
  }

  std::array<double, kI> intr_;
  Eigen::Vector3d X_;
  Eigen::Vector2d observed_;
};

class CostCallback : public ceres::IterationCallback {
 public:
  CostCallback(int stage, std::vector<double>* costs, const std::function<void(int, int, double)>& f)
      : stage_(stage), costs_(costs), f_(f) {}
  ceres::CallbackReturnType operator()(const ceres::IterationSummary& s) override {
    costs_->push_back(s.cost);
    if (f_) f_(stage_, s.iteration, s.cost);
    return ceres::SOLVER_CONTINUE;
  }

 private:
  int stage_;
  std::vector<double>* costs_;
  const std::function<void(int, int, double)>& f_;
};

Rigidd FromCv(const cv::Mat& R, const cv::Mat& t) {
  Rigidd r;
  for (int i = 0; i < 3; ++i) {
    for (int j = 0; j < 3; ++j) r.R(i, j) = R.at<double>(i, j);
    r.t[i] = t.at<double>(i);
  }
  return r;
}

}  // namespace

// ---- Models and options ------------------------------------------------------------------------

bool WandModel::IsValid(std::string* why) const {
  auto fail = [&](const std::string& m) {
    if (why) *why = "wand: " + m;
    return false;
  };
  if (num_markers() != 3 && num_markers() != 5) {
    return fail("needs 3 or 5 marker offsets, got " + std::to_string(num_markers()));
  }
  for (int i = 0; i < num_markers(); ++i) {
    if (!std::isfinite(offsets_mm[i])) return fail("offset " + std::to_string(i) + " is not finite");
    if (i > 0 && !(offsets_mm[i] > offsets_mm[i - 1] + 1.0)) {
      return fail("offsets must increase by more than 1 mm (offset " + std::to_string(i) + ")");
    }
  }
  const std::vector<double> inv = WandInvariants(offsets_mm);
  if (inv.size() == 1 && std::abs(inv[0] - 0.5) < 0.1) {
    return fail("the middle marker is too near the centre (ratio " + std::to_string(inv[0]) +
                "): the wand's two ends cannot be told apart");
  }
  if (inv.size() == 2 && std::abs(inv[0] - inv[1]) < 0.1 * std::abs(inv[0])) {
    return fail("the spacing is symmetric (cross-ratios " + std::to_string(inv[0]) + ", " +
                std::to_string(inv[1]) + "): the wand's two ends cannot be told apart");
  }
  return true;
}

bool WandDetectionOptions::Check(std::string* why) const {
  if (!(max_line_distance_px > 0)) {
    if (why) *why = "max_line_distance_px must be > 0";
    return false;
  }
  if (!(max_ratio_error > 0)) {
    if (why) *why = "max_ratio_error must be > 0";
    return false;
  }
  if (max_centroids < 3) {
    if (why) *why = "max_centroids must be >= 3";
    return false;
  }
  return true;
}

bool WandCalibrationOptions::Check(std::string* why) const {
  auto fail = [&](const std::string& m) {
    if (why) *why = m;
    return false;
  };
  if (min_sightings < 5) return fail("min_sightings must be >= 5, got " + std::to_string(min_sightings));
  if (min_shared_frames < 8) {
    return fail("min_shared_frames must be >= 8, got " + std::to_string(min_shared_frames));
  }
  if (!(coarse_loss_scale_px > 0) || !(loss_scale_px > 0) || !(outlier_threshold_px > 0)) {
    return fail("loss scales and outlier_threshold_px must be > 0");
  }
  if (!(max_outlier_fraction >= 0 && max_outlier_fraction <= 1)) {
    return fail("max_outlier_fraction must be in [0, 1]");
  }
  if (max_num_iterations < 1) return fail("max_num_iterations must be >= 1");
  if (num_threads < 1) return fail("num_threads must be >= 1");
  return true;
}

bool BumpOptions::Check(std::string* why) const {
  if (!(max_displacement_px > 0)) {
    if (why) *why = "max_displacement_px must be > 0";
    return false;
  }
  if (min_sightings < 3) {
    if (why) *why = "min_sightings must be >= 3";
    return false;
  }
  return true;
}

bool WandCalibrationSummary::IsValid(std::string* why) const {
  if (status != CalibStatus::kSuccess) {
    if (why) *why = ToString(status) + ": " + message;
    return false;
  }
  for (const FixedCamera& c : cameras) {
    std::string w;
    if (!c.intrinsics.IsValid(&w) || !c.cam_from_world.R.allFinite() ||
        !c.cam_from_world.t.allFinite()) {
      if (why) *why = "camera " + c.id + ": " + (w.empty() ? "non-finite pose" : w);
      return false;
    }
  }
  return true;
}

Camera FixedCamera::ToCamera() const {
  PanTiltHead head;
  const Rigidd world_from_cam = cam_from_world.Inverse();
  head.base_rotation = AngleAxisFromRotation(world_from_cam.R);
  head.base_translation = world_from_cam.t;
  return Camera(id, intrinsics, head);
}

// ---- Detection ---------------------------------------------------------------------------------

std::optional<PointsX2> DetectWand(const PointsX2& centroids, const WandModel& wand,
                                   const WandDetectionOptions& options) {
  const int n = static_cast<int>(centroids.rows());
  const int K = wand.num_markers();
  if (n < K || n > options.max_centroids || (K != 3 && K != 5)) return std::nullopt;
  const std::vector<double> expected = WandInvariants(wand.offsets_mm);
  std::optional<PointsX2> found;
  std::set<std::vector<int>> found_sets;
  for (int i = 0; i < n; ++i) {
    for (int j = 0; j < n; ++j) {
      if (i == j) continue;
      const Eigen::Vector2d a = centroids.row(i).transpose(), b = centroids.row(j).transpose();
      const Eigen::Vector2d ab = b - a;
      const double len = ab.norm();
      if (!(len > 4.0)) continue;
      const Eigen::Vector2d u = ab / len;
      std::vector<std::pair<double, int>> inner;
      for (int m = 0; m < n; ++m) {
        if (m == i || m == j) continue;
        const Eigen::Vector2d am = centroids.row(m).transpose() - a;
        const double t = am.dot(u);
        const double dist = std::abs(am.x() * u.y() - am.y() * u.x());
        if (t > 0 && t < len && dist <= options.max_line_distance_px) inner.push_back({t, m});
      }
      if (static_cast<int>(inner.size()) != K - 2) continue;
      std::sort(inner.begin(), inner.end());
      std::vector<double> pos{0.0};
      std::vector<int> idx{i};
      for (const auto& [t, m] : inner) {
        pos.push_back(t);
        idx.push_back(m);
      }
      pos.push_back(len);
      idx.push_back(j);
      const std::vector<double> got = WandInvariants(pos);
      bool ok = true;
      for (size_t q = 0; q < got.size(); ++q) {
        const double scale = K == 3 ? 1.0 : std::abs(expected[q]);
        ok = ok && std::abs(got[q] - expected[q]) <= options.max_ratio_error * scale;
      }
      if (!ok) continue;
      std::vector<int> key = idx;
      std::sort(key.begin(), key.end());
      if (!found_sets.insert(key).second) return std::nullopt;  // both readings fit: ambiguous
      if (found_sets.size() > 1) return std::nullopt;           // two wands
      PointsX2 out(K, 2);
      for (int k = 0; k < K; ++k) out.row(k) = centroids.row(idx[k]);
      found = out;
    }
  }
  return found;
}

// ---- Triangulation -----------------------------------------------------------------------------

std::optional<Eigen::Vector3d> TriangulatePoint(const std::vector<const FixedCamera*>& cameras,
                                                const std::vector<Eigen::Vector2d>& pixels) {
  const int n = static_cast<int>(cameras.size());
  if (n < 2 || static_cast<int>(pixels.size()) != n) return std::nullopt;
  std::vector<Eigen::Vector2d> xy(n);
  for (int i = 0; i < n; ++i) {
    if (!pixels[i].allFinite() || !Normalize(cameras[i]->intrinsics, pixels[i], &xy[i])) {
      return std::nullopt;
    }
  }
  std::vector<double> w(n, 1.0);
  Eigen::Vector3d X = Eigen::Vector3d::Zero();
  for (int iter = 0; iter < 3; ++iter) {
    Eigen::MatrixXd A(2 * n, 3);
    Eigen::VectorXd b(2 * n);
    for (int i = 0; i < n; ++i) {
      const Rigidd& P = cameras[i]->cam_from_world;
      for (int r = 0; r < 2; ++r) {
        A.row(2 * i + r) = w[i] * (xy[i][r] * P.R.row(2) - P.R.row(r));
        b[2 * i + r] = w[i] * (P.t[r] - xy[i][r] * P.t[2]);
      }
    }
    X = A.colPivHouseholderQr().solve(b);
    // Reweight by 1 / depth: the rows become normalised-plane reprojection errors.
    for (int i = 0; i < n; ++i) {
      const double z = (cameras[i]->cam_from_world * X).z();
      if (!(z > 0)) return std::nullopt;
      w[i] = 1.0 / z;
    }
  }
  if (!X.allFinite()) return std::nullopt;
  return X;
}

PointsX3 TriangulateStaticMarkers(const std::vector<FixedCamera>& cameras,
                                  const std::vector<PointsX2>& centroids, double max_px,
                                  int min_views, double merge_mm) {
  const int C = static_cast<int>(cameras.size());
  if (static_cast<int>(centroids.size()) != C) {
    throw std::invalid_argument("TriangulateStaticMarkers: " + std::to_string(centroids.size()) +
                                " centroid sets for " + std::to_string(C) + " cameras");
  }
  const int need = std::min(min_views, C);
  struct Candidate {
    Eigen::Vector3d X;
    int support;
    double rms;
  };
  std::vector<Candidate> cands;
  auto support_of = [&](const Eigen::Vector3d& X, std::vector<const FixedCamera*>* cams,
                        std::vector<Eigen::Vector2d>* px) {
    for (int c = 0; c < C; ++c) {
      const Eigen::Vector2d p = ProjectPx(cameras[c], X);
      if (!p.allFinite()) continue;
      double best = max_px;
      int bi = -1;
      for (Eigen::Index k = 0; k < centroids[c].rows(); ++k) {
        const double d = (centroids[c].row(k).transpose() - p).norm();
        if (d <= best) {
          best = d;
          bi = static_cast<int>(k);
        }
      }
      if (bi >= 0) {
        cams->push_back(&cameras[c]);
        px->push_back(centroids[c].row(bi).transpose());
      }
    }
  };
  for (int a = 0; a < C; ++a) {
    for (int b = a + 1; b < C; ++b) {
      for (Eigen::Index i = 0; i < centroids[a].rows(); ++i) {
        for (Eigen::Index j = 0; j < centroids[b].rows(); ++j) {
          const auto X0 = TriangulatePoint({&cameras[a], &cameras[b]},
                                           {centroids[a].row(i).transpose(),
                                            centroids[b].row(j).transpose()});
          if (!X0) continue;
          if ((ProjectPx(cameras[a], *X0) - centroids[a].row(i).transpose()).norm() > max_px ||
              (ProjectPx(cameras[b], *X0) - centroids[b].row(j).transpose()).norm() > max_px) {
            continue;
          }
          std::vector<const FixedCamera*> cams;
          std::vector<Eigen::Vector2d> px;
          support_of(*X0, &cams, &px);
          if (static_cast<int>(cams.size()) < need) continue;
          const auto X = TriangulatePoint(cams, px);
          if (!X) continue;
          double ss = 0;
          for (size_t v = 0; v < cams.size(); ++v) ss += (ProjectPx(*cams[v], *X) - px[v]).squaredNorm();
          cands.push_back({*X, static_cast<int>(cams.size()), std::sqrt(ss / cams.size())});
        }
      }
    }
  }
  std::sort(cands.begin(), cands.end(), [](const Candidate& x, const Candidate& y) {
    return x.support != y.support ? x.support > y.support : x.rms < y.rms;
  });
  std::vector<Eigen::Vector3d> kept;
  for (const Candidate& c : cands) {
    bool dup = false;
    for (const auto& k : kept) dup = dup || (k - c.X).norm() < merge_mm;
    if (!dup) kept.push_back(c.X);
  }
  PointsX3 out(static_cast<Eigen::Index>(kept.size()), 3);
  for (size_t i = 0; i < kept.size(); ++i) out.row(static_cast<Eigen::Index>(i)) = kept[i].transpose();
  return out;
}

// ---- Floor frame -------------------------------------------------------------------------------

namespace {

// world_from_calib minimising sum |B_i - (R A_i + t)|^2 (Kabsch, proper rotation).
Rigidd Kabsch(const std::vector<Eigen::Vector3d>& A, const std::vector<Eigen::Vector3d>& B,
              double* rms) {
  Eigen::Vector3d ca = Eigen::Vector3d::Zero(), cb = Eigen::Vector3d::Zero();
  for (size_t i = 0; i < A.size(); ++i) {
    ca += A[i];
    cb += B[i];
  }
  ca /= static_cast<double>(A.size());
  cb /= static_cast<double>(B.size());
  Eigen::Matrix3d H = Eigen::Matrix3d::Zero();
  for (size_t i = 0; i < A.size(); ++i) H += (A[i] - ca) * (B[i] - cb).transpose();
  Eigen::JacobiSVD<Eigen::Matrix3d> svd(H, Eigen::ComputeFullU | Eigen::ComputeFullV);
  Eigen::Matrix3d D = Eigen::Matrix3d::Identity();
  D(2, 2) = (svd.matrixV() * svd.matrixU().transpose()).determinant() < 0 ? -1.0 : 1.0;
  Rigidd r;
  r.R = svd.matrixV() * D * svd.matrixU().transpose();
  r.t = cb - r.R * ca;
  double ss = 0;
  for (size_t i = 0; i < A.size(); ++i) ss += (B[i] - r * A[i]).squaredNorm();
  *rms = std::sqrt(ss / static_cast<double>(A.size()));
  return r;
}

}  // namespace

FloorAlignment AlignFloorFrame(const PointsX3& model_in_world, const PointsX3& measured,
                               double max_rms_mm) {
  FloorAlignment out;
  const int M = static_cast<int>(model_in_world.rows());
  const int P = static_cast<int>(measured.rows());
  if (M < 3 || M > 4) {
    out.message = "floor frame: needs 3 or 4 model markers, got " + std::to_string(M);
    return out;
  }
  if (P < M) {
    out.message = "floor frame: " + std::to_string(P) + " markers were triangulated, the frame has " +
                  std::to_string(M) + " (is it in view of at least 3 cameras?)";
    return out;
  }
  if (P > 10) {
    out.message = "floor frame: " + std::to_string(P) + " markers triangulated, at most 10 allowed";
    return out;
  }
  std::vector<Eigen::Vector3d> B(M);
  for (int i = 0; i < M; ++i) B[i] = model_in_world.row(i).transpose();
  double best = INFINITY, second = INFINITY;
  std::vector<int> idx(M), best_idx;
  std::function<void(int, std::vector<bool>&)> rec = [&](int m, std::vector<bool>& used) {
    if (m == M) {
      std::vector<Eigen::Vector3d> A(M);
      for (int i = 0; i < M; ++i) A[i] = measured.row(idx[i]).transpose();
      double rms;
      const Rigidd r = Kabsch(A, B, &rms);
      if (rms < best) {
        second = best;
        best = rms;
        best_idx = idx;
        out.world_from_calib = r;
      } else if (rms < second) {
        second = rms;
      }
      return;
    }
    for (int p = 0; p < P; ++p) {
      if (used[p]) continue;
      used[p] = true;
      idx[m] = p;
      rec(m + 1, used);
      used[p] = false;
    }
  };
  std::vector<bool> used(P, false);
  rec(0, used);
  out.rms_mm = best;
  out.assignment = best_idx;
  if (!(best <= max_rms_mm)) {
    std::ostringstream s;
    s << "floor frame: no assignment of the " << P << " triangulated markers fits the frame (best "
      << best << " mm RMS > " << max_rms_mm << " mm)";
    out.message = s.str();
    return out;
  }
  if (second <= max_rms_mm) {
    std::ostringstream s;
    s << "floor frame: ambiguous, two assignments fit (" << best << " and " << second
      << " mm RMS); use arms of different lengths";
    out.message = s.str();
    return out;
  }
  out.ok = true;
  out.message = "ok";
  return out;
}

void ApplyWorldFrame(const Rigidd& world_from_calib, std::vector<FixedCamera>* cameras) {
  const Rigidd calib_from_world = world_from_calib.Inverse();
  for (FixedCamera& c : *cameras) c.cam_from_world = c.cam_from_world * calib_from_world;
}

// ---- Calibration -------------------------------------------------------------------------------

namespace {

// Checks sightings against the cameras and the wand; empty string when fine.
std::string CheckSightings(int num_cameras, const WandModel& wand,
                           const std::vector<WandSighting>& sightings) {
  std::set<std::pair<int, int>> seen;
  for (size_t i = 0; i < sightings.size(); ++i) {
    const WandSighting& s = sightings[i];
    const std::string where = "sighting " + std::to_string(i) + " (frame " + std::to_string(s.frame) +
                              ", camera " + std::to_string(s.camera) + "): ";
    if (s.camera < 0 || s.camera >= num_cameras) {
      return where + "camera index out of range (" + std::to_string(num_cameras) + " cameras)";
    }
    if (s.pixels.rows() != wand.num_markers()) {
      return where + std::to_string(s.pixels.rows()) + " markers, the wand has " +
             std::to_string(wand.num_markers());
    }
    if (!s.pixels.allFinite()) return where + "non-finite pixel";
    if (!seen.insert({s.frame, s.camera}).second) return where + "duplicate (frame, camera)";
  }
  return "";
}

}  // namespace

WandCalibrationSummary CalibrateWand(const std::vector<FixedCamera>& initial,
                                     const WandModel& wand,
                                     const std::vector<WandSighting>& sightings,
                                     const WandCalibrationOptions& options) {
  const auto t0 = std::chrono::steady_clock::now();
  WandCalibrationSummary out;
  out.cameras = initial;
  std::string why;
  if (!wand.IsValid(&why) || !options.Check(&why)) {
    out.message = why;
    return out;
  }
  const int C = static_cast<int>(initial.size());
  if (C < 2) {
    out.message = "wand calibration needs at least 2 cameras, got " + std::to_string(C);
    return out;
  }
  for (const FixedCamera& c : initial) {
    if (!c.intrinsics.IsValid(&why)) {
      out.message = "camera " + c.id + ": " + why;
      return out;
    }
  }
  why = CheckSightings(C, wand, sightings);
  if (!why.empty()) {
    out.message = why;
    return out;
  }
  const int K = wand.num_markers();
  const double L = wand.length_mm();

  // Sightings per camera and per frame.
  std::vector<std::vector<int>> of_camera(C);
  std::map<int, std::vector<int>> of_frame;
  for (size_t i = 0; i < sightings.size(); ++i) {
    of_camera[sightings[i].camera].push_back(static_cast<int>(i));
    of_frame[sightings[i].frame].push_back(static_cast<int>(i));
  }
  for (int c = 0; c < C; ++c) {
    if (static_cast<int>(of_camera[c].size()) < options.min_sightings) {
      out.status = CalibStatus::kTooFewObservations;
      out.message = "camera " + initial[c].id + " saw the wand in " +
                    std::to_string(of_camera[c].size()) + " frames, at least " +
                    std::to_string(options.min_sightings) + " are needed (wave through its view)";
      return out;
    }
  }

  // Normalised coordinates with the initial intrinsics, per sighting and marker.
  std::vector<std::vector<Eigen::Vector2d>> norm(sightings.size());
  std::vector<bool> norm_ok(sightings.size(), true);
  for (size_t i = 0; i < sightings.size(); ++i) {
    norm[i].resize(K);
    for (int k = 0; k < K; ++k) {
      norm_ok[i] = norm_ok[i] && Normalize(initial[sightings[i].camera].intrinsics,
                                           sightings[i].pixels.row(k).transpose(), &norm[i][k]);
    }
  }

  // Shared frames per pair.
  std::vector<std::vector<std::vector<std::pair<int, int>>>> shared(
      C, std::vector<std::vector<std::pair<int, int>>>(C));
  for (const auto& [f, idx] : of_frame) {
    for (int a : idx) {
      for (int b : idx) {
        if (sightings[a].camera != sightings[b].camera && norm_ok[a] && norm_ok[b]) {
          shared[sightings[a].camera][sightings[b].camera].push_back({a, b});
        }
      }
    }
  }
  int ref = 0;
  size_t ref_count = 0;
  for (int c = 0; c < C; ++c) {
    size_t n = 0;
    for (int d = 0; d < C; ++d) n += shared[c][d].size();
    if (n > ref_count) {
      ref_count = n;
      ref = c;
    }
  }
  out.reference_camera = ref;

  // Spanning tree (Prim on the shared-frame counts), each edge an essential-matrix pose.
  std::vector<bool> placed(C, false);
  placed[ref] = true;
  out.cameras[ref].cam_from_world = Rigidd();
  for (int step = 1; step < C; ++step) {
    int ba = -1, bb = -1;
    size_t bn = 0;
    for (int a = 0; a < C; ++a) {
      if (!placed[a]) continue;
      for (int b = 0; b < C; ++b) {
        if (!placed[b] && shared[a][b].size() > bn) {
          bn = shared[a][b].size();
          ba = a;
          bb = b;
        }
      }
    }
    if (ba < 0 || static_cast<int>(bn) < options.min_shared_frames) {
      std::string missing;
      for (int c = 0; c < C; ++c) {
        if (!placed[c]) missing += (missing.empty() ? "" : ", ") + initial[c].id;
      }
      out.status = CalibStatus::kTooFewObservations;
      out.message = "cameras " + missing + " share fewer than " +
                    std::to_string(options.min_shared_frames) +
                    " wand frames with the calibrated ones (wave where they overlap)";
      return out;
    }
    std::vector<cv::Point2d> pa, pb;
    for (const auto& [ia, ib] : shared[ba][bb]) {
      for (int k = 0; k < K; ++k) {
        pa.emplace_back(norm[ia][k].x(), norm[ia][k].y());
        pb.emplace_back(norm[ib][k].x(), norm[ib][k].y());
      }
    }
    const double thr = 1.0 / initial[bb].intrinsics.alpha;
    cv::Mat mask;
    const cv::Mat E = cv::findEssentialMat(pa, pb, 1.0, cv::Point2d(0, 0), cv::RANSAC, 0.999, thr, mask);
    if (E.rows != 3 || E.cols != 3) {
      out.status = CalibStatus::kUnobservable;
      out.message = "no essential matrix between cameras " + initial[ba].id + " and " +
                    initial[bb].id + " (the wand frames they share are degenerate)";
      return out;
    }
    cv::Mat R, t;
    cv::recoverPose(E, pa, pb, R, t, 1.0, cv::Point2d(0, 0), mask);
    const Rigidd b_from_a_unit = FromCv(R, t);
    // Scale: the median length of the wand triangulated by the pair in a's frame.
    FixedCamera ca = initial[ba], cb = initial[bb];
    ca.cam_from_world = Rigidd();
    cb.cam_from_world = b_from_a_unit;
    std::vector<double> lengths;
    for (const auto& [ia, ib] : shared[ba][bb]) {
      const auto X0 = TriangulatePoint({&ca, &cb}, {sightings[ia].pixels.row(0).transpose(),
                                                    sightings[ib].pixels.row(0).transpose()});
      const auto X1 = TriangulatePoint({&ca, &cb}, {sightings[ia].pixels.row(K - 1).transpose(),
                                                    sightings[ib].pixels.row(K - 1).transpose()});
      if (X0 && X1) lengths.push_back((*X1 - *X0).norm());
    }
    if (lengths.size() < 5) {
      out.status = CalibStatus::kUnobservable;
      out.message = "cameras " + initial[ba].id + " and " + initial[bb].id +
                    ": the wand cannot be triangulated from their relative pose";
      return out;
    }
    const double scale = L / Percentile(lengths, 0.5);
    Rigidd b_from_a = b_from_a_unit;
    b_from_a.t *= scale;
    out.cameras[bb].cam_from_world = b_from_a * out.cameras[ba].cam_from_world;
    placed[bb] = true;
  }

  // Initial wand poses: markers triangulated from every camera of the frame.
  std::vector<int> frames;
  std::vector<std::array<double, 6>> wp;  // [first marker, unit direction]
  std::vector<std::vector<int>> frame_sightings;
  for (const auto& [f, idx] : of_frame) {
    if (idx.size() < 2) continue;
    std::vector<const FixedCamera*> cams;
    for (int i : idx) cams.push_back(&out.cameras[sightings[i].camera]);
    auto tri = [&](int k) {
      std::vector<Eigen::Vector2d> px;
      for (int i : idx) px.push_back(sightings[i].pixels.row(k).transpose());
      return TriangulatePoint(cams, px);
    };
    const auto X0 = tri(0), X1 = tri(K - 1);
    if (!X0 || !X1 || !((*X1 - *X0).norm() > 0.2 * L)) continue;
    const Eigen::Vector3d d = (*X1 - *X0).normalized();
    const Eigen::Vector3d mid = 0.5 * (*X0 + *X1) - 0.5 * L * d;
    frames.push_back(f);
    wp.push_back({mid.x(), mid.y(), mid.z(), d.x(), d.y(), d.z()});
    frame_sightings.push_back(idx);
  }
  const int F = static_cast<int>(frames.size());
  if (F < options.min_sightings) {
    out.status = CalibStatus::kTooFewObservations;
    out.message = "only " + std::to_string(F) + " wand frames seen by two or more cameras could be "
                  "triangulated, at least " + std::to_string(options.min_sightings) + " needed";
    return out;
  }
  out.init_time_s = Seconds(t0);

  // Bundle adjustment.
  std::vector<std::array<double, kI>> intr(C);
  std::vector<std::array<double, 6>> pose(C);
  for (int c = 0; c < C; ++c) {
    intr[c] = initial[c].intrinsics.ToParams();
    pose[c] = PoseParams(out.cameras[c].cam_from_world);
  }
  std::vector<int> fixed_intr;
  if (!options.estimate_focal_and_center) fixed_intr.insert(fixed_intr.end(), {0, 1, 2});
  if (!options.estimate_radial_distortion) fixed_intr.insert(fixed_intr.end(), {3, 4});
  if (!options.estimate_tangential_distortion) fixed_intr.insert(fixed_intr.end(), {5, 6});
  std::vector<bool> inlier(sightings.size(), true);

  auto solve = [&](int stage, double loss_scale) -> ceres::Solver::Summary {
    ceres::Problem::Options po;
    po.loss_function_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
    ceres::Problem problem(po);
    ceres::HuberLoss loss(loss_scale);
    auto* ordering = new ceres::ParameterBlockOrdering;
    for (int f = 0; f < F; ++f) {
      bool any = false;
      for (int i : frame_sightings[f]) {
        if (!inlier[i]) continue;
        any = true;
        const int c = sightings[i].camera;
        for (int k = 0; k < K; ++k) {
          auto* cost = new ceres::AutoDiffCostFunction<WandCost, 2, kI, 6, 6>(
              new WandCost(wand.offsets_mm[k] - wand.offsets_mm[0], sightings[i].pixels.row(k).transpose()));
          problem.AddResidualBlock(cost, &loss, intr[c].data(), pose[c].data(), wp[f].data());
        }
      }
      if (any) {
        problem.SetManifold(wp[f].data(),
                            new ceres::ProductManifold<ceres::EuclideanManifold<3>,
                                                       ceres::SphereManifold<3>>());
        ordering->AddElementToGroup(wp[f].data(), 0);
      }
    }
    for (int c = 0; c < C; ++c) {
      ordering->AddElementToGroup(intr[c].data(), 1);
      ordering->AddElementToGroup(pose[c].data(), 1);
      if (!fixed_intr.empty()) {
        problem.SetManifold(intr[c].data(), new ceres::SubsetManifold(kI, fixed_intr));
      }
    }
    problem.SetParameterBlockConstant(pose[ref].data());
    ceres::Solver::Options so;
    so.linear_solver_type = ceres::DENSE_SCHUR;
    so.linear_solver_ordering.reset(ordering);
    so.max_num_iterations = options.max_num_iterations;
    so.function_tolerance = options.function_tolerance;
    so.num_threads = options.num_threads;
    CostCallback cb(stage, &out.cost_per_iteration, options.progress);
    so.callbacks.push_back(&cb);
    so.update_state_every_iteration = false;
    ceres::Solver::Summary summary;
    ceres::Solve(so, &problem, &summary);
    return summary;
  };

  // Residual norms of a sighting's markers at the current values.
  auto residuals = [&](int i, std::vector<double>* norms) {
    const int c = sightings[i].camera;
    const int f = static_cast<int>(std::lower_bound(frames.begin(), frames.end(), sightings[i].frame) -
                                   frames.begin());
    for (int k = 0; k < K; ++k) {
      WandCost wc(wand.offsets_mm[k] - wand.offsets_mm[0], sightings[i].pixels.row(k).transpose());
      double r[2];
      if (!wc(intr[c].data(), pose[c].data(), wp[f].data(), r)) {
        norms->push_back(INFINITY);
      } else {
        norms->push_back(std::hypot(r[0], r[1]));
      }
    }
  };
  std::vector<bool> in_ba(sightings.size(), false);
  for (int f = 0; f < F; ++f) {
    for (int i : frame_sightings[f]) in_ba[i] = true;
  }
  for (size_t i = 0; i < sightings.size(); ++i) inlier[i] = in_ba[i];
  std::vector<double> initial_ss(C, 0.0);
  std::vector<int> initial_n(C, 0);
  for (size_t i = 0; i < sightings.size(); ++i) {
    if (!in_ba[i]) continue;
    std::vector<double> nr;
    residuals(static_cast<int>(i), &nr);
    for (double v : nr) {
      if (std::isfinite(v)) {
        initial_ss[sightings[i].camera] += v * v;
        ++initial_n[sightings[i].camera];
      }
    }
  }

  const ceres::Solver::Summary s1 = solve(0, options.coarse_loss_scale_px);
  out.iterations = static_cast<int>(s1.iterations.size());
  out.first_fine_iteration = static_cast<int>(out.cost_per_iteration.size());
  int dropped = 0, used = 0;
  for (size_t i = 0; i < sightings.size(); ++i) {
    if (!in_ba[i]) continue;
    ++used;
    std::vector<double> nr;
    residuals(static_cast<int>(i), &nr);
    if (*std::max_element(nr.begin(), nr.end()) > options.outlier_threshold_px) {
      inlier[i] = false;
      ++dropped;
    }
  }
  if (dropped > options.max_outlier_fraction * used) {
    out.status = CalibStatus::kTooManyOutliers;
    std::ostringstream s;
    s << dropped << " of " << used << " sightings have a residual above "
      << options.outlier_threshold_px << " px after the first stage (wrong wand spacing?)";
    out.message = s.str();
    return out;
  }
  const ceres::Solver::Summary s2 = solve(1, options.loss_scale_px);
  out.iterations += static_cast<int>(s2.iterations.size());
  out.solve_time_s = Seconds(t0) - out.init_time_s;
  if (!s2.IsSolutionUsable()) {
    out.status = CalibStatus::kNotConverged;
    out.message = "bundle adjustment failed: " + s2.message;
    return out;
  }

  // Write back and grade.
  for (int c = 0; c < C; ++c) {
    out.cameras[c].intrinsics = Intrinsics::FromParams(intr[c].data(), initial[c].intrinsics.width,
                                                       initial[c].intrinsics.height);
    out.cameras[c].cam_from_world = Rigidd::FromParams(pose[c].data());
  }
  out.quality.resize(C);
  std::vector<double> rms(C);
  double all_ss = 0;
  int all_n = 0;
  for (int c = 0; c < C; ++c) {
    WandCameraQuality& q = out.quality[c];
    q.id = initial[c].id;
    q.initial_rms_px = initial_n[c] ? std::sqrt(initial_ss[c] / (2.0 * initial_n[c])) : 0.0;
    std::vector<double> norms;
    for (int i : of_camera[c]) {
      if (!in_ba[i]) continue;
      if (!inlier[i]) {
        ++q.num_outliers;
        continue;
      }
      ++q.num_sightings;
      residuals(i, &norms);
    }
    double ss = 0;
    for (double v : norms) ss += v * v;
    q.rms_px = norms.empty() ? 0.0 : std::sqrt(ss / (2.0 * norms.size()));
    q.p95_px = Percentile(norms, 0.95);
    rms[c] = q.rms_px;
    all_ss += ss;
    all_n += static_cast<int>(norms.size());
  }
  out.rms_px = all_n ? std::sqrt(all_ss / (2.0 * all_n)) : 0.0;
  const double median_rms = Percentile(rms, 0.5);
  for (int c = 0; c < C; ++c) {
    WandCameraQuality& q = out.quality[c];
    std::ostringstream s;
    if (q.rms_px > options.suspect_rms_factor * median_rms) {
      s << "RMS " << q.rms_px << " px is above " << options.suspect_rms_factor
        << " x the median camera's (" << median_rms << " px)";
    } else if (q.num_outliers > 0.1 * (q.num_outliers + q.num_sightings)) {
      s << q.num_outliers << " of " << (q.num_outliers + q.num_sightings) << " sightings dropped";
    } else if (q.num_sightings < options.min_sightings) {
      s << "only " << q.num_sightings << " sightings kept";
    }
    q.why_suspect = s.str();
    q.suspect = !q.why_suspect.empty();
  }

  // Wand length without the constraint: end markers triangulated separately.
  std::vector<double> errs, abs_errs;
  out.wand_points.resize(F, 3);
  out.wand_directions.resize(F, 3);
  for (int f = 0; f < F; ++f) {
    out.wand_points.row(f) << wp[f][0], wp[f][1], wp[f][2];
    out.wand_directions.row(f) << wp[f][3], wp[f][4], wp[f][5];
    std::vector<const FixedCamera*> cams;
    std::vector<Eigen::Vector2d> p0, p1;
    for (int i : frame_sightings[f]) {
      if (!inlier[i]) continue;
      cams.push_back(&out.cameras[sightings[i].camera]);
      p0.push_back(sightings[i].pixels.row(0).transpose());
      p1.push_back(sightings[i].pixels.row(K - 1).transpose());
    }
    if (cams.size() < 2) continue;
    const auto X0 = TriangulatePoint(cams, p0), X1 = TriangulatePoint(cams, p1);
    if (!X0 || !X1) continue;
    const double e = (*X1 - *X0).norm() - L;
    out.length_frames.push_back(frames[f]);
    errs.push_back(e);
    abs_errs.push_back(std::abs(e));
  }
  out.length_error_mm = Eigen::Map<Eigen::VectorXd>(errs.data(), static_cast<Eigen::Index>(errs.size()));
  out.length_error_mean_mm =
      abs_errs.empty() ? 0.0 : std::accumulate(abs_errs.begin(), abs_errs.end(), 0.0) / abs_errs.size();
  out.length_error_p95_mm = Percentile(abs_errs, 0.95);
  out.num_frames = F;
  out.status = CalibStatus::kSuccess;
  out.message = "ok";
  return out;
}

// ---- Pan-tilt heads moving during the wave ---------------------------------------------------

void ApplyWorldFrame(const Rigidd& world_from_calib, std::vector<Camera>* cameras) {
  for (Camera& c : *cameras) {
    PanTiltHead h = c.head();
    Rigidd base;
    base.R = RotationFromAngleAxis(h.base_rotation.data());
    base.t = h.base_translation;
    const Rigidd moved = world_from_calib * base;
    h.base_rotation = AngleAxisFromRotation(moved.R);
    h.base_translation = moved.t;
    c = Camera(c.id(), c.intrinsics(), h);
  }
}

PanTiltWandSummary CalibrateWandPanTilt(const std::vector<Camera>& initial, const WandModel& wand,
                                        const std::vector<WandSighting>& sightings,
                                        const WandCalibrationOptions& options) {
  constexpr int kH = PanTiltHead::kNumParams;
  const auto t0 = std::chrono::steady_clock::now();
  PanTiltWandSummary out;
  out.cameras = initial;
  std::string why;
  if (!wand.IsValid(&why) || !options.Check(&why)) {
    out.message = why;
    return out;
  }
  const int C = static_cast<int>(initial.size());
  if (C < 2) {
    out.message = "wand calibration needs at least 2 cameras, got " + std::to_string(C);
    return out;
  }
  for (const Camera& c : initial) {
    if (!c.intrinsics().IsValid(&why) || !c.head().IsValid(&why)) {
      out.message = "camera " + c.id() + ": " + why;
      return out;
    }
  }
  why = CheckSightings(C, wand, sightings);
  if (!why.empty()) {
    out.message = why;
    return out;
  }
  for (size_t i = 0; i < sightings.size(); ++i) {
    if (!std::isfinite(sightings[i].pan_rad) || !std::isfinite(sightings[i].tilt_rad)) {
      out.message = "sighting " + std::to_string(i) + ": non-finite encoder angle";
      return out;
    }
  }
  const int K = wand.num_markers();
  const double L = wand.length_mm();
  std::vector<double> s(K);
  for (int k = 0; k < K; ++k) s[k] = wand.offsets_mm[k] - wand.offsets_mm[0];

  std::vector<std::vector<int>> of_camera(C);
  std::map<int, std::vector<int>> of_frame;
  for (size_t i = 0; i < sightings.size(); ++i) {
    of_camera[sightings[i].camera].push_back(static_cast<int>(i));
    of_frame[sightings[i].frame].push_back(static_cast<int>(i));
  }
  int ref = 0;
  for (int c = 0; c < C; ++c) {
    if (static_cast<int>(of_camera[c].size()) < options.min_sightings) {
      out.status = CalibStatus::kTooFewObservations;
      out.message = "camera " + initial[c].id() + " saw the wand in " +
                    std::to_string(of_camera[c].size()) + " frames, at least " +
                    std::to_string(options.min_sightings) + " are needed";
      return out;
    }
    if (of_camera[c].size() > of_camera[ref].size()) ref = c;
  }
  out.reference_camera = ref;

  std::vector<std::array<double, kI>> intr(C);
  std::vector<std::array<double, kH>> head(C);
  for (int c = 0; c < C; ++c) {
    intr[c] = initial[c].intrinsics().ToParams();
    head[c] = CanonicalHeadParams(initial[c].head().ToParams().data());
  }
  // The pose of a sighting's camera at its angles, as a FixedCamera (for triangulation).
  auto view = [&](int i) {
    const WandSighting& w = sightings[i];
    FixedCamera f;
    f.intrinsics = Intrinsics::FromParams(intr[w.camera].data(), initial[w.camera].intrinsics().width,
                                          initial[w.camera].intrinsics().height);
    f.cam_from_world = CamFromWorld<double>(head[w.camera].data(), w.pan_rad, w.tilt_rad);
    return f;
  };

  // Initial wand poses from the initial heads.
  std::vector<int> frames;
  std::vector<std::array<double, 6>> wp;
  std::vector<std::vector<int>> frame_sightings;
  for (const auto& [f, idx] : of_frame) {
    if (idx.size() < 2) continue;
    std::vector<FixedCamera> views;
    for (int i : idx) views.push_back(view(i));
    std::vector<const FixedCamera*> cams;
    for (const FixedCamera& v : views) cams.push_back(&v);
    auto tri = [&](int k) {
      std::vector<Eigen::Vector2d> px;
      for (int i : idx) px.push_back(sightings[i].pixels.row(k).transpose());
      return TriangulatePoint(cams, px);
    };
    const auto X0 = tri(0), X1 = tri(K - 1);
    if (!X0 || !X1 || !((*X1 - *X0).norm() > 0.2 * L)) continue;
    const Eigen::Vector3d d = (*X1 - *X0).normalized();
    const Eigen::Vector3d p = 0.5 * (*X0 + *X1) - 0.5 * L * d;
    frames.push_back(f);
    wp.push_back({p.x(), p.y(), p.z(), d.x(), d.y(), d.z()});
    frame_sightings.push_back(idx);
  }
  const int F = static_cast<int>(frames.size());
  if (F < options.min_sightings) {
    out.status = CalibStatus::kTooFewObservations;
    out.message = "only " + std::to_string(F) + " wand frames seen by two or more cameras could be "
                  "triangulated with the initial heads, at least " +
                  std::to_string(options.min_sightings) + " needed";
    return out;
  }

  std::vector<int> fixed_intr;
  if (!options.estimate_focal_and_center) fixed_intr.insert(fixed_intr.end(), {0, 1, 2});
  if (!options.estimate_radial_distortion) fixed_intr.insert(fixed_intr.end(), {3, 4});
  if (!options.estimate_tangential_distortion) fixed_intr.insert(fixed_intr.end(), {5, 6});
  std::vector<bool> inlier(sightings.size(), false);
  for (int f = 0; f < F; ++f) {
    for (int i : frame_sightings[f]) inlier[i] = true;
  }
  const std::vector<bool> in_ba = inlier;
  auto frame_of = [&](int i) {
    return static_cast<int>(std::lower_bound(frames.begin(), frames.end(), sightings[i].frame) -
                            frames.begin());
  };
  auto make_cost = [&](int i) -> ceres::CostFunction* {
    const WandSighting& w = sightings[i];
    if (K == 3) {
      return new ceres::AutoDiffCostFunction<PanTiltWandCost<3>, 6, kI, kH, 6>(
          new PanTiltWandCost<3>(s, w.pixels, w.pan_rad, w.tilt_rad));
    }
    return new ceres::AutoDiffCostFunction<PanTiltWandCost<5>, 10, kI, kH, 6>(
        new PanTiltWandCost<5>(s, w.pixels, w.pan_rad, w.tilt_rad));
  };
  auto residual_norms = [&](int i, std::vector<double>* norms) {
    std::unique_ptr<ceres::CostFunction> cost(make_cost(i));
    const int c = sightings[i].camera;
    const double* params[3] = {intr[c].data(), head[c].data(), wp[frame_of(i)].data()};
    std::vector<double> r(2 * K);
    if (!cost->Evaluate(params, r.data(), nullptr)) {
      norms->insert(norms->end(), K, INFINITY);
      return;
    }
    for (int k = 0; k < K; ++k) norms->push_back(std::hypot(r[2 * k], r[2 * k + 1]));
  };
  std::vector<double> initial_ss(C, 0.0);
  std::vector<int> initial_n(C, 0);
  for (size_t i = 0; i < sightings.size(); ++i) {
    if (!in_ba[i]) continue;
    std::vector<double> nr;
    residual_norms(static_cast<int>(i), &nr);
    for (double v : nr) {
      if (std::isfinite(v)) {
        initial_ss[sightings[i].camera] += v * v;
        ++initial_n[sightings[i].camera];
      }
    }
  }

  auto solve = [&](int stage, double loss_scale) {
    ceres::Problem::Options po;
    po.loss_function_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
    ceres::Problem problem(po);
    ceres::HuberLoss loss(loss_scale);
    auto* ordering = new ceres::ParameterBlockOrdering;
    for (int f = 0; f < F; ++f) {
      bool any = false;
      for (int i : frame_sightings[f]) {
        if (!inlier[i]) continue;
        any = true;
        const int c = sightings[i].camera;
        problem.AddResidualBlock(make_cost(i), &loss, intr[c].data(), head[c].data(), wp[f].data());
      }
      if (any) {
        problem.SetManifold(wp[f].data(),
                            new ceres::ProductManifold<ceres::EuclideanManifold<3>,
                                                       ceres::SphereManifold<3>>());
        ordering->AddElementToGroup(wp[f].data(), 0);
      }
    }
    for (int c = 0; c < C; ++c) {
      ordering->AddElementToGroup(intr[c].data(), 1);
      ordering->AddElementToGroup(head[c].data(), 1);
      if (!fixed_intr.empty()) {
        problem.SetManifold(intr[c].data(), new ceres::SubsetManifold(kI, fixed_intr));
      }
      std::vector<int> fixed_head = HeadGaugeFixedIndices();
      if (c == ref) {
        for (int j = 0; j < 6; ++j) fixed_head.push_back(j);
      }
      problem.SetManifold(head[c].data(), new ceres::SubsetManifold(kH, fixed_head));
    }
    ceres::Solver::Options so;
    so.linear_solver_type = ceres::DENSE_SCHUR;
    so.linear_solver_ordering.reset(ordering);
    so.max_num_iterations = options.max_num_iterations;
    so.function_tolerance = options.function_tolerance;
    so.num_threads = options.num_threads;
    CostCallback cb(stage, &out.cost_per_iteration, options.progress);
    so.callbacks.push_back(&cb);
    ceres::Solver::Summary summary;
    ceres::Solve(so, &problem, &summary);
    return summary;
  };

  const ceres::Solver::Summary s1 = solve(0, options.coarse_loss_scale_px);
  out.iterations = static_cast<int>(s1.iterations.size());
  out.first_fine_iteration = static_cast<int>(out.cost_per_iteration.size());
  int dropped = 0, used = 0;
  for (size_t i = 0; i < sightings.size(); ++i) {
    if (!in_ba[i]) continue;
    ++used;
    std::vector<double> nr;
    residual_norms(static_cast<int>(i), &nr);
    if (*std::max_element(nr.begin(), nr.end()) > options.outlier_threshold_px) {
      inlier[i] = false;
      ++dropped;
    }
  }
  if (dropped > options.max_outlier_fraction * used) {
    out.status = CalibStatus::kTooManyOutliers;
    std::ostringstream m;
    m << dropped << " of " << used << " sightings have a residual above "
      << options.outlier_threshold_px << " px after the first stage (wrong wand spacing, or the "
      << "initial heads too far off?)";
    out.message = m.str();
    return out;
  }
  const ceres::Solver::Summary s2 = solve(1, options.loss_scale_px);
  out.iterations += static_cast<int>(s2.iterations.size());
  out.solve_time_s = Seconds(t0);
  if (!s2.IsSolutionUsable()) {
    out.status = CalibStatus::kNotConverged;
    out.message = "bundle adjustment failed: " + s2.message;
    return out;
  }
  for (int c = 0; c < C; ++c) {
    PanTiltHead h = initial[c].head();
    h.SetParams(head[c].data());
    out.cameras[c] = Camera(initial[c].id(),
                            Intrinsics::FromParams(intr[c].data(), initial[c].intrinsics().width,
                                                   initial[c].intrinsics().height),
                            h);
  }
  out.quality.resize(C);
  std::vector<double> rms(C);
  double all_ss = 0;
  int all_n = 0;
  for (int c = 0; c < C; ++c) {
    WandCameraQuality& q = out.quality[c];
    q.id = initial[c].id();
    q.initial_rms_px = initial_n[c] ? std::sqrt(initial_ss[c] / (2.0 * initial_n[c])) : 0.0;
    std::vector<double> norms;
    for (int i : of_camera[c]) {
      if (!in_ba[i]) continue;
      if (!inlier[i]) {
        ++q.num_outliers;
        continue;
      }
      ++q.num_sightings;
      residual_norms(i, &norms);
    }
    double ss = 0;
    for (double v : norms) ss += v * v;
    q.rms_px = norms.empty() ? 0.0 : std::sqrt(ss / (2.0 * norms.size()));
    q.p95_px = Percentile(norms, 0.95);
    rms[c] = q.rms_px;
    all_ss += ss;
    all_n += static_cast<int>(norms.size());
  }
  out.rms_px = all_n ? std::sqrt(all_ss / (2.0 * all_n)) : 0.0;
  const double median_rms = Percentile(rms, 0.5);
  for (WandCameraQuality& q : out.quality) {
    std::ostringstream m;
    if (q.rms_px > options.suspect_rms_factor * median_rms) {
      m << "RMS " << q.rms_px << " px is above " << options.suspect_rms_factor
        << " x the median camera's (" << median_rms << " px)";
    } else if (q.num_outliers > 0.1 * (q.num_outliers + q.num_sightings)) {
      m << q.num_outliers << " of " << (q.num_outliers + q.num_sightings) << " sightings dropped";
    }
    q.why_suspect = m.str();
    q.suspect = !q.why_suspect.empty();
  }
  std::vector<double> errs, abs_errs;
  for (int f = 0; f < F; ++f) {
    std::vector<FixedCamera> views;
    std::vector<Eigen::Vector2d> p0, p1;
    for (int i : frame_sightings[f]) {
      if (!inlier[i]) continue;
      views.push_back(view(i));
      p0.push_back(sightings[i].pixels.row(0).transpose());
      p1.push_back(sightings[i].pixels.row(K - 1).transpose());
    }
    if (views.size() < 2) continue;
    std::vector<const FixedCamera*> cams;
    for (const FixedCamera& v : views) cams.push_back(&v);
    const auto X0 = TriangulatePoint(cams, p0), X1 = TriangulatePoint(cams, p1);
    if (!X0 || !X1) continue;
    const double e = (*X1 - *X0).norm() - L;
    out.length_frames.push_back(frames[f]);
    errs.push_back(e);
    abs_errs.push_back(std::abs(e));
  }
  out.length_error_mm = Eigen::Map<Eigen::VectorXd>(errs.data(), static_cast<Eigen::Index>(errs.size()));
  out.length_error_mean_mm =
      abs_errs.empty() ? 0.0 : std::accumulate(abs_errs.begin(), abs_errs.end(), 0.0) / abs_errs.size();
  out.length_error_p95_mm = Percentile(abs_errs, 0.95);
  out.num_frames = F;
  out.status = CalibStatus::kSuccess;
  out.message = "ok";
  return out;
}

// ---- Bump check --------------------------------------------------------------------------------

BumpSummary CheckBump(const std::vector<FixedCamera>& saved, const WandModel& wand,
                      const std::vector<WandSighting>& sightings, const BumpOptions& options) {
  BumpSummary out;
  std::string why;
  if (!wand.IsValid(&why) || !options.Check(&why)) {
    out.message = why;
    return out;
  }
  const int C = static_cast<int>(saved.size());
  if (C < 3) {
    out.message = "bump check needs at least 3 calibrated cameras, got " + std::to_string(C);
    return out;
  }
  why = CheckSightings(C, wand, sightings);
  if (!why.empty()) {
    out.message = why;
    return out;
  }
  const int K = wand.num_markers();
  std::map<int, std::vector<int>> of_frame;
  for (size_t i = 0; i < sightings.size(); ++i) of_frame[sightings[i].frame].push_back(static_cast<int>(i));
  std::vector<bool> moved(C, false);
  out.cameras.resize(C);
  for (int pass = 0; pass < C; ++pass) {
    for (int c = 0; c < C; ++c) {
      BumpCamera& b = out.cameras[c];
      b = BumpCamera{};
      b.id = saved[c].id;
      std::vector<Eigen::Vector3d> X;
      std::vector<Eigen::Vector2d> px;
      for (const auto& [f, idx] : of_frame) {
        int own = -1;
        std::vector<int> others;
        for (int i : idx) {
          const int d = sightings[i].camera;
          if (d == c) own = i;
          else if (!moved[d]) others.push_back(i);
        }
        if (own < 0 || others.size() < 2) continue;
        ++b.num_sightings;
        std::vector<const FixedCamera*> cams;
        for (int i : others) cams.push_back(&saved[sightings[i].camera]);
        for (int k = 0; k < K; ++k) {
          std::vector<Eigen::Vector2d> p;
          for (int i : others) p.push_back(sightings[i].pixels.row(k).transpose());
          const auto Xk = TriangulatePoint(cams, p);
          if (!Xk) continue;
          X.push_back(*Xk);
          px.push_back(sightings[own].pixels.row(k).transpose());
        }
      }
      if (b.num_sightings < options.min_sightings) continue;
      b.judged = true;
      std::array<double, 6> pose = PoseParams(saved[c].cam_from_world);
      ceres::Problem problem;
      for (size_t j = 0; j < X.size(); ++j) {
        problem.AddResidualBlock(new ceres::AutoDiffCostFunction<ResectionCost, 2, 6>(
                                     new ResectionCost(saved[c].intrinsics, X[j], px[j])),
                                 new ceres::HuberLoss(1.0), pose.data());
      }
      ceres::Solver::Options so;
      so.linear_solver_type = ceres::DENSE_QR;
      so.max_num_iterations = 50;
      ceres::Solver::Summary summary;
      ceres::Solve(so, &problem, &summary);
      FixedCamera refit = saved[c];
      refit.cam_from_world = Rigidd::FromParams(pose.data());
      double ss_saved = 0, ss_refit = 0, disp = 0;
      for (size_t j = 0; j < X.size(); ++j) {
        const Eigen::Vector2d a = ProjectPx(saved[c], X[j]), r = ProjectPx(refit, X[j]);
        ss_saved += (a - px[j]).squaredNorm();
        ss_refit += (r - px[j]).squaredNorm();
        disp += (a - r).norm();
      }
      const double n = static_cast<double>(std::max<size_t>(X.size(), 1));
      b.rms_saved_px = std::sqrt(ss_saved / (2 * n));
      b.rms_refit_px = std::sqrt(ss_refit / (2 * n));
      b.displacement_px = disp / n;
      const Eigen::Matrix3d dR = refit.cam_from_world.R * saved[c].cam_from_world.R.transpose();
      b.rotation_deg = Eigen::AngleAxisd(dR).angle() * 180.0 / M_PI;
      b.translation_mm = (refit.Center() - saved[c].Center()).norm();
      b.moved = moved[c];
    }
    int worst = -1;
    for (int c = 0; c < C; ++c) {
      const BumpCamera& b = out.cameras[c];
      if (!moved[c] && b.judged && b.displacement_px > options.max_displacement_px &&
          (worst < 0 || b.displacement_px > out.cameras[worst].displacement_px)) {
        worst = c;
      }
    }
    if (worst < 0) break;
    moved[worst] = true;
  }
  int judged = 0;
  for (int c = 0; c < C; ++c) {
    out.cameras[c].moved = moved[c];
    if (moved[c]) out.moved.push_back(saved[c].id);
    judged += out.cameras[c].judged;
  }
  if (judged == 0) {
    out.status = CalibStatus::kTooFewObservations;
    out.message = "no camera saw the wand together with two others in " +
                  std::to_string(options.min_sightings) + " frames";
    return out;
  }
  out.status = CalibStatus::kSuccess;
  out.message = out.moved.empty() ? "no camera moved" : "moved: " + [&] {
    std::string s;
    for (const auto& m : out.moved) s += (s.empty() ? "" : ", ") + m;
    return s;
  }();
  return out;
}

}  // namespace ptm
