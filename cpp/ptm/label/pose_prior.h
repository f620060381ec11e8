// Pose priors in the candidate score (issue 22: a symmetric part is no longer a coin toss).
//
// The fit learns, per part, how the lab's vertical lies in the part's frame (PartModel::up_local,
// up_kappa: a von Mises-Fisher density; BodyModel::up). Turned about its axis, an isosceles
// triangle fits its points as well as the right way round but puts the vertical elsewhere in its
// frame: the prior tells the two apart, and the ambiguity rule then sees no rival within its
// margin. Parts with up_kappa == 0 (models fitted before, or told no prior) are scored as before.
#pragma once

#include <vector>

#include "ptm/label/body_model.h"
#include "ptm/label/part_search.h"

namespace ptm::label {

// A candidate's prior penalty is capped (nats): a pose the fit frames never showed (a subject
// lying down after a fit standing) costs at most this much, far below one marker of support.
constexpr double kMaxPriorPenaltyNats = 40.0;

// Adds score_per_nat * max(PoseLogPrior, -kMaxPriorPenaltyNats) to the score of every candidate
// of every part with a prior, keeping each set sorted best first (sets[p]: part p's candidates).
void AddPosePriors(const BodyModel& model, double score_per_nat, int max_candidates, std::vector<CandidateSet>* sets);

}  // namespace ptm::label
