#include "ptm/sim/motor.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <vector>

namespace ptm::sim {
namespace {

struct StepResponse {
  double rise_time_s = NAN;  // 10 % -> 90 %
  double overshoot = NAN;    // fraction of the step
  double final_error = NAN;  // rad, at the end
};

StepResponse MeasureStep(const MotorAxisOptions& o, double step, double duration_s) {
  MotorAxis axis(o, 0.0);
  axis.SetTarget(step);
  const double dt = 1e-5;
  double t10 = NAN, t90 = NAN, peak = 0.0;
  for (double t = dt; t <= duration_s; t += dt) {
    axis.Step(dt);
    const double q = axis.angle_rad();
    if (std::isnan(t10) && q >= 0.1 * step) t10 = t;
    if (std::isnan(t90) && q >= 0.9 * step) t90 = t;
    peak = std::max(peak, q);
  }
  return {t90 - t10, (peak - step) / step, axis.angle_rad() - step};
}

MotorAxisOptions Unlimited(MotorAxisOptions o) {
  o.max_velocity_rad_s = 0.0;
  o.max_acceleration_rad_s2 = 0.0;
  return o;
}

TEST(MotorAxis, StepResponseMeetsConfiguredRiseTimeAndOvershoot) {
  struct Case {
    double rise_time_s, overshoot, control_rate_hz;
  };
  for (const Case& c :
       {Case{0.015, 0.05, 2000}, Case{0.030, 0.10, 1000}, Case{0.008, 0.02, 4000}}) {
    MotorAxisOptions o;
    o.rise_time_s = c.rise_time_s;
    o.overshoot = c.overshoot;
    o.control_rate_hz = c.control_rate_hz;
    const StepResponse r = MeasureStep(Unlimited(o), 0.02, 1.0);
    EXPECT_NEAR(r.rise_time_s, c.rise_time_s, 0.1 * c.rise_time_s)
        << "rise " << c.rise_time_s << " overshoot " << c.overshoot;
    EXPECT_NEAR(r.overshoot, c.overshoot, 0.015) << "rise " << c.rise_time_s;
    EXPECT_LT(std::abs(r.final_error), 2.0 * 2.0 * M_PI / o.counts_per_rev);
  }
}

TEST(MotorAxis, LargeMoveRespectsVelocityAndAccelerationLimits) {
  MotorAxisOptions o;
  o.max_velocity_rad_s = 3.0;
  o.max_acceleration_rad_s2 = 60.0;
  MotorAxis axis(o, 0.0);
  axis.SetTarget(1.0);
  double vmax = 0.0, amax = 0.0, prev_v = 0.0;
  double ref_vmax = 0.0, ref_amax = 0.0, prev_ref = 0.0, prev_ref_v = 0.0;
  const double dt = 1.0 / o.control_rate_hz;
  for (int i = 0; i < 2000; ++i) {
    axis.Step(dt);
    vmax = std::max(vmax, std::abs(axis.velocity_rad_s()));
    amax = std::max(amax, std::abs(axis.velocity_rad_s() - prev_v) / dt);
    prev_v = axis.velocity_rad_s();
    const double ref_v = (axis.reference_rad() - prev_ref) / dt;
    ref_vmax = std::max(ref_vmax, std::abs(ref_v));
    // (Excluded: the first Step, which holds the ticks at 0 and dt, and the last tick, which
    // lands the reference exactly on the target.)
    if (i > 0 && std::abs(1.0 - axis.reference_rad()) > 1e-3)
      ref_amax = std::max(ref_amax, std::abs(ref_v - prev_ref_v) / dt);
    prev_ref = axis.reference_rad();
    prev_ref_v = ref_v;
  }
  // The reference obeys the limits (to the discretisation of its velocity); the axis follows it
  // within its tracking error.
  EXPECT_LE(ref_vmax, 3.0 * (1 + 1e-9));
  EXPECT_LE(ref_amax, 60.0 * (1 + 1e-6));
  EXPECT_GE(ref_amax, 60.0 * 0.99);
  EXPECT_LE(vmax, 3.0 * 1.05);
  EXPECT_GE(vmax, 3.0 * 0.95);  // reaches the cruise velocity on a 1 rad move
  EXPECT_LE(amax, 60.0 * 1.35);
  EXPECT_NEAR(axis.angle_rad(), 1.0, 1e-4);
  // Time-optimal profile: 1 rad at 3 rad/s with 60 rad/s^2 ramps takes 1/3 + 3/60 = 0.383 s.
  MotorAxis b(o, 0.0);
  b.SetTarget(1.0);
  double t_arrive = NAN;
  for (int i = 1; i <= 2000; ++i) {
    b.Step(dt);
    if (std::isnan(t_arrive) && std::abs(b.angle_rad() - 1.0) < 1e-3) t_arrive = i * dt;
  }
  EXPECT_NEAR(t_arrive, 1.0 / 3.0 + 3.0 / 60.0, 0.04);
}

TEST(MotorAxis, EncoderQuantisesAndTimestamps) {
  MotorAxisOptions o;
  o.counts_per_rev = 4096;
  MotorAxis axis(o, 0.0);
  axis.SetTarget(0.3);
  const double res = 2.0 * M_PI / 4096;
  for (int i = 1; i <= 200; ++i) {
    axis.Step(0.000777);
    const EncoderReading r = axis.ReadEncoder();
    EXPECT_EQ(r.timestamp_ns, i * 777000LL);
    EXPECT_DOUBLE_EQ(r.angle_rad, r.counts * res);
    EXPECT_LE(std::abs(r.angle_rad - axis.angle_rad()), 0.5 * res + 1e-12);
  }
}

TEST(MotorAxis, IntegralActionRemovesLoadTorqueError) {
  MotorAxisOptions o;
  MotorAxis axis(o, 0.2);
  axis.Step(0.1);
  axis.SetLoadTorque(0.5);  // ~ a tilt imbalance appearing
  axis.Step(0.05);
  EXPECT_LT(axis.angle_rad() - 0.2, -1e-3);  // sags first
  axis.Step(3.0);
  EXPECT_NEAR(axis.angle_rad(), 0.2, 3 * 2.0 * M_PI / o.counts_per_rev);  // then recovers
  MotorAxisOptions p = o;
  p.integral_time_s = 0.0;
  MotorAxis pd(p, 0.2);
  pd.SetLoadTorque(0.5);
  pd.Step(3.0);
  EXPECT_NEAR(pd.angle_rad() - 0.2, -0.5 / pd.gains().kp, 1e-4);  // PD alone: tau / Kp droop
}

TEST(MotorAxis, StartsHoldingItsLoadWithoutSag) {
  MotorAxisOptions o;
  o.load_torque_nm = 0.3;
  MotorAxis axis(o, 0.6);
  double worst = 0.0;
  for (int i = 0; i < 1000; ++i) {
    axis.Step(1e-3);
    worst = std::max(worst, std::abs(axis.angle_rad() - 0.6));
  }
  EXPECT_LE(worst, 2.0 * 2.0 * M_PI / o.counts_per_rev);
}

TEST(MotorAxis, AngleAtAPastTimeIsTheAngleTheAxisHadThen) {
  // A twin advanced exactly to each probe time gives the angle there; the axis under test runs
  // past it first (in uneven steps, as a server thread does) and must still give that angle.
  MotorAxisOptions o;
  o.load_torque_nm = 0.05;
  MotorAxis late(o, 0.0), twin(o, 0.0);
  late.KeepHistory(50'000'000);
  late.SetTarget(0.8);
  twin.SetTarget(0.8);
  for (int64_t t = 0; t < 100'000'000; t += 3'700'000) {  // while the axis moves
    const int64_t probe = t + 1'234'567;  // between controller ticks
    late.AdvanceTo(probe + 9'876'543);    // ~10 ms "late"
    twin.AdvanceTo(probe);
    ASSERT_GT(std::abs(late.angle_rad() - twin.angle_rad()), 1e-6) << "not moving at " << t;
    EXPECT_NEAR(late.AngleAt(probe), twin.angle_rad(), 1e-12) << t;
    EXPECT_EQ(late.AngleAt(late.timestamp_ns()), late.angle_rad());
  }
  // Outside the kept span (too old, or ahead of the axis): unknown, never a guess.
  EXPECT_TRUE(std::isnan(late.AngleAt(late.timestamp_ns() - 60'000'000)));
  EXPECT_TRUE(std::isnan(late.AngleAt(late.timestamp_ns() + 1)));
  MotorAxis plain(o, 0.0);
  plain.AdvanceTo(10'000'000);
  EXPECT_TRUE(std::isnan(plain.AngleAt(5'000'000)));  // no history kept
  EXPECT_EQ(plain.AngleAt(10'000'000), plain.angle_rad());
}

TEST(MotorAxis, StepAndAdvanceToAgree) {
  MotorAxisOptions o;
  MotorAxis a(o, 0.0), b(o, 0.0);
  a.SetTarget(0.5);
  b.SetTarget(0.5);
  for (int i = 0; i < 1000; ++i) a.Step(1.0 / 3000);
  b.AdvanceTo(a.timestamp_ns());
  EXPECT_NEAR(a.angle_rad(), b.angle_rad(), 1e-12);  // same ticks, different integration splits
}

TEST(MotorAxis, TargetsAreClampedToSoftLimits) {
  MotorAxisOptions o;
  o.min_angle_rad = -0.5;
  o.max_angle_rad = 0.5;
  MotorAxis axis(o);
  axis.SetTarget(2.0);
  EXPECT_DOUBLE_EQ(axis.target_rad(), 0.5);
  axis.Step(2.0);
  EXPECT_NEAR(axis.angle_rad(), 0.5, 1e-3);
}

TEST(MotorAxisOptions, CheckNamesTheField) {
  MotorAxisOptions o;
  o.control_rate_hz = 500;
  std::string why;
  EXPECT_FALSE(o.Check(&why));
  EXPECT_NE(why.find("control_rate_hz"), std::string::npos);
  EXPECT_THROW(MotorAxis{o}, std::invalid_argument);
}

TEST(PanTiltUnit, AxesMoveIndependently) {
  MotorAxisOptions o;
  PanTiltUnit u(o, o, 0.1, 0.7);
  u.SetTarget(-0.2, 0.9);
  u.Step(1.0);
  const PanTiltReading r = u.ReadEncoders();
  EXPECT_NEAR(r.pan.angle_rad, -0.2, 1e-4);
  EXPECT_NEAR(r.tilt.angle_rad, 0.9, 1e-4);
  EXPECT_EQ(r.pan.timestamp_ns, 1000000000);
  EXPECT_EQ(r.tilt.timestamp_ns, 1000000000);
}

}  // namespace
}  // namespace ptm::sim
