// The tracking controller in closed loop with the simulated motors (in-process, no Modbus).
#include "ptm/hw/tracking.h"

#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "ptm/sim/motor.h"

namespace ptm::hw {
namespace {

constexpr double kRate = 262.0;

std::vector<PanTiltHead> Heads() {
  std::vector<PanTiltHead> heads;
  for (int i = 0; i < 4; ++i) {
    const double a = M_PI / 4 + i * M_PI / 2;
    PanTiltHead h = PanTiltHead::CeilingMounted(Eigen::Vector3d(3300 * std::cos(a), 3300 * std::sin(a), 3000),
                                                a + M_PI);
    h.pan_limits = {-170 * M_PI / 180, 170 * M_PI / 180};
    h.tilt_limits = {-10 * M_PI / 180, 85 * M_PI / 180};
    heads.push_back(h);
  }
  return heads;
}

// A cloud of markers around a centre.
PointsX3 Body(const Eigen::Vector3d& centre, int n = 20) {
  PointsX3 p(n, 3);
  for (int i = 0; i < n; ++i) {
    const double t = 2 * M_PI * i / n;
    p.row(i) = (centre + Eigen::Vector3d(200 * std::cos(t), 200 * std::sin(t), -800 + 1600.0 * i / n)).transpose();
  }
  return p;
}

double AxisErrorRad(const PanTiltHead& h, double pan, double tilt, const Eigen::Vector3d& p) {
  const Eigen::Vector3d c = h.CamFromWorld(pan, tilt) * p;
  return std::atan2(std::hypot(c.x(), c.y()), c.z());
}

struct Loop {
  std::vector<PanTiltHead> heads = Heads();
  std::vector<sim::PanTiltUnit> motors;
  TrackingController ctl;
  int64_t frame = 0;

  explicit Loop(TrackingOptions o = {})
      : ctl(Heads(), std::vector<Eigen::Vector2d>(4, Eigen::Vector2d(0.0, 0.5)), o) {
    for (int i = 0; i < 4; ++i) motors.emplace_back(sim::MotorAxisOptions{}, sim::MotorAxisOptions{}, 0.0, 0.5);
  }
  int64_t Now() const { return static_cast<int64_t>(std::llround(frame * 1e9 / kRate)); }
  // One frame: the controller sees the markers at t_k (no reconstruction latency here) and its
  // commands reach the motors at once; the motors run until the next frame.
  const std::vector<HeadCommand>& Step(const PointsX3& markers) {
    std::vector<Eigen::Vector2d> measured;
    for (auto& m : motors) measured.emplace_back(m.pan().ReadEncoder().angle_rad, m.tilt().ReadEncoder().angle_rad);
    const auto& cmds = ctl.Update(markers, Now(), measured);
    for (int i = 0; i < 4; ++i) {
      if (cmds[i].available) motors[i].SetTarget(cmds[i].pan_rad, cmds[i].tilt_rad);
    }
    ++frame;
    for (auto& m : motors) m.AdvanceTo(Now());
    return cmds;
  }
};

TEST(TrackingController, RejectsBadInput) {
  TrackingOptions o;
  o.deadband_rad = -1;
  EXPECT_THROW(TrackingController(Heads(), std::vector<Eigen::Vector2d>(4), o), std::invalid_argument);
  EXPECT_THROW(TrackingController(Heads(), std::vector<Eigen::Vector2d>(3)), std::invalid_argument);
  TrackingController ok(Heads(), std::vector<Eigen::Vector2d>(4, Eigen::Vector2d(0, 0.5)));
  EXPECT_THROW(ok.SetRegion(4, {}), std::invalid_argument);
  EXPECT_THROW(ok.SetLatency(-0.1), std::invalid_argument);
}

TEST(TrackingController, KeepsAWalkingSubjectOnEveryOpticalAxis) {
  Loop loop;
  // Walk at 1.4 m/s along a line across the floor, after standing 0.5 s at the start.
  const Eigen::Vector3d start(-2000, -1000, 1000), velocity(1400 * 0.8, 1400 * 0.6, 0);
  double worst_after_settle = 0, worst_without_prediction = 0;
  for (int k = 0; k < 3 * 262; ++k) {
    const double t = k / kRate;
    const Eigen::Vector3d c = start + velocity * std::max(0.0, t - 0.5);
    loop.Step(Body(c));
    if (t > 1.0) {
      for (int i = 0; i < 4; ++i) {
        const auto& m = loop.motors[i];
        worst_after_settle = std::max(worst_after_settle,
                                      AxisErrorRad(loop.heads[i], m.pan().angle_rad(), m.tilt().angle_rad(), c));
      }
    }
    (void)worst_without_prediction;
  }
  EXPECT_EQ(loop.ctl.mode(), TrackMode::kTracking);
  // Half of the 46 degree field of view is 0.40 rad; the subject stays well inside it.
  EXPECT_LT(worst_after_settle, 0.05) << "rad";
  EXPECT_EQ(loop.ctl.log().size(), static_cast<size_t>(3 * 262 * 4));
  EXPECT_TRUE(loop.ctl.log().back().has_measured);
}

TEST(TrackingController, PredictionReducesLagOverTheLatency) {
  // With a 40 ms latency between exposure and command, the constant-velocity prediction keeps
  // the axis on the subject; without it the axis lags by v L / distance.
  auto lag = [](double latency_model_s) {
    TrackingOptions o;
    o.latency_s = latency_model_s;
    Loop loop(o);
    const int delay_frames = static_cast<int>(std::lround(0.040 * kRate));
    std::vector<PointsX3> queue;
    double sum = 0;
    int n = 0;
    for (int k = 0; k < 4 * 262; ++k) {
      const Eigen::Vector3d c(-2000 + 1500 * k / kRate, 0, 1000);
      queue.push_back(Body(c));
      const PointsX3 seen = k >= delay_frames ? queue[k - delay_frames] : queue[0];
      loop.Step(seen);
      if (k > 2 * 262) {
        const auto& m = loop.motors[0];
        sum += AxisErrorRad(loop.heads[0], m.pan().angle_rad(), m.tilt().angle_rad(), c);
        ++n;
      }
    }
    return sum / n;
  };
  const double with = lag(0.040), without = lag(0.0);
  EXPECT_LT(with, 0.5 * without) << "with " << with << " without " << without;
}

TEST(TrackingController, DeadbandKeepsTheHeadsStillForAStandingSubject) {
  Loop loop;
  std::mt19937 rng(3);
  std::normal_distribution<double> noise(0.0, 2.0);  // mm of marker noise and sway
  const Eigen::Vector3d c(500, 300, 1000);
  for (int k = 0; k < 262; ++k) loop.Step(Body(c));  // settle
  const auto settled = loop.ctl.commands();
  for (int k = 0; k < 262; ++k) {
    PointsX3 b = Body(c);
    for (Eigen::Index i = 0; i < b.size(); ++i) b.data()[i] += noise(rng);
    loop.Step(b);
  }
  for (int i = 0; i < 4; ++i) {
    EXPECT_EQ(loop.ctl.commands()[i].pan_rad, settled[i].pan_rad) << i;
    EXPECT_EQ(loop.ctl.commands()[i].tilt_rad, settled[i].tilt_rad) << i;
  }
  // Without the dead-band the same noise moves the commands.
  TrackingOptions o;
  o.deadband_rad = 0.0;
  Loop jitter(o);
  for (int k = 0; k < 262; ++k) jitter.Step(Body(c));
  const auto before = jitter.ctl.commands();
  for (int k = 0; k < 50; ++k) {
    PointsX3 b = Body(c);
    for (Eigen::Index i = 0; i < b.size(); ++i) b.data()[i] += noise(rng);
    jitter.Step(b);
  }
  EXPECT_NE(jitter.ctl.commands()[0].pan_rad, before[0].pan_rad);
}

TEST(TrackingController, CommandsRespectVelocityAndAccelerationLimits) {
  TrackingOptions o;
  o.max_velocity_rad_s = 2.0;
  o.max_acceleration_rad_s2 = 40.0;
  Loop loop(o);
  std::vector<double> pan;
  // The subject jumps from one corner to the other (a relabel): the heads slew, limited.
  for (int k = 0; k < 2 * 262; ++k) {
    const Eigen::Vector3d c = k < 30 ? Eigen::Vector3d(-2000, -2000, 1000) : Eigen::Vector3d(2000, 2000, 1000);
    pan.push_back(loop.Step(Body(c))[1].pan_rad);
  }
  const double dt = 1 / kRate;
  double vmax = 0, amax = 0;
  for (size_t k = 1; k < pan.size(); ++k) {
    const double v = (pan[k] - pan[k - 1]) / dt;
    vmax = std::max(vmax, std::abs(v));
    if (k > 1) amax = std::max(amax, std::abs(v - (pan[k - 1] - pan[k - 2]) / dt) / dt);
  }
  EXPECT_LE(vmax, 2.0 * (1 + 1e-6));  // (frame times are whole ns)
  EXPECT_GT(vmax, 1.9);  // and it uses the speed it has
  // The arrival step ends a profile that is whole steps only to within one step: 5 %.
  EXPECT_LE(amax, 40.0 * 1.05);
  EXPECT_NEAR(pan.back(), loop.ctl.commands()[1].goal_pan_rad, 1e-12);
}

TEST(TrackingController, HoldsThenSearchesWhenTheSubjectIsLost) {
  TrackingOptions o;
  o.lost_hold_s = 0.3;
  Loop loop(o);
  for (int k = 0; k < 262; ++k) loop.Step(Body(Eigen::Vector3d(1000, 0, 1000)));
  const auto tracked = loop.ctl.commands();
  PointsX3 none = PointsX3::Constant(20, 3, NAN);
  for (int k = 0; k < 50; ++k) loop.Step(none);  // 0.19 s
  EXPECT_EQ(loop.ctl.mode(), TrackMode::kHolding);
  EXPECT_EQ(loop.ctl.commands()[0].pan_rad, tracked[0].pan_rad);
  EXPECT_TRUE(std::isnan(loop.ctl.predicted_target().x()));
  double moved = 0;
  for (int k = 0; k < 262; ++k) {
    loop.Step(none);
    moved = std::max(moved, std::abs(loop.ctl.commands()[0].pan_rad - tracked[0].pan_rad));
  }
  EXPECT_EQ(loop.ctl.mode(), TrackMode::kSearching);
  EXPECT_GT(moved, 0.3);  // the search sweeps the floor
  // Found again: back to tracking, on the subject.
  const Eigen::Vector3d c(-1500, 1000, 1000);
  for (int k = 0; k < 262; ++k) loop.Step(Body(c));
  EXPECT_EQ(loop.ctl.mode(), TrackMode::kTracking);
  const auto& m = loop.motors[0];
  EXPECT_LT(AxisErrorRad(loop.heads[0], m.pan().angle_rad(), m.tilt().angle_rad(), c), 0.02);
}

TEST(TrackingController, AssignedRegionAimsAtItsMarkers) {
  Loop loop;
  AimRegion feet;
  for (int i = 0; i < 5; ++i) feet.marker_indices.push_back(i);  // the lowest markers of Body()
  loop.ctl.SetRegion(2, feet);
  const Eigen::Vector3d c(0, 0, 1000);
  PointsX3 b = Body(c);
  for (int k = 0; k < 262; ++k) loop.Step(b);
  const Eigen::Vector3d feet_centre = b.topRows(5).colwise().mean().transpose();
  const auto& m2 = loop.motors[2];
  EXPECT_LT(AxisErrorRad(loop.heads[2], m2.pan().angle_rad(), m2.tilt().angle_rad(), feet_centre), 0.01);
  EXPECT_GT(AxisErrorRad(loop.heads[2], m2.pan().angle_rad(), m2.tilt().angle_rad(), c), 0.05);
  const auto& m0 = loop.motors[0];
  EXPECT_LT(AxisErrorRad(loop.heads[0], m0.pan().angle_rad(), m0.tilt().angle_rad(), c), 0.01);
}

TEST(TrackingController, UnreachableTargetIsApproachedWithinTheLimits) {
  Loop loop;
  // Straight below camera 0: needs tilt 90 deg, beyond its 85 deg limit.
  const Eigen::Vector3d below = loop.heads[0].WorldFromCam(0, 0).t - Eigen::Vector3d(0, 0, 2000);
  for (int k = 0; k < 262; ++k) loop.Step(Body(below));
  const HeadCommand& c = loop.ctl.commands()[0];
  EXPECT_FALSE(c.reachable);
  EXPECT_LE(c.tilt_rad, loop.heads[0].tilt_limits.max + 1e-12);
  EXPECT_NEAR(c.tilt_rad, loop.heads[0].tilt_limits.max, 0.05);
}

TEST(TrackingController, AnUnavailableHeadIsNotAimedAndResumesFromWhereItIs) {
  Loop loop;
  const Eigen::Vector3d c1(-1000, 500, 1000), c2(1500, -1000, 1000);
  for (int k = 0; k < 262; ++k) loop.Step(Body(c1));
  EXPECT_EQ(loop.ctl.num_covering(), 4);
  EXPECT_TRUE(loop.ctl.available(1));
  EXPECT_THROW(loop.ctl.SetAvailable(4, false), std::invalid_argument);
  EXPECT_THROW(loop.ctl.available(-1), std::invalid_argument);

  loop.ctl.SetAvailable(1, false);  // e.g. its drive went into alarm
  const HeadCommand frozen = loop.ctl.commands()[1];
  loop.ctl.ClearLog();
  loop.motors[1].SetTarget(frozen.pan_rad + 0.6, frozen.tilt_rad);  // meanwhile turned by hand
  for (int k = 0; k < 262; ++k) {
    const auto& cmds = loop.Step(Body(c2));
    ASSERT_FALSE(cmds[1].available);
    ASSERT_EQ(cmds[1].pan_rad, frozen.pan_rad);
    ASSERT_EQ(cmds[1].tilt_rad, frozen.tilt_rad);
  }
  EXPECT_EQ(loop.ctl.num_covering(), 3);
  for (int i : {0, 2, 3}) {
    const auto& m = loop.motors[i];
    EXPECT_LT(AxisErrorRad(loop.heads[i], m.pan().angle_rad(), m.tilt().angle_rad(), c2), 0.02) << i;
  }
  int unavailable_entries = 0;
  for (const TrackingLogEntry& e : loop.ctl.log()) unavailable_entries += !e.available;
  EXPECT_EQ(unavailable_entries, 262);

  // Available again, it starts from where it was turned to.
  const double moved_pan = loop.motors[1].pan().ReadEncoder().angle_rad;
  ASSERT_NEAR(moved_pan, frozen.pan_rad + 0.6, 1e-3);
  loop.ctl.SetAvailable(1, true);
  const auto& first = loop.Step(Body(c2));
  EXPECT_TRUE(first[1].available);
  EXPECT_NEAR(first[1].pan_rad, moved_pan, 0.01) << "restarted from the measured angle";
  for (int k = 0; k < 262; ++k) loop.Step(Body(c2));
  const auto& m = loop.motors[1];
  EXPECT_LT(AxisErrorRad(loop.heads[1], m.pan().angle_rad(), m.tilt().angle_rad(), c2), 0.02);
  EXPECT_EQ(loop.ctl.num_covering(), 4);
}

}  // namespace
}  // namespace ptm::hw
