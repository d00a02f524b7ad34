// phyphox's remote-access answers (formats/phyphox_remote.h), as a phone on the network could send
// anything: the input read as a /config answer, and as a /get answer for phyphox's own buffer
// names from the start and from a cursor. What is read must be each sensor's samples in strictly
// increasing time, finite, after the cursor, and the next cursor must not go back.
#include <cstddef>
#include <cstdint>
#include <nlohmann/json.hpp>
#include <string_view>

#include "formats/field_error.h"
#include "formats/phyphox_remote.h"
#include "tests/fuzz/fuzz_checks.h"

namespace pedonav::fuzz {
namespace {

using formats::PhyphoxCursor;

void check_after(const std::vector<core::Sample>& samples, const std::optional<double>& after_s,
                 const std::optional<double>& next_s) {
  check_stream(samples);
  if (samples.empty()) return;
  require(next_s.has_value(), "samples read but no cursor for the next read");
  if (after_s) require(*next_s > *after_s, "the cursor went back");
}

void read_get(const nlohmann::json& answer, const formats::PhyphoxChannels& channels,
              const PhyphoxCursor& cursor) {
  try {
    const formats::PhyphoxReading reading = formats::read_phyphox_get(answer, channels, cursor);
    check_after(reading.accelerometer, cursor.accelerometer_after_s,
                reading.next.accelerometer_after_s);
    check_after(reading.gyroscope, cursor.gyroscope_after_s, reading.next.gyroscope_after_s);
    for (const core::Sample& sample : reading.accelerometer) {
      require(sample.sensor == core::Sensor::kAccelerometer, "a gyroscope sample as accelerometer");
    }
  } catch (const formats::FieldError&) {  // not phyphox's answer: the pull stops naming it
  }
}

}  // namespace
}  // namespace pedonav::fuzz

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  const nlohmann::json document = nlohmann::json::parse(text, nullptr, false);
  if (document.is_discarded()) return 0;
  try {
    const pedonav::formats::PhyphoxChannels channels =
        pedonav::formats::phyphox_channels(document, {}, {});
    pedonav::fuzz::require(!channels.accelerometer.x.empty() && !channels.accelerometer.t.empty(),
                           "channels without accelerometer buffers");
    const std::string target = pedonav::formats::phyphox_get_target(channels, {});
    pedonav::fuzz::require(target.starts_with("/get?"), "a /get target without /get?");
  } catch (const pedonav::formats::FieldError&) {
  }
  pedonav::formats::PhyphoxChannels own;
  own.accelerometer = {"accX", "accY", "accZ", "acc_time"};
  own.gyroscope = pedonav::formats::PhyphoxBuffers{"gyrX", "gyrY", "gyrZ", "gyr_time"};
  pedonav::fuzz::read_get(document, own, {});
  pedonav::fuzz::read_get(document, own, {0.5, 0.25});
  return 0;
}
