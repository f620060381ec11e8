// Whole-body consistency (Kurihara et al. 2002, section 3.1, step 4: the labeling element model).
//
// Given the candidates of every part, choose at most one candidate per part so that
//   - every point is used by at most one marker (a shared joint marker may be used by several
//     parts, but then they must all put it on the same point, or, when one of them only
//     estimates it, within the sum of their tolerances);
//   - every link band between two chosen parts holds (observed or estimated positions), and
//     every joint of a link: the joint point mapped by both parts' fitted poses lies within
//     max(2 tol, tol + 40 mm) (gaps beyond the tolerance itself are scored down);
// maximising the summed candidate score (support = observed markers first, then -rms/tol) plus a
// bonus for every satisfied link between two chosen parts (less than one observed marker, so
// support still comes first; minus small penalties for link distances off their band centres
// and joint gaps). The bonus is what makes a part held in place by its neighbours beat an
// isolated look-alike built from the same points (a penalty alone would favour the isolated one).
// SolveBody() is a depth-first branch and bound: parts with the fewest candidates first,
// candidates best first, "part absent" last, pruned when the score so far plus the best score
// of every remaining part cannot beat the incumbent. SolveBodyExhaustive() is the paper's
// baseline: every combination enumerated and checked.
#pragma once

#include <cstdint>
#include <functional>
#include <limits>
#include <vector>

#include "ptm/label/body_model.h"
#include "ptm/label/compile_body.h"
#include "ptm/label/part_search.h"

namespace ptm::label {

struct BodyChoice {
  std::vector<int> chosen;  // per part: candidate index or -1
  double score = 0;
  int64_t nodes = 0;  // search nodes (or combinations) visited
  bool complete = true;  // false if the node budget ran out (best found so far returned)
  // With near_margin >= 0: the other complete solutions met within near_margin of the best
  // (score, chosen), kept for FindAmbiguities; near_overflow if there were too many to keep.
  double near_margin = -1.0;
  std::vector<std::pair<double, std::vector<int>>> near;
  bool near_overflow = false;
};

// Scratch for the solvers (one per thread).
struct BodyWorkspace {
  std::vector<int> point_count, point_marker, order, chosen, key, depth_of, links_at;
  std::vector<double> suffix_bound;
  // Forward checking (SolveBody's bound): per part, the offset of its candidates in `alive`,
  // its best live candidate and that one's bound term; the candidates using each point; the
  // kills to undo.
  std::vector<int> cand_offset, best_live, point_cands_offset, point_cands;
  std::vector<char> alive, pair_fit;
  std::vector<double> term;
  struct Kill {
    int part, cand, old_best;
    double old_term;
  };
  std::vector<Kill> trail;
  // Whether identical subjects may be exchanged (CompiledBody::subject_swaps): only while no
  // earlier frame tells them apart, i.e. the prior found none of their parts.
  bool subjects_interchangeable = false;
};

// near_margin >= 0 also keeps the solutions within that margin of the best (BodyChoice::near):
// the search then prunes against best - near_margin, which costs a few nodes, and spares
// FindAmbiguities a second search.
BodyChoice SolveBody(const CompiledBody& body, const std::vector<CandidateSet>& sets, int num_points,
                     int64_t max_nodes, BodyWorkspace* ws, double near_margin = -1.0);

// Whether part p has links and none of its linked neighbours corroborates it (chosen: per part,
// a candidate or -1): a neighbour corroborates when it is chosen and every band between them
// holds within its slack (a posture the fit saw, or near it). A neighbour that only a pinning
// joint's wider range admits (CompiledBody::LinkRef::reject_min_mm) is compatible, not evidence.
bool IsIsolated(const CompiledBody& body, const std::vector<CandidateSet>& sets, int p, const std::vector<int>& chosen);

// Evidence for a chosen part none of whose linked neighbours was found (isolated): a neighbour
// seen through only two markers, too few to be found. A lone near-isosceles thigh cluster at the
// edge of the volume fits its turned-round labeling almost as well as the right one, and a thigh
// plate fits the congruent shank plate; two unlabeled points where the pelvis's or the shank's
// markers must be (their own distance, and every link band to the part's observed markers, in
// range) tell the hypotheses apart.
struct PartialEvidence {
  const double* pts = nullptr;  // the num_points points, xyz (mm)
  // The two points must also lie where the link's joints put their markers
  // (PartlySeenNeighbour's at_joints).
  bool at_joints = false;
  // ChainedNeighbour (with pts) counts as evidence too.
  bool chain = false;
  // Per part: the kinds of evidence (kEvidencePartlySeen, kEvidenceChained; 0: none, or not
  // weighed) of the chosen candidate of a part the chosen solution leaves isolated
  // (WeighPartialEvidence). A rival outweighed must lack one of them.
  std::vector<char> supported;
};
// PartialEvidence::supported's kinds: a partly seen neighbour (PartlySeenNeighbour), a neighbour
// seen through the joint chain (ChainedNeighbour, with PartialEvidence::chain), and two partly
// seen neighbours (with kEvidencePartlySeen). A rival seen by one neighbour lacks the third kind
// and is outweighed by a candidate seen by two: constraintTest's right shank plate, a rectangle,
// turned end over end puts its knee joint near the ankle and has the thigh's two markers where a
// foot's may be; the right way round it has the thigh's and the foot's.
constexpr char kEvidencePartlySeen = 1, kEvidenceChained = 2, kEvidenceTwoNeighbours = 4;

// How many linked neighbours q (0: none) candidate c of part p has that are not chosen
// (chosen[q] < 0) and whose markers a and b (each with at least one link band to an observed
// vertex of the candidate) two free points (point_count 0, not the candidate's) match: |u - w|
// within q's a-b distance plus the two vertex tolerances, every band from the candidate's
// observed vertices to a (to b) within [min_mm, max_mm] at u (at w).
//
// at_joints: and, for every joint of the p-q link, each point at its marker's distance from the
// joint (that distance in q's frame, +- the joint's and the marker's tolerances), the joint placed
// by candidate c's pose. The joint is fixed in both frames, so this holds however the parts bend,
// and it tells apart what distances between markers cannot: congruent clusters mounted
// differently about the joint (a thigh plate fitted by the shank's), a cluster turned round.
int PartlySeenNeighbour(const CompiledBody& body, const std::vector<CandidateSet>& sets, int p, int c,
                        const double* pts, int num_points, const std::vector<int>& point_count,
                        const std::vector<int>& chosen, bool at_joints = false);

// Whether candidate c of part p has a linked neighbour q that is not chosen, itself jointed to a
// chosen part r (r != p), such that the two joints of q lie as far apart as they do in q's frame
// (within the sum of the two joints' tolerances): the p-q joint placed by candidate c's pose,
// the q-r joint by r's; with pts, also a free point (point_count 0, not the candidate's) where
// one of q's markers can be, at its distances from both joints (+- the joint's and the marker's
// tolerances). q is then seen through the chain p-q-r with one of its markers in view, and a
// cluster turned round, which moves its joint, breaks the chain (walking2's lone left thigh
// beside its found foot: 0.3-1.7 mm off the right way round, 365-375 mm turned round). Without
// the point the chain alone let chance triangles through (walking2: one foot on a shank marker
// with the thigh found, +1-2 wrong labels in 3 of 60 runs; with it none). Joints looser than
// max_joint_tolerance_mm (kPinningJointMm) are not used.
bool ChainedNeighbour(const CompiledBody& body, const std::vector<CandidateSet>& sets, int p, int c,
                      const std::vector<int>& chosen, double max_joint_tolerance_mm = 30.0,
                      const double* pts = nullptr, int num_points = 0, const std::vector<int>* point_count = nullptr);

// Whether a candidate of another part than p, on at least two of the points of candidate c of p,
// has a smaller rms residual: the points are then better explained otherwise (walking2's thigh
// plate on the shank's three markers at 4.8 mm, the shank's own candidate at 0.9 mm), and a lone
// triangle on them gets no looser cap (LabelerOptions::isolated_supported_max_rms_mm).
bool AnotherPartFitsBetter(const CompiledBody& body, const std::vector<CandidateSet>& sets, int p, int c);

// Call after SolveBody (before FindAmbiguities): sets evidence->supported for every chosen part
// isolated in *choice whose points some solution within `margin` labels otherwise, and for the
// isolated parts marked in `also` (a lone triangle whose cap the evidence would relax:
// LabelerOptions::isolated_supported_max_rms_mm); the others need no evidence (0). An isolated
// part among them takes, instead of its chosen candidate, the one other of its candidates (if
// exactly one) that scores within `margin` of it, fits the rest of the solution and has every
// kind of evidence the chosen one has and another (choice->score is left as it was).
void WeighPartialEvidence(const CompiledBody& body, const std::vector<CandidateSet>& sets, int num_points,
                          double margin, BodyChoice* choice, BodyWorkspace* ws, PartialEvidence* evidence,
                          const std::vector<char>* also = nullptr);

// Adds to *choice, for part p (not chosen), the candidate of sets[p] that fits the chosen
// solution as the whole-body check wants (its points free or the same shared markers, the bands
// to chosen parts within their slack) and has a chosen linked neighbour whose link has a joint
// and whose joints all hold within their own tolerance (not the search's wider gate); the best
// one, unless another
// one passing scores within `margin` of it. Updates choice->chosen and choice->score; returns
// whether one was added. For candidates the search did not consider (LabelerOptions::widen_factor).
// trusted (per part; null: every chosen part): the neighbours that may corroborate. Candidates
// with an rms residual above max_rms_mm are not considered. A link corroborates only through a
// joint of at most max_joint_tolerance_mm: one wider pins nothing (pyCGM's pelvis-shank link
// spans the unmarked thigh, and its fitted joint is 146-203 mm loose).
bool AddCorroborated(const CompiledBody& body, const std::vector<CandidateSet>& sets, int num_points, int p,
                     double margin, BodyChoice* choice, BodyWorkspace* ws, const std::vector<char>* trusted = nullptr,
                     double max_rms_mm = std::numeric_limits<double>::infinity(),
                     double max_joint_tolerance_mm = std::numeric_limits<double>::infinity());

// Marks, per chosen part, the vertices whose label is ambiguous: some whole-body solution scoring
// within `margin` of the chosen one (units of rms / tolerance; support and link bonuses count as
// in SolveBody) labels the vertex's point differently (another mapping of the part, another part on the same points, or
// a whole chain of parts swapped, such as a left leg taken for the right one when the pelvis is
// not seen). Such vertices should be left unlabeled (a wrong label is worse than none).
// Call right after SolveBody() with the same workspace; if SolveBody kept the near solutions
// (near_margin >= margin, no overflow), they are used instead of another search.
// ambiguous[p][v] = 1 for those vertices.
// With evidence (from WeighPartialEvidence): a chosen isolated part with a partly seen neighbour is not
// made ambiguous by a solution that gives its points to no part, or only to parts that are
// isolated there and have no partly seen neighbour themselves (the evidence breaks the tie).
// Returns false when max_nodes ran out before every solution within the margin was visited (the
// marks are then incomplete: see MarkUndecided); *nodes: the nodes it searched.
bool FindAmbiguities(const CompiledBody& body, const std::vector<CandidateSet>& sets, int num_points,
                     const BodyChoice& choice, double margin, int64_t max_nodes, BodyWorkspace* ws,
                     std::vector<std::vector<char>>* ambiguous, PartialEvidence* evidence = nullptr,
                     int64_t* nodes = nullptr);

// For a search cut short by its work budget (no proof that no rival is within the margin): marks
// every vertex of the chosen solution whose point some other candidate of any part gives another
// marker, or some other candidate of its own part leaves out. A vertex left unmarked has one
// reading in every hypothesis that labels its point, whichever the full search would have chosen.
void MarkUndecided(const CompiledBody& body, const std::vector<CandidateSet>& sets, const BodyChoice& choice,
                   std::vector<std::vector<char>>* ambiguous);

// A thread pool for the exhaustive searches: run(n, fn) calls fn(task, worker) for every task in
// [0, n), worker in [0, ws->size()), and returns when all are done (ThreadPool::ParallelFor).
struct ParallelRun {
  std::function<void(int, const std::function<void(int, int)>&)> run;
  std::vector<BodyWorkspace>* ws = nullptr;  // one per worker
};

// With `parallel`, the combinations are enumerated in chunks on its workers. The result is the
// serial one exactly: each chunk keeps the combinations that beat every earlier one of the chunk
// (no other can become the best, whatever came before it), and those are replayed in order.
BodyChoice SolveBodyExhaustive(const CompiledBody& body, const std::vector<CandidateSet>& sets, int num_points,
                               int64_t max_combinations, BodyWorkspace* ws, const ParallelRun* parallel = nullptr);

// FindAmbiguities for the reference method: the same test over every combination. Both exhaustive
// functions take interchangeable parts (symmetry_class) in increasing key order, as SolveBody does.
void FindAmbiguitiesExhaustive(const CompiledBody& body, const std::vector<CandidateSet>& sets, int num_points,
                               const BodyChoice& choice, double margin, int64_t max_combinations, BodyWorkspace* ws,
                               std::vector<std::vector<char>>* ambiguous, PartialEvidence* evidence = nullptr,
                               const ParallelRun* parallel = nullptr);

}  // namespace ptm::label
