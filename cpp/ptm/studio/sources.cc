#include "ptm/studio/sources.h"

#include <algorithm>
#include <chrono>
#include <thread>

#include <opencv2/videoio.hpp>
#include <opencv2/imgproc.hpp>

#include "ptm/studio/latency.h"

namespace ptm::studio {

namespace {
void SleepUntilNs(int64_t t_ns) {
  const int64_t now = NowNs();
  if (t_ns > now) std::this_thread::sleep_for(std::chrono::nanoseconds(t_ns - now));
}
}  // namespace

std::vector<std::string> FrameSource::TakeMessages() {
  std::lock_guard<std::mutex> lock(messages_mu_);
  std::vector<std::string> out;
  out.swap(messages_);
  return out;
}

void FrameSource::Message(const std::string& m) {
  std::lock_guard<std::mutex> lock(messages_mu_);
  messages_.push_back(m);
}

// ---------------------------------------------------------------------------------------------

SimStudioSource::SimStudioSource(std::unique_ptr<sim::SimStudio> studio, std::vector<double> motion,
                                 int num_markers, bool paced, int64_t max_frames,
                                 SourceFaults faults)
    : studio_(std::move(studio)),
      motion_(std::move(motion)),
      num_markers_(num_markers),
      num_motion_frames_(num_markers > 0 ? static_cast<int>(motion_.size() / (3 * num_markers)) : 0),
      paced_(paced),
      max_frames_(max_frames),
      faults_(faults) {
  if (num_motion_frames_ <= 0) throw std::invalid_argument("simulated source: empty motion");
}

std::string SimStudioSource::Describe() const {
  return "simulated studio (" + std::to_string(num_cameras()) + " cameras, " +
         std::to_string(num_markers_) + " markers, " + std::to_string(num_motion_frames_) +
         " motion frames" + (paced_ ? ", paced" : ", unpaced") + ")";
}

bool SimStudioSource::Next(SourceFrame* f) {
  if (stop_ || (max_frames_ > 0 && next_frame_ >= max_frames_)) return false;
  const int64_t k = next_frame_++;
  const int64_t m = k % num_motion_frames_;
  PointsX3 pts(num_markers_, 3);
  std::copy_n(motion_.data() + m * 3 * num_markers_, 3 * num_markers_, pts.data());
  if (paced_) {
    if (k == 0) start_wall_ns_ = NowNs();
    SleepUntilNs(start_wall_ns_ + studio_->FrameTimestampNs(k));
  }
  auto images = std::make_shared<std::vector<uint8_t>>();
  auto truth = std::make_shared<sim::FrameTruth>();
  f->encoder.assign(num_cameras(), {});
  int64_t exposure_wall_ns = 0;
  {
    std::lock_guard<std::mutex> lock(mu_);
    if (external_) {
      // The exposure is now; the heads are drawn at their pose at this instant, however late the
      // reading of the angles comes (a preempted source thread).
      exposure_wall_ns = NowNs();
      if (strobe_) strobe_(k, exposure_wall_ns, std::llround(1e9 / frame_rate_hz()));
      if (render_delay_hook_) render_delay_hook_(k, exposure_wall_ns);
      const int64_t t_k = studio_->FrameTimestampNs(k);
      for (int c = 0; c < num_cameras(); ++c) {
        double pan, tilt;
        if (external_(c, exposure_wall_ns, &pan, &tilt)) {
          studio_->unit(c).Reset(pan, tilt, t_k);
        } else {
          ++stale_head_frames_;
        }
      }
    }
    log_.clear();
    studio_->RenderFrame(k, pts, nullptr, nullptr, images.get(), truth.get(), &log_);
  }
  if (!external_)
    for (const auto& s : log_)
      f->encoder.at(s.camera).push_back({s.timestamp_ns, s.pan_rad, s.tilt_rad});
  f->frame_index = k;
  f->timestamp_ns = external_ ? exposure_wall_ns : truth->timestamp_ns;
  f->available_ns = NowNs();
  f->truth = truth;
  f->images.assign(num_cameras(), CameraImage{});
  size_t offset = 0;
  for (int c = 0; c < num_cameras(); ++c) {
    const auto& in = studio_->camera(c).intrinsics();
    CameraImage& im = f->images[c];
    im.width = in.width;
    im.height = in.height;
    im.stride = in.width;
    im.data = images->data() + offset;
    im.storage = images;
    im.ok = true;
    offset += static_cast<size_t>(in.width) * in.height;
  }
  if (faults_.stop_camera >= 0 && faults_.stop_camera < num_cameras() &&
      k >= faults_.stop_after_frames) {
    f->images[faults_.stop_camera] = CameraImage{};
    if (!announced_stop_) {
      announced_stop_ = true;
      Message("camera " + studio_->camera(faults_.stop_camera).id() +
              " stopped delivering images at frame " + std::to_string(k) +
              "; continuing with the others");
    }
  }
  return true;
}

void SimStudioSource::DrainSamples(int, std::vector<EncoderSampleRecord>*) {
  // The simulated encoders are latched with the frames (SourceFrame::encoder).
}

void SimStudioSource::Command(int c, double pan, double tilt) {
  std::lock_guard<std::mutex> lock(mu_);
  studio_->SetTarget(c, pan, tilt);
}

// ---------------------------------------------------------------------------------------------

MemoryReplaySource::MemoryReplaySource(std::vector<Frame> frames, int width, int height,
                                       double rate, bool paced, int64_t max_frames, double late_ms,
                                       SourceFaults faults)
    : frames_(std::move(frames)),
      width_(width),
      height_(height),
      num_cameras_(frames_.empty() ? 0 : static_cast<int>(frames_[0].images.size())),
      rate_(rate),
      paced_(paced),
      max_frames_(max_frames),
      late_ms_(late_ms),
      faults_(faults) {
  if (frames_.empty()) throw std::invalid_argument("replay source: no frames");
  period_ns_ = static_cast<int64_t>(1e9 / rate_ + 0.5);
  loop_span_ns_ = period_ns_ * static_cast<int64_t>(frames_.size());
  camera_progress_.assign(num_cameras_, 0);
}

MemoryReplaySource::~MemoryReplaySource() { RequestStop(); }

void MemoryReplaySource::RequestStop() {
  stop_ = true;
  cv_.notify_all();
  for (auto& t : threads_)
    if (t.joinable()) t.join();
  threads_.clear();
}

std::string MemoryReplaySource::Describe() const {
  return "replay from memory (" + std::to_string(num_cameras_) + " cameras, " +
         std::to_string(frames_.size()) + " frames" + (paced_ ? ", paced" : ", as fast as possible") +
         ")";
}

void MemoryReplaySource::CameraLoop(int c) {
  const int64_t window = 4;  // frames a camera may run ahead of the assembler (unpaced)
  for (int64_t k = 0; !stop_ && (max_frames_ <= 0 || k < max_frames_); ++k) {
    if (paced_) {
      int64_t due = start_ns_ + k * period_ns_;
      if (c == faults_.late_camera && faults_.late_every > 0 && k % faults_.late_every == 0)
        due += static_cast<int64_t>(faults_.late_ms * 1e6);
      SleepUntilNs(due);
    } else {
      std::unique_lock<std::mutex> lock(mu_);
      cv_.wait(lock, [&] { return stop_ || k < next_emit_ + window; });
      if (c == faults_.late_camera && faults_.late_every > 0 && k % faults_.late_every == 0) {
        lock.unlock();
        std::this_thread::sleep_for(std::chrono::nanoseconds(static_cast<int64_t>(faults_.late_ms * 1e6)));
      }
    }
    if (c == faults_.late_camera && faults_.late_every > 0 && k % faults_.late_every == 0) {
      std::unique_lock<std::mutex> lock(mu_);
      cv_.wait(lock, [&] { return stop_ || next_emit_ > k; });  // late, however busy the machine
    }
    if (stop_) break;
    const Frame& fr = frames_[k % frames_.size()];
    if (c == faults_.stop_camera && k >= faults_.stop_after_frames) continue;
    if (!fr.images[c]) continue;
    std::lock_guard<std::mutex> lock(mu_);
    if (k < next_emit_) continue;  // that frame was already assembled without this camera
    Pending& p = pending_[k];
    if (p.arrived.empty()) p.arrived.assign(num_cameras_, 0);
    if (!p.arrived[c]) {
      p.arrived[c] = 1;
      ++p.count;
    }
    camera_progress_[c] = k + 1;
    cv_.notify_all();
  }
}

bool MemoryReplaySource::Next(SourceFrame* f) {
  if (!started_) {
    started_ = true;
    start_ns_ = NowNs();
    for (int c = 0; c < num_cameras_; ++c) threads_.emplace_back([this, c] { CameraLoop(c); });
  }
  const int64_t k = next_emit_;
  if (stop_ || (max_frames_ > 0 && k >= max_frames_)) return false;
  const Frame& fr = frames_[k % frames_.size()];
  int expected = 0;
  for (int c = 0; c < num_cameras_; ++c)
    if (fr.images[c] && !(c == faults_.stop_camera && k >= faults_.stop_after_frames)) ++expected;
  std::unique_lock<std::mutex> lock(mu_);
  // The late bound: counted from when the frame was due (paced) or from its first camera.
  int64_t deadline = paced_ ? start_ns_ + k * period_ns_ + static_cast<int64_t>(late_ms_ * 1e6) : 0;
  while (!stop_) {
    auto it = pending_.find(k);
    const int have = it == pending_.end() ? 0 : it->second.count;
    if (have >= expected) break;
    if (!paced_ && have > 0 && deadline == 0) deadline = NowNs() + static_cast<int64_t>(late_ms_ * 1e6);
    const int64_t now = NowNs();
    if (deadline > 0 && now >= deadline) break;
    const int64_t wait_ns = deadline > 0 ? deadline - now : 1'000'000;
    cv_.wait_for(lock, std::chrono::nanoseconds(wait_ns));
  }
  if (stop_) return false;
  Pending p;
  if (auto it = pending_.find(k); it != pending_.end()) {
    p = std::move(it->second);
    pending_.erase(it);
  }
  if (p.arrived.empty()) p.arrived.assign(num_cameras_, 0);
  next_emit_ = k + 1;
  cv_.notify_all();
  lock.unlock();
  const int64_t loop = k / static_cast<int64_t>(frames_.size());
  const int64_t shift = loop * loop_span_ns_;
  f->encoder.assign(num_cameras_, {});
  for (int c = 0; c < num_cameras_; ++c)
    for (auto e : fr.encoder[c]) {
      e.timestamp_ns += shift;
      f->encoder[c].push_back(e);
    }
  f->frame_index = k;
  f->timestamp_ns = fr.timestamp_ns + shift;
  f->available_ns = NowNs();
  f->truth = fr.truth;
  f->images.assign(num_cameras_, CameraImage{});
  for (int c = 0; c < num_cameras_; ++c) {
    CameraImage& im = f->images[c];
    if (!fr.images[c]) continue;
    im.width = width_;
    im.height = height_;
    im.stride = width_;
    if (p.arrived[c]) {
      im.ok = true;
      im.data = fr.images[c]->data();
      im.storage = fr.images[c];
    } else {
      im.late = !(c == faults_.stop_camera && k >= faults_.stop_after_frames);
    }
  }
  return true;
}

void MemoryReplaySource::DrainSamples(int, std::vector<EncoderSampleRecord>*) {
  // Recorded encoder samples come with the frames (SourceFrame::encoder).
}

// ---------------------------------------------------------------------------------------------

namespace {
class V4l2Source : public FrameSource {
 public:
  V4l2Source(std::vector<std::unique_ptr<cv::VideoCapture>> caps, std::vector<std::string> names,
             double rate)
      : caps_(std::move(caps)), names_(std::move(names)), rate_(rate), failed_(caps_.size(), 0) {}
  int num_cameras() const override { return static_cast<int>(caps_.size()); }
  double frame_rate_hz() const override { return rate_; }
  std::string Describe() const override {
    return "live cameras (" + std::to_string(caps_.size()) + " V4L2 devices)";
  }
  bool Next(SourceFrame* f) override {
    if (stop_) return false;
    // Grab all first (as close together as the driver allows), then decode.
    const int64_t t = NowNs();
    for (size_t c = 0; c < caps_.size(); ++c)
      if (!failed_[c] && !caps_[c]->grab()) Fail(c, "stopped delivering frames");
    f->frame_index = next_++;
    f->timestamp_ns = t;
    f->images.assign(caps_.size(), CameraImage{});
    int live = 0;
    for (size_t c = 0; c < caps_.size(); ++c) {
      if (failed_[c]) continue;
      cv::Mat raw, gray;
      if (!caps_[c]->retrieve(raw) || raw.empty()) {
        Fail(c, "returned an empty frame");
        continue;
      }
      if (raw.channels() == 3) cv::cvtColor(raw, gray, cv::COLOR_BGR2GRAY);
      else gray = raw;
      auto buf = std::make_shared<std::vector<uint8_t>>(gray.total());
      for (int y = 0; y < gray.rows; ++y)
        std::copy_n(gray.ptr<uint8_t>(y), gray.cols, buf->data() + y * gray.cols);
      CameraImage& im = f->images[c];
      im.ok = true;
      im.width = gray.cols;
      im.height = gray.rows;
      im.stride = gray.cols;
      im.data = buf->data();
      im.storage = buf;
      ++live;
    }
    f->available_ns = NowNs();
    return live > 0;
  }

 private:
  void Fail(size_t c, const std::string& what) {
    failed_[c] = 1;
    Message("camera " + names_[c] + " " + what + "; continuing with the others");
  }
  std::vector<std::unique_ptr<cv::VideoCapture>> caps_;
  std::vector<std::string> names_;
  double rate_;
  std::vector<char> failed_;
  int64_t next_ = 0;
};
}  // namespace

std::unique_ptr<FrameSource> MakeV4l2Source(const std::vector<std::string>& devices, double rate,
                                            std::string* why) {
  std::vector<std::unique_ptr<cv::VideoCapture>> caps;
  for (const auto& d : devices) {
    auto cap = std::make_unique<cv::VideoCapture>(d, cv::CAP_V4L2);
    if (!cap->isOpened()) {
      *why = "camera device " + d + " cannot be opened (is it connected, and readable by this user?)";
      return nullptr;
    }
    cap->set(cv::CAP_PROP_FPS, rate);
    caps.push_back(std::move(cap));
  }
  return std::make_unique<V4l2Source>(std::move(caps), devices, rate);
}

}  // namespace ptm::studio
