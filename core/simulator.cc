#include "core/simulator.h"

#include <Eigen/Geometry>
#include <cmath>
#include <numbers>
#include <random>

#include "core/ins.h"

namespace pedonav::core {
namespace {

constexpr double kPi = std::numbers::pi;

// A value and its first two time derivatives.
struct Jet {
  double value = 0.0;
  double rate = 0.0;
  double accel = 0.0;
};

Jet product(const Jet& a, const Jet& b) {
  return {a.value * b.value, a.rate * b.value + a.value * b.rate,
          a.accel * b.value + 2.0 * a.rate * b.rate + a.value * b.accel};
}

Jet sine(double amplitude, double omega, double phase, double t) {
  const double s = std::sin(omega * t + phase);
  const double c = std::cos(omega * t + phase);
  return {amplitude * s, amplitude * omega * c, -amplitude * omega * omega * s};
}

// 0 → 1 over the first ramp_s of the walk, 1 → 0 over the last, (1 − cos)/2 shaped.
Jet ramp(double tau, double walk_s, double ramp_s) {
  if (tau <= 0.0 || tau >= walk_s) return {};
  const double k = kPi / ramp_s;
  if (tau < ramp_s) {
    return {(1.0 - std::cos(k * tau)) / 2.0, k / 2.0 * std::sin(k * tau),
            k * k / 2.0 * std::cos(k * tau)};
  }
  const double to_end = walk_s - tau;
  if (to_end < ramp_s) {
    return {(1.0 - std::cos(k * to_end)) / 2.0, -k / 2.0 * std::sin(k * to_end),
            k * k / 2.0 * std::cos(k * to_end)};
  }
  return {1.0, 0.0, 0.0};
}

// Heading ψ(τ), clockwise: each turn's rate follows (1 − cos) over its duration.
Jet heading(const std::vector<Turn>& turns, double tau) {
  Jet psi;
  for (const Turn& turn : turns) {
    const double x = (tau - turn.start_s) / turn.duration_s;
    if (x <= 0.0) continue;
    if (x >= 1.0) {
      psi.value += turn.angle_rad;
      continue;
    }
    const double w = 2.0 * kPi;
    psi.value += turn.angle_rad * (x - std::sin(w * x) / w);
    psi.rate += turn.angle_rad / turn.duration_s * (1.0 - std::cos(w * x));
    psi.accel += turn.angle_rad / (turn.duration_s * turn.duration_s) * w * std::sin(w * x);
  }
  return psi;
}

Eigen::Matrix3d rot_x(double a) { return Eigen::AngleAxisd(a, Eigen::Vector3d::UnitX()).matrix(); }
Eigen::Matrix3d rot_y(double a) { return Eigen::AngleAxisd(a, Eigen::Vector3d::UnitY()).matrix(); }
Eigen::Matrix3d rot_z(double a) { return Eigen::AngleAxisd(a, Eigen::Vector3d::UnitZ()).matrix(); }

// The ideal motion of the phone at one instant.
struct Kinematics {
  Eigen::Vector3d specific_force_body_mps2;
  Eigen::Vector3d linear_accel_body_mps2;  // without gravity, as a linear-acceleration sensor
  Eigen::Vector3d angular_rate_body_radps;
  double walker_speed_mps = 0.0;
  double heading_rad = 0.0;
};

class WalkModel {
 public:
  explicit WalkModel(const WalkScenario& s)
      : s_(s),
        omega_(2.0 * kPi * s.steps / s.walk_s),
        mean_speed_mps_(s.distance_m / (s.walk_s - s.ramp_s)) {}

  Kinematics at(double t_s) const {
    const double tau = t_s - s_.still_before_s;  // time into the walk
    const bool walking = tau > 0.0 && tau < s_.walk_s;
    const Jet envelope = ramp(tau, s_.walk_s, s_.ramp_s);
    const Jet psi = heading(s_.turns, std::clamp(tau, 0.0, s_.walk_s));
    const double half_omega = omega_ / 2.0;

    // Walker speed along the path: mean plus a surge at the step frequency.
    const double surge_mps = s_.forward_accel_mps2 / omega_;
    const Jet speed = product(envelope, {mean_speed_mps_, 0.0, 0.0});
    const Jet surge = product(envelope, sine(surge_mps, omega_, 0.0, tau));
    const double u = speed.value + surge.value;
    const double u_rate = speed.rate + surge.rate;
    // Sideways sway and vertical bob of the phone.
    const Jet lateral = product(
        envelope, sine(s_.lateral_accel_mps2 / (half_omega * half_omega), half_omega, 0.0, tau));
    // Impact peaks mid-cycle: `steps` of them, the walk starting and ending between two.
    const double vertical_accel = walking ? -s_.vertical_accel_mps2 * std::cos(omega_ * tau) : 0.0;

    const Eigen::Vector3d forward(std::sin(psi.value), std::cos(psi.value), 0.0);
    const Eigen::Vector3d right(std::cos(psi.value), -std::sin(psi.value), 0.0);
    // p = c + l·right + h·Z with c' = u·forward; differentiate twice.
    const Eigen::Vector3d accel_world =
        (u_rate - 2.0 * lateral.rate * psi.rate - lateral.value * psi.accel) * forward +
        (u * psi.rate + lateral.accel - lateral.value * psi.rate * psi.rate) * right +
        Eigen::Vector3d(0.0, 0.0, vertical_accel);

    // world_from_body = Rz(−ψ)·Rx(pitch + α)·Ry(β): α, β the hand's wobble.
    const Jet alpha = product(envelope, sine(s_.wobble_rad, omega_, 0.5, tau));
    const Jet beta = product(envelope, sine(0.7 * s_.wobble_rad, half_omega, 0.0, tau));
    const Eigen::Matrix3d rx = rot_x(s_.phone_pitch_rad + alpha.value);
    const Eigen::Matrix3d ry = rot_y(beta.value);
    const Eigen::Matrix3d world_from_body = rot_z(-psi.value) * rx * ry;
    const Eigen::Vector3d rate_body =
        ry.transpose() * (rx.transpose() * Eigen::Vector3d(0.0, 0.0, -psi.rate) +
                          Eigen::Vector3d(alpha.rate, 0.0, 0.0)) +
        Eigen::Vector3d(0.0, beta.rate, 0.0);

    const Eigen::Vector3d gravity_world(0.0, 0.0, kStandardGravityMps2);
    return {world_from_body.transpose() * (accel_world + gravity_world),
            world_from_body.transpose() * accel_world, rate_body, u, psi.value};
  }

  double duration_s() const { return s_.still_before_s + s_.walk_s + s_.still_after_s; }
  double step_period_s() const { return s_.walk_s / s_.steps; }

 private:
  const WalkScenario& s_;
  double omega_;
  double mean_speed_mps_;
};

std::vector<std::int64_t> sample_times(double rate_hz, double jitter, double duration_s,
                                       std::mt19937_64& rng) {
  std::uniform_real_distribution<double> unit(-0.5, 0.5);
  const double period_s = 1.0 / rate_hz;
  const double offset_s = (unit(rng) + 0.5) * period_s;
  std::vector<std::int64_t> times;
  for (int k = 0;; ++k) {
    const double t_s = offset_s + k * period_s + jitter * period_s * unit(rng);
    if (t_s > duration_s) break;
    times.push_back(static_cast<std::int64_t>(std::llround(t_s * kNsPerS)));
  }
  return times;
}

}  // namespace

SimulatedWalk simulate_walk(const WalkScenario& scenario) {
  const WalkModel model(scenario);
  std::mt19937_64 rng(scenario.seed);
  std::normal_distribution<double> gaussian(0.0, 1.0);
  const auto noise = [&](double sigma) {
    return Eigen::Vector3d(sigma * gaussian(rng), sigma * gaussian(rng), sigma * gaussian(rng));
  };

  SimulatedWalk walk;
  for (const std::int64_t t_ns :
       sample_times(scenario.accel_rate_hz, scenario.timing_jitter, model.duration_s(), rng)) {
    const Eigen::Vector3d truth = model.at(ns_to_s(t_ns)).specific_force_body_mps2;
    walk.accelerometer.push_back(
        {t_ns, Sensor::kAccelerometer,
         distort(scenario.sensor_errors.accelerometer, truth) + noise(scenario.accel_noise_mps2)});
  }
  for (const std::int64_t t_ns :
       sample_times(scenario.gyro_rate_hz, scenario.timing_jitter, model.duration_s(), rng)) {
    const Eigen::Vector3d truth = model.at(ns_to_s(t_ns)).angular_rate_body_radps;
    walk.gyroscope.push_back(
        {t_ns, Sensor::kGyroscope,
         distort(scenario.sensor_errors.gyroscope, truth) + noise(scenario.gyro_noise_radps)});
  }

  // The linear acceleration at the accelerometer's times, with its own noise draws so the other
  // streams stay what they were for a seed.
  std::mt19937_64 linear_rng(scenario.seed ^ 0x9e3779b97f4a7c15ULL);
  for (const Sample& sample : walk.accelerometer) {
    const Eigen::Vector3d truth = model.at(ns_to_s(sample.t_ns)).linear_accel_body_mps2;
    const double sigma = scenario.accel_noise_mps2;
    walk.linear_accelerometer.push_back(
        {sample.t_ns, Sensor::kAccelerometer,
         truth + Eigen::Vector3d(sigma * gaussian(linear_rng), sigma * gaussian(linear_rng),
                                 sigma * gaussian(linear_rng))});
  }

  // Truth: the walker's path integrated at 1 kHz (trapezoid on speed and heading).
  WalkTruth& truth = walk.truth;
  truth.steps = scenario.steps;
  for (int k = 0; k < scenario.steps; ++k) {
    const double t_s = scenario.still_before_s + (k + 0.5) * model.step_period_s();
    truth.step_t_ns.push_back(static_cast<std::int64_t>(std::llround(t_s * kNsPerS)));
  }
  constexpr double kTruthStepS = 1e-3;
  Kinematics previous = model.at(0.0);
  for (double t_s = kTruthStepS; t_s <= model.duration_s() + 1e-12; t_s += kTruthStepS) {
    const Kinematics current = model.at(t_s);
    const double speed_mps = 0.5 * (previous.walker_speed_mps + current.walker_speed_mps);
    const double heading_rad = 0.5 * (previous.heading_rad + current.heading_rad);
    truth.distance_m += speed_mps * kTruthStepS;
    truth.final_position_m +=
        speed_mps * kTruthStepS * Eigen::Vector2d(std::sin(heading_rad), std::cos(heading_rad));
    previous = current;
  }
  truth.final_heading_rad = previous.heading_rad;
  truth.duration_s = model.duration_s();
  return walk;
}

WalkScenario corridor_scenario() {
  WalkScenario scenario;
  scenario.name = "corridor";
  scenario.phone_pitch_rad = 14.7 * kPi / 180.0;
  scenario.sensor_errors = saleh2012_calibration();
  return scenario;
}

WalkScenario square_scenario() {
  WalkScenario scenario;
  scenario.name = "square";
  scenario.steps = 80;
  scenario.distance_m = 60.0;
  scenario.walk_s = 46.0;
  scenario.sensor_errors = saleh2012_calibration();
  // A corner every 15 m: at the mean speed, after the half ramp lost at the start.
  const double side_s = 15.0 / (scenario.distance_m / (scenario.walk_s - scenario.ramp_s));
  for (int corner = 1; corner <= 3; ++corner) {
    const double at_s = scenario.ramp_s / 2.0 + corner * side_s;
    scenario.turns.push_back({at_s - 0.75, kPi / 2.0, 1.5});
  }
  return scenario;
}

std::optional<WalkScenario> scenario_by_name(std::string_view name) {
  if (name == "corridor") return corridor_scenario();
  if (name == "square") return square_scenario();
  return std::nullopt;
}

}  // namespace pedonav::core
