// Ambiguity of the chosen whole-body solution: the points some other solution within the margin
// labels differently stay unlabeled.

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

bool FindAmbiguities(const CompiledBody& body, const std::vector<CandidateSet>& sets, int num_points,
                     const BodyChoice& choice, double margin, int64_t max_nodes, BodyWorkspace* ws,
                     std::vector<std::vector<char>>* ambiguous, PartialEvidence* evidence, int64_t* nodes) {
  const int np = static_cast<int>(body.parts.size());
  ambiguous->resize(np);
  for (int p = 0; p < np; ++p) (*ambiguous)[p].assign(body.parts[p].num_markers, 0);
  if (nodes) *nodes = 0;
  if (margin < 0 || ws->order.empty()) return true;
  // With one candidate per part and no point claimed by two parts, the only other solutions drop
  // parts, which costs at least one part's support (far beyond any margin): nothing is
  // ambiguous (the common tracked frame).
  bool single = margin < 0.5 * kSupportWeight;
  for (int p : ws->order) single = single && sets[p].size() <= 1;
  if (single) {
    ResetWorkspace(body, num_points, ws);
    for (int p : ws->order) {
      const int* map = sets[p].mapping(0);
      for (int v = 0; v < body.parts[p].num_markers && single; ++v)
        if (map[v] >= 0) single = ws->point_count[map[v]]++ == 0;
    }
    if (single) return true;
  }
  if (choice.near_margin >= margin && !choice.near_overflow && choice.complete) {
    // The solutions SolveBody met within the margin (a solution the bound pruned there scores
    // below best - near_margin, so none is missing).
    for (const auto& [score, chosen] : choice.near) {
      if (score <= choice.score - margin + kEps) continue;
      ResetWorkspace(body, num_points, ws);
      for (int q = 0; q < np; ++q)
        if (chosen[q] >= 0) Apply(body, sets, q, chosen[q], +1, ws);
      MarkDifferent(body, sets, choice, *ws, ambiguous, evidence, num_points);
    }
    return true;
  }
  // One more branch and bound over the same order, visiting every solution within the margin.
  const double open = InitForward(body, sets, num_points, ws);
  ResetWorkspace(body, num_points, ws);
  Dfs dfs{body, sets, ws, max_nodes, HasSymmetry(body), {}, 0, false};
  dfs.collect = true;
  dfs.threshold = choice.score - margin;
  dfs.ambiguous = ambiguous;
  dfs.choice = &choice;
  dfs.evidence = evidence;
  dfs.num_points = num_points;
  dfs.forward = true;
  dfs.Prepare();
  dfs.Run(0, 0.0, open);
  if (nodes) *nodes = std::min(dfs.nodes, max_nodes);
  return !dfs.aborted;
}

void MarkUndecided(const CompiledBody& body, const std::vector<CandidateSet>& sets, const BodyChoice& choice,
                   std::vector<std::vector<char>>* ambiguous) {
  const int np = static_cast<int>(body.parts.size());
  ambiguous->resize(np);
  for (int p = 0; p < np; ++p) {
    (*ambiguous)[p].resize(body.parts[p].num_markers, 0);
    const int c = choice.chosen[p];
    if (c < 0) continue;
    const int* map = sets[p].mapping(c);
    for (int v = 0; v < body.parts[p].num_markers; ++v) {
      const int pt = map[v];
      if (pt < 0 || (*ambiguous)[p][v]) continue;
      bool decided = true;
      for (int q = 0; q < np && decided; ++q)
        for (int c2 = 0; c2 < sets[q].size() && decided; ++c2) {
          if (q == p && c2 == c) continue;
          const int* map2 = sets[q].mapping(c2);
          const int w = static_cast<int>(std::find(map2, map2 + body.parts[q].num_markers, pt) - map2);
          if (w < body.parts[q].num_markers)
            decided = body.part_markers[q][w] == body.part_markers[p][v];
          else
            decided = q != p;  // another candidate of the part leaves the point out
        }
      if (!decided) (*ambiguous)[p][v] = 1;
    }
  }
}

}  // namespace ptm::label
