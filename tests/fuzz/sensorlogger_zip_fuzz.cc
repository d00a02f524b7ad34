// The Sensor Logger importer (formats/sensorlogger_importer.h) on the bytes of a ZIP export whose
// members are the input's (tests/fuzz/fuzz_files.h), names kept as given: folders, case and odd
// bytes included.
#include <cstddef>
#include <cstdint>
#include <string>
#include <string_view>

#include "formats/import_error.h"
#include "formats/sensorlogger_importer.h"
#include "tests/fuzz/fuzz_checks.h"
#include "tests/fuzz/fuzz_files.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace pedonav;
  const std::string_view input(reinterpret_cast<const char*>(data), size);
  const std::string bytes = fuzz::zip_archive(fuzz::split_members(input));
  try {
    fuzz::check_recording(
        formats::read_sensorlogger(formats::ExportFiles(formats::Source{bytes, "export.zip"})));
  } catch (const formats::ImportError&) {
  }
  return 0;
}
