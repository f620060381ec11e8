// Evidence beyond a part's own shape: partly seen and chained neighbours, corroborated parts, the
// weighing of a part's partial evidence against its rivals, isolation.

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

void WeighPartialEvidence(const CompiledBody& body, const std::vector<CandidateSet>& sets, int num_points,
                          double margin, BodyChoice* choice, BodyWorkspace* ws, PartialEvidence* evidence,
                          const std::vector<char>* also) {
  const int np = static_cast<int>(body.parts.size());
  evidence->supported.assign(np, 0);
  bool any_also = false;
  for (int p = 0; also != nullptr && p < np; ++p) any_also = any_also || (*also)[p];
  // No other solution within the margin (SolveBody kept them all): nothing for the evidence to
  // decide (another candidate within the margin would be one). The common tracked frame.
  const bool all_kept = choice->near_margin >= margin && !choice->near_overflow && choice->complete;
  if (!any_also && all_kept && choice->near.empty()) return;
  // The isolated parts whose points some solution within the margin labels otherwise (all
  // isolated parts when SolveBody could not keep every such solution), and those in `also`.
  std::vector<char> isolated(np, 0);
  bool any = false;
  for (int p = 0; p < np; ++p) any = (isolated[p] = choice->chosen[p] >= 0 && IsIsolated(body, sets, p, choice->chosen)) || any;
  if (!any) return;  // every chosen part has a chosen neighbour (or no links)
  std::vector<char> contested = isolated;
  if (all_kept) {
    std::vector<char> differs(np, 0);
    for (const auto& [score, chosen] : choice->near) {
      if (score <= choice->score - margin + kEps) continue;
      ResetWorkspace(body, num_points, ws);
      for (int q = 0; q < np; ++q)
        if (chosen[q] >= 0) Apply(body, sets, q, chosen[q], +1, ws);
      for (int p = 0; p < np; ++p) {
        if (!isolated[p] || differs[p]) continue;
        const int* map = sets[p].mapping(choice->chosen[p]);
        for (int v = 0; v < body.parts[p].num_markers && !differs[p]; ++v)
          if (map[v] >= 0 && (ws->point_count[map[v]] == 0 || ws->point_marker[map[v]] != body.part_markers[p][v]))
            differs[p] = 1;
      }
    }
    contested = differs;
  }
  for (int p = 0; any_also && p < np; ++p) contested[p] = contested[p] || (isolated[p] && (*also)[p]);
  ResetWorkspace(body, num_points, ws);
  for (int q = 0; q < np; ++q)
    if (choice->chosen[q] >= 0) Apply(body, sets, q, choice->chosen[q], +1, ws);
  for (int p = 0; p < np; ++p) {
    const int c = choice->chosen[p];
    if (c < 0 || !contested[p]) continue;
    const char kinds = EvidenceOf(body, sets, p, c, *evidence, num_points, ws->point_count, ws->chosen);
    // The one other candidate within the margin that fits the rest of the solution and has more
    // kinds of evidence (every kind c has, and another: the search chose between near equals by
    // their residuals alone).
    Apply(body, sets, p, c, -1, ws);
    int other = -1, count = 0;
    char other_kinds = 0;
    for (int c2 = 0; c2 < sets[p].size() && count < 2; ++c2) {
      if (c2 == c || sets[p][c2].score <= sets[p][c].score - margin + kEps) continue;
      if (!Compatible(body, sets, p, c2, *ws)) continue;
      const char kinds2 = EvidenceOf(body, sets, p, c2, *evidence, num_points, ws->point_count, ws->chosen);
      if (kinds2 != kinds && (kinds2 & kinds) == kinds) {
        other = c2;
        other_kinds = kinds2;
        ++count;
      }
    }
    const int keep = count == 1 ? other : c;
    Apply(body, sets, p, keep, +1, ws);
    choice->chosen[p] = keep;
    evidence->supported[p] = count == 1 ? other_kinds : kinds;
  }
}

bool AddCorroborated(const CompiledBody& body, const std::vector<CandidateSet>& sets, int num_points, int p,
                     double margin, BodyChoice* choice, BodyWorkspace* ws, const std::vector<char>* trusted,
                     double max_rms_mm, double max_joint_tolerance_mm) {
  const int np = static_cast<int>(body.parts.size());
  if (choice->chosen[p] >= 0) return false;
  ResetWorkspace(body, num_points, ws);
  for (int q = 0; q < np; ++q)
    if (choice->chosen[q] >= 0) Apply(body, sets, q, choice->chosen[q], +1, ws);
  int best = -1;
  double best_score = 0.0, second = -std::numeric_limits<double>::infinity();
  for (int c = 0; c < sets[p].size(); ++c) {
    double gain = 0.0;
    if (sets[p][c].rms_mm > max_rms_mm || !Compatible(body, sets, p, c, *ws, &gain)) continue;
    bool corroborated = false;
    for (int q : body.neighbours[p]) {
      if (ws->chosen[q] < 0 || corroborated || (trusted != nullptr && !(*trusted)[q])) continue;
      int joints = 0;
      bool joints_hold = true;
      for (const CompiledBody::JointRef& j : body.joints[p])
        if (j.other_part == q) {
          ++joints;
          joints_hold = joints_hold && j.tolerance_mm <= max_joint_tolerance_mm &&
                        (sets[p][c].world_from_part * j.local - sets[q][ws->chosen[q]].world_from_part * j.other_local)
                                .norm() <= j.tolerance_mm;
        }
      corroborated = joints > 0 && joints_hold;
    }
    if (!corroborated) continue;
    const double score = sets[p][c].score + gain;
    if (best < 0 || score > best_score) {
      second = best < 0 ? second : best_score;
      best = c, best_score = score;
    } else {
      second = std::max(second, score);
    }
  }
  if (best < 0 || second > best_score - margin) return false;  // second: -inf with one passing
  choice->chosen[p] = best;
  choice->score += best_score;
  return true;
}

bool AnotherPartFitsBetter(const CompiledBody& body, const std::vector<CandidateSet>& sets, int p, int c) {
  const int* map = sets[p].mapping(c);
  const int m = body.parts[p].num_markers;
  const double rms = sets[p][c].rms_mm;
  for (int q = 0; q < static_cast<int>(sets.size()); ++q) {
    if (q == p) continue;
    for (int c2 = 0; c2 < sets[q].size(); ++c2) {
      if (sets[q][c2].rms_mm >= rms) continue;
      const int* map2 = sets[q].mapping(c2);
      int shared = 0;
      for (int v = 0; v < body.parts[q].num_markers; ++v)
        shared += map2[v] >= 0 && std::find(map, map + m, map2[v]) != map + m;
      if (shared >= 2) return true;
    }
  }
  return false;
}

bool IsIsolated(const CompiledBody& body, const std::vector<CandidateSet>& sets, int p, const std::vector<int>& chosen) {
  if (body.neighbours[p].empty()) return false;
  const int c = chosen[p];
  for (int q : body.neighbours[p]) {
    if (chosen[q] < 0) continue;
    if (c < 0) return false;
    bool holds = true;
    double d;
    for (const CompiledBody::LinkRef& l : body.links[p])
      if (l.other_part == q && !BandCorroborates(l, sets[p].position(c), sets[q].position(chosen[q]), &d)) {
        holds = false;
        break;
      }
    if (holds) return false;
  }
  return true;
}

int PartlySeenNeighbour(const CompiledBody& body, const std::vector<CandidateSet>& sets, int p, int c,
                        const double* pts, int num_points, const std::vector<int>& point_count,
                        const std::vector<int>& chosen, bool at_joints) {
  if (pts == nullptr) return 0;
  int seen = 0;
  const int* map = sets[p].mapping(c);
  const int m = body.parts[p].num_markers;
  auto point = [pts](int i) { return Eigen::Vector3d(pts[3 * i], pts[3 * i + 1], pts[3 * i + 2]); };
  constexpr int kMaxMarkers = 64;
  for (int q : body.neighbours[p]) {
    if (chosen[q] >= 0) continue;
    const CompiledPart& part_q = body.parts[q];
    const int mq = std::min(part_q.num_markers, kMaxMarkers);
    // The bands from the candidate's observed vertices to q's markers (squared limits), and
    // how many reach each marker.
    struct Band {
      Eigen::Vector3d from;
      double lo2, hi2;
      int a;
    };
    constexpr int kMaxBands = 256;
    Band bands[kMaxBands];
    int nb = 0, num_bands[kMaxMarkers] = {};
    bool overflow = false;
    for (const CompiledBody::LinkRef& l : body.links[p])
      if (l.other_part == q && l.other_local < mq && map[l.local] >= 0) {
        if (nb == kMaxBands) {
          overflow = true;  // a band not checked: no evidence rather than weaker evidence
          break;
        }
        const double lo = std::max(0.0f, l.min_mm);
        bands[nb++] = {point(map[l.local]), lo * lo, double(l.max_mm) * l.max_mm, l.other_local};
        ++num_bands[l.other_local];
      }
    if (overflow) continue;
    int with_bands = 0;
    for (int a = 0; a < mq; ++a) with_bands += num_bands[a] > 0;
    if (with_bands < 2) continue;
    // The p-q joints where the candidate's pose puts them (at_joints).
    struct Joint {
      Eigen::Vector3d at;
      const CompiledBody::JointRef* ref;
    };
    std::vector<Joint> joints;
    if (at_joints)
      for (const CompiledBody::JointRef& j : body.joints[p])
        if (j.other_part == q) joints.push_back({sets[p][c].world_from_part * j.local, &j});
    // Free points (not used, not the candidate's) in every band of a, per marker a.
    std::vector<std::pair<int, int>> in_bands;  // (marker a, point)
    int held[kMaxMarkers];
    for (int u = 0; u < num_points; ++u) {
      if (point_count[u] != 0 || std::find(map, map + m, u) != map + m) continue;
      const Eigen::Vector3d x = point(u);
      std::fill(held, held + mq, 0);
      for (int k = 0; k < nb; ++k) {
        const double d2 = (x - bands[k].from).squaredNorm();
        held[bands[k].a] += d2 >= bands[k].lo2 && d2 <= bands[k].hi2;
      }
      for (int a = 0; a < mq; ++a) {
        if (num_bands[a] == 0 || held[a] != num_bands[a]) continue;
        bool at_joint = true;
        for (const Joint& j : joints) {
          const double want = (j.ref->other_local - part_q.local[a]).norm();
          at_joint = at_joint && std::abs((x - j.at).norm() - want) <= j.ref->tolerance_mm + part_q.vertex_tolerance[a];
        }
        if (at_joint) in_bands.emplace_back(a, u);
      }
    }
    // Two of them on different markers a, b (and points) at q's a-b distance.
    bool found = false;
    for (size_t i = 0; i < in_bands.size() && !found; ++i)
      for (size_t j = i + 1; j < in_bands.size() && !found; ++j) {
        const auto [a, u] = in_bands[i];
        const auto [b, w] = in_bands[j];
        if (a == b || u == w) continue;
        const double d_ab = (part_q.local[a] - part_q.local[b]).norm();
        const double t_ab = part_q.vertex_tolerance[a] + part_q.vertex_tolerance[b];
        found = std::abs((point(u) - point(w)).norm() - d_ab) <= t_ab;
      }
    seen += found;
  }
  return seen;
}

bool ChainedNeighbour(const CompiledBody& body, const std::vector<CandidateSet>& sets, int p, int c,
                      const std::vector<int>& chosen, double max_joint_tolerance_mm, const double* pts,
                      int num_points, const std::vector<int>* point_count) {
  const RigidTransform& pose = sets[p][c].world_from_part;
  const int* map = sets[p].mapping(c);
  const int m = body.parts[p].num_markers;
  for (const CompiledBody::JointRef& pq : body.joints[p]) {
    const int q = pq.other_part;
    if (chosen[q] >= 0 || pq.tolerance_mm > max_joint_tolerance_mm) continue;
    const Eigen::Vector3d k = pose * pq.local;  // the p-q joint where c puts it
    for (const CompiledBody::JointRef& qr : body.joints[q]) {
      const int r = qr.other_part;
      if (r == p || chosen[r] < 0 || qr.tolerance_mm > max_joint_tolerance_mm) continue;
      const Eigen::Vector3d a = sets[r][chosen[r]].world_from_part * qr.other_local;  // the q-r joint, r's pose
      const double span = (pq.other_local - qr.local).norm();  // both joints in q's frame
      if (std::abs((k - a).norm() - span) > pq.tolerance_mm + qr.tolerance_mm) continue;
      if (pts == nullptr) return true;
      // And a free point where one of q's markers can be: at its distances from both joints.
      const CompiledPart& part_q = body.parts[q];
      for (int u = 0; u < num_points; ++u) {
        if ((*point_count)[u] != 0 || std::find(map, map + m, u) != map + m) continue;
        const Eigen::Vector3d x(pts[3 * u], pts[3 * u + 1], pts[3 * u + 2]);
        const double dk = (x - k).norm(), da = (x - a).norm();
        for (int v = 0; v < part_q.num_markers; ++v)
          if (std::abs(dk - (part_q.local[v] - pq.other_local).norm()) <= pq.tolerance_mm + part_q.vertex_tolerance[v] &&
              std::abs(da - (part_q.local[v] - qr.local).norm()) <= qr.tolerance_mm + part_q.vertex_tolerance[v])
            return true;
      }
    }
  }
  return false;
}

}  // namespace ptm::label
