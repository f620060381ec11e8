// The options of one GenICam camera (genicam_camera.h), apart from Aravis so that the
// configuration (the `genicam` block of a studio camera, bound to Python) exists in every build.
#pragma once

#include <cstdio>
#include <string>

namespace ptm::camera {

struct GenicamOptions {
  std::string id;                  // Aravis device id: "Fake_1", "Aravis-Fake-GV01", vendor-serial, IP
  int width_px = 0;                // ROI width; 0 = the camera's current width
  int height_px = 0;               // ROI height; 0 = the camera's current height
  int offset_x_px = 0;             // ROI origin (applied when the camera offers offsets)
  int offset_y_px = 0;
  double exposure_us = 0.0;        // exposure time; 0 = leave the camera's setting
  double gain_db = -1.0;           // gain; < 0 = leave the camera's setting
  double frame_rate_hz = 0.0;      // free-running rate; 0 = leave (ignored with a trigger)
  std::string trigger_source;      // "" = free running; "Line0", "Software", ...: FrameStart trigger
  bool ptp = false;                // enable IEEE 1588 on the camera (error if it has none)
  int num_buffers = 8;             // buffers queued to Aravis
  int queue_frames = 4;            // complete frames held for Grab() before the oldest is dropped
  int frame_timeout_ms = 1000;     // free running: no frame for this long = device lost
  int failures_before_reconnect = 50;  // consecutive failed buffers = device lost
  int reconnect_every_ms = 500;    // reopen attempts of a lost device, at most this often

  // False and why (naming the camera id and the field) when an option is out of range. An empty
  // id passes (a camera that is not opened through GenICam, e.g. a simulated one, has none);
  // GenicamCamera::Open refuses it.
  bool Check(std::string* why) const;
};

inline bool GenicamOptions::Check(std::string* why) const {
  auto bad = [&](const std::string& m) {
    if (why) *why = "camera " + (id.empty() ? std::string("<no id>") : id) + ": " + m;
    return false;
  };
  auto num = [](double v) {
    char buf[32];
    std::snprintf(buf, sizeof buf, "%g", v);
    return std::string(buf);
  };
  if (width_px < 0 || height_px < 0) return bad("width_px/height_px must be >= 0 (0 = camera's own)");
  if (offset_x_px < 0 || offset_y_px < 0) return bad("offset_x_px/offset_y_px must be >= 0");
  if (exposure_us < 0) return bad("exposure_us must be >= 0 (0 = camera's own), got " + num(exposure_us));
  if (frame_rate_hz < 0) return bad("frame_rate_hz must be >= 0 (0 = camera's own), got " + num(frame_rate_hz));
  if (num_buffers < 2) return bad("num_buffers must be >= 2, got " + std::to_string(num_buffers));
  if (queue_frames < 1) return bad("queue_frames must be >= 1, got " + std::to_string(queue_frames));
  if (frame_timeout_ms < 10) return bad("frame_timeout_ms must be >= 10, got " + std::to_string(frame_timeout_ms));
  if (failures_before_reconnect < 1) return bad("failures_before_reconnect must be >= 1");
  if (reconnect_every_ms < 1) return bad("reconnect_every_ms must be >= 1");
  return true;
}

}  // namespace ptm::camera
