#include "ptm/label/pose_prior.h"

#include <algorithm>

namespace ptm::label {

void AddPosePriors(const BodyModel& model, double score_per_nat, int max_candidates, std::vector<CandidateSet>* sets) {
  const Eigen::Vector3d up = model.up.normalized();
  for (int p = 0; p < model.num_parts(); ++p) {
    const PartModel& part = model.parts[p];
    CandidateSet& set = (*sets)[p];
    if (!(part.up_kappa > 0) || set.size() == 0) continue;
    CandidateSet scored;
    scored.Reset(set.num_markers());
    scored.triangle_hits = set.triangle_hits;
    scored.triangles_searched = set.triangles_searched;
    for (int c = 0; c < set.size(); ++c) {
      Candidate cand = set[c];
      const double log_prior = PoseLogPrior(part, cand.world_from_part.rotation, up);
      cand.score += score_per_nat * std::max(log_prior, -kMaxPriorPenaltyNats);
      scored.Add(cand, set.mapping(c), set.position(c), max_candidates);
    }
    set = std::move(scored);
  }
}

}  // namespace ptm::label
