#include "eval/cross_validation.h"

#include <Eigen/Dense>
#include <cmath>
#include <limits>
#include <map>
#include <optional>
#include <set>

#include "formats/text_fields.h"

namespace pedonav::eval {
namespace {

// One knob value per knob.
using Candidate = std::vector<double>;

std::vector<Candidate> grid(const std::vector<Knob>& knobs) {
  std::vector<Candidate> candidates = {{}};
  for (const Knob& knob : knobs) {
    std::vector<Candidate> extended;
    for (const Candidate& partial : candidates) {
      for (const double value : knob.values) {
        Candidate next = partial;
        next.push_back(value);
        extended.push_back(std::move(next));
      }
    }
    candidates = std::move(extended);
  }
  return candidates;
}

core::PipelineSettings with_knobs(core::PipelineSettings settings, const std::vector<Knob>& knobs,
                                  const Candidate& values) {
  for (std::size_t i = 0; i < knobs.size(); ++i) knobs[i].apply(settings, values[i]);
  return settings;
}

// A length model that makes each step's length one feature: 1 m per Hz of cadence, or 1 m per
// (m/s²)^(1/4) of range. The distance in the span is then that feature summed over its steps.
core::PipelineSettings unit_cadence(core::PipelineSettings settings, double per_hz,
                                    double per_range_root4) {
  settings.step_length_model = core::StepLengthModel::kCadence;
  settings.cadence = {.base_m = 0.0, .per_hz_m = per_hz, .per_range_root4_m = per_range_root4};
  return settings;
}

struct Imported {
  const ManifestRecording* recording = nullptr;
  std::optional<formats::Recording> recording_data;  // empty when the import failed
  RecordingResult failure;                           // the failed import's result
};

// Runs and remembers: result(c, r) is recording r with candidate c and the range feature as the
// step length; cadence(c, r) the same with the cadence feature.
class RunCache {
 public:
  RunCache(const std::vector<Imported>& imported, const core::PipelineSettings& base,
           const std::vector<Knob>& knobs, const std::vector<Candidate>& candidates)
      : imported_(imported), base_(base), knobs_(knobs), candidates_(candidates) {}

  const RecordingResult& range_run(std::size_t c, std::size_t r) { return run(c, r, false); }
  const RecordingResult& cadence_run(std::size_t c, std::size_t r) { return run(c, r, true); }

 private:
  const RecordingResult& run(std::size_t c, std::size_t r, bool cadence) {
    const auto key = std::make_tuple(c, r, cadence);
    if (const auto found = runs_.find(key); found != runs_.end()) return found->second;
    const Imported& item = imported_[r];
    const core::PipelineSettings settings = unit_cadence(with_knobs(base_, knobs_, candidates_[c]),
                                                         cadence ? 1.0 : 0.0, cadence ? 0.0 : 1.0);
    return runs_.emplace(key, evaluate_imported(*item.recording, *item.recording_data, settings))
        .first->second;
  }

  const std::vector<Imported>& imported_;
  const core::PipelineSettings& base_;
  const std::vector<Knob>& knobs_;
  const std::vector<Candidate>& candidates_;
  std::map<std::tuple<std::size_t, std::size_t, bool>, RecordingResult> runs_;
};

// A training recording with a true distance D and its summed step features x: steps, Σ cadence
// (Hz), Σ range^(1/4); a length model's distance there is x·β over the family's columns.
struct LengthRow {
  Eigen::Vector3d features;
  double distance_m = 0.0;
  std::string set;
};

std::vector<int> length_columns(LengthFamily family) {
  switch (family) {
    case LengthFamily::kConstant:
      return {0};
    case LengthFamily::kWeinberg:
      return {2};
    case LengthFamily::kCadence:
      return {0, 1, 2};
  }
  return {0};
}

std::vector<LengthRow> length_rows(RunCache& cache, std::size_t c,
                                   const std::vector<std::size_t>& training,
                                   const std::vector<Imported>& imported, LengthFamily family) {
  std::vector<LengthRow> rows;
  for (const std::size_t r : training) {
    const ManifestRecording& recording = *imported[r].recording;
    if (!recording.truth.distance_m) continue;
    const RecordingResult& range = cache.range_run(c, r);
    if (range.steps == 0) continue;
    const double cadence =
        family == LengthFamily::kCadence ? cache.cadence_run(c, r).distance_m : 0.0;
    rows.push_back({Eigen::Vector3d(static_cast<double>(range.steps), cadence, range.distance_m),
                    *recording.truth.distance_m, recording.set});
  }
  return rows;
}

// The coefficients (one per column) by weighted least squares on the relative distance error:
// minimise Σ w·(x·β / D − 1)² with w = 1 / (rows of the set), so every set weighs alike.
Eigen::VectorXd fit_coefficients(const std::vector<LengthRow>& rows, LengthFamily family) {
  const std::vector<int> columns = length_columns(family);
  std::map<std::string, std::size_t> per_set;
  for (const LengthRow& row : rows) ++per_set[row.set];
  Eigen::MatrixXd a(static_cast<Eigen::Index>(rows.size()),
                    static_cast<Eigen::Index>(columns.size()));
  Eigen::VectorXd b(static_cast<Eigen::Index>(rows.size()));
  for (std::size_t i = 0; i < rows.size(); ++i) {
    const double weight = std::sqrt(1.0 / static_cast<double>(per_set[rows[i].set]));
    for (std::size_t j = 0; j < columns.size(); ++j) {
      a(static_cast<Eigen::Index>(i), static_cast<Eigen::Index>(j)) =
          weight * rows[i].features[columns[j]] / rows[i].distance_m;
    }
    b(static_cast<Eigen::Index>(i)) = weight;
  }
  return a.colPivHouseholderQr().solve(b);
}

double predicted_distance_m(const LengthRow& row, const Eigen::VectorXd& beta,
                            LengthFamily family) {
  const std::vector<int> columns = length_columns(family);
  double distance_m = 0.0;
  for (std::size_t j = 0; j < columns.size(); ++j) {
    distance_m += beta(static_cast<Eigen::Index>(j)) * row.features[columns[j]];
  }
  return distance_m;
}

void apply_coefficients(const Eigen::VectorXd& beta, LengthFamily family,
                        core::PipelineSettings& settings) {
  switch (family) {
    case LengthFamily::kConstant:
      core::set_constant_step_length(settings, beta(0));
      break;
    case LengthFamily::kWeinberg:
      settings.step_length_model = core::StepLengthModel::kWeinberg;
      settings.weinberg_k = beta(0);
      break;
    case LengthFamily::kCadence:
      settings.step_length_model = core::StepLengthModel::kCadence;
      settings.cadence = {.base_m = beta(0), .per_hz_m = beta(1), .per_range_root4_m = beta(2)};
      break;
  }
}

// One grid point on the training recordings: its length coefficients, and the objective (the
// mean over sets of each set's mean absolute error in %, a recording adding its |steps error|
// and, with the fitted length, its |distance error|).
struct Scored {
  std::optional<double> objective;
  std::optional<Eigen::VectorXd> beta;  // none without distance truth
  std::size_t step_recordings = 0;
  std::size_t distance_recordings = 0;
};

Scored score(RunCache& cache, std::size_t c, const std::vector<std::size_t>& training,
             const std::vector<Imported>& imported, LengthFamily family) {
  Scored scored;
  std::map<std::string, std::pair<double, std::size_t>> by_set;  // sum of |error %|, terms
  for (const std::size_t r : training) {
    if (!imported[r].recording->truth.steps) continue;
    const RecordingResult& result = cache.range_run(c, r);
    if (!result.steps_error_pct) continue;
    auto& [sum, n] = by_set[imported[r].recording->set];
    sum += std::abs(*result.steps_error_pct);
    ++n;
    ++scored.step_recordings;
  }
  const std::vector<LengthRow> rows = length_rows(cache, c, training, imported, family);
  if (!rows.empty()) {
    scored.beta = fit_coefficients(rows, family);
    for (const LengthRow& row : rows) {
      auto& [sum, n] = by_set[row.set];
      sum +=
          std::abs(predicted_distance_m(row, *scored.beta, family) / row.distance_m - 1.0) * 100.0;
      ++n;
    }
    scored.distance_recordings = rows.size();
  }
  if (by_set.empty()) return scored;
  double total = 0.0;
  for (const auto& [set, sum_n] : by_set) total += sum_n.first / static_cast<double>(sum_n.second);
  scored.objective = total / static_cast<double>(by_set.size());
  return scored;
}

Fit fit_on(RunCache& cache, const std::vector<std::size_t>& training,
           const std::vector<Imported>& imported, const core::PipelineSettings& base,
           const CrossValidationOptions& options, const std::vector<Candidate>& candidates) {
  Fit fit;
  std::size_t best = 0;
  Scored best_scored;
  for (std::size_t c = 0; c < candidates.size(); ++c) {
    Scored scored = score(cache, c, training, imported, options.length);
    fit.objective_by_candidate.push_back(
        scored.objective.value_or(std::numeric_limits<double>::quiet_NaN()));
    if (scored.objective &&
        (!best_scored.objective || *scored.objective < *best_scored.objective)) {
      best = c;
      best_scored = std::move(scored);
    }
  }
  fit.knob_values = candidates[best];
  fit.training_error_pct = best_scored.objective.value_or(0.0);
  fit.training_step_recordings = best_scored.step_recordings;
  fit.training_distance_recordings = best_scored.distance_recordings;
  fit.settings = with_knobs(base, options.knobs, candidates[best]);
  if (best_scored.beta) apply_coefficients(*best_scored.beta, options.length, fit.settings);
  return fit;
}

}  // namespace

std::vector<Knob> default_mode_knobs() {
  using Settings = core::PipelineSettings;
  return {
      {"adaptive_steps.k_sigma",
       {0.25, 0.3, 0.4},
       [](Settings& s, double v) { s.adaptive_steps.k_sigma = v; }},
      {"adaptive_steps.release_sigma",
       {0.4, 0.5},
       [](Settings& s, double v) { s.adaptive_steps.release_sigma = v; }},
      {"adaptive_steps.confirm_steps",
       {3, 4, 5},
       [](Settings& s, double v) { s.adaptive_steps.confirm_steps = static_cast<int>(v); }},
      {"adaptive_steps.weak_confirm_steps",
       {8, 12},
       [](Settings& s, double v) { s.adaptive_steps.weak_confirm_steps = static_cast<int>(v); }},
      {"adaptive_steps.regularity",
       {1.3, 1.6},
       [](Settings& s, double v) { s.adaptive_steps.regularity = v; }},
      {"adaptive_steps.off_beat_steps",
       {0, 3},
       [](Settings& s, double v) { s.adaptive_steps.off_beat_steps = static_cast<int>(v); }},
      {"adaptive_steps.min_interval_fraction",
       {0.0, 0.5},
       [](Settings& s, double v) { s.adaptive_steps.min_interval_fraction = v; }},
  };
}

const char* length_family_name(LengthFamily family) {
  switch (family) {
    case LengthFamily::kConstant:
      return "constant";
    case LengthFamily::kWeinberg:
      return "weinberg";
    case LengthFamily::kCadence:
      return "cadence";
  }
  return "constant";
}

CrossValidation cross_validate(const Manifest& manifest, const core::PipelineSettings& base,
                               const CrossValidationOptions& options) {
  std::vector<Imported> imported;
  std::vector<std::string> sets;  // in the manifest's order
  for (const ManifestRecording& recording : manifest.recordings) {
    Imported item;
    item.recording = &recording;
    try {
      item.recording_data = formats::import_recording(recording.request);
    } catch (const std::exception&) {
      item.failure = evaluate_recording(recording, base);  // reports the import's error
    }
    imported.push_back(std::move(item));
    if (std::find(sets.begin(), sets.end(), recording.set) == sets.end()) {
      sets.push_back(recording.set);
    }
  }
  const std::vector<Candidate> candidates = grid(options.knobs);
  RunCache cache(imported, base, options.knobs, candidates);
  const auto usable = [&imported](const std::string* excluded) {
    std::vector<std::size_t> indices;
    for (std::size_t r = 0; r < imported.size(); ++r) {
      if (!imported[r].recording_data) continue;
      if (excluded && imported[r].recording->set == *excluded) continue;
      indices.push_back(r);
    }
    return indices;
  };

  CrossValidation validation;
  validation.results.resize(imported.size());
  for (const std::string& set : sets) {
    Fit fit = fit_on(cache, usable(&set), imported, base, options, candidates);
    fit.held_out_set = set;
    for (std::size_t r = 0; r < imported.size(); ++r) {
      if (imported[r].recording->set != set) continue;
      validation.results[r] =
          imported[r].recording_data
              ? evaluate_imported(*imported[r].recording, *imported[r].recording_data, fit.settings)
              : imported[r].failure;
    }
    validation.folds.push_back(std::move(fit));
  }
  validation.all_sets = fit_on(cache, usable(nullptr), imported, base, options, candidates);
  return validation;
}

std::string describe_fit(const Fit& fit, const CrossValidationOptions& options) {
  std::string out;
  for (std::size_t i = 0; i < options.knobs.size(); ++i) {
    const std::string& name = options.knobs[i].name;
    out += name.substr(name.find('.') + 1) + " " +
           formats::format_significant(fit.knob_values[i], 3) + ", ";
  }
  const core::PipelineSettings& s = fit.settings;
  switch (s.step_length_model) {
    case core::StepLengthModel::kConstant:
      out += "constant " + formats::format_number("%.3f", s.step_length_m) + " m";
      break;
    case core::StepLengthModel::kWeinberg:
      out += "weinberg K " + formats::format_number("%.3f", s.weinberg_k);
      break;
    case core::StepLengthModel::kCadence:
      out += "cadence " + formats::format_number("%.3f", s.cadence.base_m) + " m + " +
             formats::format_number("%.3f", s.cadence.per_hz_m) + " m/Hz·f + " +
             formats::format_number("%.3f", s.cadence.per_range_root4_m) + "·range^¼";
      break;
  }
  return out;
}

nlohmann::json cross_validation_to_json(const CrossValidation& validation,
                                        const CrossValidationOptions& options) {
  const auto fit_json = [&options](const Fit& fit) {
    nlohmann::json knobs = nlohmann::json::object();
    for (std::size_t i = 0; i < options.knobs.size(); ++i) {
      knobs[options.knobs[i].name] = fit.knob_values[i];
    }
    const core::PipelineSettings& s = fit.settings;
    nlohmann::json length = {{"model", core::step_length_model_name(s.step_length_model)}};
    switch (s.step_length_model) {
      case core::StepLengthModel::kConstant:
        length["step_length_m"] = s.step_length_m;
        break;
      case core::StepLengthModel::kWeinberg:
        length["weinberg_k"] = s.weinberg_k;
        break;
      case core::StepLengthModel::kCadence:
        length["base_m"] = s.cadence.base_m;
        length["per_hz_m"] = s.cadence.per_hz_m;
        length["per_range_root4_m"] = s.cadence.per_range_root4_m;
        break;
    }
    return nlohmann::json{
        {"held_out_set",
         fit.held_out_set.empty() ? nlohmann::json(nullptr) : nlohmann::json(fit.held_out_set)},
        {"knobs", knobs},
        {"step_length", length},
        {"training_error_pct", fit.training_error_pct},
        {"training_step_recordings", fit.training_step_recordings},
        {"training_distance_recordings", fit.training_distance_recordings}};
  };
  nlohmann::json folds = nlohmann::json::array();
  for (const Fit& fold : validation.folds) folds.push_back(fit_json(fold));
  // How the objective varies over the grid, fitted on all sets: which knobs the data decide.
  nlohmann::json landscape = nlohmann::json::array();
  const std::vector<Candidate> candidates = grid(options.knobs);
  for (std::size_t c = 0; c < candidates.size(); ++c) {
    const double objective = validation.all_sets.objective_by_candidate[c];
    landscape.push_back(
        {{"knobs", candidates[c]},
         {"training_error_pct",
          std::isnan(objective) ? nlohmann::json(nullptr) : nlohmann::json(objective)}});
  }
  return {{"protocol", "leave one set out"},
          {"length_model", length_family_name(options.length)},
          {"knobs",
           [&options] {
             nlohmann::json names = nlohmann::json::array();
             for (const Knob& knob : options.knobs) names.push_back(knob.name);
             return names;
           }()},
          {"folds", folds},
          {"all_sets", fit_json(validation.all_sets)},
          {"all_sets_grid", landscape}};
}

}  // namespace pedonav::eval
