// Multi-view reconstruction of unlabeled markers from moving pan-tilt cameras.
//
// For frame k each camera i contributes its centroids u_ij (distorted pixels) and its head
// angles at the exposure time (from the encoder track, see encoder.h). Steps:
//   1. Rays. cam_from_world_i = CamFromWorld(head_i, pan_i, tilt_i); each valid centroid is
//      undistorted (Newton, ptm::UndistortNormalized) and turned into a world ray C_i + s d_ij.
//   2. Pair candidates. For every camera pair (a, b) and ray pair (i, j), the distance between
//      the two lines is dist = |B . (d_i x d_j)| / |d_i x d_j| with B = C_b - C_a; the numerator is
//      the reciprocal product |d_i . m_j + m_i . d_j| of the rays' Plücker lines (m = (C - O) x d,
//      once per frame), and dist <= gate implies it is <= gate. A float pre-gate on it runs over
//      all pairs (8 at a time with AVX2, chosen at run time, else SSE), or, for cameras with many
//      rays, only over the pairs whose epipolar planes (angle around B) are close enough, found
//      by counting-sorting b's rays by plane angle (same candidates, see PairCandidates).
//      Survivors get the exact closest points, which must lie within `gate_mm`, in front of
//      both cameras and within [min_depth_mm, max_depth_mm], with rays at least
//      `min_ray_angle_rad` apart.
//   3. Growth. Each candidate pair (processed best first, skipped if both rays already sit in one
//      hypothesis) is grown with the rays of the other cameras that are candidates with both of
//      its rays and pass within gate of the current point (best per camera); the point is the
//      linear least-squares one of its rays (triangulate.h), members beyond the gate dropped.
//      Seeded search (the default, Search::kSeeded): camera pairs are taken one at a time, the
//      most perpendicular optical axes first, and only their rays not yet claimed by a point of
//      >= 3 cameras are paired (step 2's float pre-gate and exact test on those alone); a seed
//      finds its other cameras' rays by projecting its point into each camera and looking up a
//      grid of that camera's undistorted centroids (radius from the gate at the point's
//      distance) for the best ray passing within the gate, then once more in the cameras still
//      missing from the linear point. Once most rays are claimed the remaining pairs are nearly
//      empty, so the cost is about one projection and lookup per view (plus the first pair's
//      rays^2 float tests) instead of candidate pairs over every camera pair
//      (Search::kAllPairs, the reference). Noiseless scenes give both the same points; with
//      0.25-0.5 px noise ~0.5% of the markers are found by one search only, each way
//      (SeededSearchFindsThePointsOfTheAllPairsSearch; figures in docs/reconstruction.md).
//   4. Global resolution. Hypotheses are taken greedily by support (number of cameras), then by
//      mean ray distance. Each 2D centroid belongs to at most one point: a hypothesis that lost
//      rays to a better one is re-triangulated from the rest and queued again if >= 2 remain.
//   5. Ghost rejection. Intersections of rays of different markers ("ghosts") almost always have
//      support 2 and are removed by step 4 when either ray belongs to a >= 3-camera point. A
//      surviving 2-camera point is checked for consistency: a camera whose image it projects into
//      (in front, inside the image by `visibility_margin_px`) but which has no centroid within
//      `consistency_px` of it is an unexplained view; points with more than
//      `max_unexplained_views` of them are rejected as ghosts.
//   6. Refinement. Gauss-Newton on the reprojection error (pixels, with distortion), from the
//      linear point, stopped when the next step is predicted below 1 um (usually after one);
//      views whose residual exceeds `max_residual_px` are dropped one at a time (worst first)
//      while >= 2 stay.
// Output per point: position (world, mm), RMS reprojection residual (px) and its size in mm at
// the point's depth, the contributing (camera, centroid) pairs and a quality score in (0, 1]:
//   quality = (1 - 2^-(n-1)) * exp(-rms_px^2 / (2 expected_residual_px^2)) * m,
// n the number of views, m = 0.5 if any centroid was flagged merged by extraction, else 1.
// Bad input (fewer than two usable cameras, unknown camera, unknown or out-of-range head angles,
// NaN / out-of-image centroids, a camera without a valid model) is reported in FrameResult::flags
// and ::messages, naming the frame and the camera; the frame loop never throws.
#pragma once

#include <array>
#include <cmath>
#include <cstdint>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "ptm/geometry/camera.h"

namespace ptm {

struct ReconstructOptions {
  // Two rays are a candidate pair when their lines pass within this distance, mm.
  double gate_mm = 6.0;
  // Candidate points must lie at these distances in front of each camera, mm.
  double min_depth_mm = 300.0;
  double max_depth_mm = 20000.0;
  // Rays closer in direction than this cannot triangulate a point, rad.
  double min_ray_angle_rad = 0.05;
  // Views whose reprojection residual after refinement exceeds this are dropped, px.
  double max_residual_px = 2.0;
  // Typical residual of a good point, px: sets the quality score scale, and a view of a point of
  // >= 3 views whose residual at the point of the other views exceeds 3x this is dropped.
  double expected_residual_px = 0.3;
  // Ghost check for 2-view points: a camera counts as an unexplained view if the point projects
  // at least this far inside its image ...
  double visibility_margin_px = 4.0;
  // ... and none of its centroids lies within this distance of the projection, px.
  double consistency_px = 3.0;
  // 2-view points with more unexplained views than this are rejected as ghosts. Occlusion by
  // the body also leaves views unexplained (a marker seen by only 2 of 6 cameras is, by
  // definition, unseen by the 4 others), so the default only bites in rigs of more than six
  // cameras; lower it where occlusion is rare.
  int max_unexplained_views = 4;
  // Minimum number of cameras for a point.
  int min_views = 2;
  // Weight of centroids flagged merged (BlobFlag kBlobMerged) in the triangulation.
  double merged_weight = 0.25;
  // Gauss-Newton iterations.
  int max_iterations = 6;

  bool Check(std::string* why = nullptr) const;
};

// One camera's data for one frame.
struct CameraFrame {
  int camera = -1;                    // index into the rig
  double pan_rad = NAN;               // head angles at the exposure time; NaN = unknown
  double tilt_rad = NAN;
  PointsX2 centroids_px;              // (N, 2) distorted pixels
  std::vector<uint32_t> centroid_flags;  // optional: extraction BlobFlag bits, size N or empty
};

struct FrameInput {
  int64_t frame_index = 0;
  int64_t timestamp_ns = 0;
  std::vector<CameraFrame> cameras;
};

enum FrameFlag : uint32_t {
  kFrameFewerThanTwoCameras = 1u << 0,  // fewer than two usable cameras: no points
  kFrameUnknownCamera = 1u << 1,        // camera index not in the rig, or listed twice
  kFrameUnknownPose = 1u << 2,          // head angles unknown or the camera model invalid
  kFrameAnglesOutOfRange = 1u << 3,     // head angles outside the joint limits
  kFrameInvalidCentroids = 1u << 4,     // NaN or out-of-image centroids were skipped
  kFrameBadFlagsSize = 1u << 5,         // centroid_flags size mismatch (flags ignored)
};

enum PointFlag : uint32_t {
  kPointTwoViews = 1u << 0,     // only two cameras: no redundancy, more likely a ghost
  kPointFromMerged = 1u << 1,   // a contributing centroid was flagged merged
};

struct Observation {
  int camera = -1;    // rig index
  int centroid = -1;  // row in that camera's centroids_px
  double residual_px = 0.0;
};

struct ReconstructedPoint {
  Eigen::Vector3d position_mm = Eigen::Vector3d::Zero();
  double rms_residual_px = 0.0;
  double rms_residual_mm = 0.0;
  double quality = 0.0;
  uint32_t flags = 0;
  int first_observation = 0;  // slice of FrameResult::observations
  int num_observations = 0;
};

struct CameraStatus {
  int camera = -1;
  bool used = false;          // contributed rays this frame
  int num_centroids = 0;
  int num_invalid_centroids = 0;
  uint32_t flags = 0;         // FrameFlag bits that concern this camera
};

// (Reconstruct resets every field, keeping the vectors' storage: see ResetResult.)
struct FrameResult {
  int64_t frame_index = 0;
  uint32_t flags = 0;                   // FrameFlag bits
  std::vector<std::string> messages;    // one line per problem, naming frame and camera
  std::vector<ReconstructedPoint> points;
  std::vector<Observation> observations;
  std::vector<CameraStatus> cameras;    // per CameraFrame of the input, same order
  int num_candidate_pairs = 0;
  int num_rejected_ghosts = 0;
  int num_rejected_residual = 0;
};

class Reconstructor {
 public:
  // At most this many cameras per frame; more are flagged kFrameUnknownCamera and skipped.
  static constexpr int kMaxCamerasPerFrame = 32;
  // The rig: camera models (intrinsics + head); their current angles are ignored, each frame
  // brings its own. Throws std::invalid_argument for bad options.
  Reconstructor(std::vector<Camera> cameras, ReconstructOptions options = {});

  const ReconstructOptions& options() const { return options_; }
  const std::vector<Camera>& cameras() const { return cameras_; }
  int num_cameras() const { return static_cast<int>(cameras_.size()); }

  // Reconstructs one frame. Never throws; problems are in result->flags / messages.
  void Reconstruct(const FrameInput& frame, FrameResult* result);

  // Triangulates known correspondences (the oracle used by the accuracy script): each track is
  // a list of (input camera slot, centroid) pairs; points with < 2 valid views get NaN.
  void TriangulateKnown(const FrameInput& frame,
                        const std::vector<std::vector<std::pair<int, int>>>& tracks,
                        FrameResult* result);

  // Camera pairs where the second camera has at least this many rays are paired through
  // epipolar plane-angle bins, others by testing all ray pairs (vectorised); both give the same
  // candidates. Measured crossover (6 cameras): ~300 rays per camera; below it the bins'
  // per-ray overhead costs more than the all-pairs pre-gate saves.
  static constexpr int kBinnedMinRays = 384;
  // For tests and tuning: 0 bins every pair, a huge value none.
  void SetBinnedMinRaysForTesting(int n) { binned_min_rays_ = n; }

  // Correspondence search (step 3 above): seeded growth (default) or every camera pair.
  enum class Search { kSeeded, kAllPairs };
  void SetSearch(Search s) { search_ = s; }
  Search search() const { return search_; }

  struct Ray {
    Eigen::Vector3d center, dir;  // world, mm / unit
    Eigen::Vector2d pixel;        // observed centroid, px
    Eigen::Vector2d normalized;   // undistorted normalised image coordinates (camera frame)
    int slot, camera, centroid;
    double weight;
    bool merged;
  };

 private:
  struct CamState {
    bool ok = false;
    Rigidd cam_from_world;
    Eigen::Vector3d center;
    std::array<double, 7> intr;
    int first_ray = 0, num_rays = 0;
    // Grid of the rays' normalised coordinates (seeded search): g x g cells from (x0, y0),
    // cell starts at grid_start_[grid_first ...], items in grid_item_[first_ray ...].
    int grid_first = 0, g = 0;
    double x0 = 0, y0 = 0, inv_wx = 0, inv_wy = 0;
  };
  // Up to kMaxViews ray indices, stored inline (no allocation in the frame loop).
  static constexpr int kMaxViews = 32;
  struct RayList {
    int n = 0;
    int r[kMaxViews];
    int size() const { return n; }
    const int* begin() const { return r; }
    const int* end() const { return r + n; }
    int& operator[](int i) { return r[i]; }
    int operator[](int i) const { return r[i]; }
    void push_back(int v) { r[n++] = v; }
    void erase(int i) {
      for (int k = i + 1; k < n; ++k) r[k - 1] = r[k];
      --n;
    }
  };
  struct Hypothesis {
    RayList rays;  // one per camera
    Eigen::Vector3d point;
    double mean_dist_mm = 0;
  };
  bool PrepareRays(const FrameInput& frame, FrameResult* result);
  void PairCandidates(int a, int b);
  void ExactPairs(int nc, int fb, const Eigen::Vector3d& B);
  bool Grow(int u, int v, Hypothesis* h);
  void BuildGrids();
  void SeededPairs(int a, int b);
  bool GrowSeeded(int u, int v, Hypothesis* h);
  bool Evaluate(Hypothesis* h) const;
  bool Evaluate(Hypothesis* h, Eigen::Vector3d* c, Eigen::Vector3d* d, double* w) const;
  bool Finish(RayList& rays, FrameResult* result, const Eigen::Vector3d* linear = nullptr);
  int Unexplained(const Eigen::Vector3d& X, const RayList& rays) const;

  std::vector<Camera> cameras_;
  std::vector<bool> camera_valid_;
  std::vector<std::string> camera_invalid_why_;
  ReconstructOptions options_;

  // Per-frame scratch.
  std::vector<CamState> cams_;   // per input slot
  std::vector<Ray> rays_;
  std::vector<int> und_j_;  // one camera's valid centroids, normalised, for the undistortion
  std::vector<double> und_x_, und_y_;
  std::vector<char> und_ok_;
  // Pair stage scratch (per camera pair): epipolar normals, bounds, plane angles and bins.
  int binned_min_rays_ = kBinnedMinRays;
  double min_sin2_ = 0;
  std::vector<Eigen::Vector3d> pn_;
  Eigen::Vector3d plucker_origin_ = Eigen::Vector3d::Zero();
  std::vector<Eigen::Vector3d> pm_;  // per ray: Plücker moment (C - O) x d
  std::vector<float> plf_;           // per ray, float: dx dy dz mx my mz (stride plf_stride_)
  size_t plf_stride_ = 0;
  std::vector<double> pang_;
  std::vector<int> pwide_, pbin_start_, pbin_fill_, pbin_item_, pcand_, pci_, pcj_;
  struct Edge {
    int u, v;        // rays (u of the lower slot)
    float dist;      // line distance, mm
    double ti, tj;   // depths of the closest points along u and v, mm
  };
  std::vector<Edge> edges_;  // candidate pairs
  std::vector<uint8_t> edge_bucket_;
  std::vector<int> adj_start_, adj_, adj_fill_;
  std::vector<char> seen_;
  std::vector<int> ray_hyp_;
  std::vector<Hypothesis> hyps_;
  std::vector<int> order_;
  std::vector<uint32_t> mark_;  // neighbour stamps for Grow
  uint32_t stamp_ = 0;
  std::vector<std::vector<int>> buckets_;
  std::vector<char> ray_used_;
  std::vector<int> result_camera_of_slot_;
  // Seeded search scratch.
  Search search_ = Search::kSeeded;
  bool keep_all_views_ = false;  // TriangulateKnown: the oracle drops no view
  // A ray in a camera's grid, with what the growth tests read (one cell is contiguous).
  struct GridRay {
    double x, y;                // normalised coordinates
    Eigen::Vector3d dir;        // world direction
    double weight;
    int ray;
  };
  std::vector<GridRay> grid_item_;
  std::vector<int> grid_start_, grid_fill_, grid_cell_;
  std::vector<char> claimed_;             // per ray: in a hypothesis of >= 3 cameras
  std::vector<std::vector<int>> live_;    // per slot: its unclaimed rays
  std::vector<int> pair_order_, pair_bin_, pair_sorted_;  // camera pairs a * 32 + b
  std::vector<float> sf_;                 // the two cameras' unclaimed float lines (SoA)
  std::vector<int> known_ray_of_;         // TriangulateKnown: (slot, centroid) -> ray
  std::vector<int> known_first_;
};

}  // namespace ptm
