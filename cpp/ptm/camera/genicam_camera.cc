#include "ptm/camera/genicam_camera.h"

#include <arv.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <mutex>

namespace ptm::camera {
namespace {

int64_t SteadyNs() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(
             std::chrono::steady_clock::now().time_since_epoch())
      .count();
}
int64_t RealNs() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(
             std::chrono::system_clock::now().time_since_epoch())
      .count();
}

std::string Num(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%g", v);
  return buf;
}

// Takes the error's message and clears it.
std::string Take(GError** err) {
  std::string m = (err && *err) ? (*err)->message : "unknown error";
  g_clear_error(err);
  return m;
}

void EnableFakeInterfaceOnce() {
  static std::once_flag once;
  std::call_once(once, [] { arv_enable_interface("Fake"); });
}

// Aravis' fake camera calls this to fill a buffer; `data` is the GenicamCamera::FakePattern.
void FillFromPattern(ArvBuffer* buffer, void* data, guint32, guint32, ArvPixelFormat format) {
  if (!buffer || !data || format != ARV_PIXEL_FORMAT_MONO_8) return;
  size_t size = 0;
  // The data size reads 0 while the fake fills; it checked the buffer holds width x height.
  auto* pixels = static_cast<uint8_t*>(const_cast<void*>(arv_buffer_get_data(buffer, &size)));
  const int w = arv_buffer_get_image_width(buffer), h = arv_buffer_get_image_height(buffer);
  if (!pixels || w <= 0 || h <= 0) return;
  (*static_cast<GenicamCamera::FakePattern*>(data))(pixels, w, h, arv_buffer_get_frame_id(buffer));
}

void OnControlLost(ArvDevice*, gpointer flag) {
  static_cast<std::atomic<bool>*>(flag)->store(true);
}

}  // namespace

int64_t ClockMapper::Map(int64_t camera_ns, int64_t arrival_ns) {
  const int64_t d = arrival_ns - camera_ns;
  if (!have_ || camera_ns < last_camera_ns_) {  // first frame, or the camera clock was reset
    offset_ns_ = d;
    have_ = true;
  } else {
    const int64_t slack = static_cast<int64_t>(max_drift_ * static_cast<double>(camera_ns - last_camera_ns_));
    offset_ns_ = std::min(d, offset_ns_ + slack);
  }
  last_camera_ns_ = camera_ns;
  return camera_ns + offset_ns_;
}

// ---------------------------------------------------------------------------------------------

struct GenicamCamera::Device {
  ArvCamera* camera = nullptr;
  ArvStream* stream = nullptr;
  gulong lost_handler = 0;
  std::atomic<bool> control_lost{false};
  ~Device() {
    if (camera) {
      GError* err = nullptr;
      arv_camera_stop_acquisition(camera, &err);
      g_clear_error(&err);
    }
    if (stream) g_object_unref(stream);  // stops the stream thread, frees the buffers
    if (camera) {
      if (lost_handler) g_signal_handler_disconnect(arv_camera_get_device(camera), lost_handler);
      g_object_unref(camera);
    }
  }
};

GenicamCamera::GenicamCamera(const GenicamOptions& options) : options_(options) {}

std::unique_ptr<GenicamCamera> GenicamCamera::Open(const GenicamOptions& options, std::string* why) {
  std::string local;
  if (!why) why = &local;
  if (options.id.empty()) {
    *why = "camera <no id>: id is empty (give the Aravis device id, e.g. Fake_1; arv-tool-0.8 lists them)";
    return nullptr;
  }
  if (!options.Check(why)) return nullptr;
  std::unique_ptr<GenicamCamera> cam(new GenicamCamera(options));
  if (!cam->OpenDevice(why)) return nullptr;
  cam->thread_ = std::thread([c = cam.get()] { c->Run(); });
  return cam;
}

GenicamCamera::~GenicamCamera() {
  stop_ = true;
  cv_.notify_all();
  if (thread_.joinable()) thread_.join();
  CloseDevice();
}

bool GenicamCamera::OpenDevice(std::string* why) {
  const GenicamOptions& o = options_;
  const std::string who = "camera " + o.id + ": ";
  if (o.id.rfind("Fake_", 0) == 0) EnableFakeInterfaceOnce();
  GError* err = nullptr;
  auto dev = std::make_unique<Device>();
  dev->camera = arv_camera_new(o.id.c_str(), &err);
  if (!dev->camera) {
    *why = who + "cannot be opened (" + Take(&err) +
           "); check it is connected and powered, the id matches `arv-tool-0.8` output, and no "
           "other program holds it";
    return false;
  }
  ArvCamera* c = dev->camera;
  auto failed = [&](const std::string& what) {
    *why = who + what + ": " + Take(&err);
    return false;
  };

  arv_camera_set_pixel_format(c, ARV_PIXEL_FORMAT_MONO_8, &err);
  if (err) return failed("cannot set PixelFormat Mono8 (ptmocap needs 8-bit mono)");

  int x = 0, y = 0, w = 0, h = 0;
  arv_camera_get_region(c, &x, &y, &w, &h, &err);
  if (err) return failed("cannot read the image region");
  const int want_w = o.width_px > 0 ? o.width_px : w;
  const int want_h = o.height_px > 0 ? o.height_px : h;
  int wmin = 0, wmax = 0, hmin = 0, hmax = 0;
  arv_camera_get_width_bounds(c, &wmin, &wmax, &err);
  g_clear_error(&err);
  arv_camera_get_height_bounds(c, &hmin, &hmax, &err);
  g_clear_error(&err);
  if (wmax > 0 && (want_w < wmin || want_w > wmax))
    return (*why = who + "width_px " + std::to_string(want_w) + " outside the camera's " +
                   std::to_string(wmin) + ".." + std::to_string(wmax)), false;
  if (hmax > 0 && (want_h < hmin || want_h > hmax))
    return (*why = who + "height_px " + std::to_string(want_h) + " outside the camera's " +
                   std::to_string(hmin) + ".." + std::to_string(hmax)), false;
  const bool offsets = arv_camera_is_region_offset_available(c, &err);
  g_clear_error(&err);
  if (!offsets && (o.offset_x_px || o.offset_y_px))
    return (*why = who + "has no ROI offsets; set offset_x_px/offset_y_px to 0"), false;
  arv_camera_set_region(c, offsets ? o.offset_x_px : -1, offsets ? o.offset_y_px : -1, want_w,
                        want_h, &err);
  if (err) return failed("cannot set the ROI " + std::to_string(want_w) + "x" + std::to_string(want_h) +
                         "+" + std::to_string(o.offset_x_px) + "+" + std::to_string(o.offset_y_px) +
                         " (check width/height/offsets against the sensor size and increments)");

  if (o.exposure_us > 0) {
    if (arv_camera_is_exposure_auto_available(c, nullptr))
      arv_camera_set_exposure_time_auto(c, ARV_AUTO_OFF, nullptr);
    double lo = 0, hi = 0;
    arv_camera_get_exposure_time_bounds(c, &lo, &hi, &err);
    g_clear_error(&err);
    if (hi > 0 && (o.exposure_us < lo || o.exposure_us > hi))
      return (*why = who + "exposure_us " + Num(o.exposure_us) + " outside the camera's " + Num(lo) +
                     ".." + Num(hi) + " us"), false;
    arv_camera_set_exposure_time(c, o.exposure_us, &err);
    if (err) return failed("cannot set exposure_us " + Num(o.exposure_us));
  }
  if (o.gain_db >= 0) {
    if (arv_camera_is_gain_auto_available(c, nullptr)) arv_camera_set_gain_auto(c, ARV_AUTO_OFF, nullptr);
    double lo = 0, hi = 0;
    arv_camera_get_gain_bounds(c, &lo, &hi, &err);
    g_clear_error(&err);
    if (hi > lo && (o.gain_db < lo || o.gain_db > hi))
      return (*why = who + "gain_db " + Num(o.gain_db) + " outside the camera's " + Num(lo) + ".." +
                     Num(hi)), false;
    arv_camera_set_gain(c, o.gain_db, &err);
    if (err) return failed("cannot set gain_db " + Num(o.gain_db));
  }
  if (!o.trigger_source.empty()) {
    arv_camera_set_trigger(c, o.trigger_source.c_str(), &err);
    if (err) return failed("cannot set trigger_source '" + o.trigger_source +
                           "' (the camera's TriggerSource entries name the valid ones)");
  } else {
    arv_camera_clear_triggers(c, &err);  // free running, whatever the last user left
    g_clear_error(&err);
    if (o.frame_rate_hz > 0) {
      double lo = 0, hi = 0;
      arv_camera_get_frame_rate_bounds(c, &lo, &hi, &err);
      g_clear_error(&err);
      if (hi > 0 && (o.frame_rate_hz < lo || o.frame_rate_hz > hi))
        return (*why = who + "frame_rate_hz " + Num(o.frame_rate_hz) + " outside the camera's " +
                       Num(lo) + ".." + Num(hi) + " (at this ROI and exposure)"), false;
      arv_camera_set_frame_rate(c, o.frame_rate_hz, &err);
      if (err) return failed("cannot set frame_rate_hz " + Num(o.frame_rate_hz));
    }
  }
  if (o.ptp) {
    const char* feature = nullptr;
    for (const char* f : {"PtpEnable", "GevIEEE1588"})
      if (arv_camera_is_feature_available(c, f, nullptr)) { feature = f; break; }
    if (!feature)
      return (*why = who + "has no PTP (neither PtpEnable nor GevIEEE1588); set ptp: false"), false;
    arv_camera_set_boolean(c, feature, TRUE, &err);
    if (err) return failed(std::string("cannot enable PTP (") + feature + ")");
  }

  arv_camera_get_region(c, &x, &y, &width_, &height_, &err);
  if (err) return failed("cannot read back the image region");
  exposure_us_ = arv_camera_get_exposure_time(c, &err);
  g_clear_error(&err);

  if (arv_camera_is_gv_device(c)) {
    // Aravis receives GVSP through a packet socket on the interface the camera was found on when
    // it may; a camera on loopback (the fake GigE camera) is never seen there: plain sockets.
    GSocketAddress* addr = arv_gv_device_get_device_address(ARV_GV_DEVICE(arv_camera_get_device(c)));
    if (addr && G_IS_INET_SOCKET_ADDRESS(addr) &&
        g_inet_address_get_is_loopback(g_inet_socket_address_get_address(G_INET_SOCKET_ADDRESS(addr))))
      arv_camera_gv_set_stream_options(c, ARV_GV_STREAM_OPTION_PACKET_SOCKET_DISABLED);
  }
  dev->lost_handler = g_signal_connect(arv_camera_get_device(c), "control-lost",
                                       G_CALLBACK(OnControlLost), &dev->control_lost);
  dev->stream = arv_camera_create_stream(c, nullptr, nullptr, &err);
  if (!dev->stream) return failed("cannot open its stream channel (another program streaming?)");
  const guint payload = arv_camera_get_payload(c, &err);
  if (err) return failed("cannot read the payload size");
  for (int i = 0; i < o.num_buffers; ++i) arv_stream_push_buffer(dev->stream, arv_buffer_new_allocate(payload));
  arv_camera_start_acquisition(c, &err);
  if (err) return failed("cannot start acquisition");

  {
    std::lock_guard<std::mutex> lock(dev_mu_);
    dev_ = std::move(dev);
    if (pattern_) ApplyFakePattern(nullptr);  // a fake again: SetFakePattern checked the id
  }
  clock_.Reset();
  have_id_ = false;
  consecutive_failures_ = 0;
  last_frame_ns_ = SteadyNs();
  state_ = State::kStreaming;
  return true;
}

void GenicamCamera::CloseDevice() {
  std::unique_ptr<Device> dev;
  {
    std::lock_guard<std::mutex> lock(dev_mu_);
    dev = std::move(dev_);
  }
  dev.reset();  // outside the lock: closing a lost GigE device can take a while
}

void GenicamCamera::Lost(const std::string& what) {
  {
    std::lock_guard<std::mutex> lock(mu_);
    last_error_ = "camera " + options_.id + " " + what + "; reconnecting every " +
                  std::to_string(options_.reconnect_every_ms) + " ms";
  }
  state_ = State::kReconnecting;
  CloseDevice();
}

void GenicamCamera::Run() {
  int64_t next_try_ns = 0;
  while (!stop_) {
    if (!dev_) {
      const int64_t now = SteadyNs();
      if (now < next_try_ns) {
        std::this_thread::sleep_for(std::chrono::milliseconds(
            std::min<int64_t>(20, (next_try_ns - now) / 1000000 + 1)));
        continue;
      }
      std::string why;
      if (OpenDevice(&why)) {
        std::lock_guard<std::mutex> lock(mu_);
        ++counters_.reconnects;
        last_error_ = "camera " + options_.id + " reconnected";
      } else {
        std::lock_guard<std::mutex> lock(mu_);
        ++counters_.open_failures;
        last_error_ = why;
        next_try_ns = SteadyNs() + int64_t{options_.reconnect_every_ms} * 1000000;
      }
      continue;
    }
    if (dev_->control_lost) {
      Lost("lost its control channel");
      continue;
    }
    // Short pops so stop and control-lost are seen quickly.
    ArvBuffer* b = arv_stream_timeout_pop_buffer(dev_->stream, 50000);
    const int64_t now = SteadyNs();
    if (!b) {
      if (options_.trigger_source.empty() &&
          now - last_frame_ns_ > int64_t{options_.frame_timeout_ms} * 1000000)
        Lost("sent no frame for " + std::to_string(options_.frame_timeout_ms) + " ms");
      continue;
    }
    if (arv_buffer_get_status(b) != ARV_BUFFER_STATUS_SUCCESS ||
        arv_buffer_get_payload_type(b) != ARV_BUFFER_PAYLOAD_TYPE_IMAGE ||
        arv_buffer_get_image_pixel_format(b) != ARV_PIXEL_FORMAT_MONO_8) {
      const uint64_t id = arv_buffer_get_frame_id(b);
      arv_stream_push_buffer(dev_->stream, b);
      {
        std::lock_guard<std::mutex> lock(mu_);
        ++counters_.incomplete;
        if (id != 0) TrackId(id);  // an incomplete frame is not also a lost one (0: id unknown)
      }
      if (++consecutive_failures_ >= options_.failures_before_reconnect)
        Lost("returned " + std::to_string(consecutive_failures_) + " failed buffers in a row");
      continue;
    }
    consecutive_failures_ = 0;
    last_frame_ns_ = now;

    GenicamFrame f;
    f.frame_id = arv_buffer_get_frame_id(b);
    f.camera_ns = static_cast<int64_t>(arv_buffer_get_timestamp(b));
    // The system timestamp (first packet received) is on the real-time clock: move it to the
    // steady clock through the two clocks' current difference.
    const uint64_t sys = arv_buffer_get_system_timestamp(b);
    f.arrival_ns = sys ? static_cast<int64_t>(sys) - (RealNs() - SteadyNs()) : now;
    if (f.arrival_ns > now) f.arrival_ns = now;
    f.timestamp_ns = clock_.Map(f.camera_ns, f.arrival_ns);
    f.exposure_us = exposure_us_;
    f.width = arv_buffer_get_image_width(b);
    f.height = arv_buffer_get_image_height(b);
    int pad_x = 0, pad_y = 0;
    arv_buffer_get_image_padding(b, &pad_x, &pad_y);
    size_t size = 0;
    const auto* src = static_cast<const uint8_t*>(arv_buffer_get_image_data(b, &size));
    // Aravis' fake leaves the received size at 0 when a fill pattern of ours drew the frame.
    if (size == 0 && fake_pattern_) size = static_cast<size_t>(f.width) * f.height;
    const size_t stride = static_cast<size_t>(f.width + pad_x);
    auto pixels = std::make_shared<std::vector<uint8_t>>(static_cast<size_t>(f.width) * f.height);
    const bool fits = src && size >= stride * (f.height - 1) + f.width;
    if (fits)
      for (int r = 0; r < f.height; ++r)
        std::memcpy(pixels->data() + static_cast<size_t>(r) * f.width, src + r * stride, f.width);
    arv_stream_push_buffer(dev_->stream, b);
    f.pixels = std::move(pixels);

    std::lock_guard<std::mutex> lock(mu_);
    if (!fits) {
      ++counters_.incomplete;
      continue;
    }
    TrackId(f.frame_id);
    ++counters_.frames;
    if (static_cast<int>(queue_.size()) >= options_.queue_frames) {
      queue_.pop_front();
      ++counters_.overflow;
    }
    queue_.push_back(std::move(f));
    cv_.notify_one();
  }
  state_ = State::kStopped;
}

void GenicamCamera::TrackId(uint64_t id) {
  if (!have_id_) {
    have_id_ = true;
    last_id_ = id;
    return;
  }
  if (id > last_id_) {
    const uint64_t gap = id - last_id_ - 1;
    if (gap < (1u << 15)) counters_.lost += static_cast<int64_t>(gap);  // else: a restart
    last_id_ = id;
  } else if (last_id_ >= 0xFF00 && id < 0x100) {  // 16-bit GigE Vision ids wrap (to 1, or 0)
    counters_.lost += std::max<int64_t>(0, static_cast<int64_t>(0xFFFF - last_id_ + id) - 1);
    last_id_ = id;
  } else if (id < last_id_ && last_id_ - id < (1u << 15) && counters_.lost > 0) {
    // A frame that timed out is handed back after later ones: it was counted lost in the gap
    // it left; it is incomplete, not lost.
    --counters_.lost;
  }
}

bool GenicamCamera::Grab(int timeout_ms, GenicamFrame* frame) {
  std::unique_lock<std::mutex> lock(mu_);
  if (!cv_.wait_for(lock, std::chrono::milliseconds(timeout_ms),
                    [&] { return !queue_.empty() || stop_; }) ||
      queue_.empty())
    return false;
  *frame = std::move(queue_.front());
  queue_.pop_front();
  return true;
}

bool GenicamCamera::SoftwareTrigger(std::string* why) {
  if (options_.trigger_source != "Software") {
    if (why) *why = "camera " + options_.id + ": software trigger needs trigger_source: Software";
    return false;
  }
  // The acquisition thread may be replacing the device; a trigger during a reconnect is lost.
  ArvCamera* c = nullptr;
  {
    std::lock_guard<std::mutex> lock(dev_mu_);
    if (dev_) c = static_cast<ArvCamera*>(g_object_ref(dev_->camera));
  }
  if (!c) {
    if (why) *why = "camera " + options_.id + " is reconnecting";
    return false;
  }
  GError* err = nullptr;
  arv_camera_software_trigger(c, &err);
  g_object_unref(c);
  if (err) {
    std::string m = Take(&err);
    if (why) *why = "camera " + options_.id + ": software trigger failed: " + m;
    return false;
  }
  return true;
}

bool GenicamCamera::SetFakePattern(FakePattern pattern, std::string* why) {
  if (options_.id.rfind("Fake_", 0) != 0) {
    if (why) *why = "camera " + options_.id + ": a fake pattern needs an in-process fake camera (Fake_...)";
    return false;
  }
  std::lock_guard<std::mutex> lock(dev_mu_);
  std::shared_ptr<FakePattern> old = std::move(pattern_);
  pattern_ = std::make_shared<FakePattern>(std::move(pattern));
  fake_pattern_ = true;
  // The old pattern stays alive until the fake no longer uses it (set_fill_pattern takes the
  // fake's fill lock).
  return !dev_ || ApplyFakePattern(why);
}

bool GenicamCamera::ApplyFakePattern(std::string* why) {
  ArvDevice* d = arv_camera_get_device(dev_->camera);
  if (!ARV_IS_FAKE_DEVICE(d)) {
    if (why) *why = "camera " + options_.id + ": a fake pattern needs an in-process fake camera (Fake_...)";
    return false;
  }
  arv_fake_camera_set_fill_pattern(arv_fake_device_get_fake_camera(ARV_FAKE_DEVICE(d)), FillFromPattern,
                                   pattern_.get());
  return true;
}

GenicamCounters GenicamCamera::counters() const {
  std::lock_guard<std::mutex> lock(mu_);
  return counters_;
}

std::string GenicamCamera::last_error() const {
  std::lock_guard<std::mutex> lock(mu_);
  return last_error_;
}

}  // namespace ptm::camera
