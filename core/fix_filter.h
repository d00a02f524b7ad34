#pragma once

#include <Eigen/Core>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <optional>
#include <string_view>
#include <vector>

#include "core/step_positioner.h"

namespace pedonav::core {

enum class FixSource { kBle, kWifi, kQr, kGnss, kManual, kOther };
std::string_view fix_source_name(FixSource source);  // ble, wifi, qr, gnss, manual, other
std::optional<FixSource> parse_fix_source(std::string_view name);

// An absolute position of the walker at t_ns (the samples' clock), in the fixes' frame (metres, x
// east, y north), with accuracy_m the radius holding the truth with 68 % probability.
struct Fix {
  std::int64_t t_ns = 0;
  Eigen::Vector2d position_m = Eigen::Vector2d::Zero();
  double accuracy_m = 1.0;
  FixSource source = FixSource::kOther;
};

// Noise model of the dead-reckoning steps and the gate of the fixes. Chosen once on all the
// recordings of ../shared/data (docs/fixes.md), not per path, floor or walker.
struct FixFilterSettings {
  double position_noise_per_step_m_per_m = 0.2;  // white σ per axis, per metre of step
  double heading_bias_walk_rad = 0.03;           // random walk σ per √step
  double log_scale_walk = 0.004;                 // random walk σ of ln(scale) per √step
  double log_scale_prior_sigma = 0.15;           // the step-length model's spread over walkers
  double initial_heading_bias_sigma_rad = 0.5;   // around the two-fix estimate
  double gate_chi2 = 13.8;                       // χ²(2 dof) at 99.9 %
  double min_initial_leg_m = 3.0;                // two fixes closer give no heading
};

// The state after one step (or before the first one), estimated from the fixes up to it.
struct FilterRecord {
  std::int64_t t_ns = 0;  // the step's detection time; the start: the first step's minus 1 s
  double length_m = 0.0;  // of the step that led here (0 for the start)
  double heading_rad = 0.0;
  Eigen::Vector2d dead_reckoning_m = Eigen::Vector2d::Zero();
  bool valid = false;  // the state below is estimated (after the first two fixes)
  Eigen::Vector4d predicted = Eigen::Vector4d::Zero();  // before this state's fixes
  Eigen::Matrix4d predicted_covariance = Eigen::Matrix4d::Zero();
  Eigen::Vector4d filtered = Eigen::Vector4d::Zero();  // after them
  Eigen::Matrix4d filtered_covariance = Eigen::Matrix4d::Zero();
  Eigen::Matrix4d transition = Eigen::Matrix4d::Identity();  // from the previous record
};

// What became of one fix in the filter: its record, where in the step leading there it was taken
// (0: at the step's start, 1: at its detection), and the innovation against the prediction.
struct FixOutcome {
  std::size_t record = 0;
  double step_fraction = 1.0;
  bool used = false;
  bool tested = false;  // against an estimated state (false: it started the filter, or came before)
  Eigen::Vector2d innovation_m = Eigen::Vector2d::Zero();  // zero when not tested
  double chi2 = 0.0;                                       // ν·S⁻¹·ν, zero when not tested
};

// A point of an estimated track: the walker after one step (or before the first), with the 2×2
// covariance of its position. Not placed: the fixes do not fix it yet, and the position is the
// dead-reckoning one.
struct EstimatedPoint {
  std::int64_t t_ns = 0;
  Eigen::Vector2d position_m = Eigen::Vector2d::Zero();
  Eigen::Matrix2d covariance_m2 = Eigen::Matrix2d::Zero();
  bool placed = false;
  double sigma_m() const { return std::sqrt(covariance_m2.trace() / 2.0); }  // RMS per axis
};

// A fix against state x (covariance p) at `record`, taken at `step_fraction` of the step leading
// there: the innovation, its Jacobian and covariance, and χ² = ν·S⁻¹·ν.
struct FixInnovation {
  Eigen::Vector2d innovation_m = Eigen::Vector2d::Zero();
  Eigen::Matrix<double, 2, 4> jacobian = Eigen::Matrix<double, 2, 4>::Zero();
  Eigen::Matrix2d covariance_m2 = Eigen::Matrix2d::Zero();
  double chi2 = 0.0;
};
FixInnovation fix_innovation(const Fix& fix, const FilterRecord& record, bool first_record,
                             double step_fraction, const Eigen::Vector4d& x,
                             const Eigen::Matrix4d& p);
double fix_variance_m2(const Fix& fix);  // per axis: (accuracy_m / 1.515)²

// Error-state Kalman filter over per-step states x = (east_m, north_m, heading_bias_rad,
// log_step_scale). Each step moves x by exp(log_step_scale)·length·(sin, cos)(heading + bias);
// heading bias and log scale are random walks per step, the position gets white noise per metre.
// A fix is a position measurement taken inside the step that follows it, with σ = accuracy /
// 1.515 per axis, gated by χ² on its innovation. The dead-reckoning frame is unknown, so the
// filter starts at the first two fixes at least min_initial_leg_m apart whose distance agrees with
// the steps': the bias from the angle between them, then the steps between replayed. Two gated
// fixes in a row that agree with each other restart it the same way (the filter had gone wrong).
// O(1) per step; feed steps and fixes in time order (a fix before a step of the same time).
class FixFilter {
 public:
  explicit FixFilter(const FixFilterSettings& settings = {});

  void add_step(const Step& step);
  // A fix, applied when the step that contains its time arrives (or at finish). `forced` skips the
  // gate (a fix the smoother found consistent).
  void add_fix(const Fix& fix, bool forced = false);
  void finish();  // applies the fixes after the last step

  // One record per step plus the start, oldest first: the states the smoother starts from. A
  // start or restart revises the records since its first fix (served() keeps what was shown).
  const std::vector<FilterRecord>& records() const { return records_; }
  // The causal track: record j as it was when record j+1 arrived (or at finish), never revised.
  const std::vector<EstimatedPoint>& served() const { return served_; }
  const std::vector<FixOutcome>& outcomes() const { return outcomes_; }  // in the order added

 private:
  struct PendingFix {
    std::int64_t t_ns = 0;
    std::size_t outcome = 0;
  };
  // Whether two fixes can start the filter: far enough apart, their distance agreeing with the
  // steps' (ln of the ratio within 3 σ of the scale's prior and the fixes' noise), and the bias
  // that turns the steps onto them.
  struct Pair {
    bool far_enough = false;
    bool agree = false;
    double heading_bias_rad = 0.0;
  };
  void predict(std::size_t record);
  void apply(std::size_t fix, std::size_t record, double fraction);
  bool update(std::size_t fix);  // false when gated
  void serve(std::size_t record);
  Eigen::Vector2d dead_reckoning_at(std::size_t fix) const;
  Pair compare(std::size_t first, std::size_t second) const;
  void try_start(std::size_t fix);
  bool try_restart(std::size_t first, std::size_t second);
  // Starts the state at the first fix's record from `prior` (its position from that fix) and runs
  // the filter again from there to the latest record with `fixes`, in order.
  void replay(const std::vector<std::size_t>& fixes, Eigen::Vector4d prior,
              const Eigen::Matrix4d& prior_covariance);

  FixFilterSettings settings_;
  std::vector<FilterRecord> records_;
  std::vector<FixOutcome> outcomes_;
  std::vector<EstimatedPoint> served_;
  std::vector<Fix> fixes_;                     // by outcome index
  std::vector<bool> forced_;                   // by outcome index
  std::vector<PendingFix> pending_;            // waiting for the step that contains their time
  std::vector<std::size_t> start_candidates_;  // fixes before the start, by outcome index
  std::optional<std::size_t> last_gated_;      // the previous fix, when the gate refused it
  bool started_ = false;
};

}  // namespace pedonav::core
