#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "core/calibration.h"
#include "core/sample.h"

namespace pedonav::core {

// A change of walking direction, eased in and out; positive turns right (clockwise seen from
// above).
struct Turn {
  double start_s = 0.0;  // from the start of the walk
  double angle_rad = 0.0;
  double duration_s = 1.5;
};

// A walk with the phone held in front, screen up, and how its sensors err. The walker stands still,
// walks `steps` strides (one vertical-acceleration cycle each) covering about `distance_m`, then
// stands still again. Speeds ramp up and down over ramp_s; the phone bobs, surges, sways and
// wobbles at the step frequency as a hand-held phone does.
struct WalkScenario {
  std::string name;
  double still_before_s = 1.0;
  double walk_s = 50.0;
  double still_after_s = 0.7;
  int steps = 88;
  double distance_m = 66.0;
  double ramp_s = 1.0;
  std::vector<Turn> turns;
  double phone_pitch_rad = 0.0;      // top edge raised towards the walker's eyes
  double vertical_accel_mps2 = 3.0;  // amplitudes of the gait at the step frequency
  double forward_accel_mps2 = 1.5;
  double lateral_accel_mps2 = 0.5;  // at half the step frequency (left/right strides)
  double wobble_rad = 0.03;         // hand pitch/roll oscillation
  double accel_rate_hz = 50.0;
  double gyro_rate_hz = 67.0;
  double timing_jitter = 0.1;  // of the sampling interval, uniform
  Calibration sensor_errors;   // raw = K ⊙ true + b
  double accel_noise_mps2 = 0.03;
  double gyro_noise_radps = 0.003;
  std::uint64_t seed = 1;
};

struct WalkTruth {
  int steps = 0;
  std::vector<std::int64_t> step_t_ns;                         // impact peaks
  double distance_m = 0.0;                                     // path length of the walker
  Eigen::Vector2d final_position_m = Eigen::Vector2d::Zero();  // local frame of the simulation
  double final_heading_rad = 0.0;
  double duration_s = 0.0;
};

struct SimulatedWalk {
  std::vector<Sample> accelerometer;  // raw, with the scenario's sensor errors
  std::vector<Sample> gyroscope;
  // What a linear-acceleration sensor (gravity removed, as phyphox's "Acceleration (without g)")
  // would give at the accelerometer's times: the true motion in the body frame plus the same
  // level of white noise, without the calibration errors (phones derive it from fused sensors).
  std::vector<Sample> linear_accelerometer;
  WalkTruth truth;
};

SimulatedWalk simulate_walk(const WalkScenario& scenario);

// The paper's experiment: 66 m straight, 88 steps, 51.7 s, 50 Hz / 67 Hz, its K and b.
WalkScenario corridor_scenario();
// A 15 m square walked clockwise: four right turns, ending where it started.
WalkScenario square_scenario();
std::optional<WalkScenario> scenario_by_name(std::string_view name);

}  // namespace pedonav::core
