// The heads' position latch through the whole pipeline, with real Modbus servers
// (hw::SimDriverServer on 127.0.0.1): the simulated cameras' strobe fires each driver's latch
// input at the exposure, the pipeline takes each head's pose for that frame from one latch read.
// A latched pose is the simulator's true angle at the exposure to one encoder count while the
// heads move; a map without a latch falls back to the polled samples and the report says so; a
// latch read that does not come (a silent driver) costs only that head's camera-frames.
//
// Load-independent: every frame is processed (every_frame) and the pipeline waits for each
// healthy head's latch read as long as it takes (max_encoder_wait_ms far beyond any delay), so
// what is counted does not depend on the machine; a latch the link could not match (a request
// superseded before it was read, on a starved machine) falls back and is counted as such.
#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <mutex>
#include <thread>

#include "ptm/studio/latency.h"
#include "ptm/studio/modbus_heads.h"
#include "ptm/studio/pipeline.h"
#include "ptm/studio/sources.h"
#include "ptm/studio/studio_testing.h"

namespace ptm::studio {
namespace {

label::BodyModel Model() { return testing::OnePartModel(); }

std::vector<double> Motion() {
  std::vector<double> motion;
  const double local[4][3] = {{0, 0, 0}, {130, 0, 0}, {20, 95, 0}, {40, 30, 70}};
  for (const auto& p : local) motion.insert(motion.end(), {p[0], p[1], 1000 + p[2]});
  return motion;
}

hw::RegisterMap WithoutLatch(hw::RegisterMap m) {
  m.latch_control = m.latch_status = m.latch_position = m.latch_count = hw::RegisterField();
  return m;
}

// A studio of `n` heads behind simulated drivers speaking `maps`, fed by the simulated cameras
// (paced, `frames` frames) whose strobe fires the drivers' latch input.
struct Rig {
  std::vector<Camera> cams;
  std::vector<Eigen::Vector2d> home;
  std::unique_ptr<ModbusHeads> heads;
  std::unique_ptr<SimStudioSource> source;

  Rig(int n, std::vector<hw::RegisterMap> maps, int64_t frames, double max_velocity_rad_s) {
    cams = testing::RingOfCameras(n);
    std::vector<sim::MotorPair> motors(n);
    for (auto& m : motors) m.pan.max_velocity_rad_s = m.tilt.max_velocity_rad_s = max_velocity_rad_s;
    std::vector<std::string> ids;
    testing::HomesAndIds(cams, &home, &ids);
    std::string why;
    // A response timeout no scheduling delay reaches: the only driver faults are injected ones.
    ModbusHeadsOptions ho;
    ho.response_timeout_ms = 1000.0;
    heads = ModbusHeads::Simulated(ids, motors, home, cams, ho, &why, std::move(maps));
    if (!heads) {
      ADD_FAILURE() << why;
      return;
    }
    heads->Start();
    for (int c = 0; c < n; ++c) {
      const int64_t end = NowNs() + 30'000'000'000;
      while (heads->State(c) != "ok" && NowNs() < end) std::this_thread::sleep_for(std::chrono::milliseconds(5));
      EXPECT_EQ(heads->State(c), "ok") << "head " << c << " did not come up";
    }
    source = std::make_unique<SimStudioSource>(
        std::make_unique<sim::SimStudio>(cams, motors, home, sim::SimStudioOptions{}), Motion(), 4,
        /*paced=*/true, frames);
    ModbusHeads* mh = heads.get();
    source->SetExternalHeads([mh](int c, int64_t t_ns, double* p, double* t) {
      return mh->TrueAnglesAt(c, t_ns, p, t);
    });
    source->SetStrobe([mh](int64_t k, int64_t t_ns, int64_t period_ns) { mh->Strobe(k, t_ns, period_ns); });
  }

  StudioOptions Options() const {
    StudioOptions o;
    o.extract_threads = 2;
    o.label.num_threads = 1;
    o.every_frame = true;
    o.max_encoder_wait_ms = 100.0;  // the cap of HeadWait: healthy reads always come within it
    o.max_encoder_gap_ms = 1000.0;  // a starved poller's gap does not make a fallback pose unknown
    o.max_encoder_extrapolation_ms = 1000.0;
    return o;
  }
};

// A healthy head's camera-frames: each posed from its latch or (the link could not match the
// reading to the frame) the polled samples, or left out because the pipeline stopped waiting
// for it (its wait bound follows its recent lags, HeadWait: how often depends on the load);
// never because a read failed.
void ExpectEveryFrameAccountedFor(const HeadCounters& h, const hw::HeadLink& link, int64_t frames, int c) {
  EXPECT_EQ(h.latched + h.latch_fallbacks + h.latch_lost, frames) << "head " << c;
  EXPECT_LE(h.latch_lost, h.wait_timeouts + h.not_waited_missed + h.not_waited_unresponsive) << "head " << c;
  EXPECT_GE(h.pose_unknown, h.latch_lost) << "head " << c;
  EXPECT_LE(h.pose_unknown, h.latch_lost + h.latch_fallbacks) << "head " << c;
  EXPECT_EQ(link.num_latch_failed(), 0) << "head " << c;
}

TEST(HeadLatch, TheLatchedPoseIsTheTrueAngleAtTheExposureWhileTheHeadsMove) {
  const int n = 2;
  const int64_t frames = 300;
  Rig rig(n, {}, frames, 1.0);  // the default map: a latch with its edge counter
  ASSERT_TRUE(rig.heads);
  ModbusHeads* mh = rig.heads.get();
  for (int c = 0; c < n; ++c) {
    EXPECT_TRUE(mh->Latches(c));
    mh->Command(c, rig.home[c].x() + 1.0, rig.home[c].y() - 0.5);  // moves of about a second
  }
  const double count_rad = hw::RegisterMap::Default().latch_position.scale;
  std::mutex mu;
  int64_t latched = 0, moving = 0, checked = 0;
  double worst = 0;
  std::vector<double> previous(n, NAN);
  Studio st(rig.source.get(), mh, rig.cams, Model(), {}, rig.Options());
  st.SetFrameCallback([&](const FrameRecord& r) {
    std::lock_guard<std::mutex> lock(mu);
    for (const CameraRecord& cr : r.cameras) {
      double pan = NAN, tilt = NAN;
      if (!mh->TrueAnglesAt(cr.camera, r.timestamp_ns, &pan, &tilt)) continue;
      const bool moved = std::abs(pan - previous[cr.camera]) > 20 * count_rad;
      previous[cr.camera] = pan;
      if (cr.state != CameraState::kUsed || !cr.latched) continue;
      ++latched;
      moving += moved;
      ++checked;
      worst = std::max({worst, std::abs(cr.pan_rad - pan), std::abs(cr.tilt_rad - tilt)});
      EXPECT_NEAR(cr.pan_rad, pan, count_rad) << "frame " << r.frame_index << " cam " << cr.camera;
      EXPECT_NEAR(cr.tilt_rad, tilt, count_rad) << "frame " << r.frame_index << " cam " << cr.camera;
    }
  });
  std::string why;
  ASSERT_TRUE(st.Start(&why)) << why;
  st.Wait();
  ASSERT_EQ(st.processed(), frames);
  const std::vector<HeadCounters> hc = st.head_counters();
  for (int c = 0; c < n; ++c) {
    EXPECT_GT(hc[c].latched, 0) << "head " << c;
    ExpectEveryFrameAccountedFor(hc[c], *mh->link(c), frames, c);
  }
  // The latched poses were checked while the heads moved (> 20 counts per frame).
  EXPECT_GT(moving, 0) << "checked " << checked << ", worst " << worst << " rad";
  EXPECT_EQ(latched, hc[0].latched + hc[1].latched);
  const std::string report = st.Report();
  EXPECT_NE(report.find("position latch at the exposure: cam0 cam1;"), std::string::npos) << report;
  rig.heads->Shutdown();
}

TEST(HeadLatch, AMapWithoutALatchFallsBackToThePolledSamples) {
  const int n = 2;
  const int64_t frames = 100;
  // cam0's map has a latch but no edge counter (no way to match a value to its frame), cam1's
  // the whole latch.
  hw::RegisterMap no_counter = hw::RegisterMap::Default();
  no_counter.latch_count = hw::RegisterField();
  Rig rig(n, {no_counter, hw::RegisterMap::Default()}, frames, 8.0);
  ASSERT_TRUE(rig.heads);
  ModbusHeads* mh = rig.heads.get();
  EXPECT_FALSE(mh->Latches(0));
  EXPECT_TRUE(mh->Latches(1));
  Studio st(rig.source.get(), mh, rig.cams, Model(), {}, rig.Options());
  int64_t cam0_latched = 0;
  st.SetFrameCallback([&](const FrameRecord& r) { cam0_latched += r.cameras[0].latched; });
  std::string why;
  ASSERT_TRUE(st.Start(&why)) << why;
  st.Wait();
  ASSERT_EQ(st.processed(), frames);
  const std::vector<HeadCounters> hc = st.head_counters();
  EXPECT_EQ(cam0_latched, 0);
  EXPECT_EQ(hc[0].latched + hc[0].latch_fallbacks + hc[0].latch_lost, 0);
  EXPECT_EQ(hc[0].pose_unknown, 0);  // posed from the polled samples
  EXPECT_GT(hc[0].waits, 0);         // ... waited for as without a latch
  EXPECT_GT(hc[1].latched, 0);
  const std::string report = st.Report();
  EXPECT_NE(report.find("position latch at the exposure: cam1;"), std::string::npos) << report;
  EXPECT_NE(report.find("interpolated between polled encoder samples: cam0 (no position latch"),
            std::string::npos)
      << report;
  rig.heads->Shutdown();

  // The same maps with the latch off in the pipeline: every head from the polled samples.
  Rig off(n, {WithoutLatch(hw::RegisterMap::Default()), hw::RegisterMap::Default()}, frames, 8.0);
  ASSERT_TRUE(off.heads);
  StudioOptions o = off.Options();
  o.use_head_latch = false;
  Studio st2(off.source.get(), off.heads.get(), off.cams, Model(), {}, o);
  ASSERT_TRUE(st2.Start(&why)) << why;
  st2.Wait();
  for (const HeadCounters& h : st2.head_counters()) EXPECT_EQ(h.latched, 0);
  EXPECT_NE(st2.Report().find("polled encoder samples: cam0 cam1 (the position latch is off)"),
            std::string::npos)
      << st2.Report();
  off.heads->Shutdown();
}

TEST(HeadLatch, ALatchThatDoesNotComeCostsOnlyThatHeadsFrames) {
  const int n = 3, silent = 1;
  const int64_t frames = 300, fault_frame = 100;
  Rig rig(n, {}, frames, 8.0);
  ASSERT_TRUE(rig.heads);
  ModbusHeads* mh = rig.heads.get();
  // The driver stops answering as frame fault_frame is exposed: its latch read for that frame
  // and every later one never comes (the link's request waits out its 1 s timeout).
  rig.source->SetRenderDelayHook([&](int64_t k, int64_t) {
    if (k == fault_frame) mh->server(silent)->SetFault(hw::ServerFault::kSilent);
  });
  StudioOptions o = rig.Options();
  o.max_encoder_wait_ms = 20.0;  // how long a frame may wait for the silent head, once
  Studio st(rig.source.get(), mh, rig.cams, Model(), {}, o);
  int64_t silent_used_after = 0, silent_unknown_after = 0, others_used_after = 0;
  st.SetFrameCallback([&](const FrameRecord& r) {
    if (r.frame_index < fault_frame) return;
    for (const CameraRecord& cr : r.cameras) {
      if (cr.camera == silent) {
        silent_used_after += cr.state == CameraState::kUsed;
        silent_unknown_after += cr.state == CameraState::kPoseUnknown;
      } else {
        others_used_after += cr.state == CameraState::kUsed && cr.latched;
      }
    }
  });
  std::string why;
  ASSERT_TRUE(st.Start(&why)) << why;
  st.Wait();
  ASSERT_EQ(st.processed(), frames);
  const std::vector<HeadCounters> hc = st.head_counters();
  for (int c = 0; c < n; ++c) {
    if (c == silent) continue;
    // Nothing left out for the silent head: the healthy heads' frames as without a fault.
    ExpectEveryFrameAccountedFor(hc[c], *mh->link(c), frames, c);
    EXPECT_GT(hc[c].latched, 0) << "head " << c;
  }
  EXPECT_GT(others_used_after, 0);  // the others went on, latched
  const HeadCounters& f = hc[silent];
  // From the fault on, the silent head's camera-frames are all left out (none posed from a stale
  // latch or stale samples) and flagged (a read in flight at the fault may still have come).
  EXPECT_LE(silent_used_after, 1);
  EXPECT_GE(silent_unknown_after, frames - fault_frame - 1);
  EXPECT_GE(f.latch_lost, frames - fault_frame - 1);
  EXPECT_EQ(f.pose_unknown, f.latch_lost);
  EXPECT_GT(f.latched, 0);  // before the fault
  // Waited for at most twice after the fault began, then not until it answers again.
  EXPECT_LE(f.wait_timeouts, 2);
  const std::string report = st.Report();
  EXPECT_NE(report.find("left out (latch read failed or late); per head polled+left out:"),
            std::string::npos)
      << report;
  mh->server(silent)->SetFault(hw::ServerFault::kNone);  // a quick shutdown
  rig.heads->Shutdown();
}

}  // namespace
}  // namespace ptm::studio
