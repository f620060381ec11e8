#include "ptm/label/body_search.h"

#include <algorithm>
#include <random>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "ptm/label/thread_pool.h"

namespace ptm::label {
namespace {

// num_parts three-marker parts without links, each with its own shape except parts 0 and 1
// (interchangeable, so the exhaustive search's key order applies to them too).
BodyModel UnlinkedParts(int num_parts) {
  BodyModel model;
  for (int p = 0; p < num_parts; ++p) {
    PartModel part;
    part.name = "part" + std::to_string(p);
    const double s = p == 1 ? 0.0 : 10.0 * p;
    part.local_mm = {{0, 0, 0}, {100 + s, 0, 0}, {30, 70 + 2 * s, 0}};
    for (int v = 0; v < 3; ++v) {
      part.markers.push_back(model.num_markers());
      model.marker_names.push_back(part.name + "_" + std::to_string(v));
    }
    model.parts.push_back(part);
  }
  model.Check();
  return model;
}

// Candidates whose scores tie, or nearly tie within the search's 1e-9, everywhere: what makes the
// order of the combinations matter. A third of them share a point with a candidate of an earlier
// part (those two exclude each other), so the best combination is not simply the first full one.
std::vector<CandidateSet> TiedCandidates(int num_parts, int per_part, std::mt19937_64& rng) {
  std::vector<CandidateSet> sets(num_parts);
  std::uniform_int_distribution<int> coarse(0, 3), fine(0, 3), third(0, 2);
  std::vector<int> firsts;  // the first point of every candidate so far
  int point = 0;
  for (int p = 0; p < num_parts; ++p) {
    sets[p].Reset(3);
    const size_t earlier = firsts.size();
    for (int c = 0; c < per_part; ++c) {
      Candidate cand;
      cand.num_found = 3;
      cand.rms_mm = 1.0;
      cand.score = 3 * kSupportWeight - 0.25 * (coarse(rng) == 0) + 0.4e-9 * fine(rng);
      int first = point;
      if (earlier > 0 && third(rng) == 0) first = firsts[std::uniform_int_distribution<size_t>(0, earlier - 1)(rng)];
      firsts.push_back(first);
      const int mapping[3] = {first, point + 1, point + 2};
      point += 3;
      const Eigen::Vector3d pos[3] = {Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero()};
      sets[p].Add(cand, mapping, pos, 64);
    }
  }
  return sets;
}

int NumPoints(const std::vector<CandidateSet>& sets) {
  int n = 0;
  for (const CandidateSet& set : sets)
    for (int c = 0; c < set.size(); ++c)
      for (int v = 0; v < set.num_markers(); ++v) n = std::max(n, set.mapping(c)[v] + 1);
  return n;
}

// A pool stand-in that runs the chunks on this thread, last first, on alternating workers: a
// reduction that depended on the order or the worker would show.
struct Backwards {
  std::vector<BodyWorkspace> ws{2};
  int tasks = 0;
  ParallelRun Run() {
    ParallelRun run;
    run.ws = &ws;
    run.run = [this](int n, const std::function<void(int, int)>& fn) {
      tasks += n;
      for (int t = n - 1; t >= 0; --t) fn(t, t % 2);
    };
    return run;
  }
};

TEST(SolveBodyExhaustive, ChunksGiveTheSerialChoiceExactly) {
  const int np = 7, per_part = 3;  // 4^7 = 16384 combinations
  const CompiledBody body = CompileBody(UnlinkedParts(np), 4);
  std::mt19937_64 rng(5);
  for (int trial = 0; trial < 400; ++trial) {
    const std::vector<CandidateSet> sets = TiedCandidates(np, per_part, rng);
    const int n = NumPoints(sets);
    // Every combination, and the first 10000 of them (the limit cuts through a chunk).
    for (const int64_t limit : {int64_t{1} << 30, int64_t{10000}}) {
      BodyWorkspace ws;
      const BodyChoice serial = SolveBodyExhaustive(body, sets, n, limit, &ws);
      Backwards pool;
      const ParallelRun run = pool.Run();
      const BodyChoice chunked = SolveBodyExhaustive(body, sets, n, limit, &ws, &run);
      ASSERT_GT(pool.tasks, 1);
      EXPECT_EQ(chunked.chosen, serial.chosen) << "trial " << trial << ", limit " << limit;
      EXPECT_EQ(chunked.score, serial.score);
      EXPECT_EQ(chunked.nodes, serial.nodes);
      EXPECT_EQ(chunked.complete, serial.complete);
      EXPECT_EQ(serial.nodes, limit == 10000 ? 10001 : 16384);
      EXPECT_EQ(serial.complete, limit != 10000);
    }
  }
}

TEST(SolveBodyExhaustive, FewCombinationsStayOnTheCallingThread) {
  const CompiledBody body = CompileBody(UnlinkedParts(4), 4);  // 4^4 = 256 combinations
  std::mt19937_64 rng(6);
  const std::vector<CandidateSet> sets = TiedCandidates(4, 3, rng);
  BodyWorkspace ws;
  Backwards pool;
  const ParallelRun run = pool.Run();
  const BodyChoice a = SolveBodyExhaustive(body, sets, NumPoints(sets), 1 << 30, &ws, &run);
  EXPECT_EQ(pool.tasks, 0);
  EXPECT_EQ(a.nodes, 256);
  EXPECT_EQ(a.chosen, SolveBodyExhaustive(body, sets, NumPoints(sets), 1 << 30, &ws).chosen);
}

TEST(FindAmbiguitiesExhaustive, ChunksMarkWhatTheSerialSearchMarks) {
  const int np = 7;
  const CompiledBody body = CompileBody(UnlinkedParts(np), 4);
  std::mt19937_64 rng(7);
  int marked = 0;
  for (int trial = 0; trial < 20; ++trial) {
    const std::vector<CandidateSet> sets = TiedCandidates(np, 3, rng);
    const int n = NumPoints(sets);
    BodyWorkspace ws;
    const BodyChoice choice = SolveBodyExhaustive(body, sets, n, 1 << 30, &ws);
    for (const double margin : {1e-10, 0.3}) {
      std::vector<std::vector<char>> serial, chunked;
      FindAmbiguitiesExhaustive(body, sets, n, choice, margin, 1 << 30, &ws, &serial);
      Backwards pool;
      const ParallelRun run = pool.Run();
      FindAmbiguitiesExhaustive(body, sets, n, choice, margin, 1 << 30, &ws, &chunked, nullptr, &run);
      ASSERT_GT(pool.tasks, 1);
      EXPECT_EQ(chunked, serial) << "trial " << trial << ", margin " << margin;
      for (const auto& part : serial) marked += static_cast<int>(std::count(part.begin(), part.end(), 1));
    }
  }
  EXPECT_GT(marked, 0);  // near ties everywhere: some vertices are ambiguous
}

TEST(SolveBodyExhaustive, OnAThreadPool) {
  const int np = 7;
  const CompiledBody body = CompileBody(UnlinkedParts(np), 4);
  std::mt19937_64 rng(8);
  ThreadPool pool(2, 100.0);
  std::vector<BodyWorkspace> workers(pool.num_threads());
  ParallelRun run;
  run.ws = &workers;
  run.run = [&pool](int n, const std::function<void(int, int)>& fn) { pool.ParallelFor(n, fn); };
  for (int trial = 0; trial < 10; ++trial) {
    const std::vector<CandidateSet> sets = TiedCandidates(np, 3, rng);
    const int n = NumPoints(sets);
    BodyWorkspace ws;
    const BodyChoice serial = SolveBodyExhaustive(body, sets, n, 1 << 30, &ws);
    const BodyChoice pooled = SolveBodyExhaustive(body, sets, n, 1 << 30, &ws, &run);
    EXPECT_EQ(pooled.chosen, serial.chosen);
    EXPECT_EQ(pooled.score, serial.score);
  }
}

TEST(AnotherPartFitsBetter, OnTwoOfTheSamePointsWithASmallerResidual) {
  const CompiledBody body = CompileBody(UnlinkedParts(3), 4);
  // Part 0's candidate on points 0, 1, 2 at 4.8 mm; part 1's on points (a, b, c) at `rms`.
  auto sets_with = [](std::vector<int> other, double rms) {
    std::vector<CandidateSet> sets(3);
    const Eigen::Vector3d pos[3] = {Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero()};
    auto add = [&](int p, const int* mapping, double r) {
      Candidate cand;
      cand.num_found = 3;
      for (int v = 0; v < 3; ++v) cand.num_found -= mapping[v] < 0;
      cand.rms_mm = r;
      cand.score = cand.num_found * kSupportWeight - r / 20.0;
      sets[p].Add(cand, mapping, pos, 64);
    };
    for (CandidateSet& set : sets) set.Reset(3);
    const int own[3] = {0, 1, 2};
    add(0, own, 4.8);
    add(1, other.data(), rms);
    return sets;
  };
  EXPECT_TRUE(AnotherPartFitsBetter(body, sets_with({2, 1, 0}, 0.9), 0, 0));   // the same points
  EXPECT_TRUE(AnotherPartFitsBetter(body, sets_with({1, 7, 2}, 0.9), 0, 0));   // two of them
  EXPECT_TRUE(AnotherPartFitsBetter(body, sets_with({1, -1, 2}, 0.9), 0, 0));  // two, one unseen
  EXPECT_FALSE(AnotherPartFitsBetter(body, sets_with({1, 7, 8}, 0.9), 0, 0));  // one only
  EXPECT_FALSE(AnotherPartFitsBetter(body, sets_with({2, 1, 0}, 4.8), 0, 0));  // no better
  EXPECT_FALSE(AnotherPartFitsBetter(body, sets_with({2, 1, 0}, 6.0), 0, 0));  // worse
  // Its own other candidates do not count: another labeling of the same part is a rival, not this.
  std::vector<CandidateSet> own = sets_with({5, 6, 7}, 0.9);
  const int turned[3] = {0, 2, 1};
  const Eigen::Vector3d pos[3] = {Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero()};
  Candidate cand;
  cand.num_found = 3;
  cand.rms_mm = 0.5;
  cand.score = 3 * kSupportWeight - 0.5 / 20.0;
  own[0].Add(cand, turned, pos, 64);
  ASSERT_EQ(own[0].size(), 2);
  for (int c = 0; c < own[0].size(); ++c) {
    if (own[0][c].rms_mm > 1.0) {
      EXPECT_FALSE(AnotherPartFitsBetter(body, own, 0, c));
    }
  }
}

}  // namespace
}  // namespace ptm::label
