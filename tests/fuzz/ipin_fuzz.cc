// The IPIN GetSensorData log importer (formats/ipin_importer.h).
#include <cstddef>
#include <cstdint>
#include <string_view>

#include "formats/import_error.h"
#include "formats/ipin_importer.h"
#include "tests/fuzz/fuzz_checks.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace pedonav;
  const std::string_view bytes(reinterpret_cast<const char*>(data), size);
  try {
    fuzz::check_recording(formats::read_ipin({bytes, "fuzz.txt"}));
  } catch (const formats::ImportError&) {
  }
  return 0;
}
