// The Sensor Logger importer (formats/sensorlogger_importer.h) on an export folder whose files are
// the input's members (tests/fuzz/fuzz_files.h), e.g. "== Accelerometer.csv" then its rows.
#include <cstddef>
#include <cstdint>
#include <string_view>

#include "formats/import_error.h"
#include "formats/sensorlogger_importer.h"
#include "tests/fuzz/fuzz_checks.h"
#include "tests/fuzz/fuzz_files.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace pedonav;
  const std::string_view input(reinterpret_cast<const char*>(data), size);
  const std::string folder =
      fuzz::write_folder(fuzz::scratch_dir() / "export", fuzz::split_members(input));
  try {
    fuzz::check_recording(formats::read_sensorlogger(formats::ExportFiles::folder(folder)));
  } catch (const formats::ImportError&) {
  }
  return 0;
}
