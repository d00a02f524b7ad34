// The Indoor Location Competition path-file importer (formats/ilc_importer.h).
#include <cstddef>
#include <cstdint>
#include <string_view>

#include "formats/ilc_importer.h"
#include "formats/import_error.h"
#include "tests/fuzz/fuzz_checks.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace pedonav;
  const std::string_view bytes(reinterpret_cast<const char*>(data), size);
  try {
    fuzz::check_recording(formats::read_ilc({bytes, "fuzz.txt"}));
  } catch (const formats::ImportError&) {
  }
  return 0;
}
