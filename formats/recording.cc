#include "formats/recording.h"

#include <algorithm>
#include <iterator>
#include <utility>

#include "formats/import_error.h"
#include "formats/plausibility.h"
#include "formats/sample_stream.h"

namespace pedonav::formats {

bool Recording::has(core::Sensor sensor) const {
  return std::any_of(report.streams.begin(), report.streams.end(),
                     [sensor](const StreamReport& stream) { return stream.sensor == sensor; });
}

Recording assemble_recording(std::string format, std::vector<SourcedStream> streams,
                             std::vector<ReferencePosition> reference,
                             std::vector<std::string> notes) {
  std::erase_if(streams, [](const SourcedStream& stream) { return stream.samples.empty(); });
  std::stable_sort(streams.begin(), streams.end(),
                   [](const SourcedStream& a, const SourcedStream& b) {
                     return a.samples.front().sensor < b.samples.front().sensor;
                   });
  Recording recording;
  ImportReport& report = recording.report;
  report.format = std::move(format);
  report.notes = std::move(notes);
  const auto earlier = [](const core::Sample& a, const core::Sample& b) { return a.t_ns < b.t_ns; };
  for (SourcedStream& stream : streams) {
    // In time order: the first and last sample bound them all.
    for (const core::Sample* sample : {&stream.samples.front(), &stream.samples.back()}) {
      if (!core::is_valid_timestamp(sample->t_ns)) {
        throw ImportError(stream.source, 0,
                          "timestamp " + std::to_string(sample->t_ns) +
                              " ns is beyond ±2^62 ns (146 years from the clock's origin)");
      }
    }
    const UnitCheck check = check_units(stream.samples, stream.source);
    report.notes.insert(report.notes.end(), check.notes.begin(), check.notes.end());
    if (!check.converted_from.empty()) stream.units += ", converted from " + check.converted_from;
    const std::vector<core::Sample>& samples = stream.samples;
    report.streams.push_back({samples.front().sensor, std::move(stream.source), samples.size(),
                              median_rate_hz(samples), samples.front().t_ns, samples.back().t_ns,
                              std::move(stream.units)});
    // Ties keep the samples already merged (lower sensors) first.
    std::vector<core::Sample> merged;
    merged.reserve(recording.samples.size() + samples.size());
    std::merge(recording.samples.begin(), recording.samples.end(), samples.begin(), samples.end(),
               std::back_inserter(merged), earlier);
    recording.samples = std::move(merged);
  }
  if (!recording.samples.empty()) {
    report.first_t_ns = recording.samples.front().t_ns;
    report.last_t_ns = recording.samples.back().t_ns;
  }
  std::stable_sort(
      reference.begin(), reference.end(),
      [](const ReferencePosition& a, const ReferencePosition& b) { return a.t_ns < b.t_ns; });
  report.reference_positions = reference.size();
  recording.reference = std::move(reference);
  return recording;
}

}  // namespace pedonav::formats
