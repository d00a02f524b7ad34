#include "formats/plausibility.h"

#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <numbers>

#include "core/ins.h"
#include "formats/import_error.h"
#include "formats/text_fields.h"

namespace pedonav::formats {
namespace {

using core::kStandardGravityMps2;
// The median |a| of a phone carried through a walk, in m/s², lies well within this band.
constexpr double kMinGravityMps2 = 7.8;
constexpr double kMaxGravityMps2 = 11.8;
// Below this a stream in m/s² (or g) has no gravity in it: linear ("user") acceleration.
constexpr double kMaxLinearMedianMps2 = 0.5;
// A stream whose 1 s means are below this share of its median |a| has no gravity in it, in any
// unit (gravity dominates a second's mean; a walk's linear acceleration averages out).
constexpr double kMinSteadyShare = 0.5;
// Beyond any phone gyroscope's range in rad/s (±2000 °/s ≈ ±34.9 rad/s).
constexpr double kMaxGyroRadps = 35.0;
// Faster than a phone turns in a walker's hand or pocket, yet within range: a doubt, noted.
constexpr double kFastGyroRadps = 10.0;

// The q-quantile of |value| over the samples (q in [0, 1]).
double magnitude_quantile(const std::vector<core::Sample>& samples, double q) {
  std::vector<double> norms;
  norms.reserve(samples.size());
  for (const core::Sample& sample : samples) norms.push_back(sample.value.norm());
  const auto at =
      norms.begin() + static_cast<std::ptrdiff_t>(q * static_cast<double>(norms.size() - 1));
  std::nth_element(norms.begin(), at, norms.end());
  return *at;
}

// Converts the stream's unit; a value that overflows in the new unit is refused, not kept as inf.
void scale(std::vector<core::Sample>& samples, double factor, const std::string& source,
           const std::string& unit) {
  for (core::Sample& sample : samples) {
    sample.value *= factor;
    if (!sample.value.allFinite()) {
      throw ImportError(source, 0,
                        "a sample of " + std::to_string(sample.t_ns) +
                            " ns is beyond the range of a double once converted from " + unit);
    }
  }
}

bool within(double value, double low, double high) { return value >= low && value <= high; }

// The median over 1 s windows of |mean a| in the window. Gravity holds still within a second, so
// a stream with gravity in it keeps about its median |a| here, in whatever unit; linear
// acceleration, which a walk's steps move back and forth, averages out to far less.
double median_steady_magnitude(const std::vector<core::Sample>& samples) {
  constexpr std::int64_t kWindowNs = 1'000'000'000;
  std::vector<double> means;
  Eigen::Vector3d sum = Eigen::Vector3d::Zero();
  std::size_t count = 0;
  std::int64_t window_start_ns = samples.empty() ? 0 : samples.front().t_ns;
  for (const core::Sample& sample : samples) {
    if (sample.t_ns - window_start_ns >= kWindowNs) {
      means.push_back((sum / static_cast<double>(count)).norm());
      sum.setZero();
      count = 0;
      window_start_ns = sample.t_ns;
    }
    sum += sample.value;
    ++count;
  }
  if (count > 0) means.push_back((sum / static_cast<double>(count)).norm());
  if (means.empty()) return 0.0;
  const auto middle = means.begin() + static_cast<std::ptrdiff_t>((means.size() - 1) / 2);
  std::nth_element(means.begin(), middle, means.end());
  return *middle;
}

UnitCheck check_accelerometer(std::vector<core::Sample>& samples, const std::string& source) {
  UnitCheck check;
  const double median = magnitude_quantile(samples, 0.5);
  const std::string found = "the accelerometer's median |a| is " + format_significant(median, 3);
  if (within(median, kMinGravityMps2, kMaxGravityMps2)) return check;
  const bool holds_gravity = median_steady_magnitude(samples) > kMinSteadyShare * median;
  for (const auto& [unit, factor] :
       {std::pair{"g", kStandardGravityMps2}, std::pair{"cm/s²", 0.01}}) {
    if (holds_gravity && within(median * factor, kMinGravityMps2, kMaxGravityMps2)) {
      scale(samples, factor, source, unit);
      check.converted_from = unit;
      check.notes.push_back(found + ": read as " + unit + " and converted to m/s²");
      return check;
    }
  }
  if (median < kMaxLinearMedianMps2 || !holds_gravity) {
    throw ImportError(source, 0,
                      found +
                          ": this looks like linear acceleration with gravity removed; export the "
                          "accelerometer with gravity (phyphox 'Acceleration (with g)', Android "
                          "TYPE_ACCELEROMETER, Sensor Logger's TotalAcceleration), or pass "
                          "--linear-acceleration (steps without a reliable tilt)");
  }
  throw ImportError(source, 0,
                    found +
                        ": expected about 9.8 m/s² (an accelerometer in m/s² that includes "
                        "gravity), 1 (in g) or 980 (in cm/s²); check the file's units and columns");
}

UnitCheck check_gyroscope(std::vector<core::Sample>& samples, const std::string& source) {
  UnitCheck check;
  const double p99 = magnitude_quantile(samples, 0.99);
  const std::string found = "the gyroscope's 99th percentile |ω| is " + format_significant(p99, 3);
  if (p99 > kMaxGyroRadps) {
    scale(samples, std::numbers::pi / 180.0, source, "°/s");
    check.converted_from = "°/s";
    check.notes.push_back(found +
                          ", beyond any phone gyroscope in rad/s: read as °/s and "
                          "converted to rad/s");
  } else if (p99 > kFastGyroRadps) {
    check.notes.push_back(found +
                          " rad/s, faster than a walker turns a phone: if the gyroscope "
                          "is in °/s, convert it");
  }
  return check;
}

}  // namespace

UnitCheck check_units(std::vector<core::Sample>& samples, const std::string& source) {
  if (samples.empty()) return {};
  switch (samples.front().sensor) {
    case core::Sensor::kAccelerometer:
      return check_accelerometer(samples, source);
    case core::Sensor::kGyroscope:
      return check_gyroscope(samples, source);
    default:
      return {};
  }
}

void UnitWatch::add(std::span<const core::Sample> samples) {
  for (const core::Sample& sample : samples) {
    const auto stream = static_cast<std::size_t>(sample.sensor);
    if (stream >= held_.size() || checked_[stream]) continue;
    std::vector<core::Sample>& held = held_[stream];
    held.push_back(sample);
    if (core::ns_to_s(held.back().t_ns - held.front().t_ns) >= kSpanS) check(stream);
  }
}

void UnitWatch::finish() {
  for (std::size_t stream = 0; stream < held_.size(); ++stream) {
    if (!checked_[stream]) check(stream);
  }
}

void UnitWatch::contradict(std::string warning) {
  if (contradiction_.empty()) contradiction_ = warning;
  warnings_.push_back(std::move(warning));
}

void UnitWatch::check(std::size_t stream) {
  checked_[stream] = true;
  std::vector<core::Sample> samples = std::move(held_[stream]);
  held_[stream] = {};
  if (samples.empty()) return;
  const std::string source(core::sensor_name(samples.front().sensor));
  try {
    const UnitCheck result = check_units(samples, source);
    if (!result.converted_from.empty()) {
      contradict(source + ": the values look like " + result.converted_from +
                 ", not m/s² (with gravity) and rad/s");
      return;
    }
    for (const std::string& note : result.notes) warnings_.push_back(source + ": " + note);
  } catch (const ImportError& error) {
    contradict(source + ": " + error.reason());
  }
}

}  // namespace pedonav::formats
