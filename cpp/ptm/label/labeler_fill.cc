// The labeler's decision for one frame: the whole-body solution, the widened search for the parts
// it left out, and the labels of parts and extras it fills in.

#include <algorithm>
#include <cmath>
#include <limits>
#include <tuple>
#include <vector>

#include "ptm/label/labeler.h"
#include "ptm/label/labeler_workspace.h"
#include "ptm/label/pose_prior.h"
#include "ptm/label/thread_pool.h"

namespace ptm::label {

void Labeler::AddWidenedParts(Workspace* ws, const double* pts, int m, const LabelResult* prior, BodyChoice* choice) {
  const int np = model_.num_parts();
  // Corroborating neighbours: chosen, every vertex labeled.
  ws->trusted.assign(np, 0);
  for (int q = 0; q < np; ++q)
    ws->trusted[q] = choice->chosen[q] >= 0 &&
                     std::find(ws->ambiguous[q].begin(), ws->ambiguous[q].end(), 1) == ws->ambiguous[q].end();
  bool taken = false;  // point_taken / point_marker filled
  for (int p = 0; p < np; ++p) {
    if (choice->chosen[p] >= 0 || ws->pruned[p]) continue;
    // A part the prior still tracks was looked for where it should be, with the tracking's
    // loose tolerances, and not found: its markers are likely hidden, and a widened match other
    // points standing in for them. Before the rms and joint limits this rule took 15 such
    // stand-ins (of 21 widened parts) off the five takes' streams (seeds 0-1); with them it costs
    // 2 right ones (5 -> 3, no wrong one either way), which caution pays.
    if (prior != nullptr && static_cast<int>(prior->parts.size()) == np && prior->parts[p].trackable) continue;
    // The points where the part's markers can be if a corroborating joint holds: each vertex at
    // its distance from the joint, which the neighbour's pose places (plus both tolerances).
    bool vouched = false;
    for (const CompiledBody::JointRef& j : body_.joints[p])
      vouched = vouched || (ws->trusted[j.other_part] && j.tolerance_mm <= kWidenedMaxJointMm);
    if (!vouched) continue;
    if (!taken) {
      // The chosen solution's points and their markers (a widened part may share a marker's point).
      ws->point_marker.assign(m, -1);
      ws->point_taken.assign(m, 0);
      for (int q = 0; q < np; ++q) {
        if (choice->chosen[q] < 0) continue;
        const int* map = ws->sets[q].mapping(choice->chosen[q]);
        for (int v = 0; v < body_.parts[q].num_markers; ++v)
          if (map[v] >= 0) ws->point_taken[map[v]] = 1, ws->point_marker[map[v]] = body_.part_markers[q][v];
      }
      taken = true;
    }
    const CompiledPart& part = widened_parts_[p];
    ws->widened_rows.clear();
    for (const CompiledBody::JointRef& j : body_.joints[p]) {
      const int q = j.other_part;
      if (!ws->trusted[q] || j.tolerance_mm > kWidenedMaxJointMm) continue;
      const Eigen::Vector3d at = ws->sets[q][choice->chosen[q]].world_from_part * j.other_local;
      for (int k = 0; k < m; ++k) {
        if (ws->point_taken[k] && std::find(body_.part_markers[p].begin(), body_.part_markers[p].end(),
                                            ws->point_marker[k]) == body_.part_markers[p].end())
          continue;
        const double d = (Eigen::Vector3d(pts[3 * k], pts[3 * k + 1], pts[3 * k + 2]) - at).norm();
        for (int v = 0; v < part.num_markers; ++v)
          if (std::abs(d - (part.local[v] - j.local).norm()) <= j.tolerance_mm + part.vertex_tolerance[v]) {
            ws->widened_rows.push_back(k);
            break;
          }
      }
    }
    std::sort(ws->widened_rows.begin(), ws->widened_rows.end());
    ws->widened_rows.erase(std::unique(ws->widened_rows.begin(), ws->widened_rows.end()), ws->widened_rows.end());
    const int k = static_cast<int>(ws->widened_rows.size());
    if (k < options_.min_found) continue;
    ws->widened_pts.clear();
    for (int r : ws->widened_rows) ws->widened_pts.insert(ws->widened_pts.end(), {pts[3 * r], pts[3 * r + 1], pts[3 * r + 2]});
    ws->widened_table.Build(ws->widened_pts.data(), k);
    CandidateSet& set = ws->widened_sets[p];
    set.Reset(part.num_markers);
    PartWorkspace& pw = ws->part_ws[0];
    pw.loaded_xyz = nullptr;  // other points than the last search's, in the same buffer
    SearchPart(part, ws->widened_pts.data(), k, ws->widened_table, ws->pso, &pw, &set);
    if (set.size() == 0) continue;
    set.RemapPoints(ws->widened_rows);
    std::swap(ws->sets[p], set);
    // Its markers may lie beyond their tolerances, but the fit as a whole well within the part's.
    if (AddCorroborated(body_, ws->sets, m, p, options_.ambiguity_margin, choice, &ws->body_ws, &ws->trusted,
                        kWidenedMaxRms * body_.parts[p].tolerance, kWidenedMaxJointMm)) {
      ws->widened[p] = 1;
      const int* map = ws->sets[p].mapping(choice->chosen[p]);
      for (int v = 0; v < part.num_markers; ++v)
        if (map[v] >= 0) ws->point_taken[map[v]] = 1, ws->point_marker[map[v]] = body_.part_markers[p][v];
    } else {
      std::swap(ws->sets[p], set);
    }
  }
}

bool Labeler::SolveAndFill(Workspace* ws, const double* pts, int m, const LabelResult* prior, LabelResult* result,
                           bool parallel) {
  const int np = model_.num_parts();
  const int nm = model_.num_markers();
  // The reference method's combinations on the pool (the fast search is one branch and bound).
  ParallelRun run;
  const bool on_pool = parallel && options_.method == Method::kReference && pool_->num_threads() > 1;
  if (on_pool) {
    ws->worker_body_ws.resize(pool_->num_threads());
    run.ws = &ws->worker_body_ws;
    run.run = [this](int n, const std::function<void(int, int)>& fn) { pool_->ParallelFor(n, fn); };
  }
  const ParallelRun* par = on_pool ? &run : nullptr;
  const bool fast = options_.method == Method::kFast;
  BodyChoice choice = fast ? SolveBody(body_, ws->sets, m, ws->nodes_left, &ws->body_ws, options_.ambiguity_margin)
                           : SolveBodyExhaustive(body_, ws->sets, m, WorkBudget(options_, ws->batch),
                                                 &ws->body_ws, par);
  if (fast) ws->nodes_left = std::max<int64_t>(0, ws->nodes_left - choice.nodes);
  result->nodes = choice.nodes;
  result->search_complete = choice.complete;
  ws->rejected.assign(np, 0);
  bool all_kept = true;
  for (int p = 0; p < np; ++p)
    if (ws->pruned[p] && choice.chosen[p] < 0) ws->rejected[p] = 1, all_kept = false;
  // A search cut short does not prove a clash: the tracked parts it left out stay unlabeled, no retry.
  if (!all_kept && choice.complete) return false;
  ws->evidence.pts = pts;
  ws->evidence.at_joints = options_.partial_at_joints;
  ws->evidence.chain = options_.chain_evidence;
  PartialEvidence* evidence = options_.partial_neighbours ? &ws->evidence : nullptr;
  // Lone triangles beyond the plain cap but within the one a partly seen neighbour allows: their
  // evidence is weighed even where no rival solution contests them.
  auto lone_triangle_over = [&](int p, double max_mm) {
    const int c = choice.chosen[p];
    if (c < 0 || ws->pruned[p] || ws->sets[p][c].num_found != 3 || !IsIsolated(body_, ws->sets, p, choice.chosen)) return false;
    const double rms = ws->sets[p][c].rms_mm;
    return rms > options_.isolated_max_rms * body_.parts[p].tolerance || rms > max_mm;
  };
  ws->relaxable.assign(np, 0);
  for (int p = 0; p < np; ++p)
    ws->relaxable[p] = lone_triangle_over(p, options_.isolated_max_rms_mm) &&
                       !lone_triangle_over(p, options_.isolated_supported_max_rms_mm);
  if (evidence)
    WeighPartialEvidence(body_, ws->sets, m, options_.ambiguity_margin, &choice, &ws->body_ws, evidence,
                         &ws->relaxable);
  // Identical subjects are interchangeable until a frame has labeled one of their parts: then
  // the prior's tracks say which is which, and a rival exchanging them is a rival.
  ws->body_ws.subjects_interchangeable = !body_.subject_swaps.empty();
  if (prior != nullptr)
    for (const PartResult& pr : prior->parts) ws->body_ws.subjects_interchangeable &= !pr.found && !pr.trackable;
  if (fast) {
    int64_t used = 0;
    const bool decided = FindAmbiguities(body_, ws->sets, m, choice, options_.ambiguity_margin, ws->nodes_left,
                                         &ws->body_ws, &ws->ambiguous, evidence, &used);
    ws->nodes_left = std::max<int64_t>(0, ws->nodes_left - used);
    // Out of budget: only what every hypothesis reads the same way is labeled.
    if (!decided || !choice.complete) MarkUndecided(body_, ws->sets, choice, &ws->ambiguous);
    result->search_complete = decided && choice.complete;
  } else {
    FindAmbiguitiesExhaustive(body_, ws->sets, m, choice, options_.ambiguity_margin, WorkBudget(options_, ws->batch),
                              &ws->body_ws, &ws->ambiguous, evidence, par);
  }
  ws->continued.assign(np, 0);
  auto partly_seen = [&](int p) { return evidence != nullptr && evidence->supported[p] != 0; };
  // A chosen part with links none of which reaches a chosen neighbour.
  auto isolated = [&](int p) { return IsIsolated(body_, ws->sets, p, choice.chosen); };
  for (int p = 0; p < np; ++p) {
    const int c = choice.chosen[p];
    // A tracked part is corroborated by the previous frame.
    if (c < 0 || ws->pruned[p] || !isolated(p)) continue;
    const Candidate& cand = ws->sets[p][c];
    const bool too_few = cand.num_found < options_.isolated_min_found;
    // A partly seen neighbour relaxes the absolute cap, unless another part fits its points better.
    const bool supported = evidence != nullptr && (evidence->supported[p] & kEvidencePartlySeen) != 0 &&
                           !AnotherPartFitsBetter(body_, ws->sets, p, c);
    const bool loose_triangle =
        lone_triangle_over(p, supported ? std::max(options_.isolated_supported_max_rms_mm, options_.isolated_max_rms_mm)
                                        : options_.isolated_max_rms_mm);
    if (too_few || loose_triangle) std::fill(ws->ambiguous[p].begin(), ws->ambiguous[p].end(), 1);
  }
  // A frame cut short by its budget adds no labels after the search (continuity, the widened
  // search, extras on part points): what it did not decide stays unlabeled.
  const bool decided = result->search_complete;
  if (decided && options_.continuity && prior != nullptr && static_cast<int>(prior->parts.size()) == np)
    ContinueFromPrior(ws, pts, *prior, &choice);
  // A linked part the solution left out is searched once more with widened tolerances
  // (widen_factor); a widened candidate fills it where a chosen neighbour corroborates it. The
  // solution itself was chosen, and its ambiguities weighed, without them.
  if (decided && options_.widen_factor > 1.0 && options_.method == Method::kFast)
    AddWidenedParts(ws, pts, m, prior, &choice);

  result->assignment.assign(m, -1);
  result->parts.assign(np, PartResult{});
  ws->marker_point.assign(nm, -1);
  ws->estimate_count.assign(nm, 0);
  ws->estimate_sum.assign(nm, Eigen::Vector3d::Zero());
  ws->point_used.assign(m, 0);
  for (int p = 0; p < np; ++p) {
    const CandidateSet& set = ws->sets[p];
    PartResult& pr = result->parts[p];
    pr.num_candidates = set.size();
    pr.triangle_hits = set.triangle_hits;
    const int c = choice.chosen[p];
    if (c < 0) continue;
    pr.found = true;
    pr.widened = ws->widened[p] != 0;
    pr.isolated = isolated(p);
    pr.partly_seen_neighbour = partly_seen(p);
    pr.continued = ws->continued[p] != 0;
    pr.num_found = set[c].num_found;
    pr.rms_mm = set[c].rms_mm;
    pr.world_from_part = set[c].world_from_part;
    const int* map = set.mapping(c);
    const Eigen::Vector3d* pos = set.position(c);
    // A part with an ambiguous vertex may be turned round: its pose does not estimate markers.
    const bool any_ambiguous =
        std::find(ws->ambiguous[p].begin(), ws->ambiguous[p].end(), 1) != ws->ambiguous[p].end();
    for (int v = 0; v < set.num_markers(); ++v) {
      const int gm = body_.part_markers[p][v];
      if (ws->ambiguous[p][v]) {
        ++pr.num_ambiguous;
        if (map[v] >= 0) ws->point_used[map[v]] = 1;  // a part's point, never an extra's
        continue;
      }
      if (map[v] >= 0) {
        result->assignment[map[v]] = gm;
        ws->marker_point[gm] = map[v];
        ws->point_used[map[v]] = 1;
      } else if (!any_ambiguous) {
        ws->estimate_sum[gm] += pos[v];
        ++ws->estimate_count[gm];
      }
    }
  }
  // Known marker positions (observed, else estimated) for the extras' bands.
  auto marker_pos = [&](int gm, Eigen::Vector3d* out) {
    if (ws->marker_point[gm] >= 0) {
      const int k = ws->marker_point[gm];
      *out = Eigen::Vector3d(pts[3 * k], pts[3 * k + 1], pts[3 * k + 2]);
      return true;
    }
    if (ws->estimate_count[gm] > 0) {
      *out = ws->estimate_sum[gm] / ws->estimate_count[gm];
      return true;
    }
    return false;
  };
  for (int gm = 0; gm < nm; ++gm)
    if (ws->marker_point[gm] < 0 && ws->estimate_count[gm] > 0) {
      result->estimated_markers.push_back(gm);
      result->estimated_positions.push_back(ws->estimate_sum[gm] / ws->estimate_count[gm]);
    }
  // Points of complete candidates of any part that the chosen solution leaves possible (none of
  // their points taken by a chosen part) are part points, never extras: a rigid part seen whole
  // outweighs an extra's bands. A candidate on a chosen part's points is no rival: the solution
  // rules it out. A frame cut short by its budget proves nothing: every candidate's points count.
  ws->claimed.assign(m, 0);
  for (int p = 0; p < np; ++p) {
    const CandidateSet& set = ws->sets[p];
    for (int c = 0; c < set.size(); ++c) {
      if (decided && set[c].num_found < set.num_markers()) continue;
      bool clash = false;
      for (int v = 0; v < set.num_markers() && decided && c != choice.chosen[p]; ++v)
        clash = clash || (set.mapping(c)[v] >= 0 && ws->point_used[set.mapping(c)[v]]);
      if (clash) continue;
      for (int v = 0; v < set.num_markers(); ++v)
        if (set.mapping(c)[v] >= 0) ws->claimed[set.mapping(c)[v]] = 1;
    }
  }
  for (int k = 0; k < m; ++k) ws->point_used[k] = ws->point_used[k] || ws->claimed[k];
  // Extras: every unused point satisfying all checkable bands; an extra with more than one such
  // point is ambiguous and stays unlabeled; otherwise best (smallest normalised deviation from
  // the band centres) first, each extra and each point used once.
  ws->extra_pairs.clear();
  const int ne = static_cast<int>(body_.extras.size());
  for (int e = 0; e < ne; ++e) {
    const auto& refs = body_.extras[e];
    int active = 0;
    Eigen::Vector3d anchor[64];
    float lo[64], hi[64];
    for (const auto& ref : refs) {
      if (active >= 64) break;
      if (choice.chosen[ref.part] < 0) continue;
      if (!marker_pos(body_.part_markers[ref.part][ref.local], &anchor[active])) continue;
      lo[active] = ref.min_mm;
      hi[active] = ref.max_mm;
      ++active;
    }
    if (active < std::min<int>(options_.extra_min_bands, static_cast<int>(refs.size())) || active == 0) continue;
    const size_t first = ws->extra_pairs.size();
    for (int k = 0; k < m; ++k) {
      if (ws->point_used[k]) continue;
      const Eigen::Vector3d x(pts[3 * k], pts[3 * k + 1], pts[3 * k + 2]);
      double cost = 0;
      bool ok = true;
      for (int a = 0; a < active && ok; ++a) {
        const double d = (x - anchor[a]).norm();
        if (d < lo[a] || d > hi[a]) ok = false;
        cost += std::abs(d - 0.5 * (lo[a] + hi[a])) / (0.5 * (hi[a] - lo[a]) + 1.0);
      }
      if (ok) ws->extra_pairs.emplace_back(cost / active, e, k);
    }
    if (ws->extra_pairs.size() - first > 1) ws->extra_pairs.resize(first);  // ambiguous
  }
  std::sort(ws->extra_pairs.begin(), ws->extra_pairs.end());
  ws->extra_done.assign(ne, 0);
  for (const auto& [cost, e, k] : ws->extra_pairs) {
    if (ws->extra_done[e] || ws->point_used[k]) continue;
    ws->extra_done[e] = 1;
    ws->point_used[k] = 1;
    result->assignment[k] = body_.extra_marker[e];
  }
  return true;
}

}  // namespace ptm::label
