// Threads: labels identical for any pool size; the pool only for frames heavy enough.
#include "ptm/label/labeler.h"

#include <chrono>
#include <cmath>
#include <random>
#include <thread>
#include <vector>

#include <Eigen/Geometry>
#include <gtest/gtest.h>

#include "ptm/label/labeler_test_util.h"
#include "ptm/label/scenes.h"

namespace ptm::label {
namespace {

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

}  // namespace
}  // namespace ptm::label
