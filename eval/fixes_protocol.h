#pragma once

#include <cstddef>
#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

#include "core/fix_filter.h"
#include "formats/recording.h"

namespace pedonav::eval {

// `pedonav eval --fixes PROTOCOL`: which reference positions of a recording are given to the
// estimator as fixes; the others are held out and scored.
enum class GivenFixes {
  kEvery,  // positions 0, K, 2K, …
  kEnds,   // the first and the last
  kFirst,  // the first only
};

struct FixProtocol {
  GivenFixes given = GivenFixes::kEvery;
  std::size_t every = 2;          // K of kEvery
  double noise_m = 0.0;           // σ per axis of seeded Gaussian noise on each given fix
  double outlier_fraction = 0.0;  // each given fix's chance to be moved 15–30 m (seeded)
  std::uint64_t seed = 1;         // mixed with the recording's id
  // The reference positions' own error, σ per axis: with the noise, what accuracy_m states
  // (1.515·√(noise² + this²), the 68 % radius). ILC waypoints are placed by hand on a floor map.
  double reference_sigma_m = 0.7;
  std::string text;  // as given, the key of the baseline
};

// "every=K|ends|first" then ",noise=SIGMA_M", ",outliers=FRACTION", ",seed=N" in any order.
// Throws std::invalid_argument naming the part that is wrong.
FixProtocol parse_fix_protocol(std::string_view text);

// "NAME=VALUE,..." over the filter's settings (position_noise, bias_walk, scale_walk, scale_prior,
// bias_prior, gate, min_leg: FixFilterSettings in that order) and the protocol's reference_sigma:
// what `--fix-filter` takes to measure another choice. Throws std::invalid_argument.
void apply_fix_filter_overrides(std::string_view text, core::FixFilterSettings& settings,
                                FixProtocol& protocol);

// Whether each of `count` reference positions is given.
std::vector<bool> given_fixes(const FixProtocol& protocol, std::size_t count);

// The given reference positions as fixes, noise and outliers applied with the protocol's seed
// mixed with recording_id (FNV-1a), so that a recording gets the same fixes in any manifest.
std::vector<core::Fix> make_fixes(const FixProtocol& protocol,
                                  const std::vector<formats::ReferencePosition>& reference,
                                  const std::vector<bool>& given, std::string_view recording_id);

}  // namespace pedonav::eval
