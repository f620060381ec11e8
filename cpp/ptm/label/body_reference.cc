// The reference (the paper's) whole-body search: every combination of candidates, in parallel
// chunks, and its ambiguity check.

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <numeric>
#include <vector>

#include "ptm/label/body_search.h"
#include "ptm/label/body_search_internal.h"

namespace ptm::label {

using namespace detail;  // NOLINT: the search internals

namespace {

// Every combination (part -> candidate or absent), checked from scratch: visit(combo, score) for
// each consistent one. Returns the number of combinations tried; *complete = false if the budget
// ran out.
// The number of combinations (every part absent or one of its candidates), at most cap.
int64_t NumCombinations(const std::vector<CandidateSet>& sets, int64_t cap) {
  int64_t total = 1;
  for (const CandidateSet& set : sets) {
    const int64_t radix = set.size() + 1;
    if (total > cap / radix) return cap;
    total *= radix;
  }
  return std::min(total, cap);
}

// Visits combinations first..last-1 of the odometer order (part 0 the fastest digit: -1 (absent),
// then 0 .. size-1) that use every point at most once and satisfy every link: visit(combo, score).
template <typename Visit>
void EnumerateRange(const CompiledBody& body, const std::vector<CandidateSet>& sets, int num_points, int64_t first,
                    int64_t last, BodyWorkspace* ws, Visit visit) {
  const int np = static_cast<int>(body.parts.size());
  std::vector<int> combo(np, -1);
  int64_t rest = first;
  for (int p = 0; p < np; ++p) {
    const int64_t radix = sets[p].size() + 1;
    combo[p] = static_cast<int>(rest % radix) - 1;
    rest /= radix;
  }
  for (int64_t k = first; k < last; ++k) {
    ResetWorkspace(body, num_points, ws);
    bool ok = true;
    double score = 0;
    for (int p = 0; p < np && ok; ++p) {
      if (combo[p] < 0) continue;
      double gain = 0.0;
      if (!Compatible(body, sets, p, combo[p], *ws, &gain)) {
        ok = false;
        break;
      }
      Apply(body, sets, p, combo[p], +1, ws);
      score += sets[p][combo[p]].score + gain;
    }
    if (ok) visit(combo, score);
    for (int p = 0; p < np; ++p) {
      if (++combo[p] < sets[p].size()) break;
      combo[p] = -1;
    }
  }
}

// The combinations to visit, at most max_combinations; *total: all of them, at most
// max_combinations + 1 (more than the limit: the enumeration is incomplete).
int64_t CombinationsToVisit(const std::vector<CandidateSet>& sets, int64_t max_combinations, int64_t* total) {
  const int64_t cap = max_combinations < std::numeric_limits<int64_t>::max() ? max_combinations + 1 : max_combinations;
  *total = NumCombinations(sets, cap);
  return std::min(*total, max_combinations);
}

// Every combination, in odometer order, up to max_combinations; returns the number visited, or
// max_combinations + 1 (and *complete = false) when there are more.
template <typename Visit>
int64_t EnumerateCombinations(const CompiledBody& body, const std::vector<CandidateSet>& sets, int num_points,
                              int64_t max_combinations, BodyWorkspace* ws, bool* complete, Visit visit) {
  int64_t total = 0;
  const int64_t n = CombinationsToVisit(sets, max_combinations, &total);
  *complete = total <= max_combinations;
  EnumerateRange(body, sets, num_points, 0, n, ws, visit);
  return total;
}

// Chunks of at least this many combinations go to the pool (fewer are not worth a hand-off).
constexpr int64_t kParallelCombinations = 2048;

// The chunks of [0, n) for `parallel`: several per worker, so that an uneven one evens out.
int NumChunks(int64_t n, const ParallelRun& parallel) {
  const int64_t workers = static_cast<int64_t>(parallel.ws->size());
  return static_cast<int>(std::max<int64_t>(1, std::min(8 * workers, n / kParallelCombinations)));
}

// Whether two parts have the same candidates in this frame (by their keys).
bool SameKeys(const CandidateSet& a, const CandidateSet& b) {
  if (a.size() != b.size()) return false;
  for (int c = 0; c < a.size(); ++c)
    if (Key(a, c) != Key(b, c)) return false;
  return true;
}

// Interchangeable parts (symmetry_class) with the same candidates take them in increasing key
// order, as in SolveBody: their permutations are one labeling.
bool KeysOrdered(const CompiledBody& body, const std::vector<CandidateSet>& sets, const std::vector<int>& combo) {
  const int np = static_cast<int>(body.parts.size());
  for (int p = 0; p < np; ++p) {
    const int q = body.symmetry_class[p];
    if (q < 0) continue;
    const int kp = combo[p] >= 0 ? Key(sets[p], combo[p]) : kAbsent;
    for (int r = q; r < p; ++r) {
      if (r != q && body.symmetry_class[r] != q) continue;
      if (!SameKeys(sets[r], sets[p])) continue;
      if ((combo[r] >= 0 ? Key(sets[r], combo[r]) : kAbsent) > kp) return false;
    }
  }
  return true;
}

}  // namespace

BodyChoice SolveBodyExhaustive(const CompiledBody& body, const std::vector<CandidateSet>& sets, int num_points,
                               int64_t max_combinations, BodyWorkspace* ws, const ParallelRun* parallel) {
  const int np = static_cast<int>(body.parts.size());
  BodyChoice best;
  best.chosen.assign(np, -1);
  best.score = 0.0;
  auto take = [&](const std::vector<int>& combo, double score) {
    if (score > best.score + kEps && KeysOrdered(body, sets, combo)) {
      best.score = score;
      best.chosen = combo;
    }
  };
  int64_t total = 0;
  const int64_t n = CombinationsToVisit(sets, max_combinations, &total);
  if (parallel == nullptr || parallel->ws == nullptr || parallel->ws->size() < 2 || n < 2 * kParallelCombinations) {
    best.nodes = EnumerateCombinations(body, sets, num_points, max_combinations, ws, &best.complete, take);
    return best;
  }
  // A combination no better than an earlier one of its chunk is never taken: the best so far is
  // then at least that one's score - kEps, so it does not beat it by kEps. The others (the
  // chunk's running records) are replayed in order through the serial rule.
  const int chunks = NumChunks(n, *parallel);
  std::vector<std::vector<std::pair<double, std::vector<int>>>> records(chunks);
  parallel->run(chunks, [&](int t, int worker) {
    double record = -std::numeric_limits<double>::infinity();
    auto& out = records[t];
    EnumerateRange(body, sets, num_points, n * t / chunks, n * (t + 1) / chunks, &(*parallel->ws)[worker],
                   [&](const std::vector<int>& combo, double score) {
                     if (score > record && KeysOrdered(body, sets, combo)) {
                       record = score;
                       out.emplace_back(score, combo);
                     }
                   });
  });
  for (const auto& chunk : records)
    for (const auto& [score, combo] : chunk) take(combo, score);
  best.complete = total <= max_combinations;
  best.nodes = total;
  return best;
}

void FindAmbiguitiesExhaustive(const CompiledBody& body, const std::vector<CandidateSet>& sets, int num_points,
                               const BodyChoice& choice, double margin, int64_t max_combinations, BodyWorkspace* ws,
                               std::vector<std::vector<char>>* ambiguous, PartialEvidence* evidence,
                               const ParallelRun* parallel) {
  const int np = static_cast<int>(body.parts.size());
  ambiguous->resize(np);
  for (int p = 0; p < np; ++p) (*ambiguous)[p].assign(body.parts[p].num_markers, 0);
  if (margin < 0) return;
  // Every combination within the margin (the workspace holds it when visited), as FindAmbiguities.
  const double threshold = choice.score - margin;
  int64_t total = 0;
  const int64_t n = CombinationsToVisit(sets, max_combinations, &total);
  if (parallel == nullptr || parallel->ws == nullptr || parallel->ws->size() < 2 || n < 2 * kParallelCombinations) {
    bool complete = true;
    EnumerateCombinations(body, sets, num_points, max_combinations, ws, &complete,
                          [&](const std::vector<int>& combo, double score) {
                            if (score > threshold + kEps && KeysOrdered(body, sets, combo))
                              MarkDifferent(body, sets, choice, *ws, ambiguous, evidence, num_points);
                          });
    return;
  }
  // The marks of all combinations, whoever visits them: per worker, then or-ed.
  const int workers = static_cast<int>(parallel->ws->size());
  std::vector<std::vector<std::vector<char>>> marks(workers, *ambiguous);
  const int chunks = NumChunks(n, *parallel);
  parallel->run(chunks, [&](int t, int worker) {
    BodyWorkspace* wws = &(*parallel->ws)[worker];
    EnumerateRange(body, sets, num_points, n * t / chunks, n * (t + 1) / chunks, wws,
                   [&](const std::vector<int>& combo, double score) {
                     if (score > threshold + kEps && KeysOrdered(body, sets, combo))
                       MarkDifferent(body, sets, choice, *wws, &marks[worker], evidence, num_points);
                   });
  });
  for (const auto& mark : marks)
    for (int p = 0; p < np; ++p)
      for (size_t v = 0; v < mark[p].size(); ++v) (*ambiguous)[p][v] |= mark[p][v];
}

}  // namespace ptm::label
