#pragma once

#include <array>
#include <span>
#include <string>
#include <vector>

#include "core/sample.h"

namespace pedonav::formats {

// Every importer assumes an accelerometer in m/s² that includes gravity and a gyroscope in rad/s.
// This checks one stream's samples against that, from the data alone: the median |a| of a phone
// carried by a walker is g (the walk's accelerations average out), and no phone gyroscope
// measures beyond ~35 rad/s (2000 °/s). Where the cause is certain the stream is converted and a
// note says so (an accelerometer in g or in cm/s², a gyroscope in °/s); where it is not, an
// ImportError names the likely cause (gravity removed, other units). Never a silent 0 steps.
struct UnitCheck {
  std::vector<std::string> notes;  // conversions made, and doubts that did not stop the import
  std::string converted_from;      // "g", "cm/s²", "°/s" when the stream was converted, else ""
};

// `samples`: one sensor's stream; `source`: the file it came from, for the ImportError.
UnitCheck check_units(std::vector<core::Sample>& samples, const std::string& source);

// The same check on a live session's batches, which arrive a second at a time: the first
// kSpanS seconds of the accelerometer and of the gyroscope are kept and checked once. A live
// session converts nothing (its samples are stored as sent), so a conversion check_units would
// make, a refusal, or a doubt becomes a warning for the client to show; none while the samples
// look as promised or too few have arrived.
class UnitWatch {
 public:
  static constexpr double kSpanS = 2.0;

  void add(std::span<const core::Sample> samples);
  // The end of the stream: checks what there is, however short.
  void finish();
  const std::vector<std::string>& warnings() const { return warnings_; }
  // The first warning where a check refused a stream or would have converted it (an import stops
  // or converts); empty when there is none. The other warnings are doubts an import only notes.
  const std::string& contradiction() const { return contradiction_; }
  // Whether the sensor's stream was checked (one that never sent counts once finished).
  bool checked(core::Sensor sensor) const {
    const auto stream = static_cast<std::size_t>(sensor);
    return stream >= checked_.size() || checked_[stream];
  }

 private:
  void check(std::size_t stream);
  void contradict(std::string warning);

  std::array<std::vector<core::Sample>, 2> held_;  // accelerometer, gyroscope
  std::array<bool, 2> checked_{};
  std::vector<std::string> warnings_;
  std::string contradiction_;
};

}  // namespace pedonav::formats
