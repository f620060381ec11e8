#include "ptm/label/labeler.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <random>
#include <string>
#include <thread>
#include <vector>

#include <Eigen/Geometry>
#include <gtest/gtest.h>

#include "ptm/label/scenes.h"

namespace ptm::label {
namespace {

struct Score {
  int visible = 0, correct = 0, wrong = 0, ghosts_labeled = 0;
  int findable = 0, findable_correct = 0;  // markers of parts with >= 3 visible markers
};

void Accumulate(const BodyModel& model, const Scene& s, const LabelResult& r, Score* score) {
  std::vector<int> visible(model.num_markers(), 0);
  for (int t : s.truth)
    if (t >= 0) visible[t] = 1;
  std::vector<int> findable(model.num_markers(), 0);
  for (const PartModel& part : model.parts) {
    int v = 0;
    for (int mk : part.markers) v += visible[mk];
    if (v >= 3)
      for (int mk : part.markers) findable[mk] = 1;
  }
  for (int k = 0; k < s.num_points(); ++k) {
    if (s.truth[k] >= 0) {
      ++score->visible;
      if (r.assignment[k] == s.truth[k]) ++score->correct;
      else if (r.assignment[k] >= 0) ++score->wrong;
      if (findable[s.truth[k]]) {
        ++score->findable;
        score->findable_correct += r.assignment[k] == s.truth[k];
      }
    } else if (r.assignment[k] >= 0) {
      ++score->ghosts_labeled;
    }
  }
}

std::vector<double> Flatten(const std::vector<Eigen::Vector3d>& pts) {
  std::vector<double> xyz;
  for (const Eigen::Vector3d& p : pts) xyz.insert(xyz.end(), {p(0), p(1), p(2)});
  return xyz;
}

void RigidMove(std::vector<double>* xyz, const RigidTransform& t) {
  for (size_t k = 0; k < xyz->size(); k += 3) {
    const Eigen::Vector3d x = t * Eigen::Vector3d((*xyz)[k], (*xyz)[k + 1], (*xyz)[k + 2]);
    (*xyz)[k] = x(0);
    (*xyz)[k + 1] = x(1);
    (*xyz)[k + 2] = x(2);
  }
}

// The asymmetric 4-marker thigh of the two-part scenes (markers 0-3, tolerance 3 mm).
PartModel Thigh(const std::string& name = "thigh") {
  return {name, {0, 1, 2, 3}, {{0, 0, 0}, {60, 30, -150}, {-40, 55, -260}, {10, 20, -380}}, 3.0, {}};
}

// A trial's rigid motion of the whole scene: a random rotation, `step` times the trial number on.
RigidTransform TrialMotion(std::mt19937_64& rng, int trial, const Eigen::Vector3d& step) {
  RigidTransform t;
  t.rotation = RandomRotation(rng);
  t.translation = trial * step;
  return t;
}

// The markers `seen` of `world` moved by t, among 2 ghosts, with 0.2 mm noise; the truth as
// indices into `world`.
Scene SeenScene(const std::vector<Eigen::Vector3d>& world, const std::vector<int>& seen, const RigidTransform& t,
                std::mt19937_64& rng) {
  std::vector<Eigen::Vector3d> moved;
  for (int k : seen) moved.push_back(t * world[k]);
  Scene s = MakeScene(moved, rng, 0.0, 2, 0.2);
  for (int& id : s.truth)
    if (id >= 0) id = seen[id];
  return s;
}

TEST(Labeler, CleanFullBodyIsLabeledCompletely) {
  const ArticulatedBody body = ArticulatedBody::FullBody48(1);
  Labeler lab(body.model(), {});
  std::mt19937_64 rng(5);
  for (int f = 0; f < 50; ++f) {
    const Scene s = body.Sample(rng, 0.0, 0, 0.3);
    const LabelResult r = lab.Label(s.xyz.data(), s.num_points());
    for (int k = 0; k < s.num_points(); ++k) ASSERT_EQ(r.assignment[k], s.truth[k]) << "frame " << f;
    EXPECT_TRUE(r.estimated_markers.empty());
    for (const PartResult& p : r.parts) {
      EXPECT_TRUE(p.found);
      EXPECT_LT(p.rms_mm, 1.5);
      EXPECT_GE(p.num_candidates, 1);
    }
    EXPECT_TRUE(r.search_complete);
    EXPECT_GT(r.time_us, 0.0);
  }
}

TEST(Labeler, DropoutAndGhostsRarelyMislabel) {
  const ArticulatedBody body = ArticulatedBody::FullBody48(2);
  Labeler lab(body.model(), {});
  std::mt19937_64 rng(6);
  Score score;
  int estimated = 0;
  double est_err2 = 0;
  for (int f = 0; f < 300; ++f) {
    std::mt19937_64 pose_rng(1000 + f);
    const std::vector<Eigen::Vector3d> world = body.Pose(pose_rng, 35.0);
    const Scene s = MakeScene(world, rng, 0.1, 2, 0.5);
    const LabelResult r = lab.Label(s.xyz.data(), s.num_points());
    Accumulate(body.model(), s, r, &score);
    for (size_t e = 0; e < r.estimated_markers.size(); ++e) {
      est_err2 += (r.estimated_positions[e] - world[r.estimated_markers[e]]).squaredNorm();
      ++estimated;
    }
  }
  EXPECT_GT(score.findable_correct, 0.995 * score.findable);
  EXPECT_GT(score.correct, 0.8 * score.visible);  // 3-marker parts that lost one cannot be found
  EXPECT_LT(score.wrong, 0.002 * score.visible);
  EXPECT_LT(score.ghosts_labeled, 6);
  ASSERT_GT(estimated, 100);
  EXPECT_LT(std::sqrt(est_err2 / estimated), 5.0);
}

TEST(Labeler, InvariantUnderRigidMotionOfScene) {
  const ArticulatedBody body = ArticulatedBody::FullBody48(3);
  Labeler lab(body.model(), {});
  std::mt19937_64 rng(7);
  for (int f = 0; f < 40; ++f) {
    Scene s = body.Sample(rng, 0.1, 2, 0.5);
    const LabelResult a = lab.Label(s.xyz.data(), s.num_points());
    RigidTransform t;
    t.rotation = RandomRotation(rng);
    t.translation = Eigen::Vector3d(5000, -3000, 1234);
    RigidMove(&s.xyz, t);
    const LabelResult b = lab.Label(s.xyz.data(), s.num_points());
    ASSERT_EQ(a.assignment, b.assignment) << "frame " << f;
    ASSERT_EQ(a.estimated_markers, b.estimated_markers);
    for (size_t e = 0; e < a.estimated_positions.size(); ++e)
      EXPECT_LT((t * a.estimated_positions[e] - b.estimated_positions[e]).norm(), 1e-3);
  }
}

TEST(Labeler, IdenticalForOneAndManyThreads) {
  const ArticulatedBody body = ArticulatedBody::FullBody48(4);
  LabelerOptions one, many;
  many.num_threads = 3;
  many.parallel_min_us = 0;  // the pool for every frame, however light
  Labeler lab1(body.model(), one), lab3(body.model(), many);
  std::mt19937_64 rng(8);
  std::vector<double> batch;
  const int num_frames = 64;
  int n = 0;
  for (int f = 0; f < num_frames; ++f) {
    Scene s = body.Sample(rng, 0.0, 2, 0.5);
    n = s.num_points();
    // Drop rows by NaN so that every frame has the same row count.
    for (int k = 0; k < n; ++k)
      if (std::uniform_real_distribution<double>(0, 1)(rng) < 0.1) s.xyz[3 * k] = std::nan("");
    batch.insert(batch.end(), s.xyz.begin(), s.xyz.end());
  }
  const auto r1 = lab1.LabelBatch(batch.data(), num_frames, n);
  const auto r3 = lab3.LabelBatch(batch.data(), num_frames, n);
  for (int f = 0; f < num_frames; ++f) {
    ASSERT_EQ(r1[f].assignment, r3[f].assignment);
    const LabelResult single = lab3.Label(batch.data() + 3 * n * f, n);  // parallel part searches
    ASSERT_TRUE(single.parallel_parts);
    ASSERT_EQ(single.assignment, r1[f].assignment);
    for (size_t p = 0; p < single.parts.size(); ++p) ASSERT_EQ(single.parts[p].num_candidates, r1[f].parts[p].num_candidates);
  }
}

TEST(Labeler, PoolOnlyForFramesHeavyEnough) {
  // parallel_min_us: the part searches use the pool once the frames' moving average reaches it
  // (thresholds far from any real frame time: the mechanism, not the machine, is under test).
  const ArticulatedBody body = ArticulatedBody::FullBody48(4);
  std::mt19937_64 rng(9);
  const Scene s = body.Sample(rng, 0.0, 2, 0.5);
  LabelerOptions never, soon, one;
  never.num_threads = soon.num_threads = 2;
  never.parallel_min_us = 1e12;
  soon.parallel_min_us = 1e-6;
  soon.pool_spin_us = 1e6;  // frames 1 s apart still count as back to back: a slow machine passes
  Labeler lab_never(body.model(), never), lab_soon(body.model(), soon), lab1(body.model(), one);
  const LabelResult ref = lab1.Label(s.xyz.data(), s.num_points());
  EXPECT_FALSE(ref.parallel_parts);
  for (int f = 0; f < 5; ++f) {
    const LabelResult a = lab_never.Label(s.xyz.data(), s.num_points());
    const LabelResult b = lab_soon.Label(s.xyz.data(), s.num_points());
    EXPECT_FALSE(a.parallel_parts);
    EXPECT_EQ(b.parallel_parts, f > 0);  // the first frame has no history: serial
    EXPECT_EQ(a.assignment, ref.assignment);
    EXPECT_EQ(b.assignment, ref.assignment);
  }
  // Frames further apart than the workers spin stay serial, however heavy.
  LabelerOptions cold = soon;
  cold.pool_spin_us = 1;
  Labeler lab_cold(body.model(), cold);
  for (int f = 0; f < 4; ++f) {
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
    const LabelResult c = lab_cold.Label(s.xyz.data(), s.num_points());
    EXPECT_FALSE(c.parallel_parts) << f;
    EXPECT_EQ(c.assignment, ref.assignment);
  }
  LabelerOptions bad;
  bad.parallel_min_us = -1;
  EXPECT_THROW(bad.Check(), std::invalid_argument);
  LabelerOptions bad_spin;
  bad_spin.pool_spin_us = -1;
  EXPECT_THROW(bad_spin.Check(), std::invalid_argument);
}

TEST(Labeler, NanRowsIgnored) {
  const ArticulatedBody body = ArticulatedBody::FullBody48(5);
  Labeler lab(body.model(), {});
  std::mt19937_64 rng(9);
  Scene s = body.Sample(rng, 0.0, 0, 0.3);
  std::vector<double> xyz = {std::nan(""), 0, 0};
  xyz.insert(xyz.end(), s.xyz.begin(), s.xyz.end());
  const LabelResult r = lab.Label(xyz.data(), s.num_points() + 1);
  ASSERT_EQ(static_cast<int>(r.assignment.size()), s.num_points() + 1);
  EXPECT_EQ(r.assignment[0], -1);
  for (int k = 0; k < s.num_points(); ++k) EXPECT_EQ(r.assignment[k + 1], s.truth[k]);
}

TEST(Labeler, ReferenceAgreesWithFastOnUnambiguousScenes) {
  const ArticulatedBody body = ArticulatedBody::Table3(6);
  LabelerOptions ref;
  ref.method = Method::kReference;
  Labeler fast(body.model(), {}), slow(body.model(), ref);
  std::mt19937_64 rng(10);
  int compared = 0;
  for (int f = 0; f < 60; ++f) {
    const Scene s = body.Sample(rng, f % 2 ? 0.1 : 0.0, 2, 0.5);
    const LabelResult a = fast.Label(s.xyz.data(), s.num_points());
    const LabelResult b = slow.Label(s.xyz.data(), s.num_points());
    ASSERT_TRUE(b.search_complete);
    // Unambiguous: every part has at most one confirmed candidate in both methods.
    bool unambiguous = true;
    for (size_t p = 0; p < a.parts.size(); ++p) {
      ASSERT_EQ(a.parts[p].num_candidates, b.parts[p].num_candidates);
      unambiguous = unambiguous && a.parts[p].num_candidates <= 1;
    }
    if (!unambiguous) continue;
    ++compared;
    ASSERT_EQ(a.assignment, b.assignment) << "frame " << f;
  }
  EXPECT_GT(compared, 40);
}

TEST(Labeler, ReferenceAgreesOnTable1Scenes) {
  // Six congruent parts: the instances are interchangeable, but which points are labeled (and
  // the per-part candidate counts) must agree.
  for (int m : {4, 5}) {
    const Table1Case tc = MakeTable1Case(m, 36, 100 + m);
    LabelerOptions ref;
    ref.method = Method::kReference;
    Labeler fast(tc.model, {}), slow(tc.model, ref);
    const LabelResult a = fast.Label(tc.scene.xyz.data(), tc.scene.num_points());
    const LabelResult b = slow.Label(tc.scene.xyz.data(), tc.scene.num_points());
    for (int k = 0; k < tc.scene.num_points(); ++k) {
      EXPECT_EQ(a.assignment[k] >= 0, tc.scene.truth[k] >= 0);
      EXPECT_EQ(b.assignment[k] >= 0, tc.scene.truth[k] >= 0);
      if (a.assignment[k] >= 0) {
        EXPECT_EQ(a.assignment[k] % m, tc.scene.truth[k] % m);  // same vertex
      }
    }
    for (int p = 0; p < 6; ++p) {
      EXPECT_EQ(a.parts[p].num_candidates, 6);
      EXPECT_EQ(b.parts[p].num_candidates, 6);
    }
  }
}

TEST(Labeler, ReferenceOnTwoThreadsIsTheSerialReference) {
  // The reference method's combinations go to the pool in chunks (SolveBodyExhaustive): the
  // labels, the chosen parts and the combination count must be the serial ones, also when the
  // combination limit cuts the enumeration short.
  for (const int m : {4, 5}) {
    const Table1Case tc = MakeTable1Case(m, 36, 200 + m);  // 7^6 = 117649 combinations
    for (const int64_t limit : {int64_t{1} << 40, int64_t{50000}}) {
      LabelerOptions one, two;
      one.method = two.method = Method::kReference;
      one.max_nodes = two.max_nodes = limit;
      two.num_threads = 2;
      two.parallel_min_us = 0;  // the pool for every frame
      Labeler serial(tc.model, one), pooled(tc.model, two);
      const LabelResult a = serial.Label(tc.scene.xyz.data(), tc.scene.num_points());
      const LabelResult b = pooled.Label(tc.scene.xyz.data(), tc.scene.num_points());
      ASSERT_TRUE(b.parallel_parts);
      EXPECT_EQ(a.search_complete, limit > 50000);
      EXPECT_EQ(b.search_complete, a.search_complete);
      EXPECT_EQ(b.nodes, a.nodes);
      EXPECT_EQ(b.assignment, a.assignment) << m << " markers, limit " << limit;
      for (size_t p = 0; p < a.parts.size(); ++p) {
        EXPECT_EQ(b.parts[p].found, a.parts[p].found);
        EXPECT_EQ(b.parts[p].num_ambiguous, a.parts[p].num_ambiguous);
        EXPECT_EQ(b.parts[p].rms_mm, a.parts[p].rms_mm);
      }
    }
  }
  // Linked parts with dropout and ghosts (partial evidence, ambiguities).
  const ArticulatedBody body = ArticulatedBody::Table3(6);
  LabelerOptions one, two;
  one.method = two.method = Method::kReference;
  two.num_threads = 2;
  two.parallel_min_us = 0;
  Labeler serial(body.model(), one), pooled(body.model(), two);
  std::mt19937_64 rng(11);
  for (int f = 0; f < 40; ++f) {
    const Scene s = body.Sample(rng, 0.15, 3, 0.5);
    const LabelResult a = serial.Label(s.xyz.data(), s.num_points());
    const LabelResult b = pooled.Label(s.xyz.data(), s.num_points());
    ASSERT_EQ(b.assignment, a.assignment) << "frame " << f;
    ASSERT_EQ(b.nodes, a.nodes);
    ASSERT_EQ(b.estimated_markers, a.estimated_markers);
  }
}

TEST(Labeler, CongruentPartsAreBoundedByTheCandidatesLeft) {
  // Six interchangeable parts take candidates in increasing key order, one per key: once one
  // takes candidate c, at most the candidates of larger keys are left for the parts after it.
  // Bounding by that, the whole-body search of a Table 1 scene visits under 100 nodes (about
  // 165 when every later part was assumed to take its best candidate), and finds what the
  // exhaustive reference finds.
  LabelerOptions ref;
  ref.method = Method::kReference;
  for (const auto& [m, n] : std::vector<std::pair<int, int>>{{4, 24}, {4, 42}, {5, 30}, {6, 36}, {7, 42}})
    for (uint64_t seed = 0; seed < 3; ++seed) {
      const Table1Case tc = MakeTable1Case(m, n, 900 + seed);
      const LabelResult a = Labeler(tc.model, {}).Label(tc.scene.xyz.data(), tc.scene.num_points());
      const LabelResult b = Labeler(tc.model, ref).Label(tc.scene.xyz.data(), tc.scene.num_points());
      EXPECT_LT(a.nodes, 100) << m << "x6/" << n << " seed " << seed;
      for (int k = 0; k < tc.scene.num_points(); ++k) {
        ASSERT_EQ(a.assignment[k] >= 0, b.assignment[k] >= 0) << m << "x6/" << n << " seed " << seed;
        if (a.assignment[k] >= 0) {
          EXPECT_EQ(a.assignment[k] % m, b.assignment[k] % m);
        }
      }
    }
}

TEST(Labeler, SharedSearchesOfIdenticalPartsChangeNothing) {
  for (int m : {4, 6}) {
    const Table1Case tc = MakeTable1Case(m, 42, 300 + m);
    LabelerOptions unshared;
    unshared.share_searches = false;
    Labeler a(tc.model, {}), b(tc.model, unshared);
    const LabelResult ra = a.Label(tc.scene.xyz.data(), tc.scene.num_points());
    const LabelResult rb = b.Label(tc.scene.xyz.data(), tc.scene.num_points());
    EXPECT_EQ(ra.assignment, rb.assignment);
    for (size_t p = 0; p < ra.parts.size(); ++p) {
      EXPECT_EQ(ra.parts[p].num_candidates, rb.parts[p].num_candidates);
      EXPECT_EQ(ra.parts[p].triangle_hits, rb.parts[p].triangle_hits);
    }
  }
}

TEST(Labeler, CleanFrameAfterGarbageWithPrior) {
  const ArticulatedBody body = ArticulatedBody::FullBody48(7);
  LabelerOptions opt;
  opt.use_prior = true;
  Labeler lab(body.model(), opt);
  std::mt19937_64 rng(11);
  const Scene clean1 = body.Sample(rng, 0.0, 0, 0.3);
  // Garbage: the same number of points, uniformly random.
  Scene garbage = clean1;
  std::uniform_real_distribution<double> u(-1500, 1500);
  for (double& v : garbage.xyz) v = u(rng);
  // A second garbage kind: the body with every part shuffled to another part's place.
  const Scene clean2 = body.Sample(rng, 0.0, 0, 0.3);
  std::vector<double> batch;
  const Scene* scenes[5] = {&clean1, &garbage, &clean2, &clean1, &clean2};
  for (const Scene* s : scenes) {
    ASSERT_EQ(s->num_points(), clean1.num_points());
    batch.insert(batch.end(), s->xyz.begin(), s->xyz.end());
  }
  const auto rs = lab.LabelBatch(batch.data(), 5, clean1.num_points());
  for (int f : {0, 2, 3, 4}) {
    for (int k = 0; k < scenes[f]->num_points(); ++k) ASSERT_EQ(rs[f].assignment[k], scenes[f]->truth[k]) << "frame " << f;
  }
  // Frame 3 repeats frame 0 right after frame 2: the prior is wrong everywhere, still correct.
  EXPECT_FALSE(rs[2].used_prior && rs[2].parts[0].tracked);
  // And a prior that is right prunes the search.
  const LabelResult again = lab.Label(clean1.xyz.data(), clean1.num_points(), &rs[0]);
  EXPECT_TRUE(again.used_prior);
  EXPECT_EQ(again.assignment, rs[0].assignment);
}

TEST(Labeler, PriorOnMotionMatchesNoPrior) {
  const ArticulatedBody body = ArticulatedBody::FullBody48(9);
  Labeler lab(body.model(), {});
  std::mt19937_64 rng(15);
  LabelResult last;
  int same = 0, used = 0;
  Score with, without;
  const int num_frames = 240;
  for (int f = 0; f < num_frames; ++f) {
    const Scene s = MakeScene(body.Motion(f / 240.0), rng, 0.1, 2, 0.5);
    const LabelResult a = lab.Label(s.xyz.data(), s.num_points());
    LabelResult b = lab.Label(s.xyz.data(), s.num_points(), f > 0 ? &last : nullptr);
    Accumulate(body.model(), s, a, &without);
    Accumulate(body.model(), s, b, &with);
    same += a.assignment == b.assignment;
    used += b.used_prior;
    last = std::move(b);
  }
  EXPECT_GT(used, num_frames * 9 / 10);
  EXPECT_GT(same, num_frames * 95 / 100);
  EXPECT_LE(with.wrong, without.wrong + 2);
  EXPECT_GE(with.findable_correct, without.findable_correct - 5);
}

// The full body's motion at 100 Hz, carried along at 4 m/s more: 40-50 mm per frame, beyond
// track_radius_mm (25 mm), as a runner's feet move at 100 Hz.
std::vector<Eigen::Vector3d> FastPose(const ArticulatedBody& body, int f) {
  std::vector<Eigen::Vector3d> w = body.Motion(f / 100.0);
  for (Eigen::Vector3d& x : w) x += Eigen::Vector3d(40.0 * f, 0, 0);
  return w;
}

std::vector<Scene> FastMotion(const ArticulatedBody& body, int num_frames, std::mt19937_64& rng) {
  std::vector<Scene> scenes;
  for (int f = 0; f < num_frames; ++f) scenes.push_back(MakeScene(FastPose(body, f), rng, 0.1, 2, 0.5));
  return scenes;
}

TEST(Labeler, FastPartsAreTrackedWhereTheirMotionCarriesThem) {
  const ArticulatedBody body = ArticulatedBody::FullBody48(9);
  const BodyModel& model = body.model();
  std::mt19937_64 rng(21);
  const std::vector<Scene> scenes = FastMotion(body, 60, rng);
  LabelerOptions still;
  still.predict_motion = false;
  Labeler predicting(model, {}), standing(model, still);
  int tracked[2] = {0, 0}, found[2] = {0, 0}, with_motion = 0, checked = 0;
  Score score[2];
  for (int which = 0; which < 2; ++which) {
    Labeler& lab = which == 0 ? predicting : standing;
    LabelResult last;
    for (size_t f = 0; f < scenes.size(); ++f) {
      const Scene& s = scenes[f];
      LabelResult r = lab.Label(s.xyz.data(), s.num_points(), f > 0 ? &last : nullptr);
      Accumulate(model, s, r, &score[which]);
      for (int p = 0; p < model.num_parts(); ++p) {
        if (f < 2 || !r.parts[p].found) continue;
        ++found[which];
        tracked[which] += r.parts[p].tracked;
      }
      if (which == 0 && f > 0) {
        // A motion only between poses fitted to the same observed markers.
        std::vector<char> before(model.num_markers(), 0), now(model.num_markers(), 0);
        for (int a : last.assignment)
          if (a >= 0) before[a] = 1;
        for (int a : r.assignment)
          if (a >= 0) now[a] = 1;
        for (int p = 0; p < model.num_parts(); ++p) {
          const PartResult &a = last.parts[p], &b = r.parts[p];
          // Lost, ambiguous or a lone triangle: the track coasts (TrackCoastsThroughLostFrames).
          if (!b.found || b.frames_lost > 0 || !b.trackable) continue;
          if (!a.found || a.num_ambiguous > 0) {
            EXPECT_EQ(b.has_motion, a.has_motion);  // carried on from the coasting track
            continue;
          }
          bool same = true;
          for (int mk : model.parts[p].markers) same = same && before[mk] == now[mk];
          // Seen through other markers: the motion before carries on.
          EXPECT_EQ(b.has_motion, same || a.has_motion) << "frame " << f << " part " << p;
          if (!same) {
            if (a.has_motion) {
              EXPECT_LT((b.motion.translation - a.motion.translation).norm(), 1e-12);
            }
            continue;
          }
          ++with_motion;
          // world_from_part = motion * previous world_from_part
          const Eigen::Matrix3d rot = b.motion.rotation * a.world_from_part.rotation;
          const Eigen::Vector3d tr = b.motion.rotation * a.world_from_part.translation + b.motion.translation;
          EXPECT_LT((rot - b.world_from_part.rotation).norm(), 1e-9);
          EXPECT_LT((tr - b.world_from_part.translation).norm(), 1e-6);
          ++checked;
        }
      }
      last = std::move(r);
    }
  }
  EXPECT_GT(checked, 100);
  EXPECT_GT(with_motion, 100);
  // Carried by their motion, nearly all parts are tracked; where they stood, few.
  EXPECT_GT(tracked[0], found[0] * 8 / 10) << tracked[0] << " of " << found[0];
  EXPECT_LT(tracked[1], found[1] * 3 / 10) << tracked[1] << " of " << found[1];
  EXPECT_LE(score[0].wrong, score[1].wrong + 2);
  EXPECT_GE(score[0].findable_correct, score[1].findable_correct);
}

TEST(Labeler, TrackCoastsThroughLostFrames) {
  const ArticulatedBody body = ArticulatedBody::FullBody48(9);
  const BodyModel& model = body.model();
  std::mt19937_64 rng(22);
  std::vector<Scene> scenes;
  for (int f = 0; f < 7; ++f) scenes.push_back(MakeScene(FastPose(body, f), rng, 0.0, 0, 0.3));
  // Part 0 loses all its markers in frames 4..5 (two lost frames), then comes back.
  const int part = 0;
  auto drop_part = [&](Scene* s) {
    Scene kept;
    for (int k = 0; k < s->num_points(); ++k) {
      const int t = s->truth[k];
      const auto& mk = model.parts[part].markers;
      if (t >= 0 && std::find(mk.begin(), mk.end(), t) != mk.end()) continue;
      kept.truth.push_back(t);
      kept.xyz.insert(kept.xyz.end(), s->xyz.begin() + 3 * k, s->xyz.begin() + 3 * k + 3);
    }
    *s = kept;
  };
  drop_part(&scenes[4]);
  drop_part(&scenes[5]);
  for (int coast : {0, 2, 1}) {
    LabelerOptions opt;
    opt.track_coast_frames = coast;
    Labeler lab(model, opt);
    LabelResult last;
    for (int f = 0; f < 7; ++f) {
      const Scene& s = scenes[f];
      LabelResult r = lab.Label(s.xyz.data(), s.num_points(), f > 0 ? &last : nullptr);
      for (int k = 0; k < s.num_points(); ++k) ASSERT_EQ(r.assignment[k], s.truth[k]) << "coast " << coast << " frame " << f;
      const PartResult& pr = r.parts[part];
      if (f == 4 || f == 5) {
        EXPECT_FALSE(pr.found);
        EXPECT_EQ(pr.trackable, f - 3 <= coast) << "coast " << coast << " frame " << f;
        if (pr.trackable) {
          EXPECT_EQ(pr.frames_lost, f - 3);
        }
      }
      if (f == 6) {
        EXPECT_EQ(pr.tracked, coast >= 2) << "coast " << coast;
      }
      if (f == 5 && coast == 2) {
        // Two frames on from frame 3's pose at frame 3's velocity: near where the part is now.
        const RigidTransform truth_pose = lab.Label(scenes[6].xyz.data(), scenes[6].num_points()).parts[part].world_from_part;
        EXPECT_LT((pr.predicted.translation - truth_pose.translation).norm(), 25.0);
      }
      last = std::move(r);
    }
  }
}

TEST(Labeler, WrongPriorDoesNotPropagate) {
  // A prior from a permuted labeling (every marker of the scene moved to the place of another
  // part) must not produce a wrong label.
  const ArticulatedBody body = ArticulatedBody::FullBody48(8);
  Labeler lab(body.model(), {});
  std::mt19937_64 rng(12);
  const Scene s = body.Sample(rng, 0.0, 0, 0.3);
  LabelResult prior = lab.Label(s.xyz.data(), s.num_points());
  std::rotate(prior.parts.begin(), prior.parts.begin() + 1, prior.parts.end());
  const LabelResult r = lab.Label(s.xyz.data(), s.num_points(), &prior);
  for (int k = 0; k < s.num_points(); ++k) ASSERT_EQ(r.assignment[k], s.truth[k]);
}

BodyModel SharedAndExtraModel() {
  // thigh {HIP, T1, T2, KNEE}, shank {KNEE, S1, S2, ANK}: KNEE is shared. EXTRA is labeled by
  // its distance bands to T1 and S1.
  BodyModel m;
  m.marker_names = {"HIP", "T1", "T2", "KNEE", "S1", "S2", "ANK", "EXTRA"};
  m.parts.push_back({"thigh", {0, 1, 2, 3}, {{0, 0, 0}, {60, 30, -150}, {-40, 55, -260}, {10, 0, -420}}, 3.0, {}});
  m.parts.push_back({"shank", {3, 4, 5, 6}, {{0, 0, 0}, {55, -20, -130}, {-35, 60, -240}, {5, 10, -400}}, 3.0, {}});
  return m;
}

TEST(Labeler, ATrackRejectedByTheWholeBodyCheckCostsOnlyThatPart) {
  // Thigh and shank share the knee marker. The shank's prior is 5 mm off, towards a ghost 5 mm
  // from the knee: tracked there, the shank takes the ghost for its knee and the thigh (tracked
  // right) the knee itself. The whole-body check cannot keep both; the shank is searched again
  // while the thigh keeps its track.
  BodyModel m = SharedAndExtraModel();
  m.marker_names.pop_back();  // no EXTRA
  const Eigen::Vector3d knee(10, 0, -420);
  std::vector<Eigen::Vector3d> world;
  for (int k = 0; k < 4; ++k) world.push_back(m.parts[0].local_mm[k]);
  for (int k = 1; k < 4; ++k) world.push_back(m.parts[1].local_mm[k] + knee);
  world.push_back(world[3] + Eigen::Vector3d(5, 0, 0));  // the ghost
  const std::vector<double> xyz = Flatten(world);
  const std::vector<int> truth = {0, 1, 2, 3, 4, 5, 6, -1};
  Labeler lab(m, {});
  LabelResult prior = lab.Label(xyz.data(), 8);
  ASSERT_EQ(prior.assignment, truth);
  ASSERT_TRUE(prior.parts[0].trackable && prior.parts[1].trackable);
  prior.parts[1].predicted.translation += Eigen::Vector3d(5, 0, 0);
  const LabelResult r = lab.Label(xyz.data(), 8, &prior);
  EXPECT_EQ(r.assignment, truth);
  EXPECT_TRUE(r.used_prior);
  EXPECT_TRUE(r.parts[0].tracked);
  EXPECT_FALSE(r.parts[1].tracked);
  EXPECT_TRUE(r.parts[1].found);
}

TEST(Labeler, SharedJointMarkerAndExtra) {
  BodyModel m = SharedAndExtraModel();
  std::mt19937_64 rng(13);
  // World: thigh at identity, shank rotated 40 deg about x at the knee.
  const Eigen::Vector3d knee(10, 0, -420);
  RigidTransform shank;
  shank.rotation = Eigen::AngleAxisd(0.7, Eigen::Vector3d::UnitX()).toRotationMatrix();
  shank.translation = knee;
  std::vector<Eigen::Vector3d> world;
  for (int k = 0; k < 4; ++k) world.push_back(m.parts[0].local_mm[k]);
  for (int k = 1; k < 4; ++k) world.push_back(shank * m.parts[1].local_mm[k]);
  world.push_back(Eigen::Vector3d(80, 20, -380));  // EXTRA
  const double d1 = (world[7] - world[1]).norm(), d2 = (world[7] - world[4]).norm();
  m.extras.push_back({7, {{0, 1, d1 - 5, d1 + 5}, {1, 4, d2 - 5, d2 + 5}}});
  m.links.push_back({0, 1, {{2, 4, (world[2] - world[4]).norm() - 10, (world[2] - world[4]).norm() + 10}}, {}});
  Labeler lab(m, {});
  for (int trial = 0; trial < 20; ++trial) {
    const RigidTransform t = TrialMotion(rng, trial, Eigen::Vector3d(100.0, 0, 0));
    std::vector<Eigen::Vector3d> moved;
    for (const auto& w : world) moved.push_back(t * w);
    const Scene s = MakeScene(moved, rng, 0.0, 2, 0.3);
    const LabelResult r = lab.Label(s.xyz.data(), s.num_points());
    for (int k = 0; k < s.num_points(); ++k) ASSERT_EQ(r.assignment[k], s.truth[k]);
  }
  // With the knee missing, both parts estimate it; one estimate is reported.
  std::vector<Eigen::Vector3d> no_knee = world;
  std::vector<double> xyz;
  for (int k = 0; k < 8; ++k)
    if (k != 3) xyz.insert(xyz.end(), {no_knee[k](0), no_knee[k](1), no_knee[k](2)});
  const LabelResult r = lab.Label(xyz.data(), 7);
  ASSERT_EQ(r.estimated_markers, std::vector<int>{3});
  EXPECT_LT((r.estimated_positions[0] - knee).norm(), 1e-6);
  EXPECT_EQ(r.assignment, (std::vector<int>{0, 1, 2, 4, 5, 6, 7}));
}

TEST(Labeler, LinksRejectInconsistentCandidates) {
  // Two congruent instances of a linked part pair: only the combination satisfying the link
  // band is chosen.
  BodyModel m = SharedAndExtraModel();
  m.marker_names.pop_back();
  m.parts[1].markers = {7, 4, 5, 6};  // no shared marker now
  m.marker_names.push_back("SKNEE");
  // shank sits 100 mm below the thigh's KNEE marker.
  RigidTransform shank;
  shank.translation = Eigen::Vector3d(10, 0, -520);
  std::vector<Eigen::Vector3d> world;
  for (int k = 0; k < 4; ++k) world.push_back(m.parts[0].local_mm[k]);
  for (int k = 1; k < 4; ++k) world.push_back(shank * m.parts[1].local_mm[k]);
  world.push_back(shank * m.parts[1].local_mm[0]);
  // A decoy shank far away.
  RigidTransform decoy;
  decoy.translation = Eigen::Vector3d(900, 0, 0);
  for (int k = 0; k < 4; ++k) world.push_back(decoy * m.parts[1].local_mm[k]);
  m.links.push_back({0, 1, {{3, 7, 90.0, 110.0}}, {}});
  Labeler lab(m, {});
  std::mt19937_64 rng(14);
  const Scene s = MakeScene(world, rng, 0.0, 0, 0.2);
  const LabelResult r = lab.Label(s.xyz.data(), s.num_points());
  EXPECT_EQ(r.parts[1].num_candidates, 2);
  for (int k = 0; k < s.num_points(); ++k) {
    const int expect = s.truth[k] < 8 ? s.truth[k] : -1;
    EXPECT_EQ(r.assignment[k], expect);
  }
}

// thigh (asymmetric, 4 markers) and an exactly isosceles 3-marker shank: turning the shank
// round its symmetry axis keeps every distance, so without a joint its two symmetric markers
// are ambiguous (left unlabeled). The knee joint, fixed in both frames, tells them apart.
BodyModel ThighAndIsoscelesShank(bool with_joint) {
  BodyModel m;
  m.marker_names = {"T1", "T2", "T3", "T4", "SA", "SB", "SC"};
  m.parts.push_back(Thigh());
  m.parts.push_back({"shank", {4, 5, 6}, {{0, 0, -100}, {40, 0, -250}, {-40, 0, -250}}, 3.0, {}});
  LinkModel link{0, 1, {}, {}};
  if (with_joint) link.joints.push_back({Eigen::Vector3d(10, 60, -420), Eigen::Vector3d(0, 60, 0), 10.0});
  m.links.push_back(link);
  return m;
}

// The shank's pose in the thigh's frame: turned 0.5 rad about y at the knee (10, 60, -420).
RigidTransform KneeBentShank() {
  RigidTransform shank;
  shank.rotation = Eigen::AngleAxisd(0.5, Eigen::Vector3d::UnitY()).toRotationMatrix();
  shank.translation = Eigen::Vector3d(10, 60, -420) - shank.rotation * Eigen::Vector3d(0, 60, 0);
  return shank;
}

// ThighAndIsoscelesShank(false) with bands of +-8 mm on every thigh-shank pair, the shank at
// `shank` in the thigh's frame.
BodyModel ThighAndIsoscelesShankWithBands(const RigidTransform& shank) {
  BodyModel m = ThighAndIsoscelesShank(false);
  for (int t = 0; t < 4; ++t)
    for (int s = 4; s < 7; ++s) {
      const double d = (m.parts[0].local_mm[t] - shank * m.parts[1].local_mm[s - 4]).norm();
      m.links[0].bands.push_back({t, s, d - 8.0, d + 8.0});
    }
  return m;
}

// The thigh at identity and the shank at `shank`: T1..T4, SA, SB, SC in the thigh's frame.
std::vector<Eigen::Vector3d> ThighShankWorld(const BodyModel& m, const RigidTransform& shank) {
  std::vector<Eigen::Vector3d> world;
  for (int k = 0; k < 4; ++k) world.push_back(m.parts[0].local_mm[k]);
  for (int k = 0; k < 3; ++k) world.push_back(shank * m.parts[1].local_mm[k]);
  return world;
}

// How far the shank with SB and SC swapped puts some T3/T4 band out, mm.
double SwapGap(const std::vector<Eigen::Vector3d>& world) {
  double gap = 0;
  for (int t : {2, 3}) gap = std::max(gap, std::abs((world[t] - world[5]).norm() - (world[t] - world[6]).norm()));
  return gap;
}

TEST(Labeler, JointResolvesANearSymmetricCluster) {
  std::mt19937_64 rng(21);
  // World: thigh at identity, shank rotated 30 deg about y at the knee (10, 60, -420) - (0, 60, 0).
  const RigidTransform shank = KneeBentShank();
  const BodyModel with = ThighAndIsoscelesShank(true), without = ThighAndIsoscelesShank(false);
  std::vector<Eigen::Vector3d> world;
  for (int k = 0; k < 4; ++k) world.push_back(with.parts[0].local_mm[k]);
  for (int k = 0; k < 3; ++k) world.push_back(shank * with.parts[1].local_mm[k]);
  Labeler lab_with(with, {}), lab_without(without, {});
  for (int trial = 0; trial < 20; ++trial) {
    const RigidTransform t = TrialMotion(rng, trial, Eigen::Vector3d(100.0, -50.0, 0));
    std::vector<Eigen::Vector3d> moved;
    for (const auto& w : world) moved.push_back(t * w);
    const Scene s = MakeScene(moved, rng, 0.0, 2, 0.2);
    const LabelResult a = lab_with.Label(s.xyz.data(), s.num_points());
    for (int k = 0; k < s.num_points(); ++k) ASSERT_EQ(a.assignment[k], s.truth[k]) << "trial " << trial;
    const LabelResult b = lab_without.Label(s.xyz.data(), s.num_points());
    for (int k = 0; k < s.num_points(); ++k) {
      if (s.truth[k] == 5 || s.truth[k] == 6) EXPECT_EQ(b.assignment[k], -1) << "trial " << trial;
      else EXPECT_EQ(b.assignment[k], s.truth[k]) << "trial " << trial;
    }
  }
}

// The thigh of ThighAndIsoscelesShank and an asymmetric 4-marker shank whose markers hold their
// places within 2 mm each (the part's tolerance 10 mm), the two jointed at the knee.
BodyModel ThighAndTightShank() {
  BodyModel m;
  m.marker_names = {"T1", "T2", "T3", "T4", "S1", "S2", "S3", "S4"};
  m.parts.push_back(Thigh());
  m.parts.push_back(
      {"shank", {4, 5, 6, 7}, {{0, 0, -100}, {45, 10, -220}, {-35, -5, -260}, {5, 30, -330}}, 10.0, {2.2, 2.2, 2.2, 2.2}});
  LinkModel link{0, 1, {}, {}};
  link.joints.push_back({Eigen::Vector3d(10, 60, -420), Eigen::Vector3d(0, 60, 0), 10.0});
  m.links.push_back(link);
  return m;
}

TEST(Labeler, AWidenedSearchFindsAPartWhoseMarkersDriftedWhereItsNeighbourVouchesForIt) {
  const BodyModel m = ThighAndTightShank();
  const RigidTransform shank = KneeBentShank();
  // The world in the thigh's frame, the shank's S3 and S4 moved `drift` mm down its axis: at 5.5
  // every triangle of the shank has an edge 5.1-5.5 mm off, beyond its 4.4 mm band (6.6 widened);
  // the pose still puts the knee within 10 mm of the thigh's.
  auto world_of = [&](const RigidTransform& sh, double drift) {
    std::vector<Eigen::Vector3d> w;
    for (int k = 0; k < 4; ++k) w.push_back(m.parts[0].local_mm[k]);
    for (int k = 0; k < 4; ++k)
      w.push_back(sh * (m.parts[1].local_mm[k] + (k >= 2 ? Eigen::Vector3d(0, 0, -drift) : Eigen::Vector3d::Zero())));
    return w;
  };
  LabelerOptions tight;
  tight.widen_factor = 1.0;
  Labeler lab(m, {}), lab_tight(m, tight);
  std::mt19937_64 rng(31);
  for (int trial = 0; trial < 20; ++trial) {
    const RigidTransform t = TrialMotion(rng, trial, Eigen::Vector3d(100.0, -50.0, 20.0));
    auto scene_of = [&](const std::vector<Eigen::Vector3d>& w, int first, int last) {
      std::vector<Eigen::Vector3d> moved;
      for (int k = first; k < last; ++k) moved.push_back(t * w[k]);
      return MakeScene(moved, rng, 0.0, 0, 0.1);
    };
    // Both parts: the tight labeler finds no shank, the widened search finds it, the knee vouching.
    const Scene s = scene_of(world_of(shank, 5.5), 0, 8);
    const LabelResult a = lab_tight.Label(s.xyz.data(), s.num_points());
    const LabelResult b = lab.Label(s.xyz.data(), s.num_points());
    EXPECT_FALSE(a.parts[1].found) << "trial " << trial;
    ASSERT_TRUE(b.parts[1].found) << "trial " << trial;
    EXPECT_TRUE(b.parts[1].widened);
    EXPECT_FALSE(b.parts[0].widened);
    for (int k = 0; k < s.num_points(); ++k) {
      EXPECT_EQ(a.assignment[k], s.truth[k] < 4 ? s.truth[k] : -1) << "trial " << trial;
      EXPECT_EQ(b.assignment[k], s.truth[k]) << "trial " << trial;
    }
    // The shank alone: nothing vouches for it, it stays unlabeled.
    const Scene alone = scene_of(world_of(shank, 5.5), 4, 8);
    const LabelResult c = lab.Label(alone.xyz.data(), alone.num_points());
    for (int k = 0; k < alone.num_points(); ++k) EXPECT_EQ(c.assignment[k], -1) << "trial " << trial;
    // The drifted shank 25 mm off the knee: the joint does not hold, the thigh vouches for nothing.
    RigidTransform off = shank;
    off.translation += Eigen::Vector3d(0, 25, 0);
    const Scene apart = scene_of(world_of(off, 5.5), 0, 8);
    const LabelResult d = lab.Label(apart.xyz.data(), apart.num_points());
    EXPECT_FALSE(d.parts[1].found) << "trial " << trial;
    for (int k = 0; k < apart.num_points(); ++k) EXPECT_EQ(d.assignment[k], apart.truth[k] < 4 ? apart.truth[k] : -1);
  }
}

// A chain: the thigh of ThighAndIsoscelesShank (found), a 3-marker shank with one marker in
// view, and the isosceles cluster as a foot jointed to the shank off its symmetry axis.
BodyModel ThighShankIsoscelesFoot() {
  BodyModel m;
  m.marker_names = {"T1", "T2", "T3", "T4", "S1", "S2", "S3", "FA", "FB", "FC"};
  m.parts.push_back(Thigh());
  m.parts.push_back({"shank", {4, 5, 6}, {{0, 0, -100}, {50, 10, -200}, {-30, 20, -300}}, 3.0, {}});
  m.parts.push_back({"foot", {7, 8, 9}, {{0, 0, -100}, {40, 0, -250}, {-40, 0, -250}}, 3.0, {}});
  LinkModel knee{0, 1, {}, {}}, ankle{1, 2, {}, {}};
  knee.joints.push_back({Eigen::Vector3d(10, 60, -420), Eigen::Vector3d(0, 60, 0), 10.0});
  ankle.joints.push_back({Eigen::Vector3d(0, 40, -420), Eigen::Vector3d(0, 60, 0), 10.0});
  m.links.push_back(knee);
  m.links.push_back(ankle);
  return m;
}

TEST(Labeler, AChainOfJointsResolvesALoneClusterBesideOneMarkerOfItsNeighbour) {
  const BodyModel m = ThighShankIsoscelesFoot();
  // The shank turned 0.5 rad about y at the knee, the foot 0.8 rad about x at the ankle.
  const RigidTransform shank = KneeBentShank();
  RigidTransform foot_in_shank;
  foot_in_shank.rotation = Eigen::AngleAxisd(0.8, Eigen::Vector3d::UnitX()).toRotationMatrix();
  foot_in_shank.translation = Eigen::Vector3d(0, 40, -420) - foot_in_shank.rotation * Eigen::Vector3d(0, 60, 0);
  RigidTransform foot;
  foot.rotation = shank.rotation * foot_in_shank.rotation;
  foot.translation = shank * foot_in_shank.translation;
  std::vector<Eigen::Vector3d> world;  // T1..T4, S2 (the shank's one marker in view), FA, FB, FC
  for (int k = 0; k < 4; ++k) world.push_back(m.parts[0].local_mm[k]);
  world.push_back(shank * m.parts[1].local_mm[1]);
  for (int k = 0; k < 3; ++k) world.push_back(foot * m.parts[2].local_mm[k]);
  LabelerOptions off;
  off.chain_evidence = false;
  Labeler lab(m, {}), lab_off(m, off);
  std::mt19937_64 rng(41);
  for (int trial = 0; trial < 20; ++trial) {
    const RigidTransform t = TrialMotion(rng, trial, Eigen::Vector3d(100.0, -50.0, 10.0));
    auto scene_of = [&](bool with_s2) {
      std::vector<Eigen::Vector3d> moved;
      for (size_t k = 0; k < world.size(); ++k)
        if (with_s2 || k != 4) moved.push_back(t * world[k]);
      return MakeScene(moved, rng, 0.0, 0, 0.1);
    };
    // truth indices: 0-3 thigh, then S2 (4) and the foot (5-7) with S2, or the foot (4-6) without.
    const Scene s = scene_of(true);
    const LabelResult a = lab.Label(s.xyz.data(), s.num_points());
    const LabelResult b = lab_off.Label(s.xyz.data(), s.num_points());
    ASSERT_TRUE(a.parts[2].found && a.parts[2].isolated) << "trial " << trial;
    for (int k = 0; k < s.num_points(); ++k) {
      const int id = s.truth[k];
      const int marker = id < 4 ? id : id == 4 ? 5 : id + 2;  // T1..T4, S2, FA, FB, FC
      // The chain labels the foot; S2 alone labels nothing (too few for the shank).
      EXPECT_EQ(a.assignment[k], id == 4 ? -1 : marker) << "trial " << trial << " point of " << m.marker_names[marker];
      // Without it, FB and FC (turned round, the same distances) stay unlabeled.
      EXPECT_EQ(b.assignment[k], id == 4 || id >= 6 ? -1 : marker) << "trial " << trial;
    }
    // No marker of the shank in view: no chain.
    const Scene none = scene_of(false);
    const LabelResult c = lab.Label(none.xyz.data(), none.num_points());
    for (int k = 0; k < none.num_points(); ++k) {
      const int id = none.truth[k];
      const int marker = id < 4 ? id : id + 3;
      EXPECT_EQ(c.assignment[k], id >= 5 ? -1 : marker) << "trial " << trial;
    }
  }
}

TEST(Labeler, APartlySeenNeighbourResolvesALoneCluster) {
  // The isosceles shank alone (SB and SC swapped fit as well) beside two thigh markers, too few
  // for the thigh to be found: where those two points lie against the link bands tells the
  // shank's two labelings apart. No joint; bands of +-8 mm on every thigh-shank pair.
  const RigidTransform shank = KneeBentShank();
  BodyModel m = ThighAndIsoscelesShankWithBands(shank);
  const std::vector<Eigen::Vector3d> world = ThighShankWorld(m, shank);  // T1..T4, SA, SB, SC
  // The swapped shank puts some band 8 mm or more out (else this scene could not tell them apart).
  const double swap_gap = SwapGap(world);
  ASSERT_GT(swap_gap, 16.0);
  // Bands wide enough for both labelings: the evidence is there for either, and breaks no tie.
  BodyModel wide = m;
  for (LinkBand& b : wide.links[0].bands) b.min_mm -= swap_gap + 2.0, b.max_mm += swap_gap + 2.0;
  LabelerOptions off;
  off.partial_neighbours = false;
  LabelerOptions ref;
  ref.method = Method::kReference;
  Labeler lab(m, {}), lab_off(m, off), lab_ref(m, ref), lab_wide(wide, {});
  std::mt19937_64 rng(5);
  for (int trial = 0; trial < 20; ++trial) {
    const RigidTransform t = TrialMotion(rng, trial, Eigen::Vector3d(100.0, -50.0, 30.0));
    // Seen: T3, T4 (the thigh's knee end) and the shank; in odd trials T3 and T4 are 30 mm off
    // where the bands put them.
    const Eigen::Vector3d off_bands = trial % 2 ? Eigen::Vector3d(0, 0, 30) : Eigen::Vector3d::Zero();
    std::vector<Eigen::Vector3d> shifted = world;
    for (int k : {2, 3}) shifted[k] += off_bands;
    const Scene s = SeenScene(shifted, {2, 3, 4, 5, 6}, t, rng);
    const LabelResult a = lab.Label(s.xyz.data(), s.num_points());
    const LabelResult b = lab_off.Label(s.xyz.data(), s.num_points());
    const LabelResult c = lab_ref.Label(s.xyz.data(), s.num_points());
    const LabelResult w = lab_wide.Label(s.xyz.data(), s.num_points());
    // Wide bands: with T3 and T4 where they belong, both labelings have the evidence (a tie left
    // unlabeled); 30 mm off, only the right one may keep it.
    if (trial % 2 == 0) {
      EXPECT_EQ(w.assignment, b.assignment) << "trial " << trial;
    }
    for (int k = 0; k < s.num_points(); ++k) {
      if (w.assignment[k] >= 0) {
        EXPECT_EQ(w.assignment[k], s.truth[k]) << "trial " << trial << " point " << k;
      }
    }
    EXPECT_FALSE(a.parts[0].found) << "trial " << trial;
    ASSERT_TRUE(a.parts[1].found && a.parts[1].isolated) << "trial " << trial;
    EXPECT_EQ(a.parts[1].partly_seen_neighbour, trial % 2 == 0) << "trial " << trial;
    EXPECT_FALSE(b.parts[1].partly_seen_neighbour) << "trial " << trial;
    EXPECT_EQ(c.assignment, a.assignment) << "trial " << trial;
    for (int k = 0; k < s.num_points(); ++k) {
      const int id = s.truth[k];
      EXPECT_EQ(b.assignment[k], id == 4 ? 4 : -1) << "trial " << trial << " point " << k;  // SB, SC ambiguous
      if (trial % 2 == 0) {
        EXPECT_EQ(a.assignment[k], id >= 4 ? id : -1) << "trial " << trial << " point " << k;
      } else {
        EXPECT_EQ(a.assignment[k], b.assignment[k]) << "trial " << trial << " point " << k;
      }
    }
  }
}

TEST(Labeler, TwoPartlySeenNeighboursOutweighOne) {
  // The lone isosceles shank beside two thigh markers, with bands so wide that both of its
  // labelings have them (a tie on its own: SB and SC unlabeled), and beside two markers of a
  // foot below it on SB's side, with bands of +-8 mm that only the right labeling meets. Seen by
  // two neighbours the right labeling outweighs the swapped one, seen by one
  // (kEvidenceTwoNeighbours), whichever of the two the search chose by residuals; without the
  // foot's markers the tie stays.
  const RigidTransform shank = KneeBentShank();
  BodyModel m = ThighAndIsoscelesShankWithBands(shank);
  std::vector<Eigen::Vector3d> world = ThighShankWorld(m, shank);  // T1..T4, SA, SB, SC
  const double swap_gap = SwapGap(world);
  for (LinkBand& b : m.links[0].bands) b.min_mm -= swap_gap + 2.0, b.max_mm += swap_gap + 2.0;
  PartModel foot{"foot", {7, 8, 9}, {}, 3.0, {}};
  for (const Eigen::Vector3d& x : {Eigen::Vector3d(70, 0, -330), Eigen::Vector3d(100, 40, -380),
                                   Eigen::Vector3d(60, -50, -400)})
    foot.local_mm.push_back(shank * x);  // the foot's frame: the thigh's
  m.marker_names.insert(m.marker_names.end(), {"F1", "F2", "F3"});
  m.parts.push_back(foot);
  world.insert(world.end(), foot.local_mm.begin(), foot.local_mm.end());
  LinkModel ankle{1, 2, {}, {}};
  double foot_gap = 0;  // how far the swapped shank puts a shank-foot band out
  for (int sv = 4; sv < 7; ++sv)
    for (int f = 7; f < 10; ++f) {
      const double d = (world[sv] - world[f]).norm();
      ankle.bands.push_back({sv, f, d - 8.0, d + 8.0});
      if (sv > 4 && f < 9) foot_gap = std::max(foot_gap, std::abs(d - (world[sv == 5 ? 6 : 5] - world[f]).norm()));
    }
  m.links.push_back(ankle);
  m.Check();
  ASSERT_GT(foot_gap, 16.0);
  Labeler lab(m, {});
  std::mt19937_64 rng(37);
  int turned = 0;  // trials whose search chose the swapped labeling first
  for (int trial = 0; trial < 20; ++trial) {
    const RigidTransform t = TrialMotion(rng, trial, Eigen::Vector3d(90.0, -40.0, 25.0));
    for (const bool feet : {true, false}) {
      std::vector<int> seen = {2, 3, 4, 5, 6};
      if (feet) seen.insert(seen.end(), {7, 8});
      const Scene s = SeenScene(world, seen, t, rng);
      const LabelResult a = lab.Label(s.xyz.data(), s.num_points());
      const std::string what = "trial " + std::to_string(trial) + (feet ? " with" : " without") + " the foot";
      ASSERT_TRUE(a.parts[1].found && a.parts[1].isolated && !a.parts[0].found && !a.parts[2].found) << what;
      EXPECT_TRUE(a.parts[1].partly_seen_neighbour) << what;
      for (int k = 0; k < s.num_points(); ++k) {
        const int id = s.truth[k];
        const bool shank_marker = id >= 4 && id <= 6;
        EXPECT_EQ(a.assignment[k], feet ? (shank_marker ? id : -1) : (id == 4 ? 4 : -1)) << what << " point " << k;
      }
      if (feet) {
        // The best fit (candidates come best first) put SB on SC's point.
        const std::vector<Labeler::CandidateInfo> best = lab.LastCandidates()[1];
        turned += !best.empty() && best[0].rows[1] >= 0 && s.truth[best[0].rows[1]] == 6;
      }
    }
  }
  EXPECT_GT(turned, 0);  // the switch to the better-supported labeling was exercised
}

TEST(Labeler, PartialEvidenceAtTheJointBreaksADistanceTie) {
  // As above, but with bands so wide that both labelings of the lone shank have two points where
  // the thigh's markers may be (a tie by distances), and the knee joint. The joint placed by the
  // swapped shank is 120 mm off, so T3 and T4 are at their distances from it only for the right
  // labeling: partial_at_joints breaks the tie, and without it SB and SC stay unlabeled.
  const RigidTransform shank = KneeBentShank();
  BodyModel m = ThighAndIsoscelesShankWithBands(shank);
  const std::vector<Eigen::Vector3d> world = ThighShankWorld(m, shank);  // T1..T4, SA, SB, SC
  const double swap_gap = SwapGap(world);
  for (LinkBand& b : m.links[0].bands) b.min_mm -= swap_gap + 2.0, b.max_mm += swap_gap + 2.0;
  const LinkJoint knee_joint = ThighAndIsoscelesShank(true).links[0].joints[0];
  m.links[0].joints.push_back(knee_joint);
  // The swapped shank's joint: the shank turned 180 deg about its symmetry axis (through SA,
  // between SB and SC). T3 or T4 must be further from it than the tolerances allow.
  const Eigen::Vector3d axis = (shank * Eigen::Vector3d(0, 0, -100) - shank * Eigen::Vector3d(0, 0, -250)).normalized();
  const Eigen::Vector3d sa = shank * Eigen::Vector3d(0, 0, -100);
  const Eigen::Vector3d knee = knee_joint.local_a;
  const Eigen::Vector3d swapped_knee = sa + Eigen::AngleAxisd(M_PI, axis) * (knee - sa);
  double joint_gap = 0;
  for (int t : {2, 3}) joint_gap = std::max(joint_gap, std::abs((world[t] - knee).norm() - (world[t] - swapped_knee).norm()));
  ASSERT_GT(joint_gap, 2 * (knee_joint.tolerance_mm + 3.0));
  LabelerOptions on, off;
  on.partial_at_joints = true;
  off.partial_at_joints = false;
  Labeler lab_on(m, on), lab_off(m, off);
  std::mt19937_64 rng(6);
  const std::vector<int> seen = {2, 3, 4, 5, 6};
  for (int trial = 0; trial < 20; ++trial) {
    const RigidTransform t = TrialMotion(rng, trial, Eigen::Vector3d(100.0, -50.0, 30.0));
    const Scene s = SeenScene(world, seen, t, rng);
    const LabelResult a = lab_on.Label(s.xyz.data(), s.num_points());
    const LabelResult b = lab_off.Label(s.xyz.data(), s.num_points());
    ASSERT_TRUE(a.parts[1].found && a.parts[1].isolated) << "trial " << trial;
    EXPECT_TRUE(a.parts[1].partly_seen_neighbour) << "trial " << trial;
    for (int k = 0; k < s.num_points(); ++k) {
      const int id = s.truth[k];
      EXPECT_EQ(a.assignment[k], id >= 4 ? id : -1) << "trial " << trial << " point " << k;
      EXPECT_EQ(b.assignment[k], id == 4 ? 4 : -1) << "trial " << trial << " point " << k;  // the tie
    }
  }
}

TEST(LabelerOptions, SetByName) {
  LabelerOptions o;
  std::string why;
  EXPECT_TRUE(SetLabelerOption(&o, "continuity", 0, &why)) << why;
  EXPECT_FALSE(o.continuity);
  EXPECT_TRUE(SetLabelerOption(&o, "max_nodes", 5000, &why)) << why;
  EXPECT_EQ(o.max_nodes, 5000);
  EXPECT_TRUE(SetLabelerOption(&o, "track_coast_frames", 5, &why)) << why;
  EXPECT_EQ(o.track_coast_frames, 5);
  EXPECT_TRUE(SetLabelerOption(&o, "ambiguity_margin", 0.45, &why)) << why;
  EXPECT_DOUBLE_EQ(o.ambiguity_margin, 0.45);
  EXPECT_FALSE(SetLabelerOption(&o, "continuity", 2, &why));
  EXPECT_NE(why.find("continuity"), std::string::npos) << why;
  EXPECT_FALSE(SetLabelerOption(&o, "min_found", 3.5, &why));
  EXPECT_NE(why.find("whole number"), std::string::npos) << why;
  EXPECT_FALSE(SetLabelerOption(&o, "track_radius_mm", std::nan(""), &why));
  EXPECT_FALSE(SetLabelerOption(&o, "continuty", 1, &why));
  EXPECT_NE(why.find("'continuty'"), std::string::npos) << why;
  EXPECT_NE(why.find(" continuity"), std::string::npos) << why;
  // Every name is a field of its kind: each set to 1.
  LabelerOptions ones;
  for (const std::string& name : LabelerOptionNames()) {
    EXPECT_TRUE(SetLabelerOption(&ones, name, 1, &why)) << name << ": " << why;
  }
  EXPECT_TRUE(ones.min_found == 1 && ones.max_nodes == 1 && ones.track_radius_mm == 1.0 && ones.bidirectional &&
              ones.all_triangles && ones.isolated_max_rms_mm == 1.0 && ones.continuity && ones.widen_factor == 1.0 &&
              ones.isolated_supported_max_rms_mm == 1.0 && ones.continuity_coast_frames == 1);
  EXPECT_FALSE(ones.IsValid(&why));  // min_found 1: the ranges are Check()'s
  EXPECT_EQ(LabelerOptionNames().size(), 31u);
}

TEST(Labeler, ContinuityAcrossPartsKeepsAClusterFromTheCongruentPlate) {
  // Two near-congruent plates: Q (jointed to the anchor A) and P (jointed to B, never seen; its
  // third marker 3 mm further out). Seen with A, Q's points are Q's. Alone, they fit P better
  // and Q within the ambiguity margin: P is chosen and ambiguous, unlabeled. The prior put Q on
  // those points: continuity across parts labels them Q.
  BodyModel m;
  m.marker_names = {"A1", "A2", "A3", "A4", "Q1", "Q2", "Q3", "P1", "P2", "P3", "B1", "B2", "B3"};
  m.parts.push_back(Thigh("A"));
  m.parts.push_back({"Q", {4, 5, 6}, {{0, 0, 0}, {120, 0, 0}, {30, 80, 0}}, 5.0, {}});
  m.parts.push_back({"P", {7, 8, 9}, {{0, 0, 0}, {120, 0, 0}, {30, 83, 0}}, 5.0, {}});
  m.parts.push_back({"B", {10, 11, 12}, {{0, 0, 0}, {90, 20, 0}, {-20, 70, 10}}, 3.0, {}});
  LinkModel aq{0, 1, {}, {}}, bp{3, 2, {}, {}};
  aq.joints.push_back({Eigen::Vector3d(10, 60, -420), Eigen::Vector3d(60, 40, 50), 10.0});
  bp.joints.push_back({Eigen::Vector3d(0, 0, -100), Eigen::Vector3d(60, 40, 50), 10.0});
  m.links.push_back(aq);
  m.links.push_back(bp);
  // Q placed at the knee: Q's joint point on A's.
  RigidTransform q_pose;
  q_pose.rotation = Eigen::AngleAxisd(0.4, Eigen::Vector3d(1, 1, 0).normalized()).toRotationMatrix();
  q_pose.translation = Eigen::Vector3d(10, 60, -420) - q_pose.rotation * Eigen::Vector3d(60, 40, 50);
  std::vector<double> with_a, alone;
  for (int k = 0; k < 4; ++k) with_a.insert(with_a.end(), {m.parts[0].local_mm[k](0), m.parts[0].local_mm[k](1), m.parts[0].local_mm[k](2)});
  for (int k = 0; k < 3; ++k) {
    const Eigen::Vector3d q = q_pose * m.parts[1].local_mm[k];
    with_a.insert(with_a.end(), {q(0), q(1), q(2)});
    const Eigen::Vector3d p = q_pose * m.parts[2].local_mm[k] + Eigen::Vector3d(1, 0, 0);  // P-shaped, 1 mm on
    alone.insert(alone.end(), {p(0), p(1), p(2)});
  }
  LabelerOptions on, off;
  off.continuity_across_parts = false;
  Labeler lab(m, on), lab_off(m, off);
  const LabelResult first = lab.Label(with_a.data(), 7);
  ASSERT_EQ(first.assignment, (std::vector<int>{0, 1, 2, 3, 4, 5, 6}));
  ASSERT_TRUE(first.parts[1].found && !first.parts[1].isolated && first.parts[1].num_ambiguous == 0);
  // Alone, without a prior: P is chosen on Q's points, ambiguous.
  const LabelResult cold = lab.Label(alone.data(), 3);
  ASSERT_TRUE(cold.parts[2].found && cold.parts[2].num_ambiguous > 0) << "the case under test";
  EXPECT_EQ(cold.assignment, (std::vector<int>{-1, -1, -1}));
  // The prior saw Q there (its track lost: continuity, not tracking, is under test).
  LabelResult prior = first;
  for (PartResult& pr : prior.parts) pr.trackable = false;
  const LabelResult b = lab.Label(alone.data(), 3, &prior);
  EXPECT_EQ(b.assignment, (std::vector<int>{4, 5, 6}));
  EXPECT_TRUE(b.parts[1].found && b.parts[1].continued && !b.parts[2].found);
  EXPECT_EQ(lab_off.Label(alone.data(), 3, &prior).assignment, (std::vector<int>{-1, -1, -1}));
  // A prior with Q elsewhere (30 mm off) continues nothing.
  LabelResult moved = prior;
  moved.parts[1].continuity_pose.translation += Eigen::Vector3d(0, 30, 0);
  EXPECT_EQ(lab.Label(alone.data(), 3, &moved).assignment, (std::vector<int>{-1, -1, -1}));
}

TEST(Labeler, ContinuityKeepsALoneClusterLabeledAsThePriorHadIt) {
  // The isosceles shank, alone but for two thigh markers (a partly seen neighbour: labeled, yet
  // a lone triangle, so not tracked), then walks on with no thigh marker in view: in a frame of
  // its own, SB and SC swapped fit as well (left unlabeled). With continuity_anchored = false,
  // the one mapping whose points lie where the prior put SA, SB and SC (within 25 mm) keeps the
  // labels: through a gap of up to continuity_coast_frames (here 3) frames of too few markers,
  // not after a longer one, nor after a jump beyond the gate. Which mapping the frame's own search picked
  // varies with the pose: both cases (the prior agreeing, the prior turning the part round) are
  // met. Anchored (continuity_anchored = true) a lone triangle's label is no origin: nothing is
  // continued.
  const RigidTransform shank0 = KneeBentShank();
  const BodyModel m = ThighAndIsoscelesShankWithBands(shank0);
  LabelerOptions off, lone, anchored;
  off.continuity = false;
  lone.continuity_anchored = false;
  lone.continuity_coast_frames = 3;
  anchored.continuity_anchored = true;
  Labeler lab(m, lone), lab_off(m, off), lab_anchored(m, anchored);
  std::mt19937_64 rng(9);
  int agreed = 0, turned = 0;
  for (int trial = 0; trial < 12; ++trial) {
    RigidTransform world;
    world.rotation = RandomRotation(rng);
    world.translation = Eigen::Vector3d(trial * 100.0, -50.0 * trial, 30.0 * trial);
    RigidTransform truth;  // the shank's pose in the last frame made
    // Frame f: the leg 1 mm and 0.25 degree further on per frame (the shank 3-4 mm), extra_mm
    // more at once; `seen` of the shank's markers, T3 and T4 if `thigh`, and 2 ghosts.
    auto frame = [&](int f, const std::vector<int>& seen, bool thigh, double extra_mm) {
      RigidTransform leg;
      leg.rotation = world.rotation * Eigen::AngleAxisd(f * 0.0044, Eigen::Vector3d::UnitX()).toRotationMatrix();
      leg.translation = world.rotation * Eigen::Vector3d(0, 1.0 * f + extra_mm, 0) + world.translation;
      truth.rotation = leg.rotation * shank0.rotation;
      truth.translation = leg.rotation * shank0.translation + leg.translation;
      std::vector<Eigen::Vector3d> pts;
      std::vector<int> ids;
      if (thigh)
        for (int k : {2, 3}) pts.push_back(leg * m.parts[0].local_mm[k]), ids.push_back(k);
      for (int v : seen) pts.push_back(truth * m.parts[1].local_mm[v]), ids.push_back(4 + v);
      Scene s = MakeScene(pts, rng, 0.0, 2, 0.2);
      for (int& id : s.truth)
        if (id >= 0) id = ids[id];
      return s;
    };
    LabelResult prev, prev_off, prev_anchored;
    auto step = [&](const Scene& s, bool expect_continued, const char* what) {
      const LabelResult a = lab.Label(s.xyz.data(), s.num_points(), &prev);
      const LabelResult b = lab_off.Label(s.xyz.data(), s.num_points(), &prev_off);
      const LabelResult c = lab_anchored.Label(s.xyz.data(), s.num_points(), &prev_anchored);
      prev = a;
      prev_off = b;
      prev_anchored = c;
      EXPECT_EQ(c.assignment, b.assignment) << what << " trial " << trial;
      EXPECT_FALSE(c.parts[1].continued) << what << " trial " << trial;
      const bool thigh = std::count_if(s.truth.begin(), s.truth.end(), [](int id) { return id == 2; }) > 0;
      const bool complete = std::count_if(s.truth.begin(), s.truth.end(), [](int id) { return id >= 4; }) == 3;
      EXPECT_FALSE(a.parts[0].found || a.parts[1].tracked || b.parts[1].tracked) << what << " trial " << trial;
      if (thigh) {
        // Labeled through the partly seen thigh, not from the prior.
        EXPECT_TRUE(a.parts[1].partly_seen_neighbour && !a.parts[1].continued) << what << " trial " << trial;
        EXPECT_EQ(a.assignment, b.assignment) << what << " trial " << trial;
        for (int k = 0; k < s.num_points(); ++k) {
          EXPECT_EQ(a.assignment[k], s.truth[k] >= 4 ? s.truth[k] : -1) << what << " trial " << trial << " point " << k;
        }
        return;
      }
      if (!complete) return;
      EXPECT_EQ(a.parts[1].continued, expect_continued) << what << " trial " << trial;
      EXPECT_FALSE(b.parts[1].continued) << what << " trial " << trial;
      for (int k = 0; k < s.num_points(); ++k) {
        const int id = s.truth[k];
        // Without the prior SB and SC stay unlabeled; with it, labeled right or not at all.
        EXPECT_EQ(b.assignment[k], id == 4 ? 4 : -1) << what << " trial " << trial << " point " << k;
        EXPECT_EQ(a.assignment[k], expect_continued ? (id >= 4 ? id : -1) : b.assignment[k])
            << what << " trial " << trial << " point " << k;
      }
      if (expect_continued && b.parts[1].found) {
        // The pose this frame's own search chose: the right mapping, or the turned-round one.
        const double angle = Eigen::AngleAxisd(b.parts[1].world_from_part.rotation * truth.rotation.transpose()).angle();
        ++(angle < 0.2 ? agreed : turned);
      }
    };
    int f = 0;
    step(frame(f++, {0, 1, 2}, true, 0), false, "beside T3 and T4");
    for (int k = 0; k < 6; ++k) step(frame(f++, {0, 1, 2}, false, 0), true, "alone");
    for (int k = 0; k < 3; ++k) step(frame(f++, {0, 1}, false, 0), false, "two markers");
    step(frame(f++, {0, 1, 2}, false, 0), true, "after a gap of 3 frames");
    for (int k = 0; k < 4; ++k) step(frame(f++, {0, 2}, false, 0), false, "two markers");
    step(frame(f++, {0, 1, 2}, false, 0), false, "after a gap of 4 frames");
    step(frame(f++, {0, 1, 2}, true, 0), false, "beside T3 and T4");
    step(frame(f++, {0, 1, 2}, false, 0), true, "alone");
    step(frame(f++, {0, 1, 2}, false, 60.0), false, "60 mm on at once");
  }
  EXPECT_GT(agreed, 0);
  EXPECT_GT(turned, 0);
}

TEST(Labeler, ContinuityCarriesTheMotionThroughAGap) {
  // The leg walks on at 12 mm a frame: two frames whole (the shank corroborated by the thigh,
  // and moving), four with only two shank markers in view (its track coasts 3 frames and is
  // lost), then the isosceles shank alone, where SB and SC swapped fit as well. The shank is
  // 60 mm on from where it was last labeled: its motion carried on through the gap puts it
  // there, so continuity (remembered for continuity_coast_frames = 6) keeps its labels.
  // Remembered for 3 frames, or without the motion (predict_motion = false), it does not.
  const RigidTransform shank0 = KneeBentShank();
  const BodyModel m = ThighAndIsoscelesShankWithBands(shank0);
  LabelerOptions dflt, short_memory, standing;
  short_memory.continuity_coast_frames = 3;
  standing.predict_motion = false;
  ASSERT_EQ(dflt.continuity_coast_frames, 6);
  ASSERT_GT(dflt.track_coast_frames, 0);
  ASSERT_LT(dflt.track_coast_frames, 4);  // the track is lost before the last frame
  std::mt19937_64 rng(23);
  for (int trial = 0; trial < 12; ++trial) {
    Labeler lab(m, dflt), lab_short(m, short_memory), lab_standing(m, standing);
    RigidTransform world;
    world.rotation = RandomRotation(rng);
    world.translation = Eigen::Vector3d(60.0 * trial, -20.0 * trial, 15.0 * trial);
    const Eigen::Vector3d step = world.rotation * Eigen::Vector3d(12.0, 0, 0);
    LabelResult a, b, c;
    for (int f = 0; f < 7; ++f) {
      RigidTransform leg = world;
      leg.translation += f * step;
      std::vector<Eigen::Vector3d> pts;
      std::vector<int> ids;
      if (f < 2)
        for (int k = 0; k < 4; ++k) pts.push_back(leg * m.parts[0].local_mm[k]), ids.push_back(k);
      for (int v : f < 2 || f == 6 ? std::vector<int>{0, 1, 2} : std::vector<int>{0, 1})
        pts.push_back(leg * (shank0 * m.parts[1].local_mm[v])), ids.push_back(4 + v);
      const bool gap = f >= 2 && f < 6;
      Scene s = MakeScene(pts, rng, 0.0, gap ? 0 : 2, 0.2);  // in the gap no ghost completes a track
      for (int& id : s.truth)
        if (id >= 0) id = ids[id];
      a = lab.Label(s.xyz.data(), s.num_points(), f > 0 ? &a : nullptr);
      b = lab_short.Label(s.xyz.data(), s.num_points(), f > 0 ? &b : nullptr);
      c = lab_standing.Label(s.xyz.data(), s.num_points(), f > 0 ? &c : nullptr);
      if (f == 1) {
        ASSERT_TRUE(a.parts[1].found && !a.parts[1].isolated && a.parts[1].has_motion) << "trial " << trial;
        const Eigen::Vector3d sa = (leg * (shank0 * m.parts[1].local_mm[0])) - step;  // SA in frame 0
        EXPECT_LT((a.parts[1].motion * sa - (sa + step)).norm(), 1.0) << "trial " << trial;
      }
      if (gap) {
        ASSERT_FALSE(a.parts[1].found) << "trial " << trial << " frame " << f;
        EXPECT_EQ(a.parts[1].continuity_age, f - 1) << "trial " << trial << " frame " << f;
      }
      if (f < 6) continue;
      ASSERT_TRUE(a.parts[1].found && a.parts[1].isolated && !a.parts[1].tracked) << "trial " << trial;
      EXPECT_TRUE(a.parts[1].continued) << "trial " << trial;
      EXPECT_FALSE(b.parts[1].continued) << "trial " << trial;
      EXPECT_FALSE(c.parts[1].continued) << "trial " << trial;
      for (int k = 0; k < s.num_points(); ++k) {
        const int id = s.truth[k];
        EXPECT_EQ(a.assignment[k], id >= 4 ? id : -1) << "trial " << trial << " point " << k;
        EXPECT_EQ(b.assignment[k], id == 4 ? 4 : -1) << "trial " << trial << " point " << k;  // SB, SC ambiguous
        EXPECT_EQ(c.assignment[k], id == 4 ? 4 : -1) << "trial " << trial << " point " << k;
      }
    }
  }
}

TEST(Labeler, ContinuityCarriesACorroboratedLabel) {
  // The isosceles shank labeled beside the whole thigh (corroborated by the links), its track
  // not kept (as when the whole-body check drops a tracked candidate), then alone for three
  // frames: anchored (continuity_anchored), as by default, each takes the labels the one before
  // had, so SB and SC stay labeled, right; without continuity they are unlabeled.
  const RigidTransform shank0 = KneeBentShank();
  const BodyModel m = ThighAndIsoscelesShankWithBands(shank0);
  LabelerOptions off, anchored;
  off.continuity = false;
  anchored.continuity_anchored = true;
  Labeler lab(m, anchored), lab_off(m, off);
  std::mt19937_64 rng(17);
  for (int trial = 0; trial < 12; ++trial) {
    RigidTransform world;
    world.rotation = RandomRotation(rng);
    world.translation = Eigen::Vector3d(-80.0 * trial, 40.0 * trial, 10.0 * trial);
    LabelResult prev, prev_off;
    for (int f = 0; f < 4; ++f) {
      RigidTransform leg = world;
      leg.translation += world.rotation * Eigen::Vector3d(2.0 * f, 0, 0);
      std::vector<Eigen::Vector3d> pts;
      std::vector<int> ids;
      if (f == 0)
        for (int k = 0; k < 4; ++k) pts.push_back(leg * m.parts[0].local_mm[k]), ids.push_back(k);
      for (int v = 0; v < 3; ++v) pts.push_back(leg * (shank0 * m.parts[1].local_mm[v])), ids.push_back(4 + v);
      Scene s = MakeScene(pts, rng, 0.0, 2, 0.2);
      for (int& id : s.truth)
        if (id >= 0) id = ids[id];
      const LabelResult a = lab.Label(s.xyz.data(), s.num_points(), f > 0 ? &prev : nullptr);
      const LabelResult b = lab_off.Label(s.xyz.data(), s.num_points(), f > 0 ? &prev_off : nullptr);
      ASSERT_TRUE(a.parts[1].found) << "trial " << trial << " frame " << f;
      EXPECT_FALSE(a.parts[1].tracked) << "trial " << trial << " frame " << f;
      EXPECT_EQ(a.parts[1].continued, f > 0) << "trial " << trial << " frame " << f;
      for (int k = 0; k < s.num_points(); ++k) {
        const int id = s.truth[k];
        EXPECT_EQ(a.assignment[k], f == 0 ? id : (id >= 4 ? id : -1)) << "trial " << trial << " frame " << f;
        if (f > 0) {
          EXPECT_EQ(b.assignment[k], id == 4 ? 4 : -1) << "trial " << trial << " frame " << f;
        }
      }
      prev = a;
      prev_off = b;
      if (f == 0) {
        ASSERT_FALSE(prev.parts[1].isolated);
        prev.parts[1].trackable = prev_off.parts[1].trackable = false;  // the track not kept
      }
    }
  }
}

TEST(Labeler, JointStretchedBeyondItsFitIsScoredNotRejected) {
  // A joint gap of 4 tolerances (40 mm; a spine flexed further than the fit saw) still holds
  // the near-symmetric shank; 8 (80 mm, a cluster of another segment) rejects it.
  const BodyModel m = ThighAndIsoscelesShank(true);
  Labeler lab(m, {});
  for (const double gap : {40.0, 80.0}) {
    RigidTransform shank;
    shank.translation = Eigen::Vector3d(10, 0, -420) + Eigen::Vector3d(gap, 0, 0);
    std::vector<double> xyz;
    for (int k = 0; k < 4; ++k) xyz.insert(xyz.end(), {m.parts[0].local_mm[k](0), m.parts[0].local_mm[k](1), m.parts[0].local_mm[k](2)});
    for (int k = 0; k < 3; ++k) {
      const Eigen::Vector3d w = shank * m.parts[1].local_mm[k];
      xyz.insert(xyz.end(), {w(0), w(1), w(2)});
    }
    const LabelResult r = lab.Label(xyz.data(), 7);
    if (gap < 50) {
      EXPECT_EQ(r.assignment, (std::vector<int>{0, 1, 2, 3, 4, 5, 6}));
    } else {
      EXPECT_EQ(r.assignment[5], -1);  // the shank alone: its symmetric pair is ambiguous
      EXPECT_EQ(r.assignment[6], -1);
    }
  }
}

TEST(Labeler, BidirectionalLabelsAClusterBeforeItsNeighbourAppears) {
  // Frames 0-5: the isosceles shank alone (its symmetric pair is ambiguous); frames 6-11: with
  // its thigh. Forward, the first frames stay partly unlabeled; backward, tracking carries the
  // resolved shank back to frame 0. The merge labels every frame, for any pool size.
  const BodyModel m = ThighAndIsoscelesShank(true);
  const RigidTransform shank = KneeBentShank();
  const int nf = 12, n = 7;
  std::vector<double> xyz(static_cast<size_t>(nf) * n * 3, std::nan(""));
  for (int f = 0; f < nf; ++f) {
    const Eigen::Vector3d drift(2.0 * f, -1.0 * f, 0.5 * f);
    double* row = xyz.data() + static_cast<size_t>(f) * n * 3;
    for (int k = 0; k < 3; ++k) {
      const Eigen::Vector3d w = shank * m.parts[1].local_mm[k] + drift;
      std::copy(w.data(), w.data() + 3, row + 3 * k);
    }
    if (f >= 6)
      for (int k = 0; k < 4; ++k) {
        const Eigen::Vector3d w = m.parts[0].local_mm[k] + drift;
        std::copy(w.data(), w.data() + 3, row + 3 * (3 + k));
      }
  }
  const std::vector<int> shank_only = {4, 5, 6, -1, -1, -1, -1}, both = {4, 5, 6, 0, 1, 2, 3};
  LabelerOptions fwd_opt;
  fwd_opt.use_prior = true;
  LabelerOptions bi = fwd_opt;
  bi.bidirectional = true;
  const auto fwd = Labeler(m, fwd_opt).LabelBatch(xyz.data(), nf, n);
  EXPECT_EQ(fwd[0].assignment, (std::vector<int>{4, -1, -1, -1, -1, -1, -1}));
  EXPECT_EQ(fwd[11].assignment, both);
  for (const int threads : {1, 2}) {
    bi.num_threads = threads;
    const auto out = Labeler(m, bi).LabelBatch(xyz.data(), nf, n);
    for (int f = 0; f < nf; ++f) {
      EXPECT_EQ(out[f].assignment, f < 6 ? shank_only : both) << "frame " << f << ", threads " << threads;
      EXPECT_EQ(out[f].parts[1].num_ambiguous, 0) << "frame " << f;
    }
  }
}

TEST(Labeler, MergeDirectionsKeepsAgreementDropsConflicts) {
  LabelResult f, b;
  // rows:        agree  only-f  only-b  conflict  marker 5 on two rows  neither
  f.assignment = {0,     1,      -1,     3,        5,                    -1, -1};
  b.assignment = {0,     -1,     2,      4,        -1,                   5,  -1};
  f.parts.resize(2);
  b.parts.resize(2);
  f.parts[0].found = true;
  f.parts[0].num_ambiguous = 1;  // forward left part 0 ambiguous, backward resolved it
  b.parts[0].found = true;
  b.parts[0].num_found = 3;
  f.parts[1].found = true;
  f.parts[1].num_found = 4;
  b.parts[1].found = false;
  f.estimated_markers = {6, 2};  // 2 is observed after the merge: no estimate
  f.estimated_positions = {Eigen::Vector3d(1, 2, 3), Eigen::Vector3d(4, 5, 6)};
  b.estimated_markers = {6, 7};
  b.estimated_positions = {Eigen::Vector3d(9, 9, 9), Eigen::Vector3d(7, 8, 9)};
  f.time_us = 3;
  b.time_us = 4;
  const LabelResult r = Labeler::MergeDirections(f, b, 8);
  EXPECT_EQ(r.assignment, (std::vector<int>{0, 1, 2, -1, -1, -1, -1}));
  EXPECT_EQ(r.parts[0].num_found, 3);
  EXPECT_EQ(r.parts[1].num_found, 4);
  EXPECT_EQ(r.estimated_markers, (std::vector<int>{6, 7}));
  EXPECT_EQ(r.estimated_positions[0], Eigen::Vector3d(1, 2, 3));  // forward first
  EXPECT_EQ(r.estimated_positions[1], Eigen::Vector3d(7, 8, 9));
  EXPECT_EQ(r.time_us, 7);
}

TEST(Labeler, LinkedPartBeatsAnIsolatedLookAlike) {
  // shank is linked to the thigh; "decoy" has the shank's exact shape but no links. The
  // shank's points fit both; the part its neighbour confirms must win, even though its link
  // distance sits off the band centre (a penalty-only score would prefer the unconstrained
  // decoy).
  BodyModel m = SharedAndExtraModel();
  m.marker_names = {"HIP", "T1", "T2", "KNEE", "S0", "S1", "S2", "ANK", "D0", "D1", "D2", "D3"};
  m.parts[1].markers = {4, 5, 6, 7};
  PartModel decoy = m.parts[1];
  decoy.name = "decoy";
  decoy.markers = {8, 9, 10, 11};
  m.parts.push_back(decoy);
  RigidTransform shank;
  shank.translation = Eigen::Vector3d(10, 0, -520);
  std::vector<Eigen::Vector3d> world;
  for (int k = 0; k < 4; ++k) world.push_back(m.parts[0].local_mm[k]);
  for (int k = 0; k < 4; ++k) world.push_back(shank * m.parts[1].local_mm[k]);
  const double d = (world[3] - world[4]).norm();  // KNEE - S0
  m.links.push_back({0, 1, {{3, 4, d - 2.0, d + 18.0}}, {}});
  Labeler lab(m, {});
  std::mt19937_64 rng(22);
  for (int trial = 0; trial < 10; ++trial) {
    RigidTransform t;
    t.rotation = RandomRotation(rng);
    std::vector<Eigen::Vector3d> moved;
    for (const auto& w : world) moved.push_back(t * w);
    const Scene s = MakeScene(moved, rng, 0.0, 1, 0.2);
    const LabelResult r = lab.Label(s.xyz.data(), s.num_points());
    EXPECT_FALSE(r.parts[2].found);
    for (int k = 0; k < s.num_points(); ++k) ASSERT_EQ(r.assignment[k], s.truth[k]) << "trial " << trial;
  }
}

TEST(Labeler, PartWithALookAlikeIsFoundWhenItsBestTriangleLostAMarker) {
  // "plate" is a 4-marker cluster; "arm" carries a congruent plate plus a fifth marker. With the
  // plate's best triangle broken by a missing marker, the first triangle finds a complete plate
  // candidate on the arm's points; the search must go on to the plate's other triangles.
  BodyModel m;
  m.marker_names = {"P0", "P1", "P2", "P3", "A0", "A1", "A2", "A3", "A4"};
  const std::vector<Eigen::Vector3d> plate = {{0, 0, 0}, {70, 5, 0}, {20, 50, 3}, {60, 45, 30}};
  m.parts.push_back({"plate", {0, 1, 2, 3}, plate, 2.0, {}});
  std::vector<Eigen::Vector3d> arm = plate;
  arm.push_back({-30, 160, 20});
  m.parts.push_back({"arm", {4, 5, 6, 7, 8}, arm, 2.0, {}});
  Labeler lab(m, {});
  ASSERT_TRUE(lab.compiled().parts[0].has_lookalike);
  const int lost = lab.compiled().parts[0].triangles[0].a;
  std::mt19937_64 rng(23);
  for (int trial = 0; trial < 10; ++trial) {
    RigidTransform arm_pose;
    arm_pose.rotation = RandomRotation(rng);
    arm_pose.translation = Eigen::Vector3d(400, 0, 0);
    std::vector<Eigen::Vector3d> world;
    std::vector<int> truth;
    for (int k = 0; k < 4; ++k)
      if (k != lost) {
        world.push_back(plate[k]);
        truth.push_back(k);
      }
    for (int k = 0; k < 5; ++k) {
      world.push_back(arm_pose * arm[k]);
      truth.push_back(4 + k);
    }
    std::vector<double> xyz;
    for (const auto& w : world) xyz.insert(xyz.end(), {w(0), w(1), w(2)});
    const LabelResult r = lab.Label(xyz.data(), static_cast<int>(world.size()));
    EXPECT_EQ(r.assignment, truth) << "trial " << trial;
    ASSERT_EQ(r.estimated_markers, std::vector<int>{lost});
  }
}

TEST(Labeler, ALegWithoutItsPelvisIsAmbiguousAsAWhole) {
  // Congruent left and right legs (thigh and shank clusters of identical shape, knee joints);
  // only the pelvis' hip joints tell the sides apart. Without the pelvis, the left leg labeled
  // as the right one scores exactly as well: the whole chain must stay unlabeled, not only parts
  // whose single-part rival ties (a rival thigh alone lacks the knee link bonus).
  BodyModel m;
  m.marker_names = {"P0", "P1", "P2", "P3", "LT0", "LT1", "LT2", "LS0", "LS1", "LS2",
                    "RT0", "RT1", "RT2", "RS0", "RS1", "RS2"};
  const std::vector<Eigen::Vector3d> pelvis = {{80, 120, 20}, {90, -110, 10}, {-60, 50, 40}, {-70, -40, 30}};
  const std::vector<Eigen::Vector3d> thigh = {{30, 10, -100}, {-20, 35, -200}, {25, -15, -310}};
  const std::vector<Eigen::Vector3d> shank = {{20, 20, -80}, {-30, 10, -180}, {10, -25, -300}};
  m.parts.push_back({"pelvis", {0, 1, 2, 3}, pelvis, 3.0, {}});
  m.parts.push_back({"lthigh", {4, 5, 6}, thigh, 3.0, {}});
  m.parts.push_back({"lshank", {7, 8, 9}, shank, 3.0, {}});
  m.parts.push_back({"rthigh", {10, 11, 12}, thigh, 3.0, {}});
  m.parts.push_back({"rshank", {13, 14, 15}, shank, 3.0, {}});
  const Eigen::Vector3d hip_l(0, 100, -50), hip_r(0, -100, -50), knee(0, 0, -400);
  m.links.push_back({0, 1, {}, {{hip_l, Eigen::Vector3d::Zero(), 10.0}}});
  m.links.push_back({0, 3, {}, {{hip_r, Eigen::Vector3d::Zero(), 10.0}}});
  m.links.push_back({1, 2, {}, {{knee, Eigen::Vector3d::Zero(), 10.0}}});
  m.links.push_back({3, 4, {}, {{knee, Eigen::Vector3d::Zero(), 10.0}}});
  LabelerOptions ref_opts;
  ref_opts.method = Method::kReference;
  Labeler fast(m, {}), ref(m, ref_opts);
  std::mt19937_64 rng(24);
  RigidTransform lthigh, lshank;
  lthigh.rotation = Eigen::AngleAxisd(0.4, Eigen::Vector3d::UnitY()).toRotationMatrix();
  lthigh.translation = hip_l;
  lshank.rotation = Eigen::AngleAxisd(-0.6, Eigen::Vector3d::UnitY()).toRotationMatrix() * lthigh.rotation;
  lshank.translation = lthigh * knee;
  for (int with_pelvis = 0; with_pelvis < 2; ++with_pelvis) {
    std::vector<Eigen::Vector3d> world;
    std::vector<int> truth;
    if (with_pelvis)
      for (int k = 0; k < 4; ++k) {
        world.push_back(pelvis[k]);
        truth.push_back(k);
      }
    for (int k = 0; k < 3; ++k) {
      world.push_back(lthigh * thigh[k]);
      truth.push_back(4 + k);
    }
    for (int k = 0; k < 3; ++k) {
      world.push_back(lshank * shank[k]);
      truth.push_back(7 + k);
    }
    std::vector<double> xyz;
    for (const auto& w : world) xyz.insert(xyz.end(), {w(0), w(1), w(2)});
    for (Labeler* lab : {&fast, &ref}) {
      const LabelResult r = lab->Label(xyz.data(), static_cast<int>(world.size()));
      for (size_t k = 0; k < world.size(); ++k)
        EXPECT_EQ(r.assignment[k], with_pelvis ? truth[k] : -1)
            << (lab == &fast ? "fast" : "reference") << ", pelvis " << with_pelvis << ", point " << k;
    }
  }
}

// A 4-marker thigh and a 3-marker shank joined by a knee joint (the lone-triangle tests).
BodyModel ThighAndShank(std::vector<Eigen::Vector3d> shank_local = {{20, 20, -80}, {-30, 10, -180}, {10, -25, -300}},
                        double shank_tolerance_mm = 3.0) {
  BodyModel m;
  m.marker_names = {"T0", "T1", "T2", "T3", "S0", "S1", "S2"};
  m.parts.push_back(Thigh());
  m.parts.push_back({"shank", {4, 5, 6}, std::move(shank_local), shank_tolerance_mm, {}});
  m.links.push_back({0, 1, {}, {{Eigen::Vector3d(0, 0, -420), Eigen::Vector3d::Zero(), 10.0}}});
  return m;
}

// The points with the first pushed `mm` further from their centroid (a loose fit, in the plane).
std::vector<Eigen::Vector3d> PushedOut(std::vector<Eigen::Vector3d> pts, double mm) {
  Eigen::Vector3d centroid = Eigen::Vector3d::Zero();
  for (const Eigen::Vector3d& p : pts) centroid += p;
  centroid /= static_cast<double>(pts.size());
  pts[0] += mm * (pts[0] - centroid).normalized();
  return pts;
}

TEST(Labeler, IsolatedSingleTrianglesCanBeLeftUnlabeled) {
  const BodyModel m = ThighAndShank();
  LabelerOptions strict;
  strict.isolated_min_found = 4;
  Labeler lab(m, {}), lab_strict(m, strict);
  RigidTransform shank;
  shank.translation = Eigen::Vector3d(0, 0, -420);
  std::vector<double> both = Flatten(m.parts[0].local_mm), alone;
  for (int k = 0; k < 3; ++k) {
    const Eigen::Vector3d w = shank * m.parts[1].local_mm[k];
    both.insert(both.end(), {w(0), w(1), w(2)});
    alone.insert(alone.end(), {w(0), w(1), w(2)});
  }
  EXPECT_EQ(lab.Label(both.data(), 7).assignment, (std::vector<int>{0, 1, 2, 3, 4, 5, 6}));
  EXPECT_EQ(lab_strict.Label(both.data(), 7).assignment, (std::vector<int>{0, 1, 2, 3, 4, 5, 6}));
  EXPECT_EQ(lab.Label(alone.data(), 3).assignment, (std::vector<int>{4, 5, 6}));
  EXPECT_EQ(lab_strict.Label(alone.data(), 3).assignment, (std::vector<int>{-1, -1, -1}));
  LabelerOptions bad;
  bad.isolated_min_found = 2;
  EXPECT_THROW(bad.Check(), std::invalid_argument);
  // A lone triangle does not seed the temporal prior; a part with a found neighbour does.
  const LabelResult lone = lab.Label(alone.data(), 3);
  ASSERT_TRUE(lone.parts[1].found && lone.parts[1].isolated);
  EXPECT_FALSE(lab.Label(alone.data(), 3, &lone).parts[1].tracked);
  const LabelResult full = lab.Label(both.data(), 7);
  ASSERT_FALSE(full.parts[1].isolated);
  const LabelResult next = lab.Label(both.data(), 7, &full);
  EXPECT_TRUE(next.parts[1].tracked);
  EXPECT_TRUE(lab.Label(alone.data(), 3, &next).parts[1].tracked);  // tracked, then alone: kept
}

TEST(Labeler, LooseLoneTrianglesStayUnlabeled) {
  // The shank alone (no neighbour found, three markers) with one marker pushed 2.5 mm out along
  // the triangle: still inside the search's tolerance, but a loose fit for a lone triangle.
  const BodyModel m = ThighAndShank();
  LabelerOptions off;
  off.isolated_max_rms = 1.0;
  Labeler lab(m, {}), lab_off(m, off);
  RigidTransform shank;
  shank.translation = Eigen::Vector3d(0, 0, -420);
  std::vector<Eigen::Vector3d> w;
  for (const Eigen::Vector3d& x : m.parts[1].local_mm) w.push_back(shank * x);
  const std::vector<double> exact = Flatten(w), loose = Flatten(PushedOut(w, 2.5));
  const LabelResult found = lab_off.Label(loose.data(), 3);
  ASSERT_TRUE(found.parts[1].found && found.parts[1].isolated);
  ASSERT_GT(found.parts[1].rms_mm, 0.3 * 3.0);  // the case under test: loose, yet found
  EXPECT_EQ(found.assignment, (std::vector<int>{4, 5, 6}));
  EXPECT_EQ(lab.Label(loose.data(), 3).assignment, (std::vector<int>{-1, -1, -1}));
  EXPECT_EQ(lab.Label(exact.data(), 3).assignment, (std::vector<int>{4, 5, 6}));
  // Tracked from a frame where the shank had its thigh, the same loose triangle is corroborated.
  std::vector<double> both = Flatten(m.parts[0].local_mm);
  both.insert(both.end(), exact.begin(), exact.end());
  const LabelResult full = lab.Label(both.data(), 7);
  ASSERT_FALSE(full.parts[1].isolated);
  const LabelResult tracked = lab.Label(loose.data(), 3, &full);
  EXPECT_TRUE(tracked.parts[1].tracked);
  EXPECT_EQ(tracked.assignment, (std::vector<int>{4, 5, 6}));
  LabelerOptions bad;
  bad.isolated_max_rms = 0.0;
  EXPECT_THROW(bad.Check(), std::invalid_argument);
  bad = LabelerOptions{};
  bad.isolated_max_rms_mm = -1.0;
  EXPECT_THROW(bad.Check(), std::invalid_argument);
  LabelerOptions lone_bidirectional;
  lone_bidirectional.bidirectional = true;  // without use_prior
  EXPECT_THROW(lone_bidirectional.Check(), std::invalid_argument);
}

TEST(Labeler, LoneTrianglesOfLooseClustersMustFitWithinMillimetres) {
  // A thigh cluster with a 20 mm tolerance (skin motion), alone: 4 mm rms is a fifth of its
  // tolerance, but more than a right triangle shows; the absolute cap leaves it unlabeled.
  // Edges 100, 277 and 333 mm: no two within twice the tolerance, so no rival labeling.
  const BodyModel m = ThighAndShank({{0, 0, -60}, {100, 0, -60}, {-120, 250, -60}}, 20.0);
  const std::vector<double> xyz = Flatten(PushedOut(m.parts[1].local_mm, 8.0));
  LabelerOptions wide;
  wide.isolated_max_rms_mm = 10.0;
  Labeler lab(m, {}), lab_wide(m, wide);
  const LabelResult r = lab_wide.Label(xyz.data(), 3);
  ASSERT_TRUE(r.parts[1].found && r.parts[1].isolated);
  ASSERT_GT(r.parts[1].rms_mm, 3.0);  // the case under test
  ASSERT_LT(r.parts[1].rms_mm, 0.3 * 20.0);
  EXPECT_EQ(r.assignment, (std::vector<int>{4, 5, 6}));
  EXPECT_EQ(lab.Label(xyz.data(), 3).assignment, (std::vector<int>{-1, -1, -1}));
}

TEST(Labeler, ALoneTriangleBesideAPartlySeenNeighbourMayFitLooser) {
  // The loose cluster above (tolerance 20 mm, 3-6 mm rms), now with two thigh markers in view
  // (T2, T3: too few for the thigh) where the bands and the knee joint placed by the shank's
  // pose put them: a partly seen neighbour, and the cap is isolated_supported_max_rms_mm (6 mm)
  // instead of 3. Without T2 and T3, with them 30 mm off, or with that cap at 3 mm, the
  // triangle stays unlabeled.
  BodyModel m = ThighAndShank({{0, 0, -60}, {100, 0, -60}, {-120, 250, -60}}, 20.0);
  RigidTransform shank;
  shank.translation = Eigen::Vector3d(0, 0, -420);  // the knee joint at the shank's origin
  for (int t : {2, 3})
    for (int v = 0; v < 3; ++v) {
      const double d = (m.parts[0].local_mm[t] - shank * m.parts[1].local_mm[v]).norm();
      m.links[0].bands.push_back({t, 4 + v, d - 12.0, d + 12.0});
    }
  LabelerOptions strict;
  strict.isolated_supported_max_rms_mm = 3.0;
  Labeler lab(m, {}), lab_strict(m, strict);
  std::mt19937_64 rng(31);
  for (int trial = 0; trial < 10; ++trial) {
    const RigidTransform t = TrialMotion(rng, trial, Eigen::Vector3d(-70.0, 40.0, 20.0));
    std::vector<Eigen::Vector3d> shank_pts;
    for (const Eigen::Vector3d& x : m.parts[1].local_mm) shank_pts.push_back(t * (shank * x));
    shank_pts = PushedOut(shank_pts, 8.0);
    // thigh: T2 and T3 where they are (0), 30 mm off (1), or out of view (2).
    for (int thigh = 0; thigh < 3; ++thigh) {
      std::vector<Eigen::Vector3d> pts = shank_pts;
      std::vector<int> ids = {4, 5, 6};
      const Eigen::Vector3d off = thigh == 1 ? Eigen::Vector3d(0, 30, 0) : Eigen::Vector3d::Zero();
      if (thigh < 2)
        for (int k : {2, 3}) pts.push_back(t * (m.parts[0].local_mm[k] + off)), ids.push_back(k);
      Scene s = MakeScene(pts, rng, 0.0, 2, 0.2);
      for (int& id : s.truth)
        if (id >= 0) id = ids[id];
      const LabelResult a = lab.Label(s.xyz.data(), s.num_points());
      const LabelResult b = lab_strict.Label(s.xyz.data(), s.num_points());
      const std::string what = "trial " + std::to_string(trial) + " thigh " + std::to_string(thigh);
      ASSERT_TRUE(a.parts[1].found && a.parts[1].isolated && !a.parts[0].found) << what;
      ASSERT_GT(a.parts[1].rms_mm, 3.0) << what;  // the case under test: beyond the plain cap
      ASSERT_LT(a.parts[1].rms_mm, std::min(6.0, 0.3 * 20.0)) << what;
      EXPECT_EQ(a.parts[1].partly_seen_neighbour, thigh == 0) << what;
      for (int k = 0; k < s.num_points(); ++k) {
        const int id = s.truth[k];
        EXPECT_EQ(a.assignment[k], thigh == 0 && id >= 4 ? id : -1) << what << " point " << k;
        EXPECT_EQ(b.assignment[k], -1) << what << " point " << k;
      }
    }
  }
  LabelerOptions bad;
  bad.isolated_supported_max_rms_mm = 0.0;
  EXPECT_THROW(bad.Check(), std::invalid_argument);
  bad = LabelerOptions{};
  bad.continuity_coast_frames = -1;
  EXPECT_THROW(bad.Check(), std::invalid_argument);
}

TEST(Labeler, AmbiguousPartEstimatesNothing) {
  // Observed: an isosceles triangle of a 4-marker part (the fourth marker, which would tell the
  // two orientations apart, is missing). The apex is labeled; the symmetric pair is not, and the
  // missing marker is not estimated (its position depends on the orientation).
  BodyModel m;
  m.marker_names = {"A", "B", "C", "D"};
  m.parts.push_back({"p", {0, 1, 2, 3}, {{0, 0, 0}, {60, 0, 100}, {-60, 0, 100}, {30, 50, 40}}, 2.0, {}});
  Labeler lab(m, {});
  const std::vector<double> xyz = {0, 0, 0, 60, 0, 100, -60, 0, 100};
  const LabelResult r = lab.Label(xyz.data(), 3);
  EXPECT_EQ(r.assignment, (std::vector<int>{0, -1, -1}));
  EXPECT_TRUE(r.estimated_markers.empty());
  EXPECT_EQ(r.parts[0].num_ambiguous, 2);
}

TEST(LabelerOptions, CheckNamesField) {
  LabelerOptions o;
  o.min_found = 2;
  try {
    o.Check();
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("min_found"), std::string::npos);
  }
}

}  // namespace
}  // namespace ptm::label
