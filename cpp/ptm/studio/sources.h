// Frame sources behind one interface (the simulated studio rendering live, replay of recorded
// image sequences from memory, live cameras through OpenCV VideoCapture), and the head systems
// that own the pan-tilt heads' encoders and commands.
#pragma once

#include <atomic>
#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "ptm/geometry/camera.h"
#include "ptm/sim/studio.h"
#include "ptm/studio/frame_record.h"

namespace ptm::studio {

struct CameraImage {
  bool ok = false;        // false: no image this frame (camera stopped or errored)
  bool late = false;      // arrived after the late-frame bound (left out)
  const uint8_t* data = nullptr;
  int width = 0, height = 0;
  std::ptrdiff_t stride = 0;
  std::shared_ptr<const std::vector<uint8_t>> storage;  // keeps `data` alive
};

struct SourceFrame {
  int64_t frame_index = 0;
  int64_t timestamp_ns = 0;  // mid-exposure, in the head system's clock
  int64_t available_ns = 0;  // steady clock: last camera image available
  std::vector<CameraImage> images;
  // Encoder samples per camera taken since the previous frame, when the source owns the encoders
  // (simulation, replay); live head systems deliver theirs through HeadSystem::DrainSamples.
  std::vector<std::vector<EncoderSampleRecord>> encoder;
  std::shared_ptr<const sim::FrameTruth> truth;  // simulated sources only
};

class FrameSource {
 public:
  virtual ~FrameSource() = default;
  virtual int num_cameras() const = 0;
  virtual double frame_rate_hz() const = 0;
  // The next frame; false at the end of the source or after RequestStop().
  virtual bool Next(SourceFrame* frame) = 0;
  virtual void RequestStop() { stop_ = true; }
  virtual std::string Describe() const = 0;
  // Messages about cameras that stopped or errored (drained by the caller).
  std::vector<std::string> TakeMessages();

 protected:
  void Message(const std::string& m);
  std::atomic<bool> stop_{false};
  std::mutex messages_mu_;
  std::vector<std::string> messages_;
};

// A head's angles at one frame's exposure from its driver's position latch.
enum class LatchedPose {
  kPending,  // not read yet
  kOk,       // the encoder values captured on the frame's strobe
  kMissed,   // no value for this frame (not captured, off the edge count): use the polled samples
  kFailed,   // the read failed (the driver timed out, the link is down): the pose is unknown
};

// The pan-tilt heads: encoder samples in, commands out.
class HeadSystem {
 public:
  virtual ~HeadSystem() = default;
  virtual int num_heads() const = 0;
  // Encoder samples of head c received since the previous call that did not come with the
  // frames (SourceFrame::encoder), appended to *out.
  virtual void DrainSamples(int c, std::vector<EncoderSampleRecord>* out) = 0;
  virtual void Command(int c, double pan_rad, double tilt_rad) = 0;
  // "ok" or what is wrong (shown on the status line): the link ("unknown", "reconnecting") or,
  // with the link up, the driver ("disabled", "alarm", ...).
  virtual std::string State(int c) const = 0;
  // Head c's driver is answering (its encoder samples keep coming), so the pipeline may wait,
  // boundedly, for its sample after an exposure. False while its link is down or it has stopped
  // answering: the pipeline does not wait for it (its camera is left out, pose unknown, as soon
  // as its samples are too old to extrapolate from).
  virtual bool Responsive(int c) const { return true; }
  // Head c follows commands (link up, driver enabled, no alarm): the tracker may aim it.
  virtual bool Aimable(int c) const { return true; }
  // Head c's driver latches its encoders on the camera's strobe (a position latch with an edge
  // counter in its register map): the pipeline takes the pose at the exposure from it.
  virtual bool Latches(int c) const { return false; }
  // The source delivered frame `frame_index`, exposed at `exposure_ns` (this system's clock),
  // frames `period_ns` apart: the heads that latch read their latch for it, asynchronously.
  virtual void RequestLatch(int64_t frame_index, int64_t exposure_ns, int64_t period_ns) {}
  // Head c's latched angles for that frame (kPending until read).
  virtual LatchedPose Latched(int c, int64_t frame_index, double* pan_rad, double* tilt_rad) {
    return LatchedPose::kMissed;
  }
  // Sleeps up to timeout_ns, less if a latch read comes in meanwhile (the pipeline's wait).
  virtual void WaitForLatch(int64_t timeout_ns) {
    std::this_thread::sleep_for(std::chrono::nanoseconds(timeout_ns));
  }
  virtual int64_t fault_count() const { return 0; }
  // Hold position, then disable.
  virtual void Shutdown() {}
};

// Fault injection for tests and demos of the simulated source.
struct SourceFaults {
  int stop_camera = -1;          // this camera delivers no images ...
  int64_t stop_after_frames = 0; // ... from this many frames into the run on
  int late_camera = -1;          // this camera's images are delayed by late_ms ...
  double late_ms = 0.0;          // ... every late_every-th frame (replay: and at least until the
  int late_every = 0;            // frame was assembled without it, so it is late whatever the load)
};

// The simulated studio rendering live, and its heads (in-process motor models).
class SimStudioSource : public FrameSource, public HeadSystem {
 public:
  // motion: (num_frames * num_markers * 3) positions in mm at the frame rate, NaN = missing;
  // `loop` replays the motion from the start when it ends.
  SimStudioSource(std::unique_ptr<sim::SimStudio> studio, std::vector<double> motion,
                  int num_markers, bool paced, int64_t max_frames, SourceFaults faults = {});

  int num_cameras() const override { return studio_->num_cameras(); }
  double frame_rate_hz() const override { return studio_->options().frame_rate_hz; }
  bool Next(SourceFrame* frame) override;
  std::string Describe() const override;

  int num_heads() const override { return studio_->num_cameras(); }
  void DrainSamples(int c, std::vector<EncoderSampleRecord>* out) override;
  void Command(int c, double pan_rad, double tilt_rad) override;
  std::string State(int c) const override { return "ok"; }

  int num_motion_frames() const { return num_motion_frames_; }

  // Renders with the head angles `angles(camera, t_ns, &pan, &tilt)` gives at each frame's
  // exposure time t_ns (the motors of simulated Modbus drivers) instead of the studio's own
  // motors; frame timestamps are then on the steady clock like the drivers' encoder samples
  // (paced sources only). Commands must go to the drivers, not to this source.
  using ExternalHeads = std::function<bool(int camera, int64_t t_ns, double* pan_rad, double* tilt_rad)>;
  void SetExternalHeads(ExternalHeads angles) { external_ = std::move(angles); }
  // With external heads: called with the frame index, the exposure time t_ns and the frame
  // period as each frame is exposed, before its images exist (the cameras' trigger: their strobe
  // output wired to the drivers' latch input).
  using Strobe = std::function<void(int64_t frame_index, int64_t t_ns, int64_t period_ns)>;
  void SetStrobe(Strobe strobe) { strobe_ = std::move(strobe); }
  // Testing: called with the frame index and exposure time after the exposure time is taken and
  // before the heads are read (to stand for a starved source thread).
  void SetRenderDelayHook(std::function<void(int64_t, int64_t)> hook) {
    render_delay_hook_ = std::move(hook);
  }
  // Camera-frames whose head angles could not be had at the exposure time (drawn at the last).
  int64_t stale_head_frames() const { return stale_head_frames_; }

 private:
  ExternalHeads external_;
  Strobe strobe_;
  std::function<void(int64_t, int64_t)> render_delay_hook_;
  std::atomic<int64_t> stale_head_frames_{0};
  std::unique_ptr<sim::SimStudio> studio_;
  std::vector<double> motion_;
  int num_markers_;
  int num_motion_frames_;
  bool paced_;
  int64_t max_frames_;
  SourceFaults faults_;
  int64_t next_frame_ = 0;
  int64_t start_wall_ns_ = 0;
  std::mutex mu_;  // guards studio_ (render vs commands)
  std::vector<sim::EncoderSample> log_;
  bool announced_stop_ = false;
};

// Replay of image sequences held in memory (a recording of `ptmocap simulate`, or pre-rendered
// frames for the realtime benchmark): paced at the recorded rate or as fast as possible; loops
// over the frames until max_frames. Each camera is delivered by its own thread, so a camera that
// falls behind is really late and is left out by the frame assembler after `late_ms`.
class MemoryReplaySource : public FrameSource, public HeadSystem {
 public:
  struct Frame {
    int64_t timestamp_ns = 0;
    std::vector<std::shared_ptr<const std::vector<uint8_t>>> images;  // per camera (may be null)
    std::vector<std::vector<EncoderSampleRecord>> encoder;            // per camera
    std::shared_ptr<const sim::FrameTruth> truth;
  };
  MemoryReplaySource(std::vector<Frame> frames, int width, int height, double frame_rate_hz,
                     bool paced, int64_t max_frames, double late_ms, SourceFaults faults = {});
  ~MemoryReplaySource() override;

  int num_cameras() const override { return num_cameras_; }
  double frame_rate_hz() const override { return rate_; }
  bool Next(SourceFrame* frame) override;
  void RequestStop() override;
  std::string Describe() const override;

  int num_heads() const override { return num_cameras_; }
  void DrainSamples(int c, std::vector<EncoderSampleRecord>* out) override;
  void Command(int, double, double) override {}  // recorded heads cannot be moved
  std::string State(int) const override { return "replay"; }

 private:
  void CameraLoop(int c);

  std::vector<Frame> frames_;
  int width_, height_, num_cameras_;
  double rate_;
  bool paced_;
  int64_t max_frames_;
  double late_ms_;
  SourceFaults faults_;
  int64_t start_ns_ = 0;
  int64_t period_ns_ = 0;
  int64_t loop_span_ns_ = 0;
  // Assembly by frame number.
  std::mutex mu_;
  std::condition_variable cv_;
  struct Pending {
    std::vector<char> arrived;
    int count = 0;
  };
  std::map<int64_t, Pending> pending_;
  std::vector<int64_t> camera_progress_;  // next frame each camera will deliver
  int64_t next_emit_ = 0;
  std::vector<std::thread> threads_;
  bool started_ = false;
};

// Live cameras through OpenCV's VideoCapture (V4L2 devices); mono 8-bit. Heads fixed at the
// configured angles unless a hardware head system is attached.
std::unique_ptr<FrameSource> MakeV4l2Source(const std::vector<std::string>& devices,
                                            double frame_rate_hz, std::string* why);

}  // namespace ptm::studio
