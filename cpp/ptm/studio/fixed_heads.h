// Cameras without a pan-tilt head (no motor driver) beside, or instead of, moving ones. A fixed
// camera keeps the pose of its calibrated model at its home angles: its frames are posed by an
// encoder sample at their own exposure time that FixedPoseSource adds (so the pipeline neither
// waits nor interpolates for them), and FixedHeads answers for its head (nothing to poll or
// command) while handing the moving heads to their own head system.
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "ptm/studio/sources.h"

namespace ptm::studio {

// The angles of one camera: fixed at (pan_rad, tilt_rad), or moving (its head system's).
struct FixedPose {
  bool fixed = false;
  double pan_rad = 0.0, tilt_rad = 0.0;
};

// `source`'s frames with each fixed camera's angles as an encoder sample at the frame's
// exposure time. Does not own `source` (its messages and description stay the caller's).
class FixedPoseSource : public FrameSource {
 public:
  FixedPoseSource(FrameSource* source, std::vector<FixedPose> poses);
  int num_cameras() const override { return source_->num_cameras(); }
  double frame_rate_hz() const override { return source_->frame_rate_hz(); }
  bool Next(SourceFrame* frame) override;
  void RequestStop() override { source_->RequestStop(); }
  std::string Describe() const override { return source_->Describe(); }

 private:
  FrameSource* source_;
  std::vector<FixedPose> poses_;
};

// The heads of a studio whose cameras `poses` says are fixed: those are never polled, waited for,
// aimed or latched; camera c of the others is head moving_index(c) of `moving` (which may be
// null when every camera is fixed; not owned).
class FixedHeads : public HeadSystem {
 public:
  FixedHeads(std::vector<FixedPose> poses, HeadSystem* moving);
  // The moving heads' index of camera c, -1 for a fixed camera.
  int moving_index(int c) const { return index_[static_cast<size_t>(c)]; }

  int num_heads() const override { return static_cast<int>(index_.size()); }
  void DrainSamples(int c, std::vector<EncoderSampleRecord>* out) override;
  void Command(int c, double pan_rad, double tilt_rad) override;
  std::string State(int c) const override;
  bool Responsive(int c) const override;
  bool Aimable(int c) const override;
  bool Latches(int c) const override;
  void RequestLatch(int64_t frame_index, int64_t exposure_ns, int64_t period_ns) override;
  LatchedPose Latched(int c, int64_t frame_index, double* pan_rad, double* tilt_rad) override;
  int64_t fault_count() const override { return moving_ ? moving_->fault_count() : 0; }
  void Shutdown() override;

 private:
  std::vector<int> index_;
  HeadSystem* moving_;
};

}  // namespace ptm::studio
