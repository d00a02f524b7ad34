#include "formats/sample_stream.h"

#include <algorithm>
#include <cstdio>
#include <utility>

#include "formats/import_error.h"

namespace pedonav::formats {

SensorStream finish_stream(const std::vector<TimedRow>& rows, core::Sensor sensor) {
  SensorStream stream;
  std::vector<const TimedRow*> kept;
  kept.reserve(rows.size());
  for (const TimedRow& row : rows) {
    if (!kept.empty() && kept.back()->t_ns == row.t_ns && kept.back()->value == row.value) {
      ++stream.timing.duplicate_rows;
      continue;
    }
    kept.push_back(&row);
  }
  const std::int64_t mean_interval_ns =
      kept.size() < 2 ? 0
                      : core::saturating_sub(kept.back()->t_ns, kept.front()->t_ns) /
                            static_cast<std::int64_t>(kept.size() - 1);
  stream.samples.reserve(kept.size());
  for (std::size_t begin = 0; begin < kept.size();) {
    const std::int64_t t_ns = kept[begin]->t_ns;
    std::size_t end = begin + 1;
    while (end < kept.size() && kept[end]->t_ns == t_ns) ++end;
    const auto count = static_cast<std::int64_t>(end - begin);
    std::int64_t spacing_ns = mean_interval_ns;
    if (!stream.samples.empty()) {
      spacing_ns =
          std::min(spacing_ns, core::saturating_sub(t_ns, stream.samples.back().t_ns) / count);
    }
    if (count > 1 && spacing_ns <= 0) {
      stream.samples.push_back({t_ns, sensor, kept[begin]->value});
      stream.timing.unspread_rows += end - begin - 1;
    } else {
      for (std::size_t i = begin; i < end; ++i) {
        const auto before_end = static_cast<std::int64_t>(end - 1 - i);
        stream.samples.push_back(
            {core::saturating_sub(t_ns, before_end * spacing_ns), sensor, kept[i]->value});
      }
      stream.timing.spread_samples += end - begin - 1;
    }
    begin = end;
  }
  stream.timing.median_rate_hz = median_rate_hz(stream.samples);
  return stream;
}

double median_rate_hz(const std::vector<core::Sample>& samples) {
  if (samples.size() < 2) return 0.0;
  std::vector<std::int64_t> intervals_ns;
  intervals_ns.reserve(samples.size() - 1);
  for (std::size_t i = 1; i < samples.size(); ++i) {
    intervals_ns.push_back(core::saturating_sub(samples[i].t_ns, samples[i - 1].t_ns));
  }
  const auto middle = intervals_ns.begin() + static_cast<std::ptrdiff_t>(intervals_ns.size() / 2);
  std::nth_element(intervals_ns.begin(), middle, intervals_ns.end());
  return *middle > 0 ? core::kNsPerS / static_cast<double>(*middle) : 0.0;
}

void RowCollector::add(std::int64_t t_ns, const Eigen::Vector3d& value, std::size_t line) {
  if (!rows_.empty() && t_ns < rows_.back().t_ns) {
    throw ImportError(file_, line,
                      what_ + " timestamp " + format_seconds(t_ns) + " s is earlier than " +
                          format_seconds(rows_.back().t_ns) + " s on line " +
                          std::to_string(rows_.back().line) +
                          "; expected each sensor's timestamps in non-decreasing order");
  }
  rows_.push_back({t_ns, value, line});
}

std::string format_seconds(std::int64_t t_ns) {
  const bool negative = t_ns < 0;
  const std::uint64_t magnitude =
      negative ? 0 - static_cast<std::uint64_t>(t_ns) : static_cast<std::uint64_t>(t_ns);
  char buffer[40];
  std::snprintf(buffer, sizeof buffer, "%s%llu.%09llu", negative ? "-" : "",
                static_cast<unsigned long long>(magnitude / 1'000'000'000U),
                static_cast<unsigned long long>(magnitude % 1'000'000'000U));
  std::string text = buffer;
  while (text.back() == '0') text.pop_back();
  if (text.back() == '.') text.pop_back();
  return text;
}

}  // namespace pedonav::formats
