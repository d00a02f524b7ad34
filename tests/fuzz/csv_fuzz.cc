// The CSV importer (formats/csv_importer.h) on one accelerometer file with every setting detected.
#include <cstddef>
#include <cstdint>
#include <string_view>

#include "formats/csv_importer.h"
#include "formats/import_error.h"
#include "tests/fuzz/fuzz_checks.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace pedonav;
  const std::string_view bytes(reinterpret_cast<const char*>(data), size);
  try {
    const formats::CsvStream stream =
        formats::read_csv({bytes, "fuzz.csv"}, core::Sensor::kAccelerometer, {});
    fuzz::require(!stream.samples.empty(), "no samples without an ImportError");
    fuzz::check_stream(stream.samples);
    fuzz::require(stream.report.samples == stream.samples.size(), "report.samples differs");
  } catch (const formats::ImportError&) {
  }
  return 0;
}
