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

enum class Method {
  kFast,  // sorted distance table, range queries, branch-and-bound whole-body search
  kReference,  // the paper as written: linear table scans, exhaustive combination
};

struct LabelerOptions {
  // Pool size including the calling thread; <= 0: hardware concurrency.
  int num_threads = 1;
  // Label() with num_threads > 1: the part searches go to the pool only while the recent frames
  // (a moving average) take at least this long, us, and come back to back (within
  // pool_spin_us of the previous one). On 2 cores, frames back to back, forced onto the pool:
  // 0.8-1.3x on walking2's 23 us and pyCGM's 35 us frames, 1.1-1.5x on the other takes' 80-330
  // us ones. Frames 3.8 ms apart (262 fps): 0.75-1.0x even at 330 us, so those stay serial
  // (tools/bench/label_threads.py). 0: the pool for every frame whatever the timing. Labels are
  // the same either way.
  double parallel_min_us = 60.0;
  // After a parallel loop the pool's workers spin this long, us, before they sleep: a frame
  // that comes sooner starts on them at once instead of waiting for a wake-up (5-50 us on a VM,
  // more than a light frame's whole search). Costs up to this much of a core per worker per
  // loop. 0: workers sleep at once (and adaptive Label() stays serial).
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
  // Branch-and-bound node budget (fast) or combination budget (reference) per frame.
  int64_t max_nodes = 1000000;
  // LabelBatch: use the previous frame's result as a temporal prior.
  bool use_prior = false;
  // Temporal prior: vertices are first looked up within this radius of their position in the
  // previous pose, mm (then confirmed by the rigid fit within the part tolerance).
  double track_radius_mm = 25.0;
  // Temporal prior: the part and marker tolerances of the re-confirmation, in search tolerances.
  // A part re-found within track_radius_mm of its previous pose is no chance match, so its
  // markers may deform beyond what the fit saw (skin motion in poses the fit frames lack): 2
  // raised the stream's findable labels on all five real takes and lowered its wrong labels.
  double track_tolerance_factor = 2.0;
  // Temporal prior: a part found in the prior and in the prior's own prior is looked for where
  // its motion between those two frames carries it next (constant velocity, rotation included;
  // PartResult::motion), not where it was. A running foot moves up to 100 mm per frame at
  // 100 Hz, four times track_radius_mm: on the real takes, 23 % of marker steps of
  // dataWithNaNs (running, 100 Hz) and 2.4 % of constraintTest's exceed 25 mm, and 0.07 % and
  // 0.03 % miss their constant-velocity prediction by that much.
  bool predict_motion = true;
  // Temporal prior: a part lost for up to this many frames (one marker too few for a frame,
  // dropped by the whole-body check) is still looked for near its predicted pose.
  int track_coast_frames = 3;
  // LabelBatch with use_prior: the prior restarts every prior_chunk frames, so chunks can run in
  // parallel with results independent of the pool size.
  int prior_chunk = 64;
  // LabelBatch with use_prior, offline (a recorded take, not realtime): each chunk is labeled
  // forward and backward (the prior then comes from the next frame) and the two are merged. A
  // part that only becomes unambiguous later (a lone near-symmetric cluster whose neighbour
  // comes into view) is then labeled from its first frame. Merge, per input point: the label
  // both passes agree on, or the one pass that labeled it; two different labels leave it
  // unlabeled, and so does a marker given to two points. Per part, the pass that found it
  // unambiguously (forward first); estimates only for markers left unobserved.
  bool bidirectional = false;
  // Extras need at least this many of their bands checkable (parts found).
  int extra_min_bands = 2;
  // A chosen part's vertices stay unlabeled when a rival candidate (same support) scores within
  // this margin, in units of rms / tolerance; < 0 disables the check.
  double ambiguity_margin = 0.3;
  // A chosen part with no chosen linked neighbour (isolated: nothing corroborates it; a part
  // tracked from the previous frame counts as corroborated) keeps its vertices unlabeled unless
  // it has at least this many observed markers. 3 labels every found
  // part; 4 leaves isolated single triangles unlabeled, which on real takes removes nearly every
  // wrong label (a lone 3-marker match is often a congruent cluster of another segment, or a
  // triangle of unrelated points) at the price of those parts' correct labels.
  int isolated_min_found = 3;
  // An isolated part found from exactly three markers (a lone triangle, not tracked) has only
  // its own shape as evidence: its vertices stay unlabeled unless its rms residual is at most
  // this fraction of the part tolerance (the search accepts a triangle anywhere inside the
  // tolerance). In the five real takes labeled as streams, 346 lone triangles were labeled
  // right and 37 wrong (a chance triangle of other segments' markers); above 0.3 lay 4 of the
  // right ones and 22 of the wrong. >= 1 disables the check.
  double isolated_max_rms = 0.3;
  // ... and at most this many mm. A lone triangle of the right part fits about as well as the
  // system's noise and the part's skin motion allow; a chance triangle fits anywhere inside the
  // tolerance, which for a trunk or a thigh cluster is 13-20 mm. On the five real takes (with
  // the benchmark's 0.5 mm noise), of the lone triangles within 0.3 of their tolerance, 675
  // were right and 19 wrong per frame (338 and 14 as streams); also within 3 mm, 614 and 6 (319
  // and 2). Scale it with the labeling system's noise.
  double isolated_max_rms_mm = 3.0;
  // ... but a lone triangle with a partly seen neighbour (partial_neighbours, below: two
  // unlabeled points where a linked part's markers must be, with partial_at_joints at the joints
  // its pose places) is held to this many mm instead, unless a candidate of another part on two
  // of its points fits better (a smaller rms: walking2's left thigh plate on the shank's three
  // markers at 4.8 mm, where the shank's own candidate fits at 0.9 mm; the one wrong label this
  // rule was tried without). The fraction above still applies. Where a thigh cluster is alone at
  // the edge of the volume, skin motion takes its right triangle to 3-6 mm (walking2), and what
  // tells it from its turned-round labeling is the joint, not the fit: the shank's two visible
  // markers lie 1-10 mm off their distance from the knee the right way round, 417-505 mm turned
  // round. On the five real takes (seeds 0-2; per frame, stream, reversed and offline) findable
  // rose by up to 0.52 % per frame (walking2) and 0.21 % (dataWithNaNs), as streams by up to
  // 0.14 % (walking2), with no wrong label more in the 60 runs; with the evidence weighed also
  // for the lone triangles this cap concerns, not only for parts a rival solution contests
  // (WeighPartialEvidence's `also`), by up to 0.48 % more per frame (constraintTest), again with
  // none. Never stricter than isolated_max_rms_mm (the larger applies). Only a partly seen
  // neighbour relaxes the cap: the chained one (chain_evidence) too added a wrong label
  // (walking2 per frame, seed 2). Scale it with the labeling system's noise, as
  // isolated_max_rms_mm.
  double isolated_supported_max_rms_mm = 6.0;
  // An isolated part (above) with a partly seen neighbour: two unlabeled points where a linked
  // part's markers must be (their own distance and every link band in range), too few for that
  // part to be found (PartialEvidence). That breaks its ties with rival solutions that have no
  // such evidence for its points (its turned-round labeling, a congruent cluster of another
  // segment). It is no exemption from the isolated rules above: exempted, the five real takes
  // gained up to 0.8 % findable labels, but wrong labels rose (walking2 per frame 0.23 -> 0.33 %,
  // pyCGM's stream 0 -> 0.08 %).
  bool partial_neighbours = true;
  // The partial evidence's two points must also lie where the link's joints put their markers
  // (PartlySeenNeighbour's at_joints): distances between markers cannot tell a thigh plate
  // from the congruent shank plate fitted to it, nor see a cluster turned round, and the joint
  // placed by each hypothesis's pose can. On the real takes (seeds 0-2) findable rose by up to
  // 0.4 % per frame and 0.25 % as a stream, and wrong labels fell (walking2's reversed stream
  // 0.067 -> 0.017 %, seed 1's stream 0.146 -> 0.097 %), with one exception: walking2 per
  // frame, seed 0, 0.216 -> 0.232 % (one label more).
  bool partial_at_joints = true;
  // An isolated part is also supported (as by a partly seen neighbour) when a neighbour with one
  // marker in view is jointed to a found part and the two joints of that neighbour lie as far
  // apart as they do in its frame, the part's joint placed by its pose, the other by the found
  // part's, the marker at its distances from both (ChainedNeighbour; joints at most 30 mm
  // loose). A rival the evidence outweighs must lack one of the kinds the chosen part has (a
  // partly seen neighbour, a chained one). On the five real takes (seeds 0-2), per frame
  // findable rose by up to 1.0 % (pyCGM, its feet and forearms) and 0.37 % (walking2), walking2's
  // stream 98.92 -> 99.24 % (offline 99.32 -> 99.63 %, seed 0), with no wrong label more in 60 runs
  // (five takes, seeds 0-2, per frame, stream, reversed and offline).
  bool chain_evidence = true;
  // Temporal prior: a chosen part left ambiguous (a rival solution within the margin labels its
  // points otherwise, or a lone triangle the isolated rules hold back) that a recent frame (this
  // one's prior, or up to continuity_coast_frames before it while the part was lost or
  // ambiguous) labeled with no vertex ambiguous takes the mapping of its points whose every
  // observed point lies where that frame put its marker, moved on as the part moved over the
  // frame before it (within track_radius_mm and half the part's smallest marker spacing, so at
  // most one mapping agrees): the same points, the same labels, a few mm on. Which points the
  // part is on stays this frame's own choice; the prior only settles what this frame cannot.
  // Applied after the isolated rules, so a lone triangle they hold back is labeled too.
  bool continuity = true;
  // ... and, if true, only from a corroborated label: not from a lone triangle (isolated, under
  // 4 markers, not tracked) unless that one was itself continued from a corroborated label. A
  // lone triangle labeled through a partly seen neighbour can be a chance match, and continued
  // it stays wrong while it stays alone: on walking2's time-reversed streams (seed 0), with the
  // partial evidence judged by distances alone (partial_at_joints = false), wrong labels went
  // 4 -> 16 unanchored, 4 -> 4 anchored. With the joint check (the default) that chance match
  // is gone, and unanchored adds no wrong label on the five takes (seeds 0-2; forward,
  // time-reversed and offline) while walking2's stream gains 0.3-0.75 % findable (offline
  // 0.4-0.75 %). So false by default; true for the cautious.
  bool continuity_anchored = false;
  // How many frames continuity (above) remembers a part's last unambiguous labels. The motion
  // of the frame before those labels is carried on once per frame of the gap (constant
  // velocity, as tracking predicts; none if that frame had no motion). A walking subject's
  // head lost for 4 frames (two markers in view) moves some 50 mm: without the motion carried
  // on, outside the gate; remembered for only 3 frames (track_coast_frames), forgotten. Either
  // alone changed nothing on the five real takes; the two together raised walking2's stream by
  // 0.48 % (seed 2: its lone head, 3 of 4 markers, whose turned-round labeling fits better),
  // with no wrong label more in 60 runs (five takes, seeds 0-2; per frame, stream, reversed,
  // offline). 10 frames gave the same labels.
  int continuity_coast_frames = 6;
  // Continuity across parts: a chosen part left ambiguous, isolated, on points a recent frame
  // gave (unambiguously) to another part that is not chosen now, whose candidate on those same
  // points lies where that frame put it (one such candidate only): the other part is taken
  // instead, with its labels (ContinueAcrossParts).
  bool continuity_across_parts = true;
  // A linked part the whole-body solution left out is searched again, after it, with its part,
  // marker and edge tolerances times this factor (1: never): a marker that drifts beyond what
  // the fit frames showed (walking2's T10 moves 6.5 mm from its fitted place late in the take,
  // its tolerance 4.35 mm) leaves the part unfound however clearly it is seen. The search looks
  // only among the points where a corroborating joint could hold, and a widened candidate fills
  // its part only where it fits the solution (free points, bands), its rms is within half the
  // part's tolerance, a chosen, fully labeled linked neighbour corroborates it (every joint of
  // that link, itself at most 50 mm loose, within its own tolerance, not the search's wider
  // gate), and no other widened candidate is as good within ambiguity_margin (AddCorroborated).
  // Not for parts the prior still tracks. The solution and its ambiguities are weighed without
  // them. On the five real takes (seeds 0-2) findable rose per frame by up to 1.7 % (walking2)
  // and 0.5 % (dataWithNaNs), as streams by up to 0.77 % (walking2), offline by up to 0.43 %,
  // and no wrong label was added in any of the 60 runs.
  double widen_factor = 1.5;

  bool IsValid(std::string* why) const;
  void Check() const;  // throws std::invalid_argument naming the field and value
};

// Sets the LabelerOptions field named `key` (its C++ name) from a number: bools from 0 or 1, ints
// from whole numbers. False, with *why naming the key (and the known ones), otherwise. The
// ranges are Check()'s. For options set by name (the studio's --label-option).
bool SetLabelerOption(LabelerOptions* options, const std::string& key, double value, std::string* why);
std::vector<std::string> LabelerOptionNames();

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
  int64_t nodes = 0;  // whole-body search nodes (or combinations)
  bool search_complete = true;  // false if the node budget ran out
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

  // Offline LabelBatch: the merge of a forward and a backward pass over the same frame (see
  // LabelerOptions::bidirectional).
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
  bool FreeOfOthers(int p, const std::vector<int>& chosen) const;
  // LabelerOptions::continuity_across_parts (after ContinueFromPrior's own parts).
  void ContinueAcrossParts(Workspace* ws, const double* pts, const LabelResult& prior, BodyChoice* choice);
  // LabelerOptions::widen_factor: the widened search for the parts *choice left out.
  void AddWidenedParts(Workspace* ws, const double* pts, int m, const LabelResult* prior, BodyChoice* choice);
  // LabelerOptions::continuity: ambiguous chosen parts that the prior labeled unambiguously.
  void ContinueFromPrior(Workspace* ws, const double* pts, const LabelResult& prior, BodyChoice* choice);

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
};

}  // namespace ptm::label
