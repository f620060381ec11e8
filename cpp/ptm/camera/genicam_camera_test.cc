// GenicamCamera against Aravis' own fake cameras: the in-process "Fake" interface (Fake_1) and
// the GigE Vision fake camera (arv-fake-gv-camera-0.8) on loopback, real GVCP/GVSP packets.
// Bounds on waiting are generous limits for a busy machine, never assertions on timing.
#include "ptm/camera/genicam_camera.h"

#include "ptm/camera/camera_testing.h"
#include "ptm/extract/extract.h"
#include "ptm/sim/render.h"

#include <gtest/gtest.h>

#include <chrono>
#include <functional>
#include <thread>

namespace ptm::camera {
namespace {

GenicamOptions FakeOptions() {
  GenicamOptions o;
  o.id = "Fake_1";
  o.frame_rate_hz = 200.0;
  return o;
}

// Grabs n frames (each within 5 s) and checks them: Mono8 of the expected size, camera time and
// frame id strictly increasing, mapped time not after arrival and within 1 s of it.
void GrabChecked(GenicamCamera* cam, int n, int width, int height) {
  int64_t last_camera_ns = 0;
  uint64_t last_id = 0;
  for (int i = 0; i < n; ++i) {
    GenicamFrame f;
    ASSERT_TRUE(cam->Grab(5000, &f)) << "frame " << i << ": " << cam->last_error();
    EXPECT_EQ(f.width, width);
    EXPECT_EQ(f.height, height);
    ASSERT_TRUE(f.pixels);
    EXPECT_EQ(f.pixels->size(), static_cast<size_t>(width) * height);
    if (i > 0) {
      EXPECT_GT(f.camera_ns, last_camera_ns) << "frame " << i;
      EXPECT_NE(f.frame_id, last_id) << "frame " << i;
    }
    EXPECT_LE(f.timestamp_ns, f.arrival_ns);
    EXPECT_LT(f.arrival_ns - f.timestamp_ns, int64_t{1000000000});
    last_camera_ns = f.camera_ns;
    last_id = f.frame_id;
  }
}

bool WaitFor(const std::function<bool()>& done, int timeout_ms) {
  const auto end = std::chrono::steady_clock::now() + std::chrono::milliseconds(timeout_ms);
  while (std::chrono::steady_clock::now() < end) {
    if (done()) return true;
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  return done();
}

TEST(ClockMapper, TracksTheSmallestDelayAndNeverPassesArrival) {
  ClockMapper m;
  const int64_t offset = 5000000000;  // host = camera + 5 s
  const int64_t delays[] = {900000, 300000, 700000, 250000, 2000000, 400000};
  int64_t cam = 1000000000;
  for (int64_t d : delays) {
    const int64_t arrival = cam + offset + d;
    EXPECT_LE(m.Map(cam, arrival), arrival);
    cam += 5000000;
  }
  // The smallest delay seen (250 us) plus at most the drift slack since then.
  EXPECT_GE(m.offset_ns(), offset + 250000);
  EXPECT_LE(m.offset_ns(), offset + 250000 + 2 * 5000000 * 2e-4 + 1);
}

TEST(ClockMapper, FollowsASlowCameraClockAndAReset) {
  ClockMapper m(2e-4);
  // Camera clock 100 ppm slow: the true offset grows by 100 ns per ms.
  int64_t last = 0;
  for (int k = 0; k < 2000; ++k) {
    const int64_t cam = int64_t{k} * 5000000;
    const int64_t arrival = cam + cam / 10000 + 100000;  // constant 100 us delay
    last = m.Map(cam, arrival);
    EXPECT_LE(last, arrival);
    EXPECT_GE(last, arrival - 100000 - 1000);  // within 1 us of the true mapping
  }
  // Camera clock reset (reopened camera): the estimate starts over.
  EXPECT_EQ(m.Map(1000, 7000000000), 7000000000);
}

TEST(GenicamOptions, CheckNamesTheCameraAndTheField) {
  GenicamOptions o;
  std::string why;
  EXPECT_TRUE(o.Check(&why)) << why;  // no id: valid options, but nothing to open
  EXPECT_FALSE(GenicamCamera::Open(o, &why));
  EXPECT_NE(why.find("id is empty"), std::string::npos) << why;
  o.id = "cam7";
  o.exposure_us = -1;
  EXPECT_FALSE(o.Check(&why));
  EXPECT_NE(why.find("cam7"), std::string::npos) << why;
  EXPECT_NE(why.find("exposure_us"), std::string::npos) << why;
  o.exposure_us = 100;
  EXPECT_TRUE(o.Check(&why)) << why;
}

TEST(GenicamFake, OpensAndGrabsMono8Frames) {
  std::string why;
  auto cam = GenicamCamera::Open(FakeOptions(), &why);
  ASSERT_TRUE(cam) << why;
  EXPECT_EQ(cam->counters().lost, 0);
  EXPECT_EQ(cam->counters().incomplete, 0);
  EXPECT_EQ(cam->width(), 512);
  EXPECT_EQ(cam->height(), 512);
  GrabChecked(cam.get(), 30, 512, 512);
  EXPECT_GE(cam->counters().frames, 30);
  EXPECT_EQ(cam->counters().reconnects, 0);
  EXPECT_EQ(cam->state(), GenicamCamera::State::kStreaming);
}

TEST(GenicamFake, AppliesRoiExposureAndGain) {
  GenicamOptions o = FakeOptions();
  o.width_px = 256;
  o.height_px = 128;
  o.offset_x_px = 16;
  o.offset_y_px = 8;
  o.exposure_us = 2000;
  o.gain_db = 2;
  std::string why;
  auto cam = GenicamCamera::Open(o, &why);
  ASSERT_TRUE(cam) << why;
  GrabChecked(cam.get(), 5, 256, 128);
  GenicamFrame f;
  ASSERT_TRUE(cam->Grab(5000, &f));
  EXPECT_DOUBLE_EQ(f.exposure_us, 2000.0);
}

TEST(GenicamFake, BadSettingsNameTheCameraAndTheFix) {
  std::string why;
  GenicamOptions o = FakeOptions();
  o.width_px = 100000;
  EXPECT_FALSE(GenicamCamera::Open(o, &why));
  EXPECT_NE(why.find("camera Fake_1"), std::string::npos) << why;
  EXPECT_NE(why.find("width_px 100000 outside"), std::string::npos) << why;

  o = FakeOptions();
  o.ptp = true;
  EXPECT_FALSE(GenicamCamera::Open(o, &why));
  EXPECT_NE(why.find("has no PTP"), std::string::npos) << why;

  o = FakeOptions();
  o.trigger_source = "NoSuchLine";
  EXPECT_FALSE(GenicamCamera::Open(o, &why));
  EXPECT_NE(why.find("trigger_source 'NoSuchLine'"), std::string::npos) << why;

  o = FakeOptions();
  o.id = "Fake_ptm_no_such_camera";
  EXPECT_FALSE(GenicamCamera::Open(o, &why));
  EXPECT_NE(why.find("camera Fake_ptm_no_such_camera: cannot be opened"), std::string::npos) << why;
}

// Every open of Fake_1 is its own fake camera: two at once stream independently.
TEST(GenicamFake, TwoCamerasAtOnce) {
  std::string why;
  auto a = GenicamCamera::Open(FakeOptions(), &why);
  ASSERT_TRUE(a) << why;
  auto b = GenicamCamera::Open(FakeOptions(), &why);
  ASSERT_TRUE(b) << why;
  for (int i = 0; i < 3; ++i) {
    GrabChecked(a.get(), 5, 512, 512);
    GrabChecked(b.get(), 5, 512, 512);
  }
}

TEST(GenicamFake, ReopensAfterClose) {
  std::string why;
  for (int round = 0; round < 3; ++round) {
    auto cam = GenicamCamera::Open(FakeOptions(), &why);
    ASSERT_TRUE(cam) << "round " << round << ": " << why;
    GrabChecked(cam.get(), 5, 512, 512);
  }
}

TEST(GenicamFake, SoftwareTriggerModeStreams) {
  GenicamOptions o = FakeOptions();
  o.trigger_source = "Software";
  std::string why;
  auto cam = GenicamCamera::Open(o, &why);
  ASSERT_TRUE(cam) << why;
  // Aravis' in-process fake free-runs whatever TriggerMode says (and the GigE fake answered a
  // software trigger in 1 of 5 tries here), so "one frame per trigger" is not checked: only that
  // the trigger configuration is accepted and triggers are sent.
  GenicamFrame f;
  for (int i = 0; i < 3; ++i) {
    ASSERT_TRUE(cam->SoftwareTrigger(&why)) << why;
    ASSERT_TRUE(cam->Grab(5000, &f)) << "trigger " << i << ": " << cam->last_error();
    EXPECT_EQ(f.width, 512);
  }
  GenicamCamera::State s = cam->state();
  EXPECT_EQ(s, GenicamCamera::State::kStreaming);  // no frames between triggers is not a loss

  auto free = GenicamCamera::Open(FakeOptions(), &why);
  ASSERT_TRUE(free);
  EXPECT_FALSE(free->SoftwareTrigger(&why));
  EXPECT_NE(why.find("trigger_source: Software"), std::string::npos) << why;
}

// Marker images drawn by the simulator's renderer into Aravis' fake camera come through the
// acquisition path and extraction at the positions drawn for their frame ids.
TEST(GenicamFake, RenderedMarkersComeThroughAtTheirPositions) {
  // Declared before the camera: the fake's thread draws with it until the camera is closed.
  sim::ImageRenderer renderer(512, 512, sim::RenderOptions{}, 7);
  std::string why;
  auto cam = GenicamCamera::Open(FakeOptions(), &why);
  ASSERT_TRUE(cam) << why;
  auto disk_for = [](uint64_t id) {
    sim::Disk d;
    d.u0 = d.u1 = 100.25 + static_cast<double>(id % 64);
    d.v0 = d.v1 = 300.6;
    d.radius_px = 3.0;
    d.peak_dn = 200.0;
    return d;
  };
  ASSERT_TRUE(cam->SetFakePattern(
      [&](uint8_t* pixels, int w, int h, uint64_t id) { renderer.Render({disk_for(id)}, id, pixels); },
      &why))
      << why;
  int matched = 0;
  for (int i = 0; i < 200 && matched < 20; ++i) {
    GenicamFrame f;
    ASSERT_TRUE(cam->Grab(5000, &f)) << cam->last_error();
    const ImageView view{f.pixels->data(), f.width, f.height, f.width};
    const std::vector<Blob> blobs = ExtractBlobs(view);
    if (blobs.size() != 1) continue;  // a test-pattern frame filled before the call
    const sim::Disk d = disk_for(f.frame_id);
    EXPECT_NEAR(blobs[0].x, d.u0, 0.1) << "frame " << f.frame_id;
    EXPECT_NEAR(blobs[0].y, d.v0, 0.1) << "frame " << f.frame_id;
    ++matched;
  }
  EXPECT_EQ(matched, 20);
}

// ---------------------------------------------------------------------------------------------
// GigE Vision over loopback: Aravis' fake GV camera as a separate process.

// Opens Aravis-Fake-GV01, grabs, then unplugs it (kills the server) and plugs it back: the
// camera notices the loss, reconnects on its own and streams again.
TEST(GenicamGigE, StreamsOverLoopbackAndReconnectsAfterUnplug) {
  ASSERT_STRNE(PTM_ARV_FAKE_GV_CAMERA, "")
      << "arv-fake-gv-camera-0.8 not found: install Debian aravis-tools (tools/setup.sh does)";
  testing::FakeGvServer server(PTM_ARV_FAKE_GV_CAMERA);
  ASSERT_TRUE(server.Start());
  GenicamOptions o;
  o.id = testing::FakeGvServer::kId;
  o.frame_rate_hz = 100.0;
  o.frame_timeout_ms = 500;
  o.reconnect_every_ms = 200;
  std::unique_ptr<GenicamCamera> cam;
  std::string why;
  ASSERT_TRUE(WaitFor([&] { return (cam = GenicamCamera::Open(o, &why)) != nullptr; }, 20000)) << why;
  EXPECT_EQ(cam->counters().lost, 0);
  GrabChecked(cam.get(), 20, 512, 512);
  EXPECT_FALSE(cam->SetFakePattern([](uint8_t*, int, int, uint64_t) {}, &why));
  EXPECT_NE(why.find("needs an in-process fake camera"), std::string::npos) << why;

  server.Kill();
  ASSERT_TRUE(WaitFor([&] { return cam->state() == GenicamCamera::State::kReconnecting; }, 30000))
      << "the camera did not notice the unplug";
  EXPECT_NE(cam->last_error().find("camera Aravis-Fake-GV01"), std::string::npos) << cam->last_error();
  GenicamFrame f;
  while (cam->Grab(0, &f)) {
  }
  ASSERT_TRUE(server.Start());
  ASSERT_TRUE(WaitFor([&] { return cam->counters().reconnects >= 1; }, 60000)) << cam->last_error();
  GrabChecked(cam.get(), 10, 512, 512);
  EXPECT_EQ(cam->state(), GenicamCamera::State::kStreaming);
}

}  // namespace
}  // namespace ptm::camera
