// The IPIN GetSensorData log importer (api/ipin_importer.h).
#include <cstddef>
#include <cstdint>
#include <sstream>
#include <string>

#include "api/import_error.h"
#include "api/ipin_importer.h"
#include "tests/fuzz/fuzz_checks.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace pedonav;
  std::istringstream in(std::string(reinterpret_cast<const char*>(data), size));
  try {
    fuzz::check_recording(api::read_ipin(in, "fuzz.txt"));
  } catch (const api::ImportError&) {
  }
  return 0;
}
