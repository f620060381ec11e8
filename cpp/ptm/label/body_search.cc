// The whole-body search (the labeling element model, Kurihara et al. 2002 sec. 3.3): the branch
// and bound over every part's candidates, with forward checking on crowded frames.

#include "ptm/label/body_search.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>

#include "ptm/label/body_search_internal.h"

namespace ptm::label {

using namespace detail;  // NOLINT: the search internals

BodyChoice SolveBody(const CompiledBody& body, const std::vector<CandidateSet>& sets, int num_points,
                     int64_t max_nodes, BodyWorkspace* ws, double near_margin) {
  const int np = static_cast<int>(body.parts.size());
  ResetWorkspace(body, num_points, ws);
  ws->order.clear();
  for (int p = 0; p < np; ++p)
    if (sets[p].size() > 0) ws->order.push_back(p);
  // Search order: after the parts with the fewest candidates, the part with the most neighbours
  // already placed (its links then prune its candidates as soon as it is reached), ties by
  // fewest candidates. Loose parts (more than kLooseCandidates: KneeltoProne01's hands and feet
  // have 20-60 per frame) come last, fewest first: placed early because a neighbour is, their
  // wide bands prune little and they multiply the nodes of every part after them. On
  // KneeltoProne01 per frame this took the search from 370 nodes (median) and 35,522 (max) to
  // 110 and 4,877, with the same labels.
  std::stable_sort(ws->order.begin(), ws->order.end(), [&](int a, int b) { return sets[a].size() < sets[b].size(); });
  {
    const int num = static_cast<int>(ws->order.size());
    std::vector<int>& placed_links = ws->depth_of;  // scratch: per part, its neighbours placed so far
    placed_links.assign(np, 0);
    // Parts with a single candidate (tracked ones, mostly) stay first: they branch only on
    // being absent, in any order.
    int first = 0;
    while (first < num && sets[ws->order[first]].size() <= 1) {
      for (int q : body.neighbours[ws->order[first]]) ++placed_links[q];
      ++first;
    }
    for (int d = first; d < num; ++d) {
      int best = d;
      long best_cost = std::numeric_limits<long>::max();
      for (int i = d; i < num; ++i) {  // order[d..] is in size order: the first wins ties
        const int size = sets[ws->order[i]].size();
        const long cost = size > kLooseCandidates ? 1000000L + size : -placed_links[ws->order[i]];
        if (cost < best_cost) best = i, best_cost = cost;
      }
      std::rotate(ws->order.begin() + d, ws->order.begin() + best, ws->order.begin() + best + 1);
      for (int q : body.neighbours[ws->order[d]]) ++placed_links[q];
    }
  }
  const int num = static_cast<int>(ws->order.size());
  // Upper bound of what depths d.. can add: their best candidates, plus the bonus of every link
  // whose later endpoint (in search order) lies there.
  ws->depth_of.assign(np, -1);
  for (int d = 0; d < num; ++d) ws->depth_of[ws->order[d]] = d;
  ws->links_at.assign(num, 0);
  for (int d = 0; d < num; ++d)
    for (int q : body.neighbours[ws->order[d]])
      if (ws->depth_of[q] >= 0 && ws->depth_of[q] < d) ++ws->links_at[d];
  ws->suffix_bound.assign(num + 1, 0.0);
  for (int d = num - 1; d >= 0; --d)
    ws->suffix_bound[d] =
        ws->suffix_bound[d + 1] + std::max(0.0, sets[ws->order[d]][0].score + kLinkBonus * ws->links_at[d]);
  ws->key.assign(np, kUndecided);
  // A search that needs more than kPlainNodes starts again with forward checking, which costs
  // more per node and spares most of them on a crowded frame (KneeltoProne01's streams: median
  // 1,292 nodes -> 285, maximum 26,756 -> 10,737, the same labels).
  std::vector<std::pair<double, std::vector<int>>> near;
  const std::vector<char> has_symmetry = HasSymmetry(body);
  auto search = [&](bool forward, int64_t budget) {
    near.clear();
    ResetWorkspace(body, num_points, ws);
    ws->key.assign(np, kUndecided);
    Dfs dfs{body, sets, ws, budget, has_symmetry, {}, 0, false};
    dfs.forward = forward;
    const double open = forward ? InitForward(body, sets, num_points, ws) : ws->suffix_bound[0];
    dfs.best.chosen.assign(np, -1);
    dfs.best.score = -1.0;  // the empty choice (score 0) always beats this
    if (near_margin >= 0) {
      dfs.near_margin = near_margin;
      dfs.near = &near;
    }
    dfs.Prepare();
    dfs.Run(0, 0.0, open);
    dfs.nodes = std::min(dfs.nodes, budget);
    return dfs;
  };
  Dfs dfs = search(false, std::min(max_nodes, kPlainNodes));
  if (dfs.aborted && max_nodes > kPlainNodes) {
    const int64_t spent = dfs.nodes;
    Dfs again = search(true, max_nodes - spent);
    again.nodes += spent;
    dfs.best = std::move(again.best);
    dfs.nodes = again.nodes;
    dfs.aborted = again.aborted;
    dfs.near_overflow = again.near_overflow;
  }
  dfs.best.nodes = dfs.nodes;
  dfs.best.complete = !dfs.aborted;
  if (near_margin >= 0) {
    dfs.best.near_margin = near_margin;
    dfs.best.near_overflow = dfs.near_overflow;
    for (auto& leaf : near)
      if (leaf.first > dfs.best.score - near_margin + kEps && leaf.second != dfs.best.chosen)
        dfs.best.near.push_back(std::move(leaf));
  }
  return dfs.best;
}

}  // namespace ptm::label
