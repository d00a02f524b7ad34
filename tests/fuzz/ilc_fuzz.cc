// The Indoor Location Competition path-file importer (formats/ilc_importer.h).
#include <cstddef>
#include <cstdint>
#include <sstream>
#include <string>

#include "formats/ilc_importer.h"
#include "formats/import_error.h"
#include "tests/fuzz/fuzz_checks.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace pedonav;
  std::istringstream in(std::string(reinterpret_cast<const char*>(data), size));
  try {
    fuzz::check_recording(formats::read_ilc(in, "fuzz.txt"));
  } catch (const formats::ImportError&) {
  }
  return 0;
}
