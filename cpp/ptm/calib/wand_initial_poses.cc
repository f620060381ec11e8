// Step 2 of the wand calibration, the initial poses: linear triangulation, the fixed cameras
// placed by essential matrices along a spanning tree, and the initial wand poses
// (wand_calibration_internal.h).
#include <algorithm>
#include <cmath>

#include <Eigen/Dense>
#include <opencv2/calib3d.hpp>
#include <opencv2/core.hpp>

#include "ptm/calib/wand_calibration_internal.h"

namespace ptm {

std::optional<Eigen::Vector3d> TriangulatePoint(const std::vector<const FixedCamera*>& cameras,
                                                const std::vector<Eigen::Vector2d>& pixels) {
  const int n = static_cast<int>(cameras.size());
  if (n < 2 || static_cast<int>(pixels.size()) != n) return std::nullopt;
  std::vector<Eigen::Vector2d> xy(n);
  for (int i = 0; i < n; ++i) {
    if (!pixels[i].allFinite() ||
        !wand_detail::Normalize(cameras[i]->intrinsics, pixels[i], &xy[i])) {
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

namespace wand_detail {

namespace {

Rigidd FromCv(const cv::Mat& R, const cv::Mat& t) {
  Rigidd r;
  for (int i = 0; i < 3; ++i) {
    for (int j = 0; j < 3; ++j) r.R(i, j) = R.at<double>(i, j);
    r.t[i] = t.at<double>(i);
  }
  return r;
}

}  // namespace

int WandPoses::IndexOf(int frame) const {
  return static_cast<int>(std::lower_bound(frames.begin(), frames.end(), frame) - frames.begin());
}

CalibStatus PlaceFixedCameras(const std::vector<FixedCamera>& initial,
                              const std::vector<WandSighting>& sightings,
                              const std::map<int, std::vector<int>>& of_frame,
                              const WandModel& wand, int min_shared_frames,
                              std::vector<FixedCamera>* cameras, int* reference,
                              std::string* message) {
  const int C = static_cast<int>(initial.size());
  const int K = wand.num_markers();
  const double L = wand.length_mm();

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
  *reference = ref;

  // Spanning tree (Prim on the shared-frame counts), each edge an essential-matrix pose.
  std::vector<bool> placed(C, false);
  placed[ref] = true;
  (*cameras)[ref].cam_from_world = Rigidd();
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
    if (ba < 0 || static_cast<int>(bn) < min_shared_frames) {
      std::string missing;
      for (int c = 0; c < C; ++c) {
        if (!placed[c]) missing += (missing.empty() ? "" : ", ") + initial[c].id;
      }
      *message = "cameras " + missing + " share fewer than " +
                 std::to_string(min_shared_frames) +
                 " wand frames with the calibrated ones (wave where they overlap)";
      return CalibStatus::kTooFewObservations;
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
      *message = "no essential matrix between cameras " + initial[ba].id + " and " +
                 initial[bb].id + " (the wand frames they share are degenerate)";
      return CalibStatus::kUnobservable;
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
      *message = "cameras " + initial[ba].id + " and " + initial[bb].id +
                 ": the wand cannot be triangulated from their relative pose";
      return CalibStatus::kUnobservable;
    }
    const double scale = L / Percentile(lengths, 0.5);
    Rigidd b_from_a = b_from_a_unit;
    b_from_a.t *= scale;
    (*cameras)[bb].cam_from_world = b_from_a * (*cameras)[ba].cam_from_world;
    placed[bb] = true;
  }
  return CalibStatus::kSuccess;
}

WandPoses InitialWandPoses(const std::map<int, std::vector<int>>& of_frame,
                           const std::vector<WandSighting>& sightings, const WandModel& wand,
                           const ViewOfSighting& view) {
  const int K = wand.num_markers();
  const double L = wand.length_mm();
  WandPoses poses;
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
    poses.frames.push_back(f);
    poses.params.push_back({p.x(), p.y(), p.z(), d.x(), d.y(), d.z()});
    poses.sightings.push_back(idx);
  }
  return poses;
}

}  // namespace wand_detail

}  // namespace ptm
