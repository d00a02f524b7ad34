// The Indoor Location Competition path-file importer (api/ilc_importer.h).
#include <cstddef>
#include <cstdint>
#include <sstream>
#include <string>

#include "api/ilc_importer.h"
#include "api/import_error.h"
#include "tests/fuzz/fuzz_checks.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace pedonav;
  std::istringstream in(std::string(reinterpret_cast<const char*>(data), size));
  try {
    fuzz::check_recording(api::read_ilc(in, "fuzz.txt"));
  } catch (const api::ImportError&) {
  }
  return 0;
}
