// Internals of the whole-body search shared by body_search.cc, body_ambiguity.cc and
// body_evidence.cc: the compatibility checks, forward checking and the branch and bound (Dfs).
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <numeric>
#include <vector>

#include "ptm/label/body_search.h"

namespace ptm::label::detail {


// Bonus of a satisfied link between two chosen parts: a fifth of an observed marker
// (kSupportWeight), far above the residual terms.
inline constexpr double kLinkBonus = 200.0;
// Weight of the link-band term in the score, per band (a candidate's own residual term is
// rms / tol, at most about 1): enough to break ties between congruent or mirror candidates.
inline constexpr double kLinkWeight = 0.25;
// Weight of a joint's gap (0 when both parts put the joint on the same point, 1 at the joint's
// tolerance): the strongest tie-breaker, since it sees the whole pose of both parts.
inline constexpr double kJointWeight = 1.0;
// A joint gap is rejected beyond max(2 tol, tol + this), mm. A cluster turned round or one of
// another segment puts the joint hundreds of mm off; a back plate over a spine flexed further
// than the fit saw (KneeltoProne01's kneel to prone) stretches its joint to the pelvis by 20-25
// mm beyond the tolerance, and 20 here had rejected the pelvis in those frames.
inline constexpr double kJointSlackMm = 40.0;

// Whether the band l of part p's candidate (vertex positions pos) to part l.other_part's candidate
// c2 holds within its slack (compile_body.h: kBandSlackMm): the posture is one the fit saw, or
// near it. *d: the distance.
inline bool BandCorroborates(const CompiledBody::LinkRef& l, const Eigen::Vector3d* pos, const Eigen::Vector3d* other_pos,
                      double* d) {
  *d = (pos[l.local] - other_pos[l.other_local]).norm();
  return *d >= l.corroborate_min_mm && *d <= l.corroborate_max_mm;
}

// Whether candidate c of part p fits the parts already chosen in ws->chosen; *link_gain is the
// links' contribution to the score (a bonus per chosen neighbour, minus the soft terms).
inline bool Compatible(const CompiledBody& body, const std::vector<CandidateSet>& sets, int p, int c, const BodyWorkspace& ws,
                double* link_gain = nullptr) {
  double penalty = 0.0;
  const int* map = sets[p].mapping(c);
  const Eigen::Vector3d* pos = sets[p].position(c);
  const std::vector<int>& markers = body.part_markers[p];
  const int m = body.parts[p].num_markers;
  for (int v = 0; v < m; ++v) {
    const int pt = map[v];
    if (pt >= 0 && ws.point_count[pt] > 0 && ws.point_marker[pt] != markers[v]) return false;
  }
  for (const CompiledBody::SharedRef& s : body.shared[p]) {
    const int cq = ws.chosen[s.other_part];
    if (cq < 0) continue;
    const int pq = sets[s.other_part].mapping(cq)[s.other_local];
    if (map[s.local] >= 0 && pq >= 0) {
      if (map[s.local] != pq) return false;
    } else {
      const double lim = body.parts[p].tolerance + body.parts[s.other_part].tolerance;
      if ((pos[s.local] - sets[s.other_part].position(cq)[s.other_local]).squaredNorm() > lim * lim) return false;
    }
  }
  // Neighbours (by other part) a band of which is beyond its slack: compatible, if a pinning
  // joint allows the distance, but not corroborating (a posture the fit did not see).
  int uncorroborated[16];
  int num_uncorroborated = 0;
  for (const CompiledBody::LinkRef& l : body.links[p]) {
    const int cq = ws.chosen[l.other_part];
    if (cq < 0) continue;
    double d;
    if (!BandCorroborates(l, pos, sets[l.other_part].position(cq), &d)) {
      if (d < l.reject_min_mm || d > l.reject_max_mm) return false;
      if (num_uncorroborated < 16) uncorroborated[num_uncorroborated++] = l.other_part;
    }
    // Soft term: distance from the band centre, 0 at the centre, 1 at the edge.
    const double half = 0.5 * (l.max_mm - l.min_mm) + 1e-6;
    penalty += kLinkWeight * std::abs(d - 0.5 * (l.min_mm + l.max_mm)) / half;
  }
  if (!body.joints[p].empty()) {
    const RigidTransform& pose = sets[p][c].world_from_part;
    for (const CompiledBody::JointRef& j : body.joints[p]) {
      const int cq = ws.chosen[j.other_part];
      if (cq < 0) continue;
      const double gap = (pose * j.local - sets[j.other_part][cq].world_from_part * j.other_local).norm();
      // The joint's tolerance is what the fit saw; postures beyond the fit's range (a spine
      // flexed further) stretch it, and are only scored down. The hard limit still rejects a
      // cluster turned round (gaps of hundreds of millimetres).
      if (gap > std::max(2.0 * j.tolerance_mm, j.tolerance_mm + kJointSlackMm)) return false;
      penalty += kJointWeight * gap / j.tolerance_mm;
    }
  }
  if (link_gain) {
    int linked = 0;
    for (int q : body.neighbours[p])
      linked += ws.chosen[q] >= 0 && std::find(uncorroborated, uncorroborated + num_uncorroborated, q) ==
                                         uncorroborated + num_uncorroborated;
    *link_gain = kLinkBonus * linked - penalty;
  }
  return true;
}

inline void Apply(const CompiledBody& body, const std::vector<CandidateSet>& sets, int p, int c, int delta, BodyWorkspace* ws) {
  const int* map = sets[p].mapping(c);
  const std::vector<int>& markers = body.part_markers[p];
  for (int v = 0; v < body.parts[p].num_markers; ++v) {
    const int pt = map[v];
    if (pt < 0) continue;
    ws->point_count[pt] += delta;
    ws->point_marker[pt] = markers[v];
  }
  ws->chosen[p] = delta > 0 ? c : -1;
}

inline void ResetWorkspace(const CompiledBody& body, int num_points, BodyWorkspace* ws) {
  ws->point_count.assign(num_points, 0);
  ws->point_marker.assign(num_points, -1);
  ws->chosen.assign(body.parts.size(), -1);
}

// The pairwise part of Compatible(): whether candidate c2 of part q fits candidate c of part p
// through their shared markers, link bands and joints (points are checked by the caller).
inline bool PairCompatible(const CompiledBody& body, const std::vector<CandidateSet>& sets, int q, int c2, int p, int c) {
  const int* map = sets[q].mapping(c2);
  const Eigen::Vector3d* pos = sets[q].position(c2);
  for (const CompiledBody::SharedRef& s : body.shared[q]) {
    if (s.other_part != p) continue;
    const int pp = sets[p].mapping(c)[s.other_local];
    if (map[s.local] >= 0 && pp >= 0) {
      if (map[s.local] != pp) return false;
    } else {
      const double lim = body.parts[q].tolerance + body.parts[p].tolerance;
      if ((pos[s.local] - sets[p].position(c)[s.other_local]).squaredNorm() > lim * lim) return false;
    }
  }
  for (const CompiledBody::LinkRef& l : body.links[q]) {
    if (l.other_part != p) continue;
    const double d = (pos[l.local] - sets[p].position(c)[l.other_local]).norm();
    if (d < l.reject_min_mm || d > l.reject_max_mm) return false;
  }
  for (const CompiledBody::JointRef& j : body.joints[q]) {
    if (j.other_part != p) continue;
    const double gap = (sets[q][c2].world_from_part * j.local - sets[p][c].world_from_part * j.other_local).norm();
    if (gap > std::max(2.0 * j.tolerance_mm, j.tolerance_mm + kJointSlackMm)) return false;
  }
  return true;
}

// SolveBody's first try, without forward checking, at most this many nodes.
inline constexpr int64_t kPlainNodes = 100;
// Up to this many candidates in a frame, the pairwise checks are cached (a total^2 byte table).
inline constexpr int kMaxCachedCandidates = 256;

// Forward checking for the branch and bound: every candidate of an undecided part that cannot
// fit the parts decided so far is dead, and the bound of what the undecided parts can add counts
// only their best live candidate. Call after ws->order, depth_of and links_at are set; returns
// the bound of all parts (the sum of ws->term).
inline double InitForward(const CompiledBody& body, const std::vector<CandidateSet>& sets, int num_points,
                   BodyWorkspace* ws) {
  const int np = static_cast<int>(body.parts.size());
  ws->cand_offset.assign(np + 1, 0);
  for (int p = 0; p < np; ++p) ws->cand_offset[p + 1] = ws->cand_offset[p] + sets[p].size();
  ws->alive.assign(ws->cand_offset[np], 1);
  ws->best_live.assign(np, -1);
  ws->term.assign(np, 0.0);
  ws->trail.clear();
  double open = 0.0;
  for (int p = 0; p < np; ++p) {
    const int d = ws->depth_of[p];
    if (d < 0 || sets[p].size() == 0) continue;
    ws->best_live[p] = 0;
    ws->term[p] = std::max(0.0, sets[p][0].score + kLinkBonus * ws->links_at[d]);
    open += ws->term[p];
  }
  // Candidates by point: (part, candidate, marker) triples, grouped per point.
  ws->point_cands_offset.assign(num_points + 1, 0);
  for (int p = 0; p < np; ++p)
    for (int c = 0; c < sets[p].size(); ++c)
      for (int v = 0; v < body.parts[p].num_markers; ++v) {
        const int pt = sets[p].mapping(c)[v];
        if (pt >= 0 && pt < num_points) ++ws->point_cands_offset[pt + 1];
      }
  for (int k = 0; k < num_points; ++k) ws->point_cands_offset[k + 1] += ws->point_cands_offset[k];
  ws->point_cands.assign(3 * static_cast<size_t>(ws->point_cands_offset[num_points]), 0);
  std::vector<int>& fill = ws->chosen;  // scratch, reset below
  fill.assign(ws->point_cands_offset.begin(), ws->point_cands_offset.end() - 1);
  for (int p = 0; p < np; ++p)
    for (int c = 0; c < sets[p].size(); ++c)
      for (int v = 0; v < body.parts[p].num_markers; ++v) {
        const int pt = sets[p].mapping(c)[v];
        if (pt < 0 || pt >= num_points) continue;
        int* e = &ws->point_cands[3 * static_cast<size_t>(fill[pt]++)];
        e[0] = p, e[1] = c, e[2] = body.part_markers[p][v];
      }
  ws->chosen.assign(np, -1);
  const int total = ws->cand_offset[np];
  bool constrained = false;
  for (int p = 0; p < np; ++p) constrained = constrained || !body.constrained[p].empty();
  if (constrained && total <= kMaxCachedCandidates)
    ws->pair_fit.assign(static_cast<size_t>(total) * total, 0);
  else
    ws->pair_fit.clear();
  return open;
}

// Kills (forward checking) the candidates of parts after `depth` in the search order that
// candidate c of part p, just decided, rules out; returns the change of their bound.
inline double KillRuledOut(const CompiledBody& body, const std::vector<CandidateSet>& sets, int p, int c, int depth,
                    BodyWorkspace* ws) {
  double delta = 0.0;
  auto kill = [&](int q, int c2) {
    char& a = ws->alive[ws->cand_offset[q] + c2];
    if (!a) return;
    a = 0;
    ws->trail.push_back({q, c2, ws->best_live[q], ws->term[q]});
    if (ws->best_live[q] != c2) return;
    int next = c2 + 1;
    while (next < sets[q].size() && !ws->alive[ws->cand_offset[q] + next]) ++next;
    ws->best_live[q] = next < sets[q].size() ? next : -1;
    const double term =
        next < sets[q].size() ? std::max(0.0, sets[q][next].score + kLinkBonus * ws->links_at[ws->depth_of[q]]) : 0.0;
    delta += term - ws->term[q];
    ws->term[q] = term;
  };
  const int* map = sets[p].mapping(c);
  const int num_points = static_cast<int>(ws->point_cands_offset.size()) - 1;
  for (int v = 0; v < body.parts[p].num_markers; ++v) {
    const int pt = map[v];
    if (pt < 0 || pt >= num_points) continue;
    const int marker = body.part_markers[p][v];
    for (int i = ws->point_cands_offset[pt]; i < ws->point_cands_offset[pt + 1]; ++i) {
      const int* e = &ws->point_cands[3 * static_cast<size_t>(i)];
      if (e[0] != p && ws->depth_of[e[0]] > depth && e[2] != marker) kill(e[0], e[1]);
    }
  }
  const int total = ws->cand_offset.back();
  const bool cached = !ws->pair_fit.empty();
  for (int q : body.constrained[p]) {
    if (ws->depth_of[q] <= depth) continue;
    for (int c2 = 0; c2 < sets[q].size(); ++c2) {
      if (!ws->alive[ws->cand_offset[q] + c2]) continue;
      bool fits;
      if (cached) {  // the pair's answer, computed once per frame: 1 fits, 2 does not
        char& f = ws->pair_fit[static_cast<size_t>(ws->cand_offset[q] + c2) * total + ws->cand_offset[p] + c];
        if (f == 0) f = PairCompatible(body, sets, q, c2, p, c) ? 1 : 2;
        fits = f == 1;
      } else {
        fits = PairCompatible(body, sets, q, c2, p, c);
      }
      if (!fits) kill(q, c2);
    }
  }
  return delta;
}

inline void UndoKills(size_t mark, BodyWorkspace* ws) {
  while (ws->trail.size() > mark) {
    const BodyWorkspace::Kill& k = ws->trail.back();
    ws->alive[ws->cand_offset[k.part] + k.cand] = 1;
    ws->best_live[k.part] = k.old_best;
    ws->term[k.part] = k.old_term;
    ws->trail.pop_back();
  }
}

inline constexpr double kEps = 1e-9;
inline constexpr int kLooseCandidates = 16;
inline constexpr int kUndecided = std::numeric_limits<int>::min();
inline constexpr int kAbsent = std::numeric_limits<int>::max();

inline int Key(const CandidateSet& set, int c) {
  int key = kAbsent;
  for (int v = 0; v < set.num_markers(); ++v)
    if (set.mapping(c)[v] >= 0) key = std::min(key, set.mapping(c)[v]);
  return key;
}

// The kinds of evidence candidate c of part p has: a partly seen neighbour (PartlySeenNeighbour,
// kEvidencePartlySeen), two of them (kEvidenceTwoNeighbours), a neighbour seen through the joint
// chain (ChainedNeighbour, with evidence.chain; kEvidenceChained).
inline char EvidenceOf(const CompiledBody& body, const std::vector<CandidateSet>& sets, int p, int c,
                const PartialEvidence& evidence, int num_points, const std::vector<int>& point_count,
                const std::vector<int>& chosen) {
  char kinds = 0;
  const int seen =
      PartlySeenNeighbour(body, sets, p, c, evidence.pts, num_points, point_count, chosen, evidence.at_joints);
  if (seen > 0) kinds |= kEvidencePartlySeen;
  if (seen > 1) kinds |= kEvidenceTwoNeighbours;
  if (evidence.chain && evidence.pts != nullptr &&
      ChainedNeighbour(body, sets, p, c, chosen, kPinningJointMm, evidence.pts, num_points, &point_count))
    kinds |= kEvidenceChained;
  return kinds;
}

// Whether the solution applied to ws gives point pt only to parts that are isolated there and
// lack some kind of evidence in `need` (or to no part): a rival the evidence outweighs.
// kinds[r] caches, per part r of that solution, its evidence there if isolated, or -1 when not
// isolated (-2: not known yet).
inline bool WeakRival(const CompiledBody& body, const std::vector<CandidateSet>& sets, int pt, const BodyWorkspace& ws,
               const PartialEvidence& evidence, int num_points, char need, std::vector<signed char>* kinds) {
  if (ws.point_count[pt] == 0) return true;
  const int np = static_cast<int>(body.parts.size());
  for (int r = 0; r < np; ++r) {
    const int cr = ws.chosen[r];
    if (cr < 0) continue;
    const int* map = sets[r].mapping(cr);
    if (std::find(map, map + body.parts[r].num_markers, pt) == map + body.parts[r].num_markers) continue;
    signed char& k = (*kinds)[r];
    if (k == -2)
      k = IsIsolated(body, sets, r, ws.chosen) ? EvidenceOf(body, sets, r, cr, evidence, num_points, ws.point_count, ws.chosen)
                                         : -1;
    if (k < 0 || (k & need) == need) return false;
  }
  return true;
}

// Marks the vertices of the chosen solution whose point another solution, applied to ws
// (point_count / point_marker / chosen), labels differently (unless the partial evidence
// outweighs that solution there).
inline void MarkDifferent(const CompiledBody& body, const std::vector<CandidateSet>& sets, const BodyChoice& choice,
                   const BodyWorkspace& ws, std::vector<std::vector<char>>* ambiguous,
                   const PartialEvidence* evidence = nullptr, int num_points = 0) {
  const int np = static_cast<int>(body.parts.size());
  // The solution is compared with the chosen one as it is, or with two identical subjects
  // exchanged (CompiledBody::subject_swaps), whichever differs at fewer vertices.
  const std::vector<int>* swap = nullptr;
  if (!body.subject_swaps.empty() && ws.subjects_interchangeable) {
    auto differences = [&](const std::vector<int>* s) {
      int n = 0;
      for (int p = 0; p < np; ++p) {
        if (choice.chosen[p] < 0) continue;
        const int* map = sets[p].mapping(choice.chosen[p]);
        for (int v = 0; v < body.parts[p].num_markers; ++v) {
          if (map[v] < 0) continue;
          const int label = ws.point_count[map[v]] > 0 ? ws.point_marker[map[v]] : -1;
          n += (label < 0 ? -1 : s ? (*s)[label] : label) != body.part_markers[p][v];
        }
      }
      return n;
    };
    int fewest = differences(nullptr);
    for (const std::vector<int>& s : body.subject_swaps) {
      const int n = fewest > 0 ? differences(&s) : fewest;
      if (n < fewest) {
        fewest = n;
        swap = &s;
      }
    }
  }
  std::vector<signed char> weak;
  for (int p = 0; p < np; ++p) {
    const int c = choice.chosen[p];
    if (c < 0) continue;
    const int* map = sets[p].mapping(c);
    const char need = evidence ? evidence->supported[p] : 0;
    const bool supported = need != 0;
    if (supported && weak.empty()) weak.assign(np, -2);
    for (int v = 0; v < body.parts[p].num_markers; ++v) {
      const int pt = map[v];
      if (pt < 0 || (*ambiguous)[p][v]) continue;
      int label = ws.point_count[pt] > 0 ? ws.point_marker[pt] : -1;
      if (swap && label >= 0) label = (*swap)[label];
      if (label == body.part_markers[p][v]) continue;
      if (supported && WeakRival(body, sets, pt, ws, *evidence, num_points, need, &weak)) continue;
      (*ambiguous)[p][v] = 1;
    }
  }
}

// Symmetry breaking: interchangeable parts take candidates in increasing key order (Dfs::Ordered).
struct Dfs {
  const CompiledBody& body;
  const std::vector<CandidateSet>& sets;
  BodyWorkspace* ws;
  int64_t max_nodes;
  std::vector<char> has_symmetry;
  BodyChoice best;
  int64_t nodes = 0;
  bool aborted = false;
  // Collect mode (FindAmbiguities): every complete solution scoring above `threshold` is passed
  // to on_leaf() instead of raising the incumbent; pruning uses the fixed threshold.
  bool collect = false;
  double threshold = 0.0;
  std::vector<std::vector<char>>* ambiguous = nullptr;
  const BodyChoice* choice = nullptr;

  // Main mode keeping near solutions: prune against best - near_margin, store leaves above it.
  double near_margin = -1.0;
  std::vector<std::pair<double, std::vector<int>>>* near = nullptr;
  bool near_overflow = false;
  static constexpr size_t kMaxNear = 256;

  // Forward checking (InitForward, KillRuledOut): off, the bound is the static suffix_bound.
  bool forward = false;

  double Floor() const { return collect ? threshold : (near ? best.score - near_margin : best.score); }

  // Per symmetric part: its candidates' keys and its interchangeable peers (computed once).
  std::vector<std::vector<int>> keys{}, peers{};
  // Per symmetric part searched before all its later-index peers, with the same candidates as
  // each of them (the paper's congruent polyhedra): the peers after it can only take candidates
  // of larger keys, one per key (candidates of one key share a point), so at most avail[p][c] of
  // its `later[p]` later peers can be present once it takes candidate c, and none once it is
  // absent. Each present one adds at most gain[p]. The suffix bound counts all of them.
  std::vector<int> later{};
  std::vector<std::vector<int>> avail{};
  std::vector<double> gain{};
  void Prepare() {
    const int np = static_cast<int>(body.parts.size());
    keys.assign(np, {});
    peers.assign(np, {});
    later.assign(np, 0);
    bool any_symmetry = false;
    for (int p = 0; p < np; ++p) any_symmetry = any_symmetry || has_symmetry[p];
    if (!any_symmetry) return;
    avail.assign(np, {});
    gain.assign(np, 0.0);
    for (int p = 0; p < np; ++p) {
      if (!has_symmetry[p]) continue;
      for (int c = 0; c < sets[p].size(); ++c) keys[p].push_back(Key(sets[p], c));
    }
    // Only peers with the same candidates are interchangeable in this frame: a part the prior
    // pruned to its tracked candidate is not, and ordering it would drop or swap it.
    for (int p = 0; p < np; ++p) {
      if (!has_symmetry[p]) continue;
      const int cls = body.symmetry_class[p] >= 0 ? body.symmetry_class[p] : p;
      for (int q = 0; q < np; ++q)
        if (q != p && (body.symmetry_class[q] >= 0 ? body.symmetry_class[q] : q) == cls && keys[q] == keys[p])
          peers[p].push_back(q);
    }
    for (int p = 0; p < np; ++p) {
      if (!has_symmetry[p] || ws->depth_of[p] < 0) continue;
      bool chain = true;
      int n_later = 0;
      for (int q : peers[p]) {
        if (ws->depth_of[q] < 0) continue;  // no candidates: never present
        if ((q > p) != (ws->depth_of[q] > ws->depth_of[p])) chain = false;
        if (ws->depth_of[q] > ws->depth_of[p]) {
          ++n_later;
          chain = chain && keys[q] == keys[p] && sets[q][0].score == sets[p][0].score;
        }
      }
      if (!chain || n_later == 0) continue;
      later[p] = n_later;
      gain[p] = std::max(0.0, sets[p][0].score);
      std::vector<int> distinct = keys[p];
      std::sort(distinct.begin(), distinct.end());
      distinct.erase(std::unique(distinct.begin(), distinct.end()), distinct.end());
      for (int c = 0; c < sets[p].size(); ++c)
        avail[p].push_back(static_cast<int>(distinct.end() - std::upper_bound(distinct.begin(), distinct.end(), keys[p][c])));
    }
  }
  // Whether part p may take key `key` given its decided peers (q < p: key[q] <= key).
  bool Ordered(int p, int key) const {
    for (int q : peers[p]) {
      const int kq = ws->key[q];
      if (kq == kUndecided) continue;
      if (q < p ? kq > key : key > kq) return false;
    }
    return true;
  }

  // Marks the vertices of the chosen solution whose point this solution labels differently.
  const PartialEvidence* evidence = nullptr;
  int num_points = 0;
  void OnLeaf() { MarkDifferent(body, sets, *choice, *ws, ambiguous, evidence, num_points); }

  // open: the bound of what the parts at depth.. can still add (their best live candidates).
  void Run(int depth, double score, double open) {
    if (aborted) return;
    if (++nodes > max_nodes) {
      aborted = true;
      return;
    }
    const int num = static_cast<int>(ws->order.size());
    if (depth == num) {
      if (collect) {
        if (score > threshold + kEps) OnLeaf();
        return;
      }
      if (near && score > best.score - near_margin + kEps) {
        if (near->size() < kMaxNear) near->emplace_back(score, ws->chosen);
        else near_overflow = true;
      }
      if (score > best.score + kEps) {
        best.score = score;
        best.chosen = ws->chosen;
      }
      return;
    }
    if (score + std::min(open, ws->suffix_bound[depth]) <= Floor() + kEps) return;
    const int p = ws->order[depth];
    const CandidateSet& set = sets[p];
    const bool symmetric = has_symmetry[p];
    const int n_later = later[p];
    const double rest = forward ? open - ws->term[p] : ws->suffix_bound[depth + 1];  // the parts after this one
    for (int c = 0; c < set.size() && !aborted; ++c) {
      const double link_bound = kLinkBonus * ws->links_at[depth];
      if (score + set[c].score + link_bound + std::min(rest, ws->suffix_bound[depth + 1]) <= Floor() + kEps)
        break;  // sorted
      if (forward && !ws->alive[ws->cand_offset[p] + c]) continue;  // ruled out by a part decided before
      const int key = symmetric ? keys[p][c] : 0;
      if (symmetric && !Ordered(p, key)) continue;
      if (n_later > 0 && n_later > avail[p][c] &&
          score + set[c].score + link_bound + ws->suffix_bound[depth + 1] - (n_later - avail[p][c]) * gain[p] <=
              Floor() + kEps)
        continue;
      double link_gain = 0.0;
      if (!Compatible(body, sets, p, c, *ws, &link_gain)) continue;
      Apply(body, sets, p, c, +1, ws);
      ws->key[p] = key;
      const size_t mark = ws->trail.size();
      const double delta = forward ? KillRuledOut(body, sets, p, c, depth, ws) : 0.0;
      Run(depth + 1, score + set[c].score + link_gain, rest + delta);
      if (forward) UndoKills(mark, ws);
      ws->key[p] = kUndecided;
      Apply(body, sets, p, c, -1, ws);
    }
    if (n_later > 0 && score + ws->suffix_bound[depth + 1] - n_later * gain[p] <= Floor() + kEps) return;
    if (!symmetric || Ordered(p, kAbsent)) {
      ws->key[p] = kAbsent;
      Run(depth + 1, score, rest);
      ws->key[p] = kUndecided;
    }
  }
};

inline std::vector<char> HasSymmetry(const CompiledBody& body) {
  const int np = static_cast<int>(body.parts.size());
  std::vector<char> has_symmetry(np, 0);
  for (int p = 0; p < np; ++p)
    if (body.symmetry_class[p] >= 0) has_symmetry[p] = has_symmetry[body.symmetry_class[p]] = 1;
  return has_symmetry;
}

}  // namespace ptm::label::detail
