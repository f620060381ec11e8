// Online adaptation of the labeler's tolerances to the skin motion a stream shows.
//
// The fit sets every tolerance from the frames it saw. A take whose motion deforms the skin
// more than those frames did (a sprint after a start in the blocks, a pelvis whose markers spread
// by tens of mm) moves markers beyond them and the parts go unlabeled. Along one stream (one
// chain of Label() calls with a prior), the frames where a part was labeled with no rival
// (found, no vertex ambiguous, not continued from the prior, not a lone triangle) update, with
// exponential forgetting over `adapt_frames` frames,
//   - per part and vertex: the mean squared residual r^2 of the marker about the part's fitted
//     pose, r = |x_v - world_from_part * local_v|;
//   - per link band: the mean and the variance of the band's distance;
//   - per joint: the mean squared gap between the joint placed by the two parts' poses.
// A tolerance is then kTolerancePerRms times the running rms (the fit's own rule: 1.25 times the
// 99.9 % point of a 3D Gaussian residual's norm, 2.33 rms), never below the fit's and at most
// max_part_factor (vertex, part, triangle edge) or max_link_factor (joint) times it; a band is
// the fit's widened to mean +- kTolerancePerRms sd, by at most (max_link_factor - 1) of its
// half-width each side. The estimates start at the fit's and are held
// between the fit's and the bound's, so calm frames narrow a widened tolerance back within a
// few `adapt_frames` and a widened one answers at once to a marker that keeps drifting.
// Identical parts (CompiledBody::search_class) pool their estimates: their searches are shared,
// so their tolerances must stay equal.
#pragma once

#include <string>
#include <vector>

#include "ptm/label/body_search.h"
#include "ptm/label/part_search.h"

namespace ptm::label {

struct LabelResult;

struct AdaptOptions {
  // Forgetting time constant of the running estimates, frames (0: no adaptation). 100 frames
  // (0.4-1 s at 100-250 Hz) follow a stride's change of skin motion within a step or two and
  // average a single wrong frame down to 1 %.
  double adapt_frames = 0.0;
  // Upper bound of a part's adapted vertex, part and edge tolerances, in multiples of the fit's
  // (1: they stay the fit's). They open the search to chance matches everywhere, and the
  // temporal prior's track_tolerance_factor applies on top.
  double max_part_factor = 2.0;
  // Upper bound of an adapted joint tolerance and band half-width, in multiples of the fit's:
  // they only gate combinations of parts each found on its own.
  double max_link_factor = 2.0;

  bool IsValid(std::string* why) const;
  void Check() const;  // throws std::invalid_argument naming the field and value
};

// A tolerance is this many times its running rms residual (see above).
constexpr double kTolerancePerRms = 3.0;

// Copies from's tolerances times factor into *to (part, vertex and triangle edge tolerances);
// to must have from's shape (the same part, compiled alike).
void ScalePartTolerances(const CompiledPart& from, double factor, CompiledPart* to);

// The state of one labeling stream.
class ToleranceAdapter {
 public:
  // fit: the body compiled from the fitted model (its tolerances are the lower bounds).
  ToleranceAdapter(const CompiledBody& fit, const AdaptOptions& options);

  // Back to the fit's tolerances (a new stream).
  void Reset();
  // One labeled frame of the stream: xyz the frame's n input rows (mm), result its labels
  // (LabelResult::assignment per input row, the parts' poses).
  void Update(const double* xyz, int n, const LabelResult& result);
  // Whether some tolerance moved by more than 2 % of the fit's since the last Apply().
  bool changed() const { return changed_; }
  // Writes the current tolerances into *body, which must be compiled from the same model as
  // the fit (only tolerances, bands and joint tolerances are written).
  void Apply(CompiledBody* body);

  // Current tolerances, mm (for tests and diagnostics).
  double vertex_tolerance(int part, int vertex) const;
  double part_tolerance(int part) const;
  // Band i of CompiledBody::links[part] and joint i of CompiledBody::joints[part].
  float band_min(int part, int i) const;
  float band_max(int part, int i) const;
  double joint_tolerance(int part, int i) const;
  // Frames that updated some estimate since the last Reset().
  int num_updates() const { return num_updates_; }

 private:
  struct Band {
    double mean, var;
  };
  int Rep(int p) const { return fit_.search_class[p] >= 0 ? fit_.search_class[p] : p; }
  void Recompute();

  const CompiledBody& fit_;
  AdaptOptions options_;
  double alpha_ = 0.0;  // 1 / adapt_frames
  std::vector<std::vector<double>> r2_;  // per part (its class's representative) and vertex, mm^2
  std::vector<std::vector<Band>> band_;  // per part and CompiledBody::links entry
  std::vector<std::vector<double>> gap2_;  // per part and CompiledBody::joints entry, mm^2
  // Current tolerances, mm.
  std::vector<std::vector<float>> vertex_tol_;
  std::vector<float> part_tol_;
  std::vector<std::vector<float>> band_lo_, band_hi_;
  std::vector<std::vector<double>> joint_tol_;
  // Every current tolerance, those last applied and the fit's, flat (changed()).
  std::vector<double> flat_, applied_, fit_flat_;
  std::vector<int> marker_row_;  // Update's scratch: input row of each marker or -1
  std::vector<char> confident_;
  bool changed_ = false;
  int num_updates_ = 0;
};

}  // namespace ptm::label
