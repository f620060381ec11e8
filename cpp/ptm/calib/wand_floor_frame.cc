// Step 4 of the wand calibration, the floor frame: static markers triangulated with the
// calibrated cameras, matched to the L-frame's model and a rigid transform (Kabsch) to the world
// (wand_calibration.h).
#include <algorithm>
#include <cmath>
#include <functional>
#include <sstream>
#include <stdexcept>

#include <Eigen/Dense>

#include "ptm/calib/wand_calibration_internal.h"

namespace ptm {

using wand_detail::ProjectPx;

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

}  // namespace ptm
