// The phyphox importer (formats/phyphox_importer.h): an input starting with a member line
// (tests/fuzz/fuzz_files.h) is an export, written as a ZIP archive; any other input is one CSV
// file.
#include <cstddef>
#include <cstdint>
#include <string_view>

#include "formats/import_error.h"
#include "formats/phyphox_importer.h"
#include "tests/fuzz/fuzz_checks.h"
#include "tests/fuzz/fuzz_files.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace pedonav;
  const std::string_view input(reinterpret_cast<const char*>(data), size);
  const bool is_export = input.starts_with("== ") || input.starts_with("==z ");
  const std::string path = is_export
                               ? fuzz::write_file(fuzz::scratch_dir() / "phyphox.zip",
                                                  fuzz::zip_archive(fuzz::split_members(input)))
                               : fuzz::write_file(fuzz::scratch_dir() / "phyphox.csv", input);
  try {
    fuzz::check_recording(formats::read_phyphox(path));
  } catch (const formats::ImportError&) {
  }
  return 0;
}
