// Realtime per-frame labeling of an unlabeled 3D point cloud (Kurihara et al. 2002, section 3):
// distance table -> per-part triangle search and confirmation -> whole-body consistency with the
// labeling element model -> extras through their distance bands.
//
// Contract:
//   - Input: n points, mm, any rigid placement (no up axis, no floor); rows with a non-finite
//     coordinate are ignored (assignment -1).
//   - Output per frame: a marker index or -1 for every input row, estimated positions of the
//     missing markers of found parts (never reported as observed), per-part pose, residual and
//     candidate counts.
//   - Rigid-motion invariant: only distances and rigid fits are used.
//   - No blind inheritance: a temporal prior (the previous result) can only prune a part's search
//     to one candidate that is re-confirmed from this frame's points (rigid fit within tolerance,
//     at most one vertex missing);
//     if the pruned parts do not all survive the whole-body check the frame is labeled again
//     without the prior. A clean frame is labeled the same after any garbage frame.
//   - Threads: part searches (Label) or frames (LabelBatch) run on a pool; every result is
//     written by task index, so results are identical for any pool size.
#pragma once

#include <atomic>
#include <chrono>
#include <cstdint>
#include <memory>
#include <vector>

#include <Eigen/Dense>

#include "ptm/label/body_model.h"
#include "ptm/label/body_search.h"
#include "ptm/label/part_search.h"
#include "ptm/label/rigid_fit.h"

namespace ptm::label {

class ThreadPool;
class ToleranceAdapter;

enum class Method {
  kFast,  // sorted distance table, range queries, branch-and-bound whole-body search
  kReference,  // the paper as written: linear table scans, exhaustive combination
};

struct LabelerOptions {
  // Pool size including the calling thread; <= 0: hardware concurrency.
  int num_threads = 1;
  // Label() with num_threads > 1: the part searches go to the pool only while the recent frames
  // take at least this long (moving average), us, and come within pool_spin_us of the previous
  // one; lighter or spaced-out frames lose more to the hand-off than they gain. 0: always.
  double parallel_min_us = 60.0;
  // After a parallel loop the pool's workers spin this long, us, before they sleep: a wake-up
  // (5-50 us on a VM) costs more than a light frame's search. Costs up to this much of a core
  // per worker per loop. 0: workers sleep at once (and adaptive Label() stays serial).
  double pool_spin_us = 100.0;
  Method method = Method::kFast;
  // Triangles ranked per part (most distinctive first); 0 = all.
  int max_triangles = 12;
  // Candidates kept per part and frame.
  int max_candidates = 64;
  // Observed vertices a part candidate needs (>= 3).
  int min_found = 3;
  // Eq. 1 confirmation radius, in part tolerances (before the least-squares refit).
  double confirm_factor = 2.0;
  // Search every ranked triangle even when a part was already found complete.
  bool all_triangles = false;
  // Fast method: parts with identical rigid models (e.g. the paper's congruent polyhedra) are
  // searched once.
  bool share_searches = true;
  // Work budget per frame, in search nodes (never wall time, so labels are reproducible). Fast:
  // the whole-body search, its ambiguity search and a retry without the prior share it; when it
  // runs out, the best solution so far labels only the points every candidate reads alike
  // (fewer labels, never more time). Reference: combinations. 0: 3000 nodes for Label() (fast),
  // chosen on the real takes' streams (tools/bench/label_budget.py); 1e6 nodes for LabelBatch
  // (recorded frames, no deadline); 1e6 combinations (reference).
  int64_t max_nodes = 0;
  // LabelBatch: use the previous frame's result as a temporal prior.
  bool use_prior = false;
  // Temporal prior: vertices are first looked up within this radius of their position in the
  // previous pose, mm (then confirmed by the rigid fit within the part tolerance).
  double track_radius_mm = 25.0;
  // Temporal prior: the part and marker tolerances of the re-confirmation, in search tolerances.
  // A part re-found within track_radius_mm of its previous pose is no chance match, so its
  // markers may deform beyond what the fit saw (skin motion in poses the fit frames lack).
  double track_tolerance_factor = 2.0;
  // Temporal prior: a part found in the prior and in the prior's prior is looked for where its
  // motion between them carries it (constant velocity, rotation included; PartResult::motion),
  // not where it was: a running foot moves up to 100 mm a frame at 100 Hz.
  bool predict_motion = true;
  // Temporal prior: a part lost for up to this many frames (one marker too few for a frame,
  // dropped by the whole-body check) is still looked for near its predicted pose.
  int track_coast_frames = 3;
  // LabelBatch with use_prior: the prior restarts every prior_chunk frames, so chunks can run in
  // parallel with results independent of the pool size.
  int prior_chunk = 64;
  // LabelBatch with use_prior, offline (a recorded take, not realtime): each chunk is labeled
  // forward and backward and the two merged (MergeDirections), so a part that becomes
  // unambiguous only later (its neighbour comes into view) is labeled from its first frame.
  bool bidirectional = false;
  // Extras need at least this many of their bands checkable (parts found).
  int extra_min_bands = 2;
  // A chosen part's vertices stay unlabeled when a rival candidate (same support) scores within
  // this margin, in units of rms / tolerance; < 0 disables the check.
  double ambiguity_margin = 0.3;
  // A chosen part with no chosen linked neighbour (isolated; tracked from the previous frame
  // counts as corroborated) stays unlabeled unless it has this many observed markers. 3: every
  // found part; 4: no lone triangle (often a congruent cluster elsewhere), fewer right labels too.
  int isolated_min_found = 3;
  // An isolated, untracked part found from exactly three markers (a lone triangle) has only its
  // shape as evidence: it stays unlabeled unless its rms is at most this fraction of the part
  // tolerance (the search accepts a triangle anywhere inside it). >= 1 disables the check.
  double isolated_max_rms = 0.3;
  // ... and at most this many mm: the right triangle fits about as well as noise and skin motion
  // allow, a chance one anywhere inside the tolerance (13-20 mm for a trunk or thigh cluster).
  // Set for the benchmark's 0.5 mm noise: scale it with the labeling system's noise.
  double isolated_max_rms_mm = 3.0;
  // ... but a lone triangle with a partly seen neighbour (partial_neighbours) is held to this many
  // mm instead, unless another part's candidate on two of its points fits better (smaller rms):
  // skin motion takes an edge-of-volume thigh cluster to 3-6 mm, and the joint decides it. The
  // fraction still applies; never stricter than isolated_max_rms_mm; scale it with the noise.
  double isolated_supported_max_rms_mm = 6.0;
  // An isolated part with a partly seen neighbour (two unlabeled points where a linked part's
  // markers must be, too few to find that part: PartialEvidence) wins its ties with rivals that
  // lack such evidence (its turned-round labeling, a congruent cluster). No exemption otherwise.
  bool partial_neighbours = true;
  // The partial evidence's two points must also lie where the link's joints, placed by each
  // hypothesis's pose, put their markers (PartlySeenNeighbour's at_joints): distances alone
  // cannot see a cluster turned round, nor tell a thigh plate from the congruent shank plate.
  bool partial_at_joints = true;
  // An isolated part is also supported when a neighbour with one marker in view is jointed to a
  // found part, its two joints (placed by the two poses) lie as far apart as in its frame and the
  // marker at its distances from both (ChainedNeighbour; joints <= 30 mm loose). A rival it
  // outweighs must lack one of the kinds of evidence the chosen part has.
  bool chain_evidence = true;
  // Temporal prior: a chosen part left ambiguous (a rival within the margin, or a lone triangle
  // held back) that a recent frame labeled unambiguously takes that frame's mapping of its points
  // if each lies where that frame, moved on, put its marker (gate: track_radius_mm and half the
  // smallest marker spacing, so one mapping at most). Which points stays this frame's choice.
  bool continuity = true;
  // ... and, if true, only from a corroborated label: not from a lone triangle (isolated, under
  // 4 markers, not tracked) unless that one was itself continued from a corroborated label. Off:
  // with partial_at_joints, anchoring removed no wrong label on the real takes and cost right ones.
  bool continuity_anchored = false;
  // How many frames continuity remembers a part's last unambiguous labels; the motion of the
  // frame before them is carried on once per frame of the gap (constant velocity). A walking
  // head lost for 4 frames moves some 50 mm, beyond the gate and beyond track_coast_frames.
  int continuity_coast_frames = 6;
  // Continuity across parts: a chosen part left ambiguous, isolated, on points a recent frame gave
  // unambiguously to another part not chosen now, whose one candidate on those points lies where
  // that frame put it: the other part is taken instead, with its labels (ContinueAcrossParts).
  bool continuity_across_parts = true;
  // A linked part the whole-body solution left out (and the prior does not track) is searched
  // again with its tolerances times this factor (1: never), for markers drifted beyond what the
  // fit saw. Kept only if it fits the solution within half its tolerance, a fully labeled
  // neighbour's joints vouch for it and no rival is within ambiguity_margin (AddCorroborated).
  double widen_factor = 1.5;
  // Online adaptation (adapt.h): along a stream (Label() with a prior, LabelBatch's chunks with
  // use_prior), the frames that label parts with no rival widen their link bands and joints
  // towards 3 x their running rms, forgetting over this many frames, never below the fit's nor
  // beyond 2 x it: for motion the fit frames lacked. 0 (off): on the 15 real takes, 25 raised
  // stream correct labels on 9 takes (up to 3.6 %) but cost pyCGM 0.07 % (label_eval.py --sweep).
  double adapt_frames = 0.0;
  // ... and the parts' own vertex, part and edge tolerances up to this many times the fit's
  // (1: fixed). 1: widened, they gained more on some takes (trc_03 stream +6.8 %) but cost pyCGM
  // and nick_freeform up to 1.9 % of their streams' correct labels.
  double adapt_part_factor = 1.0;

  // Weight of the pose priors learned at fit (PartModel::up_kappa, pose_prior.h) in the candidate
  // score, score units (rms / tolerance) per nat: breaks the tie of a symmetric part turned about
  // its axis. 0 (default): priors ignored; on the real takes every weight tried raised some take's
  // wrong labels (docs/labeling.md, appendix), so it is off until the score is one likelihood.
  double pose_prior_weight = 0.0;

  bool IsValid(std::string* why) const;
  void Check() const;  // throws std::invalid_argument naming the field and value
};

struct PartResult {
  bool found = false;
  int num_found = 0;  // observed vertices
  double rms_mm = 0;  // least-squares residual of the observed vertices
  RigidTransform world_from_part;
  int num_candidates = 0;  // confirmed candidates of this part's search
  int triangle_hits = 0;  // matched triangles before confirmation
  bool tracked = false;  // found through the temporal prior
  int num_ambiguous = 0;  // vertices left unlabeled because a rival candidate fits as well
  bool isolated = false;  // none of its linked neighbours was found (and it has links)
  bool widened = false;  // found by the widened search (LabelerOptions::widen_factor)
  // Isolated, with a neighbour seen through two points (LabelerOptions::partial_neighbours;
  // looked for where a solution within the ambiguity margin labels its points otherwise, or
  // where it would relax a lone triangle's cap: isolated_supported_max_rms_mm).
  bool partly_seen_neighbour = false;
  // Ambiguous in this frame alone, labeled as the prior had it (LabelerOptions::continuity).
  bool continued = false;
  // For the next frame's continuity: the pose of the last frame that labeled this part with no
  // vertex ambiguous, continuity_age frames ago (0: this frame; -1: none within
  // LabelerOptions::continuity_coast_frames), and that frame's motion (continuity_has_motion:
  // it had one; see has_motion).
  int continuity_age = -1;
  RigidTransform continuity_pose;
  bool continuity_has_motion = false;
  RigidTransform continuity_motion;
  // Found here and in the prior, unambiguous and through the same observed markers in both: the
  // world-frame motion over that frame, world_from_part = motion * prior's world_from_part.
  // Seen through other markers than in the prior (a pose fitted to another subset is biased by
  // their skin motion), or lost: the prior's motion, carried on.
  bool has_motion = false;
  RigidTransform motion;
  // The temporal prior this frame leaves for the next: trackable parts are looked for first near
  // `predicted` (motion carried on when LabelerOptions::predict_motion, else where the part
  // is). Found parts are trackable unless ambiguous, or a lone triangle not itself tracked; a
  // part lost (not found, or not trackable) keeps its track coasting for up to
  // LabelerOptions::track_coast_frames frames; frames_lost counts them (0: found here).
  bool trackable = false;
  int frames_lost = 0;
  RigidTransform predicted;
};

struct LabelResult {
  std::vector<int> assignment;  // per input row: marker index or -1
  std::vector<int> estimated_markers;  // markers of found parts that were not observed
  std::vector<Eigen::Vector3d> estimated_positions;  // mm, same order
  std::vector<PartResult> parts;
  int64_t nodes = 0;  // work spent (LabelerOptions::max_nodes): search nodes, or combinations
  bool search_complete = true;  // false if the work budget ran out (undecided points left unlabeled)
  bool used_prior = false;  // the prior pruned the search and was kept
  bool parallel_parts = false;  // the part searches ran on the thread pool
  double time_us = 0;  // wall time of this frame inside C++
};

class Labeler {
 public:
  Labeler(BodyModel model, LabelerOptions options);
  ~Labeler();
  Labeler(const Labeler&) = delete;
  Labeler& operator=(const Labeler&) = delete;

  const BodyModel& model() const { return model_; }
  const LabelerOptions& options() const { return options_; }
  const CompiledBody& compiled() const { return body_; }

  // One frame; xyz holds n rows of 3 doubles (mm). prior may be null.
  LabelResult Label(const double* xyz, int n, const LabelResult* prior = nullptr);
  // num_frames frames of n rows each, contiguous. Frames (with use_prior: chunks of prior_chunk
  // frames) run in parallel on the pool; with bidirectional, each chunk also backward.
  std::vector<LabelResult> LabelBatch(const double* xyz, int num_frames, int n);

  // Diagnostics: the candidates of every part in the last Label() call (not LabelBatch), best
  // first, with point indices as input rows.
  struct CandidateInfo {
    std::vector<int> rows;  // per local vertex: input row or -1
    int num_found = 0;
    double rms_mm = 0, score = 0;
  };
  std::vector<std::vector<CandidateInfo>> LastCandidates() const;

  // Offline LabelBatch (LabelerOptions::bidirectional): the merge of a forward and a backward
  // pass over the same frame. Per point the label both agree on, or the one pass that labeled it;
  // two labels, or a marker on two points, leave it unlabeled. Per part the pass that found it
  // unambiguously (forward first); estimates only for markers left unobserved.
  static LabelResult MergeDirections(const LabelResult& fwd, const LabelResult& bwd, int num_markers);

 private:
  struct Workspace;
  LabelResult LabelFrame(const double* xyz, int n, const LabelResult* prior, Workspace* ws, bool parallel_parts);
  // The track fields of *result's parts (PartResult::motion, trackable, predicted), from the
  // prior and this frame's result.
  void UpdateTracks(const LabelResult* prior, LabelResult* result) const;
  bool SolveAndFill(Workspace* ws, const double* pts, int m, const LabelResult* prior, LabelResult* result,
                    bool parallel);
  // Where a recent frame's continuity pose puts the part now (that frame's motion carried on
  // once per frame since, with predict_motion).
  RigidTransform ContinuityPose(const PartResult& before) const;
  // Whether every observed point of candidate c of part p lies within continuity's gate of where
  // `pose` puts its marker.
  bool WhereThePriorPutsIt(const std::vector<CandidateSet>& sets, int p, int c, const RigidTransform& pose,
                           const double* pts) const;
  // Part p isolated in `chosen` and sharing no marker with a chosen part: nothing else depends on
  // how its points are labeled.
  bool FreeOfOthers(const std::vector<CandidateSet>& sets, int p, const std::vector<int>& chosen) const;
  // LabelerOptions::continuity_across_parts (after ContinueFromPrior's own parts).
  void ContinueAcrossParts(Workspace* ws, const double* pts, const LabelResult& prior, BodyChoice* choice);
  // LabelerOptions::widen_factor: the widened search for the parts *choice left out.
  void AddWidenedParts(Workspace* ws, const double* pts, int m, const LabelResult* prior, BodyChoice* choice);
  // LabelerOptions::continuity: ambiguous chosen parts that the prior labeled unambiguously.
  void ContinueFromPrior(Workspace* ws, const double* pts, const LabelResult& prior, BodyChoice* choice);
  // LabelerOptions::adapt_frames: the stream's tolerances into body_, tracked_parts_ and
  // widened_parts_ before a Label() frame (reset to the fit's when prior is null).
  void AdaptTolerances(const LabelResult* prior);

  BodyModel model_;
  LabelerOptions options_;
  CompiledBody body_;
  std::vector<CompiledPart> tracked_parts_;  // body_.parts with track_tolerance_factor applied
  std::vector<CompiledPart> widened_parts_;  // body_.parts with widen_factor applied
  std::unique_ptr<ThreadPool> pool_;
  std::chrono::steady_clock::time_point last_end_;  // Label(): when the previous frame ended
  bool has_last_end_ = false;
  double frame_us_avg_ = -1.0;  // Label(): moving average of the frame time (parallel_min_us)
  bool parallel_now_ = false;
  std::vector<std::unique_ptr<Workspace>> workspaces_;  // one per pool worker
  std::vector<double> continuity_gate_mm_;  // per part
  std::atomic<uint64_t> epoch_{0};  // frames labeled (PartWorkspace::epoch)
  // adapt_frames > 0: the fit's compiled body, the Label() stream's adapter, and for LabelBatch
  // one single-threaded Labeler per pool worker (each chunk a stream of its own).
  CompiledBody fit_body_;
  std::unique_ptr<ToleranceAdapter> adapter_;
  std::vector<std::unique_ptr<Labeler>> stream_labelers_;
};

}  // namespace ptm::label
