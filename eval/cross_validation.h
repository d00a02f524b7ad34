#pragma once

#include <cstddef>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "core/pipeline.h"
#include "eval/eval_report.h"
#include "eval/manifest.h"

namespace pedonav::eval {

// Leave-one-set-out cross-validation of the constants the default mode fits to data: for each set
// of the manifest, the constants are fitted on every other set and the held-out set is scored with
// them, so every recording's figures come from constants that saw neither it nor its walkers and
// phones. The out-of-set figures are what a new user can expect; the in-sample ones flatter.

// A detection constant fitted by grid search: the values tried, and how one is applied.
struct Knob {
  std::string name;  // as in PipelineSettings: "adaptive_steps.k_sigma"
  std::vector<double> values;
  void (*apply)(core::PipelineSettings& settings, double value) = nullptr;
};

// The default mode's detection constants and the grids they are fitted on;
// core::settings_for(kDefault) holds the values fitted on all sets.
std::vector<Knob> default_mode_knobs();

// Step-length models, fitted by least squares on the recordings with a true distance.
enum class LengthFamily {
  kConstant,  // L = a
  kWeinberg,  // L = K·range^(1/4)
  kCadence,   // L = a + b·f + c·range^(1/4)
};
const char* length_family_name(LengthFamily family);

struct CrossValidationOptions {
  std::vector<Knob> knobs = default_mode_knobs();
  LengthFamily length = LengthFamily::kWeinberg;
};

// The constants fitted without one set (or, for the all-sets fit, on every set).
struct Fit {
  std::string held_out_set;                    // empty: fitted on all sets
  std::vector<double> knob_values;             // one per knob
  core::PipelineSettings settings;             // the base settings with the fitted constants
  double training_error_pct = 0.0;             // the objective at the chosen knob values
  std::vector<double> objective_by_candidate;  // every grid point's, in grid order (NaN: none)
  std::size_t training_step_recordings = 0;
  std::size_t training_distance_recordings = 0;
};

struct CrossValidation {
  std::vector<Fit> folds;                // one per set, in the manifest's order of sets
  Fit all_sets;                          // what the defaults should be
  std::vector<RecordingResult> results;  // out of set: each scored with its fold's constants
};

// Imports every recording once, runs each knob combination on all of them, and fits per fold, for
// each grid point, the length model's coefficients minimising the squared relative distance error
// (each set's recordings weighing 1 in all); then keeps the grid point minimising the mean over
// training sets of each set's mean absolute error in % (|steps error| where the truth counts
// steps, |distance error| with those coefficients where it gives a distance), so every set counts
// alike however many recordings it has. A fold without distance truth keeps the base's step
// length. Ties keep the earlier grid point.
CrossValidation cross_validate(const Manifest& manifest, const core::PipelineSettings& base,
                               const CrossValidationOptions& options = {});

// "k_sigma 0.4, release_sigma 0.4, ..., weinberg K 0.480" for people.
std::string describe_fit(const Fit& fit, const CrossValidationOptions& options);

// The "cross_validation" member of `pedonav eval --cross-validate --json`: length_model, folds
// and all_sets, each fit with held_out_set, knobs {name: value}, step_length {model, ...} and the
// training figures.
nlohmann::json cross_validation_to_json(const CrossValidation& validation,
                                        const CrossValidationOptions& options);

}  // namespace pedonav::eval
