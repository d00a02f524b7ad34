#pragma once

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

}  // namespace pedonav::formats
