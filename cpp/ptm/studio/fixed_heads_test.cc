// Fixed cameras (no pan-tilt head, no driver): their frames are posed at their home angles and
// reconstructed like any other, without a head system to answer for them; moving heads beside
// them keep their own indices.
#include "ptm/studio/fixed_heads.h"

#include <gtest/gtest.h>

#include "ptm/studio/pipeline.h"
#include "ptm/studio/studio_testing.h"

namespace ptm::studio {
namespace {

// Four markers of one rigid part drifting across the floor, mm, at 262 Hz.
std::vector<double> Motion(int frames) {
  const double local[4][3] = {{0, 0, 0}, {130, 0, 0}, {20, 95, 0}, {40, 30, 70}};
  std::vector<double> out;
  for (int k = 0; k < frames; ++k)
    for (const auto& p : local) out.insert(out.end(), {p[0] - 200 + k * 2.0, p[1], p[2] + 1000});
  return out;
}

label::BodyModel Model() { return testing::OnePartModel(); }

// The simulated studio's frames as a live camera would deliver them: images, no encoder samples.
std::unique_ptr<MemoryReplaySource> LiveLikeFrames(const std::vector<Camera>& cams, int n) {
  std::vector<sim::MotorPair> motors(cams.size());
  std::vector<Eigen::Vector2d> home;
  for (const auto& c : cams) home.emplace_back(c.pan(), c.tilt());
  sim::SimStudioOptions so;
  so.encoder_rate_hz = 0;
  SimStudioSource render(std::make_unique<sim::SimStudio>(cams, motors, home, so), Motion(n), 4, false, n);
  std::vector<MemoryReplaySource::Frame> frames;
  SourceFrame sf;
  int w = 0, h = 0;
  while (render.Next(&sf)) {
    MemoryReplaySource::Frame fr;
    fr.timestamp_ns = sf.timestamp_ns;
    fr.truth = sf.truth;
    fr.encoder.resize(sf.images.size());
    for (const auto& im : sf.images) {
      w = im.width;
      h = im.height;
      fr.images.push_back(std::make_shared<std::vector<uint8_t>>(im.data, im.data + size_t(w) * h));
    }
    frames.push_back(std::move(fr));
  }
  return std::make_unique<MemoryReplaySource>(std::move(frames), w, h, 262.0, false, n, 20.0);
}

StudioOptions Options() {
  StudioOptions o;
  o.every_frame = true;
  o.label.num_threads = 1;
  return o;
}

TEST(FixedHeads, FixedCamerasAreReconstructedAtTheirHomePose) {
  const std::vector<Camera> cams = testing::RingOfCameras(4);
  auto frames = LiveLikeFrames(cams, 60);
  std::vector<FixedPose> poses;
  for (const auto& c : cams) poses.push_back({true, c.pan(), c.tilt()});
  FixedPoseSource src(frames.get(), poses);
  FixedHeads heads(poses, nullptr);
  Studio st(&src, &heads, cams, Model(), {0, 1, 2, 3}, Options());
  std::string why;
  ASSERT_TRUE(st.Start(&why)) << why;
  st.Wait();
  EXPECT_EQ(st.processed(), 60);
  const Accuracy& a = st.accuracy();
  ASSERT_GT(a.marker_frames, 0);
  EXPECT_GE(a.reconstructed, 0.95 * a.marker_frames);
  EXPECT_LT(std::sqrt(a.sum_sq_error_mm2 / a.reconstructed), 1.0);
  for (const auto& h : st.head_counters()) {
    EXPECT_EQ(h.pose_unknown, 0);
    EXPECT_EQ(h.waits, 0);  // nothing to wait for
  }
}

TEST(FixedHeads, WithoutThePosesTheSameFramesHaveNoPose) {
  const std::vector<Camera> cams = testing::RingOfCameras(4);
  auto frames = LiveLikeFrames(cams, 20);
  Studio st(frames.get(), frames.get(), cams, Model(), {0, 1, 2, 3}, Options());
  std::string why;
  ASSERT_TRUE(st.Start(&why)) << why;
  st.Wait();
  EXPECT_EQ(st.accuracy().reconstructed, 0);
  for (const auto& h : st.head_counters()) EXPECT_EQ(h.pose_unknown, 20);
}

TEST(FixedHeads, MovingHeadsKeepTheirOwnIndices) {
  const std::vector<Camera> two = testing::RingOfCameras(2);
  auto moving = LiveLikeFrames(two, 2);  // a head system of two heads
  const std::vector<FixedPose> poses = {{true, 0.1, 0.2}, {false}, {true}, {false}};
  FixedHeads heads(poses, moving.get());
  EXPECT_EQ(heads.num_heads(), 4);
  EXPECT_EQ(heads.moving_index(0), -1);
  EXPECT_EQ(heads.moving_index(1), 0);
  EXPECT_EQ(heads.moving_index(3), 1);
  EXPECT_EQ(heads.State(0), "ok");
  EXPECT_EQ(heads.State(3), "replay");  // the moving head system's
  EXPECT_FALSE(heads.Aimable(2));
  EXPECT_TRUE(heads.Aimable(1));
  EXPECT_THROW(FixedHeads(poses, nullptr), std::invalid_argument);
}

TEST(FixedHeads, PoseSourceStampsOnlyTheFixedCameras) {
  const std::vector<Camera> cams = testing::RingOfCameras(2);
  auto frames = LiveLikeFrames(cams, 3);
  FixedPoseSource src(frames.get(), {{true, 0.25, -0.5}, {false}});
  SourceFrame f;
  ASSERT_TRUE(src.Next(&f));
  ASSERT_EQ(f.encoder.size(), 2u);
  ASSERT_EQ(f.encoder[0].size(), 1u);
  EXPECT_EQ(f.encoder[0][0].timestamp_ns, f.timestamp_ns);
  EXPECT_EQ(f.encoder[0][0].pan_rad, 0.25);
  EXPECT_EQ(f.encoder[0][0].tilt_rad, -0.5);
  EXPECT_TRUE(f.encoder[1].empty());
  EXPECT_THROW(FixedPoseSource(frames.get(), {{true}}), std::invalid_argument);
}

}  // namespace
}  // namespace ptm::studio
