// GenICam cameras (GigE Vision, USB3 Vision) through Aravis, the open GenICam stack.
//
// One GenicamCamera owns one device and one acquisition thread. The thread opens the camera by
// its Aravis id, configures it (Mono8, ROI, exposure, gain, then either a free-running frame rate
// or a hardware/software trigger), pops the buffers Aravis fills and hands complete frames to
// Grab() through a small queue. When the device is lost (Aravis' "control-lost" signal, or
// frames stop arriving, or buffers keep failing) the thread closes it and tries to reopen it
// every `reconnect_every_ms` on its own; the cameras of a studio never wait on each other.
//
// Timestamps: the camera's own timestamp of each frame (arv_buffer_get_timestamp, ns on the
// camera's clock; on PTP cameras the IEEE 1588 clock) is mapped to the host steady clock by
// ClockMapper, a running estimate of offset = host arrival - camera time (see below).
//
// Counters: `lost` frames are gaps in the camera's frame ids (frames the camera sent that never
// became a buffer here: underruns, whole frames dropped), `incomplete` are buffers Aravis returned
// with a status other than ARV_BUFFER_STATUS_SUCCESS (timeout, missing packets, size mismatch,
// ...), `overflow` are complete frames dropped because the caller did not Grab() them in time.
//
// Ids starting with "Fake_" (Aravis' in-process fake interface, e.g. "Fake_1": 512x512 Mono8
// test pattern) enable that interface; every open of "Fake_1" is its own independent camera.
#pragma once

#include <atomic>
#include <condition_variable>
#include <cstdint>
#include <deque>
#include <functional>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "ptm/camera/genicam_options.h"

namespace ptm::camera {

// Running estimate of the offset from a camera clock to the host steady clock:
//   offset_k = min(arrival_k - camera_k, offset_{k-1} + drift * (camera_k - camera_{k-1}))
// The lowest arrival delay seen is the closest to the true offset (queueing only adds delay);
// the slack `drift` (default 200 ppm, above any crystal's) lets the estimate follow a camera
// clock that runs slow. Mapped times never exceed the arrival time of their frame.
class ClockMapper {
 public:
  explicit ClockMapper(double max_drift = 2e-4) : max_drift_(max_drift) {}
  // Adds a frame and returns its camera time mapped to the host steady clock, ns.
  int64_t Map(int64_t camera_ns, int64_t arrival_ns);
  void Reset() { have_ = false; }
  int64_t offset_ns() const { return offset_ns_; }

 private:
  double max_drift_;
  bool have_ = false;
  int64_t offset_ns_ = 0;
  int64_t last_camera_ns_ = 0;
};

struct GenicamFrame {
  uint64_t frame_id = 0;        // the camera's frame id
  int64_t camera_ns = 0;        // the camera's timestamp (its clock)
  int64_t timestamp_ns = 0;     // camera_ns mapped to the host steady clock
  int64_t arrival_ns = 0;       // host steady clock: first packet of the frame received
  double exposure_us = 0.0;     // exposure in effect (camera_ns marks the frame start)
  int width = 0, height = 0;    // Mono8, stride = width
  std::shared_ptr<const std::vector<uint8_t>> pixels;
};

struct GenicamCounters {
  int64_t frames = 0;       // complete frames received
  int64_t lost = 0;         // gaps in the frame ids
  int64_t incomplete = 0;   // buffers with a non-success status
  int64_t overflow = 0;     // complete frames dropped because Grab() fell behind
  int64_t reconnects = 0;   // successful reopens after a loss
  int64_t open_failures = 0;  // failed reopen attempts
};

class GenicamCamera {
 public:
  enum class State { kStreaming, kReconnecting, kStopped };

  // Opens and configures the camera and starts acquisition; nullptr and *why (naming the camera
  // id and what to fix) when it cannot be opened or configured.
  static std::unique_ptr<GenicamCamera> Open(const GenicamOptions& options, std::string* why);
  ~GenicamCamera();  // stops acquisition and closes the device
  GenicamCamera(const GenicamCamera&) = delete;
  GenicamCamera& operator=(const GenicamCamera&) = delete;

  // The oldest frame not yet taken, waiting up to timeout_ms; false if none came. Never throws.
  bool Grab(int timeout_ms, GenicamFrame* frame);
  // Fires a software trigger (trigger_source "Software"); false and *why otherwise.
  bool SoftwareTrigger(std::string* why);

  // Aravis' in-process fake cameras only (ids "Fake_..."): `pattern` draws each frame (Mono8
  // pixels, width x height, stride = width; the frame's id) instead of the fake's ramp, on the
  // fake's stream thread, from a frame soon after the call on and again after a reconnect. For
  // tests that need marker images through the real acquisition path; what `pattern` uses must
  // outlive the camera. False and *why for other cameras.
  using FakePattern = std::function<void(uint8_t* pixels, int width, int height, uint64_t frame_id)>;
  bool SetFakePattern(FakePattern pattern, std::string* why);

  State state() const { return state_.load(); }
  GenicamCounters counters() const;
  // What happened to the device last (lost, reopen failures), "" if nothing; for status lines.
  std::string last_error() const;
  const GenicamOptions& options() const { return options_; }
  // Sensor geometry in effect after configuration.
  int width() const { return width_; }
  int height() const { return height_; }

 private:
  struct Device;
  explicit GenicamCamera(const GenicamOptions& options);
  bool OpenDevice(std::string* why);  // acquisition thread (and Open) only
  void CloseDevice();
  void Run();
  void Lost(const std::string& what);
  void TrackId(uint64_t id);  // counts frame-id gaps as lost; with mu_ held
  bool ApplyFakePattern(std::string* why);  // with dev_mu_ held

  GenicamOptions options_;
  std::mutex dev_mu_;  // guards replacing dev_ (written by the acquisition thread only)
  std::unique_ptr<Device> dev_;
  std::shared_ptr<FakePattern> pattern_;  // guarded by dev_mu_; outlives the device using it
  std::atomic<bool> fake_pattern_{false};
  int width_ = 0, height_ = 0;
  double exposure_us_ = 0.0;
  ClockMapper clock_;
  bool have_id_ = false;
  uint64_t last_id_ = 0;
  int consecutive_failures_ = 0;
  int64_t last_frame_ns_ = 0;

  std::atomic<State> state_{State::kStreaming};
  std::atomic<bool> stop_{false};
  mutable std::mutex mu_;  // guards queue_, counters_, last_error_
  std::condition_variable cv_;
  std::deque<GenicamFrame> queue_;
  GenicamCounters counters_;
  std::string last_error_;
  std::thread thread_;
};

}  // namespace ptm::camera
