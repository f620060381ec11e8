#include "ptm/studio/fixed_heads.h"

#include <stdexcept>
#include <utility>

namespace ptm::studio {

FixedPoseSource::FixedPoseSource(FrameSource* source, std::vector<FixedPose> poses)
    : source_(source), poses_(std::move(poses)) {
  if (static_cast<int>(poses_.size()) != source_->num_cameras())
    throw std::invalid_argument("FixedPoseSource: " + std::to_string(poses_.size()) + " poses for " +
                                std::to_string(source_->num_cameras()) + " cameras");
}

bool FixedPoseSource::Next(SourceFrame* frame) {
  if (!source_->Next(frame)) return false;
  if (frame->encoder.size() < poses_.size()) frame->encoder.resize(poses_.size());
  for (size_t c = 0; c < poses_.size(); ++c)
    if (poses_[c].fixed) frame->encoder[c] = {{frame->timestamp_ns, poses_[c].pan_rad, poses_[c].tilt_rad}};
  return true;
}

FixedHeads::FixedHeads(std::vector<FixedPose> poses, HeadSystem* moving) : moving_(moving) {
  int next = 0;
  for (const auto& p : poses) index_.push_back(p.fixed ? -1 : next++);
  if (next > 0 && (!moving_ || moving_->num_heads() != next))
    throw std::invalid_argument("FixedHeads: " + std::to_string(next) + " moving cameras, " +
                                std::to_string(moving_ ? moving_->num_heads() : 0) + " heads");
}

void FixedHeads::DrainSamples(int c, std::vector<EncoderSampleRecord>* out) {
  if (moving_index(c) >= 0) moving_->DrainSamples(moving_index(c), out);
}

void FixedHeads::Command(int c, double pan_rad, double tilt_rad) {
  if (moving_index(c) >= 0) moving_->Command(moving_index(c), pan_rad, tilt_rad);
}

std::string FixedHeads::State(int c) const {
  return moving_index(c) >= 0 ? moving_->State(moving_index(c)) : "ok";
}

bool FixedHeads::Responsive(int c) const {
  return moving_index(c) >= 0 ? moving_->Responsive(moving_index(c)) : false;
}

bool FixedHeads::Aimable(int c) const { return moving_index(c) >= 0 && moving_->Aimable(moving_index(c)); }

bool FixedHeads::Latches(int c) const { return moving_index(c) >= 0 && moving_->Latches(moving_index(c)); }

void FixedHeads::RequestLatch(int64_t frame_index, int64_t exposure_ns, int64_t period_ns) {
  if (moving_) moving_->RequestLatch(frame_index, exposure_ns, period_ns);
}

LatchedPose FixedHeads::Latched(int c, int64_t frame_index, double* pan_rad, double* tilt_rad) {
  return moving_index(c) >= 0 ? moving_->Latched(moving_index(c), frame_index, pan_rad, tilt_rad)
                              : LatchedPose::kMissed;
}

void FixedHeads::Shutdown() {
  if (moving_) moving_->Shutdown();
}

}  // namespace ptm::studio
