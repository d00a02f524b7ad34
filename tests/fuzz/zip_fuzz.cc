// The ZIP reader (formats/zip_reader.h) on raw archive bytes: the central directory, local headers,
// stored and deflated members, CRC-32s and the size limits.
#include <cstddef>
#include <cstdint>
#include <string_view>

#include "formats/import_error.h"
#include "formats/zip_reader.h"
#include "tests/fuzz/fuzz_checks.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace pedonav;
  const std::string_view bytes(reinterpret_cast<const char*>(data), size);
  formats::looks_like_zip(bytes);
  try {
    const formats::ZipArchive archive(formats::Source{bytes, "archive.zip"});
    for (const formats::ZipArchive::Entry& entry : archive.entries()) {
      try {
        fuzz::require(archive.read(entry).size() == entry.size,
                      "member size differs from its entry");
      } catch (const formats::ImportError&) {  // one corrupt member; the others may still read
      }
    }
  } catch (const formats::ImportError&) {
  }
  return 0;
}
