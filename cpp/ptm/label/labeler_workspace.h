// The labeler's per-thread scratch and the work budget, shared by labeler.cc,
// labeler_temporal.cc and labeler_fill.cc (not part of the public API).
#pragma once

#include <cstdint>
#include <tuple>
#include <vector>

#include "ptm/label/body_search.h"
#include "ptm/label/distance_table.h"
#include "ptm/label/labeler.h"
#include "ptm/label/part_search.h"

namespace ptm::label {

// The fast method's work budget per frame, in search nodes (LabelerOptions::max_nodes = 0),
// and the reference method's combination budget.
inline constexpr int64_t kDefaultWorkBudget = 3000;
inline constexpr int64_t kDefaultCombinations = 1000000;
// LabelBatch labels recorded frames with no frame deadline: its fast searches run to the end.
inline constexpr int64_t kBatchWorkBudget = 1000000;
// The work budget per frame (LabelerOptions::max_nodes; 0: the method's default, larger for
// LabelBatch's recorded frames than for Label()'s realtime ones).
inline int64_t WorkBudget(const LabelerOptions& options, bool batch) {
  if (options.max_nodes > 0) return options.max_nodes;
  if (options.method != Method::kFast) return kDefaultCombinations;
  return batch ? kBatchWorkBudget : kDefaultWorkBudget;
}

// A widened candidate's rms residual, at most this fraction of the part's tolerance. On the five
// real takes per frame (seeds 0-1), the widened candidates labeled right fitted within 0.13-0.46 of
// it (95 of them); the two wrong ones 0.32 and 0.56.
inline constexpr double kWidenedMaxRms = 0.5;
// ... and corroborated through a joint of at most this tolerance (AddCorroborated).
inline constexpr double kWidenedMaxJointMm = 50.0;

struct Labeler::Workspace {
  // The frame's work budget left (fast method): the whole-body search, its ambiguity search and
  // a retry without the prior draw on it. retry_depth > 0 inside a retry.
  int64_t nodes_left = 0;
  int retry_depth = 0;
  bool batch = false;  // labeling for LabelBatch (WorkBudget)
  DistanceTable table;
  std::vector<CandidateSet> sets;
  std::vector<PartWorkspace> part_ws;
  BodyWorkspace body_ws;
  std::vector<BodyWorkspace> worker_body_ws;  // the reference method's searches on the pool
  std::vector<double> pts;
  std::vector<int> rows;
  std::vector<char> pruned, rejected;  // tracked parts; those the whole-body check dropped
  std::vector<CandidateSet> widened_sets;  // the widened search's candidates (widen_factor)
  std::vector<char> widened;  // sets[p] holds the widened search's candidates
  std::vector<char> relaxable;  // lone triangles whose cap a partly seen neighbour would relax
  std::vector<char> trusted;  // chosen parts with every vertex labeled (AddCorroborated)
  std::vector<int> point_marker, widened_rows;  // AddWidenedParts
  std::vector<char> point_taken;
  std::vector<double> widened_pts;
  DistanceTable widened_table;
  PartSearchOptions pso;
  std::vector<int> marker_point, estimate_count;
  std::vector<Eigen::Vector3d> estimate_sum;
  std::vector<std::tuple<double, int, int>> extra_pairs;
  std::vector<char> point_used, extra_done;
  std::vector<std::vector<char>> ambiguous;
  PartialEvidence evidence;
  std::vector<char> claimed;
  std::vector<char> continued;
  std::vector<int> sub_rows;
  std::vector<double> sub_pts;
};

}  // namespace ptm::label
