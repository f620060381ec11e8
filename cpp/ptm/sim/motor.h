// A direct-drive pan or tilt axis: rigid rotor with inertia and viscous friction, driven by a
// torque-saturated PID position loop that runs at a fixed rate, fed by a velocity/acceleration-
// limited reference, read back through a quantising encoder. Transport-free: a Modbus server
// (ptm/hw) or the simulated studio own a MotorAxis and call SetTarget / Step / ReadEncoder.
//
// Plant (between controller ticks the torque is held, zero-order hold):
//   J dw/dt = tau - b w - tau_load,   dq/dt = w          (integrated in closed form)
// Controller, every 1/control_rate_hz s, on the encoder angle q_e (quantised to 2 pi / cpr):
//   reference r, r_dot: the target approached at |r_dot| <= v_max, |r_ddot| <= a_max
//     (time-optimal with braking; limits 0 = off, then r jumps to the target)
//   tau = Kp (r - q_e) + Ki sum((r - q_e) dt) + Kd (r_dot - w_e) + J r_ddot + b r_dot
//   saturated at +-max_torque (integration stops while saturated: anti-windup)
//   w_e: encoder velocity, first-order low-pass at 10 omega_n.
// Gains from the specified closed-loop response. With the derivative on the measurement the
// continuous PD loop is the pure second-order system J s^2 + (b + Kd) s + Kp, so the seed is
//   zeta = -ln(M) / sqrt(pi^2 + ln^2 M),      M the fractional overshoot
//   omega_n = (1 - 0.4167 zeta + 2.917 zeta^2) / t_r,   t_r the 10-90 % rise time
//   Kp = J omega_n^2,  Kd = 2 zeta omega_n J - b,  Ki = Kp / integral_time_s
// (Franklin, Powell, Emami-Naeini, "Feedback Control of Dynamic Systems", rise-time fit 3.4).
// Sampling, the velocity filter and the integral change that response by several percent, so
// DesignGains() then refines (omega_n, zeta) by simulating the sampled loop's small-step response
// (no quantisation, no limits) until its rise time and overshoot match the specification to 0.5 %.
// The tests check the full axis (quantised encoder, saturation, load) against the specification.
#pragma once

#include <cstdint>
#include <deque>
#include <string>

namespace ptm::sim {

struct MotorAxisOptions {
  // Rotor + load inertia about the axis, kg m^2.
  double inertia_kgm2 = 0.004;
  // Viscous friction, N m s / rad.
  double damping_nms = 0.002;
  // Constant load torque (e.g. tilt imbalance), N m.
  double load_torque_nm = 0.0;
  // Peak torque of the drive; the command saturates here, N m.
  double max_torque_nm = 4.0;
  // PID loop rate, Hz (>= 1000).
  double control_rate_hz = 2000.0;
  // Closed-loop 10-90 % rise time for a small step (gain design), s.
  double rise_time_s = 0.015;
  // Closed-loop fractional overshoot for a small step (gain design), e.g. 0.05 = 5 %.
  double overshoot = 0.05;
  // PID integral time Ti = Kp / Ki, s (0 = no integral action).
  double integral_time_s = 0.3;
  // Reference velocity limit, rad/s (0 = unlimited).
  double max_velocity_rad_s = 8.0;
  // Reference acceleration limit, rad/s^2 (0 = unlimited).
  double max_acceleration_rad_s2 = 300.0;
  // Encoder counts per revolution (quantisation 2 pi / counts_per_rev).
  int64_t counts_per_rev = 1 << 17;
  // Soft limits: targets are clamped into [min_angle_rad, max_angle_rad].
  double min_angle_rad = -3.14159265358979;
  double max_angle_rad = 3.14159265358979;

  bool Check(std::string* why = nullptr) const;
};

// One encoder reading: the count latched at timestamp_ns and the angle it stands for.
struct EncoderReading {
  int64_t timestamp_ns = 0;
  int64_t counts = 0;
  double angle_rad = 0.0;  // counts * 2 pi / counts_per_rev
};

// PID gains derived from MotorAxisOptions (see the header comment).
struct PidGains {
  double kp = 0.0;  // N m / rad
  double ki = 0.0;  // N m / (rad s)
  double kd = 0.0;  // N m s / rad
  double zeta = 0.0;
  double omega_n = 0.0;  // rad/s
};
// Gains meeting options.rise_time_s and options.overshoot (seed + sampled-loop refinement).
PidGains DesignGains(const MotorAxisOptions& options);
// The analytic continuous-time seed only.
PidGains SeedGains(const MotorAxisOptions& options);

// Rise time (10-90 %) and overshoot of a small step of the axis with the given gains, simulated
// with a finely sampled plant; used by DesignGains and the tests.
struct StepMetrics {
  double rise_time_s = 0.0;
  double overshoot = 0.0;
};
StepMetrics SimulateSmallStep(const MotorAxisOptions& options, const PidGains& gains);

class MotorAxis {
 public:
  explicit MotorAxis(const MotorAxisOptions& options, double angle_rad = 0.0);
  // With explicit gains instead of DesignGains(options).
  MotorAxis(const MotorAxisOptions& options, const PidGains& gains, double angle_rad);

  // Puts the axis at rest at `angle_rad` with the target there, at time `timestamp_ns`, in the
  // steady state of holding it (with integral action, the integrator carries the load torque).
  void Reset(double angle_rad, int64_t timestamp_ns = 0);
  // Commands a new target angle (clamped to the soft limits); takes effect at the next tick.
  void SetTarget(double angle_rad);
  // Changes the constant load torque from now on (a disturbance: a cable pull, a knock), N m.
  void SetLoadTorque(double load_torque_nm) { options_.load_torque_nm = load_torque_nm; }
  // Advances the simulation by dt seconds (rounded to ns), running every controller tick that
  // falls within it at its exact time.
  void Step(double dt_s);
  // Advances the simulation to timestamp_ns (no-op if already there or past).
  void AdvanceTo(int64_t timestamp_ns);
  // The encoder reading at the current time.
  EncoderReading ReadEncoder() const;
  // Keeps the state of every controller tick of the last `history_ns` (0 = none, the default),
  // so AngleAt can give the true angle at a time the axis has already advanced past (a renderer
  // that runs late must draw the pose at the exposure time, not at the time it runs).
  void KeepHistory(int64_t history_ns);
  // True angle at timestamp_ns, for timestamp_ns in [oldest kept tick, timestamp_ns()]: the plant
  // re-integrated from the last tick at or before it with that tick's torque (what AdvanceTo
  // computes); NaN outside (or without a history, unless timestamp_ns == timestamp_ns()).
  double AngleAt(int64_t timestamp_ns) const;

  // True (continuous, unquantised) state.
  double angle_rad() const { return angle_; }
  double velocity_rad_s() const { return velocity_; }
  double target_rad() const { return target_; }
  double reference_rad() const { return ref_; }
  double torque_nm() const { return torque_; }
  int64_t timestamp_ns() const { return time_ns_; }
  const PidGains& gains() const { return gains_; }
  const MotorAxisOptions& options() const { return options_; }
  int64_t control_period_ns() const { return period_ns_; }

 private:
  void Init(double angle_rad);
  // Plant over dt_ns with the net torque (drive - load) held: angle and velocity in place.
  void Propagate(double net_torque_nm, int64_t dt_ns, double* angle_rad, double* velocity_rad_s) const;
  void Integrate(int64_t dt_ns);
  void ControlTick();
  int64_t Quantise(double angle) const;

  MotorAxisOptions options_;
  PidGains gains_;
  int64_t period_ns_;
  double resolution_rad_;
  double velocity_filter_;  // low-pass coefficient per tick
  // State.
  int64_t time_ns_ = 0, next_tick_ns_ = 0;
  double angle_ = 0.0, velocity_ = 0.0, torque_ = 0.0;
  double target_ = 0.0, ref_ = 0.0, ref_vel_ = 0.0, ref_acc_ = 0.0;
  double integral_ = 0.0, velocity_est_ = 0.0;
  int64_t last_counts_ = 0;
  // Controller ticks kept for AngleAt (oldest first).
  struct TickState {
    int64_t timestamp_ns;
    double angle_rad, velocity_rad_s, net_torque_nm;
  };
  int64_t history_ns_ = 0;
  std::deque<TickState> history_;
};

// Angles of both axes of a head at one time.
struct PanTiltReading {
  EncoderReading pan;
  EncoderReading tilt;
};

// The two axes of one pan-tilt head, stepped together.
class PanTiltUnit {
 public:
  PanTiltUnit(const MotorAxisOptions& pan, const MotorAxisOptions& tilt, double pan_rad = 0.0,
              double tilt_rad = 0.0);

  void Reset(double pan_rad, double tilt_rad, int64_t timestamp_ns = 0);
  void SetTarget(double pan_rad, double tilt_rad);
  void Step(double dt_s);
  void AdvanceTo(int64_t timestamp_ns);
  PanTiltReading ReadEncoders() const { return {pan_.ReadEncoder(), tilt_.ReadEncoder()}; }
  // Both axes (see MotorAxis::KeepHistory / AngleAt).
  void KeepHistory(int64_t history_ns);
  // True angles at timestamp_ns; false (NaN) outside either axis's history.
  bool AnglesAt(int64_t timestamp_ns, double* pan_rad, double* tilt_rad) const;

  MotorAxis& pan() { return pan_; }
  MotorAxis& tilt() { return tilt_; }
  const MotorAxis& pan() const { return pan_; }
  const MotorAxis& tilt() const { return tilt_; }

 private:
  MotorAxis pan_, tilt_;
};

}  // namespace ptm::sim
