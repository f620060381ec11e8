// The camera stage's binding: the options of a GenICam camera (a studio camera's `genicam`
// block). Header-only options, so they are bound in every build, with or without Aravis; the
// cameras themselves run only inside ptmocap-studio.
#include <string>

#include "common.h"
#include "options.h"
#include "ptm/camera/genicam_options.h"

namespace ptm::bindings {

void BindCamera(pybind11::module_& m) {
  using camera::GenicamOptions;
  BindOptions<GenicamOptions>(m, "GenicamOptions",
                              "A GenICam camera (GigE Vision, USB3 Vision) opened through Aravis",
                              CheckWhy<GenicamOptions>)
      .field("id", &GenicamOptions::id,
             "Aravis device id (arv-tool-0.8 lists them), e.g. Fake_1, Aravis-Fake-GV01; needed by "
             "--source genicam")
      .field("width_px", &GenicamOptions::width_px, "ROI width, px; 0 = the camera's own")
      .field("height_px", &GenicamOptions::height_px, "ROI height, px; 0 = the camera's own")
      .field("offset_x_px", &GenicamOptions::offset_x_px, "ROI origin x, px")
      .field("offset_y_px", &GenicamOptions::offset_y_px, "ROI origin y, px")
      .field("exposure_us", &GenicamOptions::exposure_us, "exposure time, us; 0 = the camera's setting")
      .field("gain_db", &GenicamOptions::gain_db, "gain, dB; < 0 = the camera's setting")
      .field("trigger_source", &GenicamOptions::trigger_source,
             "\"\" = free running at studio.frame_rate_hz; Line0, Software, ...: FrameStart trigger")
      .field("ptp", &GenicamOptions::ptp, "enable IEEE 1588 on the camera (an error if it has none)")
      .field("num_buffers", &GenicamOptions::num_buffers, "buffers queued to Aravis")
      .field("queue_frames", &GenicamOptions::queue_frames,
             "complete frames held before the oldest is dropped")
      .field("frame_timeout_ms", &GenicamOptions::frame_timeout_ms,
             "free running: no frame for this long = the camera is lost, ms")
      .field("failures_before_reconnect", &GenicamOptions::failures_before_reconnect,
             "consecutive failed buffers = the camera is lost")
      .field("reconnect_every_ms", &GenicamOptions::reconnect_every_ms,
             "reopen attempts of a lost camera, at most this often, ms");
}

}  // namespace ptm::bindings
