// Sensor Logger's HTTP push message (formats/sensorlogger_push.h): the body of a public endpoint
// (the token is in the URL), read with each platform setting. What it accepts must be canonical:
// per sensor in time order, finite values, timestamps within what the batch codec takes.
#include <cstddef>
#include <cstdint>
#include <string_view>

#include "formats/field_error.h"
#include "formats/sensorlogger_push.h"
#include "tests/fuzz/fuzz_checks.h"

namespace pedonav::fuzz {
namespace {

void parse(std::string_view body, formats::PushPlatform platform) {
  try {
    const formats::SensorLoggerMessage message =
        formats::parse_sensorlogger_message(body, platform);
    require(message.message_id >= 0, "negative messageId");
    require(!message.session_id.empty() && !message.device_id.empty(), "empty id accepted");
    require(!message.test || message.samples.empty(), "a test message with samples");
    for (std::size_t i = 0; i < message.samples.size(); ++i) {
      const core::Sample& sample = message.samples[i];
      require(sample.value.allFinite(), "non-finite sample value");
      if (i > 0 && message.samples[i - 1].sensor == sample.sensor) {
        require(message.samples[i - 1].t_ns <= sample.t_ns, "a sensor's samples out of order");
      }
      if (i > 0) {
        require(message.samples[i - 1].sensor <= sample.sensor, "sensors not grouped");
      }
    }
  } catch (const formats::FieldError&) {  // the app is shown a 499 with the reason
  }
}

}  // namespace
}  // namespace pedonav::fuzz

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string_view body(reinterpret_cast<const char*>(data), size);
  for (const auto platform :
       {pedonav::formats::PushPlatform::kDetect, pedonav::formats::PushPlatform::kIos,
        pedonav::formats::PushPlatform::kAndroid}) {
    pedonav::fuzz::parse(body, platform);
  }
  return 0;
}
