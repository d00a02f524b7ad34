#include "eval/fixes_protocol.h"

#include <algorithm>
#include <cmath>
#include <iterator>
#include <numbers>
#include <random>
#include <sstream>
#include <stdexcept>

#include "formats/text_fields.h"

namespace pedonav::eval {
namespace {

constexpr double kOutlierMinM = 15.0;
constexpr double kOutlierMaxM = 30.0;
constexpr double kAccuracyPerSigma = 1.515;  // 68 % radius of a 2-D Gaussian, in σ per axis

double number(std::string_view part, std::string_view value) {
  double out = 0.0;
  if (formats::parse_double(value, out) != formats::NumberStatus::kOk || out < 0.0) {
    throw std::invalid_argument("'" + std::string(part) + "': expected a number >= 0");
  }
  return out;
}

std::uint64_t fnv1a(std::string_view text) {
  std::uint64_t hash = 14695981039346656037ULL;
  for (const char c : text) {
    hash ^= static_cast<unsigned char>(c);
    hash *= 1099511628211ULL;
  }
  return hash;
}

// Uniform in [0, 1) from the engine's 53 high bits: the same on every standard library.
double uniform(std::mt19937_64& rng) { return static_cast<double>(rng() >> 11) * 0x1.0p-53; }

double gaussian(std::mt19937_64& rng) {  // Box–Muller
  const double u = 1.0 - uniform(rng);
  const double v = uniform(rng);
  return std::sqrt(-2.0 * std::log(u)) * std::cos(2.0 * std::numbers::pi * v);
}

}  // namespace

FixProtocol parse_fix_protocol(std::string_view text) {
  FixProtocol protocol;
  protocol.text = std::string(text);
  std::stringstream parts{std::string(text)};
  bool first = true;
  for (std::string part; std::getline(parts, part, ',');) {
    const std::size_t equals = part.find('=');
    const std::string name = part.substr(0, equals);
    const std::string value = equals == std::string::npos ? "" : part.substr(equals + 1);
    if (first) {
      first = false;
      if (part == "ends") {
        protocol.given = GivenFixes::kEnds;
        continue;
      }
      if (part == "first") {
        protocol.given = GivenFixes::kFirst;
        continue;
      }
      if (name == "every") {
        const double k = number(part, value);
        if (k < 1.0 || k != std::floor(k)) {
          throw std::invalid_argument("'" + part + "': K must be a whole number >= 1");
        }
        protocol.every = static_cast<std::size_t>(k);
        continue;
      }
      throw std::invalid_argument("'" + part + "': expected every=K, ends or first first");
    }
    if (name == "noise") {
      protocol.noise_m = number(part, value);
    } else if (name == "outliers") {
      protocol.outlier_fraction = number(part, value);
      if (protocol.outlier_fraction > 1.0) {
        throw std::invalid_argument("'" + part + "': a fraction is at most 1");
      }
    } else if (name == "seed") {
      protocol.seed = static_cast<std::uint64_t>(number(part, value));
    } else {
      throw std::invalid_argument("'" + part + "': expected noise=, outliers= or seed=");
    }
  }
  if (first) throw std::invalid_argument("empty: expected every=K, ends or first");
  return protocol;
}

void apply_fix_filter_overrides(std::string_view text, core::FixFilterSettings& settings,
                                FixProtocol& protocol) {
  const std::pair<const char*, double*> fields[] = {
      {"position_noise", &settings.position_noise_per_step_m_per_m},
      {"bias_walk", &settings.heading_bias_walk_rad},
      {"scale_walk", &settings.log_scale_walk},
      {"scale_prior", &settings.log_scale_prior_sigma},
      {"bias_prior", &settings.initial_heading_bias_sigma_rad},
      {"gate", &settings.gate_chi2},
      {"min_leg", &settings.min_initial_leg_m},
      {"reference_sigma", &protocol.reference_sigma_m}};
  std::stringstream parts{std::string(text)};
  for (std::string part; std::getline(parts, part, ',');) {
    const std::size_t equals = part.find('=');
    const std::string name = part.substr(0, equals);
    const auto field = std::find_if(std::begin(fields), std::end(fields),
                                    [&name](const auto& f) { return name == f.first; });
    if (field == std::end(fields) || equals == std::string::npos) {
      throw std::invalid_argument("'" + part + "': expected NAME=VALUE of a filter setting");
    }
    *field->second = number(part, part.substr(equals + 1));
  }
}

std::vector<bool> given_fixes(const FixProtocol& protocol, std::size_t count) {
  std::vector<bool> given(count, false);
  for (std::size_t i = 0; i < count; ++i) {
    switch (protocol.given) {
      case GivenFixes::kEvery:
        given[i] = i % protocol.every == 0;
        break;
      case GivenFixes::kEnds:
        given[i] = i == 0 || i + 1 == count;
        break;
      case GivenFixes::kFirst:
        given[i] = i == 0;
        break;
    }
  }
  return given;
}

std::vector<core::Fix> make_fixes(const FixProtocol& protocol,
                                  const std::vector<formats::ReferencePosition>& reference,
                                  const std::vector<bool>& given, std::string_view recording_id) {
  std::mt19937_64 rng(protocol.seed ^ fnv1a(recording_id));
  const double accuracy_m =
      kAccuracyPerSigma * std::hypot(protocol.noise_m, protocol.reference_sigma_m);
  std::vector<core::Fix> fixes;
  for (std::size_t i = 0; i < reference.size(); ++i) {
    if (!given[i]) continue;
    core::Fix fix{.t_ns = reference[i].t_ns,
                  .position_m = reference[i].position_m,
                  .accuracy_m = accuracy_m,
                  .source = core::FixSource::kOther};
    const double dx = gaussian(rng);
    const double dy = gaussian(rng);
    fix.position_m += protocol.noise_m * Eigen::Vector2d(dx, dy);
    fixes.push_back(fix);
  }
  // Each fix an outlier with probability `outlier_fraction`, moved 15–30 m in any direction.
  for (core::Fix& fix : fixes) {
    if (uniform(rng) >= protocol.outlier_fraction) continue;
    const double distance_m = kOutlierMinM + (kOutlierMaxM - kOutlierMinM) * uniform(rng);
    const double angle_rad = 2.0 * std::numbers::pi * uniform(rng);
    fix.position_m += distance_m * Eigen::Vector2d(std::cos(angle_rad), std::sin(angle_rad));
  }
  return fixes;
}

}  // namespace pedonav::eval
