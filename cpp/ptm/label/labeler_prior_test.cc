// The temporal prior: tracking, predicted motion, coasting, and recovery from a wrong prior.
#include "ptm/label/labeler.h"

#include <algorithm>
#include <random>
#include <vector>

#include <Eigen/Geometry>
#include <gtest/gtest.h>

#include "ptm/label/labeler_test_util.h"
#include "ptm/label/scenes.h"

namespace ptm::label {
namespace {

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

}  // namespace
}  // namespace ptm::label
