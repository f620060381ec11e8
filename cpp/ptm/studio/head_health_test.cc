// Per-head health with real Modbus servers (hw::SimDriverServer on 127.0.0.1, one poller thread
// per head): one driver silent, disconnected, resetting, answering with exceptions, disabled or in
// alarm leaves the other cameras' poses known on every frame, and the pipeline waits for the
// faulted head at most once (the frame that finds it silent), never again while it stays so.
//
// Load-independent by construction: the test source stamps each frame's exposure at the earliest
// of the healthy heads' newest samples taken after the frame began, so every healthy head has a
// sample at or after the exposure however late its poller runs, and nothing is waited for but
// the faulted head.
#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <functional>
#include <thread>

#include "ptm/studio/latency.h"
#include "ptm/studio/modbus_heads.h"
#include "ptm/studio/pipeline.h"
#include "ptm/studio/sources.h"
#include "ptm/studio/studio_testing.h"

namespace ptm::studio {
namespace {

label::BodyModel Model() { return testing::OnePartModel(); }

// Frames of an in-process render (the heads at home, where the Modbus motors hold too) with the
// exposure stamped on the drivers' clock as described above; begins the fault at `fault_frame`.
class GatedSource : public FrameSource {
 public:
  GatedSource(std::unique_ptr<SimStudioSource> render, ModbusHeads* heads, int64_t frames,
              int faulted, int64_t fault_frame, std::function<void()> begin_fault)
      : render_(std::move(render)),
        heads_(heads),
        frames_(frames),
        faulted_(faulted),
        fault_frame_(fault_frame),
        begin_fault_(std::move(begin_fault)) {}
  int num_cameras() const override { return render_->num_cameras(); }
  double frame_rate_hz() const override { return 262.0; }
  std::string Describe() const override { return "gated test source"; }

  bool Next(SourceFrame* f) override {
    if (stop_ || k_ >= frames_) return false;
    if (k_ == fault_frame_) begin_fault_();
    const int64_t begun = NowNs();
    int64_t exposure = INT64_MAX;
    for (int c = 0; c < num_cameras(); ++c) {
      if (c == faulted_ && k_ >= fault_frame_) continue;
      int64_t t = INT64_MIN;
      const int64_t give_up = begun + 10'000'000'000;
      while (NowNs() < give_up) {
        const auto s = heads_->link(c)->LatestSample();
        if (s && s->timestamp_ns >= begun) {
          t = s->timestamp_ns;
          break;
        }
        std::this_thread::sleep_for(std::chrono::microseconds(100));
      }
      if (t == INT64_MIN) {
        ADD_FAILURE() << "healthy head " << c << " gave no sample for 10 s";
        return false;
      }
      exposure = std::min(exposure, t);
    }
    if (!render_->Next(f)) return false;
    f->encoder.assign(num_cameras(), {});  // the poses come from the Modbus heads
    f->frame_index = k_++;
    f->timestamp_ns = exposure;
    f->available_ns = NowNs();
    return true;
  }

 private:
  std::unique_ptr<SimStudioSource> render_;
  ModbusHeads* heads_;
  int64_t frames_, k_ = 0;
  int faulted_;
  int64_t fault_frame_;
  std::function<void()> begin_fault_;
};

struct FaultCase {
  DriverFault fault;
  const char* name;
  bool head_answers;  // the driver keeps answering (pose known), only its drive is faulted
};

class HeadHealth : public ::testing::TestWithParam<FaultCase> {};

TEST_P(HeadHealth, OneFaultedDriverCostsTheOthersNothing) {
  const FaultCase fc = GetParam();
  const int n = 4, faulted = 2;
  const int64_t frames = 400, fault_frame = 100;
  std::vector<Camera> cams = testing::RingOfCameras(n);
  std::vector<sim::MotorPair> motors(n);
  std::vector<Eigen::Vector2d> home;
  std::vector<std::string> ids;
  testing::HomesAndIds(cams, &home, &ids);
  std::string why;
  // A response timeout far beyond any scheduling delay of a loaded machine: the only driver
  // faults here are the injected ones (a silent driver is still caught at once by the pipeline,
  // which waits for it at most its own bound).
  ModbusHeadsOptions ho;
  ho.response_timeout_ms = 1000.0;
  auto heads = ModbusHeads::Simulated(ids, motors, home, cams, ho, &why);
  ASSERT_TRUE(heads) << why;
  heads->Start();
  for (int c = 0; c < n; ++c) {
    const int64_t end = NowNs() + 30'000'000'000;
    while (heads->State(c) != "ok" && NowNs() < end) std::this_thread::sleep_for(std::chrono::milliseconds(5));
    ASSERT_EQ(heads->State(c), "ok") << "head " << c << " did not come up";
  }
  sim::SimStudioOptions so;
  std::vector<double> motion;
  const double local[4][3] = {{0, 0, 0}, {130, 0, 0}, {20, 95, 0}, {40, 30, 70}};
  for (const auto& p : local) motion.insert(motion.end(), {p[0], p[1], 1000 + p[2]});
  auto render = std::make_unique<SimStudioSource>(std::make_unique<sim::SimStudio>(cams, motors, home, so),
                                                  motion, 4, /*paced=*/false, 0);
  ModbusHeads* mh = heads.get();
  std::string fault_why;
  // A faulted driver that still answers (disabled, alarm) is waited for like the others.
  GatedSource source(std::move(render), mh, frames, fc.head_answers ? -1 : faulted, fault_frame, [&] {
    // A reset whose boot outlasts the run: the driver stays away.
    if (!mh->InjectFault(faulted, fc.fault, true, 60'000.0, &fault_why)) ADD_FAILURE() << fault_why;
  });

  StudioOptions o;
  o.extract_threads = 2;
  o.label.num_threads = 1;
  o.every_frame = true;
  // The heads stand still: a wide gap between samples loses nothing, and a healthy head's poller
  // starved by the machine's load does not make its pose unknown. The faulted head's pose is
  // unknown as soon as the exposure is beyond its last sample by the extrapolation bound.
  o.max_encoder_gap_ms = 1000.0;
  o.use_head_latch = false;  // the polled samples' path (the latch's: head_latch_test.cc)
  Studio st(&source, mh, cams, Model(), {}, o);
  // Diagnostics: each healthy camera-frame of unknown pose, with its samples' times relative to
  // the exposure, us.
  std::string unknown;
  st.SetFrameCallback([&](const FrameRecord& r) {
    for (const auto& c : r.cameras)
      if (c.state == CameraState::kPoseUnknown && c.camera != faulted) {
        unknown += "\n  frame " + std::to_string(r.frame_index) + " cam" + std::to_string(c.camera) + ":";
        for (const auto& e : c.encoder) unknown += " " + std::to_string((e.timestamp_ns - r.timestamp_ns) / 1000);
      }
  });
  ASSERT_TRUE(st.Start(&why)) << why;
  st.Wait();
  ASSERT_EQ(st.processed(), frames);
  const std::vector<HeadCounters> hc = st.head_counters();
  for (int c = 0; c < n; ++c) {
    if (c == faulted) continue;
    EXPECT_EQ(hc[c].pose_unknown, 0) << "head " << c << unknown;  // never left out for the faulted one
    EXPECT_EQ(hc[c].waits, 0) << "head " << c;  // its sample was always there
    EXPECT_TRUE(mh->Aimable(c)) << "head " << c;
    EXPECT_EQ(mh->State(c), "ok") << "head " << c;
  }
  const HeadCounters& f = hc[faulted];
  // The link itself notices a silent driver only after its response timeout.
  for (int64_t end = NowNs() + 20'000'000'000; NowNs() < end && mh->Aimable(faulted);)
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  EXPECT_FALSE(mh->Aimable(faulted)) << fc.name;
  if (fc.head_answers) {
    // Disabled or in alarm: the encoders still answer, so the pose stays known and the camera
    // stays in use; the drive state says what is wrong, and the head is not aimed.
    EXPECT_EQ(f.pose_unknown, 0);
    EXPECT_EQ(f.waits, 0);
    EXPECT_EQ(mh->State(faulted), fc.fault == DriverFault::kAlarm ? "alarm" : "disabled");
  } else {
    // Waited for at most once after the fault began (the frame that finds it silent; one more if
    // a reply in flight at the fault's start came after that deadline), then not until it answers.
    EXPECT_LE(f.waits, 2) << fc.name;
    EXPECT_EQ(f.waits, f.wait_timeouts) << fc.name;
    EXPECT_GE(f.not_waited_missed + f.not_waited_unresponsive, frames - fault_frame - 2 - 8) << fc.name;
    // Left out from the fault on, but for the few frames within the extrapolation bound of its
    // last sample (a frame takes at least one poll period, 2 ms: at most 4 in 6 ms).
    EXPECT_GE(f.pose_unknown, frames - fault_frame - 8) << fc.name;
    EXPECT_LE(f.pose_unknown, frames - fault_frame) << fc.name;
    EXPECT_NE(mh->State(faulted), "ok") << fc.name;
    EXPECT_FALSE(mh->Responsive(faulted)) << fc.name;
  }
  if (!mh->InjectFault(faulted, fc.fault, false, 0.0, &why)) ADD_FAILURE() << why;  // a quick shutdown
  heads->Shutdown();
}

INSTANTIATE_TEST_SUITE_P(
    Faults, HeadHealth,
    ::testing::Values(FaultCase{DriverFault::kSilent, "silent", false},
                      FaultCase{DriverFault::kDisconnect, "disconnect", false},
                      FaultCase{DriverFault::kReset, "reset", false},
                      FaultCase{DriverFault::kException, "exception", false},
                      FaultCase{DriverFault::kDisable, "disable", true},
                      FaultCase{DriverFault::kAlarm, "alarm", true}),
    [](const ::testing::TestParamInfo<FaultCase>& i) { return std::string(i.param.name); });

}  // namespace
}  // namespace ptm::studio
