#include "ptm/sim/motor.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace ptm::sim {

bool MotorAxisOptions::Check(std::string* why) const {
  auto fail = [&](const std::string& m) {
    if (why) *why = "MotorAxisOptions." + m;
    return false;
  };
  auto s = [](double v) { return std::to_string(v); };
  if (!(inertia_kgm2 > 0.0)) return fail("inertia_kgm2 must be > 0, got " + s(inertia_kgm2));
  if (!(damping_nms >= 0.0)) return fail("damping_nms must be >= 0, got " + s(damping_nms));
  if (!std::isfinite(load_torque_nm)) return fail("load_torque_nm must be finite");
  if (!(max_torque_nm > 0.0)) return fail("max_torque_nm must be > 0, got " + s(max_torque_nm));
  if (!(control_rate_hz >= 1000.0 && control_rate_hz <= 1e6))
    return fail("control_rate_hz must be in [1000, 1e6], got " + s(control_rate_hz));
  if (!(rise_time_s > 0.0)) return fail("rise_time_s must be > 0, got " + s(rise_time_s));
  if (!(rise_time_s * control_rate_hz >= 5.0))
    return fail("rise_time_s " + s(rise_time_s) + " is shorter than 5 control periods at " +
                s(control_rate_hz) + " Hz");
  if (!(overshoot > 0.0 && overshoot < 1.0))
    return fail("overshoot must be in (0, 1), got " + s(overshoot));
  if (!(integral_time_s >= 0.0))
    return fail("integral_time_s must be >= 0, got " + s(integral_time_s));
  if (!(max_velocity_rad_s >= 0.0))
    return fail("max_velocity_rad_s must be >= 0, got " + s(max_velocity_rad_s));
  if (!(max_acceleration_rad_s2 >= 0.0))
    return fail("max_acceleration_rad_s2 must be >= 0, got " + s(max_acceleration_rad_s2));
  if (counts_per_rev < 4)
    return fail("counts_per_rev must be >= 4, got " + std::to_string(counts_per_rev));
  if (!(min_angle_rad < max_angle_rad))
    return fail("min_angle_rad " + s(min_angle_rad) + " must be < max_angle_rad " +
                s(max_angle_rad));
  return true;
}

namespace {
double ZetaOfOvershoot(double m) {
  const double l = std::log(m);
  return -l / std::sqrt(M_PI * M_PI + l * l);
}
PidGains GainsOf(const MotorAxisOptions& o, double zeta, double omega_n) {
  PidGains g;
  g.zeta = zeta;
  g.omega_n = omega_n;
  g.kp = o.inertia_kgm2 * omega_n * omega_n;
  g.kd = std::max(0.0, 2.0 * zeta * omega_n * o.inertia_kgm2 - o.damping_nms);
  g.ki = o.integral_time_s > 0.0 ? g.kp / o.integral_time_s : 0.0;
  return g;
}
}  // namespace

PidGains SeedGains(const MotorAxisOptions& o) {
  const double zeta = ZetaOfOvershoot(o.overshoot);
  return GainsOf(o, zeta, (1.0 - 0.4167 * zeta + 2.917 * zeta * zeta) / o.rise_time_s);
}

StepMetrics SimulateSmallStep(const MotorAxisOptions& options, const PidGains& gains) {
  MotorAxisOptions o = options;
  o.max_velocity_rad_s = 0.0;
  o.max_acceleration_rad_s2 = 0.0;
  o.load_torque_nm = 0.0;
  o.counts_per_rev = int64_t{1} << 50;  // effectively unquantised
  o.min_angle_rad = -10.0;
  o.max_angle_rad = 10.0;
  // A step small enough never to saturate the torque.
  const double step = std::min(0.01, 0.5 * o.max_torque_nm / std::max(gains.kp, 1e-9));
  MotorAxis axis(o, gains, 0.0);
  axis.SetTarget(step);
  const int64_t dt_ns = std::max<int64_t>(1, axis.control_period_ns() / 8);
  const int64_t end_ns = std::llround(25.0 * o.rise_time_s * 1e9);
  double prev_q = 0.0, t10 = NAN, t90 = NAN, peak = 0.0;
  for (int64_t t = dt_ns; t <= end_ns; t += dt_ns) {
    axis.AdvanceTo(t);
    const double q = axis.angle_rad() / step;
    auto crossing = [&](double level) {
      return (t - dt_ns + dt_ns * (level - prev_q) / (q - prev_q)) * 1e-9;
    };
    if (std::isnan(t10) && q >= 0.1) t10 = crossing(0.1);
    if (std::isnan(t90) && q >= 0.9) t90 = crossing(0.9);
    peak = std::max(peak, q);
    prev_q = q;
  }
  return {t90 - t10, peak - 1.0};
}

PidGains DesignGains(const MotorAxisOptions& o) {
  PidGains g = SeedGains(o);
  const double zeta_spec = ZetaOfOvershoot(o.overshoot);
  double zeta = g.zeta, omega_n = g.omega_n;
  for (int it = 0; it < 40; ++it) {
    const StepMetrics m = SimulateSmallStep(o, g);
    if (!(m.rise_time_s > 0.0)) break;
    const bool rise_ok = std::abs(m.rise_time_s / o.rise_time_s - 1.0) < 0.005;
    const bool over_ok = std::abs(m.overshoot - o.overshoot) < 0.005 * std::max(o.overshoot, 0.02);
    if (rise_ok && over_ok) break;
    omega_n *= m.rise_time_s / o.rise_time_s;
    const double zeta_meas =
        m.overshoot > 1e-6 ? ZetaOfOvershoot(std::min(m.overshoot, 0.99)) : 1.0;
    zeta = std::clamp(zeta + 0.8 * (zeta_spec - zeta_meas), 0.05, 2.0);
    g = GainsOf(o, zeta, omega_n);
  }
  return g;
}

MotorAxis::MotorAxis(const MotorAxisOptions& options, double angle_rad) : options_(options) {
  std::string why;
  if (!options.Check(&why)) throw std::invalid_argument("MotorAxis: " + why);
  gains_ = DesignGains(options);
  Init(angle_rad);
}

MotorAxis::MotorAxis(const MotorAxisOptions& options, const PidGains& gains, double angle_rad)
    : options_(options), gains_(gains) {
  std::string why;
  if (!options.Check(&why)) throw std::invalid_argument("MotorAxis: " + why);
  Init(angle_rad);
}

void MotorAxis::Init(double angle_rad) {
  period_ns_ = std::max<int64_t>(1, std::llround(1e9 / options_.control_rate_hz));
  resolution_rad_ = 2.0 * M_PI / static_cast<double>(options_.counts_per_rev);
  const double dt = period_ns_ * 1e-9;
  velocity_filter_ = 1.0 - std::exp(-10.0 * gains_.omega_n * dt);
  Reset(angle_rad, 0);
}

void MotorAxis::Reset(double angle_rad, int64_t timestamp_ns) {
  time_ns_ = timestamp_ns;
  next_tick_ns_ = timestamp_ns;
  angle_ = angle_rad;
  velocity_ = 0.0;
  target_ = ref_ = std::clamp(angle_rad, options_.min_angle_rad, options_.max_angle_rad);
  ref_vel_ = ref_acc_ = 0.0;
  velocity_est_ = 0.0;
  // Steady state of holding the angle: with integral action the integrator already carries the
  // load torque (a head that has been standing at home), so a simulation starts without a sag.
  integral_ = gains_.ki > 0.0 ? options_.load_torque_nm / gains_.ki : 0.0;
  torque_ = gains_.ki > 0.0 ? std::clamp(options_.load_torque_nm, -options_.max_torque_nm,
                                         options_.max_torque_nm)
                            : 0.0;
  last_counts_ = Quantise(angle_rad);
  history_.clear();  // the past before a reset is not this axis's
}

void MotorAxis::SetTarget(double angle_rad) {
  if (!std::isfinite(angle_rad)) return;
  target_ = std::clamp(angle_rad, options_.min_angle_rad, options_.max_angle_rad);
}

int64_t MotorAxis::Quantise(double angle) const {
  return static_cast<int64_t>(std::floor(angle / resolution_rad_ + 0.5));
}

EncoderReading MotorAxis::ReadEncoder() const {
  EncoderReading r;
  r.timestamp_ns = time_ns_;
  r.counts = Quantise(angle_);
  r.angle_rad = static_cast<double>(r.counts) * resolution_rad_;
  return r;
}

void MotorAxis::Propagate(double tau, int64_t dt_ns, double* angle, double* velocity) const {
  if (dt_ns <= 0) return;
  const double t = dt_ns * 1e-9;
  const double J = options_.inertia_kgm2, b = options_.damping_nms;
  if (b > 1e-12) {
    // w(t) = w_inf + (w0 - w_inf) e^{-a t},  a = b / J,  w_inf = tau / b.
    const double a = b / J;
    const double w_inf = tau / b;
    const double decay = -std::expm1(-a * t);  // 1 - e^{-a t}
    *angle += w_inf * t + (*velocity - w_inf) * decay / a;
    *velocity = w_inf + (*velocity - w_inf) * (1.0 - decay);
  } else {
    const double acc = tau / J;
    *angle += *velocity * t + 0.5 * acc * t * t;
    *velocity += acc * t;
  }
}

void MotorAxis::Integrate(int64_t dt_ns) {
  Propagate(torque_ - options_.load_torque_nm, dt_ns, &angle_, &velocity_);
}

void MotorAxis::KeepHistory(int64_t history_ns) {
  history_ns_ = std::max<int64_t>(0, history_ns);
  if (history_ns_ == 0) history_.clear();
}

double MotorAxis::AngleAt(int64_t t_ns) const {
  if (t_ns == time_ns_) return angle_;
  if (t_ns > time_ns_ || history_.empty() || t_ns < history_.front().timestamp_ns) return NAN;
  auto it = std::upper_bound(history_.begin(), history_.end(), t_ns,
                             [](int64_t t, const TickState& s) { return t < s.timestamp_ns; });
  const TickState& s = *(it - 1);
  double angle = s.angle_rad, velocity = s.velocity_rad_s;
  Propagate(s.net_torque_nm, t_ns - s.timestamp_ns, &angle, &velocity);
  return angle;
}

void MotorAxis::ControlTick() {
  const double dt = period_ns_ * 1e-9;
  const double vmax = options_.max_velocity_rad_s, amax = options_.max_acceleration_rad_s2;
  // Reference generator.
  if (vmax <= 0.0 && amax <= 0.0) {
    ref_ = target_;
    ref_vel_ = ref_acc_ = 0.0;
  } else {
    const double v_lim = vmax > 0.0 ? vmax : INFINITY;
    const double a_lim = amax > 0.0 ? amax : INFINITY;
    const double e = target_ - ref_;
    // Fastest velocity from which the reference, braking by a_lim dt per tick, still stops at
    // the target: the discrete braking distance from v = n a dt is a dt^2 n (n + 1) / 2.
    double v_des;
    if (std::isfinite(a_lim)) {
      const double adt = a_lim * dt;
      v_des = adt * (std::sqrt(0.25 + 2.0 * std::abs(e) / (adt * dt)) - 0.5);
    } else {
      v_des = std::abs(e) / dt;
    }
    v_des = std::copysign(std::min(v_des, v_lim), e);
    double dv = v_des - ref_vel_;
    if (std::isfinite(a_lim)) dv = std::clamp(dv, -a_lim * dt, a_lim * dt);
    const double v_new = ref_vel_ + dv;
    const double step = v_new * dt;
    // Land exactly on the target instead of dithering around it.
    if ((e >= 0.0 && step >= e) || (e <= 0.0 && step <= e)) {
      ref_acc_ = std::clamp(-ref_vel_ / dt, -a_lim, a_lim);
      ref_ = target_;
      ref_vel_ = 0.0;
    } else {
      ref_acc_ = dv / dt;
      ref_ += step;
      ref_vel_ = v_new;
    }
  }
  // Encoder feedback.
  const int64_t counts = Quantise(angle_);
  const double q = static_cast<double>(counts) * resolution_rad_;
  const double w_raw = static_cast<double>(counts - last_counts_) * resolution_rad_ / dt;
  last_counts_ = counts;
  velocity_est_ += velocity_filter_ * (w_raw - velocity_est_);
  // PID with derivative on the measurement and feed-forward of the reference motion.
  const double e = ref_ - q;
  const double J = options_.inertia_kgm2, b = options_.damping_nms;
  double tau = gains_.kp * e + gains_.ki * (integral_ + e * dt) +
               gains_.kd * (ref_vel_ - velocity_est_) + J * ref_acc_ + b * ref_vel_;
  const double tmax = options_.max_torque_nm;
  if (std::abs(tau) < tmax) {
    integral_ += e * dt;  // anti-windup: integrate only while unsaturated
  }
  torque_ = std::clamp(tau, -tmax, tmax);
}

void MotorAxis::AdvanceTo(int64_t timestamp_ns) {
  while (next_tick_ns_ <= timestamp_ns) {
    Integrate(next_tick_ns_ - time_ns_);
    time_ns_ = next_tick_ns_;
    ControlTick();
    next_tick_ns_ += period_ns_;
    if (history_ns_ > 0) {
      history_.push_back({time_ns_, angle_, velocity_, torque_ - options_.load_torque_nm});
      while (history_.front().timestamp_ns < time_ns_ - history_ns_) history_.pop_front();
    }
  }
  if (timestamp_ns > time_ns_) {
    Integrate(timestamp_ns - time_ns_);
    time_ns_ = timestamp_ns;
  }
}

void MotorAxis::Step(double dt_s) {
  if (!(dt_s > 0.0)) return;
  AdvanceTo(time_ns_ + std::llround(dt_s * 1e9));
}

PanTiltUnit::PanTiltUnit(const MotorAxisOptions& pan, const MotorAxisOptions& tilt, double pan_rad,
                         double tilt_rad)
    : pan_(pan, pan_rad), tilt_(tilt, tilt_rad) {}

void PanTiltUnit::Reset(double pan_rad, double tilt_rad, int64_t timestamp_ns) {
  pan_.Reset(pan_rad, timestamp_ns);
  tilt_.Reset(tilt_rad, timestamp_ns);
}

void PanTiltUnit::SetTarget(double pan_rad, double tilt_rad) {
  pan_.SetTarget(pan_rad);
  tilt_.SetTarget(tilt_rad);
}

void PanTiltUnit::Step(double dt_s) {
  pan_.Step(dt_s);
  tilt_.Step(dt_s);
}

void PanTiltUnit::AdvanceTo(int64_t timestamp_ns) {
  pan_.AdvanceTo(timestamp_ns);
  tilt_.AdvanceTo(timestamp_ns);
}

void PanTiltUnit::KeepHistory(int64_t history_ns) {
  pan_.KeepHistory(history_ns);
  tilt_.KeepHistory(history_ns);
}

bool PanTiltUnit::AnglesAt(int64_t timestamp_ns, double* pan_rad, double* tilt_rad) const {
  *pan_rad = pan_.AngleAt(timestamp_ns);
  *tilt_rad = tilt_.AngleAt(timestamp_ns);
  return std::isfinite(*pan_rad) && std::isfinite(*tilt_rad);
}

}  // namespace ptm::sim
