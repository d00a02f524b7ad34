#include "core/fix_filter.h"

#include <Eigen/Cholesky>
#include <algorithm>
#include <array>
#include <cmath>
#include <numbers>

#include "core/sample.h"

namespace pedonav::core {
namespace {

constexpr int kBias = 2;      // heading_bias_rad
constexpr int kLogScale = 3;  // log_step_scale
// σ of an unknown start position: large against any fix, small enough for exact arithmetic.
constexpr double kUnknownPositionSigmaM = 100.0;
// σ per axis of a 2-D Gaussian whose 68 % circle has radius 1.
constexpr double kAccuracyPerSigma = 1.515;
constexpr std::int64_t kMaxStepDurationNs = 1'000'000'000;

constexpr std::array<std::string_view, 6> kSourceNames = {"ble",  "wifi",   "qr",
                                                          "gnss", "manual", "other"};

double wrap_rad(double angle_rad) {
  const double wrapped = std::remainder(angle_rad, 2.0 * std::numbers::pi);
  return wrapped <= -std::numbers::pi ? wrapped + 2.0 * std::numbers::pi : wrapped;
}

double heading_of(const Eigen::Vector2d& v) { return std::atan2(v.x(), v.y()); }

Eigen::Vector2d direction(double heading_rad) {
  return {std::sin(heading_rad), std::cos(heading_rad)};
}

// The step from `previous` to `record` under state x, and its derivative by the heading bias.
Eigen::Vector2d displacement(const FilterRecord& record, const Eigen::Vector4d& x) {
  return std::exp(x(kLogScale)) * record.length_m * direction(record.heading_rad + x(kBias));
}
Eigen::Vector2d displacement_by_bias(const FilterRecord& record, const Eigen::Vector4d& x) {
  const double psi = record.heading_rad + x(kBias);
  return std::exp(x(kLogScale)) * record.length_m * Eigen::Vector2d(std::cos(psi), -std::sin(psi));
}

// Where in the step leading to `record` the walker was at t_ns: 0 at its start, 1 at detection.
// A step takes the time since the previous one, at most 1 s (eval's position_at convention).
double step_fraction(const FilterRecord& previous, const FilterRecord& record, std::int64_t t_ns) {
  const std::int64_t duration_ns = std::min(kMaxStepDurationNs, record.t_ns - previous.t_ns);
  if (duration_ns <= 0) return 1.0;
  const double remaining =
      static_cast<double>(record.t_ns - t_ns) / static_cast<double>(duration_ns);
  return std::clamp(1.0 - remaining, 0.0, 1.0);
}

}  // namespace

double fix_variance_m2(const Fix& fix) {
  const double sigma_m = fix.accuracy_m / kAccuracyPerSigma;
  return sigma_m * sigma_m;
}

FixInnovation fix_innovation(const Fix& fix, const FilterRecord& record, bool first_record,
                             double step_fraction, const Eigen::Vector4d& x,
                             const Eigen::Matrix4d& p) {
  const double behind = 1.0 - step_fraction;  // of the step still to come at the fix
  FixInnovation out;
  out.jacobian.leftCols<2>().setIdentity();
  Eigen::Vector2d expected_m = x.head<2>();
  if (!first_record && behind > 0.0) {
    expected_m -= behind * displacement(record, x);
    out.jacobian.col(kBias) = -behind * displacement_by_bias(record, x);
    out.jacobian.col(kLogScale) = -behind * displacement(record, x);
  }
  out.innovation_m = fix.position_m - expected_m;
  out.covariance_m2 = out.jacobian * p * out.jacobian.transpose() +
                      fix_variance_m2(fix) * Eigen::Matrix2d::Identity();
  out.chi2 = out.innovation_m.dot(out.covariance_m2.ldlt().solve(out.innovation_m));
  return out;
}

std::string_view fix_source_name(FixSource source) {
  return kSourceNames[static_cast<std::size_t>(source)];
}

std::optional<FixSource> parse_fix_source(std::string_view name) {
  for (std::size_t i = 0; i < kSourceNames.size(); ++i) {
    if (kSourceNames[i] == name) return static_cast<FixSource>(i);
  }
  return std::nullopt;
}

FixFilter::FixFilter(const FixFilterSettings& settings) : settings_(settings) {}

void FixFilter::add_step(const Step& step) {
  if (records_.empty()) {
    FilterRecord start;
    start.t_ns = step.t_ns - kMaxStepDurationNs;
    records_.push_back(start);
  }
  serve(records_.size() - 1);
  FilterRecord record;
  record.t_ns = step.t_ns;
  record.length_m = step.length_m;
  record.heading_rad = step.heading_rad;
  record.dead_reckoning_m = step.position_m;
  records_.push_back(record);
  const std::size_t j = records_.size() - 1;
  if (records_[j - 1].valid) predict(j);
  const std::vector<PendingFix> due = std::move(pending_);
  pending_.clear();
  for (const PendingFix& pending : due) {
    apply(pending.outcome, j, step_fraction(records_[j - 1], records_[j], pending.t_ns));
  }
}

void FixFilter::add_fix(const Fix& fix, bool forced) {
  pending_.push_back({fix.t_ns, outcomes_.size()});
  outcomes_.emplace_back();
  fixes_.push_back(fix);
  forced_.push_back(forced);
}

void FixFilter::finish() {
  if (records_.empty()) return;
  const std::vector<PendingFix> due = std::move(pending_);
  pending_.clear();
  for (const PendingFix& pending : due) apply(pending.outcome, records_.size() - 1, 1.0);
  if (served_.size() < records_.size()) serve(records_.size() - 1);
}

void FixFilter::predict(std::size_t j) {
  const FilterRecord& previous = records_[j - 1];
  FilterRecord& record = records_[j];
  const Eigen::Vector4d& x = previous.filtered;
  Eigen::Matrix4d transition = Eigen::Matrix4d::Identity();
  transition.block<2, 1>(0, kBias) = displacement_by_bias(record, x);
  transition.block<2, 1>(0, kLogScale) = displacement(record, x);
  const double position_sigma_m = settings_.position_noise_per_step_m_per_m * record.length_m;
  const Eigen::Vector4d noise_variance(
      position_sigma_m * position_sigma_m, position_sigma_m * position_sigma_m,
      settings_.heading_bias_walk_rad * settings_.heading_bias_walk_rad,
      settings_.log_scale_walk * settings_.log_scale_walk);
  record.valid = true;
  record.transition = transition;
  record.predicted = x;
  record.predicted.head<2>() += displacement(record, x);
  record.predicted_covariance = transition * previous.filtered_covariance * transition.transpose() +
                                Eigen::Matrix4d(noise_variance.asDiagonal());
  record.filtered = record.predicted;
  record.filtered_covariance = record.predicted_covariance;
}

void FixFilter::apply(std::size_t index, std::size_t record, double fraction) {
  outcomes_[index].record = record;
  outcomes_[index].step_fraction = fraction;
  if (!started_) {
    try_start(index);
    return;
  }
  if (update(index) || forced_[index]) {
    last_gated_.reset();
    return;
  }
  if (last_gated_ && try_restart(*last_gated_, index)) {
    last_gated_.reset();
    return;
  }
  last_gated_ = index;
}

bool FixFilter::update(std::size_t index) {
  FixOutcome& outcome = outcomes_[index];
  const Fix& fix = fixes_[index];
  FilterRecord& record = records_[outcome.record];
  const FixInnovation measured =
      fix_innovation(fix, record, outcome.record == 0, outcome.step_fraction, record.filtered,
                     record.filtered_covariance);
  outcome.tested = true;
  outcome.innovation_m = measured.innovation_m;
  outcome.chi2 = measured.chi2;
  outcome.used = forced_[index] || measured.chi2 <= settings_.gate_chi2;
  if (!outcome.used) return false;
  const Eigen::Matrix<double, 2, 4>& h = measured.jacobian;
  const Eigen::Matrix<double, 4, 2> gain =
      measured.covariance_m2.ldlt().solve(h * record.filtered_covariance).transpose();
  const Eigen::Matrix4d keep = Eigen::Matrix4d::Identity() - gain * h;
  const Eigen::Matrix2d noise = fix_variance_m2(fix) * Eigen::Matrix2d::Identity();
  record.filtered += gain * measured.innovation_m;
  record.filtered_covariance =
      keep * record.filtered_covariance * keep.transpose() + gain * noise * gain.transpose();
  return true;
}

void FixFilter::serve(std::size_t j) {
  const FilterRecord& record = records_[j];
  EstimatedPoint point;
  point.t_ns = record.t_ns;
  point.placed = record.valid;
  point.position_m =
      record.valid ? Eigen::Vector2d(record.filtered.head<2>()) : record.dead_reckoning_m;
  if (record.valid) point.covariance_m2 = record.filtered_covariance.topLeftCorner<2, 2>();
  served_.push_back(point);
}

Eigen::Vector2d FixFilter::dead_reckoning_at(std::size_t index) const {
  const FixOutcome& outcome = outcomes_[index];
  const FilterRecord& record = records_[outcome.record];
  if (outcome.record == 0) return record.dead_reckoning_m;
  const Eigen::Vector2d& before = records_[outcome.record - 1].dead_reckoning_m;
  return before + outcome.step_fraction * (record.dead_reckoning_m - before);
}

FixFilter::Pair FixFilter::compare(std::size_t first, std::size_t second) const {
  const Eigen::Vector2d steps_m = dead_reckoning_at(second) - dead_reckoning_at(first);
  const Eigen::Vector2d fixes_m = fixes_[second].position_m - fixes_[first].position_m;
  Pair pair;
  if (steps_m.norm() < settings_.min_initial_leg_m ||
      fixes_m.norm() < settings_.min_initial_leg_m) {
    return pair;
  }
  pair.heading_bias_rad = wrap_rad(heading_of(fixes_m) - heading_of(steps_m));
  // ln(fix distance / step distance) ~ the scale's prior plus both fixes' noise along the leg.
  const double sigma = std::sqrt(
      settings_.log_scale_prior_sigma * settings_.log_scale_prior_sigma +
      (fix_variance_m2(fixes_[first]) + fix_variance_m2(fixes_[second])) / fixes_m.squaredNorm());
  const bool both_forced = forced_[first] && forced_[second];
  pair.agree = both_forced || std::abs(std::log(fixes_m.norm() / steps_m.norm())) <= 3.0 * sigma;
  pair.far_enough = true;
  return pair;
}

void FixFilter::try_start(std::size_t index) {
  if (start_candidates_.empty()) {
    start_candidates_.push_back(index);
    return;
  }
  const Pair pair = compare(start_candidates_.front(), index);
  if (!pair.far_enough) {
    start_candidates_.push_back(index);
    return;
  }
  if (!pair.agree) {  // one of the two is wrong: start again from the later one
    start_candidates_ = {index};
    return;
  }
  start_candidates_.push_back(index);
  Eigen::Vector4d prior(0.0, 0.0, pair.heading_bias_rad, 0.0);
  const Eigen::Vector4d sigma(kUnknownPositionSigmaM, kUnknownPositionSigmaM,
                              settings_.initial_heading_bias_sigma_rad,
                              settings_.log_scale_prior_sigma);
  replay(start_candidates_, prior, Eigen::Matrix4d(sigma.cwiseProduct(sigma).asDiagonal()));
  start_candidates_.clear();
  started_ = true;
}

bool FixFilter::try_restart(std::size_t first, std::size_t second) {
  const Pair pair = compare(first, second);
  if (!pair.agree) return false;
  const FilterRecord& record = records_[outcomes_[first].record];
  Eigen::Vector4d prior(0.0, 0.0, pair.heading_bias_rad, record.filtered(kLogScale));
  Eigen::Matrix4d covariance = Eigen::Matrix4d::Zero();
  covariance(0, 0) = covariance(1, 1) = kUnknownPositionSigmaM * kUnknownPositionSigmaM;
  covariance(kBias, kBias) =
      settings_.initial_heading_bias_sigma_rad * settings_.initial_heading_bias_sigma_rad;
  covariance(kLogScale, kLogScale) = record.filtered_covariance(kLogScale, kLogScale);
  replay({first, second}, prior, covariance);
  return true;
}

void FixFilter::replay(const std::vector<std::size_t>& fixes, Eigen::Vector4d prior,
                       const Eigen::Matrix4d& prior_covariance) {
  const std::size_t from = outcomes_[fixes.front()].record;
  FilterRecord& start = records_[from];
  // The prior position: where the first fix puts the walker at this record.
  prior.head<2>() = fixes_[fixes.front()].position_m;
  if (from > 0)
    prior.head<2>() += (1.0 - outcomes_[fixes.front()].step_fraction) * displacement(start, prior);
  start.valid = true;
  start.predicted = prior;
  start.predicted_covariance = prior_covariance;
  start.filtered = prior;
  start.filtered_covariance = prior_covariance;
  const FixOutcome before = outcomes_[fixes.front()];
  std::size_t next = 0;
  for (std::size_t j = from; j < records_.size(); ++j) {
    if (j > from) predict(j);
    for (; next < fixes.size() && outcomes_[fixes[next]].record == j; ++next) update(fixes[next]);
  }
  // The first fix placed the prior, so its innovation against it says nothing: it keeps the one it
  // was refused with, if any.
  FixOutcome& first = outcomes_[fixes.front()];
  first.tested = before.tested;
  first.innovation_m = before.innovation_m;
  first.chi2 = before.chi2;
}

}  // namespace pedonav::core
