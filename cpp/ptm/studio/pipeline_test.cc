// The pipeline end to end on a small simulated studio: labels match the ground truth, drops are
// accounted for exactly under a stage made slow in lock step with the source, every_frame
// processes all frames, a late camera is left out and counted, and a stopped camera does not stop
// the studio. Nothing here depends on the machine's load.
#include "ptm/studio/pipeline.h"

#include <unistd.h>

#include <algorithm>

#include <gtest/gtest.h>

#include "ptm/studio/studio_testing.h"

namespace ptm::studio {
namespace {

std::vector<Camera> Cameras() { return testing::RingOfCameras(4); }

// Two asymmetric rigid parts (4 + 4 markers), mm, in their own frames.
const double kPartA[4][3] = {{0, 0, 0}, {130, 0, 0}, {20, 95, 0}, {40, 30, 70}};
const double kPartB[4][3] = {{0, 0, 0}, {0, 160, 0}, {75, 20, 0}, {-30, 60, 85}};

label::BodyModel Model() {
  label::BodyModel m;
  m.marker_names = {"A0", "A1", "A2", "A3", "B0", "B1", "B2", "B3"};
  label::PartModel a, b;
  a.name = "a";
  b.name = "b";
  for (int i = 0; i < 4; ++i) {
    a.markers.push_back(i);
    a.local_mm.emplace_back(kPartA[i][0], kPartA[i][1], kPartA[i][2]);
    b.markers.push_back(4 + i);
    b.local_mm.emplace_back(kPartB[i][0], kPartB[i][1], kPartB[i][2]);
  }
  a.tolerance_mm = b.tolerance_mm = 4.0;
  m.parts = {a, b};
  return m;
}

// Part a at (x, 0, 1000) + small rotation over time, part b 400 mm beside it.
std::vector<double> Motion(int frames) {
  std::vector<double> out;
  for (int k = 0; k < frames; ++k) {
    const double t = k / 262.0;
    const Eigen::Matrix3d R = Eigen::AngleAxisd(0.5 * t, Eigen::Vector3d::UnitZ()).toRotationMatrix();
    const Eigen::Vector3d ta(-300 + 200 * t, 0, 1000), tb(-300 + 200 * t, 400, 1100);
    for (const auto* part : {&kPartA, &kPartB}) {
      for (int i = 0; i < 4; ++i) {
        const Eigen::Vector3d p = R * Eigen::Vector3d((*part)[i][0], (*part)[i][1], (*part)[i][2]) +
                                  (part == &kPartA ? ta : tb);
        out.insert(out.end(), {p.x(), p.y(), p.z()});
      }
    }
  }
  return out;
}

std::unique_ptr<SimStudioSource> MakeSource(bool paced, int64_t frames, SourceFaults faults = {},
                                            double encoder_rate_hz = 0) {
  std::vector<Camera> cams = Cameras();
  std::vector<sim::MotorPair> motors(cams.size());
  std::vector<Eigen::Vector2d> home;
  for (const auto& c : cams) home.emplace_back(c.pan(), c.tilt());
  sim::SimStudioOptions so;
  if (encoder_rate_hz > 0) so.encoder_rate_hz = encoder_rate_hz;
  auto studio = std::make_unique<sim::SimStudio>(cams, motors, home, so);
  return std::make_unique<SimStudioSource>(std::move(studio), Motion(300), 8, paced, frames, faults);
}

StudioOptions Options() {
  StudioOptions o;
  o.extract_threads = 2;
  o.label.num_threads = 1;
  return o;
}

TEST(Pipeline, LabelsMatchGroundTruthOnAShortRun) {
  auto src = MakeSource(false, 120);
  StudioOptions o = Options();
  o.every_frame = true;
  o.take_path = std::string(::testing::TempDir()) + "/pipe_" + std::to_string(::getpid()) + ".ptmt";
  ::unlink(o.take_path.c_str());
  Studio st(src.get(), src.get(), Cameras(), Model(), {0, 1, 2, 3, 4, 5, 6, 7}, o);
  std::string why;
  ASSERT_TRUE(st.Start(&why)) << why;
  st.Wait();
  EXPECT_EQ(st.processed(), 120);
  EXPECT_EQ(st.dropped_input(), 0);
  EXPECT_EQ(st.recorded(), 120);
  const Accuracy& a = st.accuracy();
  ASSERT_EQ(a.frames, 120);
  EXPECT_GE(a.reconstructed, 0.99 * a.marker_frames);
  EXPECT_LT(std::sqrt(a.sum_sq_error_mm2 / a.reconstructed), 1.0);  // true cameras: sub-mm
  EXPECT_GE(a.labeled_correct, 0.99 * a.reconstructed);
  EXPECT_EQ(a.labeled_wrong, 0);
  EXPECT_TRUE(st.errors().empty());
  ::unlink(o.take_path.c_str());
}

// The frames a pipeline in lock step processes: the source delivers one frame, then `k` more
// while each frame is processed; a frame that finds `depth` frames queued is dropped.
std::vector<int64_t> LockstepProcessed(int64_t num_frames, int depth, int k) {
  std::vector<int64_t> queue, processed;
  int64_t delivered = 0;
  auto deliver = [&] {
    if (delivered >= num_frames) return;
    if (static_cast<int>(queue.size()) < depth) queue.push_back(delivered);
    ++delivered;
  };
  deliver();
  while (!queue.empty()) {
    const int64_t f = queue.front();
    queue.erase(queue.begin());
    for (int i = 0; i < k; ++i) deliver();
    processed.push_back(f);
  }
  return processed;
}

TEST(Pipeline, DropsAtTheInputWhenAStageIsSlowAndAccountsForEveryFrame) {
  // The processing stage takes 3 frame periods (lock step: the source delivers 3 frames per
  // frame processed), the queue holds 4: after the queue fills, 2 of every 3 frames are dropped,
  // and exactly which ones is determined.
  const int64_t n = 262;
  auto src = MakeSource(false, n);
  StudioOptions o = Options();
  o.lockstep_frames = 3;
  o.queue_depth = 4;
  Studio st(src.get(), src.get(), Cameras(), Model(), {}, o);
  std::vector<int64_t> seen;
  st.SetFrameCallback([&](const FrameRecord& r) { seen.push_back(r.frame_index); });
  std::string why;
  ASSERT_TRUE(st.Start(&why));
  st.Wait();
  const std::vector<int64_t> want = LockstepProcessed(n, 4, 3);
  EXPECT_EQ(seen, want);
  EXPECT_EQ(st.processed(), static_cast<int64_t>(want.size()));
  EXPECT_EQ(st.dropped_input(), n - static_cast<int64_t>(want.size()));
  EXPECT_EQ(st.dropped_input(), 171);  // from frame 6 on, 2 of every 3
  EXPECT_EQ(st.processed() + st.dropped_input(), n);
  EXPECT_EQ(st.Status().frames_in, n);
}

TEST(Pipeline, LockstepOfOneFrameDropsNothing) {
  auto src = MakeSource(false, 50);
  StudioOptions o = Options();
  o.lockstep_frames = 1;
  o.queue_depth = 1;
  Studio st(src.get(), src.get(), Cameras(), Model(), {}, o);
  std::string why;
  ASSERT_TRUE(st.Start(&why));
  st.Wait();
  EXPECT_EQ(st.processed(), 50);
  EXPECT_EQ(st.dropped_input(), 0);
}

TEST(Pipeline, EveryFrameProcessesAllFramesLate) {
  auto src = MakeSource(true, 100);
  StudioOptions o = Options();
  o.slow_stage_us = 6000;
  o.every_frame = true;
  Studio st(src.get(), src.get(), Cameras(), Model(), {}, o);
  std::string why;
  ASSERT_TRUE(st.Start(&why));
  st.Wait();
  EXPECT_EQ(st.dropped_input(), 0);
  EXPECT_EQ(st.processed(), 100);
}

TEST(Pipeline, StoppedCameraIsLeftOutAndTheOthersGoOn) {
  SourceFaults f;
  f.stop_camera = 2;
  f.stop_after_frames = 20;
  auto src = MakeSource(false, 60, f);
  StudioOptions o = Options();
  o.every_frame = true;
  Studio st(src.get(), src.get(), Cameras(), Model(), {0, 1, 2, 3, 4, 5, 6, 7}, o);
  std::string why;
  ASSERT_TRUE(st.Start(&why));
  st.Wait();
  EXPECT_EQ(st.processed(), 60);
  const auto snap = st.Status();
  EXPECT_EQ(snap.missing_camera_frames, 40);
  const auto msgs = src->TakeMessages();
  ASSERT_EQ(msgs.size(), 1u);
  EXPECT_NE(msgs[0].find("cam2"), std::string::npos);
  EXPECT_GE(st.accuracy().labeled_correct, 0.95 * st.accuracy().reconstructed);
}

TEST(Pipeline, LateCameraInReplayIsLeftOutNotWaitedFor) {
  // Pre-render 30 frames, replay paced with camera 1 late by 20 ms every 20th frame (bound 5 ms):
  // its thread really sleeps, so it misses that frame and the few after it while it catches up.
  auto render = MakeSource(false, 30);
  std::vector<MemoryReplaySource::Frame> frames;
  SourceFrame sf;
  while (render->Next(&sf)) {
    MemoryReplaySource::Frame fr;
    fr.timestamp_ns = sf.timestamp_ns;
    fr.encoder.resize(sf.images.size());
    for (size_t c = 0; c < sf.images.size(); ++c) {
      const auto& im = sf.images[c];
      fr.images.push_back(std::make_shared<std::vector<uint8_t>>(im.data, im.data + im.width * im.height));
      fr.encoder[c] = sf.encoder[c];
    }
    frames.push_back(std::move(fr));
  }
  SourceFaults f;
  f.late_camera = 1;
  f.late_ms = 20;
  f.late_every = 20;
  MemoryReplaySource replay(std::move(frames), 512, 512, 262.0, true, 60, 5.0, f);
  StudioOptions o = Options();
  o.every_frame = true;
  Studio st(&replay, &replay, Cameras(), Model(), {}, o);
  std::vector<FrameRecord> records;
  st.SetFrameCallback([&](const FrameRecord& r) { records.push_back(r); });
  std::string why;
  ASSERT_TRUE(st.Start(&why));
  st.Wait();
  EXPECT_EQ(st.processed(), 60);
  ASSERT_EQ(records.size(), 60u);
  // Camera 1's frames 0, 20 and 40 come after their frames were assembled, whatever the load: left
  // out as late. (A loaded machine may make other camera-frames late too; each is counted.)
  for (int k : {0, 20, 40}) EXPECT_EQ(records[k].cameras[1].state, CameraState::kLate) << k;
  int64_t late = 0, used = 0;
  for (const auto& r : records)
    for (const auto& c : r.cameras) {
      late += c.state == CameraState::kLate;
      used += c.state == CameraState::kUsed;
    }
  const auto snap = st.Status();
  EXPECT_EQ(snap.late_camera_frames, late);
  EXPECT_EQ(late + used, 60 * 4);  // every camera-frame used or late: none missing, pose known
  EXPECT_EQ(snap.missing_camera_frames, 0);
  EXPECT_EQ(st.head_counters()[1].late, std::count_if(records.begin(), records.end(), [](const FrameRecord& r) {
              return r.cameras[1].state == CameraState::kLate;
            }));
}

// Encoder samples 10 ms apart (a poller that fell behind) give poses that are used but counted
// as doubtful, per head, and said in the report; samples 1 ms apart give none.
TEST(Pipeline, PosesAcrossWideEncoderGapsAreCountedAsDoubtful) {
  for (const double rate_hz : {100.0, 1000.0}) {
    auto src = MakeSource(false, 40, {}, rate_hz);
    Studio st(src.get(), src.get(), Cameras(), Model(), {}, Options());
    std::string why;
    ASSERT_TRUE(st.Start(&why)) << why;
    st.Wait();
    int64_t doubtful = 0;
    for (const HeadCounters& h : st.head_counters()) doubtful += h.wide_gap + h.held_past_newest;
    if (rate_hz < 150) {
      // The source delivers the samples up to each exposure: held by 0-10 ms, beyond 3 ms doubtful.
      EXPECT_GT(doubtful, 40) << "4 cameras x 40 frames";
      EXPECT_NE(st.Report().find("head pose doubtful:"), std::string::npos) << st.Report();
    } else {
      EXPECT_EQ(doubtful, 0);
      EXPECT_EQ(st.Report().find("head pose doubtful:"), std::string::npos) << st.Report();
    }
  }
}

// The skeleton stage: every frame's record carries one segment per bone, solved from the part
// poses the labeler found (the root segment is its part's pose carried by the fixed segment
// frame), and the live joint angles match the same skeleton solved on the true part poses.
TEST(Pipeline, SkeletonStageFillsSegmentsThatMatchTheTruth) {
  label::BodyModel m = Model();
  label::LinkModel link;
  link.part_a = 0;
  link.part_b = 1;
  label::LinkJoint joint;
  joint.local_a = {0, 200, 50};
  joint.local_b = {0, -200, -50};
  joint.tolerance_mm = 50;
  joint.sigma_mm = 2;
  link.joints.push_back(joint);
  m.links.push_back(link);
  skeleton::SkeletonOptions sko;
  sko.root = "a";
  const skeleton::Skeleton sk = skeleton::BuildSkeleton(m, sko);
  ASSERT_EQ(sk.num_bones(), 2);

  auto src = MakeSource(false, 120);
  StudioOptions o = Options();
  o.every_frame = true;
  o.skeleton = sk;
  Studio st(src.get(), src.get(), Cameras(), m, {0, 1, 2, 3, 4, 5, 6, 7}, o);
  std::vector<FrameRecord> seen;  // filled on the output thread, read after Wait()
  st.SetFrameCallback([&](const FrameRecord& r) { seen.push_back(r); });
  std::string why;
  ASSERT_TRUE(st.Start(&why)) << why;
  st.Wait();
  ASSERT_EQ(seen.size(), 120u);
  int both_found = 0;
  for (const FrameRecord& r : seen) {
    ASSERT_EQ(r.segments.size(), 2u);
    ASSERT_EQ(r.parts.size(), 2u);
    if (!r.parts[0].found || !r.parts[1].found) continue;
    ++both_found;
    for (const SegmentRecord& s : r.segments) {
      EXPECT_TRUE(s.valid);
      EXPECT_FALSE(s.estimated);
    }
    Eigen::Matrix3d R;
    for (int i = 0; i < 3; ++i)
      for (int k = 0; k < 3; ++k) R(i, k) = r.parts[0].rotation[3 * i + k];
    const Eigen::Vector3d t(r.parts[0].translation_mm[0], r.parts[0].translation_mm[1],
                            r.parts[0].translation_mm[2]);
    const Eigen::Vector3d origin = R * sk.bones[0].joint_in_part + t;
    const Eigen::Matrix3d world_from_segment = R * sk.bones[0].part_from_segment;
    for (int i = 0; i < 3; ++i) {
      EXPECT_NEAR(r.segments[0].joint_mm[i], origin[i], 1e-9);
      for (int k = 0; k < 3; ++k)
        EXPECT_NEAR(r.segments[0].world_from_segment[3 * i + k], world_from_segment(i, k), 1e-12);
    }
  }
  EXPECT_GE(both_found, 110);
  const SkeletonAccuracy& a = st.skeleton_accuracy();
  EXPECT_EQ(a.frames, 120);
  EXPECT_EQ(a.bone_frames_valid, 240);
  for (int b = 0; b < 2; ++b) {
    const JointErrors& e = a.observed[static_cast<size_t>(b)];
    EXPECT_GE(e.frames, 110) << b;
    EXPECT_LT(std::sqrt(e.sum_sq_rot_deg2 / e.frames), 0.5) << b;  // sub-mm markers: tenths of a degree
  }
  EXPECT_NE(st.Report().find("skeleton (labeled->joint angles)"), std::string::npos);
  EXPECT_TRUE(st.errors().empty());
}

}  // namespace
}  // namespace ptm::studio
