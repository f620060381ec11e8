#include "ptm/reconstruct/reconstruct.h"

#include <algorithm>
#include <cmath>
#include <map>
#include <set>

#include <gtest/gtest.h>

#include "ptm/reconstruct/encoder.h"
#include "ptm/reconstruct/reconstruct_testing.h"

namespace ptm {
namespace {

using testing::MakeFrame;
using testing::MakeRig;
using testing::RandomMarkers;
using testing::TruthTracks;

struct Score {
  int seen2 = 0, found2 = 0, seen3 = 0, found3 = 0, output = 0, ghosts = 0;
  double sq_err = 0;
  int n_err = 0;
};

// Matches output points to markers by their observations: a point is correct if all its
// observations are of one marker; otherwise it is a ghost.
void ScoreFrame(const FrameResult& r, const std::vector<std::vector<int>>& truth,
                const PointsX3& markers, Score* s) {
  std::vector<int> views(markers.rows(), 0), found(markers.rows(), 0);
  for (const auto& cam : truth)
    for (int m : cam) ++views[m];
  for (const ReconstructedPoint& p : r.points) {
    ++s->output;
    std::set<int> ids;
    for (int k = 0; k < p.num_observations; ++k) {
      const Observation& o = r.observations[p.first_observation + k];
      ids.insert(truth[o.camera][o.centroid]);
    }
    if (ids.size() != 1) {
      ++s->ghosts;
      continue;
    }
    const int m = *ids.begin();
    found[m] = 1;
    s->sq_err += (p.position_mm - markers.row(m).transpose()).squaredNorm();
    ++s->n_err;
  }
  for (int m = 0; m < markers.rows(); ++m) {
    if (views[m] >= 2) {
      ++s->seen2;
      s->found2 += found[m];
    }
    if (views[m] >= 3) {
      ++s->seen3;
      s->found3 += found[m];
    }
  }
}

TEST(Reconstructor, NoiselessFrameIsExact) {
  std::vector<Eigen::Vector2d> angles;
  auto rig = MakeRig(6, &angles);
  const PointsX3 markers = RandomMarkers(48, 1);
  std::vector<std::vector<int>> truth;
  const FrameInput f = MakeFrame(rig, angles, markers, 0.0, 2, &truth);
  Reconstructor rec(rig);
  FrameResult r;
  rec.Reconstruct(f, &r);
  EXPECT_EQ(r.flags, 0u);
  Score s;
  ScoreFrame(r, truth, markers, &s);
  EXPECT_EQ(s.ghosts, 0);
  EXPECT_EQ(s.found2, s.seen2);
  EXPECT_EQ(s.output, 48);
  EXPECT_LT(std::sqrt(s.sq_err / s.n_err), 1e-6);
  for (const auto& p : r.points) {
    EXPECT_LT(p.rms_residual_px, 1e-6);
    EXPECT_GT(p.quality, 0.5);
  }
}

TEST(Reconstructor, NoisyFramesMeetTheIssueGoals) {
  std::vector<Eigen::Vector2d> angles;
  auto rig = MakeRig(6, &angles);
  Reconstructor rec(rig);
  Score s;
  double oracle_sq = 0;
  int oracle_n = 0;
  for (int k = 0; k < 30; ++k) {
    const PointsX3 markers = RandomMarkers(48, 100 + k);
    std::vector<std::vector<int>> truth;
    // 0.1 px noise and 20% of the observations lost to occlusion: many 2- and 3-view markers.
    const FrameInput f = MakeFrame(rig, angles, markers, 0.1, 200 + k, &truth, 0.2);
    FrameResult r;
    rec.Reconstruct(f, &r);
    ScoreFrame(r, truth, markers, &s);
    FrameResult o;
    rec.TriangulateKnown(f, TruthTracks(truth, 48), &o);
    ASSERT_EQ(o.points.size(), 48u);
    for (int m = 0; m < 48; ++m) {
      if (!o.points[m].position_mm.allFinite()) continue;
      oracle_sq += (o.points[m].position_mm - markers.row(m).transpose()).squaredNorm();
      ++oracle_n;
    }
  }
  const double recall2 = double(s.found2) / s.seen2, recall3 = double(s.found3) / s.seen3;
  const double ghost_rate = double(s.ghosts) / s.output;
  const double rms = std::sqrt(s.sq_err / s.n_err), oracle = std::sqrt(oracle_sq / oracle_n);
  std::printf("recall >=2 %.4f (%d), >=3 %.4f (%d), ghosts %.4f, rms %.4f mm, oracle %.4f mm\n",
              recall2, s.seen2, recall3, s.seen3, ghost_rate, rms, oracle);
  EXPECT_GE(recall2, 0.99);
  EXPECT_GE(recall3, 0.999);
  EXPECT_LE(ghost_rate, 0.005);
  EXPECT_LE(rms, 1.1 * oracle);
}

TEST(Reconstructor, EachCentroidSupportsAtMostOnePoint) {
  std::vector<Eigen::Vector2d> angles;
  auto rig = MakeRig(6, &angles);
  Reconstructor rec(rig);
  for (int k = 0; k < 10; ++k) {
    // Dense markers (96 in the volume) with larger noise: many competing candidates.
    const PointsX3 markers = RandomMarkers(96, 300 + k);
    std::vector<std::vector<int>> truth;
    const FrameInput f = MakeFrame(rig, angles, markers, 0.5, 400 + k, &truth, 0.3);
    FrameResult r;
    rec.Reconstruct(f, &r);
    std::set<std::pair<int, int>> used;
    for (const Observation& o : r.observations)
      EXPECT_TRUE(used.insert({o.camera, o.centroid}).second) << "frame " << k;
    std::set<int> cams;
    for (const auto& p : r.points) {
      cams.clear();
      EXPECT_GE(p.num_observations, 2);
      for (int i = 0; i < p.num_observations; ++i)
        EXPECT_TRUE(cams.insert(r.observations[p.first_observation + i].camera).second);
    }
  }
}

TEST(Reconstructor, MovingHeadsNeedTheAnglesAtExposure) {
  // The heads pan at 1 rad/s; encoder samples at 1 kHz; the exposure falls between samples.
  std::vector<Eigen::Vector2d> angles;
  auto rig = MakeRig(6, &angles);
  const PointsX3 markers = RandomMarkers(20, 5);
  const int64_t t_exp = 10'400'000;  // ns, between the 10 ms and 11 ms samples
  std::vector<Eigen::Vector2d> at_exposure = angles;
  std::vector<EncoderTrack> tracks;
  for (size_t c = 0; c < rig.size(); ++c) {
    std::vector<EncoderSample> s;
    for (int i = 0; i < 30; ++i) {
      const int64_t t = i * 1'000'000;
      const double dt = (t - t_exp) * 1e-9;
      s.push_back({t, angles[c].x() + 1.0 * dt, angles[c].y() + 0.3 * dt});
    }
    tracks.emplace_back(s);
  }
  std::vector<std::vector<int>> truth;
  FrameInput f = MakeFrame(rig, at_exposure, markers, 0.05, 9, &truth);
  Reconstructor rec(rig);
  // Interpolated angles: exact for linear motion.
  for (auto& cf : f.cameras) {
    const HeadAngles a = tracks[cf.camera].At(t_exp);
    ASSERT_TRUE(a.ok());
    cf.pan_rad = a.pan_rad;
    cf.tilt_rad = a.tilt_rad;
  }
  FrameResult good;
  rec.Reconstruct(f, &good);
  Score sg;
  ScoreFrame(good, truth, markers, &sg);
  EXPECT_EQ(sg.found2, sg.seen2);
  // Nearest (stale) sample: 0.4 ms late by 1 rad/s = 0.4 mrad, ~1.6 mm at 4 m: still found but
  // with a visibly larger error than with the interpolated angles.
  for (auto& cf : f.cameras) {
    cf.pan_rad = tracks[cf.camera].samples()[10].pan_rad;
    cf.tilt_rad = tracks[cf.camera].samples()[10].tilt_rad;
  }
  FrameResult stale;
  rec.Reconstruct(f, &stale);
  Score ss;
  ScoreFrame(stale, truth, markers, &ss);
  EXPECT_LT(sg.sq_err / sg.n_err, 0.5 * ss.sq_err / std::max(1, ss.n_err));
}

TEST(Reconstructor, BadInputIsFlaggedAndNamed) {
  std::vector<Eigen::Vector2d> angles;
  auto rig = MakeRig(4, &angles);
  const PointsX3 markers = RandomMarkers(20, 8);
  std::vector<std::vector<int>> truth;
  const FrameInput base = MakeFrame(rig, angles, markers, 0.05, 11, &truth);
  Reconstructor rec(rig);
  FrameResult r;

  FrameInput one = base;
  one.cameras.resize(1);
  rec.Reconstruct(one, &r);
  EXPECT_TRUE(r.flags & kFrameFewerThanTwoCameras);
  EXPECT_TRUE(r.points.empty());
  ASSERT_FALSE(r.messages.empty());
  EXPECT_NE(r.messages.back().find("frame 11"), std::string::npos) << r.messages.back();

  FrameInput unknown = base;
  unknown.cameras[1].camera = 17;
  rec.Reconstruct(unknown, &r);
  EXPECT_TRUE(r.flags & kFrameUnknownCamera);
  EXPECT_FALSE(r.cameras[1].used);
  EXPECT_NE(r.messages[0].find("#17"), std::string::npos) << r.messages[0];
  EXPECT_GE(r.points.size(), 15u);  // the other three cameras still work

  FrameInput no_pose = base;
  no_pose.cameras[2].pan_rad = NAN;
  rec.Reconstruct(no_pose, &r);
  EXPECT_TRUE(r.flags & kFrameUnknownPose);
  EXPECT_NE(r.messages[0].find("'cam2'"), std::string::npos) << r.messages[0];
  for (const auto& o : r.observations) EXPECT_NE(o.camera, 2);

  FrameInput out_of_range = base;
  out_of_range.cameras[3].tilt_rad = 2.5;  // limits [-30, 90] deg
  rec.Reconstruct(out_of_range, &r);
  EXPECT_TRUE(r.flags & kFrameAnglesOutOfRange);
  EXPECT_NE(r.messages[0].find("cam3"), std::string::npos);

  FrameInput bad_centroids = base;
  bad_centroids.cameras[0].centroids_px(0, 0) = NAN;
  bad_centroids.cameras[0].centroids_px(1, 0) = 9999;
  rec.Reconstruct(bad_centroids, &r);
  EXPECT_TRUE(r.flags & kFrameInvalidCentroids);
  EXPECT_EQ(r.cameras[0].num_invalid_centroids, 2);
  EXPECT_NE(r.messages[0].find("2 of"), std::string::npos) << r.messages[0];
  for (const auto& o : r.observations) {
    if (o.camera == 0) {
      EXPECT_NE(o.centroid, 0);
      EXPECT_NE(o.centroid, 1);
    }
  }
  Score s;
  ScoreFrame(r, truth, markers, &s);
  EXPECT_EQ(s.ghosts, 0);
  EXPECT_EQ(s.found2, s.seen2);

  FrameInput dup = base;
  dup.cameras.push_back(base.cameras[0]);
  rec.Reconstruct(dup, &r);
  EXPECT_TRUE(r.flags & kFrameUnknownCamera);

  FrameInput flags = base;
  flags.cameras[0].centroid_flags = {1, 2, 3};
  rec.Reconstruct(flags, &r);
  EXPECT_TRUE(r.flags & kFrameBadFlagsSize);

  // A camera whose model is invalid (pose unknown) is skipped every frame, with the reason.
  auto broken = rig;
  PanTiltHead h = broken[1].head();
  h.base_translation.x() = NAN;
  broken[1] = Camera(broken[1].id(), broken[1].intrinsics(), h);
  Reconstructor rec2(broken);
  rec2.Reconstruct(base, &r);
  EXPECT_TRUE(r.flags & kFrameUnknownPose);
  EXPECT_NE(r.messages[0].find("cam1"), std::string::npos);
  for (const auto& p : r.points) EXPECT_TRUE(p.position_mm.allFinite());

  ReconstructOptions bad;
  bad.gate_mm = -1;
  EXPECT_THROW(Reconstructor(rig, bad), std::invalid_argument);
}

TEST(Reconstructor, TwoCameraGhostsAreRejectedByAThirdView) {
  // Markers seen by only two cameras, while a third camera sees the volume but not these
  // markers' ghosts: candidate intersections of wrong ray pairs must not come out.
  std::vector<Eigen::Vector2d> angles;
  auto rig = MakeRig(3, &angles);
  Reconstructor rec(rig);
  int ghosts = 0, output = 0;
  for (int k = 0; k < 20; ++k) {
    const PointsX3 markers = RandomMarkers(30, 600 + k);
    std::vector<std::vector<int>> truth;
    FrameInput f = MakeFrame(rig, angles, markers, 0.1, 700 + k, &truth);
    FrameResult r;
    rec.Reconstruct(f, &r);
    Score s;
    ScoreFrame(r, truth, markers, &s);
    ghosts += s.ghosts;
    output += s.output;
    EXPECT_GE(double(s.found3) / s.seen3, 0.99);
  }
  EXPECT_LE(ghosts, output / 200);
}
}  // namespace
}  // namespace ptm

namespace ptm {
namespace {

TEST(Reconstructor, ConsistencyCheckRejectsTwoViewPointsAThirdCameraShouldSee) {
  std::vector<Eigen::Vector2d> angles;
  auto rig = testing::MakeRig(3, &angles);
  PointsX3 one(1, 3);
  one << 50, -80, 1200;
  std::vector<std::vector<int>> truth;
  FrameInput f = testing::MakeFrame(rig, angles, one, 0.05, 3, &truth);
  f.cameras[2].centroids_px.resize(0, 2);  // camera 2 should see it but reports nothing
  FrameResult r;
  Reconstructor lenient(rig);
  lenient.Reconstruct(f, &r);
  ASSERT_EQ(r.points.size(), 1u);
  EXPECT_TRUE(r.points[0].flags & kPointTwoViews);
  ReconstructOptions strict;
  strict.max_unexplained_views = 0;
  Reconstructor checker(rig, strict);
  checker.Reconstruct(f, &r);
  EXPECT_TRUE(r.points.empty());
  EXPECT_EQ(r.num_rejected_ghosts, 1);
  // Camera 2 reports a centroid near the projection: explained, kept (as a 3-view point).
  f = testing::MakeFrame(rig, angles, one, 0.05, 3, &truth);
  checker.Reconstruct(f, &r);
  ASSERT_EQ(r.points.size(), 1u);
  EXPECT_EQ(r.points[0].num_observations, 3);
}
}  // namespace
}  // namespace ptm

namespace ptm {
namespace {

// One marker seen by the four cameras of the test rig, noise-free.
struct OneMarker {
  std::vector<Eigen::Vector2d> angles;
  std::vector<Camera> rig = testing::MakeRig(4, &angles);
  PointsX3 one = (PointsX3(1, 3) << 20, 40, 1100).finished();
  std::vector<std::vector<int>> truth;
  FrameInput f = testing::MakeFrame(rig, angles, one, 0.0, 3, &truth);
};

TEST(Reconstructor, MergedCentroidsAreDownWeightedAndFlagged) {
  OneMarker s;
  auto& [angles, rig, one, truth, f] = s;
  // Camera 0's centroid is off by 0.6 px (~4 mm at 4 m, inside the gate), as a merged blob's.
  f.cameras[0].centroids_px(0, 0) += 0.6;
  Reconstructor rec(rig);
  FrameResult plain, merged;
  rec.Reconstruct(f, &plain);
  f.cameras[0].centroid_flags = {1u << 2};  // kBlobMerged
  rec.Reconstruct(f, &merged);
  ASSERT_EQ(plain.points.size(), 1u);
  ASSERT_EQ(merged.points.size(), 1u);
  EXPECT_FALSE(plain.points[0].flags & kPointFromMerged);
  EXPECT_TRUE(merged.points[0].flags & kPointFromMerged);
  EXPECT_LT(merged.points[0].quality, plain.points[0].quality);
  const double e_plain = (plain.points[0].position_mm - one.row(0).transpose()).norm();
  const double e_merged = (merged.points[0].position_mm - one.row(0).transpose()).norm();
  EXPECT_LT(e_merged, 0.6 * e_plain);  // the biased view counts a quarter as much
}

TEST(Reconstructor, AViewOfANeighbouringMarkerIsDroppedByItsDeletedResidual) {
  // Camera 0 sees only a neighbouring marker's centroid, 1.1 px off: within max_residual_px (2)
  // once the point has moved towards it, but 1.1 px from where the other three views put it.
  OneMarker s;
  auto& [angles, rig, one, truth, f] = s;
  f.cameras[0].centroids_px(0, 0) += 1.1;
  for (const auto search : {Reconstructor::Search::kSeeded, Reconstructor::Search::kAllPairs}) {
    Reconstructor rec(rig);
    rec.SetSearch(search);
    FrameResult r;
    rec.Reconstruct(f, &r);
    ASSERT_EQ(r.points.size(), 1u);
    EXPECT_EQ(r.points[0].num_observations, 3);
    for (int i = 0; i < r.points[0].num_observations; ++i)
      EXPECT_NE(r.observations[r.points[0].first_observation + i].camera, f.cameras[0].camera);
    EXPECT_LT((r.points[0].position_mm - one.row(0).transpose()).norm(), 0.05);
  }
}
}  // namespace
}  // namespace ptm

namespace ptm {
namespace {

TEST(Reconstructor, PlaneAngleBinsFindTheSameCandidatesAsAllPairs) {
  // The pair stage bins rays by epipolar plane angle for large ray counts and tests all pairs
  // for small ones; both must give the same candidates in the same order, hence identical
  // frames. Dense and sparse frames, 0 to 0.5 px noise, 2 to 12 cameras (with opposite pairs).
  for (const int cams : {2, 3, 6, 12}) {
    std::vector<Eigen::Vector2d> angles;
    auto rig = MakeRig(cams, &angles);
    Reconstructor all_pairs(rig), binned(rig);
    all_pairs.SetSearch(Reconstructor::Search::kAllPairs);
    binned.SetSearch(Reconstructor::Search::kAllPairs);
    all_pairs.SetBinnedMinRaysForTesting(1 << 30);
    binned.SetBinnedMinRaysForTesting(0);
    for (const int m : {1, 7, 48, 150}) {
      for (int k = 0; k < 3; ++k) {
        std::vector<std::vector<int>> truth;
        const FrameInput f =
            MakeFrame(rig, angles, RandomMarkers(m, 900 + k), 0.25 * k, 950 + k + m, &truth, 0.1);
        FrameResult a, b;
        all_pairs.Reconstruct(f, &a);
        binned.Reconstruct(f, &b);
        ASSERT_EQ(a.num_candidate_pairs, b.num_candidate_pairs) << cams << " cams, " << m;
        ASSERT_EQ(a.points.size(), b.points.size()) << cams << " cams, " << m;
        ASSERT_EQ(a.observations.size(), b.observations.size());
        for (size_t i = 0; i < a.points.size(); ++i)
          EXPECT_EQ(a.points[i].position_mm, b.points[i].position_mm);
        for (size_t i = 0; i < a.observations.size(); ++i) {
          EXPECT_EQ(a.observations[i].camera, b.observations[i].camera);
          EXPECT_EQ(a.observations[i].centroid, b.observations[i].centroid);
        }
        if (m >= 48) {
          EXPECT_GT(a.num_candidate_pairs, 0);
        }
      }
    }
  }
}
// The (camera, centroid) sets of a frame's points, sorted, one string key per point.
std::set<std::vector<std::pair<int, int>>> PointKeys(const FrameResult& r) {
  std::set<std::vector<std::pair<int, int>>> keys;
  for (const ReconstructedPoint& p : r.points) {
    std::vector<std::pair<int, int>> k;
    for (int i = 0; i < p.num_observations; ++i) {
      const Observation& o = r.observations[p.first_observation + i];
      k.emplace_back(o.camera, o.centroid);
    }
    std::sort(k.begin(), k.end());
    keys.insert(k);
  }
  return keys;
}

TEST(Reconstructor, SeededSearchFindsThePointsOfTheAllPairsSearch) {
  // The seeded search pairs only unclaimed rays camera pair by camera pair and grows through
  // grids; it must give the all-pairs search's points on simulated scenes of 2 to 24 cameras
  // and 1 to 192 markers, 10-20% occlusion. Without noise the views of every point are the same
  // (<= 0.5% may differ); with 0.25-0.5 px noise (rays near the 6 mm gate) a seed from another
  // camera pair can take a view more or fewer, so there the markers found, the views and the
  // error must agree.
  int exact_total = 0, exact_differ = 0, markers_total = 0, only_all = 0, only_seeded = 0;
  long views_seeded = 0, views_all = 0;
  double sq_seeded = 0, sq_all = 0;  // markers found by both
  int n_common = 0;
  Score seeded_score, all_score;
  for (const int cams : {2, 3, 6, 12, 24}) {
    std::vector<Eigen::Vector2d> angles;
    auto rig = MakeRig(cams, &angles);
    Reconstructor seeded(rig), all_pairs(rig);
    all_pairs.SetSearch(Reconstructor::Search::kAllPairs);
    ASSERT_EQ(seeded.search(), Reconstructor::Search::kSeeded);
    for (const int m : {1, 7, 48, 192}) {
      if (cams == 24 && m < 48) continue;
      for (int k = 0; k < 3; ++k) {
        const PointsX3 markers = RandomMarkers(m, 700 + k + m);
        std::vector<std::vector<int>> truth;
        const FrameInput f =
            MakeFrame(rig, angles, markers, 0.25 * k, 750 + k + m + cams, &truth, 0.1 + 0.05 * k);
        FrameResult a, b;
        seeded.Reconstruct(f, &a);
        all_pairs.Reconstruct(f, &b);
        ScoreFrame(a, truth, markers, &seeded_score);
        ScoreFrame(b, truth, markers, &all_score);
        if (k == 0) {
          const auto ka = PointKeys(a), kb = PointKeys(b);
          int common = 0;
          for (const auto& key : ka) common += static_cast<int>(kb.count(key));
          exact_total += static_cast<int>(kb.size());
          exact_differ += static_cast<int>(ka.size() + kb.size()) - 2 * common;
        }
        // Markers found (a point whose views are all of that marker) by one search only.
        auto found = [&](const FrameResult& r, long* views) {
          std::map<int, Eigen::Vector3d> out;
          for (const ReconstructedPoint& p : r.points) {
            std::set<int> ids;
            for (int i = 0; i < p.num_observations; ++i) {
              const Observation& o = r.observations[p.first_observation + i];
              ids.insert(truth[o.camera][o.centroid]);
            }
            if (ids.size() == 1) out[*ids.begin()] = p.position_mm;
            *views += p.num_observations;
          }
          return out;
        };
        const auto fa = found(a, &views_seeded), fb = found(b, &views_all);
        int common = 0;
        for (const auto& [id, x] : fa) {
          const auto it = fb.find(id);
          if (it == fb.end()) continue;
          ++common;
          sq_seeded += (x - markers.row(id).transpose()).squaredNorm();
          sq_all += (it->second - markers.row(id).transpose()).squaredNorm();
          ++n_common;
        }
        markers_total += static_cast<int>(fb.size());
        only_all += static_cast<int>(fb.size()) - common;
        only_seeded += static_cast<int>(fa.size()) - common;
        if (m == 192 && cams == 24) {
          EXPECT_GE(b.points.size(), 185u);
          EXPECT_LE(a.num_candidate_pairs, b.num_candidate_pairs / 4) << "seeded search pairs";
        }
      }
    }
  }
  const auto recall = [](const Score& s) { return double(s.found2) / s.seen2; };
  const auto ghosts = [](const Score& s) { return double(s.ghosts) / s.output; };
  const double rms_seeded = std::sqrt(sq_seeded / n_common), rms_all = std::sqrt(sq_all / n_common);
  std::printf("noiseless: %d points, %d differ in a view; all: markers found by all pairs %d, "
              "of them not by seeded %d, found by seeded only %d; views seeded %ld all pairs %ld; "
              "recall %.5f / %.5f; ghosts %.5f / %.5f; rms (markers found by both) %.4f / %.4f mm\n",
              exact_total, exact_differ, markers_total, only_all, only_seeded, views_seeded, views_all,
              recall(seeded_score), recall(all_score), ghosts(seeded_score), ghosts(all_score),
              rms_seeded, rms_all);
  EXPECT_LE(exact_differ, exact_total / 200);
  EXPECT_LE(only_all, markers_total / 100);  // measured 0.5% each way
  EXPECT_LE(only_seeded, markers_total / 100);
  EXPECT_NEAR(double(views_seeded) / views_all, 1.0, 0.01);
  EXPECT_GE(recall(seeded_score), recall(all_score) - 0.002);
  EXPECT_LE(ghosts(seeded_score), ghosts(all_score) + 0.002);
  EXPECT_LE(rms_seeded, 1.05 * rms_all);
}

}  // namespace
}  // namespace ptm
