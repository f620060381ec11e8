// The labeler across frames: the tracks a frame leaves for the next, continuity from the prior,
// and the merge of a forward and a backward pass.

#include <algorithm>
#include <cmath>
#include <limits>
#include <tuple>
#include <vector>

#include "ptm/label/labeler.h"
#include "ptm/label/labeler_workspace.h"
#include "ptm/label/pose_prior.h"

namespace ptm::label {

LabelResult Labeler::MergeDirections(const LabelResult& fwd, const LabelResult& bwd, int num_markers) {
  const int nm = num_markers;
  const int np = static_cast<int>(std::max(fwd.parts.size(), bwd.parts.size()));
  LabelResult r;
  const size_t n = fwd.assignment.size();
  r.assignment.assign(n, -1);
  std::vector<int> uses(nm, 0);
  for (size_t k = 0; k < n; ++k) {
    const int a = fwd.assignment[k], b = bwd.assignment[k];
    const int v = a == b ? a : (a < 0 ? b : (b < 0 ? a : -1));
    r.assignment[k] = v;
    if (v >= 0) ++uses[v];
  }
  for (size_t k = 0; k < n; ++k)
    if (r.assignment[k] >= 0 && uses[r.assignment[k]] > 1) r.assignment[k] = -1;
  std::vector<char> observed(nm, 0);
  for (int v : r.assignment)
    if (v >= 0) observed[v] = 1;
  r.parts.resize(np);
  for (int p = 0; p < np; ++p) {
    const bool f_ok = p < static_cast<int>(fwd.parts.size()) && fwd.parts[p].found && fwd.parts[p].num_ambiguous == 0;
    const bool b_ok = p < static_cast<int>(bwd.parts.size()) && bwd.parts[p].found && bwd.parts[p].num_ambiguous == 0;
    const bool from_bwd = (!f_ok && b_ok) || p >= static_cast<int>(fwd.parts.size());
    r.parts[p] = from_bwd ? bwd.parts[p] : fwd.parts[p];
    if (from_bwd) r.parts[p].has_motion = r.parts[p].trackable = false;  // the backward pass runs back in time
  }
  std::vector<char> estimated(nm, 0);
  for (const LabelResult* pass : {&fwd, &bwd})
    for (size_t e = 0; e < pass->estimated_markers.size(); ++e) {
      const int m = pass->estimated_markers[e];
      if (observed[m] || estimated[m]) continue;
      estimated[m] = 1;
      r.estimated_markers.push_back(m);
      r.estimated_positions.push_back(pass->estimated_positions[e]);
    }
  r.nodes = fwd.nodes + bwd.nodes;
  r.search_complete = fwd.search_complete && bwd.search_complete;
  r.used_prior = fwd.used_prior || bwd.used_prior;
  r.time_us = fwd.time_us + bwd.time_us;
  return r;
}

void Labeler::UpdateTracks(const LabelResult* prior, LabelResult* result) const {
  const bool have = prior != nullptr && prior->parts.size() == result->parts.size();
  const int nm = model_.num_markers();
  // Observed markers: 1 in the prior, 2 here. A pose fitted to another subset of a part's
  // markers is biased by their skin motion (a head's 3 of 4 markers by degrees), so only a part
  // seen through the same markers in both frames has a motion.
  std::vector<char> seen;
  if (have) {
    seen.assign(nm, 0);
    for (int a : prior->assignment)
      if (a >= 0 && a < nm) seen[a] |= 1;
    for (int a : result->assignment)
      if (a >= 0 && a < nm) seen[a] |= 2;
  }
  auto carry = [&](const PartResult& part, const RigidTransform& pose) {
    if (!options_.predict_motion || !part.has_motion) return pose;
    RigidTransform next;
    next.rotation = part.motion.rotation * pose.rotation;
    next.translation = part.motion.rotation * pose.translation + part.motion.translation;
    return next;
  };
  for (size_t p = 0; p < result->parts.size(); ++p) {
    PartResult& now = result->parts[p];
    now.has_motion = now.trackable = false;
    now.frames_lost = 0;
    now.continuity_age = -1;
    // A label for the next frame's continuity (LabelerOptions::continuity_anchored: not a lone
    // triangle's, unless it was itself continued from a corroborated one).
    const bool lone_label = now.isolated && now.num_found < 4 && !now.tracked && !now.continued;
    if (now.found && now.num_ambiguous == 0 && !(options_.continuity_anchored && lone_label)) {
      now.continuity_age = 0;
      now.continuity_pose = now.world_from_part;
    } else if (have && prior->parts[p].continuity_age >= 0 &&
               prior->parts[p].continuity_age < options_.continuity_coast_frames) {
      const PartResult& before = prior->parts[p];
      now.continuity_age = before.continuity_age + 1;
      now.continuity_pose = before.continuity_pose;
      now.continuity_has_motion = before.continuity_has_motion;
      now.continuity_motion = before.continuity_motion;
    }
    // Nothing corroborates a lone triangle (three markers, no neighbour found) that was not
    // itself tracked: tracking would carry a chance match on for as long as it stays alone. A
    // partly seen neighbour does not change that: a left thigh cluster on the right thigh's
    // markers beside the right half of the pelvis has the same (mirror) evidence, and tracked,
    // walking2's backward pass carried one for frames (docs/labeling.md).
    const bool lone = now.isolated && now.num_found < 4 && !now.tracked;
    if (now.found && now.num_ambiguous == 0 && !lone) {
      if (have) {
        const PartResult& before = prior->parts[p];
        bool same = before.found && before.num_ambiguous == 0;
        for (int gm : body_.part_markers[p]) same = same && (seen[gm] == 0 || seen[gm] == 3);
        if (same) {
          // motion = now * before^-1
          now.motion.rotation = now.world_from_part.rotation * before.world_from_part.rotation.transpose();
          now.motion.translation =
              now.world_from_part.translation - now.motion.rotation * before.world_from_part.translation;
          now.has_motion = true;
        } else if (before.has_motion) {
          // Seen through other markers than before: the motion so far carries on.
          now.has_motion = true;
          now.motion = before.motion;
        }
      }
      now.trackable = true;
      now.predicted = carry(now, now.world_from_part);
    } else if (have && prior->parts[p].trackable && prior->parts[p].frames_lost < options_.track_coast_frames) {
      const PartResult& before = prior->parts[p];
      now.trackable = true;
      now.frames_lost = before.frames_lost + 1;
      now.has_motion = before.has_motion;
      now.motion = before.motion;
      now.predicted = carry(before, before.predicted);
    }
    if (now.continuity_age == 0) {  // continuity's motion: this frame's (ContinuityPose)
      now.continuity_has_motion = now.has_motion;
      now.continuity_motion = now.motion;
    }
  }
}

bool Labeler::FreeOfOthers(const std::vector<CandidateSet>& sets, int p, const std::vector<int>& chosen) const {
  if (!IsIsolated(body_, sets, p, chosen)) return false;
  for (const auto& sh : body_.shared[p])
    if (chosen[sh.other_part] >= 0) return false;
  return true;
}

bool Labeler::WhereThePriorPutsIt(const std::vector<CandidateSet>& sets, int p, int c, const RigidTransform& pose,
                                  const double* pts) const {
  const CompiledPart& part = body_.parts[p];
  const int* map = sets[p].mapping(c);
  const double gate2 = continuity_gate_mm_[p] * continuity_gate_mm_[p];
  for (int v = 0; v < part.num_markers; ++v) {
    if (map[v] < 0) continue;
    const Eigen::Vector3d x(pts[3 * map[v]], pts[3 * map[v] + 1], pts[3 * map[v] + 2]);
    if ((x - pose * part.local[v]).squaredNorm() > gate2) return false;
  }
  return true;
}

RigidTransform Labeler::ContinuityPose(const PartResult& before) const {
  RigidTransform pose = before.continuity_pose;
  if (!options_.predict_motion || !before.continuity_has_motion) return pose;
  // One step of that frame's motion per frame since (constant velocity).
  const RigidTransform& step = before.continuity_motion;
  for (int k = 0; k <= before.continuity_age; ++k) {
    pose.rotation = step.rotation * pose.rotation;
    pose.translation = step.rotation * pose.translation + step.translation;
  }
  return pose;
}

void Labeler::ContinueFromPrior(Workspace* ws, const double* pts, const LabelResult& prior, BodyChoice* choice) {
  const int np = model_.num_parts();
  for (int p = 0; p < np; ++p) {
    const int c = choice->chosen[p];
    if (c < 0 || ws->pruned[p]) continue;
    std::vector<char>& amb = ws->ambiguous[p];
    if (std::find(amb.begin(), amb.end(), 1) == amb.end()) continue;
    const PartResult& before = prior.parts[p];
    if (before.continuity_age < 0) continue;
    const CandidateSet& set = ws->sets[p];
    const int nv = body_.parts[p].num_markers;
    // Where the prior puts each marker now (its motion carried on, as tracking does).
    const RigidTransform pose = ContinuityPose(before);
    auto agrees = [&](int cand) { return WhereThePriorPutsIt(ws->sets, p, cand, pose, pts); };
    auto same_points = [&](int a, int b) {
      if (set[a].num_found != set[b].num_found) return false;
      for (int v = 0; v < nv; ++v) {
        const int k = set.mapping(a)[v];
        if (k >= 0 && std::find(set.mapping(b), set.mapping(b) + nv, k) == set.mapping(b) + nv) return false;
      }
      return true;
    };
    int pick = agrees(c) ? c : -1;
    if (pick < 0) {
      // Another mapping of the same points (the part turned round): only where nothing else
      // depends on the mapping, an isolated part sharing no marker with a chosen part.
      if (!FreeOfOthers(ws->sets, p, choice->chosen)) continue;
      for (int c2 = 0; c2 < set.size(); ++c2)
        if (c2 != c && same_points(c, c2) && agrees(c2)) {
          pick = c2;
          break;
        }
      if (pick < 0) continue;
    }
    choice->chosen[p] = pick;
    std::fill(amb.begin(), amb.end(), 0);
    ws->continued[p] = 1;
  }
  if (options_.continuity_across_parts) ContinueAcrossParts(ws, pts, prior, choice);
}

void Labeler::ContinueAcrossParts(Workspace* ws, const double* pts, const LabelResult& prior, BodyChoice* choice) {
  const int np = model_.num_parts();
  // A chosen part still ambiguous, isolated and sharing no marker with a chosen part, on points
  // a recent frame gave to another part, not chosen now, whose candidate on the same points
  // lies where that frame put it: the other part (a congruent plate fitted to a cluster's
  // points, walking2's left shank plate on its thigh cluster at the volume's edge).
  for (int p = 0; p < np; ++p) {
    const int c = choice->chosen[p];
    if (c < 0 || ws->pruned[p] || ws->continued[p]) continue;
    const std::vector<char>& amb = ws->ambiguous[p];
    if (std::find(amb.begin(), amb.end(), 1) == amb.end() || !FreeOfOthers(ws->sets, p, choice->chosen)) continue;
    const CandidateSet& set_p = ws->sets[p];
    std::vector<int> points;
    for (int v = 0; v < set_p.num_markers(); ++v)
      if (set_p.mapping(c)[v] >= 0) points.push_back(set_p.mapping(c)[v]);
    std::sort(points.begin(), points.end());
    int pick_q = -1, pick_c = -1, count = 0;
    std::vector<int> pq;
    for (int q = 0; q < np; ++q) {
      if (q == p || choice->chosen[q] >= 0 || prior.parts[q].continuity_age < 0) continue;
      const RigidTransform pose = ContinuityPose(prior.parts[q]);
      const CandidateSet& set_q = ws->sets[q];
      for (int c2 = 0; c2 < set_q.size(); ++c2) {
        pq.clear();
        for (int v = 0; v < set_q.num_markers(); ++v)
          if (set_q.mapping(c2)[v] >= 0) pq.push_back(set_q.mapping(c2)[v]);
        std::sort(pq.begin(), pq.end());
        if (pq != points || !WhereThePriorPutsIt(ws->sets, q, c2, pose, pts)) continue;
        pick_q = q, pick_c = c2;
        ++count;
      }
    }
    if (count != 1) continue;
    choice->chosen[p] = -1;
    choice->chosen[pick_q] = pick_c;
    if (!FreeOfOthers(ws->sets, pick_q, choice->chosen)) {  // the switch must leave the other part alone as well
      choice->chosen[pick_q] = -1;
      choice->chosen[p] = c;
      continue;
    }
    std::fill(ws->ambiguous[pick_q].begin(), ws->ambiguous[pick_q].end(), 0);
    ws->continued[pick_q] = 1;
  }
}

}  // namespace ptm::label
