// The phyphox importer (formats/phyphox_importer.h) on bytes: an input starting with a member line
// (tests/fuzz/fuzz_files.h) is an export, made a ZIP archive; any other input is one CSV file.
#include <cstddef>
#include <cstdint>
#include <string>
#include <string_view>

#include "formats/import_error.h"
#include "formats/phyphox_importer.h"
#include "tests/fuzz/fuzz_checks.h"
#include "tests/fuzz/fuzz_files.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace pedonav;
  const std::string_view input(reinterpret_cast<const char*>(data), size);
  const bool is_export = input.starts_with("== ") || input.starts_with("==z ");
  const std::string bytes =
      is_export ? fuzz::zip_archive(fuzz::split_members(input)) : std::string(input);
  try {
    fuzz::check_recording(
        formats::read_phyphox(formats::Source{bytes, is_export ? "phyphox.zip" : "phyphox.csv"}));
  } catch (const formats::ImportError&) {
  }
  return 0;
}
